//! Property tests: JSON round trips, no panics on any input, ray casting against brute force.

use proptest::prelude::*;

use crate::building::{Building, BuildingParams};
use crate::model::FloorPlan;
use crate::ray::{HitKind, RayCaster};
use crate::strategies::{floor_plan, lattice_plan};

/// The nearest opaque hit by testing every edge of every slab.
fn brute_first_hit(plan: &FloorPlan, o: [f64; 2], yaw: f64, max: f64) -> Option<f64> {
    let dir = [yaw.cos(), yaw.sin()];
    let mut best: Option<f64> = None;
    for slab in crate::slab::slabs(plan) {
        if slab.kind == crate::slab::SlabKind::Door && plan.doors[slab.index].open {
            continue;
        }
        let c = slab.corners();
        for e in 0..4 {
            let (a, b) = (c[e], c[(e + 1) % 4]);
            let d = crate::geom::sub(b, a);
            let denom = crate::geom::cross(dir, d);
            if denom.abs() < 1e-15 {
                continue;
            }
            let w = crate::geom::sub(a, o);
            let t = crate::geom::cross(w, d) / denom;
            let u = crate::geom::cross(w, dir) / denom;
            if t > 1e-9 && t <= max && (0.0..=1.0).contains(&u) && best.is_none_or(|bt| t < bt) {
                best = Some(t);
            }
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn valid_plans_survive_write_then_read(plan in floor_plan()) {
        let text = plan.to_json();
        let back = FloorPlan::from_json(&text).expect("a written plan reads back");
        prop_assert_eq!(&back, &plan);
        prop_assert_eq!(back.to_json(), text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(FloorPlan::from_json(&text).is_err());
    }

    #[test]
    fn mutated_json_never_panics(plan in floor_plan(), cut in 0usize..2000, byte in any::<u8>(), mode in 0u8..3) {
        let mut bytes = plan.to_json().into_bytes();
        let at = cut % bytes.len();
        match mode {
            0 => bytes.truncate(at),
            1 => bytes[at] = byte,
            _ => bytes.insert(at, byte),
        }
        let text = String::from_utf8_lossy(&bytes);
        // Either a valid plan or an error; never a panic.
        if let Ok(p) = FloorPlan::from_json(&text) {
            prop_assert!(p.validate().is_ok());
        }
    }

    #[test]
    fn ray_casting_agrees_with_brute_force(plan in floor_plan(), ox in -60.0f64..60.0, oy in -60.0f64..60.0, yaw in -7.0f64..7.0, max in 0.5f64..150.0) {
        let rc = RayCaster::new(&plan);
        let got = rc.first_hit([ox, oy], yaw, max).map(|h| h.dist_m);
        let want = brute_first_hit(&plan, [ox, oy], yaw, max);
        match (got, want) {
            (None, None) => {}
            (Some(g), Some(w)) => prop_assert!((g - w).abs() < 1e-7, "got {} want {}", g, w),
            (g, w) => prop_assert!(false, "got {:?} want {:?}", g, w),
        }
        // `cast` ends with the same opaque hit, after open doors only.
        let mut hits = Vec::new();
        rc.cast([ox, oy], yaw, max, &mut hits);
        if let Some(last) = hits.last().filter(|h| h.kind != HitKind::OpenDoor) {
            prop_assert!((last.dist_m - want.unwrap_or(f64::NAN)).abs() < 1e-7);
        }
        prop_assert!(hits.windows(2).all(|w| w[0].dist_m <= w[1].dist_m));
        prop_assert!(hits.iter().rev().skip(1).all(|h| h.kind == HitKind::OpenDoor));
    }

    #[test]
    fn lattice_rooms_are_the_lattice_cells(plan in lattice_plan()) {
        let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
        let (lo, hi) = plan.bounds();
        let inner_x = plan.walls.iter().filter(|w| w.a[0] == w.b[0] && w.a[0] > lo[0] && w.a[0] < hi[0]).count();
        let inner_y = plan.walls.iter().filter(|w| w.a[1] == w.b[1] && w.a[1] > lo[1] && w.a[1] < hi[1]).count();
        // Every room is one lattice cell.
        prop_assert_eq!(b.rooms().len(), (inner_x + 1) * (inner_y + 1));
        for d in b.doors() {
            prop_assert!(d.rooms().is_some(), "every lattice door joins two rooms: {:?}", d);
        }
    }
}
