//! The vfnav simulator, standing in for the paper's Unity houses (§5.1): furnished scenes,
//! procedural houses, a 2.5D panoramic and forward renderer, a robot with actuation and odometry
//! noise that stops at contact, episodes, geodesic distances, and an environment API for learning.
//!
//! ```
//! use std::sync::Arc;
//! use vfnav_sim::{Action, Env, EnvConfig, EpisodeParams, HouseParams, World, generate_house, sample_episode};
//!
//! let plan = generate_house(&HouseParams::default(), 1_000_000)?; // an evaluation seed
//! let world = Arc::new(World::furnished(&plan, 0)?);
//! let episode = sample_episode(&world, 0, 0, &EpisodeParams::evaluation())?;
//! let mut env = Env::new(world, EnvConfig::default(), 0);
//! let obs = env.reset(episode)?;
//! assert_eq!(obs.panorama.as_ref().map(|p| (p.width, p.height)), Some((256, 64)));
//! let step = env.step(Action::Forward)?;
//! assert!(!step.done);
//! # Ok::<(), vfnav_sim::SimError>(())
//! ```

mod env;
mod error;
mod furnish;
mod house;
mod navgrid;
mod office;
pub mod photo;
mod render;
mod robot;
mod scene;

pub use env::{
    BatchEnv, Env, EnvConfig, Episode, EpisodeParams, Observation, StepResult, World, sample_episode,
};
pub use error::{Result, SimError};
pub use furnish::{
    BUILDING_AREA_M2, BUILDING_ROOMS, FurnishParams, FurnishStyle, OFFICE_FLOOR_ROOMS, OFFICE_LABELS, furnish,
};
pub use house::{EVAL_SEEDS, HouseParams, TRAIN_SEEDS, generate_house};
pub use navgrid::{DistanceField, NavGrid, NavParams};
pub use office::{OfficeParams, generate_office};
pub use render::{CameraParams, FloorPattern, Image, Photometric, Projection, Realism, Renderer, save_png};
pub use robot::{Action, Motion, Odometry, Pose, RobotParams, step, wrap_angle};
pub use scene::{
    FURNITURE_MARGIN_M, Furniture, FurnitureKind, Look, Materials, Rgb, SCENE_FORMAT, Scene, Shape, Texture,
    draw_furniture,
};
pub use vfnav_core::stable_hash;
