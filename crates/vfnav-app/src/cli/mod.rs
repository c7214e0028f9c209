//! Command-line definitions (clap) and dispatch.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

mod args;
pub use args::{
    BenchCmd, BenchPlanArgs, EvalArgs, ExportCmd, FurnishStyleArg, ImportCmd, ImportIo, LocEvalArgs,
    NavigateArgs, OutlineArgs, RobustnessArgs, ZindLayoutArg,
};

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
    /// Run one navigation episode on your own plan, from a start to a goal you choose, with the
    /// committed models: writes trajectory.png, steps.csv (true pose, estimate, odometry per step)
    /// and results.json into --out.
    Navigate(NavigateArgs),
    /// Export a floor plan into another format.
    #[command(subcommand)]
    Export(ExportCmd),
    /// Draw a floor plan (rooms tinted, walls, doors, windows; furniture with --scene) to PNG.
    RenderPlan {
        /// The plan (`vfnav-floorplan/1` JSON); ignored with --scene.
        plan: Option<PathBuf>,
        /// A scene (`vfnav-scene/1`): draw its plan and furniture.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Scale, pixels per metre.
        #[arg(long, default_value_t = 40.0)]
        px_per_m: f64,
    },
    /// Write procedural houses (seeds SEED..SEED+COUNT) as plans.
    GenerateHouses {
        /// How many.
        #[arg(long)]
        count: usize,
        /// First seed (training range 0..1000000, evaluation 1000000..2000000).
        #[arg(long)]
        seed: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Generate office floors (30–100 m, corridors, rows of identical offices) as `vfnav-floorplan/1` files.
    GenerateBuildings {
        /// How many.
        #[arg(long)]
        count: usize,
        /// First seed (training range 0..1000000, evaluation 1000000..2000000).
        #[arg(long)]
        seed: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Most rooms a floor may have (20 ..= 200; the benchmark's floors: 80).
        #[arg(long, default_value_t = 80)]
        max_rooms: usize,
        /// Largest side of a floor, metres (55 ..= 200; the benchmark's floors: 100).
        #[arg(long, default_value_t = 100.0)]
        max_extent_m: f64,
    },
    /// Furnish a plan: furniture and materials from a seed, written as a `vfnav-scene/1` file.
    Furnish {
        /// The plan.
        plan: PathBuf,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Pieces per 10 m².
        #[arg(long, default_value_t = 1.2)]
        density: f64,
        /// Home or office furniture (`auto`: office furniture on plans with 8 rooms or more
        /// labelled office, open_plan or lobby, as `generate-buildings` writes them, or with 20
        /// rooms or more, or 600 m² of floor or more).
        #[arg(long, value_enum, default_value_t = FurnishStyleArg::Auto)]
        style: FurnishStyleArg,
        /// The scene to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Render the panorama (and the forward view) at a pose.
    Render {
        /// A plan, furnished from --seed.
        #[arg(long, conflicts_with = "scene")]
        plan: Option<PathBuf>,
        /// A scene.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Furnishing seed with --plan.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// X,Y,YAW_DEG.
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Panorama PNG.
        #[arg(long)]
        out: PathBuf,
        /// Forward view PNG (64 × 64, 90°).
        #[arg(long)]
        forward: Option<PathBuf>,
        /// Panorama width.
        #[arg(long, default_value_t = 256)]
        width: usize,
        /// Panorama height.
        #[arg(long, default_value_t = 64)]
        height: usize,
    },
    /// Train the control module (resumes from OUT.ckpt/), export TorchScript, report and curve.
    TrainPolicy {
        /// The model to write (TorchScript), e.g. fixtures/models/policy.pt.
        #[arg(long)]
        out: PathBuf,
        /// Configuration.
        #[arg(long, value_enum, default_value_t = crate::train_cmds::TrainPreset::Default)]
        preset: crate::train_cmds::TrainPreset,
        /// Override the DAgger warm-start steps.
        #[arg(long)]
        bc_steps: Option<u64>,
        /// Override the PPO steps.
        #[arg(long)]
        ppo_steps: Option<u64>,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Checkpoint folder (default: OUT.ckpt/ beside the model).
        #[arg(long)]
        ckpt: Option<PathBuf>,
        /// Share of training goals at door centres (the navigator's short-term goals), 0–1; a
        /// run can be continued with another share (default: the preset's, 0).
        #[arg(long)]
        door_goals: Option<f64>,
        /// Let PPO's learning rate fall linearly from --lr (the preset's 2.5e-4) to this rate at
        /// the last PPO step, from where it is first given (a continuation may give it).
        #[arg(long)]
        lr_final: Option<f64>,
        /// PPO's learning rate (default: the preset's, 2.5e-4); with a new --lr-final, the decay
        /// starts from it. A continuation may change it.
        #[arg(long)]
        lr: Option<f64>,
        /// Environments per PPO update (default: the preset's, 8 for the default); a continuation
        /// may change it (each update then collects envs × 64 steps).
        #[arg(long)]
        envs: Option<usize>,
        /// LSTM hidden size (default: the preset's, 256 for the default).
        #[arg(long)]
        hidden: Option<i64>,
        /// Start from the checkpoint in this folder of a run with a narrower LSTM (the same
        /// configuration otherwise), its LSTM widened to --hidden without changing what the
        /// network does, its learning curve carried on; the folder is only read. Ignored when
        /// the run's own checkpoint exists (the widened run then resumes).
        #[arg(long)]
        widen_from: Option<PathBuf>,
    },
    /// Train the image and map encoders (triplet loss), export TorchScript, evaluate matching.
    TrainDescriptors {
        /// Folder for image_encoder.pt, map_encoder.pt, descriptor.json and the report.
        #[arg(long, default_value = "fixtures/models")]
        out_dir: PathBuf,
        /// Optimizer steps (default: 16,000 for the default preset, 8,000 for the others).
        #[arg(long)]
        steps: Option<usize>,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Checkpoint folder (default OUT_DIR/descriptor.ckpt).
        #[arg(long)]
        ckpt: Option<PathBuf>,
        /// A tiny run that proves the code path.
        #[arg(long)]
        smoke: bool,
        /// Encoder sizes: the committed CPU-sized ones, or the paper's ResNet-50 (for a GPU).
        #[arg(long, value_enum, default_value_t = crate::train_cmds::EncoderPreset::Default)]
        preset: crate::train_cmds::EncoderPreset,
    },
    /// Where in a floor plan an equirectangular panorama (2:1, JPEG or PNG, as 360° cameras write
    /// it: column c looks at bearing 360°·c/W clockwise from the heading in a plan drawn y up;
    /// --columns for others) was taken: the best pose and the next ones (docs/LAYOUT.md).
    Localize {
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// The panorama.
        #[arg(long)]
        image: PathBuf,
        /// The camera's height above the floor, metres.
        #[arg(long)]
        camera_height_m: f64,
        /// The ceiling's height, metres (default: the plan's `ceiling_m`, else the best fit of
        /// 2.2–3.2 m found by matching).
        #[arg(long)]
        ceiling_m: Option<f64>,
        /// Next-best distinct poses (at least 0.5 m apart) to list after the best.
        #[arg(long, default_value_t = 4)]
        top: usize,
        /// A picture of the fit over the plan with the poses marked.
        #[arg(long)]
        png: Option<PathBuf>,
        /// One JSON object: x_m, y_m, yaw_deg, score, top.
        #[arg(long)]
        json: bool,
        /// Match the likelihood head's distributions (a model trained with `--bins`) rather than
        /// the regressed boundaries.
        #[arg(long)]
        likelihood: bool,
        /// Which way the panorama's bearing turns with its columns, seen from above in the plan:
        /// `cw` for an ordinary photo in a plan drawn y up (every importer's), `ccw` for the
        /// simulator's renders or a plan drawn y down, `either` to match both (docs/LAYOUT.md).
        #[arg(long, value_enum, default_value_t = Columns::Cw)]
        columns: Columns,
        /// Models folder (layout.pt)
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
    },
    /// The layout network on real photographs of single rooms and on the simulator's render of
    /// the same rooms (a folder of NAME.json + photo; docs/LAYOUT.md).
    RealRooms {
        /// The folder.
        dir: PathBuf,
        /// Per-room results and medians (JSON).
        #[arg(long)]
        out: Option<PathBuf>,
        /// A folder for one picture per room: the photo and the simulator's render with the true
        /// and the predicted boundaries.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Which rooms: the validation homes, the benchmark homes, or all (docs/LAYOUT.md).
        #[arg(long, value_enum, default_value_t = crate::photo_cmds::RoomSet::All)]
        rooms: crate::photo_cmds::RoomSet,
        /// Weight of the ceiling boundary against the floor boundary in the match.
        #[arg(long, default_value_t = vfnav_layout::CEILING_WEIGHT)]
        ceiling_weight: f32,
        /// Match the likelihood head's distributions (a model trained with `--bins`) rather than
        /// the regressed boundaries.
        #[arg(long)]
        likelihood: bool,
        /// The likelihood match's cap of a column's cost, ln(p_max / p).
        #[arg(long, default_value_t = vfnav_layout::LIKELIHOOD_CAP)]
        likelihood_cap: f32,
        /// The likelihood match's blur of the distribution, bins.
        #[arg(long, default_value_t = vfnav_layout::LIKELIHOOD_BLUR)]
        likelihood_blur: f32,
        /// With the ceiling estimated (the photo's `unknown ceiling` columns): this many ceiling
        /// heights of 2.2–3.2 m are each matched and the best-fitting kept (0: estimated from the
        /// boundaries' ratio).
        #[arg(long, default_value_t = vfnav_layout::CEILING_SEARCH_STEPS)]
        ceiling_search_steps: usize,
        /// Keep the best poses on the plan's 0.1 m cells and 2.8° headings (no finer look round
        /// them).
        #[arg(long)]
        no_refine: bool,
        /// Which way the photos' bearing is taken to turn with their columns (docs/LAYOUT.md;
        /// the real-rooms labels are drawn y down, so their photos turn counter-clockwise).
        #[arg(long, value_enum, default_value_t = Columns::Ccw)]
        columns: Columns,
        /// Models folder (layout.pt)
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
    },
    /// `vfnav localize` on photo-like renders at random places of whole plans (the simulator's
    /// stand-in for a real home's photographs): recall at 0.5 and 1 m, the room found, the
    /// ceiling estimated (docs/LAYOUT.md, "Whole plans").
    PhotoEval {
        /// Plan files or folders.
        #[arg(long, required = true, num_args = 1..)]
        plans: Vec<PathBuf>,
        /// Photos per plan.
        #[arg(long, default_value_t = 8)]
        per_plan: usize,
        /// The camera's height above the floor, metres.
        #[arg(long, default_value_t = 1.435)]
        camera_height_m: f64,
        /// The range each plan's ceiling is drawn from, metres: LO,HI.
        #[arg(long, value_delimiter = ',', default_values_t = [2.2, 2.6])]
        ceiling_range: Vec<f64>,
        /// Tell the localizer the true ceiling (else it estimates it from the panorama, as
        /// `vfnav localize` without `--ceiling-m`).
        #[arg(long)]
        tell_ceiling: bool,
        /// Furniture density (0: a vacant home, 1: the benchmark's furnishing).
        #[arg(long, default_value_t = 0.0)]
        furniture_density: f64,
        /// Camera tilt (roll and pitch) of up to this many degrees, with random exposure, white
        /// balance, noise, blur, vignetting and seams.
        #[arg(long, default_value_t = 2.0)]
        tilt_deg: f32,
        /// Clean renders: no camera effects and no tilt.
        #[arg(long)]
        clean: bool,
        /// Poses listed besides the best (recall among them is reported too).
        #[arg(long, default_value_t = 4)]
        top: usize,
        /// Seed of the scenes, places and effects.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Weight of the ceiling boundary against the floor boundary in the match.
        #[arg(long, default_value_t = vfnav_layout::CEILING_WEIGHT)]
        ceiling_weight: f32,
        /// Without the ceiling given: this many ceiling heights of 2.2–3.2 m are each matched and
        /// the best-fitting kept (0: estimated from the boundaries' ratio).
        #[arg(long, default_value_t = vfnav_layout::CEILING_SEARCH_STEPS)]
        ceiling_search_steps: usize,
        /// Keep the best poses on the plan's 0.1 m cells and 2.8° headings (no finer look round
        /// them).
        #[arg(long)]
        no_refine: bool,
        /// Which way the photos' bearing is taken to turn with their columns (docs/LAYOUT.md).
        #[arg(long, value_enum, default_value_t = Columns::Cw)]
        columns: Columns,
        /// Keep the renders as the simulator draws them (bearing counter-clockwise with the
        /// columns) rather than flipped left to right into an ordinary camera's photo.
        #[arg(long)]
        photos_ccw: bool,
        /// A real-rooms folder (docs/LAYOUT.md): render nothing; give each place's exact layout
        /// the errors the layout network makes on one of its photos (per column, turned at
        /// random), to see how real photos' errors fare in whole plans.
        #[arg(long)]
        real_errors: Option<PathBuf>,
        /// Which photos of `--real-errors`: the validation homes, the benchmark homes, or all.
        #[arg(long, value_enum, default_value_t = crate::photo_cmds::RoomSet::Validation)]
        rooms: crate::photo_cmds::RoomSet,
        /// Per-photo results and the summary (JSON).
        #[arg(long)]
        out: Option<PathBuf>,
        /// A folder for one picture per plan: where each photo was taken and where it was placed.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Models folder (layout.pt)
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
    },
    /// Train the layout network (per-column floor and ceiling boundaries of a panorama, for
    /// photographs: docs/LAYOUT.md); resumable.
    TrainLayout {
        /// The model to write (TorchScript, with its .json sidecar).
        #[arg(long, default_value = "fixtures/models/layout.pt")]
        out: PathBuf,
        /// Optimizer steps in all.
        #[arg(long)]
        steps: Option<usize>,
        /// Stop (and export) after this many minutes of this invocation; run again to go on.
        #[arg(long)]
        minutes: Option<f64>,
        /// Checkpoint folder (default OUT.ckpt).
        #[arg(long)]
        ckpt: Option<PathBuf>,
        /// Start a new run from another run's weights (a checkpoint's `layout.ot`).
        #[arg(long)]
        init_from: Option<PathBuf>,
        /// Share of training panoramas with clutter painted in (furniture, pictures, rugs,
        /// lights, the tripod's patch, colour changes; docs/LAYOUT.md).
        #[arg(long, default_value_t = 0.0)]
        clutter: f64,
        /// Paint no furniture pieces over the floor boundary (the rest of the clutter stays).
        #[arg(long)]
        no_furniture_clutter: bool,
        /// Fittings in the photo-like looks: skirting boards (white, wood or dark, 5–15 cm),
        /// hinged door leaves in half the open doors, JPEG compression in half the panoramas.
        #[arg(long)]
        fittings: bool,
        /// Dilations of residual context blocks along the columns (e.g. `2,4,8`); none by default.
        #[arg(long, value_delimiter = ',')]
        context: Vec<i64>,
        /// Elevation bins per boundary of a likelihood head beside the regressed boundaries
        /// (docs/LAYOUT.md); 0, the default, trains none.
        #[arg(long, default_value_t = 0)]
        bins: i64,
        /// Write 16 training panoramas with their labels into this folder (as pictures) and
        /// stop: what the network is trained on.
        #[arg(long)]
        examples: Option<PathBuf>,
        /// Measure the layout.pt of this models folder on the validation houses as this
        /// command's options render them (with or without --fittings, --clutter) and stop:
        /// one model against another run's validation.
        #[arg(long)]
        validate: Option<PathBuf>,
        /// Write as --out the network whose boundaries are the mean of these runs' (checkpoint
        /// folders, `OUT.ckpt`, comma-separated) and stop: trains nothing.
        #[arg(long, value_delimiter = ',')]
        average_of: Vec<PathBuf>,
        /// A tiny run that proves the code path.
        #[arg(long)]
        smoke: bool,
    },
    /// Build the topological graph of a plan (rooms, doors): JSON, and a picture with --png.
    Topo {
        /// The plan.
        plan: PathBuf,
        /// The graph to write (`vfnav-topo/1` JSON).
        #[arg(long)]
        out: PathBuf,
        /// A picture of the graph over the plan.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Plan a path between two points of a plan: door sequence (topo) or A* on the plan's grid.
    PlanPath {
        /// The plan.
        plan: PathBuf,
        /// Start X,Y (metres).
        #[arg(long, allow_hyphen_values = true)]
        from: String,
        /// Goal X,Y (metres).
        #[arg(long, allow_hyphen_values = true)]
        to: String,
        /// Method.
        #[arg(long, value_enum, default_value_t = crate::topo_cmds::PathMethod::Topo)]
        method: crate::topo_cmds::PathMethod,
        /// A picture of the path.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Evaluate a navigation method on plans (docs/PROTOCOL.md): results.json with SR, SPL, SoftSPL, d_G,
    /// localization, and every episode. Resumable; shardable.
    Eval(EvalArgs),
    /// The benchmark's plans under one factor at a time (noise, a wrong map, a shut door,
    /// furniture, camera effects, a kidnap, an unknown start): one results file per factor, a
    /// table, and a picture of success, SPL and localization against the factors.
    Robustness(RobustnessArgs),
    /// One self-contained HTML page replaying an episode (from `vfnav navigate --out DIR` or
    /// `vfnav eval --plots DIR`): the plan, a slider and a play button over the steps, truth,
    /// estimate, odometry, the topological path, the cameras, the score map and the activity.
    Replay {
        /// A navigate folder, a plots folder (with --episode when it holds several), or a
        /// `*.replay.json` file.
        input: PathBuf,
        /// Which episode of a plots folder (its file name without `.replay.json`, as
        /// `vfnav-house-1000003-004`).
        #[arg(long)]
        episode: Option<String>,
        /// The page to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate a localization method along shortest-path trajectories (Table 3).
    LocEval(LocEvalArgs),
    /// Merge the results.json of shards (`eval --shard I/N`) into one.
    Merge {
        /// The shards' results.
        inputs: Vec<PathBuf>,
        /// The merged results.json.
        #[arg(long)]
        out: PathBuf,
    },
    /// One navigation episode on a real plan with the committed models: metrics and a picture.
    Demo {
        /// A plan (default: the committed R2V apartment of the demo).
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Models folder
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Seed (furnishing and episode).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Method.
        #[arg(long, value_enum, default_value_t = vfnav_nav::Method::Vfnav)]
        method: vfnav_nav::Method,
    },
    /// The paper's Tables 1–3 (markdown) from a folder of nav-<set>-<method>.json and
    /// loc-<method>.json results, beside the paper's figures.
    Tables {
        /// The folder.
        dir: PathBuf,
        /// Write the markdown here instead of printing it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Figures like the paper's Fig. 6 (one episode, every method) and Fig. 7 (truth, CANN,
    /// odometry).
    Figure {
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// Episode index.
        #[arg(long, default_value_t = 0)]
        episode: u64,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Models folder
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the training curves again (policy_curve.png, descriptor_curve.png) from the training
    /// reports in a models folder, with the current drawing (keys, scale)
    Curves {
        /// Models folder (policy_report.json, descriptor_report.json)
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// Output folder (default: the models folder)
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// List or clear the cache of map descriptors and layout rays (kept under `$VFNAV_CACHE_MAX_GB`,
    /// default 4 GB, oldest removed first).
    Cache {
        /// Remove every cache file.
        #[arg(long)]
        clear: bool,
        /// The cache folder (default `$VFNAV_CACHE`, else `~/.cache/vfnav/map-descriptors`).
        #[arg(long)]
        dir: Option<PathBuf>,
    },
    /// Report libtorch's version and device, run a TorchScript round trip, load and run every model.
    Doctor {
        /// Models folder (default `$VFNAV_MODELS`, else `fixtures/models`).
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
    },
}

/// One line for an error and its causes, `outer: cause: root cause`, leaving out a cause whose
/// text its outer message already shows (our error types print their I/O cause themselves).
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Runs one parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Import(cmd) => crate::import_cmds::run(cmd),
        Command::Export(ExportCmd::RosMap { plan, out, res_m }) => {
            crate::plan_cmds::export_ros_map(&plan, &out, res_m)
        }
        Command::RenderPlan { plan, scene, out, px_per_m } => {
            crate::plan_cmds::render_plan(plan.as_deref(), scene.as_deref(), &out, px_per_m)
        }
        Command::GenerateHouses { count, seed, out } => crate::sim_cmds::generate_houses(count, seed, &out),
        Command::GenerateBuildings { count, seed, out, max_rooms, max_extent_m } => {
            crate::sim_cmds::generate_buildings(count, seed, &out, max_rooms, max_extent_m)
        }
        Command::Furnish { plan, seed, density, style, out } => {
            crate::sim_cmds::furnish_cmd(&plan, seed, density, style.into(), &out)
        }
        Command::Render { plan, scene, seed, pose, out, forward, width, height } => {
            let pose = crate::sim_cmds::parse_pose(&pose)?;
            let scene = crate::sim_cmds::load_scene(plan.as_deref(), scene.as_deref(), seed)?;
            crate::sim_cmds::render(scene, pose, (width, height), &out, forward)
        }
        Command::TrainPolicy {
            out,
            preset,
            bc_steps,
            ppo_steps,
            seed,
            ckpt,
            door_goals,
            lr_final,
            lr,
            envs,
            hidden,
            widen_from,
        } => crate::train_cmds::train_policy(
            &out,
            preset,
            crate::train_cmds::Overrides { bc_steps, ppo_steps, door_goals, lr_final, lr, envs, hidden },
            seed,
            ckpt,
            widen_from.as_deref(),
        ),
        Command::TrainDescriptors { out_dir, steps, seed, ckpt, smoke, preset } => {
            crate::train_cmds::train_descriptors(&out_dir, steps, seed, ckpt, smoke, preset)
        }
        Command::Localize {
            plan,
            image,
            camera_height_m,
            ceiling_m,
            top,
            png,
            json,
            likelihood,
            columns,
            models,
        } => {
            let matching =
                vfnav_layout::MatchParams { likelihood, columns: columns.into(), ..Default::default() };
            crate::photo_cmds::localize(
                &plan,
                &image,
                camera_height_m,
                ceiling_m,
                top,
                png.as_deref(),
                json,
                matching,
                &models,
            )
        }
        Command::RealRooms {
            dir,
            out,
            png,
            rooms,
            ceiling_weight,
            likelihood,
            likelihood_cap,
            likelihood_blur,
            ceiling_search_steps,
            no_refine,
            columns,
            models,
        } => {
            let matching = vfnav_layout::MatchParams {
                ceiling_weight,
                likelihood,
                likelihood_cap,
                likelihood_blur,
                ceiling_search_steps,
                refine: !no_refine,
                columns: columns.into(),
                ..Default::default()
            };
            let opts = crate::photo_cmds::RealRoomsOptions { png_dir: png, set: rooms, matching };
            let rows = crate::photo_cmds::real_rooms(&dir, &models, out.as_deref(), &opts)?;
            println!(
                "| room | area m² | floor boundary ° | ceiling boundary ° | distance error | distance bias, floor / ceiling | photo error m | heading error ° | simulator error m | chance m |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|");
            for r in &rows {
                println!(
                    "| {} | {:.1} | {:.1} | {:.1} | {:.0} % | {:+.0} % / {:+.0} % | {:.2} | {:.0} | {:.2} | {:.2} |",
                    &r.name[..r.name.len().min(20)],
                    r.area_m2,
                    r.floor_boundary_deg,
                    r.ceiling_boundary_deg,
                    100.0 * r.floor_distance_rel,
                    100.0 * r.floor_distance_bias,
                    100.0 * r.ceiling_distance_bias,
                    r.photo_error_m,
                    r.photo_yaw_deg,
                    r.sim_error_m,
                    r.chance_m
                );
            }
            println!("{}", crate::photo_cmds::summarize(&rows));
            if let Some(o) = &out {
                println!("wrote {}", o.display());
            }
            Ok(())
        }
        Command::PhotoEval {
            plans,
            per_plan,
            camera_height_m,
            ceiling_range,
            tell_ceiling,
            furniture_density,
            tilt_deg,
            clean,
            top,
            seed,
            ceiling_weight,
            ceiling_search_steps,
            no_refine,
            columns,
            photos_ccw,
            real_errors,
            rooms,
            out,
            png,
            models,
        } => {
            let matching = vfnav_layout::MatchParams {
                ceiling_weight,
                ceiling_search_steps,
                refine: !no_refine,
                columns: columns.into(),
                ..Default::default()
            };
            if !(ceiling_weight.is_finite() && ceiling_weight >= 0.0) {
                anyhow::bail!("--ceiling-weight {ceiling_weight}: give a weight of 0 or more");
            }
            let mut opts = crate::photo_eval::PhotoEvalOptions {
                per_plan,
                camera_height_m,
                ceiling_range_m: match ceiling_range[..] {
                    [lo, hi] => [lo, hi],
                    _ => anyhow::bail!("--ceiling-range: give two heights, LO,HI (metres)"),
                },
                tell_ceiling,
                furniture_density,
                effects_tilt_deg: (!clean).then_some(tilt_deg),
                top,
                seed,
                png_dir: png,
                photos_cw: !photos_ccw,
                matching,
                real_errors: Vec::new(),
            };
            opts.validate()?;
            vfnav_models::set_threads(1);
            let loc = vfnav_layout::PhotoLocalizer::new(
                crate::photo_cmds::layout_model(&models)?,
                Some(vfnav_descriptor::cache::default_cache_dir()),
            )
            .with_params(matching);
            if let Some(dir) = &real_errors {
                opts.real_errors = crate::photo_cmds::real_error_profiles(dir, rooms, &loc)?;
                println!(
                    "errors of {} real photos ({rooms:?} homes of {})",
                    opts.real_errors.len(),
                    dir.display()
                );
            }
            let (rows, s) = crate::photo_eval::photo_eval(&plans, &loc, &opts, out.as_deref())?;
            println!(
                "| plan | photos | within 0.5 m | within 1 m | within 1 m among the best {} | in the right room | median error m |",
                top + 1
            );
            println!("|---|---|---|---|---|---|---|");
            let mut names: Vec<&str> = rows.iter().map(|r| r.plan.as_str()).collect();
            names.dedup();
            for n in names {
                let part: Vec<_> = rows.iter().filter(|r| r.plan == n).cloned().collect();
                let p = crate::photo_eval::summarize(&part);
                println!(
                    "| {n} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                    p.photos, p.recall_0_5m, p.recall_1m, p.recall_1m_top, p.same_room, p.median_error_m
                );
            }
            println!(
                "| **all** | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} |",
                s.photos, s.recall_0_5m, s.recall_1m, s.recall_1m_top, s.same_room, s.median_error_m
            );
            println!(
                "within 1 m and 30°: {:.3}; a random place within 1 m: {:.3}",
                s.recall_1m_30deg, s.chance_1m
            );
            if let Some(o) = &out {
                println!("wrote {}", o.display());
            }
            Ok(())
        }
        Command::TrainLayout { out, average_of, validate: None, examples: None, .. }
            if !average_of.is_empty() =>
        {
            crate::photo_cmds::average_layout(&average_of, &out)
        }
        Command::TrainLayout { validate: Some(models), clutter, no_furniture_clutter, fittings, .. } => {
            let cfg = crate::train_cmds::layout_looks(clutter, !no_furniture_clutter, fittings)?;
            vfnav_models::set_threads(1);
            let model = crate::photo_cmds::layout_model(&models)?;
            let (f, c) = vfnav_layout::train::validation_errors(&model, &cfg)?;
            println!(
                "{}: median boundary error on the validation houses (fittings {}, clutter {clutter}): floor {f:.2}°, ceiling {c:.2}°",
                models.join("layout.pt").display(),
                if fittings { "on" } else { "off" }
            );
            Ok(())
        }
        Command::TrainLayout { examples: Some(dir), clutter, no_furniture_clutter, fittings, .. } => {
            let cfg = crate::train_cmds::layout_looks(clutter, !no_furniture_clutter, fittings)?;
            crate::photo_cmds::layout_examples(&dir, &cfg, 16)
        }
        Command::TrainLayout {
            out,
            steps,
            minutes,
            ckpt,
            init_from,
            smoke,
            examples: None,
            validate: None,
            average_of: _,
            clutter,
            no_furniture_clutter,
            fittings,
            context,
            bins,
        } => {
            let opts = crate::train_cmds::LayoutRun {
                steps,
                minutes,
                ckpt,
                init_from,
                clutter,
                furniture_clutter: !no_furniture_clutter,
                fittings,
                context,
                bins,
                smoke,
            };
            crate::train_cmds::train_layout(&out, &opts)
        }
        Command::Bench(BenchCmd::Render { plan, width, height, seconds, json }) => {
            crate::sim_cmds::bench_render(&plan, (width, height), seconds, json)
        }
        Command::Topo { plan, out, png } => crate::topo_cmds::topo(&plan, &out, png.as_deref()),
        Command::PlanPath { plan, from, to, method, png } => {
            let from = crate::topo_cmds::parse_point("--from", &from)?;
            let to = crate::topo_cmds::parse_point("--to", &to)?;
            crate::topo_cmds::plan_path(&plan, from, to, method, png.as_deref())
        }
        Command::Bench(BenchCmd::Plan(a)) => crate::topo_cmds::bench_plan(&a.plan, a.seconds, a.json),
        Command::Navigate(a) => crate::sim_cmds::navigate(a),
        Command::Eval(a) => {
            let job = vfnav_eval::EvalJob {
                plans: a.plans,
                method: a.method,
                episodes_per_plan: a.episodes_per_plan,
                seed: a.seed,
                out: a.out,
                init: a.init,
                models: a.models,
                plots: a.plots,
                shard: a.shard.as_deref().map(vfnav_eval::parse_shard).transpose()?,
                config: vfnav_eval::config::RunConfig::read_or_default(a.config.as_deref())?,
                max_steps: a.max_steps,
                max_steps_per_m: a.max_steps_per_m,
                min_geodesic_m: a.min_geodesic_m,
                shut_door: a.shut_door,
                kidnap: a.kidnap,
                perturb: a.perturb.unwrap_or_default(),
                batch: a.batch,
            };
            let r = vfnav_eval::eval(&job)?;
            println!("{}", vfnav_eval::summary_line(&r));
            println!("wrote {}", job.out.display());
            Ok(())
        }
        Command::Replay { input, episode, out } => {
            let (from, steps) = vfnav_eval::replay::write_page(&input, episode.as_deref(), &out)?;
            println!("{} steps of {} -> {}", steps, from.display(), out.display());
            Ok(())
        }
        Command::Robustness(a) => {
            let job = vfnav_eval::RobustnessJob {
                plans: a.plans,
                out: a.out,
                method: a.method,
                episodes_per_plan: a.episodes_per_plan,
                seed: a.seed,
                models: a.models,
                config: vfnav_eval::config::RunConfig::read_or_default(a.config.as_deref())?,
                batch: a.batch,
                only: a.rows,
            };
            if job.episodes_per_plan == 0 {
                anyhow::bail!("--episodes-per-plan must be at least 1");
            }
            vfnav_eval::robustness(&job)?;
            for f in ["robustness.md", "robustness.json", "robustness.png"] {
                println!("wrote {}", job.out.join(f).display());
            }
            Ok(())
        }
        Command::LocEval(a) => {
            let mut params = vfnav_cann::LocalizerParams::default();
            if let Some(u) = a.q_unit_m {
                params.grid.q_unit_m = u;
            }
            if let Some(g) = a.hd_gain {
                params.hd.input_gain = g;
            }
            if let Some(w) = a.hd_window_deg {
                params.hd.input_window_deg = w;
            }
            if let Some(f) = a.score_floor {
                params.grid.score_floor = f;
            }
            if let Some(i) = a.hd_interpolation {
                params.hd.smooth_input = i == args::HdInterpolation::Trigonometric;
            }
            let job = vfnav_eval::LocJob {
                plans: a.plans,
                methods: a.method,
                per_plan: a.trajectories_per_plan,
                seed: a.seed,
                out: a.out,
                models: a.models,
                params,
                init: a.init,
            };
            for (r, &m) in vfnav_eval::loc_eval(&job)?.iter().zip(&job.methods) {
                if let Some(l) = &r.localization {
                    println!(
                        "{}: {} trajectories, {:.2} km, {} steps: t_error {:.3} m, r_error {:.2}°, recall@1/0.5/0.25 m {:.3} / {:.3} / {:.3}",
                        r.method,
                        r.trajectories,
                        r.distance_m / 1000.0,
                        r.steps,
                        l.t_error_m,
                        l.r_error_deg,
                        l.recall_1m,
                        l.recall_0_5m,
                        l.recall_0_25m
                    );
                }
                println!("wrote {}", vfnav_eval::loc_out(&job, m).display());
            }
            Ok(())
        }
        Command::Merge { inputs, out } => {
            let r = vfnav_eval::merge(&inputs, &out)?;
            println!("{}", vfnav_eval::summary_line(&r));
            Ok(())
        }
        Command::Demo { plan, models, out, seed, method } => {
            crate::demo_cmds::demo(plan.as_deref(), &models, &out, seed, method).map(|_| ())
        }
        Command::Bench(BenchCmd::Score { plan, models, views, max_points, json }) => {
            crate::demo_cmds::bench_score(&plan, &models, views, max_points, json)
        }
        Command::Bench(BenchCmd::Localize {
            plan,
            image,
            camera_height_m,
            ceiling_m,
            columns,
            repeats,
            models,
            json,
        }) => {
            let matching = vfnav_layout::MatchParams { columns: columns.into(), ..Default::default() };
            let a = crate::photo_cmds::BenchLocalize { camera_height_m, ceiling_m, matching, repeats, json };
            crate::photo_cmds::bench_localize(&plan, &image, &a, &models)
        }
        Command::Bench(BenchCmd::Step { plan, models, steps, json }) => {
            crate::demo_cmds::bench_step(&plan, &models, steps, json)
        }
        Command::Tables { dir, out } => {
            let md = crate::report_cmds::tables(&dir)?;
            match out {
                Some(o) => vfnav_eval::write_atomic(&o, &md)?,
                None => print!("{md}"),
            }
            Ok(())
        }
        Command::Figure { plan, episode, seed, models, out } => {
            crate::report_cmds::figures(&plan, &models, episode, seed, &out)
        }
        Command::Curves { models, out } => {
            let out = out.unwrap_or_else(|| models.clone());
            crate::train_cmds::curves(&models, &out)
        }
        Command::Cache { clear, dir } => {
            crate::report_cmds::cache(&dir.unwrap_or_else(vfnav_descriptor::torch::default_cache_dir), clear)
        }
        Command::Doctor { models } => crate::doctor::run(&models),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_line_names_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let inner =
            anyhow::Error::new(vfnav_floorplan::FloorPlanError::Io { path: "out/x.json".into(), source: io });
        let e = inner.context("writing the plan");
        assert_eq!(error_line(&e), "writing the plan: out/x.json: No such file or directory");
        let plain = anyhow::anyhow!("root").context("middle").context("top");
        assert_eq!(error_line(&plain), "top: middle: root");
    }
}

/// `--columns`: which way a panorama's bearing turns with its columns, seen from above in the
/// plan (`vfnav_layout::ColumnOrder`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Columns {
    /// Counter-clockwise (the simulator's renders; photos in a plan drawn y down).
    Ccw,
    /// Clockwise (an ordinary photo in a plan seen from above, y up).
    Cw,
    /// Both matched, the better fit kept.
    Either,
}

impl From<Columns> for vfnav_layout::ColumnOrder {
    fn from(c: Columns) -> Self {
        match c {
            Columns::Ccw => Self::Ccw,
            Columns::Cw => Self::Cw,
            Columns::Either => Self::Either,
        }
    }
}
