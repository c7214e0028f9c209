//! The layout match over a whole plan (on rayon's threads: `RAYON_NUM_THREADS=1` for one):
//! with the ceiling known, with it searched over 2.2–3.2 m ([`match_unknown_ceiling`]), that
//! search done by matching every height in full on the coarse places (what it finds the same
//! as, for the ratio), and the scores computed one heading at a time (the plain loop).

use criterion::{Criterion, criterion_group, criterion_main};
use vfnav_floorplan::{Building, BuildingParams, Door, FloorPlan, Wall};
use vfnav_layout::{
    COLUMNS, Camera, ColumnDistances, MatchParams, PlanRays, RAYS, ceiling_candidates, match_layout,
    match_unknown_ceiling, true_boundaries,
};

/// A 20 × 12 m flat of 4 × 4 m rooms (15 rooms), each opening into the next by a door.
fn flat() -> FloorPlan {
    let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
    let mut walls = Vec::new();
    let mut doors = Vec::new();
    for k in 0..=5 {
        let x = 4.0 * k as f64;
        walls.push(w([x, 0.0], [x, 12.0]));
        if (1..5).contains(&k) {
            for r in 0..3 {
                let y = 4.0 * r as f64 + 1.6;
                doors.push(Door { a: [x, y], b: [x, y + 0.9], open: true });
            }
        }
    }
    for r in 0..=3 {
        let y = 4.0 * r as f64;
        walls.push(w([0.0, y], [20.0, y]));
        if (1..3).contains(&r) {
            for k in 0..5 {
                let x = 4.0 * k as f64 + 1.6;
                doors.push(Door { a: [x, y], b: [x + 0.9, y], open: true });
            }
        }
    }
    FloorPlan { name: "flat".into(), walls, doors, windows: vec![], rooms: vec![], ceiling_m: None }
}

/// The per-place scores of [`match_layout`], one heading at a time.
fn per_heading(rays: &PlanRays, d: &ColumnDistances, wc: f32) -> Vec<f32> {
    let lf: Vec<f32> = d.floor_m.iter().map(|x| x.max(0.05).ln() as f32).collect();
    let lc: Vec<f32> = d.ceiling_m.iter().map(|x| x.max(0.05).ln() as f32).collect();
    let step = RAYS / COLUMNS;
    (0..rays.points.len())
        .map(|k| {
            let (f, c) = (&rays.floor[k * RAYS..(k + 1) * RAYS], &rays.ceiling[k * RAYS..(k + 1) * RAYS]);
            (0..RAYS)
                .map(|s| {
                    let mut cost = 0.0f32;
                    for col in 0..COLUMNS {
                        cost += (lf[col] - f[(s + step * col) % RAYS]).abs().min(0.6);
                    }
                    for col in 0..COLUMNS {
                        cost += wc * (lc[col] - c[(s + step * col) % RAYS]).abs().min(0.6);
                    }
                    cost
                })
                .fold(f32::INFINITY, f32::min)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let building = Building::new(flat(), BuildingParams::default()).expect("valid plan");
    let rays = PlanRays::new(&building);
    let cam = Camera { height_m: 1.45, ceiling_m: Some(2.5) };
    let seen = true_boundaries(&building, [9.3, 5.1], 0.7, &cam, 2.5);
    let d = seen.distances(&cam);
    let params = MatchParams::default();
    let mut g = c.benchmark_group(format!("layout_match_{}_places", rays.points.len()));
    g.sample_size(10);
    g.bench_function("ceiling_known", |b| b.iter(|| match_layout(&rays, &d, 5, &params)));
    g.bench_function("ceiling_searched", |b| {
        b.iter(|| match_unknown_ceiling(&rays, &seen, cam.height_m, 5, &params))
    });
    g.bench_function("ceiling_searched_every_height_in_full", |b| {
        b.iter(|| {
            let coarse = rays.every(4);
            let mut best: Option<(f64, f64)> = None;
            for c in ceiling_candidates(&params, cam.height_m) {
                let at = Camera { ceiling_m: Some(c), ..cam };
                let (_, poses) = match_layout(&coarse, &seen.distances(&at), 1, &params);
                if best.is_none_or(|(_, s)| poses[0].score > s) {
                    best = Some((c, poses[0].score));
                }
            }
            let at = Camera { ceiling_m: best.map(|(c, _)| c), ..cam };
            match_layout(&rays, &seen.distances(&at), 5, &params)
        })
    });
    g.bench_function("ceiling_known_one_heading_at_a_time", |b| {
        b.iter(|| per_heading(&rays, &d, params.ceiling_weight))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
