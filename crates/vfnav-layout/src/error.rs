//! The error type of the layout crate.

use std::path::PathBuf;

/// What can go wrong reading a panorama, predicting its layout or matching it to a plan.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// A panorama cannot be used.
    #[error("{}: {reason}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A camera or input value is out of range.
    #[error("{what}: {reason}")]
    Input {
        /// Which value.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A model file is missing or unusable.
    #[error("model {}: {reason}", path.display())]
    Model {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The plan has no floor to localize on.
    #[error(transparent)]
    Plan(#[from] vfnav_floorplan::FloorPlanError),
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
pub type Result<T, E = LayoutError> = std::result::Result<T, E>;
