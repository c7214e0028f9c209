//! Diagnostic: does the image descriptor tell a shut door from an open one? At poses in front of
//! each door, the score of the panorama against the map descriptor with the door open and with it
//! closed, in a world where the door is open and one where it is shut.
#![allow(clippy::print_stdout, clippy::unwrap_used)]
use vfnav_descriptor::ScoreMap;
use vfnav_descriptor::torch::{Encoders, default_cache_dir};
use vfnav_sim::Image;

fn score_at(
    map: &vfnav_descriptor::MapDescriptors,
    d: &vfnav_descriptor::Descriptor,
    p: [f64; 2],
) -> Option<f32> {
    let s = map.spec();
    let i = ((p[0] - s.x0) / s.res).floor() as usize;
    let j = ((p[1] - s.y0) / s.res).floor() as usize;
    let mut sm = ScoreMap::zeros(s, map.v);
    map.score_window(d, i.saturating_sub(1), i + 2, j.saturating_sub(1), j + 2, &mut sm).unwrap();
    let k = j * s.nx + i;
    let v = sm.v;
    let best = sm.values[k * v..(k + 1) * v].iter().copied().fold(0.0f32, f32::max);
    (best > 0.0).then_some(best)
}

fn main() {
    let plan = vfnav_floorplan::FloorPlan::read(std::env::args().nth(1).unwrap()).unwrap();
    let enc = Encoders::load(std::path::Path::new("fixtures/models")).unwrap();
    let ctx =
        vfnav_eval::episode::PlanContext::new(&plan, 5, Some(&enc), Some(&default_cache_dir())).unwrap();
    let open_map = ctx.map.descriptors().unwrap();
    let (w, h) = (enc.config().width as usize, enc.config().height as usize);
    let mut img = Image::new(w, h);
    for (di, door) in plan.doors.iter().enumerate() {
        let shut = ctx.world.with_doors_shut(&[di]).unwrap();
        let t0 = std::time::Instant::now();
        let closed_map = enc.map_descriptors(shut.building(), None).unwrap();
        println!(
            "closed map of door {di}: {} points, {:.0} ms",
            closed_map.len(),
            t0.elapsed().as_secs_f64() * 1e3
        );
        let c = [(door.a[0] + door.b[0]) / 2.0, (door.a[1] + door.b[1]) / 2.0];
        let (dx, dy) = (door.b[0] - door.a[0], door.b[1] - door.a[1]);
        let l = dx.hypot(dy);
        let n = [-dy / l, dx / l];
        for side in [-1.0, 1.0] {
            for dist in [0.5, 0.8, 1.2, 1.8] {
                let p = [c[0] + side * n[0] * dist, c[1] + side * n[1] * dist];
                if !ctx.world.nav().is_free(p) {
                    continue;
                }
                let face = (-side * n[1]).atan2(-side * n[0]);
                let mut row = Vec::new();
                for (wname, world) in [("open", &*ctx.world), ("shut", &shut)] {
                    for dyaw in [0.0, 1.2, 3.1] {
                        let pose = vfnav_core::Pose { x: p[0], y: p[1], yaw: face + dyaw };
                        world.renderer().panorama(pose, w, h, &mut img);
                        let d = enc.describe(&img).unwrap();
                        let so = score_at(open_map, &d, p);
                        let sc = score_at(&closed_map, &d, p);
                        if let (Some(so), Some(sc)) = (so, sc) {
                            row.push(format!("{wname}/{dyaw:.1}: {:+.3} ({so:.3}/{sc:.3})", sc - so));
                        }
                    }
                }
                println!("door {di} side {side:+} dist {dist:.1} | {}", row.join("  "));
            }
        }
    }
}
