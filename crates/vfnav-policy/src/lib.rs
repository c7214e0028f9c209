//! The vfnav control module (§4.4): a DD-PPO-style recurrent actor-critic that drives the robot to
//! a (short-term) goal from the forward camera, run from its TorchScript export
//! ([`TorchController`], an implementation of [`vfnav_core::Controller`]).
//!
//! Running a policy needs only libtorch. The `expert` feature adds the shortest-path expert (in
//! `vfnav-sim`); `train` adds the trainer (recurrent PPO after an optional DAgger warm start),
//! its evaluations and the expert.
//!
//! ```no_run
//! use vfnav_core::{ControlInput, Controller, Image, PolarGoal, Pose};
//! use vfnav_policy::TorchController;
//!
//! let mut policy = TorchController::load(std::path::Path::new("fixtures/models/policy.pt"))?;
//! let image = Image::new(64, 64);
//! let goal = PolarGoal::from_pose(Pose { x: 0.0, y: 0.0, yaw: 0.0 }, [2.0, 1.0]);
//! let action = policy.act(&ControlInput { image: &image, goal })?;
//! # Ok::<(), Box<dyn std::error::Error + Send + Sync>>(())
//! ```

pub mod actions;
#[cfg(feature = "train")]
pub mod aux;
mod controller;
mod error;
#[cfg(feature = "expert")]
pub mod expert;
pub mod export;
pub mod net;
#[cfg(feature = "train")]
pub mod ppo;
#[cfg(all(test, feature = "train"))]
mod testing;
#[cfg(feature = "train")]
pub mod train;
#[cfg(feature = "train")]
pub mod widen;

pub use controller::{SharedPolicy, TorchController, images_to_tensor, sidecar};
pub use error::{PolicyError, Result};
pub use net::{PolicyConfig, PolicyNet};
#[cfg(feature = "train")]
pub use train::{EvalResult, LogPoint, Progress, TrainConfig, Trainer};
