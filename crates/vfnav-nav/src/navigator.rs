//! The navigator: each step, the pose from the last action's odometry and the new panorama, the
//! short-term goal from the pose, and the action from the controller (with the watchdog that
//! frees a stuck policy). The per-step API a robot program or a simulator loop calls.

use std::time::Instant;

use serde::{Deserialize, Serialize};
use vfnav_cann::LocalizerParams;
use vfnav_core::{Action, ControlInput, Controller, Image, Odometry, Point, PolarGoal, Pose};
use vfnav_floorplan::dist;
use vfnav_topo::PlannerParams;

use crate::doors::DoorCheckParams;
use crate::error::{NavError, Result};
use crate::modules::{Feedback, GoalPlanner, GoalStep, ImageDescriber, PoseInput, PoseSource, StopRule};
use crate::planners::WaypointParams;
use crate::times::StepTimes;
use crate::unstick::{Override, Unstick, UnstickParams};

/// Algorithm 1's arrival radius in the navigator, metres: it stops within 0.2 m of the goal
/// (paper: 0.3 m), since the success radius is 0.3 m around the *true* position and the estimate
/// is off by about 0.1 m.
pub const ARRIVE_M: f64 = 0.2;

/// The navigator's door crossing (`PlannerParams::cross_m`), metres: on reaching a door, the
/// policy's goal is the point this far past it until the estimate is in the next room
/// (docs/PLANNING.md; 0 = the paper's Algorithm 1).
pub const CROSS_M: f64 = 0.8;

/// The navigator replans once the estimate has been this many steps in a row outside the room
/// the current door is approached from (`PlannerParams::replan_off_path`; 0 = the paper's
/// Algorithm 1, which keeps the door until it is reached).
pub const REPLAN_OFF_PATH: u32 = 40;

/// The navigator's knobs: one struct, read from a configuration file (`vfnav eval --config`) and
/// written into results.json. Every field has the default the benchmark uses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavOptions {
    /// The localizer's parameters (its mode is set by the method).
    pub localizer: LocalizerParams,
    /// Noticing a lost track and finding the pose again (the attractor networks only;
    /// `enabled = false`: never restarted, always trusted).
    pub relocalize: crate::localize::RelocParams,
    /// Algorithm 1's parameters.
    pub planner: PlannerParams,
    /// Intermediate goals for far or hidden doors (`enabled = false`: Algorithm 1 alone).
    pub waypoints: WaypointParams,
    /// Doors found shut: marked and planned round, or the robot stops and reports that no way
    /// is left ([`crate::doors`]; `enabled = false`: a shut door stays the goal).
    pub doors: DoorCheckParams,
    /// The watchdog that frees the robot when the policy is stuck pressing into something or
    /// turning in place ([`crate::unstick`]; `enabled = false`: the paper's navigator).
    pub unstick: UnstickParams,
    /// The robot's forward step, metres (the watchdog calls a forward step that moved less than
    /// half of it blocked).
    pub step_m: f64,
}

impl Default for NavOptions {
    fn default() -> Self {
        Self {
            localizer: LocalizerParams::default(),
            relocalize: crate::localize::RelocParams::default(),
            // It crosses each door before heading for the next (the paper hands the next door
            // over in the doorway) and replans when the estimate strays from the path.
            planner: PlannerParams {
                arrive_m: ARRIVE_M,
                cross_m: CROSS_M,
                replan_off_path: REPLAN_OFF_PATH,
                ..PlannerParams::default()
            },
            waypoints: WaypointParams::default(),
            doors: DoorCheckParams::default(),
            unstick: UnstickParams::default(),
            step_m: 0.25,
        }
    }
}

/// The modules a navigator runs.
pub struct Modules<'a> {
    /// The image branch, for the pose sources that need descriptors.
    pub describer: Option<Box<dyn ImageDescriber + 'a>>,
    /// Where the pose comes from.
    pub pose: Box<dyn PoseSource + 'a>,
    /// Where the controller's goal comes from.
    pub planner: Box<dyn GoalPlanner + 'a>,
    /// The control module.
    pub controller: Box<dyn Controller + 'a>,
}

/// What the robot senses after an action (or at the start, before the first).
#[derive(Clone, Copy, Debug)]
pub struct Observation<'i> {
    /// The panorama (the pose sources that localize visually need it).
    pub panorama: Option<&'i Image>,
    /// The forward camera image (the controller needs it).
    pub forward: Option<&'i Image>,
    /// Odometry of the last action (zero at the start).
    pub odometry: Odometry,
    /// Whether the last forward move was blocked.
    pub collided: bool,
    /// The true pose, where something knows it (only the true-pose source reads it).
    pub truth: Option<Pose>,
}

/// What the navigator decided this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The action to take.
    pub action: Action,
    /// The pose estimate it was decided from.
    pub estimate: Pose,
    /// The goal handed to the controller.
    pub goal: Point,
    /// The planner's step (short-term goal, whether final, whether arrived).
    pub plan: GoalStep,
    /// Whether the watchdog chose the action instead of the controller.
    pub overridden: bool,
}

/// The VF-Nav navigator over any set of [`Modules`].
///
/// Call [`Navigator::begin`] with the first observation, then per step [`Navigator::decide`]
/// for the action and, once it is carried out, [`Navigator::observe`] with what the robot sensed
/// ([`Navigator::step`] does both).
pub struct Navigator<'a> {
    m: Modules<'a>,
    goal: Point,
    est: Pose,
    last: Feedback,
    unstick: Option<Unstick>,
    step_m: f64,
    begun: bool,
    /// The planner has a plan from a trusted estimate (see [`PoseSource::trusted`]).
    planned: bool,
    times: StepTimes,
    policy_calls: u64,
}

/// While the estimate is not trusted the policy drives towards a point this far straight ahead
/// (no plan is followed), metres: moving gathers the views that tell look-alike places apart.
pub const EXPLORE_AHEAD_M: f64 = 2.0;

impl std::fmt::Debug for Navigator<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Navigator").field("goal", &self.goal).field("estimate", &self.est).finish()
    }
}

impl<'a> Navigator<'a> {
    /// A navigator to `goal` from `start` (with a global start, a placeholder the first visual
    /// fix replaces).
    pub fn new(modules: Modules<'a>, goal: Point, start: Pose, opts: &NavOptions) -> Self {
        Self {
            m: modules,
            goal,
            est: start,
            last: Feedback::default(),
            unstick: opts.unstick.enabled.then(|| Unstick::new(opts.unstick)),
            step_m: opts.step_m,
            begun: false,
            planned: false,
            times: StepTimes::default(),
            policy_calls: 0,
        }
    }

    /// The first observation: the controller is reset, the pose fixed from the panorama where
    /// the pose source needs it, and the planner started from the estimate.
    pub fn begin(&mut self, first: &Observation<'_>) -> Result<()> {
        if self.begun {
            return Err(NavError::Usage("Navigator::begin called twice".into()));
        }
        self.m.controller.reset();
        if self.m.pose.needs_first_fix() {
            self.localize(&Observation { odometry: Odometry::default(), ..*first })?;
        }
        if self.m.pose.trusted() {
            if self.m.pose.needs_first_fix() {
                // A first visual fix may be wrong, in a room the goal cannot be reached from:
                // then no plan yet; the robot explores and plans once it can.
                self.planned = self.start_plan().is_ok();
            } else {
                self.start_plan()?;
            }
        }
        self.begun = true;
        Ok(())
    }

    fn start_plan(&mut self) -> Result<()> {
        let t0 = Instant::now();
        self.m.planner.start(self.est, self.goal).map_err(NavError::module("planner"))?;
        self.times.plan_ms += t0.elapsed().as_secs_f64() * 1e3;
        self.planned = true;
        Ok(())
    }

    /// Whether the pose source trusts its estimate (the navigator follows a plan only then).
    pub fn trusted(&self) -> bool {
        self.m.pose.trusted()
    }

    /// Times the pose source restarted after losing track.
    pub fn restarts(&self) -> u32 {
        self.m.pose.restarts()
    }

    /// The watchdog's action for this step, if it takes over (clearing the controller's memory
    /// when it says so).
    fn watchdog_takes_over(&mut self) -> Option<Action> {
        match self.unstick.as_mut().map(Unstick::before) {
            Some(Override::Take { action, reset }) => {
                if reset {
                    self.m.controller.reset();
                }
                Some(action)
            }
            _ => None,
        }
    }

    /// A step without a trusted pose: no plan; the policy drives towards a point ahead, the
    /// watchdog as usual.
    fn explore(&mut self, forward: &Image) -> Result<Decision> {
        let est = self.est;
        let target = [est.x + EXPLORE_AHEAD_M * est.yaw.cos(), est.y + EXPLORE_AHEAD_M * est.yaw.sin()];
        let t0 = Instant::now();
        let forced = self.watchdog_takes_over();
        let action = match forced {
            Some(f) => f,
            None => {
                let mut a = self.act(forward, target, false)?;
                if let Some(f) = self.unstick.as_mut().and_then(|u| u.after_policy(a)) {
                    self.m.controller.reset();
                    a = f;
                }
                a
            }
        };
        self.times.act_ms += t0.elapsed().as_secs_f64() * 1e3;
        self.last.action = action;
        let plan =
            GoalStep { point: target, is_final: false, arrived: false, new_task: false, no_way: false };
        Ok(Decision { action, estimate: est, goal: target, plan, overridden: forced.is_some() })
    }

    /// What the last action did and what the robot senses now: updates the watchdog and the
    /// pose estimate, which it returns.
    pub fn observe(&mut self, obs: &Observation<'_>) -> Result<Pose> {
        self.require_begun()?;
        if let Some(u) = self.unstick.as_mut() {
            u.observe(self.last.action, obs.odometry.d, self.step_m);
        }
        self.last.collided = obs.collided;
        self.last.moved_m = obs.odometry.d;
        self.localize(obs)?;
        Ok(self.est)
    }

    /// [`Navigator::observe`] (or [`Navigator::begin`] on the first call), then
    /// [`Navigator::decide`] on the observation's forward image.
    pub fn step(&mut self, obs: &Observation<'_>) -> Result<Decision> {
        if self.begun {
            self.observe(obs)?;
        } else {
            self.begin(obs)?;
        }
        let forward = obs.forward.ok_or_else(|| NavError::Usage("no forward image".into()))?;
        self.decide(forward)
    }

    /// The next action from the current estimate and the forward image.
    pub fn decide(&mut self, forward: &Image) -> Result<Decision> {
        self.require_begun()?;
        if !self.m.pose.trusted() {
            if self.planned {
                // Lost: the plan was made on a pose that is gone.
                self.planned = false;
                self.m.controller.reset();
            }
            return self.explore(forward);
        }
        if !self.planned {
            if self.start_plan().is_err() {
                // The estimate is where the goal cannot be reached from (a wrong fix): explore.
                return self.explore(forward);
            }
            self.m.controller.reset();
        }
        let est = self.est;
        let t0 = Instant::now();
        let plan = self.m.planner.update(est, self.last).map_err(NavError::module("planner"))?;
        self.times.plan_ms += t0.elapsed().as_secs_f64() * 1e3;
        let mut target = if plan.is_final { self.goal } else { plan.point };
        if plan.new_task {
            self.m.controller.reset();
        }

        let t0 = Instant::now();
        let forced = self.watchdog_takes_over();
        let action = if plan.arrived || plan.no_way {
            Action::Stop
        } else if let Some(f) = forced {
            f
        } else {
            let allow_stop = self.m.planner.stop_rule(&plan) == StopRule::Controller;
            let mut a = self.act(forward, target, allow_stop)?;
            if a == Action::Stop && !plan.is_final {
                // STOP at an intermediate goal: the door (or look-ahead point) counts as reached.
                if let Some(g) = self.m.planner.advance(est) {
                    target = if g.is_final { self.goal } else { g.point };
                    self.m.controller.reset();
                }
                a = self.act(forward, target, true)?;
                if a == Action::Stop && dist(target, self.goal) > 1e-9 {
                    a = Action::Forward;
                }
            }
            if let Some(f) = self.unstick.as_mut().and_then(|u| u.after_policy(a)) {
                self.m.controller.reset();
                a = f;
            }
            a
        };
        self.times.act_ms += t0.elapsed().as_secs_f64() * 1e3;
        // The last look before stopping for good: a pose the evidence is against is not
        // stopped on (the source restarts; the robot explores until it is trusted again).
        if action == Action::Stop
            && !plan.no_way
            && !self.m.pose.verify().map_err(NavError::module("pose source"))?
        {
            self.planned = false;
            self.m.controller.reset();
            return self.explore(forward);
        }
        self.last.action = action;
        Ok(Decision { action, estimate: est, goal: target, plan, overridden: forced.is_some() })
    }

    /// The pose source's score map and activity this step (for a replay; `None` for a source
    /// without them).
    pub fn snapshot(&self) -> Option<crate::LocSnapshot> {
        self.m.pose.snapshot()
    }

    /// The current pose estimate.
    pub fn estimate(&self) -> Pose {
        self.est
    }

    /// Time spent per part so far (`sim_ms` is the caller's).
    pub fn times(&self) -> StepTimes {
        self.times
    }

    /// Forward passes of the controller so far: one per step it chose the action, two on a step
    /// where a new short-term goal replaced the one it stopped at.
    pub fn policy_calls(&self) -> u64 {
        self.policy_calls
    }

    /// The doors the planner found shut (plan door indices).
    pub fn shut_doors(&self) -> Vec<usize> {
        self.m.planner.shut_doors()
    }

    /// Escapes the watchdog has made.
    pub fn escapes(&self) -> usize {
        self.unstick.as_ref().map_or(0, Unstick::escapes)
    }

    fn require_begun(&self) -> Result<()> {
        if self.begun { Ok(()) } else { Err(NavError::Usage("call Navigator::begin first".into())) }
    }

    fn act(&mut self, forward: &Image, target: Point, allow_stop: bool) -> Result<Action> {
        self.policy_calls += 1;
        let input = ControlInput { image: forward, goal: PolarGoal::from_pose(self.est, target) };
        let r = if allow_stop { self.m.controller.act(&input) } else { self.m.controller.act_moving(&input) };
        r.map_err(NavError::module("controller"))
    }

    fn localize(&mut self, obs: &Observation<'_>) -> Result<()> {
        let desc = if self.m.pose.needs_descriptor() {
            let pano =
                obs.panorama.ok_or_else(|| NavError::Usage("this pose source needs the panorama".into()))?;
            let d = self
                .m
                .describer
                .as_mut()
                .ok_or_else(|| NavError::Usage("this pose source needs an image describer".into()))?;
            let t0 = Instant::now();
            let desc = d.describe(pano).map_err(NavError::module("image describer"))?;
            self.times.describe_ms += t0.elapsed().as_secs_f64() * 1e3;
            Some(desc)
        } else {
            None
        };
        let input = PoseInput { odometry: obs.odometry, descriptor: desc.as_ref(), truth: obs.truth };
        if let Some(e) =
            self.m.pose.update(&input, &mut self.times).map_err(NavError::module("pose source"))?
        {
            self.est = e;
        }
        // The planner may look at the panorama for a shut leaf, unless the localizer's own
        // checks have just found evidence against the estimate.
        if let Some(d) = desc.as_ref()
            && !self.m.pose.doubted()
        {
            self.m.planner.see(d, self.m.pose.searched());
        }
        Ok(())
    }
}
