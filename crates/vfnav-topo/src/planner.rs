//! Algorithm 1 of the paper: short-term goals from the topological graph, with its state held
//! across steps.

use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Point, dist};

use crate::error::{Result, TopoError, finite};
use crate::graph::TopoGraph;

/// Knobs of Algorithm 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerParams {
    /// A short-term goal (door) counts as reached within this distance (paper: 0.3 m).
    pub reach_m: f64,
    /// The final goal counts as reached (line 8: STOP) within this distance of the position
    /// (paper: 0.3 m, the same threshold). With an estimated position, a radius below the
    /// evaluation's success radius leaves room for the estimate's error.
    pub arrive_m: f64,
    /// The door point handed to the controller is moved this far past the door centre, into the
    /// room after it (0: the door centre, the paper's choice). A point a little inside the next
    /// room makes a controller trained on point goals drive *through* the doorway rather than
    /// stop in it; the branch logic always uses the door centres.
    pub door_push_m: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self { reach_m: 0.3, arrive_m: 0.3, door_push_m: 0.0 }
    }
}

/// Which branch of Algorithm 1 produced a short-term goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Branch {
    /// Lines 2–3 / 10–12: the position is in the goal's room; g_s = g_f.
    SameRoom,
    /// Lines 4–6: the first plan; g_s = p_1.
    FirstDoor,
    /// Line 8: within `arrive_m` of the final goal; navigation is over.
    Arrived,
    /// Line 14 false: the current door is not reached yet; g_s unchanged.
    Keep,
    /// Lines 15–16, 24: door reached, replanned; g_s = p_1 of the new plan.
    Replan,
    /// Lines 17, 21: door reached and the new plan's p_1 is that same door; g_s = p_2.
    SkipToSecond,
    /// Lines 17–19: as above with n < 2; g_s = g_f.
    LastDoor,
}

/// The controller's goal at one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShortTermGoal {
    /// The point to hand to the controller (the door pushed by `door_push_m`, or g_f).
    pub point: Point,
    /// The door it stands for, if any (plan door index).
    pub door: Option<usize>,
    /// The branch taken.
    pub branch: Branch,
}

impl ShortTermGoal {
    /// Whether the final goal is reached (within `arrive_m`).
    pub fn arrived(&self) -> bool {
        self.branch == Branch::Arrived
    }
}

/// Holds g_s and g_f of Algorithm 1 between steps.
#[derive(Clone, Debug)]
pub struct ShortTermGoalPlanner<'g> {
    graph: &'g TopoGraph,
    params: PlannerParams,
    goal: Point,
    goal_room: usize,
    /// The current short-term goal: the door centre (or g_f), its door, and the room it leads
    /// into.
    current: (Point, Option<usize>, Option<usize>),
}

impl<'g> ShortTermGoalPlanner<'g> {
    /// Lines 1–7: plans from `start` to `goal`. Errors when either has no room or the goal's
    /// room is unreachable.
    pub fn new(
        graph: &'g TopoGraph,
        params: PlannerParams,
        start: Point,
        goal: Point,
    ) -> Result<(Self, ShortTermGoal)> {
        if !(params.reach_m.is_finite() && params.reach_m > 0.0) {
            return Err(TopoError::Param {
                name: "reach_m",
                reason: format!("{} (must be > 0)", params.reach_m),
            });
        }
        if !(params.arrive_m.is_finite() && params.arrive_m > 0.0) {
            return Err(TopoError::Param {
                name: "arrive_m",
                reason: format!("{} (must be > 0)", params.arrive_m),
            });
        }
        if !(params.door_push_m.is_finite() && params.door_push_m >= 0.0) {
            return Err(TopoError::Param {
                name: "door_push_m",
                reason: format!("{} (must be ≥ 0)", params.door_push_m),
            });
        }
        finite("goal", goal)?;
        let goal_room = graph.l2t(goal)?;
        let mut p = Self { graph, params, goal, goal_room, current: (goal, None, None) };
        let vx = graph.l2t(start)?;
        let out = if vx == goal_room {
            p.current = (goal, None, None);
            p.emit(Branch::SameRoom)
        } else {
            let path = graph.door_path(start, goal)?;
            p.current = (path.points[0], Some(path.doors[0]), Some(path.rooms[1]));
            p.emit(Branch::FirstDoor)
        };
        Ok((p, out))
    }

    /// The final goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// One pass of the loop (lines 8–26) at the estimated position `x`. On error (the
    /// position's room cannot reach the goal's) the state is unchanged.
    pub fn update(&mut self, x: Point) -> Result<ShortTermGoal> {
        self.step(x, false)
    }

    /// As [`ShortTermGoalPlanner::update`], but the current short-term goal counts as reached
    /// wherever `x` is (lines 15–25 run). For a controller that calls STOP at a door it believes
    /// it reached while the estimate is still more than `reach_m` away.
    pub fn advance(&mut self, x: Point) -> Result<ShortTermGoal> {
        self.step(x, true)
    }

    fn step(&mut self, x: Point, force: bool) -> Result<ShortTermGoal> {
        finite("position", x)?;
        let reach = self.params.reach_m;
        if dist(x, self.goal) <= self.params.arrive_m {
            return Ok(ShortTermGoal { point: self.goal, door: None, branch: Branch::Arrived });
        }
        let vx = self.graph.l2t(x)?;
        if vx == self.goal_room {
            self.current = (self.goal, None, None);
            return Ok(self.emit(Branch::SameRoom));
        }
        if !force && dist(x, self.current.0) >= reach {
            return Ok(self.emit(Branch::Keep));
        }
        let path = self.graph.door_path(x, self.goal)?;
        let at_first = dist(path.points[0], x) < reach || (force && Some(path.doors[0]) == self.current.1);
        if at_first {
            if path.doors.len() < 2 {
                self.current = (self.goal, None, None);
                Ok(self.emit(Branch::LastDoor))
            } else {
                self.current = (path.points[1], Some(path.doors[1]), Some(path.rooms[2]));
                Ok(self.emit(Branch::SkipToSecond))
            }
        } else {
            self.current = (path.points[0], Some(path.doors[0]), Some(path.rooms[1]));
            Ok(self.emit(Branch::Replan))
        }
    }

    fn emit(&self, branch: Branch) -> ShortTermGoal {
        let (c, door, into) = self.current;
        let point = match (door, into) {
            (Some(d), Some(room)) if self.params.door_push_m > 0.0 => {
                self.graph.past_door(d, room, self.params.door_push_m)
            }
            _ => c,
        };
        ShortTermGoal { point, door, branch }
    }
}
