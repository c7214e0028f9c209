//! The trained networks at run time: the models folder ([`ModelPaths`]), the image encoder and
//! the policy behind the navigator's traits ([`EncoderDescriber`], and `TorchController`, which
//! implements [`vfnav_core::Controller`] itself), the [`Batcher`] that gathers the network calls
//! of episodes run side by side, the navigator's map with the encoders' descriptors
//! ([`describe_map`]), and libtorch's set-up ([`set_threads`]).
//!
//! ```no_run
//! use vfnav_models::{EncoderDescriber, ModelPaths, default_models_dir};
//! use vfnav_nav::ImageDescriber;
//!
//! let models = ModelPaths::new(&default_models_dir())?;
//! let encoders = models.encoders()?;
//! let mut describer = EncoderDescriber { encoders: &encoders, batch: None };
//! let c = encoders.config();
//! let descriptor = describer.describe(&vfnav_core::Image::new(c.width as usize, c.height as usize))?;
//! assert_eq!(descriptor.v, 16);
//! # Ok::<(), Box<dyn std::error::Error + Send + Sync>>(())
//! ```

pub mod batch;
mod error;
mod map;
mod modules;
mod paths;
mod runtime;

pub use batch::{Batcher, Member, Net};
pub use error::{ModelsError, Result};
pub use map::describe_map;
pub use modules::{BatchedController, EncoderDescriber};
pub use paths::{MODEL_FILES, ModelPaths, default_models_dir};
pub use runtime::{TorchInfo, set_threads, torch_info, torchscript_round_trip};
