//! The library behind the `vfnav` command: each subcommand is a function here, so that tests and
//! other programs can call them; `main.rs` only parses and reports.
//!
//! ```no_run
//! use clap::Parser;
//! let cli = vfnav_app::cli::Cli::parse_from(["vfnav", "render-plan", "plan.json", "--out", "plan.png"]);
//! vfnav_app::cli::run(cli)?;
//! # Ok::<(), anyhow::Error>(())
//! ```
#![allow(clippy::print_stdout)]

pub mod cli;
pub mod demo_cmds;
pub mod doctor;
pub mod import_cmds;
pub mod photo_cmds;
pub mod photo_eval;
pub mod plan_cmds;
pub mod report_cmds;
pub mod sim_cmds;
pub mod topo_cmds;
pub mod train_cmds;
