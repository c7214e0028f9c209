//! The one error type of this crate.

/// What can go wrong planning.
#[derive(Debug, thiserror::Error)]
pub enum TopoError {
    /// The plan could not be analysed or drawn.
    #[error(transparent)]
    Plan(#[from] vfnav_floorplan::FloorPlanError),
    /// A position is not a finite point.
    #[error("{what} ({x}, {y}) is not a finite position")]
    NonFinite {
        /// Which position.
        what: &'static str,
        /// x.
        x: f64,
        /// y.
        y: f64,
    },
    /// The plan has no room to put a position in.
    #[error("{what} ({x:.2}, {y:.2}) is not in or near any room of the plan")]
    NoRoom {
        /// Which position.
        what: &'static str,
        /// x.
        x: f64,
        /// y.
        y: f64,
    },
    /// No door path joins the two rooms.
    #[error("room {to} (goal) cannot be reached from room {from} through the plan's open doors")]
    Unreachable {
        /// Start room.
        from: usize,
        /// Goal room.
        to: usize,
    },
    /// No grid path joins start and goal.
    #[error("no path on the occupancy grid from ({:.2}, {:.2}) to ({:.2}, {:.2})", from[0], from[1], to[0], to[1])]
    NoGridPath {
        /// Start.
        from: [f64; 2],
        /// Goal.
        to: [f64; 2],
    },
    /// A parameter out of range.
    #[error("invalid parameter `{name}`: {reason}")]
    Param {
        /// Which.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// Writing a file failed.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, TopoError>;

pub(crate) fn finite(what: &'static str, p: [f64; 2]) -> Result<()> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(())
    } else {
        Err(TopoError::NonFinite { what, x: p[0], y: p[1] })
    }
}
