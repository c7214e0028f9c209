//! Continuous attractor networks for localization (VF-Nav §4.2): a grid-cell 2D CANN and a
//! head-direction 1D CANN that fuse noisy odometry with visual score maps, and a [`Localizer`]
//! that runs them (or dead reckoning, or plain score-map matching) behind one `step`.
//!
//! The crate depends on no other vfnav crate: score maps come in as plain arrays ([`Scores`]),
//! odometry as [`Odometry`].
//!
//! ```
//! use vfnav_cann::{Grid, Localizer, LocalizerParams, Odometry, Pose};
//!
//! let grid = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 60, ny: 40 };
//! let mut loc = Localizer::new(grid, LocalizerParams::default(), None)?;
//! loc.init_known(Pose { x: 1.0, y: 2.0, yaw: 0.0 })?;
//! // Ten steps of 0.2 m east without visual input: path integration only.
//! for _ in 0..10 {
//!     loc.step(Odometry { d_m: 0.2, theta_rad: 0.0, alpha_rad: 0.0 }, None)?;
//! }
//! let e = loc.estimate();
//! assert!((e.x - 3.0).abs() < 0.05 && (e.y - 2.0).abs() < 0.05);
//! # Ok::<(), vfnav_cann::CannError>(())
//! ```

mod error;
mod grid;
mod heatmap;
mod kernel;
mod localizer;
mod ring;

pub use error::{CannError, Result};
pub use grid::{CellRect, Grid, GridCellParams, GridCells, Scores};
pub use heatmap::{activity_image, ramp};
pub use localizer::{Localizer, LocalizerParams, Mode, Odometry, Pose, PoseEstimate};
pub use ring::{HeadDirection, HeadDirectionParams};
