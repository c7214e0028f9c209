//! The vfnav control module (§4.4): a DD-PPO-style recurrent actor-critic that drives the robot to
//! a (short-term) goal from the forward camera, trained in `vfnav-sim` with recurrent PPO after an
//! optional DAgger warm start, and exported to TorchScript for `tch::CModule`.
//!
//! ```no_run
//! use vfnav_policy::{ControlInput, Controller, PolarGoal, TorchController};
//! use vfnav_sim::{Image, Pose};
//!
//! let mut policy = TorchController::load(std::path::Path::new("fixtures/models/policy.pt"))?;
//! let image = Image::new(64, 64);
//! let goal = PolarGoal::from_pose(Pose { x: 0.0, y: 0.0, yaw: 0.0 }, [2.0, 1.0]);
//! let action = policy.act(&ControlInput { image: &image, goal })?;
//! # Ok::<(), vfnav_policy::PolicyError>(())
//! ```

pub mod aux;
mod controller;
mod error;
pub mod expert;
pub mod export;
pub mod net;
pub mod ppo;
#[cfg(test)]
mod testing;
pub mod train;
pub mod widen;

pub use controller::{
    ControlInput, Controller, PolarGoal, SharedPolicy, TorchController, images_to_tensor, sidecar,
};
pub use error::{PolicyError, Result};
pub use net::{PolicyConfig, PolicyNet};
pub use train::{EvalResult, LogPoint, Progress, TrainConfig, Trainer};
