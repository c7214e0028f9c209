//! The VF-Nav navigator as a library, free of the simulator and of libtorch.
//!
//! Each module of the paper is a trait: the image branch ([`ImageDescriber`]), the pose source
//! ([`PoseSource`]: the attractor networks, matching, dead reckoning or the true pose, all in
//! [`localize`]), the goal planner ([`GoalPlanner`]: Algorithm 1 and the grid baselines in
//! [`planners`]) and the controller ([`vfnav_core::Controller`]). A [`Navigator`] runs any set
//! of them: observation (panorama, forward image, odometry) in, action, pose estimate and
//! short-term goal out. The simulator's episode loop and a robot program call the same API.
//!
//! ```
//! use vfnav_core::{Action, ControlInput, Controller, Image, ModuleError, Odometry, Pose};
//! use vfnav_floorplan::{FloorPlan, Wall};
//! use vfnav_nav::{DirectGoal, Modules, NavOptions, Navigator, Observation, TruePose};
//!
//! /// Drives forward until told to stop: a stand-in for the learned policy.
//! struct Forward;
//! impl Controller for Forward {
//!     fn reset(&mut self) {}
//!     fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
//!         Ok(if input.goal.rho_m < 0.3 { Action::Stop } else { Action::Forward })
//!     }
//! }
//!
//! let modules = Modules {
//!     describer: None,
//!     pose: Box::new(TruePose),
//!     planner: Box::new(DirectGoal::default()),
//!     controller: Box::new(Forward),
//! };
//! let mut nav = Navigator::new(modules, [2.0, 0.0], Pose::default(), &NavOptions::default());
//! let image = Image::new(64, 64);
//! let mut pose = Pose::default();
//! let mut odometry = Odometry::default();
//! for _ in 0..20 {
//!     let obs = Observation { panorama: None, forward: Some(&image), odometry, collided: false, truth: Some(pose) };
//!     let d = nav.step(&obs)?;
//!     if d.action == Action::Stop {
//!         break;
//!     }
//!     odometry = Odometry { d: 0.25, theta: 0.0, alpha: 0.0 }; // what the wheels report
//!     pose = odometry.apply(pose);
//! }
//! assert!((pose.x - 1.75).abs() < 1e-9);
//! # Ok::<(), vfnav_nav::NavError>(())
//! ```

pub mod doors;
mod error;
pub mod localize;
mod map;
mod methods;
mod modules;
mod navigator;
pub mod planners;
mod times;
pub mod unstick;

pub use doors::DoorCheckParams;
pub use error::{NavError, Result};
pub use localize::{Init, MapLocalizer, PATH_STEPS, RelocParams, TruePose};
pub use map::{
    DOOR_VIEW_GAP_M, DOOR_VIEW_RADIUS_M, DOOR_VIEW_READ_M, DOOR_VIEW_STRIDE, DoorLook, GRID_RES_M, NavMap,
    ROBOT_RADIUS_M, SIGHT_END_M,
};
pub use methods::{Localization, Method, Planning, goal_planner, pose_source};
pub use modules::{
    Feedback, GoalPlanner, GoalStep, ImageDescriber, LocSnapshot, PoseInput, PoseSource, StopRule,
};
pub use navigator::{
    ARRIVE_M, CROSS_M, Decision, EXPLORE_AHEAD_M, Modules, NavOptions, Navigator, Observation,
    REPLAN_OFF_PATH,
};
pub use planners::{AstarPlanner, DirectGoal, DstarPlanner, LOOKAHEAD_M, TopoPlanner, WaypointParams};
pub use times::StepTimes;
pub use unstick::UnstickParams;
