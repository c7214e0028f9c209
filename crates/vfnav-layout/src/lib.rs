//! A room's layout from one equirectangular panorama, and where in a floor plan it was taken.
//!
//! A small network ([`net`], feature `torch`) predicts per column of the panorama the elevation
//! at which the floor meets the walls and the one at which the ceiling does. With the camera's
//! height these are distances ([`Boundaries::distances`]; an unknown ceiling is estimated from
//! the two boundaries' ratio), and distances are what a floor plan knows: [`PlanRays`] casts the
//! plan's rays at every place a camera can stand, and [`match_layout`] scores every place and
//! heading. The network sees geometry, not colour: it is trained ([`train`], feature `train`) on
//! photo-like renders with random cameras (0.3–1.8 m high, ceilings of 2.2–3.2 m, tilted a few
//! degrees), materials, lights and camera effects, with labels the simulator knows exactly.
//! An ordinary photo's bearing turns clockwise with its columns in a plan drawn y up, the
//! simulator's renders' counter-clockwise: [`ColumnOrder`], [`locate_layout`]. For many photos
//! of one plan, a [`PreparedPlan`] holds its building and rays (`PhotoLocalizer::prepare`).
//!
//! ```
//! use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Wall};
//! use vfnav_layout::{Camera, MatchParams, PlanRays, match_layout, true_boundaries};
//!
//! let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
//! let plan = FloorPlan {
//!     name: "room".into(),
//!     walls: vec![w([0.0, 0.0], [5.0, 0.0]), w([5.0, 0.0], [5.0, 3.0]), w([5.0, 3.0], [0.0, 3.0]), w([0.0, 3.0], [0.0, 0.0])],
//!     doors: vec![],
//!     windows: vec![],
//!     rooms: vec![],
//!     ceiling_m: None,
//! };
//! let building = Building::new(plan, BuildingParams::default())?;
//! let camera = Camera { height_m: 1.5, ceiling_m: Some(2.5) };
//! // What a perfect network would see from (1.2, 1.0), heading 30°.
//! let seen = true_boundaries(&building, [1.2, 1.0], 30f64.to_radians(), &camera, 2.5);
//! let (_, best) = match_layout(&PlanRays::new(&building), &seen.distances(&camera), 1, &MatchParams::default());
//! assert!((best[0].x_m - 1.2).hypot(best[0].y_m - 1.0) < 0.15);
//! # Ok::<(), vfnav_floorplan::FloorPlanError>(())
//! ```

#[cfg(feature = "train")]
pub mod clutter;
mod error;
mod geometry;
#[cfg(feature = "torch")]
mod model;
#[cfg(feature = "torch")]
pub mod net;
mod panorama;
#[cfg(feature = "train")]
pub mod train;

pub use error::{LayoutError, Result};
pub use geometry::{
    BinLikelihood, Boundaries, CEILING_SEARCH_M, CEILING_SEARCH_STEPS, CEILING_WEIGHT, COLUMNS, Camera,
    ColumnDistances, ColumnOrder, LIKELIHOOD_BLUR, LIKELIHOOD_CAP, MAX_RANGE_M, MatchParams, PlanRays,
    PoseHypothesis, PreparedPlan, RAYS, ceiling_candidates, locate_either, locate_layout, match_layout,
    match_likelihood, match_unknown_ceiling, refine_pose, true_boundaries,
};
#[cfg(feature = "torch")]
pub use model::{LayoutModel, PhotoFix, PhotoLocalizer, first_line, sidecar};
pub use panorama::{check_aspect, network_input, read_panorama, resample};
