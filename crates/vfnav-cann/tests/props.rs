//! The properties the networks must hold (issue: vfnav-cann), as property tests and seeded runs.
#![allow(clippy::unwrap_used)]

use std::f64::consts::{PI, TAU};

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vfnav_cann::{
    CannError, Grid, GridCellParams, GridCells, HeadDirection, HeadDirectionParams, Localizer,
    LocalizerParams, Mode, Odometry, Pose, Scores,
};

const V: usize = 16;

fn grid(nx: usize, ny: usize) -> Grid {
    Grid { x0: -1.0, y0: 2.0, res_m: 0.1, nx, ny }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

/// A score map with Gaussian peaks (σ 0.3 m) at `peaks` (x, y, yaw, height) over a 0.4 baseline,
/// plus uniform noise up to `noise`.
fn synthetic_scores(g: &Grid, peaks: &[(f64, f64, f64, f32)], noise: f32, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let mut v = vec![0.0f32; g.len() * V];
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (x, y) = g.to_point(i as f64, j as f64);
            for k in 0..V {
                let mut s = 0.4f32;
                for &(px, py, pyaw, h) in peaks {
                    let d2 = (x - px).powi(2) + (y - py).powi(2);
                    let a = angle_diff(TAU * k as f64 / V as f64, pyaw);
                    let head = 0.5 + 0.5 * a.cos();
                    s = s.max(0.4 + h * ((-d2 / 0.18).exp() * head) as f32);
                }
                v[(j * g.nx + i) * V + k] = s + if noise > 0.0 { rng.random::<f32>() * noise } else { 0.0 };
            }
        }
    }
    v
}

fn sum(a: &[f32]) -> f64 {
    a.iter().map(|&v| f64::from(v)).sum()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn activity_stays_a_distribution(
        steps in proptest::collection::vec((0.0f64..0.6, -0.5f64..0.5, -0.3f64..0.3, any::<bool>()), 1..12),
        seed in any::<u64>(),
        global in any::<bool>(),
    ) {
        let g = grid(40, 30);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut loc = Localizer::new(g, LocalizerParams::default(), None).unwrap();
        if global { loc.init_global() } else { loc.init_known(Pose { x: 1.0, y: 3.5, yaw: 0.3 }).unwrap() }
        for (d, th, al, vis) in steps {
            let s = synthetic_scores(&g, &[(rng.random_range(-1.0..3.0), rng.random_range(2.0..5.0), 1.0, 0.5)], 0.2, &mut rng);
            let sc = vis.then_some(Scores { nx: 40, ny: 30, v: V, values: &s });
            loc.step(Odometry { d_m: d, theta_rad: th, alpha_rad: al }, sc).unwrap();
            let a = loc.grid_cells().activity();
            prop_assert!(a.iter().all(|&v| v >= 0.0 && v.is_finite()));
            prop_assert!((sum(a) - 1.0).abs() < 1e-4, "grid sum {}", sum(a));
            let h = loc.head_direction().activity();
            prop_assert!(h.iter().all(|&v| v >= 0.0));
            prop_assert!((sum(h) - 1.0).abs() < 1e-4, "ring sum {}", sum(h));
        }
    }

    #[test]
    fn path_integration_moves_the_decoded_centre(
        i in 30.0f64..50.0, j in 30.0f64..50.0, dx in -25.0f64..25.0, dy in -25.0f64..25.0,
    ) {
        let mut g = GridCells::new(grid(80, 80), GridCellParams::default(), None).unwrap();
        g.set_bump(i, j);
        g.dynamics();
        let (a0, b0, _) = g.decode(3);
        g.path_integrate(dx, dy);
        g.dynamics();
        let (a1, b1, _) = g.decode(3);
        prop_assert!((a1 - a0 - dx).abs() < 0.5 && (b1 - b0 - dy).abs() < 0.5,
            "moved ({}, {}) for ({dx}, {dy})", a1 - a0, b1 - b0);
    }

    #[test]
    fn head_direction_moves_by_the_turn_with_wrap(yaw in 0.0f64..TAU, theta in -20.0f64..20.0) {
        let mut h = HeadDirection::new(HeadDirectionParams::default()).unwrap();
        h.set_bump(yaw);
        h.dynamics();
        let (y0, _) = h.decode(4);
        h.shift(theta);
        h.dynamics();
        let (y1, _) = h.decode(4);
        let cell = TAU / 72.0;
        prop_assert!(angle_diff(y1, y0 + theta).abs() < 0.5 * cell, "{y0} + {theta} -> {y1}");
    }

    #[test]
    fn path_integration_conserves_mass_away_from_borders(
        i in 20.0f64..40.0, j in 20.0f64..40.0, dx in -10.0f64..10.0, dy in -10.0f64..10.0,
    ) {
        let mut g = GridCells::new(grid(60, 60), GridCellParams::default(), None).unwrap();
        g.set_bump(i, j);
        let before = sum(g.activity());
        g.path_integrate(dx, dy);
        prop_assert!((sum(g.activity()) - before).abs() < 1e-5);
    }

    #[test]
    fn the_ring_is_periodic(yaw in 0.0f64..TAU, turns in -3i32..=3) {
        let mut h = HeadDirection::new(HeadDirectionParams::default()).unwrap();
        h.set_bump(yaw);
        let before = h.activity().to_vec();
        h.shift(TAU * f64::from(turns));
        for (a, b) in before.iter().zip(h.activity()) {
            prop_assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn windowed_steps_equal_the_full_computation(
        steps in proptest::collection::vec((0.0f64..0.5, -0.4f64..0.4, any::<bool>()), 1..10),
        seed in any::<u64>(),
    ) {
        let g = grid(50, 40);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut a = Localizer::new(g, LocalizerParams::default(), None).unwrap();
        a.init_known(Pose { x: 1.5, y: 4.0, yaw: 0.0 }).unwrap();
        let mut b = a.clone();
        b.grid_cells_mut().set_windowed(false);
        for (d, th, vis) in steps {
            let s = synthetic_scores(&g, &[(rng.random_range(0.0..3.0), rng.random_range(3.0..5.0), 0.0, 0.5)], 0.1, &mut rng);
            let sc = vis.then_some(Scores { nx: 50, ny: 40, v: V, values: &s });
            let odo = Odometry { d_m: d, theta_rad: th, alpha_rad: 0.0 };
            let ea = a.step(odo, sc).unwrap();
            let eb = b.step(odo, sc).unwrap();
            prop_assert_eq!(ea, eb);
            prop_assert!(a.grid_cells().activity() == b.grid_cells().activity());
            prop_assert!(a.grid_cells().active_region().area() <= b.grid_cells().active_region().area());
        }
    }
}

/// A trajectory through a 10 × 8 m grid, its odometry with Eq. 7 noise, and a score map per step.
struct Run {
    truth: Vec<Pose>,
    odo: Vec<Odometry>,
}

fn trajectory(steps: usize, seed: u64) -> Run {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (nd, nt, na) = (
        Normal::new(0.0, 0.02).unwrap(),
        Normal::new(0.0, 2f64.to_radians()).unwrap(),
        Normal::new(0.0, 2f64.to_radians()).unwrap(),
    );
    let mut p = Pose { x: 2.0, y: 4.0, yaw: 0.0 };
    let mut truth = vec![p];
    let mut odo = Vec::new();
    for t in 0..steps {
        // Forward 0.25 m, with a turn every few steps that keeps the robot on a loop.
        let (d, th) = if t % 4 == 3 { (0.0, 10f64.to_radians()) } else { (0.25, 0.0) };
        let (d, th) = if !(1.5..7.5).contains(&(p.x + d * p.yaw.cos()))
            || !(1.5..5.5).contains(&(p.y + d * p.yaw.sin()))
        {
            (0.0, 30f64.to_radians())
        } else {
            (d, th)
        };
        p = Pose { x: p.x + d * p.yaw.cos(), y: p.y + d * p.yaw.sin(), yaw: (p.yaw + th).rem_euclid(TAU) };
        truth.push(p);
        let moving = d > 0.0;
        odo.push(Odometry {
            d_m: if moving { d + nd.sample(&mut rng) } else { 0.0 },
            theta_rad: th + nt.sample(&mut rng),
            alpha_rad: if moving { na.sample(&mut rng) } else { 0.0 },
        });
    }
    Run { truth, odo }
}

#[test]
fn tracking_follows_the_trajectory_and_beats_odometry() {
    let g = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 100, ny: 80 };
    let run = trajectory(150, 7);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut cann = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    let mut odo =
        Localizer::new(g, LocalizerParams { mode: Mode::Odometry, ..LocalizerParams::default() }, None)
            .unwrap();
    cann.init_known(run.truth[0]).unwrap();
    odo.init_known(run.truth[0]).unwrap();
    let (mut err_c, mut err_o, mut worst, mut yaw_err, mut yaw_odo) = (0.0, 0.0, 0.0f64, 0.0, 0.0);
    for (t, o) in run.odo.iter().enumerate() {
        let p = run.truth[t + 1];
        let s = synthetic_scores(&g, &[(p.x, p.y, p.yaw, 0.5)], 0.15, &mut rng);
        let e = cann.step(*o, Some(Scores { nx: 100, ny: 80, v: V, values: &s })).unwrap();
        let d = odo.step(*o, None).unwrap();
        let ec = (e.x - p.x).hypot(e.y - p.y);
        err_c += ec;
        worst = worst.max(ec);
        err_o += (d.x - p.x).hypot(d.y - p.y);
        yaw_err += angle_diff(e.yaw, p.yaw).abs();
        yaw_odo += angle_diff(d.yaw, p.yaw).abs();
    }
    let n = run.odo.len() as f64;
    let (mc, mo, my, myo) = (err_c / n, err_o / n, yaw_err / n, yaw_odo / n);
    // Tolerance: mean position error under 0.1 m and never over 0.3 m; mean heading error under
    // 7° and under odometry's.
    assert!(mc < 0.1 && worst < 0.3, "cann mean {mc:.3} m, worst {worst:.3} m");
    assert!(
        my < 7f64.to_radians() && my < myo,
        "cann heading {:.2}°, odometry {:.2}°",
        my.to_degrees(),
        myo.to_degrees()
    );
    assert!(mc < mo, "cann {mc:.3} m vs odometry {mo:.3} m");
}

#[test]
fn inhibition_keeps_the_estimate_off_an_equal_distant_peak() {
    let g = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 100, ny: 80 };
    let run = trajectory(120, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut cann = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    let mut matching =
        Localizer::new(g, LocalizerParams { mode: Mode::Matching, ..LocalizerParams::default() }, None)
            .unwrap();
    cann.init_known(run.truth[0]).unwrap();
    matching.init_known(run.truth[0]).unwrap();
    let mut matching_wrong = 0;
    for (t, o) in run.odo.iter().enumerate() {
        let p = run.truth[t + 1];
        // A twin of the true view 5.8 m away (a similar structure), equally strong.
        let twin = (p.x + 4.1, p.y + 4.1);
        let twin = if twin.0 < 9.5 && twin.1 < 7.5 { twin } else { (p.x - 4.1, p.y - 4.1) };
        let s = synthetic_scores(&g, &[(p.x, p.y, p.yaw, 0.5), (twin.0, twin.1, p.yaw, 0.5)], 0.15, &mut rng);
        let sc = Scores { nx: 100, ny: 80, v: V, values: &s };
        let e = cann.step(*o, Some(sc)).unwrap();
        assert!(
            (e.x - p.x).hypot(e.y - p.y) < 0.3,
            "step {t}: estimate ({:.2}, {:.2}) truth ({:.2}, {:.2})",
            e.x,
            e.y,
            p.x,
            p.y
        );
        let m = matching.step(*o, Some(sc)).unwrap();
        matching_wrong += usize::from((m.x - p.x).hypot(m.y - p.y) > 1.0);
    }
    // Matching alone is fooled by the twin often: the test is not trivially passed.
    assert!(matching_wrong > 10, "matching chose the twin {matching_wrong} times");
}

#[test]
fn same_inputs_same_bits() {
    let g = grid(60, 50);
    let go = || {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut loc = Localizer::new(g, LocalizerParams::default(), None).unwrap();
        loc.init_global();
        let mut out = Vec::new();
        for t in 0..15 {
            let s = synthetic_scores(&g, &[(2.0 + 0.1 * t as f64, 4.0, 0.5, 0.5)], 0.2, &mut rng);
            let e = loc
                .step(
                    Odometry { d_m: 0.1, theta_rad: 0.0, alpha_rad: 0.0 },
                    Some(Scores { nx: 60, ny: 50, v: V, values: &s }),
                )
                .unwrap();
            out.push((e.x.to_bits(), e.y.to_bits(), e.yaw.to_bits()));
        }
        (out, loc.grid_cells().activity().iter().map(|v| v.to_bits()).collect::<Vec<_>>())
    };
    assert_eq!(go(), go());
}

#[test]
fn bad_input_is_an_error_and_changes_nothing() {
    let g = grid(30, 20);
    let mut loc = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    let odo = Odometry { d_m: 0.2, theta_rad: 0.1, alpha_rad: 0.0 };
    assert!(loc.step(odo, None).is_err(), "stepping before init");
    loc.init_known(Pose { x: 0.5, y: 3.0, yaw: 0.0 }).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let good = synthetic_scores(&g, &[(0.5, 3.0, 0.0, 0.5)], 0.0, &mut rng);
    loc.step(odo, Some(Scores { nx: 30, ny: 20, v: V, values: &good })).unwrap();
    let before =
        (loc.grid_cells().activity().to_vec(), loc.head_direction().activity().to_vec(), loc.estimate());
    let unchanged = |l: &Localizer| {
        (l.grid_cells().activity().to_vec(), l.head_direction().activity().to_vec(), l.estimate()) == before
    };
    let short = &good[..good.len() - V];
    let e = loc.step(odo, Some(Scores { nx: 30, ny: 20, v: V, values: short })).unwrap_err();
    assert!(matches!(e, CannError::Shape { .. }), "{e}");
    assert!(unchanged(&loc));
    let e = loc.step(odo, Some(Scores { nx: 20, ny: 30, v: V, values: &good })).unwrap_err();
    assert!(matches!(e, CannError::Shape { .. }), "{e}");
    assert!(unchanged(&loc));
    for bad in [f64::NAN, f64::INFINITY] {
        let e = loc.step(Odometry { d_m: bad, ..odo }, None).unwrap_err();
        assert!(matches!(e, CannError::NonFinite { .. }), "{e}");
        let e = loc.step(Odometry { theta_rad: bad, ..odo }, None).unwrap_err();
        assert!(matches!(e, CannError::NonFinite { .. }));
        assert!(unchanged(&loc));
    }
    // NaN next to the estimate (where the step reads).
    let mut nan = good.clone();
    let c = 30 * 10 + 9;
    nan[c * V + 3] = f32::NAN;
    let e = loc.step(odo, Some(Scores { nx: 30, ny: 20, v: V, values: &nan })).unwrap_err();
    assert!(e.to_string().contains("cell (9, 10)"), "{e}");
    assert!(unchanged(&loc));
    let mut m =
        Localizer::new(g, LocalizerParams { mode: Mode::Matching, ..LocalizerParams::default() }, None)
            .unwrap();
    m.init_global();
    assert!(matches!(m.step(odo, None).unwrap_err(), CannError::MissingScores { .. }));
}

#[test]
fn global_initialization_finds_a_unique_peak() {
    let g = grid(80, 60);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut loc = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    loc.init_global();
    let truth = Pose { x: 4.0, y: 6.0, yaw: 2.0 };
    let mut e = loc.estimate();
    for _ in 0..10 {
        let s = synthetic_scores(&g, &[(truth.x, truth.y, truth.yaw, 0.5)], 0.15, &mut rng);
        e = loc.step(Odometry::default(), Some(Scores { nx: 80, ny: 60, v: V, values: &s })).unwrap();
    }
    assert!((e.x - truth.x).hypot(e.y - truth.y) < 0.2, "{e:?}");
    assert!(angle_diff(e.yaw, truth.yaw).abs() < 0.15, "{e:?}");
}

#[test]
fn the_heat_map_is_written() {
    let g = grid(30, 20);
    let mut loc = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    loc.init_known(Pose { x: 0.5, y: 3.0, yaw: 0.0 }).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("heat.png");
    let e = loc.estimate();
    vfnav_cann::activity_image(&g, loc.grid_cells().activity(), None, 4, &[(e.x, e.y)]).save(&path).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (120, 80));
    // The brightest pixel is near the estimate: cell (14.5, 9.5) of 30 × 20, north up.
    let (mut best, mut at) = (0u32, (0, 0));
    for (x, y, p) in img.enumerate_pixels() {
        let v = u32::from(p[0]) + u32::from(p[1]);
        if v > best && p.0 != [255, 255, 255] {
            best = v;
            at = (x, y);
        }
    }
    assert!(
        (at.0 as f64 - 15.0 * 4.0).abs() <= 8.0 && (at.1 as f64 - (20.0 - 10.0) * 4.0).abs() <= 8.0,
        "{at:?}"
    );
}

#[test]
fn scores_only_in_the_needed_window_give_the_same_steps() {
    let g = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 100, ny: 80 };
    let run = trajectory(80, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut full = Localizer::new(g, LocalizerParams::default(), None).unwrap();
    full.init_known(run.truth[0]).unwrap();
    let mut windowed = full.clone();
    let mut smallest = usize::MAX;
    for (t, o) in run.odo.iter().enumerate() {
        let p = run.truth[t + 1];
        let twin = (p.x + 4.1, p.y + 4.1);
        let twin = if twin.0 < 9.5 && twin.1 < 7.5 { twin } else { (p.x - 4.1, p.y - 4.1) };
        let s = synthetic_scores(&g, &[(p.x, p.y, p.yaw, 0.5), (twin.0, twin.1, p.yaw, 0.5)], 0.15, &mut rng);
        let w = windowed.needed_window(o.d_m).unwrap();
        smallest = smallest.min(w.area());
        let mut cut = vec![0.0f32; s.len()];
        for j in w.j0..w.j1 {
            for i in w.i0..w.i1 {
                let c = j * g.nx + i;
                cut[c * V..(c + 1) * V].copy_from_slice(&s[c * V..(c + 1) * V]);
            }
        }
        let a = full.step(*o, Some(Scores { nx: 100, ny: 80, v: V, values: &s })).unwrap();
        let b = windowed.step(*o, Some(Scores { nx: 100, ny: 80, v: V, values: &cut })).unwrap();
        assert_eq!(a, b, "step {t}");
        assert!(full.grid_cells().activity() == windowed.grid_cells().activity());
    }
    // The window is a small part of the grid.
    assert!(smallest < g.len() / 4, "{smallest} of {} cells", g.len());
}
