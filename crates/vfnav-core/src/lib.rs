//! The vocabulary every vfnav module speaks: a [`Pose`] in the plan, the robot's [`Odometry`]
//! (Eq. 7), the four [`Action`]s, an RGB [`Image`], the goal in the robot's frame
//! ([`PolarGoal`]) and the interface of a control module ([`Controller`]).
//!
//! It depends on no other vfnav crate, so the simulator, the networks and a robot program can
//! all use these types without pulling in each other.
//!
//! ```
//! use vfnav_core::{Action, Odometry, PolarGoal, Pose};
//!
//! let start = Pose { x: 1.0, y: 2.0, yaw: 0.0 };
//! let moved = Odometry { d: 0.25, theta: 0.0, alpha: 0.0 }.apply(start);
//! assert!((moved.x - 1.25).abs() < 1e-12);
//! let goal = PolarGoal::from_pose(moved, [1.25, 3.0]);
//! assert!((goal.phi_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! assert_eq!(Action::from_index(1), Some(Action::Forward));
//! ```

mod control;
mod hash;
mod image;
mod pose;

pub use control::{ControlInput, Controller, ModuleError};
pub use hash::stable_hash;
pub use image::Image;
pub use pose::{Action, Odometry, Point, PolarGoal, Pose, wrap_angle};
