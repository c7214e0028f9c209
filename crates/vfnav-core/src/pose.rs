//! Poses, odometry, actions and the goal in the robot's frame.

use serde::{Deserialize, Serialize};

/// A point in the plan, metres `[x, y]`.
pub type Point = [f64; 2];

/// A pose in the plan: metres and radians (yaw counter-clockwise from +x).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
}

impl Pose {
    /// `[x, y, yaw]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.yaw]
    }

    /// From `[x, y, yaw]`.
    pub fn from_array(a: [f64; 3]) -> Self {
        Self { x: a[0], y: a[1], yaw: a[2] }
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r -= t;
    }
    r
}

/// The discrete actions of point-goal navigation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Action {
    /// Declare arrival; ends the episode.
    Stop = 0,
    /// Move forward 0.25 m.
    Forward = 1,
    /// Turn left (counter-clockwise) 10°.
    Left = 2,
    /// Turn right 10°.
    Right = 3,
}

impl Action {
    /// All actions, by index.
    pub const ALL: [Action; 4] = [Action::Stop, Action::Forward, Action::Left, Action::Right];

    /// The action with index `i` (0–3).
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }
}

/// Odometry of one step (Eq. 7): distance `d`, change of heading `θ`, direction of the movement
/// relative to the previous heading `α`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Distance moved, metres.
    pub d: f64,
    /// Change of heading, radians.
    pub theta: f64,
    /// Direction of movement relative to the previous heading, radians.
    pub alpha: f64,
}

impl Odometry {
    /// Applies Eq. 7 to a pose.
    pub fn apply(&self, p: Pose) -> Pose {
        Pose {
            x: p.x + self.d * (p.yaw + self.alpha).cos(),
            y: p.y + self.d * (p.yaw + self.alpha).sin(),
            yaw: wrap_angle(p.yaw + self.theta),
        }
    }
}

/// The goal relative to the robot, in polar form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolarGoal {
    /// Distance, metres.
    pub rho_m: f64,
    /// Bearing relative to the heading, radians (counter-clockwise).
    pub phi_rad: f64,
}

impl PolarGoal {
    /// The goal `goal` seen from `pose`.
    pub fn from_pose(pose: Pose, goal: Point) -> Self {
        let (dx, dy) = (goal[0] - pose.x, goal[1] - pose.y);
        Self { rho_m: dx.hypot(dy), phi_rad: wrap_angle(dy.atan2(dx) - pose.yaw) }
    }

    /// The network input `[ρ, cos φ, sin φ]`.
    pub fn features(&self) -> [f32; 3] {
        [self.rho_m as f32, self.phi_rad.cos() as f32, self.phi_rad.sin() as f32]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_the_half_open_interval() {
        let pi = std::f64::consts::PI;
        assert_eq!(wrap_angle(pi), pi);
        assert!((wrap_angle(-pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(3.0 * pi / 2.0) + pi / 2.0).abs() < 1e-12);
    }

    #[test]
    fn odometry_moves_along_heading_plus_alpha() {
        let p = Odometry { d: 1.0, theta: 0.5, alpha: std::f64::consts::FRAC_PI_2 }.apply(Pose::default());
        assert!(p.x.abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12 && (p.yaw - 0.5).abs() < 1e-12);
    }
}
