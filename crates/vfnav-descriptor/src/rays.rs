//! The map branch's input: rays cast from a sample point in the floor plan, with per-ray features
//! of what they hit (wall / door / window / nothing, distance, incidence) and what lies beyond an
//! open door.

use vfnav_floorplan::{HitKind, Point, RayCaster};

/// Rays per sample point (a multiple of V = 16); ray r points at world bearing 2πr/RAYS.
pub const RAYS: usize = 64;
/// Features per ray.
pub const RAY_FEATURES: usize = 10;
/// Rays see this far, metres.
pub const MAX_RANGE_M: f64 = 15.0;

/// Writes the `RAYS × RAY_FEATURES` features of point `p` into `out` (row-major by ray):
/// one-hot first opaque hit (wall, window, closed door, nothing in range), distance / 10,
/// 1 / (1 + distance), cos(incidence), whether the ray passed an open door, distance to that door
/// / 10, whether something stops the ray beyond the door.
pub fn ray_features(caster: &RayCaster, p: Point, out: &mut [f32], hits: &mut Vec<vfnav_floorplan::Hit>) {
    debug_assert_eq!(out.len(), RAYS * RAY_FEATURES);
    for r in 0..RAYS {
        let yaw = std::f64::consts::TAU * r as f64 / RAYS as f64;
        caster.cast(p, yaw, MAX_RANGE_M, hits);
        let f = &mut out[r * RAY_FEATURES..(r + 1) * RAY_FEATURES];
        f.iter_mut().for_each(|x| *x = 0.0);
        let opaque = hits.last().filter(|h| h.kind != HitKind::OpenDoor);
        let door = hits.first().filter(|h| h.kind == HitKind::OpenDoor);
        match opaque {
            Some(h) => {
                let k = match h.kind {
                    HitKind::Wall => 0,
                    HitKind::Window => 1,
                    _ => 2,
                };
                f[k] = 1.0;
                f[4] = (h.dist_m / 10.0) as f32;
                f[5] = (1.0 / (1.0 + h.dist_m)) as f32;
                f[6] = h.incidence_rad.cos() as f32;
            }
            None => {
                f[3] = 1.0;
                f[4] = (MAX_RANGE_M / 10.0) as f32;
            }
        }
        if let Some(d) = door {
            f[7] = 1.0;
            f[8] = (d.dist_m / 10.0) as f32;
            f[9] = if opaque.is_some() { 1.0 } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_floorplan::{Door, FloorPlan, Wall};

    #[test]
    fn rays_see_walls_and_doors_in_their_directions() {
        let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        let plan = FloorPlan {
            name: "t".into(),
            walls: vec![
                wall([0.0, 0.0], [8.0, 0.0]),
                wall([8.0, 0.0], [8.0, 4.0]),
                wall([8.0, 4.0], [0.0, 4.0]),
                wall([0.0, 4.0], [0.0, 0.0]),
                wall([4.0, 0.0], [4.0, 4.0]),
            ],
            doors: vec![Door { a: [4.0, 1.5], b: [4.0, 2.5], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let rc = RayCaster::new(&plan);
        let mut out = vec![0.0; RAYS * RAY_FEATURES];
        let mut hits = Vec::new();
        ray_features(&rc, [2.0, 2.0], &mut out, &mut hits);
        // Ray 0 (east) passes the open door (its centre line) at 2 m, stops at the far wall at 5.95 m.
        let f0 = &out[..RAY_FEATURES];
        assert_eq!(f0[0], 1.0);
        assert!((f0[4] - 0.595).abs() < 1e-5 && f0[7] == 1.0 && (f0[8] - 0.2).abs() < 1e-5);
        // Ray 32 (west) hits the wall at 1.95 m, head on.
        let f = &out[32 * RAY_FEATURES..33 * RAY_FEATURES];
        assert!(f[0] == 1.0 && (f[4] - 0.195).abs() < 1e-5 && (f[6] - 1.0).abs() < 1e-5 && f[7] == 0.0);
    }
}
