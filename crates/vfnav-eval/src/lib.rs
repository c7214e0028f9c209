//! vfnav's evaluation over the simulator. [`episode::run_episode_with`] drives one
//! [`vfnav_nav::Navigator`] through a simulated building, feeding it the simulator's panoramas,
//! forward images and noisy odometry and scoring what it does; [`eval`] runs the navigation
//! benchmark over many plans (sharded across machines, resumable after an interruption, with a
//! picture and trajectory per episode), [`loc_eval`] scores localization alone along expert
//! trajectories, and [`merge`] joins shards. The protocol is `docs/PROTOCOL.md`'s.
//!
//! ```no_run
//! use std::path::PathBuf;
//! use vfnav_eval::{EvalJob, config::RunConfig, eval, summary_line};
//! use vfnav_nav::{Init, Method};
//!
//! let job = EvalJob {
//!     plans: vec![PathBuf::from("fixtures/plans/houses")],
//!     method: Method::Vfnav,
//!     episodes_per_plan: 2,
//!     seed: 0,
//!     out: PathBuf::from("out/results.json"),
//!     models: vfnav_models::default_models_dir(),
//!     init: Init::Known,
//!     shard: None,
//!     plots: None,
//!     batch: 1,
//!     max_steps: 500,
//!     max_steps_per_m: None,
//!     min_geodesic_m: None,
//!     shut_door: false,
//!     kidnap: false,
//!     perturb: vfnav_eval::Perturbation::None,
//!     config: RunConfig::default(),
//! };
//! let results = eval(&job)?;
//! println!("{}", summary_line(&results));
//! # Ok::<(), anyhow::Error>(())
//! ```
#![allow(clippy::print_stdout)]

pub mod config;
pub mod episode;
pub mod files;
mod loc_eval;
mod nav_eval;
mod navigate;
pub mod perturb;
pub mod plot;
pub mod replay;
pub mod robustness;
mod work;

pub use files::{collect_plans, ensure_parent, read_plan, write_atomic};
pub use loc_eval::{LocJob, LocMethod, LocResults, loc_eval, loc_out};
pub use nav_eval::{
    DEFAULT_BATCH, EvalJob, EvalOptions, EvalSettings, MAX_BATCH, episode_caption, episode_env_seed, eval,
    merge, parse_shard, step_budget, summary_line, trajectory_csv,
};
pub use navigate::{NavigateJob, Navigated, navigate};
pub use perturb::Perturbation;
pub use robustness::{RobustnessJob, RowResult, RowSpec, robustness, row_line, rows};
