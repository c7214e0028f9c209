//! Score map speed on a 20 × 20 m plan at 0.1 m, V 16, D 128 (target ≤ 40 ms on one core), and a
//! tracking window of 3 × 3 m.

#![allow(clippy::print_stderr)]

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_descriptor::{D, Descriptor, MapDescriptors, ScoreMap, V, sample_cells};
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Wall};

fn plan_20m() -> FloorPlan {
    let mut walls = Vec::new();
    for k in 0..=4 {
        let c = k as f64 * 5.0;
        walls.push(Wall { a: [c, 0.0], b: [c, 20.0], thickness: 0.1 });
        walls.push(Wall { a: [0.0, c], b: [20.0, c], thickness: 0.1 });
    }
    FloorPlan { name: "grid-20m".into(), walls, doors: vec![], windows: vec![], rooms: vec![] }
}

fn bench(c: &mut Criterion) {
    let b = Building::new(plan_20m(), BuildingParams::default()).expect("plan");
    let cells = sample_cells(&b);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
    let n = cells.len();
    let map = MapDescriptors::new(b.spec(), V, D, cells, data).expect("map");
    let img = Descriptor::new(V, D, (0..V * D).map(|_| rng.random_range(-1.0..1.0)).collect()).expect("img");
    eprintln!("{n} sample points, {:.0} MB of map descriptors", (n * V * D * 4) as f64 / 1e6);
    c.bench_function("score_map_full_20x20m", |bench| bench.iter(|| map.score_map(&img).expect("ok")));
    let mut out = ScoreMap::zeros(map.spec(), V);
    c.bench_function("score_map_window_3x3m", |bench| {
        bench.iter(|| map.score_window(&img, 80, 110, 80, 110, &mut out).expect("ok"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
