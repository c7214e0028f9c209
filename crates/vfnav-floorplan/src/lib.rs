//! Building floor plans for vfnav: the `vfnav-floorplan/1` model and JSON format, an importer for
//! R2V annotations, rasterization at any resolution, the building's interior and rooms, 2D ray
//! casting, and PNG drawing.
//!
//! Metres and radians throughout; x east, y north, yaw counter-clockwise from +x.
//!
//! ```
//! use vfnav_floorplan::{Building, BuildingParams, FloorPlan, RayCaster};
//!
//! let plan = FloorPlan::from_json(r#"{
//!   "format": "vfnav-floorplan/1", "name": "two-rooms",
//!   "walls": [{"a": [0, 0], "b": [8, 0]}, {"a": [8, 0], "b": [8, 4]},
//!             {"a": [8, 4], "b": [0, 4]}, {"a": [0, 4], "b": [0, 0]},
//!             {"a": [4, 0], "b": [4, 4]}],
//!   "doors": [{"a": [4, 1.5], "b": [4, 2.4]}]
//! }"#)?;
//! let building = Building::new(plan, BuildingParams::default())?;
//! assert_eq!(building.rooms().len(), 2);
//! assert!(building.doors()[0].rooms().is_some());
//!
//! let caster = RayCaster::new(building.plan());
//! let hit = caster.first_hit([2.0, 2.0], std::f64::consts::PI, 10.0).expect("a wall");
//! assert!((hit.dist_m - 1.95).abs() < 1e-9);
//! # Ok::<(), vfnav_floorplan::FloorPlanError>(())
//! ```

mod building;
mod draw;
mod error;
mod geom;
mod model;
#[cfg(test)]
mod props;
mod r2v;
mod raster;
mod ray;
pub mod ros;
mod slab;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use building::{Building, BuildingParams, DoorLink, Room, Side};
pub use draw::{
    Canvas, Color, draw_building, draw_scale_bar, palette, plan_key, scale_bar_m, text, text_width,
};
pub use error::{FloorPlanError, Result};
pub use geom::{Point, add_scaled, cross, dist, dist_to_segment, dot, midpoint, segment_gap, sub};
pub use model::{
    CEILING_RANGE_M, DEFAULT_WALL_THICKNESS_M, Door, FORMAT, FloorPlan, MAX_EXTENT_M, RoomLabel, Wall,
    Window, other_format,
};
pub use r2v::{
    ASSUMED_DOOR_WIDTH_M, FALLBACK_M_PER_PX, R2vImport, R2vParams, ROOM_CATEGORIES, estimate_m_per_px,
    import_r2v,
};
pub use raster::{CellKind, GridSpec, Raster};
pub use ray::{Hit, HitKind, RayCaster, SegmentIndex};
pub use slab::{Slab, SlabKind, slabs};
