//! Circular descriptors for localization in a floor plan (§4.1): the descriptor math of Eq. 1–3,
//! score maps (Eq. 5, 6) as a circular cross-correlation in the Fourier domain of the segment
//! axis (V dot products per sample point instead of V²), the grid and head-direction
//! reductions (Eq. 12, 17), the map branch's ray features, and a disk cache. With the `torch`
//! feature: the image and map encoders, triplet training (Eq. 4) and TorchScript models.
//!
//! ```
//! use vfnav_descriptor::{Descriptor, MapDescriptors, V};
//! use vfnav_floorplan::GridSpec;
//!
//! let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 3, ny: 1 };
//! let d = 4;
//! let data: Vec<f32> = (0..3 * V * d).map(|x| ((x * 7919) % 13) as f32 - 6.0).collect();
//! let map = MapDescriptors::new(&spec, V, d, vec![0, 1, 2], data)?;
//! // The panorama seen at cell 1 with yaw 2π·3/V:
//! let image = map.point(1).rotate(3);
//! let scores = map.score_map(&image)?;
//! // 1 up to the bfloat16 storage of the map.
//! assert!((scores.values[1 * V + 3] - 1.0).abs() < 2e-3);
//! # Ok::<(), vfnav_descriptor::DescriptorError>(())
//! ```

pub mod cache;
mod descriptor;
mod error;
mod map;
mod rays;
mod simd;
#[cfg(feature = "torch")]
pub mod torch;

pub use descriptor::{D, Descriptor, ScoreMap, V, normalize_segments, similarity};
pub use error::{DescriptorError, Result};
pub use map::{BestCell, MapDescriptors, PeakIndex, sample_cells, spectrum_rows};
pub use rays::{MAX_RANGE_M, RAY_FEATURES, RAYS, ray_features};
