//! The interface of a control module: what the navigator hands the policy each step and what it
//! gets back.

use crate::image::Image;
use crate::pose::{Action, PolarGoal};

/// The error of a module behind one of the navigator's traits, boxed so that each implementation
/// keeps its own error type.
pub type ModuleError = Box<dyn std::error::Error + Send + Sync>;

/// One control step's input.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// The forward camera image.
    pub image: &'a Image,
    /// The (short-term) goal relative to the estimated pose.
    pub goal: PolarGoal,
}

/// A control module: observation in, action out, with recurrent state.
pub trait Controller: Send {
    /// Forgets the episode (recurrent state and previous action).
    fn reset(&mut self);
    /// The next action.
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError>;
    /// The next action among the moving ones (never STOP), for a caller that decides the stop
    /// itself. The default takes [`Controller::act`] and drives forward instead of stopping.
    fn act_moving(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        Ok(match self.act(input)? {
            Action::Stop => Action::Forward,
            a => a,
        })
    }
}

impl<C: Controller + ?Sized> Controller for &mut C {
    fn reset(&mut self) {
        (**self).reset();
    }

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        (**self).act(input)
    }

    fn act_moving(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        (**self).act_moving(input)
    }
}
