//! The simulator-driven episode: a [`vfnav_nav::Navigator`] with the committed models (or any
//! modules) steps a [`vfnav_sim::Env`] until the episode ends, and what it did is recorded for
//! results.json, the plots and the localization tables.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, bail};
use vfnav_cann::{LocalizerParams, Mode};
use vfnav_descriptor::torch::Encoders;
use vfnav_floorplan::{Canvas, FloorPlan, Point, draw_building, palette};
use vfnav_metrics::{EpisodeOutcome, EpisodeRecord, LocAccumulator};
use vfnav_models::{BatchedController, Batcher, EncoderDescriber};
use vfnav_nav::{
    ImageDescriber, Init, Localization, MapLocalizer, Method, Modules, NavMap, NavOptions, Navigator,
    Observation, PoseInput, PoseSource, StepTimes, goal_planner, pose_source,
};
use vfnav_policy::TorchController;
use vfnav_sim::{Action, Env, EnvConfig, Episode, Pose, World, stable_hash};

use crate::perturb::Perturbation;

/// How the policy's action is chosen each step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Actions {
    /// Drawn from the policy's distribution (as PPO trained it, and as habitat-baselines
    /// evaluates), with a generator seeded per episode: the default.
    #[default]
    Sample,
    /// The most likely action.
    Greedy,
}

/// Knobs of an evaluation episode: the navigator's own ([`NavOptions`]) and how the episode is
/// run.
#[derive(Clone, Debug)]
pub struct EpisodeOptions {
    /// The navigator's options.
    pub nav: NavOptions,
    /// Use the true pose whatever the method (a diagnostic).
    pub pose_gt: bool,
    /// Localization start.
    pub init: Init,
    /// Keep the trajectory for plots.
    pub record_trajectory: bool,
    /// Keep the per-step record of a replay page ([`crate::replay::Replay`]: poses, short-term
    /// goals, actions, pictures, score map and activity; `vfnav navigate`, `vfnav eval --plots`).
    pub record_replay: bool,
    /// Step limit (docs/PROTOCOL.md: 500).
    pub max_steps: usize,
    /// How the policy's actions are chosen.
    pub actions: Actions,
    /// The softmax temperature of sampled actions (1: the policy's own distribution; below 1
    /// sharper, towards the greedy choice). Greedy actions ignore it.
    pub temperature: f32,
    /// Shut one door of the plan's door path in the world (drawn per episode); the navigator's
    /// map still has it open (`vfnav eval --shut-door`).
    pub shut_door: bool,
    /// Carry the robot, unknown to it, to a random free place in another room once it has
    /// driven half the episode's geodesic (`vfnav eval --kidnap`).
    pub kidnap: bool,
    /// The robot's noise and the camera's effects (`vfnav eval --perturb`; a map error or a
    /// furniture density is the plan context's, [`PlanContext::perturbed`]).
    pub perturb: Perturbation,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        Self {
            nav: NavOptions::default(),
            pose_gt: false,
            init: Init::Known,
            record_trajectory: false,
            record_replay: false,
            max_steps: 500,
            actions: Actions::Sample,
            temperature: 1.0,
            shut_door: false,
            kidnap: false,
            perturb: Perturbation::None,
        }
    }
}

/// A fix: the estimate within this distance of the truth, metres …
pub const FIX_M: f64 = 1.0;
/// … for this many steps in a row.
pub const FIX_STEPS: u64 = 5;

/// What one plan needs, built once and shared by its episodes.
pub struct PlanContext {
    /// The furnished world.
    pub world: Arc<World>,
    /// The navigator's view of the plan (graph, grid, map descriptors).
    pub map: NavMap,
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
        Self::from_world(world, encoders, cache)
    }

    /// The context of `plan` under a map error or a furniture density (`vfnav eval --perturb`):
    /// the world is furnished from the factor's world plan, the navigator's map (graph, grid and
    /// descriptors) is built from its map plan; and what the factor changed, for the log. Other
    /// factors give [`PlanContext::new`]'s context.
    pub fn perturbed(
        plan: &FloorPlan,
        seed: u64,
        perturb: &Perturbation,
        encoders: Option<&Encoders>,
        cache: Option<&Path>,
    ) -> anyhow::Result<(Self, Option<String>)> {
        let plans = perturb.plans(plan, seed)?;
        let world = Arc::new(
            World::furnished_with(&plans.world, &perturb.furnish(), seed)
                .with_context(|| format!("furnishing plan {}", plan.name))?,
        );
        let ctx = if plans.map == plans.world {
            Self::from_world(world, encoders, cache)?
        } else {
            let building =
                vfnav_floorplan::Building::new(plans.map, vfnav_floorplan::BuildingParams::default())
                    .with_context(|| format!("the perturbed map of {}", plan.name))?;
            Self::with_map(world, building, &format!("the perturbed map of {}", plan.name), encoders, cache)?
        };
        Ok((ctx, plans.change))
    }

    /// The context of a world already made (a scene read from a file, say).
    pub fn from_world(
        world: Arc<World>,
        encoders: Option<&Encoders>,
        cache: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let (building, name) = (world.building().clone(), world.scene().plan.name.clone());
        Self::with_map(world, building, &name, encoders, cache)
    }

    /// `world` with the navigator's map of `building` (`what`, for messages): graph, grid and,
    /// with `encoders`, the map descriptors.
    fn with_map(
        world: Arc<World>,
        building: vfnav_floorplan::Building,
        what: &str,
        encoders: Option<&Encoders>,
        cache: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let mut map = NavMap::from_building(building)?;
        if let Some(e) = encoders {
            map = vfnav_models::describe_map(map, e, cache)
                .with_context(|| format!("map descriptors of {what}"))?;
        }
        Ok(Self { world, map })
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
    /// The replay record (with [`EpisodeOptions::record_replay`]), captioned as the episode picture.
    pub replay: Option<crate::replay::Replay>,
}

/// One replay row of the state `env` and `nav` are in now (the action is filled in when taken).
fn replay_step(
    env: &Env,
    nav: &Navigator<'_>,
    odo: [f64; 3],
    heat: &mut Option<crate::replay::HeatGrid>,
) -> anyhow::Result<crate::replay::ReplayStep> {
    use crate::replay::{heat_grid, png_data_url, pooled};
    let o = env.observation();
    let (mut scores, mut activity) = (None, None);
    if let Some(s) = nav.snapshot() {
        let (g, f) = heat_grid(&s);
        heat.get_or_insert(g);
        scores = s.scores.as_ref().map(|v| pooled(v, &s, f, false));
        activity = s.activity.as_ref().map(|v| pooled(v, &s, f, true));
    }
    Ok(crate::replay::ReplayStep {
        truth: arr(o.pose),
        est: arr(nav.estimate()),
        odo,
        target: None,
        action: None,
        trusted: nav.trusted(),
        scores,
        activity,
        panorama: o.panorama.as_ref().map(png_data_url).transpose()?,
        forward: o.forward.as_ref().map(png_data_url).transpose()?,
    })
}

fn arr(p: Pose) -> [f64; 3] {
    [p.x, p.y, p.yaw]
}

/// Runs one episode of `method` in `ctx` with `controller` (reset here) and, for the methods that
/// localize visually, `encoders`.
pub fn run_episode(
    ctx: &PlanContext,
    encoders: Option<&Encoders>,
    controller: &mut TorchController,
    episode: Episode,
    method: Method,
    opts: &EpisodeOptions,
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

impl<'a> Nets<'a> {
    /// The image branch of these networks, if there are encoders.
    fn describer(self) -> Option<EncoderDescriber<'a>> {
        self.encoders.map(|encoders| EncoderDescriber { encoders, batch: self.batch })
    }
}

/// The navigator's view of the simulator's current observation.
fn observation(env: &Env, odometry: vfnav_core::Odometry, collided: bool) -> Observation<'_> {
    let o = env.observation();
    Observation {
        panorama: o.panorama.as_ref(),
        forward: o.forward.as_ref(),
        odometry,
        collided,
        truth: Some(o.pose),
    }
}

/// The world an episode runs in: the plan's, or (with `shut_door`) a copy with one door of the
/// plan's door path from start to goal closed, drawn from `seed` among those whose leaf leaves
/// the start and the goal free. Returns the door shut.
fn episode_world(
    ctx: &PlanContext,
    episode: &Episode,
    shut_door: bool,
    seed: u64,
) -> anyhow::Result<(Arc<World>, Option<usize>)> {
    if !shut_door {
        return Ok((Arc::clone(&ctx.world), None));
    }
    let start = [episode.start.x, episode.start.y];
    let doors = ctx.map.topo().door_path(start, episode.goal).map(|p| p.doors).unwrap_or_default();
    if doors.is_empty() {
        return Ok((Arc::clone(&ctx.world), None));
    }
    // The drawn door, or the next on the path whose leaf leaves start and goal free (a start in
    // a doorway would stand inside the shut leaf).
    let first = (stable_hash(&seed.to_le_bytes()) % doors.len() as u64) as usize;
    for k in 0..doors.len() {
        let d = doors[(first + k) % doors.len()];
        let world = ctx.world.with_doors_shut(&[d]).with_context(|| format!("shutting door {d}"))?;
        if world.nav().is_free(start) && world.nav().is_free(episode.goal) {
            return Ok((Arc::new(world), Some(d)));
        }
    }
    Ok((Arc::clone(&ctx.world), None))
}

/// [`run_episode`] with its networks in `nets`.
pub fn run_episode_with(
    ctx: &PlanContext,
    nets: Nets<'_>,
    controller: &mut TorchController,
    episode: Episode,
    method: Method,
    opts: &EpisodeOptions,
    env_seed: u64,
) -> anyhow::Result<EpisodeLog> {
    let loc = if opts.pose_gt { Localization::GroundTruth } else { method.localization() };
    let pano = if loc.is_visual() {
        let e = nets.encoders.context("this method localizes with the encoders, none loaded")?;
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
        robot: opts.perturb.robot(EnvConfig::default().robot),
        effects: opts.perturb.effects(env_seed ^ 0xcafe_f00d),
        ..EnvConfig::default()
    };
    let goal = episode.goal;
    let (world, shut) = episode_world(ctx, &episode, opts.shut_door, env_seed)?;
    // With a door shut, the shortest way left (none: the robot should say so).
    let mut geodesic = episode.geodesic_m;
    let mut reachable = true;
    if shut.is_some() {
        let d = world.distance_field(goal)?.at([episode.start.x, episode.start.y]);
        reachable = d.is_finite();
        if reachable {
            geodesic = d;
        }
    }
    let cfg = EnvConfig { unreachable_goals: !reachable, ..cfg };
    let mut env = Env::new(world, cfg, env_seed);
    let plan_name = episode.plan.clone();
    let index = episode.index;
    env.reset(episode).context("starting the episode")?;
    match opts.actions {
        // Seeded by the episode, not by the worker that happens to run it.
        Actions::Sample => controller.sample_actions_at(env_seed ^ 0x5eed_ac71, opts.temperature)?,
        Actions::Greedy => controller.greedy_actions(),
    }
    let start = env.observation().pose;
    let nav_opts = NavOptions { step_m: env.config().robot.step_m, ..opts.nav.clone() };

    let pose = pose_source(loc, &ctx.map, &opts.nav.localizer, opts.nav.relocalize, opts.init, start)?;
    let planner = goal_planner(method.planning(), &ctx.map, &opts.nav);
    let describer = nets.describer().map(|d| Box::new(d) as Box<dyn ImageDescriber + '_>);
    let controller: Box<dyn vfnav_core::Controller + '_> = match nets.batch {
        None => Box::new(controller),
        Some(batch) => Box::new(BatchedController { controller, batch }),
    };
    let modules = Modules { describer, pose, planner, controller };
    let mut nav = Navigator::new(modules, goal, start, &nav_opts);
    nav.begin(&observation(&env, vfnav_core::Odometry::default(), false))?;
    let topo_points = match method.planning() {
        vfnav_nav::Planning::Topo => {
            ctx.map.topo().door_path([start.x, start.y], goal).map(|p| p.points).unwrap_or_default()
        }
        _ => Vec::new(),
    };

    let mut acc = LocAccumulator::default();
    let mut dead = start;
    let mut trajectory = Vec::new();
    if opts.record_trajectory {
        trajectory.push(TrajPoint { truth: arr(start), est: arr(nav.estimate()), odo: arr(dead) });
    }
    let mut replay = opts.record_replay.then(|| {
        crate::replay::Replay::new(env.world().building(), method.name(), goal, topo_points.clone())
    });
    let mut heat = None;
    if let Some(r) = replay.as_mut() {
        r.steps.push(replay_step(&env, &nav, arr(dead), &mut heat)?);
    }
    let mut sim_ms = 0.0;
    let mut success = false;
    let mut no_way = false;
    // Where the pose must be found: from the start (unknown start) or from a kidnap.
    let mut fix_from = (opts.init == Init::Global && loc.is_visual()).then_some(0u64);
    let (mut fix_after, mut streak) = (None::<u64>, 0u64);
    let mut kidnapped_at = None::<u64>;
    while !env.is_done() {
        if opts.kidnap && kidnapped_at.is_none() && env.path_m() >= geodesic * 0.5 {
            let field = env.world().distance_field(goal)?;
            if let Some(p) =
                env.kidnap_pose(env_seed ^ 0x6b1d_4a9e).filter(|p| field.at([p.x, p.y]).is_finite())
            {
                let driven = env.path_m();
                env.kidnap(p).context("kidnapping the robot")?;
                let k = env.observation().steps as u64;
                kidnapped_at = Some(k);
                // The best a robot could do: what it drove, then the shortest way from where it
                // was put down.
                geodesic = driven + field.at([p.x, p.y]);
                fix_from = Some(k);
                (fix_after, streak) = (None, 0);
            }
        }
        let forward = env.observation().forward.as_ref().context("no forward image")?;
        let decision = nav.decide(forward)?;
        let action = decision.action;
        if let Some(last) = replay.as_mut().and_then(|r| r.steps.last_mut()) {
            last.action = Some(format!("{action:?}").to_lowercase());
            last.target = Some(decision.goal);
        }
        no_way = decision.plan.no_way && action == Action::Stop;
        let t0 = Instant::now();
        let r = env.step(action)?;
        sim_ms += t0.elapsed().as_secs_f64() * 1e3;
        success = r.success;
        let o = env.observation().odometry;
        dead = o.apply(dead);
        if !(r.done && action == Action::Stop) {
            // After the final STOP the episode is over; the last estimate stands.
            nav.observe(&observation(&env, o, r.collided))?;
        }
        let truth = arr(env.observation().pose);
        let est = arr(nav.estimate());
        if loc != Localization::GroundTruth {
            acc.add(est, truth);
        }
        if let Some(k0) = fix_from
            && fix_after.is_none()
        {
            let step = env.observation().steps as u64;
            if (est[0] - truth[0]).hypot(est[1] - truth[1]) <= FIX_M {
                streak += 1;
                // Five in a row, or within 1 m when the episode ends.
                if streak >= FIX_STEPS || env.is_done() {
                    fix_after = Some((step + 1 - streak).saturating_sub(k0));
                }
            } else {
                streak = 0;
            }
        }
        if opts.record_trajectory {
            trajectory.push(TrajPoint { truth, est, odo: arr(dead) });
        }
        if let Some(r) = replay.as_mut() {
            r.steps.push(replay_step(&env, &nav, arr(dead), &mut heat)?);
        }
    }
    if let Some(r) = replay.as_mut() {
        r.heat = heat;
    }
    let obs = env.observation();
    // Without a way, the distance left is measured in the plan's world (the door open).
    let d_end = if reachable {
        env.distance_to_goal()
    } else {
        ctx.world.distance_field(goal)?.at([obs.pose.x, obs.pose.y])
    };
    let outcome = EpisodeOutcome {
        // Without a way, the right end is to stop and say so.
        success: if reachable { success } else { no_way },
        geodesic_m: geodesic,
        path_m: env.path_m(),
        d_start_m: geodesic,
        d_end_m: d_end,
    };
    acc.distance_m = env.path_m();
    let record = EpisodeRecord {
        shut_door: shut,
        reachable,
        reported_no_way: no_way,
        doors_found_shut: nav.shut_doors(),
        kidnapped_at,
        fix_after,
        needs_fix: fix_from.is_some(),
        restarts: nav.restarts(),
        ..EpisodeRecord::new(&plan_name, index, &outcome, obs.steps as u64, env.collisions() as u64)
    };
    let mut times = nav.times();
    times.sim_ms = sim_ms;
    let mut log = EpisodeLog {
        record,
        loc: (loc != Localization::GroundTruth).then_some(acc),
        trajectory,
        topo_points,
        times,
        policy_calls: nav.policy_calls(),
        replay: None,
    };
    // The replay's caption is the episode picture's.
    log.replay =
        replay.map(|r| crate::replay::Replay { caption: crate::nav_eval::episode_caption(&log), ..r });
    Ok(log)
}

/// A picture of an episode: the plan with furniture, the topological path (green), ground truth
/// (black), estimate (red) and dead reckoning (blue), start (disc) and goal (cross).
pub fn draw_episode(ctx: &PlanContext, log: &EpisodeLog, goal: Point) -> Canvas {
    let mut c = draw_building(ctx.world.building(), 40.0);
    vfnav_sim::draw_furniture(&mut c, ctx.world.scene());
    // The door shut at run time (`--shut-door`) as the robot met it, and the doors it found shut.
    let doors = &ctx.world.scene().plan.doors;
    if let Some(d) = log.record.shut_door.and_then(|d| doors.get(d)) {
        c.line(d.a, d.b, 6.0, palette::DOOR_CLOSED);
    }
    for d in log.record.doors_found_shut.iter().filter_map(|&d| doors.get(d)) {
        let m = [(d.a[0] + d.b[0]) / 2.0, (d.a[1] + d.b[1]) / 2.0];
        c.cross(m, 10.0, 2.0, palette::DOOR_CLOSED);
    }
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
    // The room numbers again, over the furniture and the paths.
    c.room_numbers(ctx.world.building());
    c
}

/// What each colour of [`draw_episode`]'s picture means, for the key under its caption.
pub fn episode_key() -> Vec<(String, [u8; 3])> {
    let mut k = vec![
        ("true path (disc: start)".to_string(), palette::TRUTH),
        ("estimate".to_string(), palette::ESTIMATE),
        ("odometry".to_string(), palette::ODOMETRY),
        ("door path planned, goal X (red: failed)".to_string(), palette::PATH),
        ("furniture".to_string(), [120, 120, 140]),
    ];
    k.extend(vfnav_floorplan::plan_key());
    k.push(("x on a door: marked shut by the robot".to_string(), palette::DOOR_CLOSED));
    k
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
        params.iter().map(|p| MapLocalizer::new(&ctx.map, p, init, start)).collect::<Result<Vec<_>, _>>()?;
    let mut describer = Nets { encoders, batch: None }.describer();
    let mut describe = |env: &Env| -> anyhow::Result<vfnav_descriptor::Descriptor> {
        let d = describer.as_mut().context("visual localization needs the encoders")?;
        let pano = env.observation().panorama.as_ref().context("no panorama")?;
        d.describe(pano).map_err(|e| anyhow::anyhow!(e))
    };
    let mut times = StepTimes::default();
    let mut accs = vec![LocAccumulator::default(); params.len()];
    // A global start or pure matching needs a first visual fix before the first move.
    if locals.iter().any(PoseSource::needs_first_fix) {
        let desc = describe(&env)?;
        let input =
            PoseInput { odometry: vfnav_core::Odometry::default(), descriptor: Some(&desc), truth: None };
        for local in locals.iter_mut().filter(|l| l.needs_first_fix()) {
            local.update(&input, &mut times).map_err(|e| anyhow::anyhow!(e))?;
        }
    }
    while !env.is_done() {
        let a = vfnav_policy::expert::expert_action(&field, ctx.world.nav(), env.observation().pose, 0.2);
        if a == Action::Stop {
            break;
        }
        env.step(a)?;
        let odometry = env.observation().odometry;
        let desc = if visual { Some(describe(&env)?) } else { None };
        let truth = arr(env.observation().pose);
        let input = PoseInput { odometry, descriptor: desc.as_ref(), truth: None };
        for (local, acc) in locals.iter_mut().zip(&mut accs) {
            if let Some(e) = local.update(&input, &mut times).map_err(|e| anyhow::anyhow!(e))? {
                acc.add(arr(e), truth);
            }
        }
    }
    for acc in &mut accs {
        acc.distance_m = env.path_m();
    }
    Ok(accs)
}
