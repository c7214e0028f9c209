//! Panorama rendering throughput (target ≥ 5,000 panoramas/s per core at 256 × 64).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vfnav_sim::{HouseParams, Image, Pose, World, generate_house};

fn bench(c: &mut Criterion) {
    let plan = generate_house(&HouseParams::default(), 1_000_000).expect("house");
    let world = World::furnished(&plan, 0).expect("world");
    let poses: Vec<Pose> = world
        .building()
        .rooms()
        .iter()
        .map(|r| Pose { x: r.anchor[0], y: r.anchor[1], yaw: 0.4 })
        .filter(|p| world.nav().is_free([p.x, p.y]))
        .collect();
    let mut g = c.benchmark_group("render");
    g.throughput(Throughput::Elements(1));
    let mut img = Image::new(256, 64);
    let mut k = 0;
    g.bench_function("panorama_256x64", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            world.renderer().panorama(poses[k], 256, 64, &mut img);
        })
    });
    let mut fwd = Image::new(64, 64);
    g.bench_function("forward_64x64", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            world.renderer().forward(poses[k], 64, 64, &mut fwd);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
