//! The committed encoders (`fixtures/models/`) load, give finite descriptors of the right shape,
//! and agree with the renderer's column convention: the same spot rendered one segment further
//! counter-clockwise gives the descriptor rotated by one segment (Eq. 3).
#![cfg(feature = "torch")]

use std::path::Path;

use vfnav_descriptor::torch::Encoders;
use vfnav_descriptor::{D, V, similarity};
use vfnav_sim::{HouseParams, Image, Pose, World, generate_house};

fn models() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models")
}

#[test]
fn committed_encoders_load_and_are_consistent_with_the_renderer() {
    let enc = Encoders::load(&models()).expect("committed encoders load");
    assert_eq!((enc.config().v as usize, enc.config().d as usize), (V, D));
    let plan = generate_house(&HouseParams::default(), vfnav_sim::EVAL_SEEDS.start + 3).unwrap();
    let world = World::furnished(&plan, 0).unwrap();
    let p = world.building().rooms()[0].anchor;
    let mut a = Image::new(256, 64);
    let mut b = Image::new(256, 64);
    world.renderer().panorama(Pose { x: p[0], y: p[1], yaw: 0.2 }, 256, 64, &mut a);
    world.renderer().panorama(
        Pose { x: p[0], y: p[1], yaw: 0.2 + std::f64::consts::TAU / V as f64 },
        256,
        64,
        &mut b,
    );
    let da = enc.describe(&a).unwrap();
    let db = enc.describe(&b).unwrap();
    assert!(da.data.iter().all(|x| x.is_finite()));
    // Turning left by one segment: segment k now sees what segment k + 1 saw.
    let s = similarity(&db, &da.rotate(1)).unwrap();
    assert!(s > 0.999, "similarity of the shifted descriptors {s}");
    let unshifted = similarity(&db, &da).unwrap();
    assert!(unshifted < s, "{unshifted} vs {s}");
    // Map descriptors of the plan: finite, one per cell the robot can stand in (interior floor and
    // open doorways).
    let map = enc.map_descriptors(world.building(), None).unwrap();
    assert_eq!(map.len(), world.building().passable().iter().filter(|b| **b).count());
    assert!(map.spectrum.iter().all(|x| x.is_finite()));
}
