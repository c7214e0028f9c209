//! The error type of the descriptor crate.

use std::path::PathBuf;

/// What can go wrong computing, caching or learning descriptors.
#[derive(Debug, thiserror::Error)]
pub enum DescriptorError {
    /// An array has the wrong size.
    #[error("{what}: expected {expected}, got {got} values")]
    Shape {
        /// Which array.
        what: &'static str,
        /// The expected shape.
        expected: String,
        /// What was given.
        got: usize,
    },
    /// NaN or infinite values.
    #[error("{what} holds NaN or infinite values")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// Encoder sizes that do not fit together.
    #[error("encoder configuration: {reason}")]
    Config {
        /// What does not fit.
        reason: String,
    },
    /// The floor plan is invalid.
    #[error(transparent)]
    Plan(#[from] vfnav_floorplan::FloorPlanError),
    /// A model file is missing or unusable.
    #[error("model {}: {reason}", path.display())]
    Model {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// libtorch reported an error.
    #[cfg(feature = "torch")]
    /// (Only the first line of libtorch's message: the rest is its C++ backtrace.)
    #[error("libtorch: {}", .0.to_string().lines().next().unwrap_or_default())]
    Torch(#[from] tch::TchError),
    /// The simulator reported an error.
    #[cfg(feature = "train")]
    #[error(transparent)]
    Sim(#[from] vfnav_sim::SimError),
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
pub type Result<T, E = DescriptorError> = std::result::Result<T, E>;
