//! An auxiliary task for PPO: from the LSTM's output, predict how far the robot could drive in
//! each of `bearings` directions around it (free configuration space along the ray, capped at
//! `range_m`). The targets come from the simulator's navigation grid, so they cost nothing to
//! label; directions outside the camera's view can only be predicted from memory, which is what
//! the policy needs to go round furniture that has left the image and to stop turning in place.
//! The head is used in training only: the exported policy does not contain it.

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn};
use vfnav_sim::{NavGrid, Pose};

/// Ray-marching step, metres (the navigation grid's resolution).
const MARCH_M: f64 = 0.05;

/// The auxiliary free-space task's knobs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AuxParams {
    /// Directions, evenly spaced counter-clockwise from the heading (0: no auxiliary task).
    pub bearings: usize,
    /// Free distances are capped at this, metres, and predicted as a share of it.
    pub range_m: f64,
    /// Weight of the mean squared error in the loss.
    pub weight: f64,
}

impl AuxParams {
    /// No auxiliary task (runs written before it existed).
    pub fn off() -> Self {
        Self { bearings: 0, range_m: 3.0, weight: 0.0 }
    }

    /// Whether the task is on.
    pub fn is_on(&self) -> bool {
        self.bearings > 0 && self.weight > 0.0
    }
}

impl Default for AuxParams {
    fn default() -> Self {
        Self { bearings: 16, range_m: 3.0, weight: 1.0 }
    }
}

/// Free distance from `pose` along `bearings` directions (bearing k at `2πk/bearings`
/// counter-clockwise from the heading), each as a share of `range_m` in [0, 1]: the length of
/// the straight drive before the robot's centre would leave free space.
pub fn free_distances(nav: &NavGrid, pose: Pose, bearings: usize, range_m: f64) -> Vec<f32> {
    let steps = (range_m / MARCH_M).ceil() as usize;
    (0..bearings)
        .map(|k| {
            let a = pose.yaw + std::f64::consts::TAU * k as f64 / bearings as f64;
            let (dx, dy) = (a.cos(), a.sin());
            let mut free = 0.0;
            for s in 1..=steps {
                let d = (s as f64 * MARCH_M).min(range_m);
                if !nav.is_free([pose.x + d * dx, pose.y + d * dy]) {
                    break;
                }
                free = d;
            }
            (free / range_m) as f32
        })
        .collect()
}

/// The prediction head: LSTM output → one share per bearing (sigmoid).
#[derive(Debug)]
pub struct AuxHead {
    pub(crate) linear: nn::Linear,
}

impl AuxHead {
    /// Variables under `p` (the trainer puts them under `aux`, outside the policy network).
    pub fn new(p: &nn::Path<'_>, hidden: i64, bearings: usize) -> Self {
        Self { linear: nn::linear(p, hidden, bearings as i64, Default::default()) }
    }

    /// Mean squared error of the predictions from `core` (`[..., hidden]`) against `target`
    /// (`[..., bearings]`, shares in [0, 1]).
    pub fn loss(&self, core: &Tensor, target: &Tensor) -> Tensor {
        (core.apply(&self.linear).sigmoid() - target).square().mean(Kind::Float)
    }
}

/// Prefix of the head's variable names in the trainer's store.
pub const AUX_PATH: &str = "aux";

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn free_distances_follow_the_walls_and_the_heading() {
        let nav = crate::testing::empty_room();
        // Facing +x from (1, 3): ahead 4.6 m of room (capped at 3), behind 1 − 0.05 − 0.15 m.
        let d = free_distances(&nav, Pose { x: 1.0, y: 3.0, yaw: 0.0 }, 4, 3.0);
        assert_eq!(d.len(), 4);
        assert!((d[0] - 1.0).abs() < 1e-6, "{d:?}");
        let behind = f64::from(d[2]) * 3.0;
        assert!((behind - 0.8).abs() < 0.1, "{d:?}");
        // Left and right: 3 − 0.2 m to the walls at y = 0 and y = 6, capped at 3.
        assert!((f64::from(d[1]) * 3.0 - 2.8).abs() < 0.1, "{d:?}");
        assert!((d[1] - d[3]).abs() < 0.02, "{d:?}");
        // Turning the robot by a quarter turn shifts the bearings by one.
        let turned = free_distances(&nav, Pose { x: 1.0, y: 3.0, yaw: std::f64::consts::FRAC_PI_2 }, 4, 3.0);
        assert!((turned[3] - d[0]).abs() < 1e-6 && (turned[1] - d[2]).abs() < 1e-6, "{turned:?}");
    }

    #[test]
    fn the_head_loss_is_zero_only_for_its_own_prediction() {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let head = AuxHead::new(&(vs.root() / AUX_PATH), 8, 4);
        let core = Tensor::randn([3, 2, 8], (Kind::Float, tch::Device::Cpu));
        let own = tch::no_grad(|| core.apply(&head.linear).sigmoid());
        assert!(head.loss(&core, &own).double_value(&[]) < 1e-12);
        let other = Tensor::ones([3, 2, 4], (Kind::Float, tch::Device::Cpu));
        assert!(head.loss(&core, &other).double_value(&[]) > 1e-3);
    }
}
