//! The error type of the run-time models.

use std::path::PathBuf;

/// What can go wrong loading or running the models.
#[derive(Debug, thiserror::Error)]
pub enum ModelsError {
    /// libtorch reported an error.
    /// (Only the first line of libtorch's message: the rest is its C++ backtrace.)
    #[error("libtorch: {}", .0.to_string().lines().next().unwrap_or_default())]
    Torch(#[from] tch::TchError),
    /// The encoders refused.
    #[error(transparent)]
    Descriptor(#[from] vfnav_descriptor::DescriptorError),
    /// The policy refused.
    #[error(transparent)]
    Policy(#[from] vfnav_policy::PolicyError),
    /// A models folder lacks files or holds unusable ones.
    #[error("models folder {}: {reason}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A batched call failed (the message of the pass that failed).
    #[error("batched network call: {0}")]
    Batch(String),
}

/// Shorthand for results of this crate.
pub type Result<T, E = ModelsError> = std::result::Result<T, E>;
