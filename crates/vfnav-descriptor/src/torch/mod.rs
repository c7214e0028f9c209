//! The encoders (tch): the image branch over panoramas and the map branch over ray features, both
//! rotation-equivariant by construction (circular padding along azimuth, total stride of one
//! segment); triplet training (Eq. 4) on panoramas rendered in furnished training houses; and the
//! TorchScript models used at run time, with the map-descriptor cache.

mod encoders;
#[cfg(feature = "train")]
mod eval;
mod net;
#[cfg(all(test, feature = "train"))]
mod tests;
#[cfg(feature = "train")]
mod train;

pub use crate::cache::default_cache_dir;
pub use encoders::{Encoders, export_encoders};
#[cfg(feature = "train")]
pub use eval::{MatchingEval, evaluate_matching};
pub use net::*;
#[cfg(feature = "train")]
pub use train::*;
