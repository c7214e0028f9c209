//! The goal planners: Algorithm 1 over the topological graph ([`TopoPlanner`]), the final goal
//! itself ([`DirectGoal`]), and the grid baselines, a shortest path every step ([`AstarPlanner`]) and D*
//! Lite repaired after blocked moves ([`DstarPlanner`]) on the plan-only occupancy grid.

use vfnav_core::{Action, ModuleError, Point, Pose};
use vfnav_floorplan::{dist, segment_gap};
use vfnav_topo::{
    Branch, CellWindow, CostField, DStarLite, GridPath, OccupancyGrid, PlannerParams, ShortTermGoal,
    ShortTermGoalPlanner, line_of_sight,
};

use crate::doors::{ARRIVE_DRIFT_STEPS, DoorCheckParams, DoorSpan, DoorWatch};
use crate::map::{GRID_RES_M, NavMap, ROBOT_RADIUS_M};
use crate::modules::{Feedback, GoalPlanner, GoalStep, StopRule};

/// Look-ahead of the grid baselines' intermediate goal along the path (paper §5.3), metres.
pub const LOOKAHEAD_M: f64 = 1.5;

fn xy(p: Pose) -> Point {
    [p.x, p.y]
}

/// Intermediate goals on the way to a far or hidden short-term goal: an extension of
/// Algorithm 1 for building-scale floors, where the next door can be 30 m along a corridor and
/// round a corner while the policy was trained on goals 1–8 m away in sight. `enabled = false`
/// hands the door over as the paper does.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointParams {
    /// Whether intermediate goals are given at all.
    pub enabled: bool,
    /// The door (or the final goal) itself is handed over only when it is within this distance
    /// of the estimate and in its line of sight on the plan, metres.
    pub max_goal_m: f64,
    /// Otherwise the goal is the point this far along the plan-only shortest path to it inside
    /// the estimate's room (the farthest point of it in sight), held until reached or out of
    /// sight, metres.
    pub lookahead_m: f64,
    /// The path is found on a cost field that charges a move into a cell nearer than this to a
    /// wall of the (inflated) plan grid more than its length, metres, so that it keeps off walls
    /// and jambs where the room allows ([`CostField::with_clearance`]). Missing from a results
    /// file's options (one written before the key existed): 0.
    #[serde(default)]
    pub clearance_m: f64,
    /// How much more such a move costs at the wall itself (0: the plain shortest path, what a
    /// results file written before the key existed ran).
    #[serde(default)]
    pub clearance_weight: f64,
}

impl Default for WaypointParams {
    fn default() -> Self {
        Self { enabled: true, max_goal_m: 6.0, lookahead_m: 4.0, clearance_m: 0.2, clearance_weight: 3.0 }
    }
}

/// A cost field towards one goal cell inside one room.
#[derive(Debug)]
struct RoomField {
    room: usize,
    field: CostField,
}

/// The plan's grid with the doors found shut blocked, and its clearance.
#[derive(Debug)]
struct Blocked {
    grid: OccupancyGrid,
    clearance: Vec<f32>,
}

/// Updates after a start (the first plan, or a new one once a lost pose is found again) before
/// the sight check for shut doors reads the panorama.
pub const SIGHT_AFTER_START: u32 = 10;

/// Algorithm 1 on the topological graph (with the optional door crossing and replanning off
/// the path of [`PlannerParams`], and intermediate goals for far or hidden doors,
/// [`WaypointParams`]).
#[derive(Debug)]
pub struct TopoPlanner<'m> {
    map: &'m NavMap,
    params: PlannerParams,
    waypoints: WaypointParams,
    state: Option<(ShortTermGoalPlanner<'m>, ShortTermGoal)>,
    last_door: Option<usize>,
    field: Option<RoomField>,
    on_waypoint: bool,
    /// The intermediate goal held (with the goal it leads to) until reached or out of sight.
    held: Option<(Point, Point)>,
    /// The plan's grid with the doors found shut blocked, and those doors (`None` while none
    /// is): intermediate goals and sight lines do not go through a door the robot found shut.
    closed: Option<(Vec<usize>, std::sync::Arc<Blocked>)>,
    /// The estimate and the dead-reckoned point of the last updates (for
    /// [`DoorCheckParams::arrive_drift_m`]), oldest first.
    track: std::collections::VecDeque<(Point, Point)>,
    doors: DoorCheckParams,
    spans: Vec<DoorSpan>,
    watch: DoorWatch,
    /// The doors handed over as goals so far, latest last (at most a few).
    recent: Vec<usize>,
    /// Doors found shut by staying at them only (not by pressing), and whether they were
    /// reopened once already.
    stayed: Vec<usize>,
    retried: bool,
    no_way: bool,
    /// This step's image descriptor, for the sight check.
    view: Option<vfnav_descriptor::Descriptor>,
    /// Whether the estimate was found by a search ([`crate::PoseSource::searched`], as
    /// [`GoalPlanner::see`] last said it; once so, it stays so for the episode, as the source's
    /// own flag does): the sight check's allowance and the presses' wider jambs.
    searched: bool,
    /// Updates left before the sight check reads again (after every start: a pose just found
    /// may still be a little off, and a leaf read from a wrong place is a false alarm).
    blind: u32,
}

impl<'m> TopoPlanner<'m> {
    /// A planner over `map`'s graph.
    pub fn new(map: &'m NavMap, params: PlannerParams) -> Self {
        Self::with_waypoints(map, params, WaypointParams { enabled: false, ..WaypointParams::default() })
    }

    /// A planner over `map`'s graph with intermediate goals as `waypoints` says.
    pub fn with_waypoints(map: &'m NavMap, params: PlannerParams, waypoints: WaypointParams) -> Self {
        Self {
            map,
            params,
            waypoints,
            state: None,
            last_door: None,
            field: None,
            on_waypoint: false,
            held: None,
            closed: None,
            track: std::collections::VecDeque::new(),
            doors: DoorCheckParams { enabled: false, ..DoorCheckParams::default() },
            spans: Vec::new(),
            watch: DoorWatch::default(),
            recent: Vec::new(),
            stayed: Vec::new(),
            retried: false,
            no_way: false,
            view: None,
            searched: false,
            blind: 0,
        }
    }

    /// The planner checking for doors found shut as `doors` says ([`crate::doors`]).
    #[must_use]
    pub fn with_door_check(self, doors: DoorCheckParams) -> Self {
        let plan = self.map.building().plan();
        // One span per door: a door that joins three rooms is two or three edges of the graph,
        // and its evidence must not be counted once per edge.
        let spans = self.map.topo().door_ids().into_iter().map(|door| DoorSpan {
            door,
            a: plan.doors[door].a,
            b: plan.doors[door].b,
            cuts: plan.door_cuts(door),
        });
        Self { doors, spans: spans.collect(), ..self }
    }

    /// The doors the watch says are shut this step that are on the robot's way: the current
    /// door, one handed over before it (the robot may be pressed against a door the plan counts
    /// as passed), or one the plan from the estimate goes through. Evidence on others is dropped.
    /// Each with whether it was pressed into (or slid through: strong evidence) and the point
    /// to replan from (the estimate, or after a slide the dead-reckoned point).
    fn shut_on_the_way(
        &mut self,
        est: Pose,
        last: Feedback,
    ) -> Result<Vec<(usize, bool, Point, bool)>, ModuleError> {
        let Some((p, cur)) = self.state.as_ref() else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        // Staying near a door handed over before the current one counts only while the robot is
        // not yet in a room of the current door (on the last leg: in the goal's room): waiting at
        // the current door, or short of a goal near the door it came in by, it is often near that
        // door as well, which is open (pressing into a door counts for all).
        let building = self.map.building();
        let here = building.room_at(xy(est));
        let inside_current = match cur.door {
            Some(d) => here.is_some_and(|r| self.map.topo().door_rooms(d).contains(&r)),
            None => here.is_some() && here == building.room_at(p.goal()),
        };
        let near_goals: Vec<usize> = cur
            .door
            .into_iter()
            .chain(
                self.recent.iter().rev().take(2).copied().filter(|&d| Some(d) == cur.door || !inside_current),
            )
            .collect();
        let slid = self.watch.slid(&self.doors, &self.spans, &near_goals, est, last);
        // The sight check: how much better the panorama fits each goal door closed.
        let mut sights = Vec::new();
        let blind = self.blind > 0;
        self.blind = self.blind.saturating_sub(1);
        let searched = self.searched;
        if let Some(view) =
            self.view.take().filter(|_| self.doors.enabled && self.doors.seen_steps > 0 && !blind)
        {
            for span in self.spans.iter().filter(|s| near_goals.contains(&s.door)) {
                if span.in_view_from(&self.doors, xy(est))
                    && let Some(look) = self.map.door_looks_shut(span.door, &view, xy(est))?
                {
                    let mut seen = self.doors.sees_leaf(look);
                    if seen && searched && self.doors.seen_near_m > 0.0 {
                        let near = self.map.plan_fit_near(&view, xy(est), self.doors.seen_near_m)?;
                        seen = self.doors.sees_leaf_near(look, near);
                    }
                    if seen && self.near_a_found_door(span) {
                        seen = false;
                    }
                    let open = self.doors.reads_open(look);
                    sights.push(crate::doors::Sight { door: span.door, leaf: seen, open });
                }
            }
        }
        // A press is read with wider jambs where the estimate was found by a search.
        let press_params = if searched {
            DoorCheckParams { jamb_m: self.doors.jamb_m + self.doors.jamb_searched_m, ..self.doors }
        } else {
            self.doors
        };
        let mut found: Vec<(usize, bool, Point)> = self
            .watch
            .observe(&press_params, &self.spans, &near_goals, est, last, &sights)
            .into_iter()
            .map(|(d, pressed)| (d, pressed, xy(est)))
            .collect();
        // A slide through a door, or an arrival the robot's own motion does not bear out: strong
        // evidence, replanned from the dead-reckoned point.
        for (d, from) in slid.into_iter().chain(self.drifted_arrival(cur.arrived())) {
            found.retain(|f| f.0 != d);
            found.push((d, true, from));
        }
        for (d, pressed, from) in found {
            let on_path = || {
                self.map
                    .topo()
                    .door_path_avoiding(xy(est), p.goal(), p.shut_doors())
                    .is_ok_and(|path| path.doors.contains(&d))
            };
            let read_open = self.watch.read_open(&self.doors, d);
            self.watch.clear(d);
            if cur.door == Some(d) || self.recent.contains(&d) || on_path() {
                out.push((d, pressed, from, read_open));
            }
        }
        Ok(out)
    }

    /// Whether `span` lies within [`DoorCheckParams::seen_apart_m`] of a door already found
    /// shut (another door; segment to segment).
    fn near_a_found_door(&self, span: &DoorSpan) -> bool {
        let apart = self.doors.seen_apart_m;
        let Some((p, _)) = self.state.as_ref() else { return false };
        apart > 0.0
            && self
                .spans
                .iter()
                .filter(|s| s.door != span.door && p.shut_doors().contains(&s.door))
                .any(|s| segment_gap(span.a, span.b, s.a, s.b).0 <= apart)
    }

    /// Keeps the estimate and the dead-reckoned point of this update (the last one's moved on
    /// by the odometry's motion along the estimate's heading).
    fn track(&mut self, est: Pose, last: Feedback) {
        let dr = match self.track.back() {
            Some(&(_, dr)) => [dr[0] + last.moved_m * est.yaw.cos(), dr[1] + last.moved_m * est.yaw.sin()],
            None => xy(est),
        };
        self.track.push_back((xy(est), dr));
        if self.track.len() > ARRIVE_DRIFT_STEPS + 1 {
            self.track.pop_front();
        }
    }

    /// At an arrival (`arrived`), whether the estimate drifted more than `arrive_drift_m` from
    /// the dead-reckoned motion over the window (or since the start, if shorter): the last door
    /// handed over, and the point to replan from (where the robot's own motion took it from the
    /// window's start).
    fn drifted_arrival(&self, arrived: bool) -> Option<(usize, Point)> {
        let limit = self.doors.arrive_drift_m;
        if !(arrived && limit > 0.0 && self.track.len() > 1) {
            return None;
        }
        let (&(e0, d0), &(e1, d1)) = (self.track.front()?, self.track.back()?);
        let from = [e0[0] + d1[0] - d0[0], e0[1] + d1[1] - d0[1]];
        if dist(e1, from) <= limit {
            return None;
        }
        Some((*self.recent.last()?, from))
    }

    /// Whether the last update handed over an intermediate goal rather than Algorithm 1's.
    pub fn on_waypoint(&self) -> bool {
        self.on_waypoint
    }

    /// The grid intermediate goals are found on: the plan's, or while doors are found shut a
    /// copy with them blocked and its clearance (made, and the room field dropped, whenever that
    /// set changes).
    fn grid(&mut self) -> Option<std::sync::Arc<Blocked>> {
        let shut = self.state.as_ref().map_or(&[][..], |(p, _)| p.shut_doors());
        if shut.is_empty() {
            if self.closed.take().is_some() {
                self.field = None;
            }
            return None;
        }
        if let Some((doors, grid)) = &self.closed
            && doors == shut
        {
            return Some(grid.clone());
        }
        let shut = shut.to_vec();
        let mut grid = self.map.occupancy().clone();
        let plan = self.map.building().plan();
        for &d in &shut {
            // As a wall: the door line, inflated by the robot's radius and half a cell.
            grid.block_segment(plan.doors[d].a, plan.doors[d].b, ROBOT_RADIUS_M + 0.5 * GRID_RES_M);
        }
        let grid = std::sync::Arc::new(Blocked { clearance: grid.clearance(), grid });
        self.closed = Some((shut, grid.clone()));
        self.field = None;
        Some(grid)
    }

    /// The intermediate goal towards `target` from `est`, when `target` is too far or hidden, on
    /// `grid` with its `clearance` (`None`: the plan's grid, whose clearance the map computes on
    /// first use).
    fn waypoint(
        &mut self,
        grid: &OccupancyGrid,
        clearance: Option<&[f32]>,
        est: Point,
        target: Point,
    ) -> Option<Point> {
        // Sight is judged from the nearest free cell: the estimate may stand in the band the
        // robot's radius takes off the walls.
        let from = grid.nearest_free(est, 1.0)?;
        let seen = grid.center(from);
        if dist(est, target) <= self.waypoints.max_goal_m && line_of_sight(grid, seen, target) {
            return None;
        }
        let building = self.map.building();
        let room = building.room_at(est)?;
        let goal = grid.nearest_free(target, 0.5)?;
        if self.field.as_ref().is_none_or(|f| f.room != room || f.field.goal() != goal) {
            // The room's cells and a margin that takes in its doorways.
            let spec = building.spec();
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for c in (0..spec.len()).filter(|&c| building.room_of_cell(c) == Some(room)) {
                let p = spec.center(c % spec.nx, c / spec.nx);
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let m = 0.6;
            let window = CellWindow::around(grid, [lo[0] - m, lo[1] - m], [hi[0] + m, hi[1] + m]);
            let (margin, weight) = (self.waypoints.clearance_m, self.waypoints.clearance_weight);
            let map = self.map;
            let clearance = clearance.unwrap_or_else(|| map.clearance());
            let field = CostField::with_clearance(grid, goal, window, clearance, margin, weight)?;
            self.field = Some(RoomField { room, field });
        }
        let path = self.field.as_ref()?.field.path(grid, from, self.waypoints.lookahead_m)?;
        // The farthest point of it in sight (pure pursuit): a goal the policy can drive to
        // straight, round corners one at a time.
        path.iter().rev().find(|p| line_of_sight(grid, seen, **p)).or(path.first()).copied()
    }

    /// The current short-term goal of Algorithm 1, once started.
    pub fn current(&self) -> Option<&ShortTermGoal> {
        self.state.as_ref().map(|(_, g)| g)
    }
}

impl GoalPlanner for TopoPlanner<'_> {
    fn start(&mut self, from: Pose, goal: Point) -> Result<(), ModuleError> {
        let (p, first) = ShortTermGoalPlanner::new(self.map.topo(), self.params, xy(from), goal)?;
        self.last_door = first.door;
        self.state = Some((p, first));
        self.blind = SIGHT_AFTER_START;
        self.track.clear();
        Ok(())
    }

    fn update(&mut self, est: Pose, last: Feedback) -> Result<GoalStep, ModuleError> {
        if self.doors.arrive_drift_m > 0.0 {
            self.track(est, last);
        }
        let Some((p, cur)) = self.state.as_mut() else {
            return Err("the topological planner was not started".into());
        };
        // An estimate in a room that cannot reach the goal keeps the last goal.
        if let Ok(g) = p.update(xy(est)) {
            *cur = g;
        }
        if let Some(d) = cur.door
            && self.recent.last() != Some(&d)
        {
            self.recent.push(d);
            if self.recent.len() > 3 {
                self.recent.remove(0);
            }
        }
        if !self.no_way {
            for (d, pressed, from, read_open) in self.shut_on_the_way(est, last)? {
                // The door is shut: round it, or nowhere.
                let Some((p, cur)) = self.state.as_mut() else { break };
                if !pressed {
                    self.stayed.push(d);
                }
                let marked = match p.mark_shut(d, from) {
                    Err(vfnav_topo::TopoError::Unreachable { .. })
                        if !self.retried && (!self.stayed.is_empty() || self.doors.retry_pressed) =>
                    {
                        // No way left, but some doors only looked shut: try them once more (with
                        // `retry_pressed` and none found by staying, every door found shut).
                        self.retried = true;
                        let stayed = std::mem::take(&mut self.stayed);
                        let again = if stayed.is_empty() { p.shut_doors().to_vec() } else { stayed };
                        p.reopen(&again, xy(est))
                    }
                    Err(vfnav_topo::TopoError::Unreachable { .. }) if !pressed && read_open => {
                        // Only a stay at a door the robot saw open says no way is left: it
                        // counts as open again, and the robot keeps trying.
                        self.stayed.retain(|&s| s != d);
                        p.reopen(&[d], xy(est))
                    }
                    other => other,
                };
                match marked {
                    Ok(g) => *cur = g,
                    Err(vfnav_topo::TopoError::Unreachable { .. }) => self.no_way = true,
                    Err(e) => return Err(e.into()),
                }
            }
        }
        let Some((_, cur)) = self.state.as_mut() else {
            return Err("the topological planner was not started".into());
        };
        // A new short-term goal starts a new point-goal task for the policy.
        let new_task = cur.door != self.last_door || cur.branch == Branch::Cross;
        self.last_door = cur.door;
        let (point, arrived) = (cur.point, cur.arrived());
        let mut step =
            GoalStep { point, is_final: cur.door.is_none(), arrived, new_task, no_way: self.no_way };
        self.on_waypoint = false;
        let closed = if self.waypoints.enabled { self.grid() } else { None };
        let grid = closed.as_deref().map_or(self.map.occupancy(), |b| &b.grid);
        if self.waypoints.enabled
            && !arrived
            && !self.no_way
            && let Some(w) = self.waypoint(grid, closed.as_deref().map(|b| &b.clearance[..]), xy(est), point)
        {
            // An intermediate goal is a point-goal task of its own, as the policy was trained:
            // held until within `reach_m` of it or out of sight, then the next (memory cleared).
            let keep = self.held.filter(|&(h, to)| {
                dist(to, point) < 1e-9
                    && dist(xy(est), h) > self.params.reach_m.max(0.5)
                    && grid.nearest_free(xy(est), 1.0).is_some_and(|c| line_of_sight(grid, grid.center(c), h))
            });
            step.point = match keep {
                Some((h, _)) => h,
                None => {
                    self.held = Some((w, point));
                    step.new_task = true;
                    w
                }
            };
            // Not the final goal itself, even on the final leg: the navigator hands the final
            // goal over in place of the short-term goal only when it is the final goal.
            step.is_final = false;
            self.on_waypoint = true;
        } else if self.held.take().is_some() {
            // From the last intermediate goal to the door itself: a new task too.
            step.new_task = true;
        }
        Ok(step)
    }

    /// With the planner, the final STOP is Algorithm 1's (within `arrive_m` of the estimate): on
    /// the last leg the policy chooses among the moving actions. Its own STOP, learnt for "within
    /// 0.3 m of the goal", lands outside the success radius whenever the estimate is off the
    /// other way. At a door the policy's STOP hands the next door over.
    fn stop_rule(&self, step: &GoalStep) -> StopRule {
        // An intermediate goal has nothing to hand over on STOP: the next step gives the next.
        if step.is_final || self.on_waypoint { StopRule::Moving } else { StopRule::Controller }
    }

    fn advance(&mut self, est: Pose) -> Option<GoalStep> {
        let (p, cur) = self.state.as_mut()?;
        let g = p.advance(xy(est)).ok()?;
        *cur = g;
        self.last_door = g.door;
        Some(GoalStep {
            point: g.point,
            is_final: g.door.is_none(),
            arrived: g.arrived(),
            new_task: true,
            no_way: false,
        })
    }

    fn shut_doors(&self) -> Vec<usize> {
        self.state.as_ref().map(|(p, _)| p.shut_doors().to_vec()).unwrap_or_default()
    }

    fn see(&mut self, view: &vfnav_descriptor::Descriptor, searched: bool) {
        self.searched |= searched;
        if self.doors.enabled && self.doors.seen_steps > 0 {
            self.view = Some(view.clone());
        }
    }
}

/// The final goal, handed to the controller as it is (the `wo-topo` ablations and `ddppo-gt`).
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectGoal {
    goal: Point,
}

impl GoalPlanner for DirectGoal {
    fn start(&mut self, _: Pose, goal: Point) -> Result<(), ModuleError> {
        self.goal = goal;
        Ok(())
    }

    fn update(&mut self, _: Pose, _: Feedback) -> Result<GoalStep, ModuleError> {
        Ok(GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false, no_way: false })
    }

    fn stop_rule(&self, _: &GoalStep) -> StopRule {
        StopRule::Controller
    }

    fn advance(&mut self, _: Pose) -> Option<GoalStep> {
        None
    }
}

/// A grid planner's step: the look-ahead point along `path`, final when it is the goal cell (the
/// navigator then hands the goal itself over).
fn lookahead_step(grid: &OccupancyGrid, path: &GridPath, goal_cell: Option<usize>) -> GoalStep {
    let target = path.lookahead(grid, LOOKAHEAD_M);
    let is_final = goal_cell.is_some_and(|t| dist(target, grid.center(t)) < 1e-6);
    GoalStep { point: target, is_final, arrived: false, new_task: false, no_way: false }
}

/// A grid planner's look-ahead point has no successor to hand over when the policy stops at it
/// (the next step's path gives the next one), so the policy chooses among the moving actions
/// except on the last stretch: one pass of its network per step.
fn grid_stop_rule(step: &GoalStep) -> StopRule {
    if step.is_final { StopRule::Controller } else { StopRule::Moving }
}

/// The `astar` baseline: the shortest path on the plan-only occupancy grid from the estimate's
/// cell every step, the goal [`LOOKAHEAD_M`] along it.
///
/// The grid and the goal do not change during an episode, so instead of an A* search from each
/// new cell the costs to the goal from every cell are computed once per episode (Dijkstra from
/// the goal, [`CostField`]), and each step walks the first [`LOOKAHEAD_M`] of a shortest path
/// down them: as short as A* from that cell finds (where several paths are equally short it may
/// take another), at the cost of the walk.
#[derive(Debug)]
pub struct AstarPlanner<'m> {
    grid: &'m OccupancyGrid,
    goal: Point,
    goal_cell: Option<usize>,
    /// Costs to the goal cell over the whole grid (`None`: no goal cell).
    field: Option<CostField>,
}

impl<'m> AstarPlanner<'m> {
    /// A planner over `map`'s occupancy grid.
    pub fn new(map: &'m NavMap) -> Self {
        Self { grid: map.occupancy(), goal: [0.0; 2], goal_cell: None, field: None }
    }
}

impl GoalPlanner for AstarPlanner<'_> {
    fn start(&mut self, _: Pose, goal: Point) -> Result<(), ModuleError> {
        self.goal = goal;
        self.goal_cell = self.grid.nearest_free(goal, 0.5);
        self.field = self.goal_cell.and_then(|t| CostField::new(self.grid, t, CellWindow::all(self.grid)));
        Ok(())
    }

    fn update(&mut self, est: Pose, _: Feedback) -> Result<GoalStep, ModuleError> {
        let goal_step =
            GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false, no_way: false };
        let (Some(s), Some(field)) = (self.grid.nearest_free(xy(est), 1.0), self.field.as_ref()) else {
            return Ok(goal_step);
        };
        let Some(cells) = field.shortest_cells(self.grid, s, LOOKAHEAD_M) else { return Ok(goal_step) };
        let cost = field.cost(self.grid, s) - cells.last().map_or(0.0, |&c| field.cost(self.grid, c));
        let path = GridPath { cells, cost, expansions: 0 };
        Ok(lookahead_step(self.grid, &path, self.goal_cell))
    }

    fn stop_rule(&self, step: &GoalStep) -> StopRule {
        grid_stop_rule(step)
    }

    fn advance(&mut self, _: Pose) -> Option<GoalStep> {
        None
    }
}

/// D* Lite on the plan-only occupancy grid, repaired when a forward move is blocked (the cells
/// just ahead of the estimate are marked occupied); the goal [`LOOKAHEAD_M`] along the path.
#[derive(Debug)]
pub struct DstarPlanner<'m> {
    grid: &'m OccupancyGrid,
    goal: Point,
    goal_cell: Option<usize>,
    dstar: Option<DStarLite>,
}

impl<'m> DstarPlanner<'m> {
    /// A planner over `map`'s occupancy grid.
    pub fn new(map: &'m NavMap) -> Self {
        Self { grid: map.occupancy(), goal: [0.0; 2], goal_cell: None, dstar: None }
    }
}

impl GoalPlanner for DstarPlanner<'_> {
    fn start(&mut self, from: Pose, goal: Point) -> Result<(), ModuleError> {
        self.goal = goal;
        self.goal_cell = self.grid.nearest_free(goal, 0.5);
        self.dstar = self.goal_cell.map(|gc| {
            let sc = self.grid.nearest_free(xy(from), 1.0).unwrap_or(gc);
            DStarLite::new(self.grid.clone(), sc, gc)
        });
        Ok(())
    }

    fn update(&mut self, est: Pose, last: Feedback) -> Result<GoalStep, ModuleError> {
        let mut step =
            GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false, no_way: false };
        let Some(d) = self.dstar.as_mut() else { return Ok(step) };
        if last.collided && last.action == Action::Forward {
            // The plan did not know what blocked us: mark the cells just ahead.
            let mut changes = Vec::new();
            for k in 0..=4 {
                let r = 0.18 + 0.04 * f64::from(k);
                for off in [-0.1f64, -0.05, 0.0, 0.05, 0.1] {
                    let a = est.yaw;
                    let p = [est.x + r * a.cos() - off * a.sin(), est.y + r * a.sin() + off * a.cos()];
                    if let Some(c) = self.grid.cell_of(p)
                        && Some(c) != self.goal_cell
                    {
                        changes.push((c, true));
                    }
                }
            }
            d.set_cells(&changes);
        }
        if let Some(s) = d.grid().nearest_free(xy(est), 1.0) {
            d.move_start(s);
        }
        if let Some(path) = d.path() {
            step = lookahead_step(d.grid(), &path, self.goal_cell);
        }
        Ok(step)
    }

    fn stop_rule(&self, step: &GoalStep) -> StopRule {
        grid_stop_rule(step)
    }

    fn advance(&mut self, _: Pose) -> Option<GoalStep> {
        None
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use vfnav_floorplan::{FloorPlan, Wall};
    use vfnav_topo::astar;

    use super::*;

    /// An open 6 × 4 m room with a pillar: many equally short paths, where A*'s tie order decides.
    fn pillar_room() -> FloorPlan {
        let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        FloorPlan {
            name: "pillar".into(),
            walls: vec![
                wall([0.0, 0.0], [6.0, 0.0]),
                wall([6.0, 0.0], [6.0, 4.0]),
                wall([6.0, 4.0], [0.0, 4.0]),
                wall([0.0, 4.0], [0.0, 0.0]),
                wall([2.5, 1.5], [3.5, 2.5]),
            ],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        }
    }

    /// Every step of the A* planner lies on a shortest path: the path it walks, followed on to
    /// the goal, is as long as A*'s from the same cell, and its step is that path's look-ahead
    /// point; a second episode with another goal gets its own costs.
    #[test]
    fn the_astar_planners_steps_lie_on_a_shortest_path() {
        let map = NavMap::new(&pillar_room()).unwrap();
        let grid = map.occupancy();
        let mut planner = AstarPlanner::new(&map);
        for goal in [[5.4f64, 3.3], [0.6, 0.7]] {
            let start = Pose { x: 6.0 - goal[0], y: 4.0 - goal[1], yaw: 0.0 };
            planner.start(start, goal).unwrap();
            let t = grid.nearest_free(goal, 0.5).unwrap();
            let field = CostField::new(grid, t, CellWindow::all(grid)).unwrap();
            let mut xs: Vec<f64> = (0..12).map(|k| 0.5 + 0.42 * f64::from(k)).collect();
            xs.extend(xs.clone().iter().rev());
            for (k, &x) in xs.iter().enumerate() {
                let est = Pose { x, y: 1.0 + 0.13 * f64::from(k as u32 % 7), yaw: f64::from(k as u32) };
                let s = grid.nearest_free(xy(est), 1.0).unwrap();
                let cells = field.shortest_cells(grid, s, f64::INFINITY).unwrap();
                assert_eq!(cells.last(), Some(&t));
                let moves: f64 =
                    cells.windows(2).map(|w| dist(grid.center(w[0]), grid.center(w[1])) / grid.res).sum();
                let best = astar(grid, s, t).unwrap().cost;
                assert!((moves - best).abs() < 1e-6, "step {k}: {moves} against A*'s {best}");
                let whole = GridPath { cells, cost: moves, expansions: 0 };
                let step = planner.update(est, Feedback::default()).unwrap();
                assert_eq!(step, lookahead_step(grid, &whole, Some(t)), "step {k} at {x:.2}");
                assert!(!step.no_way);
            }
        }
    }
}
