//! The error type of the simulator.

use std::path::PathBuf;

/// Everything that can go wrong building scenes, sampling episodes or stepping the robot.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The floor plan is invalid.
    #[error(transparent)]
    Plan(#[from] vfnav_floorplan::FloorPlanError),
    /// A scene file is malformed.
    #[error("malformed scene JSON at `{path}`: {message}")]
    SceneJson {
        /// Where in the document.
        path: String,
        /// What the parser said.
        message: String,
    },
    /// A scene file names another format.
    #[error("unsupported scene format {found:?}: expected \"{expected}\"")]
    SceneFormat {
        /// The value found.
        found: String,
        /// The format this version reads.
        expected: &'static str,
    },
    /// A field of a scene holds a value that is not allowed.
    #[error("invalid scene: `{field}` {reason}")]
    InvalidScene {
        /// Which field, with its index.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter is out of range.
    #[error("parameter `{name}` {reason}")]
    Param {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The plan cannot hold episodes.
    #[error("plan `{plan}` cannot hold episodes: {reason}")]
    NoEpisodes {
        /// The plan's name.
        plan: String,
        /// Why.
        reason: String,
    },
    /// A point that must be free space is not.
    #[error("{what} at ({x:.2}, {y:.2}) is not free space the robot can stand in")]
    NotFree {
        /// What the point is (start, goal).
        what: &'static str,
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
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
    /// Writing an image failed.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;
