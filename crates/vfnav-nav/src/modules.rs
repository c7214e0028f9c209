//! What each module of the navigator is, as a trait: the image branch ([`ImageDescriber`]), the
//! localization ([`PoseSource`]) and the planner ([`GoalPlanner`]); the control module is
//! [`vfnav_core::Controller`]. The paper's modules and the baselines implement them
//! ([`crate::localize`], [`crate::planners`]); a robot program or a test can plug in its own.

use vfnav_core::{Action, ModuleError, Odometry, Point, Pose};
use vfnav_descriptor::Descriptor;

use crate::times::StepTimes;

/// The image branch: a panorama to its circular descriptor (§4.1).
pub trait ImageDescriber: Send {
    /// The descriptor of `panorama` (the encoder's own input size).
    fn describe(&mut self, panorama: &vfnav_core::Image) -> Result<Descriptor, ModuleError>;
}

/// One localization step's input.
#[derive(Clone, Copy, Debug)]
pub struct PoseInput<'a> {
    /// The odometry of the last action (zero before the first).
    pub odometry: Odometry,
    /// The image descriptor of the step's panorama, when [`PoseSource::needs_descriptor`].
    pub descriptor: Option<&'a Descriptor>,
    /// The true pose, where something knows it (a simulator, a motion-capture system); only
    /// [`crate::localize::TruePose`] reads it.
    pub truth: Option<Pose>,
}

/// Where the pose estimate comes from: the attractor networks, score-map matching, dead
/// reckoning or the true pose.
pub trait PoseSource: Send {
    /// Whether [`PoseSource::update`] needs the image descriptor of each step's panorama.
    fn needs_descriptor(&self) -> bool;
    /// Whether the estimate needs a visual fix from the first panorama before the first move (a
    /// start without a known pose, or matching, which has no memory).
    fn needs_first_fix(&self) -> bool;
    /// One step: the new estimate, or `None` when this source has nothing to add (the navigator
    /// keeps its last estimate). The time spent goes into `times`.
    fn update(&mut self, input: &PoseInput<'_>, times: &mut StepTimes) -> Result<Option<Pose>, ModuleError>;
    /// Whether the estimate can be planned on. A source that has lost track (or has not yet
    /// found the pose after an unknown start) says `false`; the navigator then neither plans nor
    /// follows its plan, and plans afresh once it is `true` again.
    fn trusted(&self) -> bool {
        true
    }
    /// Whether a recent check found evidence against the estimate while it is still trusted (a
    /// source that may be losing track: the planner then reads no shut leaf from the panorama).
    fn doubted(&self) -> bool {
        false
    }
    /// Times this source restarted after losing track.
    fn restarts(&self) -> u32 {
        0
    }
    /// Whether the estimate was found by a search of the whole plan (after an unknown start,
    /// by matching, or after a restart) rather than tracked from a known start: such an
    /// estimate may have settled a metre or two off, nearer than any check can tell.
    fn searched(&self) -> bool {
        false
    }
    /// A check of the estimate on the last panorama before the robot stops for good: `false`
    /// when the evidence is against it (the source then restarts and is not trusted).
    fn verify(&mut self) -> Result<bool, ModuleError> {
        Ok(true)
    }
    /// What the source holds this step, for a replay of the episode: its score map and its
    /// activity over the plan's cells. `None` (the default): nothing to show.
    fn snapshot(&self) -> Option<LocSnapshot> {
        None
    }
}

/// A pose source's view of the plan at one step ([`PoseSource::snapshot`]): per cell of a grid
/// (row-major, row 0 at the south edge `y0`), the best image-descriptor score over headings and
/// the attractor network's activity summed over headings.
#[derive(Clone, Debug, PartialEq)]
pub struct LocSnapshot {
    /// West edge, metres.
    pub x0: f64,
    /// South edge, metres.
    pub y0: f64,
    /// Cell size, metres.
    pub res_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// The score map's best score per cell (only the cells scored this step: the rest 0).
    pub scores: Option<Vec<f32>>,
    /// The position cells' activity per cell (non-negative, summing to 1).
    pub activity: Option<Vec<f32>>,
}

/// What the last action did, as the robot knows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback {
    /// The action taken (STOP before the first).
    pub action: Action,
    /// Whether a forward move was blocked (a bumper, or odometry that did not move).
    pub collided: bool,
    /// How far the odometry says the robot moved in it, metres.
    pub moved_m: f64,
}

impl Default for Feedback {
    fn default() -> Self {
        Self { action: Action::Stop, collided: false, moved_m: 0.0 }
    }
}

/// The goal handed to the controller this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalStep {
    /// The short-term goal, metres in the plan.
    pub point: Point,
    /// Whether it is the final goal (then the navigator hands the final goal itself over).
    pub is_final: bool,
    /// Whether the final goal is reached: the navigator stops.
    pub arrived: bool,
    /// A new point-goal task starts (a new door): the navigator clears the controller's memory.
    pub new_task: bool,
    /// The goal cannot be reached: every way goes through a door found shut. The navigator
    /// stops and says so ([`crate::Decision::plan`]).
    pub no_way: bool,
}

/// Who may decide to STOP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopRule {
    /// The controller chooses among all four actions.
    Controller,
    /// The controller chooses among the moving actions; the planner owns the stop.
    Moving,
}

/// Where the controller's goal comes from: Algorithm 1, the final goal, or a grid planner's
/// look-ahead point.
pub trait GoalPlanner: Send {
    /// Plans from the first estimate `from` to `goal`; called once before the first step.
    fn start(&mut self, from: Pose, goal: Point) -> Result<(), ModuleError>;
    /// This step's goal from the estimate and what the last action did.
    fn update(&mut self, est: Pose, last: Feedback) -> Result<GoalStep, ModuleError>;
    /// Whether the controller may STOP on `step`'s goal.
    fn stop_rule(&self, step: &GoalStep) -> StopRule;
    /// The controller stopped at an intermediate goal: it counts as reached. The next goal, if the
    /// planner has one (the navigator then clears the controller's memory), else `None`.
    fn advance(&mut self, est: Pose) -> Option<GoalStep>;
    /// The doors (plan indices) this planner found shut and plans round; none for planners
    /// that do not check.
    fn shut_doors(&self) -> Vec<usize> {
        Vec::new()
    }
    /// This step's image descriptor, before [`GoalPlanner::update`], when the pose source
    /// computed one (a planner may look at it: the topological planner sees shut doors with it),
    /// and whether the estimate was found by a search ([`PoseSource::searched`]).
    fn see(&mut self, _view: &Descriptor, _searched: bool) {}
}

impl<D: ImageDescriber + ?Sized> ImageDescriber for &mut D {
    fn describe(&mut self, panorama: &vfnav_core::Image) -> Result<Descriptor, ModuleError> {
        (**self).describe(panorama)
    }
}
