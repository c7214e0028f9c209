//! The score map's tests: the spectral evaluation against naive loops, the best window against the
//! full map, any segment count, the peak at the true rotation.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_floorplan::GridSpec;

use super::*;
use crate::descriptor::{D, Descriptor, V};

fn random(v: usize, d: usize, rng: &mut ChaCha8Rng) -> Descriptor {
    Descriptor::new(v, d, (0..v * d).map(|_| rng.random_range(-1.0..1.0)).collect()).unwrap()
}

#[test]
fn spectral_score_map_equals_naive_loops() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 37, ny: 29 };
    let cells: Vec<u32> = (0..spec.len() as u32).filter(|c| c % 3 != 0).collect();
    let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
    let map = MapDescriptors::new(&spec, V, D, cells.clone(), data.clone()).unwrap();
    let img = random(V, D, &mut rng);
    let fast = map.score_map(&img).unwrap();
    // The naive loops over the stored descriptors: the algorithm is exact up to f32 sums.
    let slow = map.score_map_naive(&img).unwrap();
    let worst = fast.values.iter().zip(&slow.values).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert!(worst < 1e-5, "max difference {worst}");
    // Against the original single-precision descriptors: the bfloat16 storage moves
    // scores by well under 2e-3.
    let mut storage = 0.0f32;
    for (p, &c) in cells.iter().enumerate().step_by(7) {
        let m = Descriptor::new(V, D, data[p * V * D..(p + 1) * V * D].to_vec()).unwrap();
        for k in 0..V {
            let exact = similarity(&img, &m.rotate(k)).unwrap();
            storage = storage.max((fast.values[c as usize * V + k] - exact).abs());
        }
    }
    assert!(storage < 2e-3, "bfloat16 storage error {storage}");
    // A window equals the full map inside it and is zero outside.
    let mut win = ScoreMap::zeros(spec, V);
    map.score_window(&img, 5, 20, 3, 11, &mut win).unwrap();
    for j in 0..spec.ny {
        for i in 0..spec.nx {
            let c = spec.index(i, j);
            let inside = (5..20).contains(&i) && (3..11).contains(&j);
            for k in 0..V {
                let want = if inside { fast.values[c * V + k] } else { 0.0 };
                assert_eq!(win.values[c * V + k], want);
            }
        }
    }
}

/// The best cell as a row-major scan of the full map finds it (the first of equal maxima).
fn scan_best(map: &ScoreMap) -> (usize, f32) {
    let v = map.v;
    let mut best = (0, f32::NEG_INFINITY);
    for c in 0..map.spec.len() {
        let b = map.values[c * v..(c + 1) * v].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        if b > best.1 {
            best = (c, b);
        }
    }
    best
}

#[test]
fn best_window_finds_the_full_maps_best_cell_and_equals_it_around() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 41, ny: 33 };
    let cells: Vec<u32> = (0..spec.len() as u32).filter(|c| c % 5 != 2).collect();
    // Smooth descriptors (a few random fields over the plan) as real maps have, so the
    // bounds prune; then a copy of the best point elsewhere for a tie.
    let bases: Vec<Vec<f32>> =
        (0..4).map(|_| (0..V * D).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let mut data = Vec::with_capacity(cells.len() * V * D);
    for &c in &cells {
        let (x, y) = ((c as usize % spec.nx) as f32 / 10.0, (c as usize / spec.nx) as f32 / 10.0);
        let w = [x.sin(), y.cos(), (x + y).sin(), (x * y).cos()];
        for e in 0..V * D {
            data.push((0..4).map(|b| w[b] * bases[b][e]).sum::<f32>() + rng.random_range(-0.1..0.1));
        }
    }
    let mut incomplete = 0;
    for round in 0..12 {
        let img = if round < 6 {
            random(V, D, &mut rng)
        } else {
            // A view from near a map point: its descriptor rotated, plus noise.
            let p = rng.random_range(0..cells.len());
            let m = Descriptor::new(V, D, data[p * V * D..(p + 1) * V * D].to_vec()).unwrap();
            let r = m.rotate(rng.random_range(0..V));
            Descriptor::new(V, D, r.data.iter().map(|x| x + rng.random_range(-0.2..0.2)).collect()).unwrap()
        };
        let mut data = data.clone();
        if round % 3 == 2 {
            // Duplicate the full map's best point at a later and an earlier cell: a tie.
            let map = MapDescriptors::new(&spec, V, D, cells.clone(), data.clone()).unwrap();
            let (c, _) = scan_best(&map.score_map(&img).unwrap());
            let p = cells.binary_search(&(c as u32)).unwrap();
            let src = data[p * V * D..(p + 1) * V * D].to_vec();
            for q in [0, cells.len() - 1] {
                data[q * V * D..(q + 1) * V * D].copy_from_slice(&src);
            }
        }
        let map = MapDescriptors::new(&spec, V, D, cells.clone(), data).unwrap();
        let full = map.score_map(&img).unwrap();
        let (c, score) = scan_best(&full);
        let index = map.peak_index();
        let mut out = ScoreMap::zeros(spec, V);
        let b = map.best_window(&index, &img, 4, &mut out).unwrap().unwrap();
        assert_eq!((b.i, b.j), (c % spec.nx, c / spec.nx), "round {round}");
        assert_eq!(b.score, score);
        assert!(b.complete);
        // With a budget: never more exact scores than it allows beyond the floors' points; when
        // it says complete, the full map's cell; otherwise the best of the points it scored.
        for cap in [3, 30, 300, usize::MAX] {
            let mut o = ScoreMap::zeros(spec, V);
            let w = map.best_window_within(&index, &img, 0, &mut o, cap).unwrap().unwrap();
            let floors = FLOOR_TILES * BLOCK_CELLS * BLOCK_CELLS + FLOOR_POINTS * BOUND_LEVELS.len();
            assert!(w.exact_points <= cap.saturating_add(floors), "round {round} cap {cap}");
            assert!(w.score <= score);
            if w.complete {
                assert_eq!((w.i, w.j, w.score), (b.i, b.j, score), "round {round} cap {cap}");
            }
            incomplete += usize::from(!w.complete);
            if cap == usize::MAX {
                assert!(w.complete && (w.i, w.j) == (b.i, b.j));
            }
        }
        assert!(b.exact_points >= 1 && b.exact_points <= cells.len());
        if round >= 6 {
            assert!(b.exact_points < cells.len() / 2, "round {round}: {} of {}", b.exact_points, cells.len());
        }
        for j in 0..spec.ny {
            for i in 0..spec.nx {
                let k = spec.index(i, j);
                let inside = i.abs_diff(b.i) <= 4 && j.abs_diff(b.j) <= 4;
                let want = if inside { &full.values[k * V..(k + 1) * V] } else { &[0.0; V][..] };
                assert_eq!(
                    &out.values[k * V..(k + 1) * V],
                    want,
                    "round {round} cell ({i}, {j}) best ({}, {})",
                    b.i,
                    b.j
                );
            }
        }
    }
    // An index of another map is refused.
    let other = MapDescriptors::new(&spec, V, D, cells[..10].to_vec(), vec![0.5; 10 * V * D]).unwrap();
    let mut out = ScoreMap::zeros(spec, V);
    assert!(
        other
            .best_window(
                &MapDescriptors::new(&spec, V, D, cells[..3].to_vec(), vec![0.5; 3 * V * D])
                    .unwrap()
                    .peak_index(),
                &random(V, D, &mut rng),
                4,
                &mut out
            )
            .is_err()
    );
    assert!(incomplete > 0, "no budget was ever too small: the test does not reach the capped case");
}

#[test]
fn windows_scored_one_after_another_leave_only_the_last() {
    // A tracking localizer scores one window after another into the same map; each clears only
    // what the one before wrote, and the result must be as from a fresh map.
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 23, ny: 19 };
    let cells: Vec<u32> = (0..spec.len() as u32).filter(|c| c % 7 != 3).collect();
    let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
    let map = MapDescriptors::new(&spec, V, D, cells, data).unwrap();
    let img = random(V, D, &mut rng);
    let full = map.score_map(&img).unwrap();
    let index = map.peak_index();
    let mut out = full.clone();
    // (i0, i1, j0, j1); the first starts from a full map, one reaches past the grid, one is empty.
    for w in [(2, 9, 3, 8), (15, 40, 10, 30), (0, 23, 0, 1), (7, 7, 4, 12), (5, 12, 6, 18)] {
        map.score_window(&img, w.0, w.1, w.2, w.3, &mut out).unwrap();
        let mut fresh = ScoreMap::zeros(spec, V);
        map.score_window(&img, w.0, w.1, w.2, w.3, &mut fresh).unwrap();
        assert_eq!(out, fresh, "window {w:?}");
        assert!(out.values.iter().any(|&x| x != 0.0) || w.0 == w.1, "window {w:?}");
    }
    // The best window after them, and a window after it.
    let b = map.best_window(&index, &img, 2, &mut out).unwrap().unwrap();
    let mut fresh = ScoreMap::zeros(spec, V);
    map.best_window(&index, &img, 2, &mut fresh).unwrap();
    assert_eq!(out, fresh);
    assert_eq!((b.i + b.j * spec.nx, b.score), scan_best(&full));
    map.score_window(&img, 1, 4, 1, 4, &mut out).unwrap();
    let mut fresh = ScoreMap::zeros(spec, V);
    map.score_window(&img, 1, 4, 1, 4, &mut fresh).unwrap();
    assert_eq!(out, fresh);
}

#[test]
fn spectral_scores_hold_for_any_segment_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 6, ny: 5 };
    for v in [1, 2, 3, 5, 8, 12] {
        let d = 12;
        let cells: Vec<u32> = (0..30).filter(|c| c % 4 != 1).collect();
        let data: Vec<f32> = (0..cells.len() * v * d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let map = MapDescriptors::new(&spec, v, d, cells, data).unwrap();
        assert_eq!(spectrum_rows(v).len(), v);
        let img = random(v, d, &mut rng);
        let fast = map.score_map(&img).unwrap();
        let slow = map.score_map_naive(&img).unwrap();
        let worst = fast.values.iter().zip(&slow.values).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        // The naive cosine renormalizes the stored (bfloat16-rounded) segments, which with
        // few and short segments shows as a few 1e-4; a wrong frequency would cost 0.1.
        assert!(worst < 1e-3, "V = {v}: max difference {worst}");
        // The best cell by bounds is the full map's for any V too (the first level's bound
        // takes the rows of ω ≤ 1 wherever `spectrum_rows` puts them).
        let (c, score) = scan_best(&fast);
        let mut out = ScoreMap::zeros(spec, v);
        let b = map.best_window(&map.peak_index(), &img, 1, &mut out).unwrap().unwrap();
        assert_eq!((b.i + b.j * spec.nx, b.score), (c, score), "V = {v}");
    }
}

#[test]
fn score_map_peaks_at_the_true_rotation_and_reductions() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 10, ny: 10 };
    let cells: Vec<u32> = (0..100).collect();
    let data: Vec<f32> = (0..100 * V * 16).map(|_| rng.random_range(-1.0..1.0)).collect();
    let map = MapDescriptors::new(&spec, V, 16, cells, data).unwrap();
    // The image seen at cell 42 with yaw index 5 is R(F_m(42), 5).
    let img = map.point(42).rotate(5);
    let s = map.score_map(&img).unwrap();
    let best = (0..s.values.len()).max_by(|&a, &b| s.values[a].total_cmp(&s.values[b])).unwrap();
    assert_eq!((best / V, best % V), (42, 5));
    let g = s.grid_scores();
    // 1 up to the bfloat16 storage.
    assert!((g[42] - 1.0).abs() < 2e-3, "{}", g[42]);
    let h = s.heading_scores(2.0, 4.0, 1.5);
    assert_eq!((0..V).max_by(|&a, &b| h[a].total_cmp(&h[b])).unwrap(), 5);
    // Bad input: wrong shape, NaN.
    assert!(map.score_map(&Descriptor::new(V, 8, vec![0.0; V * 8]).unwrap()).is_err());
    assert!(Descriptor::new(V, 16, vec![f32::NAN; V * 16]).is_err());
}

#[test]
fn best_scores_of_single_points_equal_the_score_maps_best_heading() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 13, ny: 11 };
    let cells: Vec<u32> = (0..spec.len() as u32).filter(|c| c % 4 != 1).collect();
    let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
    let map = MapDescriptors::new(&spec, V, D, cells.clone(), data).unwrap();
    let img = random(V, D, &mut rng);
    let full = map.score_map(&img).unwrap();
    let points: Vec<usize> = (0..map.len()).rev().step_by(3).collect();
    let best = map.best_scores(&img, &points).unwrap();
    for (&p, &b) in points.iter().zip(&best) {
        let c = cells[p] as usize;
        let want = full.values[c * V..(c + 1) * V].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(b, want, "point {p}");
        assert_eq!(map.point_of_cell(cells[p]), Some(p));
    }
    assert_eq!(map.point_of_cell(1), None, "not a sample cell");
    assert!(map.best_scores(&img, &[map.len()]).is_err(), "no such point");
}
