//! Export to the ROS `map_server` format: an 8-bit PGM occupancy image and its YAML, so that a
//! ROS navigation stack can load the same building (`map_server`'s trinary mode).
//!
//! Pixels: passable floor (interior floor and open doors between rooms) is 254 (free), walls,
//! windows and closed doors are 0 (occupied), everything outside the building is 205 (unknown).
//! Row 0 of the image is the plan's top (largest y); `origin` is the lower-left pixel's corner in
//! plan metres, as `map_server` reads it.

use crate::building::Building;
use crate::raster::CellKind;

/// `map.pgm`'s value for passable floor.
pub const FREE: u8 = 254;
/// For walls, windows and closed doors.
pub const OCCUPIED: u8 = 0;
/// For what lies outside the building.
pub const UNKNOWN: u8 = 205;

/// A map in the `map_server` format.
#[derive(Clone, Debug, PartialEq)]
pub struct RosMap {
    /// Width in pixels (the building grid's `nx`).
    pub width: usize,
    /// Height in pixels (`ny`).
    pub height: usize,
    /// Metres per pixel.
    pub resolution_m: f64,
    /// The lower-left corner of the image in plan metres.
    pub origin: [f64; 2],
    /// Row-major pixels, top row first.
    pub pixels: Vec<u8>,
}

impl RosMap {
    /// The map of a building, one pixel per cell of its grid (`BuildingParams::res_m`).
    pub fn of(building: &Building) -> Self {
        let spec = building.spec();
        let (nx, ny) = (spec.nx, spec.ny);
        let raster = building.raster();
        let (interior, passable) = (building.interior(), building.passable());
        let mut pixels = vec![UNKNOWN; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let c = spec.index(i, j);
                let value = if passable[c] {
                    FREE
                } else if raster.kind(c) != CellKind::Free {
                    OCCUPIED
                } else if interior[c] {
                    FREE
                } else {
                    UNKNOWN
                };
                // Image row 0 is the top of the plan: grid row ny − 1.
                pixels[(ny - 1 - j) * nx + i] = value;
            }
        }
        Self { width: nx, height: ny, resolution_m: spec.res, origin: [spec.x0, spec.y0], pixels }
    }

    /// `map.pgm`: binary PGM (P5), maximum value 255.
    pub fn pgm(&self) -> Vec<u8> {
        let mut out =
            format!("P5\n# vfnav-floorplan/1 export\n{} {}\n255\n", self.width, self.height).into_bytes();
        out.extend_from_slice(&self.pixels);
        out
    }

    /// `map.yaml` for `image` (the PGM's file name beside it).
    pub fn yaml(&self, image: &str) -> String {
        format!(
            "image: {image}\nmode: trinary\nresolution: {:.6}\norigin: [{:.6}, {:.6}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            self.resolution_m, self.origin[0], self.origin[1]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::building::BuildingParams;
    use crate::model::{Door, FloorPlan, Wall};

    #[test]
    fn a_two_room_plan_exports_walls_doors_and_outside() {
        let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
        let plan = FloorPlan {
            name: "two".into(),
            walls: vec![
                w([0.0, 0.0], [6.0, 0.0]),
                w([6.0, 0.0], [6.0, 3.0]),
                w([6.0, 3.0], [0.0, 3.0]),
                w([0.0, 3.0], [0.0, 0.0]),
                w([3.0, 0.0], [3.0, 3.0]),
            ],
            doors: vec![Door { a: [3.0, 1.0], b: [3.0, 2.0], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let b = Building::new(plan, BuildingParams::default()).unwrap();
        let m = RosMap::of(&b);
        let at = |x: f64, y: f64| {
            let i = ((x - m.origin[0]) / m.resolution_m) as usize;
            let j = ((y - m.origin[1]) / m.resolution_m) as usize;
            assert!(i < m.width && j < m.height, "({x}, {y}) is off the map");
            m.pixels[(m.height - 1 - j) * m.width + i]
        };
        assert_eq!(at(1.5, 1.5), FREE);
        assert_eq!(at(3.0, 1.5), FREE, "the open door");
        assert_eq!(at(3.0, 0.5), OCCUPIED, "the wall between the rooms");
        assert_eq!(at(6.0, 1.5), OCCUPIED);
        assert_eq!(at(6.2, 1.5), UNKNOWN, "outside");
        let pgm = m.pgm();
        let header = format!("P5\n# vfnav-floorplan/1 export\n{} {}\n255\n", m.width, m.height);
        assert_eq!(&pgm[..header.len()], header.as_bytes());
        assert_eq!(&pgm[header.len()..], &m.pixels[..]);
        let yaml = m.yaml("map.pgm");
        assert!(yaml.contains("resolution: 0.100000") && yaml.contains("image: map.pgm"), "{yaml}");
    }
}
