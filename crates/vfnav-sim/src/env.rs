//! Worlds (a scene ready to simulate), episodes, and the environment API for learning and
//! evaluation, single and batched.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Point};

use crate::error::{Result, SimError};
use crate::furnish::{FurnishParams, furnish};
use crate::navgrid::{DistanceField, NavGrid, NavParams};
use crate::render::{CameraParams, Image, Photometric, Renderer};
use crate::robot::{Action, Odometry, Pose, RobotParams, step};
use crate::scene::Scene;
use vfnav_core::stable_hash;

/// A scene with everything needed to simulate it: the analysed building, the robot's free space,
/// the renderer, and a cache of geodesic distance fields. Immutable apart from the cache; share it
/// with `Arc`.
#[derive(Debug)]
pub struct World {
    scene: Scene,
    building: Building,
    nav: NavGrid,
    renderer: Renderer,
    /// Fine-grid free cells of each room (index = room id).
    room_free: Vec<Vec<u32>>,
    fields: Mutex<HashMap<usize, Arc<DistanceField>>>,
}

/// At most this many distance fields are cached per world.
const FIELD_CACHE: usize = 512;

impl World {
    /// Prepares `scene` for simulation.
    pub fn new(scene: Scene, nav: NavParams, cam: CameraParams) -> Result<Self> {
        let building = Building::new(scene.plan.clone(), BuildingParams::default())?;
        let nav = NavGrid::new(&scene.plan, &scene.furniture, nav)?;
        let renderer = Renderer::new(&scene, cam)?;
        let mut room_free = vec![Vec::new(); building.rooms().len()];
        let s = *nav.spec();
        for (k, &free) in nav.free_cells().iter().enumerate() {
            if free {
                let (i, j) = s.cell(k);
                if let Some(r) = building.room_at(s.center(i, j)) {
                    room_free[r].push(k as u32);
                }
            }
        }
        Ok(Self { scene, building, nav, renderer, room_free, fields: Mutex::new(HashMap::new()) })
    }

    /// Furnishes `plan` from `seed` with default parameters and prepares it.
    pub fn furnished(plan: &FloorPlan, seed: u64) -> Result<Self> {
        Self::furnished_with(plan, &FurnishParams::default(), seed)
    }

    /// Furnishes `plan` from `seed` with `params` (a furniture density, say) and prepares it.
    pub fn furnished_with(plan: &FloorPlan, params: &FurnishParams, seed: u64) -> Result<Self> {
        Self::from_scene(furnish(plan, params, seed)?)
    }

    /// `scene` with the default robot and camera, its walls as high as its plan's ceiling
    /// (`CameraParams::for_plan`).
    pub fn from_scene(scene: Scene) -> Result<Self> {
        let cam = CameraParams::for_plan(&scene.plan);
        Self::new(scene, NavParams::default(), cam)
    }

    /// This world with the plan's doors `doors` (indices) closed, as a robot may find them: a
    /// closed door blocks motion and sight and is drawn as a leaf. The navigator's map keeps
    /// the plan as it was. Errors name a door the plan does not have.
    pub fn with_doors_shut(&self, doors: &[usize]) -> Result<Self> {
        let mut scene = self.scene.clone();
        for &d in doors {
            let n = scene.plan.doors.len();
            let door = scene.plan.doors.get_mut(d).ok_or_else(|| SimError::Param {
                name: "doors",
                reason: format!("door {d} does not exist (the plan has {n})"),
            })?;
            door.open = false;
        }
        Self::new(scene, *self.nav.params(), *self.renderer.camera())
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The building (0.1 m analysis).
    pub fn building(&self) -> &Building {
        &self.building
    }

    /// The robot's free space.
    pub fn nav(&self) -> &NavGrid {
        &self.nav
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Rooms with room for the robot to stand in.
    pub fn rooms_with_space(&self) -> Vec<usize> {
        (0..self.room_free.len()).filter(|&r| !self.room_free[r].is_empty()).collect()
    }

    /// The distance field to `goal` (cached per fine-grid cell of the goal).
    pub fn distance_field(&self, goal: Point) -> Result<Arc<DistanceField>> {
        let s = self.nav.spec();
        let key = s.locate(goal).map(|(i, j)| s.index(i, j));
        if let Some(k) = key
            && let Ok(cache) = self.fields.lock()
            && let Some(f) = cache.get(&k)
            && f.goal() == goal
        {
            return Ok(f.clone());
        }
        let field = Arc::new(self.nav.distance_field(goal)?);
        if let (Some(k), Ok(mut cache)) = (key, self.fields.lock()) {
            if cache.len() >= FIELD_CACHE {
                cache.clear();
            }
            cache.insert(k, field.clone());
        }
        Ok(field)
    }

    fn random_free_point(&self, room: usize, rng: &mut ChaCha8Rng) -> Point {
        let cells = &self.room_free[room];
        let k = cells[rng.random_range(0..cells.len())] as usize;
        let s = self.nav.spec();
        let (i, j) = s.cell(k);
        let c = s.center(i, j);
        // Anywhere inside the cell.
        let h = s.res * 0.49;
        [c[0] + rng.random_range(-h..h), c[1] + rng.random_range(-h..h)]
    }
}

/// One navigation task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The plan's name.
    pub plan: String,
    /// Index within the plan's episodes.
    pub index: u64,
    /// Start pose.
    pub start: Pose,
    /// Goal point.
    pub goal: Point,
    /// Geodesic start–goal distance in the furnished scene (robot radius inflated), metres.
    pub geodesic_m: f64,
    /// Room of the start.
    pub start_room: usize,
    /// Room of the goal.
    pub goal_room: usize,
}

/// Knobs of the episode samplers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeParams {
    /// Shortest geodesic start–goal distance, metres.
    pub min_geodesic_m: f64,
    /// Longest, metres.
    pub max_geodesic_m: f64,
    /// Whether start and goal must be in different rooms.
    pub different_rooms: bool,
    /// Give up after this many tries.
    pub max_tries: usize,
    /// Share of episodes whose goal is the centre of an open door between two rooms, the start
    /// in one of them (the navigator's short-term goals, Algorithm 1); the rest are free points.
    /// A plan without such a door gives free-point goals only.
    pub door_goals: f64,
}

impl EpisodeParams {
    /// The evaluation protocol (§5.1): different rooms, geodesic ≥ 3 m.
    pub fn evaluation() -> Self {
        Self {
            min_geodesic_m: 3.0,
            max_geodesic_m: f64::INFINITY,
            different_rooms: true,
            max_tries: 400,
            door_goals: 0.0,
        }
    }

    /// The policy's training task: goals 1–8 m away, in the same room or through a door.
    pub fn short_goals() -> Self {
        Self {
            min_geodesic_m: 1.0,
            max_geodesic_m: 8.0,
            different_rooms: false,
            max_tries: 400,
            door_goals: 0.0,
        }
    }

    /// The policy's task with `share` of the goals at door centres (see [`Self::door_goals`]).
    pub fn with_door_goals(self, share: f64) -> Self {
        Self { door_goals: share, ..self }
    }
}

/// Samples episode `index` of `world` for `seed`: deterministic from (plan, seed, index).
pub fn sample_episode(world: &World, seed: u64, index: u64, params: &EpisodeParams) -> Result<Episode> {
    let rooms = world.rooms_with_space();
    let name = &world.scene.plan.name;
    if rooms.len() < 2 && params.different_rooms || rooms.is_empty() {
        return Err(SimError::NoEpisodes {
            plan: name.clone(),
            reason: format!("{} room(s) with space for the robot; need two", rooms.len()),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ stable_hash(name.as_bytes()) ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15),
    );
    // Only a run that asks for door goals draws for them: free-point episodes stay as they were.
    if params.door_goals > 0.0
        && rng.random::<f64>() < params.door_goals
        && let Some(ep) = sample_door_episode(world, &mut rng, index, params)?
    {
        return Ok(ep);
    }
    for _ in 0..params.max_tries {
        let goal_room = rooms[rng.random_range(0..rooms.len())];
        let goal = world.random_free_point(goal_room, &mut rng);
        let field = world.distance_field(goal)?;
        for _ in 0..16 {
            let start_room = rooms[rng.random_range(0..rooms.len())];
            if params.different_rooms && start_room == goal_room {
                continue;
            }
            if let Some(ep) = try_start(world, &mut rng, &field, (start_room, goal_room), goal, index, params)
            {
                return Ok(ep);
            }
        }
    }
    Err(SimError::NoEpisodes {
        plan: name.clone(),
        reason: format!(
            "no start and goal {} m apart (geodesic, {} rooms) found in {} tries",
            params.min_geodesic_m,
            if params.different_rooms { "different" } else { "any" },
            params.max_tries
        ),
    })
}

/// A start drawn in `rooms.0` for `goal` (in `rooms.1`): the episode if its geodesic distance
/// (from `field`) is within the bounds of `params`.
fn try_start(
    world: &World,
    rng: &mut ChaCha8Rng,
    field: &DistanceField,
    (start_room, goal_room): (usize, usize),
    goal: Point,
    index: u64,
    params: &EpisodeParams,
) -> Option<Episode> {
    let p = world.random_free_point(start_room, rng);
    let d = field.at(p);
    if !(d.is_finite() && d >= params.min_geodesic_m && d <= params.max_geodesic_m) {
        return None;
    }
    let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    Some(Episode {
        plan: world.scene.plan.name.clone(),
        index,
        start: Pose { x: p[0], y: p[1], yaw },
        goal,
        geodesic_m: d,
        start_room,
        goal_room,
    })
}

/// An episode whose goal is the centre of an open door between two rooms with space, the start in
/// one of them; `None` if the plan has no such door or no start fits the distance bounds.
fn sample_door_episode(
    world: &World,
    rng: &mut ChaCha8Rng,
    index: u64,
    params: &EpisodeParams,
) -> Result<Option<Episode>> {
    let doors: Vec<(Point, usize, usize)> = world
        .building
        .doors()
        .iter()
        .filter(|d| d.open && world.nav.is_free(d.center))
        .filter_map(|d| d.rooms().map(|(a, b)| (d.center, a, b)))
        .filter(|&(_, a, b)| !world.room_free[a].is_empty() && !world.room_free[b].is_empty())
        .collect();
    if doors.is_empty() {
        return Ok(None);
    }
    for _ in 0..params.max_tries.div_ceil(16) {
        let (goal, a, b) = doors[rng.random_range(0..doors.len())];
        let field = world.distance_field(goal)?;
        for _ in 0..16 {
            let (start_room, goal_room) = if rng.random::<bool>() { (a, b) } else { (b, a) };
            if let Some(ep) = try_start(world, rng, &field, (start_room, goal_room), goal, index, params) {
                return Ok(Some(ep));
            }
        }
    }
    Ok(None)
}

/// What the environment renders and how it rewards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Panorama size (width, height), or none.
    pub panorama: Option<(usize, usize)>,
    /// Forward camera size (width, height), or none.
    pub forward: Option<(usize, usize)>,
    /// The robot.
    pub robot: RobotParams,
    /// Steps before the episode ends unsuccessfully.
    pub max_steps: usize,
    /// Success radius around the goal when STOP is called, metres.
    pub success_m: f64,
    /// Per-step slack penalty.
    pub slack_reward: f64,
    /// Bonus on success.
    pub success_reward: f64,
    /// Photometric jitter per episode (training).
    pub jitter: bool,
    /// Whether [`Env::reset`] accepts a goal the start cannot reach (a door shut on the only
    /// way, `vfnav eval --shut-door`): distances to the goal are then infinite, rewards 0.
    pub unreachable_goals: bool,
    /// What a real camera does to every picture (panorama and forward image), drawn anew each
    /// step from the effects' seed and the step (`vfnav eval --perturb exposure=…|blur=…|pixel-noise=…`).
    pub effects: Option<crate::photo::CameraEffects>,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            panorama: Some((256, 64)),
            forward: Some((64, 64)),
            robot: RobotParams::default(),
            max_steps: 500,
            success_m: 0.3,
            slack_reward: 0.01,
            success_reward: 2.5,
            jitter: false,
            unreachable_goals: false,
            effects: None,
        }
    }
}

/// What the robot perceives after a step (ground truth included for training and metrics).
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The panorama, when configured.
    pub panorama: Option<Image>,
    /// The forward camera, when configured.
    pub forward: Option<Image>,
    /// Odometry of the last step (zero after reset).
    pub odometry: Odometry,
    /// True pose.
    pub pose: Pose,
    /// The goal.
    pub goal: Point,
    /// Steps taken.
    pub steps: usize,
}

/// The outcome of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// Reward (docs/POLICY.md).
    pub reward: f64,
    /// Whether the episode is over.
    pub done: bool,
    /// Whether it ended with STOP within the success radius.
    pub success: bool,
    /// Whether the move was blocked.
    pub collided: bool,
    /// Geodesic distance to the goal after the step, metres.
    pub distance_m: f64,
}

/// One robot in one world.
#[derive(Debug)]
pub struct Env {
    world: Arc<World>,
    config: EnvConfig,
    rng: ChaCha8Rng,
    episode: Option<(Episode, Arc<DistanceField>)>,
    obs: Observation,
    prev_dist: f64,
    done: bool,
    photometric: Photometric,
    path_m: f64,
    collisions: usize,
}

impl Env {
    /// An environment in `world`; `seed` drives actuation and odometry noise and jitter.
    pub fn new(world: Arc<World>, config: EnvConfig, seed: u64) -> Self {
        Self {
            world,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            episode: None,
            obs: Observation {
                panorama: config.panorama.map(|(w, h)| Image::new(w, h)),
                forward: config.forward.map(|(w, h)| Image::new(w, h)),
                odometry: Odometry::default(),
                pose: Pose::default(),
                goal: [0.0, 0.0],
                steps: 0,
            },
            prev_dist: f64::INFINITY,
            done: true,
            photometric: Photometric::IDENTITY,
            path_m: 0.0,
            collisions: 0,
        }
    }

    /// The world.
    pub fn world(&self) -> &Arc<World> {
        &self.world
    }

    /// Moves to another world (the next `reset` starts there).
    pub fn set_world(&mut self, world: Arc<World>) {
        self.world = world;
        self.episode = None;
        self.done = true;
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    fn render(&mut self) {
        let pose = self.obs.pose;
        // The sensor noise differs from step to step, the rest of the effects stay.
        let effects = self.config.effects.map(|e| crate::photo::CameraEffects {
            seed: stable_hash(&[e.seed.to_le_bytes(), (self.obs.steps as u64).to_le_bytes()].concat()),
            ..e
        });
        let vfov = match self.world.renderer().camera().projection {
            crate::render::Projection::Equirect { vfov_deg } => vfov_deg,
            _ => 90.0,
        };
        if let Some(img) = self.obs.panorama.as_mut() {
            self.world.renderer().panorama(pose, img.width, img.height, img);
            self.photometric.apply(img);
            if let Some(e) = &effects {
                e.apply(img, vfov);
            }
        }
        if let Some(img) = self.obs.forward.as_mut() {
            self.world.renderer().forward(pose, img.width, img.height, img);
            self.photometric.apply(img);
            if let Some(e) = &effects {
                e.apply(img, 90.0);
            }
        }
    }

    /// Starts `episode`. Fails if its start is not free space or (unless
    /// [`EnvConfig::unreachable_goals`]) its goal is unreachable.
    pub fn reset(&mut self, episode: Episode) -> Result<&Observation> {
        let s = episode.start;
        if !self.world.nav().is_free([s.x, s.y]) {
            return Err(SimError::NotFree { what: "start", x: s.x, y: s.y });
        }
        let field = self.world.distance_field(episode.goal)?;
        let d = field.at([s.x, s.y]);
        if !d.is_finite() && !self.config.unreachable_goals {
            return Err(SimError::NoEpisodes {
                plan: episode.plan.clone(),
                reason: format!(
                    "goal ({:.2}, {:.2}) unreachable from the start",
                    episode.goal[0], episode.goal[1]
                ),
            });
        }
        self.photometric =
            if self.config.jitter { Photometric::random(&mut self.rng) } else { Photometric::IDENTITY };
        self.obs.pose = s;
        self.obs.goal = episode.goal;
        self.obs.odometry = Odometry::default();
        self.obs.steps = 0;
        self.prev_dist = d;
        self.done = false;
        self.path_m = 0.0;
        self.collisions = 0;
        self.episode = Some((episode, field));
        self.render();
        Ok(&self.obs)
    }

    /// Carries the robot to `pose` without it sensing the move (a kidnapped robot): odometry
    /// stays that of the last action, the panorama and forward image are rendered anew, the path
    /// length and collisions go on. Fails when no episode is running or `pose` is not free space.
    pub fn kidnap(&mut self, pose: Pose) -> Result<&Observation> {
        if self.episode.is_none() || self.done {
            return Err(SimError::Param { name: "kidnap", reason: "no episode running".into() });
        }
        let finite = pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite();
        if !(finite && self.world.nav().is_free([pose.x, pose.y])) {
            return Err(SimError::NotFree { what: "kidnap pose", x: pose.x, y: pose.y });
        }
        self.obs.pose = pose;
        self.prev_dist = self.distance_to_goal();
        self.render();
        Ok(&self.obs)
    }

    /// A free pose in a room other than the robot's, drawn from `seed`: where a kidnapped robot
    /// is put down (`None` when no other room has space).
    pub fn kidnap_pose(&self, seed: u64) -> Option<Pose> {
        let here = self.world.building().room_at([self.obs.pose.x, self.obs.pose.y]);
        let rooms: Vec<usize> =
            self.world.rooms_with_space().into_iter().filter(|&r| Some(r) != here).collect();
        if rooms.is_empty() {
            return None;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let room = rooms[rng.random_range(0..rooms.len())];
        let p = self.world.random_free_point(room, &mut rng);
        let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.world.nav().is_free(p).then_some(Pose { x: p[0], y: p[1], yaw })
    }

    /// The current observation.
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// The current episode.
    pub fn episode(&self) -> Option<&Episode> {
        self.episode.as_ref().map(|e| &e.0)
    }

    /// Geodesic distance from the robot to the goal, metres.
    pub fn distance_to_goal(&self) -> f64 {
        self.episode.as_ref().map_or(f64::INFINITY, |(_, f)| f.at([self.obs.pose.x, self.obs.pose.y]))
    }

    /// Path length so far, metres.
    pub fn path_m(&self) -> f64 {
        self.path_m
    }

    /// Collisions so far.
    pub fn collisions(&self) -> usize {
        self.collisions
    }

    /// Whether the episode is over.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Takes one action. Fails when no episode is running.
    pub fn step(&mut self, action: Action) -> Result<StepResult> {
        let Some((_, field)) = self.episode.as_ref() else {
            return Err(SimError::Param { name: "action", reason: "no episode: call reset first".into() });
        };
        if self.done {
            return Err(SimError::Param { name: "action", reason: "the episode is over: call reset".into() });
        }
        let field = field.clone();
        let m = step(self.world.nav(), &self.config.robot, self.obs.pose, action, &mut self.rng);
        self.path_m += m.truth.d;
        self.collisions += usize::from(m.collided);
        self.obs.pose = m.pose;
        self.obs.odometry = m.odometry;
        self.obs.steps += 1;
        let d = field.at([m.pose.x, m.pose.y]);
        let progress = if d.is_finite() { self.prev_dist - d } else { 0.0 };
        let mut reward = progress - self.config.slack_reward;
        self.prev_dist = d;
        let euclid = vfnav_floorplan::dist([m.pose.x, m.pose.y], self.obs.goal);
        let success = action == Action::Stop && euclid <= self.config.success_m;
        if success {
            reward += self.config.success_reward;
        }
        self.done = action == Action::Stop || self.obs.steps >= self.config.max_steps;
        if action != Action::Stop {
            self.render();
        }
        Ok(StepResult { reward, done: self.done, success, collided: m.collided, distance_m: d })
    }
}

/// Environments stepped in parallel (rayon).
#[derive(Debug)]
pub struct BatchEnv {
    /// The environments.
    pub envs: Vec<Env>,
}

impl BatchEnv {
    /// Steps every environment with its action. `actions.len()` must equal the batch size.
    pub fn step(&mut self, actions: &[Action]) -> Result<Vec<StepResult>> {
        if actions.len() != self.envs.len() {
            return Err(SimError::Param {
                name: "actions",
                reason: format!("has {} entries for {} environments", actions.len(), self.envs.len()),
            });
        }
        self.envs.par_iter_mut().zip(actions.par_iter()).map(|(e, &a)| e.step(a)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::house::{HouseParams, generate_house};

    fn world(seed: u64) -> Arc<World> {
        let plan = generate_house(&HouseParams::default(), seed).unwrap();
        Arc::new(World::furnished(&plan, seed).unwrap())
    }

    #[test]
    fn door_goals_are_open_door_centres_reached_from_one_of_their_rooms() {
        let w = world(2);
        let params = EpisodeParams::short_goals().with_door_goals(1.0);
        let centres: Vec<(Point, (usize, usize))> =
            w.building().doors().iter().filter_map(|d| d.rooms().map(|r| (d.center, r))).collect();
        for i in 0..20 {
            let e = sample_episode(&w, 3, i, &params).unwrap();
            let (_, (a, b)) = centres
                .iter()
                .find(|(c, _)| vfnav_floorplan::dist(*c, e.goal) < 1e-9)
                .unwrap_or_else(|| panic!("episode {i}: goal {:?} is no door centre", e.goal));
            assert!([*a, *b].contains(&e.start_room) && [*a, *b].contains(&e.goal_room));
            assert_ne!(e.start_room, e.goal_room);
            assert!((1.0..=8.0).contains(&e.geodesic_m), "geodesic {}", e.geodesic_m);
            assert_eq!(e, sample_episode(&w, 3, i, &params).unwrap());
        }
        // Half door goals: some of each; none asked for: the free-point episodes unchanged.
        let half = EpisodeParams::short_goals().with_door_goals(0.5);
        let at_doors = (0..40)
            .filter(|&i| {
                let g = sample_episode(&w, 3, i, &half).unwrap().goal;
                centres.iter().any(|(c, _)| vfnav_floorplan::dist(*c, g) < 1e-9)
            })
            .count();
        assert!((8..=32).contains(&at_doors), "{at_doors} of 40 at doors");
        assert_eq!(
            sample_episode(&w, 3, 5, &EpisodeParams::short_goals().with_door_goals(0.0)).unwrap(),
            sample_episode(&w, 3, 5, &EpisodeParams::short_goals()).unwrap()
        );
    }

    #[test]
    fn episodes_follow_the_protocol_and_are_deterministic() {
        let w = world(2);
        for i in 0..10 {
            let e = sample_episode(&w, 7, i, &EpisodeParams::evaluation()).unwrap();
            assert_ne!(e.start_room, e.goal_room);
            assert!(e.geodesic_m >= 3.0);
            assert!(w.nav().is_free([e.start.x, e.start.y]) && w.nav().is_free(e.goal));
            assert_eq!(e, sample_episode(&w, 7, i, &EpisodeParams::evaluation()).unwrap());
        }
        assert_ne!(
            sample_episode(&w, 7, 0, &EpisodeParams::evaluation()).unwrap(),
            sample_episode(&w, 8, 0, &EpisodeParams::evaluation()).unwrap()
        );
    }

    #[test]
    fn a_plan_with_a_ceiling_is_built_and_rendered_that_high() {
        let mut plan = generate_house(&HouseParams::default(), 4).unwrap();
        let low = World::furnished(&plan, 4).unwrap();
        assert_eq!(low.renderer().camera().wall_height_m, CameraParams::default().wall_height_m);
        plan.ceiling_m = Some(3.2);
        let high = World::furnished(&plan, 4).unwrap();
        assert_eq!(high.renderer().camera().wall_height_m, 3.2);
        // A scene (as read from a file) carries its plan's ceiling into its world too.
        let again = World::from_scene(high.scene().clone()).unwrap();
        assert_eq!(again.renderer().camera().wall_height_m, 3.2);
        // A higher ceiling shows more wall above the camera: the panoramas differ.
        let e = sample_episode(&high, 1, 0, &EpisodeParams::evaluation()).unwrap();
        let pano = |w: &Arc<World>| {
            let cfg = EnvConfig { panorama: Some((64, 32)), forward: None, ..EnvConfig::default() };
            let mut env = Env::new(w.clone(), cfg, 0);
            env.reset(e.clone()).unwrap().panorama.clone().unwrap()
        };
        assert_ne!(pano(&Arc::new(low)), pano(&Arc::new(high)));
        plan.ceiling_m = Some(1.6);
        let cam = CameraParams::for_plan(&plan);
        assert!(cam.door_height_m < 1.6 && cam.window_m[1] < 1.6 && cam.window_m[0] < cam.window_m[1]);
    }

    #[test]
    fn camera_effects_reach_both_pictures_and_change_with_the_step() {
        let w = world(4);
        let e = sample_episode(&w, 1, 0, &EpisodeParams::evaluation()).unwrap();
        // No actuation noise: a turn left and back is the same pose again.
        let robot = RobotParams {
            actuation_rot_sigma_rad: 0.0,
            actuation_dist_sigma_m: 0.0,
            ..RobotParams::default()
        };
        let cfg =
            EnvConfig { panorama: Some((64, 16)), forward: Some((16, 16)), robot, ..EnvConfig::default() };
        let pics = |effects| {
            let mut env = Env::new(w.clone(), EnvConfig { effects, ..cfg }, 0);
            env.reset(e.clone()).unwrap();
            let o = env.observation().clone();
            env.step(Action::Left).unwrap();
            env.step(Action::Right).unwrap();
            (o, env.observation().clone())
        };
        let mean = |i: &Image| i.data.iter().map(|&v| v as f64).sum::<f64>() / i.data.len() as f64;
        let (plain, plain_again) = pics(None);
        assert_eq!(plain.pose, plain_again.pose);
        assert_eq!(plain.panorama, plain_again.panorama);
        let (none, _) = pics(Some(crate::photo::CameraEffects::none()));
        assert_eq!(none, plain, "no effect leaves the pictures alone");
        let dark = crate::photo::CameraEffects { exposure: 0.5, ..crate::photo::CameraEffects::none() };
        let (d, _) = pics(Some(dark));
        for (a, b) in [(&d.panorama, &plain.panorama), (&d.forward, &plain.forward)] {
            let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
            assert!(mean(a) < 0.6 * mean(b), "{} vs {}", mean(a), mean(b));
        }
        // Sensor noise is drawn anew each step: back at the same pose, other pixels.
        let noisy =
            crate::photo::CameraEffects { noise: 8.0, seed: 3, ..crate::photo::CameraEffects::none() };
        let (first, again) = pics(Some(noisy));
        assert_eq!(first.pose, again.pose);
        assert_ne!(first.panorama, again.panorama);
    }

    #[test]
    fn reward_is_progress_minus_slack_and_success_pays() {
        let w = world(4);
        let mut env =
            Env::new(w.clone(), EnvConfig { panorama: None, forward: None, ..EnvConfig::default() }, 0);
        let mut e = sample_episode(&w, 1, 0, &EpisodeParams::evaluation()).unwrap();
        env.reset(e.clone()).unwrap();
        let d0 = env.distance_to_goal();
        let r = env.step(Action::Forward).unwrap();
        assert!((r.reward - (d0 - r.distance_m - 0.01)).abs() < 1e-9);
        // Start at the goal and stop: success.
        e.start = Pose { x: e.goal[0], y: e.goal[1], yaw: 0.0 };
        env.reset(e).unwrap();
        let r = env.step(Action::Stop).unwrap();
        assert!(r.success && r.done);
        assert!(r.reward > 2.4);
        assert!(env.step(Action::Forward).is_err(), "stepping a finished episode is an error");
    }

    #[test]
    fn batch_steps_in_parallel_and_checks_sizes() {
        let w = world(6);
        let cfg = EnvConfig { panorama: None, forward: Some((32, 32)), ..EnvConfig::default() };
        let mut batch = BatchEnv { envs: (0..3).map(|k| Env::new(w.clone(), cfg, k)).collect() };
        for (k, env) in batch.envs.iter_mut().enumerate() {
            env.reset(sample_episode(&w, 0, k as u64, &EpisodeParams::short_goals()).unwrap()).unwrap();
        }
        let r = batch.step(&[Action::Forward, Action::Left, Action::Right]).unwrap();
        assert_eq!(r.len(), 3);
        assert!(batch.step(&[Action::Forward]).is_err());
    }
}
