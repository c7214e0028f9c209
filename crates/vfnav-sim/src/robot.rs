//! The robot: poses, the four actions with actuation noise, collisions without sliding, and
//! noisy odometry (Eq. 7).

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
pub use vfnav_core::{Action, Odometry, Pose, wrap_angle};

use crate::navgrid::NavGrid;

/// Motion and noise parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotParams {
    /// Forward step, metres.
    pub step_m: f64,
    /// Turn step, radians.
    pub turn_rad: f64,
    /// Actuation noise on the forward distance (forward steps), metres (σ).
    pub actuation_dist_sigma_m: f64,
    /// Actuation noise on the rotation (every moving step), radians (σ).
    pub actuation_rot_sigma_rad: f64,
    /// Odometry noise on d, metres (σ).
    pub odom_dist_sigma_m: f64,
    /// Odometry noise on θ, radians (σ).
    pub odom_turn_sigma_rad: f64,
    /// Odometry noise on α, radians (σ).
    pub odom_dir_sigma_rad: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        Self {
            step_m: 0.25,
            turn_rad: 10.0 * deg,
            actuation_dist_sigma_m: 0.02,
            actuation_rot_sigma_rad: 2.0 * deg,
            odom_dist_sigma_m: 0.02,
            odom_turn_sigma_rad: 2.0 * deg,
            odom_dir_sigma_rad: 2.0 * deg,
        }
    }
}

impl RobotParams {
    /// No actuation and no odometry noise.
    pub fn noiseless() -> Self {
        Self {
            actuation_dist_sigma_m: 0.0,
            actuation_rot_sigma_rad: 0.0,
            odom_dist_sigma_m: 0.0,
            odom_turn_sigma_rad: 0.0,
            odom_dir_sigma_rad: 0.0,
            ..Self::default()
        }
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// The new true pose.
    pub pose: Pose,
    /// The true relative motion.
    pub truth: Odometry,
    /// The odometry the robot reports (truth + noise).
    pub odometry: Odometry,
    /// Whether a forward move was blocked (it stopped at contact).
    pub collided: bool,
}

fn gauss(rng: &mut impl Rng, sigma: f64) -> f64 {
    if sigma > 0.0 { Normal::new(0.0, sigma).map(|n| n.sample(rng)).unwrap_or(0.0) } else { 0.0 }
}

/// Moves the robot one action from `pose` in the free space of `nav`. Forward: the distance is
/// `step_m` plus noise, along the current heading, checked every centimetre; a blocked move stops
/// at the last free point (no sliding) and reports a collision. Every moving action then turns by
/// its nominal angle (0 or ±`turn_rad`) plus rotation noise. `Stop` does not move.
pub fn step(nav: &NavGrid, params: &RobotParams, pose: Pose, action: Action, rng: &mut impl Rng) -> Motion {
    let (nominal_d, nominal_turn) = match action {
        Action::Stop => (0.0, 0.0),
        Action::Forward => (params.step_m, 0.0),
        Action::Left => (0.0, params.turn_rad),
        Action::Right => (0.0, -params.turn_rad),
    };
    let mut p = pose;
    let mut collided = false;
    let mut turn = 0.0;
    if action != Action::Stop {
        let want = if action == Action::Forward {
            (nominal_d + gauss(rng, params.actuation_dist_sigma_m)).max(0.0)
        } else {
            0.0
        };
        let (c, s) = (pose.yaw.cos(), pose.yaw.sin());
        let n = (want / 0.01).ceil() as usize;
        let mut moved = 0.0;
        for k in 1..=n {
            let t = (k as f64 * 0.01).min(want);
            if !nav.is_free([pose.x + t * c, pose.y + t * s]) {
                collided = true;
                break;
            }
            moved = t;
        }
        p.x = pose.x + moved * c;
        p.y = pose.y + moved * s;
        turn = nominal_turn + gauss(rng, params.actuation_rot_sigma_rad);
        p.yaw = wrap_angle(pose.yaw + turn);
    }
    let d = ((p.x - pose.x).powi(2) + (p.y - pose.y).powi(2)).sqrt();
    let truth = Odometry { d, theta: turn, alpha: 0.0 };
    let odometry = if action == Action::Stop {
        truth
    } else {
        Odometry {
            d: truth.d + gauss(rng, params.odom_dist_sigma_m),
            theta: truth.theta + gauss(rng, params.odom_turn_sigma_rad),
            alpha: truth.alpha + gauss(rng, params.odom_dir_sigma_rad),
        }
    };
    Motion { pose: p, truth, odometry, collided }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navgrid::NavParams;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use vfnav_floorplan::{FloorPlan, Wall};

    fn room() -> NavGrid {
        let wall = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
        let plan = FloorPlan {
            name: "r".into(),
            walls: vec![
                wall([0.0, 0.0], [20.0, 0.0]),
                wall([20.0, 0.0], [20.0, 20.0]),
                wall([20.0, 20.0], [0.0, 20.0]),
                wall([0.0, 20.0], [0.0, 0.0]),
            ],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        NavGrid::new(&plan, &[], NavParams::default()).unwrap()
    }

    fn mean_std(v: &[f64]) -> (f64, f64) {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var.sqrt())
    }

    #[test]
    fn actuation_and_odometry_noise_statistics() {
        let nav = room();
        let params = RobotParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let start = Pose { x: 10.0, y: 10.0, yaw: 0.3 };
        let (mut d, mut rot, mut od, mut ot, mut oa) = (vec![], vec![], vec![], vec![], vec![]);
        for _ in 0..10_000 {
            let m = step(&nav, &params, start, Action::Forward, &mut rng);
            d.push(m.truth.d);
            rot.push(m.truth.theta);
            od.push(m.odometry.d - m.truth.d);
            ot.push(m.odometry.theta - m.truth.theta);
            oa.push(m.odometry.alpha - m.truth.alpha);
        }
        let deg = std::f64::consts::PI / 180.0;
        // 10,000 samples: the mean is within 4 standard errors, σ within 4 %.
        let checks = [
            (d, 0.25, 0.02),
            (rot, 0.0, 2.0 * deg),
            (od, 0.0, 0.02),
            (ot, 0.0, 2.0 * deg),
            (oa, 0.0, 2.0 * deg),
        ];
        for (i, (v, mu, sigma)) in checks.iter().enumerate() {
            let (m, s) = mean_std(v);
            assert!((m - mu).abs() < 4.0 * sigma / 100.0, "{i}: mean {m} vs {mu}");
            assert!((s / sigma - 1.0).abs() < 0.04, "{i}: std {s} vs {sigma}");
        }
        let mut turns = vec![];
        for _ in 0..10_000 {
            turns.push(step(&nav, &params, start, Action::Left, &mut rng).truth.theta);
        }
        let (m, s) = mean_std(&turns);
        assert!((m - 10.0 * deg).abs() < 4.0 * 2.0 * deg / 100.0 && (s / (2.0 * deg) - 1.0).abs() < 0.04);
    }

    #[test]
    fn blocked_move_stops_at_contact() {
        let nav = room();
        let params = RobotParams::noiseless();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut p = Pose { x: 19.0, y: 10.0, yaw: 0.0 };
        let mut collisions = 0;
        for _ in 0..10 {
            let m = step(&nav, &params, p, Action::Forward, &mut rng);
            collisions += usize::from(m.collided);
            p = m.pose;
        }
        assert!(collisions >= 5);
        assert!(nav.is_free([p.x, p.y]));
        // Wall face at 19.95, radius 0.15: stopped within a grid cell and a centimetre of contact.
        assert!(p.x > 19.95 - 0.15 - 0.07 && p.x <= 19.8, "x {}", p.x);
        assert_eq!(p.y, 10.0);
    }

    #[test]
    fn eq7_integrates_odometry() {
        let p = Odometry { d: 1.0, theta: 0.5, alpha: 0.1 }.apply(Pose { x: 0.0, y: 0.0, yaw: 0.2 });
        assert!((p.x - 0.3f64.cos()).abs() < 1e-12 && (p.y - 0.3f64.sin()).abs() < 1e-12);
        assert!((p.yaw - 0.7).abs() < 1e-12);
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
    }
}
