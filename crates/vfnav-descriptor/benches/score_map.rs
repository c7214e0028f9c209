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
    FloorPlan {
        name: "grid-20m".into(),
        walls,
        doors: vec![],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    }
}

fn bench(c: &mut Criterion) {
    let b = Building::new(plan_20m(), BuildingParams::default()).expect("plan");
    let cells = sample_cells(&b);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
    let n = cells.len();
    let map = MapDescriptors::new(b.spec(), V, D, cells, data).expect("map");
    let img = Descriptor::new(V, D, (0..V * D).map(|_| rng.random_range(-1.0..1.0)).collect()).expect("img");
    eprintln!(
        "{n} sample points, {:.0} MB of map spectra (bfloat16; {:.0} MB as f32 descriptors)",
        (map.spectrum.len() * 2) as f64 / 1e6,
        (n * V * D * 4) as f64 / 1e6
    );
    c.bench_function("score_map_full_20x20m", |bench| bench.iter(|| map.score_map(&img).expect("ok")));
    // Baseline: the direct method, one product G = M_p · F_Iᵀ per block of 512 points, then the
    // diagonal sums `S[p, s] = Σ_k G[(k + s) mod V, k]` (V² dot products per point).
    let time: Vec<f32> = (0..n).flat_map(|p| map.point(p).data).collect();
    let f = img.normalized();
    c.bench_function("score_map_full_20x20m_direct_gemm", |bench| {
        bench.iter(|| direct_gemm(&time, &f, n, &map.cells, map.spec().len()))
    });
    let mut out = ScoreMap::zeros(map.spec(), V);
    c.bench_function("score_map_window_3x3m", |bench| {
        bench.iter(|| map.score_window(&img, 80, 110, 80, 110, &mut out).expect("ok"))
    });
}

fn direct_gemm(time: &[f32], img: &Descriptor, n: usize, cells: &[u32], len: usize) -> Vec<f32> {
    use faer::{Accum, MatMut, MatRef, Par};
    let rhs = MatRef::from_row_major_slice(&img.data, V, D).transpose();
    let mut out = vec![0.0f32; len * V];
    let mut scratch = vec![0.0f32; 512 * V * V];
    let mut p = 0;
    while p < n {
        let q = (p + 512).min(n);
        let rows = (q - p) * V;
        let lhs = MatRef::from_row_major_slice(&time[p * V * D..q * V * D], rows, D);
        let dst = MatMut::from_row_major_slice_mut(&mut scratch[..rows * V], rows, V);
        faer::linalg::matmul::matmul(dst, Accum::Replace, lhs, rhs, 1.0f32, Par::Seq);
        for (b, point) in (p..q).enumerate() {
            let g = &scratch[b * V * V..(b + 1) * V * V];
            let cell = cells[point] as usize;
            for s in 0..V {
                let acc: f32 = (0..V).map(|k| g[((k + s) % V) * V + k]).sum();
                out[cell * V + s] = acc / (2.0 * V as f32) + 0.5;
            }
        }
        p = q;
    }
    out
}

criterion_group!(benches, bench);
criterion_main!(benches);
