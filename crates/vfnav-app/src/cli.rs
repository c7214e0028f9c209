//! Command-line definitions (clap) and dispatch.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// vfnav: visual floor-plan-based point-goal navigation.
#[derive(Debug, Parser)]
#[command(name = "vfnav", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Import a floor plan from another format into `vfnav-floorplan/1` JSON.
    #[command(subcommand)]
    Import(ImportCmd),
    /// Draw a floor plan (rooms tinted, walls, doors, windows) to PNG.
    RenderPlan {
        /// The plan (`vfnav-floorplan/1` JSON).
        plan: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Scale, pixels per metre.
        #[arg(long, default_value_t = 40.0)]
        px_per_m: f64,
    },
    /// Report libtorch's version and device, run a TorchScript round trip, list committed models.
    Doctor,
}

/// `vfnav import …`.
#[derive(Debug, Subcommand)]
pub enum ImportCmd {
    /// An R2V annotation file (`x1 y1 x2 y2 category d1 d2` per line, pixels).
    R2v {
        /// The annotation file.
        input: PathBuf,
        /// The plan to write.
        #[arg(long)]
        out: PathBuf,
        /// Metres per pixel (default: estimated from the plan's door widths).
        #[arg(long)]
        m_per_px: Option<f64>,
        /// The plan's name (default: the input's relative path without extension).
        #[arg(long)]
        name: Option<String>,
    },
}

/// Runs one parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Import(ImportCmd::R2v { input, out, m_per_px, name }) => {
            crate::plan_cmds::import_r2v(&input, &out, m_per_px, name)
        }
        Command::RenderPlan { plan, out, px_per_m } => crate::plan_cmds::render_plan(&plan, &out, px_per_m),
        Command::Doctor => crate::doctor::run(),
    }
}
