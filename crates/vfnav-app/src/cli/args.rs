//! The arguments of the subcommands that have their own struct or subcommands.

use std::path::PathBuf;

use clap::Subcommand;

/// The input and output of every `vfnav import FORMAT`.
#[derive(Debug, clap::Args)]
pub struct ImportIo {
    /// The file to import.
    #[arg(required_unless_present = "dir")]
    pub input: Option<PathBuf>,
    /// Import every file of the format in this folder (and below) instead; `--out` is then a
    /// folder, with each plan at the input's relative path (`.json`).
    #[arg(long, conflicts_with = "input")]
    pub dir: Option<PathBuf>,
    /// The plan to write (a folder with --dir).
    #[arg(long)]
    pub out: PathBuf,
    /// The plan's name (default: the input's path without extension); not with --dir.
    #[arg(long, conflicts_with = "dir")]
    pub name: Option<String>,
}

/// How outlines become walls (IndoorGML, OSM, ZInD).
#[derive(Debug, clap::Args)]
pub struct OutlineArgs {
    /// Parallel outlines of two spaces at most this far apart are one wall (as thick as the gap),
    /// metres.
    #[arg(long, default_value_t = 0.6)]
    pub max_wall_m: f64,
    /// Width of a door the file gives none for, metres.
    #[arg(long, default_value_t = 0.9)]
    pub door_width_m: f64,
}

/// Which of ZInD's floor plans to read.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ZindLayoutArg {
    /// The cleaned-up plan (`redraw`).
    Redraw,
    /// The panoramas' complete layouts merged (`merger`), with openings.
    Merger,
}

/// Which furniture `vfnav furnish` puts in.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FurnishStyleArg {
    /// Office furniture on office floors (8 rooms or more labelled office, open_plan or lobby;
    /// or 20 rooms or more; or 600 m² or more), home furniture otherwise.
    Auto,
    /// Beds, sofas, shelves, cabinets, tables, plants.
    Home,
    /// Desks, shelves, cabinets, plants; corridors kept clear.
    Office,
}

impl From<FurnishStyleArg> for vfnav_sim::FurnishStyle {
    fn from(a: FurnishStyleArg) -> Self {
        match a {
            FurnishStyleArg::Auto => Self::Auto,
            FurnishStyleArg::Home => Self::Home,
            FurnishStyleArg::Office => Self::Office,
        }
    }
}

/// `vfnav import …`.
#[derive(Debug, Subcommand)]
pub enum ImportCmd {
    /// An R2V annotation file (`x1 y1 x2 y2 category d1 d2` per line, pixels; `.txt`).
    R2v {
        #[command(flatten)]
        io: ImportIo,
        /// Metres per pixel (default: estimated from the plan's door widths).
        #[arg(long)]
        m_per_px: Option<f64>,
    },
    /// An OGC IndoorGML 1.0 or 1.0.3 file (`.gml`, `.xml`): one storey's cell spaces as rooms,
    /// its transitions and connection boundaries as doors.
    Indoorgml {
        #[command(flatten)]
        io: ImportIo,
        /// The storey, counted from the lowest (0); needed when the file has several.
        #[arg(long, conflicts_with = "height")]
        storey: Option<usize>,
        /// The storey whose floor is at or below this height (the file's z), metres.
        #[arg(long)]
        height: Option<f64>,
        #[command(flatten)]
        outline: OutlineArgs,
    },
    /// An OpenStreetMap XML file (`.osm`) mapped indoors with Simple Indoor Tagging
    /// (`indoor=room|corridor|area`, `door=*`, `level=*`) or IndoorOSM (`buildingpart=*` in
    /// `type=level` relations, `door=yes` nodes): one level.
    Osm {
        #[command(flatten)]
        io: ImportIo,
        /// The level as tagged (`0`, `-1`, `2`); needed when the file has several.
        #[arg(long, allow_hyphen_values = true)]
        level: Option<String>,
        #[command(flatten)]
        outline: OutlineArgs,
    },
    /// A ZInD `zind_data.json`: one floor's rooms, doors and windows (y flipped to look like
    /// ZInD's own pictures).
    Zind {
        #[command(flatten)]
        io: ImportIo,
        /// The floor, as `floor_01`; needed when the file has several.
        #[arg(long)]
        floor: Option<String>,
        /// Which of ZInD's plans to read.
        #[arg(long, value_enum, default_value_t = ZindLayoutArg::Redraw)]
        layout: ZindLayoutArg,
        /// Metres per ZInD coordinate (default: the file's `scale_meters_per_coordinate`).
        #[arg(long)]
        m_per_unit: Option<f64>,
        /// Keep ZInD's y as it is (the plan is then the mirror image of ZInD's pictures).
        #[arg(long)]
        no_flip_y: bool,
        #[command(flatten)]
        outline: OutlineArgs,
    },
}

/// `vfnav export …`.
#[derive(Debug, Subcommand)]
pub enum ExportCmd {
    /// A ROS `map_server` map: `map.pgm` (254 free, 0 walls, windows and closed doors, 205
    /// outside) and `map.yaml` (resolution, origin, thresholds) in the folder `--out`.
    RosMap {
        /// The plan (`vfnav-floorplan/1` JSON).
        plan: PathBuf,
        /// The folder for map.pgm and map.yaml.
        #[arg(long)]
        out: PathBuf,
        /// Metres per pixel.
        #[arg(long, default_value_t = 0.05)]
        res_m: f64,
    },
}

/// `vfnav bench …`.
#[derive(Debug, Subcommand)]
pub enum BenchCmd {
    /// Panorama and forward-view rendering speed on one core.
    Render {
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// Panorama width.
        #[arg(long, default_value_t = 256)]
        width: usize,
        /// Panorama height.
        #[arg(long, default_value_t = 64)]
        height: usize,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Print one JSON line.
        #[arg(long)]
        json: bool,
    },
    /// A* from scratch against D* Lite repair after a blocked path, and the `astar` baseline's
    /// cost field from the goal, on a plan's grid.
    Plan(BenchPlanArgs),
    /// The full score map against the bounded search for its best cell (what matching reads),
    /// one thread, on panoramas from evaluation start poses.
    Score {
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// Models folder
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// Panoramas.
        #[arg(long, default_value_t = 50)]
        views: u64,
        /// Also the budgeted search of the relocalization's checks (at most this many points
        /// bounded finely and scored exactly; its default), reporting how often it finds the
        /// full map's cell.
        #[arg(long, default_missing_value = "20000", num_args = 0..=1)]
        max_points: Option<usize>,
        /// Print one JSON line.
        #[arg(long)]
        json: bool,
    },
    /// `vfnav localize` from a program that keeps the plan prepared: the plan's preparation
    /// (its rays from the cache), then per photo the network and the match, timed over repeats.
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
        /// The ceiling's height, metres (default: the plan's, else found by matching).
        #[arg(long)]
        ceiling_m: Option<f64>,
        /// Which way the panorama's bearing turns with its columns (as `vfnav localize`).
        #[arg(long, value_enum, default_value_t = crate::cli::Columns::Cw)]
        columns: crate::cli::Columns,
        /// Localizations timed (the median is reported).
        #[arg(long, default_value_t = 7)]
        repeats: usize,
        /// Models folder (layout.pt)
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// Print one JSON line.
        #[arg(long)]
        json: bool,
    },
    /// The whole navigation step of `vfnav` and its parts, one thread.
    Step {
        /// The plan.
        #[arg(long)]
        plan: PathBuf,
        /// Models folder
        #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
        models: PathBuf,
        /// At least this many steps.
        #[arg(long, default_value_t = 300)]
        steps: u64,
        /// Print one JSON line.
        #[arg(long)]
        json: bool,
    },
}

/// `vfnav eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Plans: `vfnav-floorplan/1` files or folders of them.
    #[arg(long, num_args = 1.., required = true)]
    pub plans: Vec<PathBuf>,
    /// Method.
    #[arg(long, value_enum)]
    pub method: vfnav_nav::Method,
    /// Episodes per plan.
    #[arg(long, default_value_t = 10)]
    pub episodes_per_plan: u64,
    /// Seed (furnishing and episodes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// results.json to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Localization start.
    #[arg(long, value_enum, default_value_t = vfnav_nav::Init::Known)]
    pub init: vfnav_nav::Init,
    /// Models folder
    #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
    pub models: PathBuf,
    /// Write a trajectory picture and a per-step CSV (true pose, estimate, odometry) per episode
    /// into this folder, and METHOD-episodes.jsonl (each episode's record and its own
    /// localization figures).
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Run only shard I of N (episodes whose global index is I mod N); merge with `vfnav merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Step limit of an episode (docs/PROTOCOL.md: 500).
    #[arg(long, default_value_t = 500)]
    pub max_steps: usize,
    /// A step budget that fits the building: an episode's limit is max(--max-steps, K × its
    /// geodesic / 0.25 m).
    #[arg(long, value_name = "K")]
    pub max_steps_per_m: Option<f64>,
    /// The shortest start–goal geodesic of an episode, m (the protocol: 3; the buildings
    /// benchmark: 20).
    #[arg(long, value_name = "M")]
    pub min_geodesic_m: Option<f64>,
    /// Shut one door of each episode's path in the world while the plan keeps it open (drawn per
    /// episode): the robot must find it shut and go round, or report that no way is left.
    #[arg(long)]
    pub shut_door: bool,
    /// Carry the robot, unknown to it, to a random place in another room once it has driven half
    /// the episode's geodesic: the localizer must notice and find the pose again.
    #[arg(long)]
    pub kidnap: bool,
    /// One robustness factor for every episode: `noise=K` (odometry and actuation noise × K),
    /// `wall-shift=M` (the map's walls off by M m), `door-missing` (the building has a door the map
    /// lacks), `extra-wall` (the map has a wall the building lacks), `furniture=K` (density × K),
    /// `exposure=G`, `blur=N`, `pixel-noise=S` (the camera's pictures).
    #[arg(long, value_name = "FACTOR[=VALUE]")]
    pub perturb: Option<vfnav_eval::Perturbation>,
    /// A TOML file of the navigator's options and the ablation switches (docs/PROTOCOL.md,
    /// fixtures/configs/); every key left out keeps the benchmark's default.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Episodes run side by side per core, their image-encoder and policy calls in batches of
    /// this size (faster; the results depend on it, not on timing or sharding); 1 = one episode
    /// per core, every call on its own.
    #[arg(long, default_value_t = vfnav_eval::DEFAULT_BATCH)]
    pub batch: usize,
}

/// `vfnav robustness`.
#[derive(Debug, clap::Args)]
pub struct RobustnessArgs {
    /// Plans: `vfnav-floorplan/1` files or folders of them (the benchmark's).
    #[arg(long, num_args = 1.., required = true)]
    pub plans: Vec<PathBuf>,
    /// Output folder: NAME.json per row, robustness.md, robustness.json, robustness.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Method.
    #[arg(long, value_enum, default_value_t = vfnav_nav::Method::Vfnav)]
    pub method: vfnav_nav::Method,
    /// Episodes per plan and row.
    #[arg(long, default_value_t = 10)]
    pub episodes_per_plan: u64,
    /// Seed (the same episodes in every row).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Models folder
    #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
    pub models: PathBuf,
    /// A TOML file of the navigator's options (every row; the kidnap row also relocalizes after
    /// a known start).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Only these rows, comma-separated (baseline, noise-2, …; `vfnav robustness --help` of the
    /// docs lists them all).
    #[arg(long, value_delimiter = ',')]
    pub rows: Vec<String>,
    /// Batched episodes per core (as `vfnav eval --batch`).
    #[arg(long, default_value_t = vfnav_eval::DEFAULT_BATCH)]
    pub batch: usize,
}

/// `vfnav loc-eval`.
#[derive(Debug, clap::Args)]
pub struct LocEvalArgs {
    /// Plans: files or folders.
    #[arg(long, num_args = 1.., required = true)]
    pub plans: Vec<PathBuf>,
    /// Method; several, comma-separated (`cann,matching,odometry`), watch the same trajectories
    /// in one pass with one image descriptor per step, each with the figures of its own run
    #[arg(long, value_enum, value_delimiter = ',', required = true)]
    pub method: Vec<vfnav_eval::LocMethod>,
    /// Trajectories per plan.
    #[arg(long, default_value_t = 10)]
    pub trajectories_per_plan: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output JSON; with several methods it must contain `{method}` (e.g. `loc-{method}.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Models folder (the encoders)
    #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
    pub models: PathBuf,
    /// Localization start.
    #[arg(long, value_enum, default_value_t = vfnav_nav::Init::Known)]
    pub init: vfnav_nav::Init,
    /// Override the distance unit of Eq. 13, m.
    #[arg(long)]
    pub q_unit_m: Option<f32>,
    /// Override the head-direction input gain.
    #[arg(long)]
    pub hd_gain: Option<f32>,
    /// Override the head-direction input window, degrees either side of the ring's peak (180 =
    /// the whole ring, as the paper).
    #[arg(long)]
    pub hd_window_deg: Option<f32>,
    /// Override the score floor of Eq. 14.
    #[arg(long)]
    pub score_floor: Option<f32>,
    /// Override how the heading scores reach the head-direction ring: `linear` or
    /// `trigonometric` interpolation between the descriptor's rotations (docs/LOCALIZATION.md).
    #[arg(long)]
    pub hd_interpolation: Option<HdInterpolation>,
}

/// How the heading scores reach the head-direction ring (`hd.smooth_input`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HdInterpolation {
    /// Linear between rotations.
    Linear,
    /// The sum of the scores' Fourier terms.
    Trigonometric,
}

/// `vfnav bench plan`.
#[derive(Debug, clap::Args)]
pub struct BenchPlanArgs {
    /// The plan.
    #[arg(long)]
    pub plan: PathBuf,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Print one JSON line.
    #[arg(long)]
    pub json: bool,
}

/// `vfnav navigate`.
#[derive(Debug, clap::Args)]
pub struct NavigateArgs {
    /// The plan (`vfnav-floorplan/1`), furnished from --seed; not with --scene.
    #[arg(long, required_unless_present = "scene", conflicts_with = "scene")]
    pub plan: Option<PathBuf>,
    /// A furnished scene (`vfnav-scene/1`, from `vfnav furnish`) instead of a plan.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The start: X,Y in metres and the heading in degrees (counter-clockwise from +x).
    #[arg(long, allow_hyphen_values = true, value_name = "X,Y,YAW_DEG")]
    pub from: String,
    /// The goal: X,Y in metres.
    #[arg(long, allow_hyphen_values = true, value_name = "X,Y")]
    pub to: String,
    /// The folder for trajectory.png, steps.csv and results.json.
    #[arg(long)]
    pub out: PathBuf,
    /// The method.
    #[arg(long, value_enum, default_value_t = vfnav_nav::Method::Vfnav)]
    pub method: vfnav_nav::Method,
    /// Localization start: the start pose known, or unknown (global search).
    #[arg(long, value_enum, default_value_t = vfnav_nav::Init::Known)]
    pub init: vfnav_nav::Init,
    /// Models folder.
    #[arg(long, default_value_os_t = vfnav_models::default_models_dir())]
    pub models: PathBuf,
    /// Furnishing (without --scene), sensor noise and action sampling seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Step limit.
    #[arg(long, default_value_t = 500)]
    pub max_steps: usize,
    /// A step limit that grows with the way: max(--max-steps, K × geodesic / 0.25 m).
    #[arg(long, value_name = "K")]
    pub max_steps_per_m: Option<f64>,
    /// Navigator options (TOML, docs/PROTOCOL.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
}
