//! Algorithm 1 of the paper: short-term goals from the topological graph, with its state held
//! across steps.

use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Point, dist};

use crate::error::{Result, TopoError, finite};
use crate::graph::TopoGraph;

/// Knobs of Algorithm 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerParams {
    /// A short-term goal (door) counts as reached within this distance (paper: 0.3 m).
    pub reach_m: f64,
    /// The final goal counts as reached (line 8: STOP) within this distance of the position
    /// (paper: 0.3 m, the same threshold). With an estimated position, a radius below the
    /// evaluation's success radius leaves room for the estimate's error.
    pub arrive_m: f64,
    /// Door crossing (0: off, the paper's Algorithm 1). When the position reaches a door while
    /// still in the room before it, the short-term goal becomes the point this far past the door
    /// centre, into the next room, until the position is in that room (or within `reach_m` of
    /// the point); only then does the plan move on to the next door. Without it the next door
    /// is handed over at the doorway, and a controller that heads straight for it clips the
    /// door's jamb — the usual failure at a door in a room's corner.
    #[serde(default)]
    pub cross_m: f64,
    /// Replan once the position has been this many updates in a row outside the room the
    /// current door is approached from (the controller went through it without coming within
    /// `reach_m` of its centre, turned back into a room it had left, or took another door): the
    /// short-term goal becomes the first door of a plan from there. The run of updates keeps an
    /// estimate jittering across a doorway from flipping the goal; it counts from the current
    /// short-term goal on (a new door starts it afresh). 0 (the paper): the door
    /// stays the goal until it is reached, often not in a straight line from the room the robot
    /// is in.
    #[serde(default)]
    pub replan_off_path: u32,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self { reach_m: 0.3, arrive_m: 0.3, cross_m: 0.0, replan_off_path: 0 }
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
    /// Door reached from the room before it (`PlannerParams::cross_m` > 0): g_s = the point
    /// `cross_m` past the door, until the position is in the next room.
    Cross,
}

/// The controller's goal at one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShortTermGoal {
    /// The point to hand to the controller (the door centre, the crossing point, or g_f).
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
    /// The current short-term goal.
    current: Current,
    /// While the current door is being crossed (`cross_m`; g_s is the point past it): the room
    /// being left.
    crossing: Option<usize>,
    /// Updates in a row with the position off the plan (see `PlannerParams::replan_off_path`).
    off_path: u32,
    /// Doors found shut ([`ShortTermGoalPlanner::mark_shut`]): no plan goes through them.
    shut: Vec<usize>,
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
        if !(params.cross_m.is_finite() && params.cross_m >= 0.0) {
            return Err(TopoError::Param {
                name: "cross_m",
                reason: format!("{} (must be ≥ 0)", params.cross_m),
            });
        }
        finite("goal", goal)?;
        let goal_room = graph.l2t(goal)?;
        let mut p = Self {
            graph,
            params,
            goal,
            goal_room,
            current: Current::final_goal(goal),
            crossing: None,
            off_path: 0,
            shut: Vec::new(),
        };
        let vx = graph.l2t(start)?;
        let out = if vx == goal_room {
            p.current = Current::final_goal(goal);
            p.emit(Branch::SameRoom)
        } else {
            let path = graph.door_path(start, goal)?;
            p.current = door_goal(&path, 0);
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

    /// Door `door` was found shut at position `x` (the robot could not pass it): no plan goes
    /// through it from now on, and the short-term goal is the first door of a plan from `x`
    /// around it (or g_f in the goal's room). [`TopoError::Unreachable`] when the goal cannot be
    /// reached without the doors found shut; the planner then keeps its last goal.
    pub fn mark_shut(&mut self, door: usize, x: Point) -> Result<ShortTermGoal> {
        finite("position", x)?;
        if !self.shut.contains(&door) {
            self.shut.push(door);
        }
        self.replan_round_shut(x)
    }

    /// Doors `doors` count as open again (the evidence that they were shut was weak and no way is
    /// left without them): the short-term goal is replanned from `x` as in
    /// [`ShortTermGoalPlanner::mark_shut`].
    pub fn reopen(&mut self, doors: &[usize], x: Point) -> Result<ShortTermGoal> {
        finite("position", x)?;
        self.shut.retain(|d| !doors.contains(d));
        self.replan_round_shut(x)
    }

    /// The short-term goal from `x` after the set of shut doors changed: g_f in the goal's room,
    /// else the first door of a plan round the doors found shut.
    fn replan_round_shut(&mut self, x: Point) -> Result<ShortTermGoal> {
        let vx = self.graph.l2t(x)?;
        if vx == self.goal_room {
            self.current = Current::final_goal(self.goal);
            self.crossing = None;
            return Ok(self.emit(Branch::SameRoom));
        }
        let path = self.graph.door_path_avoiding(x, self.goal, &self.shut)?;
        self.crossing = None;
        self.off_path = 0;
        Ok(self.after_door(&path, false))
    }

    /// The doors found shut so far (plan door indices, in the order found).
    pub fn shut_doors(&self) -> &[usize] {
        &self.shut
    }

    /// One pass; the run of updates off the plan counts from the current door on: whenever
    /// the short-term goal changes, it starts afresh.
    fn step(&mut self, x: Point, force: bool) -> Result<ShortTermGoal> {
        let before = (self.current.door, self.current.into);
        let out = self.step_inner(x, force);
        if (self.current.door, self.current.into) != before {
            self.off_path = 0;
        }
        out
    }

    fn step_inner(&mut self, x: Point, force: bool) -> Result<ShortTermGoal> {
        finite("position", x)?;
        let reach = self.params.reach_m;
        if dist(x, self.goal) <= self.params.arrive_m {
            self.crossing = None;
            return Ok(ShortTermGoal { point: self.goal, door: None, branch: Branch::Arrived });
        }
        let vx = self.graph.l2t(x)?;
        if vx == self.goal_room {
            self.current = Current::final_goal(self.goal);
            self.crossing = None;
            return Ok(self.emit(Branch::SameRoom));
        }
        if let Some(leaving) = self.crossing {
            // Crossing lasts while the position is in the room being left, short of the
            // crossing point; a STOP does not end it (from the doorway the next door is often not
            // reachable in a straight line).
            let at_point = dist(x, self.emit(Branch::Cross).point) < reach;
            if vx == leaving && !at_point {
                return Ok(self.emit(Branch::Keep));
            }
            let path = self.graph.door_path_avoiding(x, self.goal, &self.shut)?;
            self.crossing = None;
            return Ok(self.after_door(&path, path.doors.first().copied() == self.current.door));
        }
        let off = self.room_before_door().is_some_and(|from| vx != from);
        self.off_path = if off { self.off_path + 1 } else { 0 };
        if self.params.replan_off_path > 0 && self.off_path >= self.params.replan_off_path {
            // Off the plan: through the door without reaching its centre, or into another room.
            let path = self.graph.door_path_avoiding(x, self.goal, &self.shut)?;
            self.off_path = 0;
            return Ok(self.after_door(&path, false));
        }
        if !force && dist(x, self.current.point) >= reach {
            return Ok(self.emit(Branch::Keep));
        }
        let path = self.graph.door_path_avoiding(x, self.goal, &self.shut)?;
        let at_first = dist(path.points[0], x) < reach || (force && Some(path.doors[0]) == self.current.door);
        if at_first && self.params.cross_m > 0.0 {
            self.current = door_goal(&path, 0);
            self.crossing = Some(vx);
            Ok(self.emit(Branch::Cross))
        } else {
            Ok(self.after_door(&path, at_first))
        }
    }

    /// Lines 15–25 once the plan from the position is known: past its first door (`at_first`)
    /// the next short-term goal is the second door or g_f; otherwise the first door.
    fn after_door(&mut self, path: &crate::graph::TopoPath, at_first: bool) -> ShortTermGoal {
        if at_first {
            if path.doors.len() < 2 {
                self.current = Current::final_goal(self.goal);
                self.emit(Branch::LastDoor)
            } else {
                self.current = door_goal(path, 1);
                self.emit(Branch::SkipToSecond)
            }
        } else {
            self.current = door_goal(path, 0);
            self.emit(Branch::Replan)
        }
    }

    /// The room the current door is approached from (the side it does not lead into).
    fn room_before_door(&self) -> Option<usize> {
        self.current.door.and(self.current.from)
    }

    fn emit(&self, branch: Branch) -> ShortTermGoal {
        let Current { point: c, door, into, .. } = self.current;
        let point = match (door, into) {
            (Some(d), Some(room)) if self.crossing.is_some() => {
                self.graph.past_point(d, c, room, self.params.cross_m)
            }
            _ => c,
        };
        ShortTermGoal { point, door, branch }
    }
}

/// The planner's current short-term goal: the door's point (or g_f), its door, the room it leads
/// into and the room it is approached from (`None` for g_f).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Current {
    point: Point,
    door: Option<usize>,
    into: Option<usize>,
    from: Option<usize>,
}

impl Current {
    /// g_f itself.
    fn final_goal(goal: Point) -> Self {
        Self { point: goal, door: None, into: None, from: None }
    }
}

/// The `k`-th door of `path` as the planner's current goal.
fn door_goal(path: &crate::graph::TopoPath, k: usize) -> Current {
    Current {
        point: path.points[k],
        door: Some(path.doors[k]),
        into: Some(path.rooms[k + 1]),
        from: Some(path.rooms[k]),
    }
}
