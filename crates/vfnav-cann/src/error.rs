//! The one error type of this crate.

/// What can go wrong. A failed [`crate::Localizer::step`] leaves the networks unchanged.
#[derive(Debug, thiserror::Error)]
pub enum CannError {
    /// A parameter is out of its range.
    #[error("invalid parameter `{name}`: {reason}")]
    Param {
        /// Which parameter.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
    /// An input array has the wrong shape.
    #[error("{what} has shape {got:?}, expected {expected:?}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// What the network needs.
        expected: Vec<usize>,
        /// What was given.
        got: Vec<usize>,
    },
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite{where_}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Where (empty, or ` at cell (i, j)` and the like).
        where_: String,
    },
    /// A mode that needs a score map was given none.
    #[error("the {mode} mode needs a score map at every step")]
    MissingScores {
        /// The mode.
        mode: &'static str,
    },
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, CannError>;

pub(crate) fn param(name: &'static str, ok: bool, reason: impl FnOnce() -> String) -> Result<()> {
    if ok { Ok(()) } else { Err(CannError::Param { name, reason: reason() }) }
}
