//! Localizer step time on 100², 200² and 400² cell grids (10, 20, 40 m at 0.1 m): tracking with
//! the active-region window, and the same step over the whole grid.
//!
//! `cargo bench -p vfnav-cann --bench localize`

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vfnav_cann::{Grid, Localizer, LocalizerParams, Odometry, Pose, Scores};

const V: usize = 16;

/// A score map peaked (Gaussian, 0.5 m) at (cx, cy) over a 0.4 baseline, rotation 0 best.
fn scores(grid: &Grid, cx: f64, cy: f64) -> Vec<f32> {
    let mut v = vec![0.0f32; grid.len() * V];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let (x, y) = grid.to_point(i as f64, j as f64);
            let g = (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * 0.25)).exp() as f32;
            for k in 0..V {
                let h = 0.5 + 0.5 * (std::f32::consts::TAU * k as f32 / V as f32).cos();
                v[(j * grid.nx + i) * V + k] = 0.4 + 0.5 * g * h;
            }
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("localize_step");
    for n in [100usize, 200, 400] {
        let grid = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: n, ny: n };
        let (cx, cy) = (n as f64 * 0.05, n as f64 * 0.05);
        let s = scores(&grid, cx, cy);
        for windowed in [true, false] {
            let mut loc = Localizer::new(grid, LocalizerParams::default(), None).expect("localizer");
            loc.init_known(Pose { x: cx, y: cy, yaw: 0.0 }).expect("init");
            loc.grid_cells_mut().set_windowed(windowed);
            let mut flip = false;
            let name = format!("{}_{n}x{n}", if windowed { "tracking" } else { "full" });
            group.bench_function(name, |b| {
                b.iter(|| {
                    flip = !flip;
                    let odo = Odometry {
                        d_m: 0.05,
                        theta_rad: 0.0,
                        alpha_rad: if flip { 0.0 } else { std::f64::consts::PI },
                    };
                    let sc = Scores { nx: n, ny: n, v: V, values: &s };
                    black_box(loc.step(odo, Some(sc)).expect("step"))
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
