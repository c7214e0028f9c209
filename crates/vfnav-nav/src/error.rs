//! The error type of the navigator.

use vfnav_core::ModuleError;

/// What can go wrong building or stepping a navigator.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    /// The floor plan's building could not be made.
    #[error(transparent)]
    Plan(#[from] vfnav_floorplan::FloorPlanError),
    /// The topological graph or a planner refused.
    #[error(transparent)]
    Topo(#[from] vfnav_topo::TopoError),
    /// The attractor networks refused.
    #[error(transparent)]
    Cann(#[from] vfnav_cann::CannError),
    /// A score map could not be computed.
    #[error(transparent)]
    Descriptor(#[from] vfnav_descriptor::DescriptorError),
    /// A module behind one of the traits failed.
    #[error("{what}: {source}")]
    Module {
        /// Which module.
        what: &'static str,
        /// Its error.
        #[source]
        source: ModuleError,
    },
    /// The navigator was used against its contract (a missing input, a wrong order of calls).
    #[error("{0}")]
    Usage(String),
}

impl NavError {
    /// Wraps a module's error with the module's name.
    pub fn module(what: &'static str) -> impl FnOnce(ModuleError) -> Self {
        move |source| Self::Module { what, source }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = NavError> = std::result::Result<T, E>;
