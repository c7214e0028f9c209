//! The error type of the control module.

use std::path::PathBuf;

/// What can go wrong building, training, saving or loading a policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// libtorch reported an error.
    /// (Only the first line of libtorch's message: the rest is its C++ backtrace.)
    #[error("libtorch: {}", .0.to_string().lines().next().unwrap_or_default())]
    Torch(#[from] tch::TchError),
    /// The simulator reported an error.
    #[cfg(feature = "train")]
    #[error(transparent)]
    Sim(#[from] vfnav_sim::SimError),
    /// A model file is missing or unreadable.
    #[error("model {}: {reason}", path.display())]
    Model {
        /// The file.
        path: PathBuf,
        /// Why it cannot be used.
        reason: String,
    },
    /// An input has the wrong shape or value.
    #[error("{what}: {reason}")]
    Input {
        /// Which input.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
