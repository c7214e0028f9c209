//! The layout geometry without a network: exact boundaries localize, an unknown ceiling is
//! estimated from the two boundaries or found by matching, the match scores every heading as
//! one at a time would, a pose between the cells is refined, the rays' cache survives a round trip and rejects a corrupt file.
#![allow(clippy::unwrap_used)]

use vfnav_floorplan::{Building, BuildingParams, Door, FloorPlan, Wall};
use vfnav_layout::{
    BinLikelihood, Boundaries, COLUMNS, Camera, ColumnOrder, MatchParams, PlanRays, PoseHypothesis, RAYS,
    ceiling_candidates, locate_either, locate_layout, match_layout, match_likelihood, match_unknown_ceiling,
    refine_pose, true_boundaries,
};

/// Two rooms (5 × 4 and 3 × 4 m) joined by a door, so that distances through the doorway
/// matter.
fn plan() -> FloorPlan {
    let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
    FloorPlan {
        name: "two".into(),
        walls: vec![
            w([0.0, 0.0], [8.0, 0.0]),
            w([8.0, 0.0], [8.0, 4.0]),
            w([8.0, 4.0], [0.0, 4.0]),
            w([0.0, 4.0], [0.0, 0.0]),
            w([5.0, 0.0], [5.0, 4.0]),
        ],
        doors: vec![Door { a: [5.0, 1.5], b: [5.0, 2.4], open: true }],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    }
}

#[test]
fn exact_boundaries_find_the_pose_with_a_known_or_an_estimated_ceiling() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    for (p, yaw_deg) in [([1.3, 2.9], 200.0), ([6.5, 1.1], 45.0), ([4.2, 2.0], 300.0)] {
        let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
        let seen = true_boundaries(&building, p, f64::to_radians(yaw_deg), &cam, 2.7);
        let (scores, best) = match_layout(&rays, &seen.distances(&cam), 3, &MatchParams::default());
        assert_eq!(scores.len(), rays.points.len());
        let b = best[0];
        assert!((b.x_m - p[0]).hypot(b.y_m - p[1]) < 0.15, "{p:?}: {b:?}");
        let dyaw = ((b.yaw_deg - yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(dyaw < 4.0, "{yaw_deg} vs {}", b.yaw_deg);
        assert!(best.windows(2).all(|w| w[0].score >= w[1].score));
        // Not told the ceiling, the distances estimate it from the two boundaries.
        let unknown = Camera { ceiling_m: None, ..cam };
        let d = seen.distances(&unknown);
        assert!((d.ceiling_height_m - 2.7).abs() < 0.05, "{}", d.ceiling_height_m);
        let (_, best) = match_layout(&rays, &d, 1, &MatchParams::default());
        assert!((best[0].x_m - p[0]).hypot(best[0].y_m - p[1]) < 0.15);
    }
}

#[test]
fn a_ceiling_of_weight_zero_is_not_heard_and_one_of_weight_one_is() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let p = [1.3, 2.9];
    let mut seen = true_boundaries(&building, p, 200f64.to_radians(), &cam, 2.7);
    // The ceiling's boundary as seen from elsewhere in the other room: a wrong ceiling.
    seen.ceiling_rad = true_boundaries(&building, [6.5, 1.1], 20f64.to_radians(), &cam, 2.7).ceiling_rad;
    let d = seen.distances(&cam);
    let err = |w: f32| {
        let (_, best) = match_layout(&rays, &d, 1, &MatchParams { ceiling_weight: w, ..Default::default() });
        (best[0].x_m - p[0]).hypot(best[0].y_m - p[1])
    };
    assert!(err(0.0) < 0.15, "{}", err(0.0));
    // With the wrong ceiling weighed as much as the right floor, the fit is elsewhere.
    assert!(err(1.0) > 0.3, "{}", err(1.0));
}

#[test]
fn the_match_scores_every_heading_as_scoring_one_heading_at_a_time_does() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let mut seen = true_boundaries(&building, [6.5, 1.1], 1.0, &cam, 2.7);
    // Not an exact view: some columns off, so that the cap and the sums both matter.
    for c in (0..COLUMNS).step_by(5) {
        seen.floor_rad[c] *= 0.7;
        seen.ceiling_rad[c] *= 1.4;
    }
    let d = seen.distances(&cam);
    let params = MatchParams::default();
    let (scores, _) = match_layout(&rays, &d, 1, &params);
    // One heading at a time: the floor's columns, then the ceiling's, in column order.
    let (lf, lc): (Vec<f32>, Vec<f32>) = (
        d.floor_m.iter().map(|x| x.max(0.05).ln() as f32).collect(),
        d.ceiling_m.iter().map(|x| x.max(0.05).ln() as f32).collect(),
    );
    let (step, wc) = (RAYS / COLUMNS, params.ceiling_weight);
    for (k, got) in scores.iter().enumerate() {
        let ray = |v: &[f32], s: usize, c: usize| v[k * RAYS + (s + step * c) % RAYS];
        let mut best = f32::INFINITY;
        for s in 0..RAYS {
            let mut cost = 0.0f32;
            for c in 0..COLUMNS {
                cost += (lf[c] - ray(&rays.floor, s, c)).abs().min(0.6);
            }
            for c in 0..COLUMNS {
                cost += wc * (lc[c] - ray(&rays.ceiling, s, c)).abs().min(0.6);
            }
            best = best.min(cost);
        }
        let want = (-(best as f64 / (COLUMNS as f64 * (1.0 + wc as f64))) / 0.25).exp();
        assert_eq!(*got, want, "place {k}");
    }
}

#[test]
fn the_ceiling_search_keeps_the_height_that_matching_every_height_would() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let coarse = rays.every(4);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let mut kept = Vec::new();
    for params in [MatchParams::default(), MatchParams { ceiling_weight: 1.0, ..Default::default() }] {
        for (n, (p, yaw, ceiling)) in [
            ([1.3, 2.9], 200.0, 2.7),
            ([6.5, 1.1], 45.0, 2.35),
            ([4.2, 2.0], 300.0, 3.1),
            ([2.0, 0.8], 10.0, 2.9),
        ]
        .into_iter()
        .enumerate()
        {
            let mut seen = true_boundaries(&building, p, f64::to_radians(yaw), &cam, ceiling);
            // Boundaries off in a different pattern per view, so that heights fit differently.
            for c in 0..COLUMNS {
                let k = (c * 7 + n * 3) % 11;
                seen.floor_rad[c] *= 1.0 + 0.09 * (k as f32 - 5.0);
                seen.ceiling_rad[c] *= 1.0 + 0.08 * ((k * 5 % 11) as f32 - 5.0);
            }
            // Every height matched over the coarse places, the best kept (the first of equal ones).
            let mut want: Option<(f64, f64)> = None;
            for c in ceiling_candidates(&params, cam.height_m) {
                let at = Camera { ceiling_m: Some(c), ..cam };
                let (_, best) = match_layout(&coarse, &seen.distances(&at), 1, &params);
                if want.is_none_or(|(_, s)| best[0].score > s) {
                    want = Some((c, best[0].score));
                }
            }
            let (_, _, d) = match_unknown_ceiling(&rays, &seen, cam.height_m, 1, &params);
            assert_eq!(d.ceiling_height_m, want.unwrap().0, "view {n}");
            kept.push(d.ceiling_height_m);
        }
    }
    // The views do not all keep one height: the search decides something.
    assert!(kept.iter().any(|&c| c != kept[0]), "{kept:?}");
}

#[test]
fn the_ceiling_search_finds_the_ceiling_the_boundaries_ratio_reads_too_high() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let mut seen = true_boundaries(&building, [1.3, 2.9], 200f64.to_radians(), &cam, 2.7);
    // The floor boundary put on a higher edge of the wall (a skirting, a sill: far too far) in
    // three columns of five, as on photographs (docs/LAYOUT.md); the ceiling boundary exact.
    for (c, e) in seen.floor_rad.iter_mut().enumerate() {
        if c % 5 < 3 {
            *e *= 0.4;
        }
    }
    // The ratio of the two boundaries then reads the ceiling far too high ...
    let ratio = seen.distances(&Camera { ceiling_m: None, ..cam });
    assert!(ratio.ceiling_height_m > 2.95, "{}", ratio.ceiling_height_m);
    // ... while the search over heights of 2.2–3.2 m, matched against the plan, finds it.
    let params = MatchParams::default();
    let cands = ceiling_candidates(&params, cam.height_m);
    assert_eq!(cands.len(), 11);
    assert!((cands[0] - 2.2).abs() < 1e-9 && (cands[10] - 3.2).abs() < 1e-9);
    let (scores, best, d) = match_unknown_ceiling(&rays, &seen, cam.height_m, 1, &params);
    assert!((d.ceiling_height_m - 2.7).abs() < 0.01, "{}", d.ceiling_height_m);
    assert_eq!(scores.len(), rays.points.len());
    assert!(best[0].score > 0.0 && best[0].score <= 1.0);
    // Without candidates (a camera above the range, or the search off) it is the ratio's.
    let off = MatchParams { ceiling_search_steps: 0, ..params };
    let (_, _, d) = match_unknown_ceiling(&rays, &seen, cam.height_m, 1, &off);
    assert_eq!(d.ceiling_height_m, ratio.ceiling_height_m);
    assert!(ceiling_candidates(&params, 3.0).is_empty());
    // The coarse places of the search: every 4th, in order.
    let coarse = rays.every(4);
    assert_eq!(coarse.points.len(), rays.points.len().div_ceil(4));
    assert_eq!(coarse.points[1], rays.points[4]);
    assert_eq!(coarse.floor[RAYS..2 * RAYS], rays.floor[4 * RAYS..5 * RAYS]);
}

#[test]
fn a_pose_between_the_cells_and_headings_is_found_by_the_refinement() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    // Between the 0.1 m cells and the 2.8° headings of the match.
    let (p, yaw_deg): ([f64; 2], f64) = ([1.333, 2.871], 201.3);
    let seen = true_boundaries(&building, p, yaw_deg.to_radians(), &cam, 2.7);
    // `true_boundaries` are in the simulator's order (counter-clockwise).
    let fine_params = MatchParams { columns: ColumnOrder::Ccw, ..Default::default() };
    let coarse_params = MatchParams { refine: false, ..fine_params };
    let (_, coarse, _) = locate_layout(&building, &rays, &seen, &cam, 1, &coarse_params);
    let (_, fine, _) = locate_layout(&building, &rays, &seen, &cam, 1, &fine_params);
    let err = |h: &PoseHypothesis| (h.x_m - p[0]).hypot(h.y_m - p[1]);
    let yaw_err =
        |h: &vfnav_layout::PoseHypothesis| ((h.yaw_deg - yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    assert!(err(&coarse[0]) > 0.02 && yaw_err(&coarse[0]) > 0.5, "{:?}", coarse[0]);
    assert!(err(&fine[0]) < 0.02 && yaw_err(&fine[0]) < 0.4, "{:?}", fine[0]);
    assert!(fine[0].score > coarse[0].score);
    // The cell's own pose is among those tried: refining never lowers the fit.
    let caster = vfnav_floorplan::RayCaster::new(building.plan());
    let again = refine_pose(&caster, &seen.distances(&cam), &fine[0], &MatchParams::default());
    assert!(again.score >= fine[0].score);
}

#[test]
fn an_ordinary_photo_turns_clockwise_and_either_order_finds_it() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let (p, yaw_deg) = ([6.5, 1.1], 45.0);
    // The simulator's convention (counter-clockwise), and the same view as an ordinary camera
    // writes it: flipped left to right about column 0.
    let ccw = true_boundaries(&building, p, f64::to_radians(yaw_deg), &cam, 2.7);
    let cw = ccw.mirrored();
    assert_eq!(cw.floor_rad[0], ccw.floor_rad[0]);
    assert_eq!(cw.floor_rad[1], ccw.floor_rad[COLUMNS - 1]);
    assert_eq!(cw.mirrored(), ccw);
    let err = |h: &PoseHypothesis| (h.x_m - p[0]).hypot(h.y_m - p[1]);
    let yaw_err = |h: &PoseHypothesis| ((h.yaw_deg - yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    let with = |columns| MatchParams { columns, ..Default::default() };
    assert_eq!(MatchParams::default().columns, ColumnOrder::Cw);
    for (seen, right, wrong) in
        [(&cw, ColumnOrder::Cw, ColumnOrder::Ccw), (&ccw, ColumnOrder::Ccw, ColumnOrder::Cw)]
    {
        let (_, best, _, clockwise) = locate_either(&building, &rays, seen, &cam, 1, &with(right));
        assert!(err(&best[0]) < 0.1 && yaw_err(&best[0]) < 2.0, "{right:?}: {:?}", best[0]);
        assert_eq!(clockwise, right == ColumnOrder::Cw);
        // Taken the other way round the layout is the room's mirror image: it fits worse.
        let (_, other, _, _) = locate_either(&building, &rays, seen, &cam, 1, &with(wrong));
        assert!(other[0].score < best[0].score, "{wrong:?}: {:?} vs {:?}", other[0], best[0]);
        // Both orders matched: the right one wins in this plan, which is not mirror-symmetric.
        let (_, either, _, clockwise) =
            locate_either(&building, &rays, seen, &cam, 1, &with(ColumnOrder::Either));
        assert_eq!((either[0], clockwise), (best[0], right == ColumnOrder::Cw));
    }
}

#[test]
fn match_parameters_out_of_range_are_refused_by_name() {
    assert!(MatchParams::default().validate().is_ok());
    let d = MatchParams::default();
    for (bad, name) in [
        (MatchParams { ceiling_weight: f32::NAN, ..d }, "ceiling_weight"),
        (MatchParams { ceiling_weight: -0.5, ..d }, "ceiling_weight"),
        (MatchParams { min_sep_m: -1.0, ..d }, "min_sep_m"),
        (MatchParams { likelihood_cap: 0.0, ..d }, "likelihood_cap"),
        (MatchParams { likelihood_blur: 40.0, ..d }, "likelihood_blur"),
        (MatchParams { ceiling_search_steps: 5_000, ..d }, "ceiling_search_steps"),
        (MatchParams { ceiling_search_m: [3.2, 2.2], ..d }, "ceiling_search_m"),
        (MatchParams { ceiling_search_m: [0.0, f64::INFINITY], ..d }, "ceiling_search_m"),
    ] {
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.starts_with("match parameters: ") && err.contains(name), "{err}");
    }
}

/// A likelihood head's output that puts, per column, the given share of its mass in a narrow
/// Gaussian at each of the given elevations (radians) and the rest spread evenly.
fn peaks(per_column: &[Vec<(f32, f32)>], lo: f32, bins: usize) -> Vec<f32> {
    let width = std::f32::consts::FRAC_PI_2 / bins as f32;
    let mut out = Vec::with_capacity(COLUMNS * bins);
    for col in per_column {
        let mut p: Vec<f32> = (0..bins)
            .map(|b| {
                let centre = lo + (b as f32 + 0.5) * width;
                let spread =
                    col.iter().map(|(e, w)| w * (-0.5 * ((centre - e) / width).powi(2)).exp()).sum::<f32>();
                spread + 1e-3
            })
            .collect();
        let total: f32 = p.iter().sum();
        p.iter_mut().for_each(|q| *q = (*q / total).ln());
        out.extend(p);
    }
    out
}

fn likelihood(seen: &Boundaries, bins: usize) -> BinLikelihood {
    let one = |e: &[f32]| e.iter().map(|&e| vec![(e, 1.0)]).collect::<Vec<_>>();
    BinLikelihood {
        bins,
        floor_logp: peaks(&one(&seen.floor_rad), -std::f32::consts::FRAC_PI_2, bins),
        ceiling_logp: peaks(&one(&seen.ceiling_rad), 0.0, bins),
    }
}

#[test]
fn the_likelihood_match_finds_the_pose_of_exact_distributions() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    for (p, yaw_deg) in [([1.3, 2.9], 200.0), ([6.5, 1.1], 45.0), ([4.2, 2.0], 300.0)] {
        let seen = true_boundaries(&building, p, f64::to_radians(yaw_deg), &cam, 2.7);
        let (scores, best) =
            match_likelihood(&rays, &likelihood(&seen, 64), 1.45, 2.7, 3, &MatchParams::default());
        assert_eq!(scores.len(), rays.points.len());
        let b = best[0];
        assert!((b.x_m - p[0]).hypot(b.y_m - p[1]) < 0.15, "{p:?}: {b:?}");
        let dyaw = ((b.yaw_deg - yaw_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(dyaw < 4.0, "{yaw_deg} vs {}", b.yaw_deg);
        assert!(b.score > 0.5 && b.score <= 1.0, "{}", b.score);
        assert!(best.windows(2).all(|w| w[0].score >= w[1].score));
    }
}

#[test]
fn a_second_peak_costs_the_likelihood_match_little_and_the_regressed_boundary_much() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.7) };
    let p = [1.3, 2.9];
    let seen = true_boundaries(&building, p, 200f64.to_radians(), &cam, 2.7);
    // In three columns of four a stronger peak 12° above the true floor boundary (a picture's
    // lower edge, a sofa's back), the true one still there; the regressed boundary takes it.
    let two: Vec<Vec<(f32, f32)>> = seen
        .floor_rad
        .iter()
        .enumerate()
        .map(|(c, &e)| if c % 4 != 0 { vec![(e + 0.21, 0.6), (e, 0.4)] } else { vec![(e, 1.0)] })
        .collect();
    let mut lik = likelihood(&seen, 64);
    lik.floor_logp = peaks(&two, -std::f32::consts::FRAC_PI_2, 64);
    let params = MatchParams { ceiling_weight: 0.0, ..Default::default() };
    let (_, best) = match_likelihood(&rays, &lik, 1.45, 2.7, 1, &params);
    assert!((best[0].x_m - p[0]).hypot(best[0].y_m - p[1]) < 0.15, "{:?}", best[0]);
    let mut regressed = seen.clone();
    for (c, e) in regressed.floor_rad.iter_mut().enumerate() {
        if c % 4 != 0 {
            *e += 0.21;
        }
    }
    let (_, best) = match_layout(&rays, &regressed.distances(&cam), 1, &params);
    assert!((best[0].x_m - p[0]).hypot(best[0].y_m - p[1]) > 0.3, "{:?}", best[0]);
}

#[test]
fn cameras_outside_the_room_height_are_refused() {
    assert!(Camera { height_m: 0.0, ceiling_m: None }.validate().is_err());
    assert!(Camera { height_m: f64::NAN, ceiling_m: None }.validate().is_err());
    assert!(Camera { height_m: 1.5, ceiling_m: Some(1.4) }.validate().is_err());
    assert!(Camera { height_m: 1.5, ceiling_m: Some(2.4) }.validate().is_ok());
}

#[test]
fn the_rays_cache_round_trips_and_rebuilds_a_corrupt_file() {
    let building = Building::new(plan(), BuildingParams::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let fresh = PlanRays::cached(&building, Some(dir.path()));
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(files.len(), 1);
    assert_eq!(PlanRays::cached(&building, Some(dir.path())), fresh);
    // A flipped byte: detected, rebuilt, rewritten.
    let mut bytes = std::fs::read(&files[0]).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x5a;
    std::fs::write(&files[0], &bytes).unwrap();
    assert_eq!(PlanRays::cached(&building, Some(dir.path())), fresh);
    assert_eq!(PlanRays::cached(&building, None), fresh);
    // A file cut short, or one with bytes after its arrays: the same.
    let whole = std::fs::read(&files[0]).unwrap();
    for cut in [&whole[..whole.len() - 3], &[&whole[..], &[0u8, 1][..]].concat()[..], &whole[..10]] {
        std::fs::write(&files[0], cut).unwrap();
        assert_eq!(PlanRays::cached(&building, Some(dir.path())), fresh);
        assert_eq!(std::fs::read(&files[0]).unwrap(), whole);
    }
}
