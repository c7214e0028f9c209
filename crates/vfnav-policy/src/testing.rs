//! Fixtures shared by the unit tests.

use vfnav_floorplan::{FloorPlan, Point, Wall};
use vfnav_sim::NavGrid;

/// The navigation grid of an empty 6 m × 6 m room (walls 0.1 m thick along x, y ∈ {0, 6}).
pub(crate) fn empty_room() -> NavGrid {
    let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
    let plan = FloorPlan {
        name: "room".into(),
        walls: vec![
            wall([0.0, 0.0], [6.0, 0.0]),
            wall([6.0, 0.0], [6.0, 6.0]),
            wall([6.0, 6.0], [0.0, 6.0]),
            wall([0.0, 6.0], [0.0, 0.0]),
        ],
        doors: vec![],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    };
    NavGrid::new(&plan, &[], vfnav_sim::NavParams::default()).expect("an empty room has free space")
}
