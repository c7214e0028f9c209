//! The trained networks behind the navigator's traits: the image encoder as an
//! [`ImageDescriber`] and the policy as a [`Controller`], each alone or through a [`Batcher`].

use vfnav_core::{Action, ControlInput, Controller, Image, ModuleError};
use vfnav_descriptor::Descriptor;
use vfnav_descriptor::torch::Encoders;
use vfnav_nav::ImageDescriber;
use vfnav_policy::TorchController;

use crate::batch::{Batcher, Net};

/// The image encoder of `encoders`, each call alone or, with `batch`, gathered with the calls
/// of episodes run side by side.
#[derive(Clone, Copy, Debug)]
pub struct EncoderDescriber<'a> {
    /// The encoders.
    pub encoders: &'a Encoders,
    /// Batched calls (none: each call on its own).
    pub batch: Option<&'a Batcher<'a>>,
}

impl ImageDescriber for EncoderDescriber<'_> {
    fn describe(&mut self, panorama: &Image) -> Result<Descriptor, ModuleError> {
        let enc = self.encoders;
        Ok(match self.batch {
            None => enc.describe(panorama)?,
            Some(b) => enc.descriptor_of_row(&b.call(Net::Image, vec![enc.panorama_input(panorama)?])?)?,
        })
    }
}

/// A policy whose calls go through a [`Batcher`] (its network is the batcher's; the controller
/// keeps the episode's recurrent state).
#[derive(Debug)]
pub struct BatchedController<'a, 'b> {
    /// The episode's controller.
    pub controller: &'a mut TorchController,
    /// Where its forward passes run.
    pub batch: &'a Batcher<'b>,
}

impl BatchedController<'_, '_> {
    fn act_with(&mut self, input: &ControlInput<'_>, allow_stop: bool) -> Result<Action, ModuleError> {
        let out = self.batch.call(Net::Policy, self.controller.step_inputs(input)?)?;
        Ok(self.controller.act_on_output(&out, allow_stop)?)
    }
}

impl Controller for BatchedController<'_, '_> {
    fn reset(&mut self) {
        self.controller.reset();
    }

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        self.act_with(input, true)
    }

    fn act_moving(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        self.act_with(input, false)
    }
}
