//! Single-panorama localization in rendered houses: the paper's "Matching".

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vfnav_sim::{Image, Pose, World};

use super::encoders::Encoders;
use super::train::free_points;
use crate::error::Result;

/// Single-panorama localization figures (the paper's "Matching").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MatchingEval {
    /// Panoramas.
    pub queries: usize,
    /// Mean position error, metres.
    pub t_error_m: f64,
    /// Mean heading error, degrees.
    pub r_error_deg: f64,
    /// Fraction within 1 m.
    pub recall_1m: f64,
    /// Fraction within 0.5 m.
    pub recall_0_5m: f64,
    /// Fraction within 0.25 m.
    pub recall_0_25m: f64,
}

/// Localizes `per_world` random panoramas in each world by the score map's maximum.
pub fn evaluate_matching(
    enc: &Encoders,
    worlds: &[Arc<World>],
    per_world: usize,
    seed: u64,
    cache_dir: Option<&Path>,
) -> Result<MatchingEval> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut n, mut te, mut re, mut r1, mut r05, mut r025) = (0usize, 0.0, 0.0, 0usize, 0usize, 0usize);
    let v = enc.config().v as usize;
    for w in worlds {
        let map = enc.map_descriptors(w.building(), cache_dir)?;
        let free = free_points(w);
        if free.is_empty() {
            continue;
        }
        let spec = map.spec();
        let mut img = Image::new(enc.config().width as usize, enc.config().height as usize);
        for _ in 0..per_world {
            let p = free[rng.random_range(0..free.len())];
            let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            w.renderer().panorama(Pose { x: p[0], y: p[1], yaw }, img.width, img.height, &mut img);
            let desc = enc.describe(&img)?;
            let s = map.score_map(&desc)?;
            let best = (0..s.values.len()).max_by(|&a, &b| s.values[a].total_cmp(&s.values[b])).unwrap_or(0);
            let (i, j) = spec.cell(best / v);
            let q = spec.center(i, j);
            let est_yaw = std::f64::consts::TAU * (best % v) as f64 / v as f64;
            let e = vfnav_floorplan::dist(p, q);
            te += e;
            re += vfnav_sim::wrap_angle(est_yaw - yaw).abs().to_degrees();
            r1 += usize::from(e <= 1.0);
            r05 += usize::from(e <= 0.5);
            r025 += usize::from(e <= 0.25);
            n += 1;
        }
    }
    let k = n.max(1) as f64;
    Ok(MatchingEval {
        queries: n,
        t_error_m: te / k,
        r_error_deg: re / k,
        recall_1m: r1 as f64 / k,
        recall_0_5m: r05 as f64 / k,
        recall_0_25m: r025 as f64 / k,
    })
}
