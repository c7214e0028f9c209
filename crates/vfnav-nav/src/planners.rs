//! The goal planners: Algorithm 1 over the topological graph ([`TopoPlanner`]), the final goal
//! itself ([`DirectGoal`]), and the grid baselines, A* searched afresh ([`AstarPlanner`]) and D*
//! Lite repaired after blocked moves ([`DstarPlanner`]) on the plan-only occupancy grid.

use vfnav_core::{Action, ModuleError, Point, Pose};
use vfnav_floorplan::dist;
use vfnav_topo::{
    Branch, DStarLite, GridPath, OccupancyGrid, PlannerParams, ShortTermGoal, ShortTermGoalPlanner, astar,
};

use crate::map::NavMap;
use crate::modules::{Feedback, GoalPlanner, GoalStep, StopRule};

/// Look-ahead of the grid baselines' intermediate goal along the path (paper §5.3), metres.
pub const LOOKAHEAD_M: f64 = 1.5;

fn xy(p: Pose) -> Point {
    [p.x, p.y]
}

/// Algorithm 1 on the topological graph (with the optional door crossing and replanning off
/// the path of [`PlannerParams`]).
#[derive(Debug)]
pub struct TopoPlanner<'m> {
    map: &'m NavMap,
    params: PlannerParams,
    state: Option<(ShortTermGoalPlanner<'m>, ShortTermGoal)>,
    last_door: Option<usize>,
}

impl<'m> TopoPlanner<'m> {
    /// A planner over `map`'s graph.
    pub fn new(map: &'m NavMap, params: PlannerParams) -> Self {
        Self { map, params, state: None, last_door: None }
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
        Ok(())
    }

    fn update(&mut self, est: Pose, _: Feedback) -> Result<GoalStep, ModuleError> {
        let Some((p, cur)) = self.state.as_mut() else {
            return Err("the topological planner was not started".into());
        };
        // An estimate in a room that cannot reach the goal keeps the last goal.
        if let Ok(g) = p.update(xy(est)) {
            *cur = g;
        }
        // A new short-term goal starts a new point-goal task for the policy.
        let new_task = cur.door != self.last_door || cur.branch == Branch::Cross;
        self.last_door = cur.door;
        Ok(GoalStep { point: cur.point, is_final: cur.door.is_none(), arrived: cur.arrived(), new_task })
    }

    /// With the planner, the final STOP is Algorithm 1's (within `arrive_m` of the estimate): on
    /// the last leg the policy chooses among the moving actions. Its own STOP, learnt for "within
    /// 0.3 m of the goal", lands outside the success radius whenever the estimate is off the
    /// other way. At a door the policy's STOP hands the next door over.
    fn stop_rule(&self, step: &GoalStep) -> StopRule {
        if step.is_final { StopRule::Moving } else { StopRule::Controller }
    }

    fn advance(&mut self, est: Pose) -> Option<GoalStep> {
        let (p, cur) = self.state.as_mut()?;
        let g = p.advance(xy(est)).ok()?;
        *cur = g;
        self.last_door = g.door;
        Some(GoalStep { point: g.point, is_final: g.door.is_none(), arrived: g.arrived(), new_task: true })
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
        Ok(GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false })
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
    GoalStep { point: target, is_final, arrived: false, new_task: false }
}

/// A grid planner's look-ahead point has no successor to hand over when the policy stops at it
/// (the next step's path gives the next one), so the policy chooses among the moving actions
/// except on the last stretch: one pass of its network per step.
fn grid_stop_rule(step: &GoalStep) -> StopRule {
    if step.is_final { StopRule::Controller } else { StopRule::Moving }
}

/// A* on the plan-only occupancy grid each step, the goal [`LOOKAHEAD_M`] along the path.
#[derive(Debug)]
pub struct AstarPlanner<'m> {
    grid: &'m OccupancyGrid,
    goal: Point,
    goal_cell: Option<usize>,
    path: Option<(usize, GridPath)>,
}

impl<'m> AstarPlanner<'m> {
    /// A planner over `map`'s occupancy grid.
    pub fn new(map: &'m NavMap) -> Self {
        Self { grid: map.occupancy(), goal: [0.0; 2], goal_cell: None, path: None }
    }
}

impl GoalPlanner for AstarPlanner<'_> {
    fn start(&mut self, _: Pose, goal: Point) -> Result<(), ModuleError> {
        self.goal = goal;
        self.goal_cell = self.grid.nearest_free(goal, 0.5);
        self.path = None;
        Ok(())
    }

    fn update(&mut self, est: Pose, _: Feedback) -> Result<GoalStep, ModuleError> {
        let mut step = GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false };
        if let (Some(s), Some(t)) = (self.grid.nearest_free(xy(est), 1.0), self.goal_cell) {
            // A fresh search every step, except from the cell of the last one: the grid does not
            // change, so A* would return the same path (turns in place, small estimate moves).
            if self.path.as_ref().is_none_or(|(from, _)| *from != s) {
                self.path = astar(self.grid, s, t).map(|p| (s, p));
            }
            if let Some((_, path)) = &self.path {
                step = lookahead_step(self.grid, path, Some(t));
            }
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
        let mut step = GoalStep { point: self.goal, is_final: true, arrived: false, new_task: false };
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
