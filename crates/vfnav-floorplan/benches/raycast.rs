//! Ray casting throughput on a real plan (R2V) and on a 20 × 20 m lattice of rooms.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, R2vParams, RayCaster, Wall, import_r2v};

fn lattice_20m() -> FloorPlan {
    let mut walls = Vec::new();
    for k in 0..=5 {
        let c = k as f64 * 4.0;
        walls.push(Wall { a: [c, 0.0], b: [c, 20.0], thickness: 0.1 });
        walls.push(Wall { a: [0.0, c], b: [20.0, c], thickness: 0.1 });
    }
    FloorPlan {
        name: "lattice".into(),
        walls,
        doors: vec![],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    }
}

fn bench(c: &mut Criterion) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plans/r2v/plans/00/0e");
    let file = std::fs::read_dir(root)
        .ok()
        .and_then(|mut d| d.next())
        .and_then(|e| e.ok())
        .and_then(|e| std::fs::read_dir(e.path()).ok()?.next()?.ok())
        .map(|e| e.path());
    let mut plans = vec![("lattice-20m", lattice_20m())];
    if let Some(f) = file {
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        if let Ok(imp) = import_r2v(&text, &R2vParams::default()) {
            plans.push(("r2v", imp.plan));
        }
    }
    let mut group = c.benchmark_group("first_hit");
    const RAYS: usize = 4096;
    group.throughput(Throughput::Elements(RAYS as u64));
    for (name, plan) in plans {
        let building = Building::new(plan.clone(), BuildingParams::default()).expect("valid plan");
        let rc = RayCaster::new(&plan);
        // Ray origins: room anchors, all directions.
        let origins: Vec<[f64; 2]> = building.rooms().iter().map(|r| r.anchor).collect();
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for k in 0..RAYS {
                    let o = origins[k % origins.len()];
                    let yaw = k as f64 * (std::f64::consts::TAU / RAYS as f64) * 7.0;
                    if let Some(h) = rc.first_hit(o, yaw, 30.0) {
                        acc += h.dist_m;
                    }
                }
                acc
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
