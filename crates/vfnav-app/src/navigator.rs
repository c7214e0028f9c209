//! The navigator: one loop per step, render → image descriptor → score map → localizer (with
//! odometry) → short-term goal → goal relative to the estimated pose → policy → action →
//! simulator. The seven methods of the evaluation are this loop with parts switched off or
//! swapped (BRIEF §5).

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use anyhow::{Context, bail};
use vfnav_cann::{
    CellRect, Grid, Localizer, LocalizerParams, Mode, Odometry as CannOdometry, Pose as CannPose, Scores,
};
use vfnav_descriptor::torch::Encoders;
use vfnav_descriptor::{Descriptor, MapDescriptors, PeakIndex, ScoreMap};
use vfnav_floorplan::{Canvas, FloorPlan, Point, draw_building, palette};
use vfnav_metrics::{EpisodeOutcome, EpisodeRecord, LocAccumulator};
use vfnav_policy::{ControlInput, Controller, PolarGoal, TorchController};
use vfnav_sim::{Action, Env, EnvConfig, Episode, Pose, World};
use vfnav_topo::{Branch, DStarLite, OccupancyGrid, PlannerParams, ShortTermGoalPlanner, TopoGraph, astar};

use crate::batch::{Batcher, Net};
use crate::unstick::{Override, Unstick, UnstickParams};

/// Occupancy grid of the grid baselines: cell size and robot radius, m.
pub const GRID_RES_M: f64 = crate::topo_cmds::GRID_RES_M;
/// Look-ahead of the grid baselines' intermediate goal along the path (paper §5.3), m.
pub const LOOKAHEAD_M: f64 = 1.5;

/// The methods of the evaluation (BRIEF §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Method {
    /// All modules: CANN localization, topological planning (Algorithm 1), the policy.
    Vfnav,
    /// No topological planner: the final goal goes straight to the policy.
    VfnavWoTopo,
    /// No planner, and the pose is the maximum of the score map (no CANN).
    VfnavWoTopoWoCann,
    /// No planner, and the pose comes from integrated odometry.
    VfnavWoTopoWoLoc,
    /// The policy with the ground-truth pose and the final goal.
    DdppoGt,
    /// A* on the plan-only occupancy grid, intermediate goal 1.5 m along the path; CANN pose.
    Astar,
    /// D* Lite on the same grid, repaired after blocked moves; CANN pose.
    DstarLite,
}

/// Where the pose comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// Both attractor networks.
    Cann,
    /// The best cell of the score map.
    Matching,
    /// Dead reckoning.
    Odometry,
    /// The simulator's true pose.
    GroundTruth,
}

/// What gives the policy its goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalSource {
    /// Algorithm 1 on the topological graph.
    Topo,
    /// The final goal.
    Direct,
    /// A* each step.
    Astar,
    /// D* Lite, repaired.
    DstarLite,
}

impl Method {
    /// All seven, in the order of the paper's tables.
    pub const ALL: [Method; 7] = [
        Method::Vfnav,
        Method::VfnavWoTopo,
        Method::VfnavWoTopoWoCann,
        Method::VfnavWoTopoWoLoc,
        Method::DdppoGt,
        Method::Astar,
        Method::DstarLite,
    ];

    /// The name on the command line and in results.json.
    pub fn name(self) -> &'static str {
        match self {
            Method::Vfnav => "vfnav",
            Method::VfnavWoTopo => "vfnav-wo-topo",
            Method::VfnavWoTopoWoCann => "vfnav-wo-topo-wo-cann",
            Method::VfnavWoTopoWoLoc => "vfnav-wo-topo-wo-loc",
            Method::DdppoGt => "ddppo-gt",
            Method::Astar => "astar",
            Method::DstarLite => "dstar-lite",
        }
    }

    /// Its pose source.
    pub fn pose(self) -> PoseSource {
        match self {
            Method::Vfnav | Method::VfnavWoTopo | Method::Astar | Method::DstarLite => PoseSource::Cann,
            Method::VfnavWoTopoWoCann => PoseSource::Matching,
            Method::VfnavWoTopoWoLoc => PoseSource::Odometry,
            Method::DdppoGt => PoseSource::GroundTruth,
        }
    }

    /// Its goal source.
    pub fn goal(self) -> GoalSource {
        match self {
            Method::Vfnav => GoalSource::Topo,
            Method::Astar => GoalSource::Astar,
            Method::DstarLite => GoalSource::DstarLite,
            _ => GoalSource::Direct,
        }
    }
}

/// Start of the localization.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Init {
    /// The start pose is known (the goal is given relative to it): the default.
    Known,
    /// No prior: uniform activity (CANN); matching needs none; odometry cannot start without.
    Global,
}

/// How the policy's action is chosen each step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Actions {
    /// Drawn from the policy's distribution (as PPO trained it, and as habitat-baselines
    /// evaluates), with a generator seeded per episode: the default.
    #[default]
    Sample,
    /// The most likely action.
    Greedy,
}

/// Knobs of a navigation run.
#[derive(Clone, Debug)]
pub struct NavOptions {
    /// Use the true pose whatever the method (a diagnostic).
    pub pose_gt: bool,
    /// Localization start.
    pub init: Init,
    /// The localizer's parameters (mode set per method).
    pub localizer: LocalizerParams,
    /// Algorithm 1's parameters.
    pub planner: PlannerParams,
    /// Keep the trajectory for plots.
    pub record_trajectory: bool,
    /// Step limit (BRIEF §5: 500).
    pub max_steps: usize,
    /// How the policy's actions are chosen.
    pub actions: Actions,
    /// The softmax temperature of sampled actions (1: the policy's own distribution; below 1
    /// sharper, towards the greedy choice). Greedy actions ignore it.
    pub temperature: f32,
    /// The watchdog that frees the robot when the policy is stuck pressing into something or
    /// turning in place ([`crate::unstick`]; on by default); `None`: the paper's navigator.
    pub unstick: Option<UnstickParams>,
}

/// Algorithm 1's arrival radius in the navigator, metres (see [`NavOptions`]).
pub const ARRIVE_M: f64 = 0.2;

/// The navigator's door crossing (`PlannerParams::cross_m`), metres: on reaching a door, the
/// policy's goal is the point this far past it until the estimate is in the next room
/// (docs/PLANNING.md; 0 = the paper's Algorithm 1).
pub const CROSS_M: f64 = 0.8;

/// The navigator replans once the estimate has been this many steps in a row outside the room
/// the current door is approached from (`PlannerParams::replan_off_path`; 0 = the paper's
/// Algorithm 1, which keeps the door until it is reached).
pub const REPLAN_OFF_PATH: u32 = 40;

impl Default for NavOptions {
    fn default() -> Self {
        Self {
            pose_gt: false,
            init: Init::Known,
            localizer: LocalizerParams::default(),
            // Algorithm 1 stops within 0.2 m of the goal (paper: 0.3 m): the success radius is
            // 0.3 m around the *true* position, and the estimate is off by about 0.1 m.
            // It crosses each door before heading for the next (the paper hands the next door
            // over in the doorway).
            planner: PlannerParams {
                arrive_m: ARRIVE_M,
                cross_m: CROSS_M,
                replan_off_path: REPLAN_OFF_PATH,
                ..PlannerParams::default()
            },
            record_trajectory: false,
            max_steps: 500,
            actions: Actions::Sample,
            temperature: 1.0,
            unstick: Some(UnstickParams::default()),
        }
    }
}

/// The model files of a models folder.
#[derive(Clone, Debug)]
pub struct ModelPaths {
    /// The folder (image_encoder.pt, map_encoder.pt, descriptor.json).
    pub dir: PathBuf,
    /// policy.pt (with policy.json beside it).
    pub policy: PathBuf,
}

impl ModelPaths {
    /// The committed layout of `dir`; checks that the files are there.
    pub fn new(dir: &Path) -> anyhow::Result<Self> {
        let need = ["image_encoder.pt", "map_encoder.pt", "descriptor.json", "policy.pt", "policy.json"];
        let missing: Vec<&str> = need.iter().copied().filter(|f| !dir.join(f).is_file()).collect();
        if !missing.is_empty() {
            bail!(
                "models folder {} lacks {} (train them with `cargo xtask fixtures`, or point --models at a folder that has them)",
                dir.display(),
                missing.join(", ")
            );
        }
        Ok(Self { dir: dir.to_path_buf(), policy: dir.join("policy.pt") })
    }

    /// Loads the encoders.
    pub fn encoders(&self) -> anyhow::Result<Encoders> {
        Encoders::load(&self.dir).with_context(|| format!("loading the encoders from {}", self.dir.display()))
    }

    /// Loads the policy.
    pub fn controller(&self) -> anyhow::Result<TorchController> {
        TorchController::load(&self.policy).with_context(|| format!("loading {}", self.policy.display()))
    }
}

/// What one plan needs, built once and shared by its episodes.
pub struct PlanContext {
    /// The furnished world.
    pub world: Arc<World>,
    /// Its topological graph.
    pub topo: TopoGraph,
    /// The plan-only occupancy grid.
    pub occupancy: OccupancyGrid,
    /// Map descriptors (score maps), when a method needs them.
    pub map: Option<MapDescriptors>,
    /// The map's bounds for finding a score map's best cell without the full map: built on
    /// first use (only matching needs it), see [`PlanContext::peak`].
    peak: OnceLock<Option<PeakIndex>>,
    /// Cells that may hold the robot (interior floor and open doorways), for the localizer.
    pub mask: Vec<bool>,
}

impl std::fmt::Debug for PlanContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanContext").field("plan", &self.world.scene().plan.name).finish()
    }
}

impl PlanContext {
    /// Furnishes `plan` from `seed`, builds graph and grid, and (with `encoders`) the map
    /// descriptors, cached in `cache`.
    pub fn new(
        plan: &FloorPlan,
        seed: u64,
        encoders: Option<&Encoders>,
        cache: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let world =
            Arc::new(World::furnished(plan, seed).with_context(|| format!("furnishing plan {}", plan.name))?);
        let topo = TopoGraph::new(world.building().clone())?;
        let occupancy = OccupancyGrid::from_plan(plan, GRID_RES_M, crate::topo_cmds::ROBOT_RADIUS_M)?;
        let map = match encoders {
            Some(e) => Some(
                e.map_descriptors(world.building(), cache)
                    .with_context(|| format!("map descriptors of {}", plan.name))?,
            ),
            None => None,
        };
        // Interior floor and open doorways: the bump must be able to cross a door.
        let mask = world.building().passable().to_vec();
        Ok(Self { world, topo, occupancy, map, peak: OnceLock::new(), mask })
    }

    /// The map's [`PeakIndex`] (built on the first call), if the plan has map descriptors.
    pub fn peak(&self) -> Option<&PeakIndex> {
        self.peak.get_or_init(|| self.map.as_ref().map(MapDescriptors::peak_index)).as_ref()
    }
}

/// One point of a recorded trajectory: truth, estimate and dead reckoning (x, y, yaw).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajPoint {
    /// True pose.
    pub truth: [f64; 3],
    /// The navigator's estimate.
    pub est: [f64; 3],
    /// Integrated odometry.
    pub odo: [f64; 3],
}

/// Milliseconds spent per part, summed over steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepTimes {
    /// Simulator step including rendering both cameras.
    pub sim_ms: f64,
    /// Image descriptor (image encoder).
    pub describe_ms: f64,
    /// Score map (window or full).
    pub score_ms: f64,
    /// Localizer step.
    pub localize_ms: f64,
    /// Planning.
    pub plan_ms: f64,
    /// Policy.
    pub act_ms: f64,
}

impl std::ops::AddAssign for StepTimes {
    fn add_assign(&mut self, t: Self) {
        self.sim_ms += t.sim_ms;
        self.describe_ms += t.describe_ms;
        self.score_ms += t.score_ms;
        self.localize_ms += t.localize_ms;
        self.plan_ms += t.plan_ms;
        self.act_ms += t.act_ms;
    }
}

impl StepTimes {
    /// The sum of the parts.
    pub fn total_ms(&self) -> f64 {
        self.sim_ms + self.describe_ms + self.score_ms + self.localize_ms + self.plan_ms + self.act_ms
    }
}

/// What one episode gives.
#[derive(Clone, Debug)]
pub struct EpisodeLog {
    /// Its entry in results.json.
    pub record: EpisodeRecord,
    /// Per-step localization errors (none with a ground-truth pose).
    pub loc: Option<LocAccumulator>,
    /// The trajectory, when recorded.
    pub trajectory: Vec<TrajPoint>,
    /// The door points of the first topological plan (for plots).
    pub topo_points: Vec<Point>,
    /// Time per part.
    pub times: StepTimes,
    /// Forward passes of the policy network: one per step it chose the action, two on a step
    /// where a new short-term goal replaced the one it stopped at.
    pub policy_calls: u64,
}

fn arr(p: Pose) -> [f64; 3] {
    [p.x, p.y, p.yaw]
}

/// The estimated pose, in the simulator's type.
fn pose_of(e: [f64; 3]) -> Pose {
    Pose { x: e[0], y: e[1], yaw: e[2] }
}

struct Local {
    loc: Option<Localizer>,
    scores: ScoreMap,
}

impl Local {
    /// A localizer on the grid of the plan's map descriptors (the building's grid without them),
    /// started at `start` or globally, and a score-map buffer of that grid.
    fn new(ctx: &PlanContext, params: &LocalizerParams, init: Init, start: Pose) -> anyhow::Result<Self> {
        let (spec, v) = match &ctx.map {
            Some(m) => (m.spec(), m.v),
            None => (*ctx.world.building().spec(), 1),
        };
        let grid = Grid { x0: spec.x0, y0: spec.y0, res_m: spec.res, nx: spec.nx, ny: spec.ny };
        let mut loc = Localizer::new(grid, params.clone(), Some(ctx.mask.clone()))?;
        match init {
            Init::Global if params.mode != Mode::Odometry => loc.init_global(),
            _ => loc.init_known(CannPose { x: start.x, y: start.y, yaw: start.yaw })?,
        }
        Ok(Self { loc: Some(loc), scores: ScoreMap::zeros(spec, v) })
    }
}

/// Runs one episode of `method` in `ctx` with `controller` (reset here) and, for the methods that
/// localize visually, `encoders`.
pub fn run_episode(
    ctx: &PlanContext,
    encoders: Option<&Encoders>,
    controller: &mut TorchController,
    episode: Episode,
    method: Method,
    opts: &NavOptions,
    env_seed: u64,
) -> anyhow::Result<EpisodeLog> {
    run_episode_with(ctx, Nets { encoders, batch: None }, controller, episode, method, opts, env_seed)
}

/// The networks an episode calls: the encoders (for the methods that localize visually) and,
/// when episodes run side by side, the [`Batcher`] their image-encoder and policy calls go
/// through (its networks are the same files'; the controller keeps the episode's state).
#[derive(Clone, Copy, Debug, Default)]
pub struct Nets<'a> {
    /// Image and map encoders.
    pub encoders: Option<&'a Encoders>,
    /// Batched calls (none: each call on its own).
    pub batch: Option<&'a Batcher<'a>>,
}

/// One policy step: `controller`'s network on its input, alone or through the batcher.
fn policy_act(
    controller: &mut TorchController,
    batch: Option<&Batcher<'_>>,
    input: &ControlInput<'_>,
    allow_stop: bool,
    calls: &mut u64,
) -> anyhow::Result<Action> {
    *calls += 1;
    Ok(match batch {
        None if allow_stop => controller.act(input)?,
        None => controller.act_moving(input)?,
        Some(b) => {
            let out = b.call(Net::Policy, controller.step_inputs(input)?)?;
            controller.act_on_output(&out, allow_stop)?
        }
    })
}

/// [`run_episode`] with its networks in `nets`.
pub fn run_episode_with(
    ctx: &PlanContext,
    nets: Nets<'_>,
    controller: &mut TorchController,
    episode: Episode,
    method: Method,
    opts: &NavOptions,
    env_seed: u64,
) -> anyhow::Result<EpisodeLog> {
    let encoders = nets.encoders;
    let pose_src = if opts.pose_gt { PoseSource::GroundTruth } else { method.pose() };
    let visual = matches!(pose_src, PoseSource::Cann | PoseSource::Matching);
    let pano = if visual {
        let e = encoders.context("this method localizes with the encoders, none loaded")?;
        Some((e.config().width as usize, e.config().height as usize))
    } else {
        None
    };
    let s = controller.config().image_size as usize;
    let cfg = EnvConfig {
        panorama: pano,
        forward: Some((s, s)),
        max_steps: opts.max_steps,
        jitter: false,
        ..EnvConfig::default()
    };
    let step_m = cfg.robot.step_m;
    let mut env = Env::new(Arc::clone(&ctx.world), cfg, env_seed);
    let goal = episode.goal;
    let geodesic = episode.geodesic_m;
    let plan_name = episode.plan.clone();
    let index = episode.index;
    env.reset(episode).context("starting the episode")?;
    controller.reset();
    match opts.actions {
        // Seeded by the episode, not by the worker that happens to run it.
        Actions::Sample => controller.sample_actions_at(env_seed ^ 0x5eed_ac71, opts.temperature)?,
        Actions::Greedy => controller.greedy_actions(),
    }
    let start = env.observation().pose;
    let mut times = StepTimes::default();

    // Localization.
    let mut local = match pose_src {
        PoseSource::GroundTruth => {
            Local { loc: None, scores: ScoreMap::zeros(*ctx.world.building().spec(), 1) }
        }
        src => {
            let mode = match src {
                PoseSource::Cann => Mode::Cann,
                PoseSource::Matching => Mode::Matching,
                _ => Mode::Odometry,
            };
            Local::new(ctx, &LocalizerParams { mode, ..opts.localizer.clone() }, opts.init, start)?
        }
    };
    let mut acc = LocAccumulator::default();
    let mut dead = start;
    let mut est = arr(start);
    // A global start or pure matching needs a first visual fix before the first move.
    if visual && (opts.init == Init::Global || pose_src == PoseSource::Matching) {
        est = localize(ctx, nets, &mut local, &env, CannOdometry::default(), &mut times)?.unwrap_or(est);
    }

    // Planning.
    let goal_src = method.goal();
    let mut topo = None;
    let mut topo_points = Vec::new();
    if goal_src == GoalSource::Topo {
        let t0 = Instant::now();
        let (p, first) = ShortTermGoalPlanner::new(&ctx.topo, opts.planner, [est[0], est[1]], goal)
            .context("planning on the topological graph")?;
        if let Ok(path) = ctx.topo.door_path([start.x, start.y], goal) {
            topo_points = path.points;
        }
        topo = Some((p, first));
        times.plan_ms += t0.elapsed().as_secs_f64() * 1e3;
    }
    let occ = &ctx.occupancy;
    let goal_cell = occ.nearest_free(goal, 0.5);
    let mut dstar = match (goal_src, goal_cell) {
        (GoalSource::DstarLite, Some(gc)) => {
            let sc = occ.nearest_free([est[0], est[1]], 1.0).unwrap_or(gc);
            Some(DStarLite::new(occ.clone(), sc, gc))
        }
        _ => None,
    };

    let mut astar_path: Option<(usize, vfnav_topo::GridPath)> = None;
    let mut trajectory = Vec::new();
    if opts.record_trajectory {
        trajectory.push(TrajPoint { truth: arr(start), est, odo: arr(dead) });
    }
    let mut last_door: Option<usize> = topo.as_ref().and_then(|(_, g)| g.door);
    let mut last_action = Action::Stop;
    let mut policy_calls = 0u64;
    let mut last_collided = false;
    let mut success = false;
    let mut unstick = opts.unstick.map(Unstick::new);
    while !env.is_done() {
        // Short-term goal.
        let t0 = Instant::now();
        let xy = [est[0], est[1]];
        let (mut target, mut is_final, mut arrived) = (goal, true, false);
        match goal_src {
            GoalSource::Direct => {}
            GoalSource::Topo => {
                if let Some((p, cur)) = topo.as_mut() {
                    // An estimate in a room that cannot reach the goal keeps the last goal.
                    if let Ok(g) = p.update(xy) {
                        *cur = g;
                    }
                    target = cur.point;
                    is_final = cur.door.is_none();
                    arrived = cur.arrived();
                }
            }
            GoalSource::Astar => {
                if let (Some(s), Some(t)) = (occ.nearest_free(xy, 1.0), goal_cell) {
                    // A fresh search every step, except from the cell of the last one: the grid
                    // does not change, so A* would return the same path (turns in place, small
                    // estimate moves).
                    if astar_path.as_ref().is_none_or(|(from, _)| *from != s) {
                        astar_path = astar(occ, s, t).map(|p| (s, p));
                    }
                    if let Some((_, path)) = &astar_path {
                        target = path.lookahead(occ, LOOKAHEAD_M);
                        is_final = vfnav_floorplan::dist(target, occ.center(t)) < 1e-6;
                    }
                }
            }
            GoalSource::DstarLite => {
                if let Some(d) = dstar.as_mut() {
                    if last_collided && last_action == Action::Forward {
                        // The plan did not know what blocked us: mark the cells just ahead.
                        let mut changes = Vec::new();
                        for k in 0..=4 {
                            let r = 0.18 + 0.04 * f64::from(k);
                            for off in [-0.1f64, -0.05, 0.0, 0.05, 0.1] {
                                let a = est[2];
                                let p = [
                                    est[0] + r * a.cos() - off * a.sin(),
                                    est[1] + r * a.sin() + off * a.cos(),
                                ];
                                if let Some(c) = occ.cell_of(p)
                                    && Some(c) != goal_cell
                                {
                                    changes.push((c, true));
                                }
                            }
                        }
                        d.set_cells(&changes);
                    }
                    if let Some(s) = d.grid().nearest_free(xy, 1.0) {
                        d.move_start(s);
                    }
                    if let Some(path) = d.path() {
                        target = path.lookahead(d.grid(), LOOKAHEAD_M);
                        is_final = goal_cell
                            .is_some_and(|t| vfnav_floorplan::dist(target, d.grid().center(t)) < 1e-6);
                    }
                }
            }
        }
        times.plan_ms += t0.elapsed().as_secs_f64() * 1e3;
        if is_final {
            target = goal;
        }
        if goal_src == GoalSource::Topo {
            let door = topo.as_ref().and_then(|(_, g)| g.door);
            let crossing = topo.as_ref().is_some_and(|(_, g)| g.branch == Branch::Cross);
            if door != last_door || crossing {
                // A new short-term goal starts a new point-goal task for the policy.
                controller.reset();
                last_door = door;
            }
        }

        // Control.
        let t0 = Instant::now();
        let forced = match unstick.as_mut().map(Unstick::before) {
            Some(Override::Take { action, reset }) => {
                if reset {
                    controller.reset();
                }
                Some(action)
            }
            _ => None,
        };
        let action = if arrived {
            Action::Stop
        } else if let Some(f) = forced {
            f
        } else {
            let obs = env.observation();
            let image = obs.forward.as_ref().context("no forward image")?;
            let input = ControlInput { image, goal: PolarGoal::from_pose(pose_of(est), target) };
            // With the planner, the final STOP is Algorithm 1's (within `arrive_m` of the
            // estimate, above): on the last leg the policy chooses among the moving actions. Its
            // own STOP, learnt for "within 0.3 m of the goal", lands outside the success radius
            // whenever the estimate is off the other way.
            // A grid planner's look-ahead point has no successor to hand over when the policy
            // stops at it (the next step's path gives the next one), so there the policy also
            // chooses among the moving actions: one pass of its network per step.
            let moving_only = match goal_src {
                GoalSource::Topo => is_final,
                GoalSource::Astar | GoalSource::DstarLite => !is_final,
                GoalSource::Direct => false,
            };
            let mut a = policy_act(controller, nets.batch, &input, !moving_only, &mut policy_calls)?;
            if a == Action::Stop && !is_final {
                // STOP at an intermediate goal: the door (or look-ahead point) counts as reached.
                if let Some((p, cur)) = topo.as_mut()
                    && let Ok(g) = p.advance(xy)
                {
                    *cur = g;
                    target = if g.door.is_none() { goal } else { g.point };
                    controller.reset();
                    last_door = g.door;
                }
                let again = ControlInput { image, goal: PolarGoal::from_pose(pose_of(est), target) };
                a = policy_act(controller, nets.batch, &again, true, &mut policy_calls)?;
                if a == Action::Stop && vfnav_floorplan::dist(target, goal) > 1e-9 {
                    a = Action::Forward;
                }
            }
            if let Some(f) = unstick.as_mut().and_then(|u| u.after_policy(a)) {
                controller.reset();
                a = f;
            }
            a
        };
        times.act_ms += t0.elapsed().as_secs_f64() * 1e3;

        // Simulator.
        let t0 = Instant::now();
        let r = env.step(action)?;
        times.sim_ms += t0.elapsed().as_secs_f64() * 1e3;
        last_action = action;
        last_collided = r.collided;
        success = r.success;
        let obs = env.observation();
        let o = obs.odometry;
        if let Some(u) = unstick.as_mut() {
            u.observe(action, o.d, step_m);
        }
        dead = o.apply(dead);
        if r.done && action == Action::Stop {
            // The episode is over; the last estimate stands.
        } else {
            let odo = CannOdometry { d_m: o.d, theta_rad: o.theta, alpha_rad: o.alpha };
            est = match pose_src {
                PoseSource::GroundTruth => arr(obs.pose),
                _ => localize(ctx, nets, &mut local, &env, odo, &mut times)?.unwrap_or(est),
            };
        }
        if pose_src != PoseSource::GroundTruth {
            acc.add(est, arr(obs.pose));
        }
        if opts.record_trajectory {
            trajectory.push(TrajPoint { truth: arr(obs.pose), est, odo: arr(dead) });
        }
    }
    let obs = env.observation();
    let outcome = EpisodeOutcome {
        success,
        geodesic_m: geodesic,
        path_m: env.path_m(),
        d_start_m: geodesic,
        d_end_m: env.distance_to_goal(),
    };
    acc.distance_m = env.path_m();
    let record = EpisodeRecord::new(&plan_name, index, &outcome, obs.steps as u64, env.collisions() as u64);
    Ok(EpisodeLog {
        record,
        loc: (pose_src != PoseSource::GroundTruth).then_some(acc),
        trajectory,
        topo_points,
        times,
        policy_calls,
    })
}

/// One localization step from the current observation; `None` when the method has no localizer.
fn localize(
    ctx: &PlanContext,
    nets: Nets<'_>,
    local: &mut Local,
    env: &Env,
    odo: CannOdometry,
    times: &mut StepTimes,
) -> anyhow::Result<Option<[f64; 3]>> {
    let needs = local.loc.as_ref().is_some_and(|l| l.params().mode != Mode::Odometry);
    let desc = if needs { Some(describe(nets, env, times)?) } else { None };
    localize_with(ctx, local, desc.as_ref(), odo, times)
}

/// The image descriptor of the current panorama.
fn describe(nets: Nets<'_>, env: &Env, times: &mut StepTimes) -> anyhow::Result<Descriptor> {
    let enc = nets.encoders.context("visual localization needs the encoders")?;
    let t0 = Instant::now();
    let pano = env.observation().panorama.as_ref().context("no panorama")?;
    let desc = match nets.batch {
        None => enc.describe(pano)?,
        Some(b) => enc.descriptor_of_row(&b.call(Net::Image, vec![enc.panorama_input(pano)?])?)?,
    };
    times.describe_ms += t0.elapsed().as_secs_f64() * 1e3;
    Ok(desc)
}

/// One localization step with the step's image descriptor (`None`: odometry only; a visual mode
/// needs it).
fn localize_with(
    ctx: &PlanContext,
    local: &mut Local,
    desc: Option<&Descriptor>,
    odo: CannOdometry,
    times: &mut StepTimes,
) -> anyhow::Result<Option<[f64; 3]>> {
    let Some(loc) = local.loc.as_mut() else { return Ok(None) };
    let needs_scores = loc.params().mode != Mode::Odometry;
    let mut scores = None;
    if needs_scores {
        let (desc, map) = match (desc, ctx.map.as_ref()) {
            (Some(d), Some(m)) => (d, m),
            _ => bail!("visual localization needs the encoders and the plan's map descriptors"),
        };
        let t0 = Instant::now();
        let spec = map.spec();
        match (loc.params().mode, ctx.peak()) {
            // Matching reads the best cell and Eq. 17's window around it: found without
            // scoring every point, the same estimate as from the full map.
            (Mode::Matching, Some(peak)) => {
                let r = loc.params().heading_window_cells.ceil() as usize + 1;
                map.best_window(peak, desc, r, &mut local.scores)?;
            }
            _ => {
                let w =
                    loc.needed_window(odo.d_m).unwrap_or(CellRect { i0: 0, i1: spec.nx, j0: 0, j1: spec.ny });
                map.score_window(desc, w.i0, w.i1, w.j0, w.j1, &mut local.scores)?;
            }
        }
        times.score_ms += t0.elapsed().as_secs_f64() * 1e3;
        scores = Some(());
    }
    let t0 = Instant::now();
    let sm = &local.scores;
    let s = scores.map(|()| Scores { nx: sm.spec.nx, ny: sm.spec.ny, v: sm.v, values: &sm.values });
    let e = loc.step(odo, s)?;
    times.localize_ms += t0.elapsed().as_secs_f64() * 1e3;
    Ok(Some([e.x, e.y, e.yaw]))
}

/// A picture of an episode: the plan with furniture, the topological path (green), ground truth
/// (black), estimate (red) and dead reckoning (blue), start (disc) and goal (cross).
pub fn draw_episode(ctx: &PlanContext, log: &EpisodeLog, goal: Point) -> Canvas {
    let mut c = draw_building(ctx.world.building(), 40.0);
    vfnav_sim::draw_furniture(&mut c, ctx.world.scene());
    let line = |c: &mut Canvas, pts: Vec<Point>, col, w| c.polyline(&pts, w, col);
    if let Some(first) = log.trajectory.first() {
        let mut topo = vec![[first.truth[0], first.truth[1]]];
        topo.extend_from_slice(&log.topo_points);
        topo.push(goal);
        if !log.topo_points.is_empty() {
            line(&mut c, topo, palette::PATH, 2.0);
        }
        c.disc([first.truth[0], first.truth[1]], 7.0, palette::TRUTH);
    }
    line(&mut c, log.trajectory.iter().map(|p| [p.odo[0], p.odo[1]]).collect(), palette::ODOMETRY, 2.0);
    line(&mut c, log.trajectory.iter().map(|p| [p.est[0], p.est[1]]).collect(), palette::ESTIMATE, 2.0);
    line(&mut c, log.trajectory.iter().map(|p| [p.truth[0], p.truth[1]]).collect(), palette::TRUTH, 2.5);
    c.cross(goal, 14.0, 3.0, if log.record.success { palette::PATH } else { palette::ESTIMATE });
    c
}

/// Drives the shortest-path expert (true pose) along `episode` while one localizer per entry of
/// `params` watches: the same noisy odometry for all and, for the visual modes, a score map per
/// step from one image descriptor of the step's panorama. Returns, per localizer, the per-step
/// errors and the distance driven (Table 3's protocol: the same trajectories for every
/// localization method; the expert never looks at an estimate, so each localizer's figures are
/// those of a run with it alone).
pub fn expert_trajectory(
    ctx: &PlanContext,
    encoders: Option<&Encoders>,
    episode: Episode,
    params: &[LocalizerParams],
    init: Init,
    env_seed: u64,
) -> anyhow::Result<Vec<LocAccumulator>> {
    let visual = params.iter().any(|p| p.mode != Mode::Odometry);
    let pano = match (visual, encoders) {
        (true, Some(e)) => Some((e.config().width as usize, e.config().height as usize)),
        (true, None) => bail!("visual localization needs the encoders"),
        _ => None,
    };
    let cfg =
        EnvConfig { panorama: pano, forward: None, max_steps: 500, jitter: false, ..EnvConfig::default() };
    let field = vfnav_policy::expert::expert_field(ctx.world.nav(), episode.goal)?;
    let mut env = Env::new(Arc::clone(&ctx.world), cfg, env_seed);
    env.reset(episode)?;
    let start = env.observation().pose;
    let mut locals =
        params.iter().map(|p| Local::new(ctx, p, init, start)).collect::<anyhow::Result<Vec<_>>>()?;
    let mut times = StepTimes::default();
    let mut accs = vec![LocAccumulator::default(); params.len()];
    // A global start or pure matching needs a first visual fix before the first move.
    let first_fix =
        |p: &LocalizerParams| p.mode == Mode::Matching || (p.mode != Mode::Odometry && init == Init::Global);
    if params.iter().any(first_fix) {
        let desc = describe(Nets { encoders, batch: None }, &env, &mut times)?;
        for (local, p) in locals.iter_mut().zip(params) {
            if first_fix(p) {
                localize_with(ctx, local, Some(&desc), CannOdometry::default(), &mut times)?;
            }
        }
    }
    while !env.is_done() {
        let a = vfnav_policy::expert::expert_action(&field, ctx.world.nav(), env.observation().pose, 0.2);
        if a == Action::Stop {
            break;
        }
        env.step(a)?;
        let o = env.observation().odometry;
        let odo = CannOdometry { d_m: o.d, theta_rad: o.theta, alpha_rad: o.alpha };
        let desc =
            if visual { Some(describe(Nets { encoders, batch: None }, &env, &mut times)?) } else { None };
        let truth = arr(env.observation().pose);
        for (local, acc) in locals.iter_mut().zip(&mut accs) {
            if let Some(e) = localize_with(ctx, local, desc.as_ref(), odo, &mut times)? {
                acc.add(e, truth);
            }
        }
    }
    for acc in &mut accs {
        acc.distance_m = env.path_m();
    }
    Ok(accs)
}
