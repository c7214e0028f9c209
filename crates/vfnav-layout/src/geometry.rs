//! From per-column boundary elevations to distances, the plan's rays at every place a camera can
//! stand, and localization by matching the two.

use vfnav_floorplan::{Building, HitKind, Point, RayCaster};

use crate::error::{LayoutError, Result};

/// Columns of the network's output (one every 5.625° of bearing).
pub const COLUMNS: usize = 64;
/// Plan rays per place (one every 2.8125°): the heading is searched in these steps.
pub const RAYS: usize = 128;
/// Distances are capped here, metres.
pub const MAX_RANGE_M: f64 = 15.0;

/// The camera of a panorama: its height above the floor and, if known, the ceiling's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera height above the floor, metres.
    pub height_m: f64,
    /// Ceiling height above the floor, metres; `None`: estimated from the panorama.
    pub ceiling_m: Option<f64>,
}

impl Camera {
    /// Refuses a camera at or below the floor, or at or above the ceiling.
    pub fn validate(&self) -> Result<()> {
        if !(self.height_m.is_finite() && self.height_m > 0.0 && self.height_m < 10.0) {
            return Err(LayoutError::Input {
                what: "camera height",
                reason: format!(
                    "{} m (must be above the floor: more than 0 m and less than 10 m)",
                    self.height_m
                ),
            });
        }
        if let Some(c) = self.ceiling_m
            && !(c.is_finite() && c > self.height_m && c < 20.0)
        {
            return Err(LayoutError::Input {
                what: "ceiling height",
                reason: format!("{c} m is not above the camera's {} m", self.height_m),
            });
        }
        Ok(())
    }
}

/// The network's prediction for one panorama: per column (column `c` looks at bearing
/// `2π·c/COLUMNS` from the heading), the elevation (radians, up positive) at which the floor
/// meets the wall and at which the ceiling does.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundaries {
    /// Floor boundary per column (negative: below the horizon).
    pub floor_rad: Vec<f32>,
    /// Ceiling boundary per column (positive).
    pub ceiling_rad: Vec<f32>,
    /// The network's distribution over elevations per column, if it has a likelihood head.
    pub likelihood: Option<BinLikelihood>,
}

/// A likelihood head's output for one panorama: per column, log-probabilities over `bins` equal
/// slices of elevation, for the floor boundary from −π/2 up to the horizon and for the ceiling
/// boundary from the horizon up to π/2.
#[derive(Clone, Debug, PartialEq)]
pub struct BinLikelihood {
    /// Bins per boundary.
    pub bins: usize,
    /// `COLUMNS × bins` (column `c`'s bins at `c · bins ..`), the floor boundary.
    pub floor_logp: Vec<f32>,
    /// The same for the ceiling boundary.
    pub ceiling_logp: Vec<f32>,
}

/// Per-column distances to the walls seen from a camera, metres.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnDistances {
    /// From the floor boundary.
    pub floor_m: Vec<f64>,
    /// From the ceiling boundary (empty when the ceiling height is unknown and could not be
    /// estimated).
    pub ceiling_m: Vec<f64>,
    /// The ceiling height used, metres.
    pub ceiling_height_m: f64,
}

impl Boundaries {
    /// The same boundaries with the columns in the other order: column `c` is this one's column
    /// `(COLUMNS − c) mod COLUMNS` (a panorama flipped left to right about its column 0).
    pub fn mirrored(&self) -> Self {
        let flip = |v: &[f32], per: usize| -> Vec<f32> {
            let n = v.len() / per.max(1);
            (0..n)
                .flat_map(|c| {
                    let k = (n - c) % n.max(1);
                    v[k * per..(k + 1) * per].iter().copied()
                })
                .collect()
        };
        Self {
            floor_rad: flip(&self.floor_rad, 1),
            ceiling_rad: flip(&self.ceiling_rad, 1),
            likelihood: self.likelihood.as_ref().map(|l| BinLikelihood {
                bins: l.bins,
                floor_logp: flip(&l.floor_logp, l.bins),
                ceiling_logp: flip(&l.ceiling_logp, l.bins),
            }),
        }
    }

    /// The distances these boundaries mean for `camera`; an unknown ceiling is estimated from
    /// the columns where both boundaries are seen (floor and ceiling meet the same wall there).
    pub fn distances(&self, camera: &Camera) -> ColumnDistances {
        let h = camera.height_m;
        let floor_m: Vec<f64> = self
            .floor_rad
            .iter()
            .map(|&e| if e < -0.01 { (h / (-e as f64).tan()).min(MAX_RANGE_M) } else { MAX_RANGE_M })
            .collect();
        let ceiling_height_m = camera.ceiling_m.unwrap_or_else(|| {
            let mut ratios: Vec<f64> = self
                .floor_rad
                .iter()
                .zip(&self.ceiling_rad)
                .filter(|(f, c)| **f < -0.05 && **c > 0.05)
                .map(|(f, c)| (*c as f64).tan() / (-*f as f64).tan())
                .collect();
            ratios.sort_by(f64::total_cmp);
            let r = ratios.get(ratios.len() / 2).copied().unwrap_or(1.0);
            (h * (1.0 + r)).clamp(h + 0.3, 4.5)
        });
        let up = ceiling_height_m - h;
        let ceiling_m = self
            .ceiling_rad
            .iter()
            .map(|&e| if e > 0.01 { (up / (e as f64).tan()).min(MAX_RANGE_M) } else { MAX_RANGE_M })
            .collect();
        ColumnDistances { floor_m, ceiling_m, ceiling_height_m }
    }
}

/// The plan's rays at every place a camera can stand (the building's interior cells, 0.1 m): per
/// place and ray, the log distance to the floor's boundary (through open doorways) and to the
/// ceiling's (a doorway's lintel counts).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanRays {
    /// Place centres, metres.
    pub points: Vec<Point>,
    /// `points.len() × RAYS` log distances to the floor boundary.
    pub floor: Vec<f32>,
    /// `points.len() × RAYS` log distances to the ceiling boundary.
    pub ceiling: Vec<f32>,
}

const CACHE_MAGIC: &str = "vfnav-layout-rays/2";

/// The cache file's head (bincode); the arrays follow it as raw little-endian words: the
/// places (`f64` pairs), then the floor's and the ceiling's log distances (`f32`), read at the
/// speed of a copy.
#[derive(serde::Serialize, serde::Deserialize)]
struct CacheHead {
    magic: String,
    plan_hash: u64,
    checksum: u64,
    points: usize,
}

/// FNV-1a over 64-bit words (each coordinate one word, the log distances two to a word): a
/// change to any one word changes the sum, since each step is a bijection of the running value.
fn checksum(r: &PlanRays) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |w: u64| {
        h ^= w;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for p in &r.points {
        mix(p[0].to_bits());
        mix(p[1].to_bits());
    }
    for v in [&r.floor, &r.ceiling] {
        for c in v.chunks(2) {
            mix(c.iter().enumerate().fold(0, |w, (k, x)| w | u64::from(x.to_bits()) << (32 * k)));
        }
    }
    h
}

/// The cached rays of the plan hashed `plan_hash` in `path`, if the file is whole and for it.
fn read_cached_rays(path: &std::path::Path, plan_hash: u64) -> Option<PlanRays> {
    use std::io::{Read, Seek};
    use vfnav_descriptor::cache::read_words;
    let file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    let mut r = std::io::BufReader::with_capacity(1 << 20, file);
    let head: CacheHead = bincode::serde::decode_from_std_read(&mut r, bincode::config::standard()).ok()?;
    if head.magic != CACHE_MAGIC || head.plan_hash != plan_hash {
        return None;
    }
    // The sizes the head claims must be what the file holds (checked before allocating them).
    let values = head.points.checked_mul(RAYS)?;
    let bytes = head.points.checked_mul(16)?.checked_add(values.checked_mul(8)?)?;
    if len.checked_sub(r.stream_position().ok()?)? != u64::try_from(bytes).ok()? {
        return None;
    }
    let coords = read_words(&mut r, 2 * head.points, |b: [u8; 8]| f64::from_le_bytes(b))?;
    let floor = read_words(&mut r, values, |b: [u8; 4]| f32::from_le_bytes(b))?;
    let ceiling = read_words(&mut r, values, |b: [u8; 4]| f32::from_le_bytes(b))?;
    if r.read(&mut [0u8; 1]).ok()? != 0 {
        return None;
    }
    let points = coords.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    let rays = PlanRays { points, floor, ceiling };
    (checksum(&rays) == head.checksum).then_some(rays)
}

/// Stores `rays` in `path` ([`vfnav_descriptor::cache::write_entry_with`]: the cache's
/// temporary files and size cap), the arrays in pieces.
fn store_rays(
    dir: &std::path::Path,
    path: &std::path::Path,
    plan_hash: u64,
    rays: &PlanRays,
) -> std::io::Result<()> {
    let head = CacheHead {
        magic: CACHE_MAGIC.into(),
        plan_hash,
        checksum: checksum(rays),
        points: rays.points.len(),
    };
    let head =
        bincode::serde::encode_to_vec(&head, bincode::config::standard()).map_err(std::io::Error::other)?;
    vfnav_descriptor::cache::write_entry_with(dir, path, |w| {
        w.write_all(&head)?;
        let mut buf = Vec::with_capacity(1 << 20);
        for part in rays.points.chunks(1 << 15) {
            buf.clear();
            buf.extend(part.iter().flat_map(|p| p.iter().flat_map(|x| x.to_le_bytes())));
            w.write_all(&buf)?;
        }
        for v in [&rays.floor, &rays.ceiling] {
            for part in v.chunks(1 << 18) {
                buf.clear();
                buf.extend(part.iter().flat_map(|x| x.to_le_bytes()));
                w.write_all(&buf)?;
            }
        }
        Ok(())
    })
}

impl PlanRays {
    /// [`PlanRays::new`], read from `cache_dir` when a valid entry for this plan is there, else
    /// computed and stored (a failed store only costs the next call the computation).
    pub fn cached(building: &Building, cache_dir: Option<&std::path::Path>) -> Self {
        let Some(dir) = cache_dir else { return Self::new(building) };
        let plan_hash = vfnav_core::stable_hash(building.plan().to_json().as_bytes());
        let path = dir.join(format!("layout-rays-{plan_hash:016x}.bin"));
        if let Some(rays) = read_cached_rays(&path, plan_hash) {
            return rays;
        }
        let rays = Self::new(building);
        let _ = store_rays(dir, &path, plan_hash, &rays);
        rays
    }

    /// Every `stride`-th place of these (the first, the `stride + 1`-th, …; all for a stride of
    /// 0 or 1).
    pub fn every(&self, stride: usize) -> Self {
        let stride = stride.max(1);
        let mut out = Self { points: Vec::new(), floor: Vec::new(), ceiling: Vec::new() };
        for k in (0..self.points.len()).step_by(stride) {
            out.points.push(self.points[k]);
            out.floor.extend_from_slice(&self.floor[k * RAYS..(k + 1) * RAYS]);
            out.ceiling.extend_from_slice(&self.ceiling[k * RAYS..(k + 1) * RAYS]);
        }
        out
    }

    /// Casts the rays of every interior cell of `building`.
    pub fn new(building: &Building) -> Self {
        let spec = building.spec();
        let caster = RayCaster::new(building.plan());
        let mut points = Vec::new();
        for (k, _) in building.interior().iter().enumerate().filter(|(_, inside)| **inside) {
            points.push(spec.center(k % spec.nx, k / spec.nx));
        }
        let mut floor = vec![0.0f32; points.len() * RAYS];
        let mut ceiling = vec![0.0f32; points.len() * RAYS];
        let mut hits = Vec::new();
        for (k, p) in points.iter().enumerate() {
            for r in 0..RAYS {
                let bearing = std::f64::consts::TAU * r as f64 / RAYS as f64;
                caster.cast(*p, bearing, MAX_RANGE_M, &mut hits);
                let f = hits.iter().find(|h| h.kind != HitKind::OpenDoor).map_or(MAX_RANGE_M, |h| h.dist_m);
                let c = hits.first().map_or(MAX_RANGE_M, |h| h.dist_m);
                floor[k * RAYS + r] = f.max(0.05).ln() as f32;
                ceiling[k * RAYS + r] = c.max(0.05).ln() as f32;
            }
        }
        Self { points, floor, ceiling }
    }
}

/// A plan made ready to localize many panoramas in: its building (the navigation grid) and its
/// rays ([`PlanRays::cached`]), made once. What a robot program keeps between photos, so that
/// each localization costs the network and the match only
/// (`PhotoLocalizer::localize_prepared`).
#[derive(Clone, Debug)]
pub struct PreparedPlan {
    building: Building,
    rays: std::sync::Arc<PlanRays>,
}

impl PreparedPlan {
    /// The building of `plan` and its rays, read from `cache_dir` when cached there (else cast,
    /// and stored there); a plan with no interior floor is refused.
    pub fn new(plan: &vfnav_floorplan::FloorPlan, cache_dir: Option<&std::path::Path>) -> Result<Self> {
        let building = Building::new(plan.clone(), vfnav_floorplan::BuildingParams::default())?;
        let rays = PlanRays::cached(&building, cache_dir);
        if rays.points.is_empty() {
            return Err(LayoutError::Input {
                what: "plan",
                reason: format!("{} has no interior floor", plan.name),
            });
        }
        Ok(Self { building, rays: std::sync::Arc::new(rays) })
    }

    /// The plan.
    pub fn plan(&self) -> &vfnav_floorplan::FloorPlan {
        self.building.plan()
    }

    /// Its building.
    pub fn building(&self) -> &Building {
        &self.building
    }

    /// Its rays (shared: cloning the handle does not copy them).
    pub fn rays(&self) -> &std::sync::Arc<PlanRays> {
        &self.rays
    }
}

/// A pose the panorama may have been taken at.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PoseHypothesis {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading of the panorama's column 0, degrees counter-clockwise from +x.
    pub yaw_deg: f64,
    /// How well the layout fits there, in (0, 1]: exp(−mean robust log-distance error / 0.25).
    pub score: f64,
}

/// Log-distance errors above this count as this much (an occluded or mispredicted column).
const ROBUST: f32 = 0.6;

/// How [`match_layout`] weighs and reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchParams {
    /// The poses returned are at least this far apart, metres.
    pub min_sep_m: f64,
    /// Weight of the ceiling boundary's columns against the floor boundary's (1). On photographs
    /// the ceiling boundary is the less reliable one (lights, mouldings, exposure).
    pub ceiling_weight: f32,
    /// Match with the network's distribution over elevations ([`match_likelihood`]; the model
    /// must have a likelihood head) rather than with its single regressed boundary (off by
    /// default: on the real-rooms photos it was not better, docs/LAYOUT.md).
    pub likelihood: bool,
    /// The likelihood match's cost per column is `ln(p_max / p)` of the elevation the plan
    /// gives, capped here (an occluded or mispredicted column).
    pub likelihood_cap: f32,
    /// The distribution is blurred by a Gaussian of this many bins before the cost (0: not).
    pub likelihood_blur: f32,
    /// When neither the camera nor the plan gives the ceiling: this many ceiling heights evenly
    /// over [`MatchParams::ceiling_search_m`] are each matched, and the one whose best pose fits
    /// best is kept ([`match_unknown_ceiling`]); 0: the ceiling estimated from the two
    /// boundaries' ratio ([`Boundaries::distances`]), which on photographs reads far too high
    /// (the network puts the ceiling boundary above the true one, docs/LAYOUT.md).
    pub ceiling_search_steps: usize,
    /// The range of that search, metres.
    pub ceiling_search_m: [f64; 2],
    /// [`locate_layout`] looks around each best pose, which [`match_layout`] gives on the
    /// plan's 0.1 m cells and 2.8° headings, at finer offsets ([`refine_pose`]).
    pub refine: bool,
    /// Which way the panorama's bearing turns with its columns, seen from above in the plan
    /// (by default clockwise: an ordinary photo in a plan drawn y up).
    pub columns: ColumnOrder,
}

/// Which way a panorama's bearing turns with its columns, seen from above in the plan (y up).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColumnOrder {
    /// Counter-clockwise: the simulator's renders, and photos in a plan drawn as their mirror
    /// image (y down, as layout datasets' labels are).
    Ccw,
    /// Clockwise: an ordinary photo (what is right of the centre is to the viewer's right) in a
    /// plan drawn as seen from above (y up, as `vfnav-floorplan/1` plans and every importer's
    /// are).
    #[default]
    Cw,
    /// Both matched, the better fit kept (when it is not known which).
    Either,
}

impl Default for MatchParams {
    fn default() -> Self {
        Self {
            min_sep_m: 0.5,
            ceiling_weight: CEILING_WEIGHT,
            likelihood: false,
            likelihood_cap: LIKELIHOOD_CAP,
            likelihood_blur: LIKELIHOOD_BLUR,
            ceiling_search_steps: CEILING_SEARCH_STEPS,
            ceiling_search_m: CEILING_SEARCH_M,
            refine: true,
            columns: ColumnOrder::default(),
        }
    }
}

impl MatchParams {
    /// Refuses a value that would match wrongly or not at all: a negative or non-finite
    /// separation or ceiling weight, a likelihood cap that is not positive, a blur outside 0–16
    /// bins, more than 100 search heights, or a search range that is not 0 < lo ≤ hi < 20 m.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| Err(LayoutError::Input { what: "match parameters", reason });
        if !(self.min_sep_m.is_finite() && self.min_sep_m >= 0.0) {
            return bad(format!("min_sep_m {} must be 0 m or more", self.min_sep_m));
        }
        if !(self.ceiling_weight.is_finite() && self.ceiling_weight >= 0.0) {
            return bad(format!("ceiling_weight {} must be 0 or more", self.ceiling_weight));
        }
        if !(self.likelihood_cap.is_finite() && self.likelihood_cap > 0.0) {
            return bad(format!("likelihood_cap {} must be above 0", self.likelihood_cap));
        }
        if !(self.likelihood_blur.is_finite() && (0.0..=16.0).contains(&self.likelihood_blur)) {
            return bad(format!("likelihood_blur {} must be 0 to 16 bins", self.likelihood_blur));
        }
        if self.ceiling_search_steps > 100 {
            return bad(format!("ceiling_search_steps {} must be at most 100", self.ceiling_search_steps));
        }
        let [lo, hi] = self.ceiling_search_m;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && hi < 20.0) {
            return bad(format!("ceiling_search_m [{lo}, {hi}] must be 0 < lo ≤ hi < 20 m"));
        }
        Ok(())
    }
}

/// The default [`MatchParams::ceiling_search_steps`].
pub const CEILING_SEARCH_STEPS: usize = 11;
/// The default [`MatchParams::ceiling_search_m`]: the ceilings of homes and offices.
pub const CEILING_SEARCH_M: [f64; 2] = [2.2, 3.2];

/// The ceiling heights [`match_unknown_ceiling`] tries for a camera `camera_height_m` high: the
/// search's evenly spaced heights at least 0.3 m above the camera (none if none is).
pub fn ceiling_candidates(params: &MatchParams, camera_height_m: f64) -> Vec<f64> {
    let [lo, hi] = params.ceiling_search_m;
    let n = params.ceiling_search_steps;
    (0..n)
        .map(|i| if n > 1 { lo + (hi - lo) * i as f64 / (n - 1) as f64 } else { 0.5 * (lo + hi) })
        .filter(|c| c.is_finite() && *c >= camera_height_m + 0.3)
        .collect()
}

/// [`match_layout`] (or, with `params.likelihood` and a likelihood head, [`match_likelihood`])
/// for boundaries whose ceiling height is not known: every height of [`ceiling_candidates`] is
/// matched and the one whose best pose scores highest kept; without candidates, the ratio
/// estimate of [`Boundaries::distances`]. Returns the scores, the poses and the distances of the
/// height kept.
pub fn match_unknown_ceiling(
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera_height_m: f64,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>, ColumnDistances) {
    let at = |ceiling_m: Option<f64>| Camera { height_m: camera_height_m, ceiling_m };
    // Each height is tried on every `CEILING_SEARCH_STRIDE`-th place only (the best fit moves
    // little between neighbouring places), then the whole plan is matched at the height kept.
    let coarse = rays.every(CEILING_SEARCH_STRIDE);
    let candidates = ceiling_candidates(params, camera_height_m);
    let best = match &boundaries.likelihood {
        Some(_) if params.likelihood => {
            let mut best: Option<(f64, f64)> = None;
            for &c in &candidates {
                let (_, poses, _) = match_at(&coarse, boundaries, &at(Some(c)), 1, params);
                let s = poses.first().map_or(f64::NEG_INFINITY, |p| p.score);
                if best.is_none_or(|(_, b)| s > b) {
                    best = Some((c, s));
                }
            }
            best.map(|(c, _)| c)
        }
        _ => best_ceiling(&coarse, boundaries, camera_height_m, &candidates, params),
    };
    match_at(rays, boundaries, &at(best), top, params)
}

/// The boundaries' distances for `camera` (an unknown ceiling estimated from their ratio)
/// matched over `rays`: [`match_layout`], or with `params.likelihood` and a likelihood head
/// [`match_likelihood`].
fn match_at(
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera: &Camera,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>, ColumnDistances) {
    let dist = boundaries.distances(camera);
    let (scores, poses) = match &boundaries.likelihood {
        Some(lik) if params.likelihood => {
            match_likelihood(rays, lik, camera.height_m, dist.ceiling_height_m, top, params)
        }
        _ => match_layout(rays, &dist, top, params),
    };
    (scores, poses, dist)
}

/// Per column, the log distances the match compares (floor, ceiling).
fn log_distances(dist: &ColumnDistances) -> (Vec<f32>, Vec<f32>) {
    let ln = |v: &[f64]| v.iter().map(|d| d.max(0.05).ln() as f32).collect();
    (ln(&dist.floor_m), ln(&dist.ceiling_m))
}

/// The weight of a match's cost: one per floor column, the ceiling's weight per ceiling column
/// when the ceiling counts.
fn cost_terms(ceiling_columns: usize, wc: f32) -> f64 {
    COLUMNS as f64 * if ceiling_columns == COLUMNS && wc > 0.0 { 1.0 + wc as f64 } else { 1.0 }
}

/// A pose's score in (0, 1] from its cost ([`PoseHypothesis::score`]).
fn fit_score(cost: f32, terms: f64) -> f64 {
    (-(cost as f64 / terms) / 0.25).exp()
}

/// [`match_unknown_ceiling`] tries each height on every this many places.
const CEILING_SEARCH_STRIDE: usize = 4;

/// The cost [`match_layout`] gives `dist` at place `p` and heading `yaw_rad`, the rays cast
/// afresh (so at any place and heading, not only the plan's cells and ray bearings).
fn cost_at(
    caster: &RayCaster,
    lf: &[f32],
    lc: &[f32],
    wc: f32,
    p: Point,
    yaw_rad: f64,
    hits: &mut Vec<vfnav_floorplan::Hit>,
) -> f32 {
    let use_ceiling = lc.len() == COLUMNS && wc > 0.0;
    let (mut floor, mut ceiling) = (0.0f32, 0.0f32);
    for c in 0..COLUMNS {
        let bearing =
            (yaw_rad + std::f64::consts::TAU * c as f64 / COLUMNS as f64).rem_euclid(std::f64::consts::TAU);
        caster.cast(p, bearing, MAX_RANGE_M, hits);
        let f = hits.iter().find(|h| h.kind != HitKind::OpenDoor).map_or(MAX_RANGE_M, |h| h.dist_m);
        floor += (lf[c] - f.max(0.05).ln() as f32).abs().min(ROBUST);
        if use_ceiling {
            let u = hits.first().map_or(MAX_RANGE_M, |h| h.dist_m);
            ceiling += (lc[c] - u.max(0.05).ln() as f32).abs().min(ROBUST);
        }
    }
    floor + wc * ceiling
}

/// Offsets of [`refine_pose`]: up to 0.075 m in 0.025 m steps along each axis, up to 2.1° of
/// heading in 0.7° steps.
const REFINE_STEPS: i32 = 3;
const REFINE_M: f64 = 0.025;
const REFINE_DEG: f64 = 0.7;

/// `pose` (a best pose of [`match_layout`] for `dist`, on the plan's cells and ray bearings)
/// moved to the best of the finer places and headings round it, its score recomputed; the
/// places and headings tried include `pose` itself, so the fit never gets worse.
pub fn refine_pose(
    caster: &RayCaster,
    dist: &ColumnDistances,
    pose: &PoseHypothesis,
    params: &MatchParams,
) -> PoseHypothesis {
    let (lf, lc) = log_distances(dist);
    let wc = params.ceiling_weight.max(0.0);
    let terms = cost_terms(lc.len(), wc);
    let mut hits = Vec::new();
    let mut best = (f32::INFINITY, [pose.x_m, pose.y_m], pose.yaw_deg);
    for i in -REFINE_STEPS..=REFINE_STEPS {
        for j in -REFINE_STEPS..=REFINE_STEPS {
            let p = [pose.x_m + REFINE_M * i as f64, pose.y_m + REFINE_M * j as f64];
            for k in -REFINE_STEPS..=REFINE_STEPS {
                let yaw = pose.yaw_deg + REFINE_DEG * k as f64;
                let cost = cost_at(caster, &lf, &lc, wc, p, yaw.to_radians(), &mut hits);
                if cost < best.0 {
                    best = (cost, p, yaw);
                }
            }
        }
    }
    let (cost, p, yaw) = best;
    PoseHypothesis { x_m: p[0], y_m: p[1], yaw_deg: yaw.rem_euclid(360.0), score: fit_score(cost, terms) }
}

/// Where in `building` (its rays `rays`) boundaries seen by `camera` were taken: the ceiling
/// as given, else found by [`match_unknown_ceiling`]; every place and heading matched
/// ([`match_layout`], or [`match_likelihood`] with `params.likelihood` and a likelihood head);
/// the best `top` poses refined ([`refine_pose`], with `params.refine`, not for the likelihood
/// match). Returns the per-place scores, the poses (best first) and the distances used.
pub fn locate_layout(
    building: &Building,
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera: &Camera,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>, ColumnDistances) {
    let (scores, poses, distances, _) = locate_either(building, rays, boundaries, camera, top, params);
    (scores, poses, distances)
}

/// [`locate_layout`], and whether the columns were taken clockwise (the better fit with
/// [`ColumnOrder::Either`]). A pose's `yaw_deg` is the heading of the panorama's column 0
/// either way.
pub fn locate_either(
    building: &Building,
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera: &Camera,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>, ColumnDistances, bool) {
    let one = |b: &Boundaries| locate_ccw(building, rays, b, camera, top, params);
    match params.columns {
        ColumnOrder::Ccw => {
            let (s, p, d) = one(boundaries);
            (s, p, d, false)
        }
        ColumnOrder::Cw => {
            let (s, p, d) = one(&boundaries.mirrored());
            (s, p, d, true)
        }
        ColumnOrder::Either => {
            let (a, b) = (one(boundaries), one(&boundaries.mirrored()));
            let best = |r: &(Vec<f64>, Vec<PoseHypothesis>, ColumnDistances)| {
                r.1.first().map_or(f64::NEG_INFINITY, |p| p.score)
            };
            if best(&b) > best(&a) { (b.0, b.1, b.2, true) } else { (a.0, a.1, a.2, false) }
        }
    }
}

/// [`locate_layout`] with the columns counter-clockwise.
fn locate_ccw(
    building: &Building,
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera: &Camera,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>, ColumnDistances) {
    let top = top.max(1);
    let (scores, mut poses, distances) = match camera.ceiling_m {
        None => match_unknown_ceiling(rays, boundaries, camera.height_m, top, params),
        Some(_) => match_at(rays, boundaries, camera, top, params),
    };
    let likelihood = params.likelihood && boundaries.likelihood.is_some();
    if params.refine && !likelihood {
        use rayon::prelude::*;
        let caster = RayCaster::new(building.plan());
        poses.par_iter_mut().for_each(|p| *p = refine_pose(&caster, &distances, p, params));
        poses.sort_by(|a, b| b.score.total_cmp(&a.score));
    }
    (scores, poses, distances)
}

/// The default [`MatchParams::likelihood_cap`].
pub const LIKELIHOOD_CAP: f32 = 3.0;
/// The default [`MatchParams::likelihood_blur`], bins.
pub const LIKELIHOOD_BLUR: f32 = 1.0;

/// The default [`MatchParams::ceiling_weight`] (chosen on the validation homes of the real-rooms
/// photos: docs/LAYOUT.md).
pub const CEILING_WEIGHT: f32 = 0.25;

/// Scores every place and heading of `rays` against `dist`: per place, the best heading and its
/// score; the `top` best places at least `params.min_sep_m` apart, best first. The places are
/// shared among the threads of rayon's pool; each place's sums are the same on any number.
pub fn match_layout(
    rays: &PlanRays,
    dist: &ColumnDistances,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>) {
    use rayon::prelude::*;
    let (lf, lc) = log_distances(dist);
    let wc = params.ceiling_weight.max(0.0);
    let lc: &[f32] = if lc.len() == COLUMNS && wc > 0.0 { &lc } else { &[] };
    let mut best = vec![(f32::INFINITY, 0usize); rays.points.len()];
    best.par_chunks_mut(PLACES_PER_TASK).enumerate().for_each(|(t, chunk)| {
        let mut costs = HeadingCosts::new();
        for (i, b) in chunk.iter_mut().enumerate() {
            let k = t * PLACES_PER_TASK + i;
            costs.floor(rays, k, &lf);
            costs.add_ceiling(rays, k, lc, wc);
            *b = costs.best();
        }
    });
    let terms = cost_terms(lc.len(), wc);
    top_poses(rays, &best, |cost| fit_score(cost, terms), top, params.min_sep_m)
}

/// [`best_ceiling`] first tries every height on this many places of lowest floor cost.
const CEILING_SEARCH_WARM_PLACES: usize = 32;

/// Places per task of the parallel match.
const PLACES_PER_TASK: usize = 512;

/// The match's cost of every heading of one place, with the place's rays laid out twice so
/// that each column's rays of all headings are contiguous: column by column (in the same order
/// as one heading at a time, so the sums are the same), the floor's first, then the ceiling's.
struct HeadingCosts {
    cost: [f32; RAYS],
    buf: Vec<f32>,
}

impl HeadingCosts {
    fn new() -> Self {
        Self { cost: [0.0; RAYS], buf: vec![0.0; 2 * RAYS] }
    }

    /// The floor's columns `lf` against place `k`'s rays (replacing the costs).
    fn floor(&mut self, rays: &PlanRays, k: usize, lf: &[f32]) {
        self.cost.fill(0.0);
        self.add(&rays.floor[k * RAYS..(k + 1) * RAYS], lf, 1.0);
    }

    /// The ceiling's columns `lc` (none: nothing) weighed by `wc`, added.
    fn add_ceiling(&mut self, rays: &PlanRays, k: usize, lc: &[f32], wc: f32) {
        if !lc.is_empty() {
            self.add(&rays.ceiling[k * RAYS..(k + 1) * RAYS], lc, wc);
        }
    }

    /// Each column's capped error weighed by `w` (the floor's 1 leaves the sums exactly as
    /// unweighed ones).
    fn add(&mut self, place: &[f32], l: &[f32], w: f32) {
        let step = RAYS / COLUMNS;
        self.buf[..RAYS].copy_from_slice(place);
        self.buf.copy_within(0..RAYS, RAYS);
        // A local array the compiler can keep in registers over all the columns.
        let mut cost = self.cost;
        for (c, &x) in l.iter().enumerate().take(COLUMNS) {
            let row = &self.buf[step * c..step * c + RAYS];
            for (acc, &r) in cost.iter_mut().zip(row) {
                *acc += w * (x - r).abs().min(ROBUST);
            }
        }
        self.cost = cost;
    }

    /// The lowest cost and its heading (the first of equal ones).
    fn best(&self) -> (f32, usize) {
        let mut b = (f32::INFINITY, 0usize);
        for (s, &v) in self.cost.iter().enumerate() {
            if v < b.0 {
                b = (v, s);
            }
        }
        b
    }
}

/// The best-fitting of `candidates` (ceiling heights) for boundaries seen by a camera
/// `camera_height_m` high, over the places of `rays`: the height whose best place and heading
/// costs least, as [`match_layout`] would find it at each height (the first of equal ones).
/// The floor's part of the cost does not depend on the ceiling, so it is summed once per place
/// and heading; a height's search visits the places in order of their floor cost and stops
/// where that alone exceeds the best total so far (the ceiling's part is never negative).
fn best_ceiling(
    rays: &PlanRays,
    boundaries: &Boundaries,
    camera_height_m: f64,
    candidates: &[f64],
    params: &MatchParams,
) -> Option<f64> {
    use rayon::prelude::*;
    let at = |c: f64| boundaries.distances(&Camera { height_m: camera_height_m, ceiling_m: Some(c) });
    let first = at(*candidates.first()?);
    let (lf, _) = log_distances(&first);
    let n = rays.points.len();
    let mut floor = vec![0.0f32; n * RAYS];
    floor.par_chunks_mut(PLACES_PER_TASK * RAYS).enumerate().for_each(|(t, chunk)| {
        let mut costs = HeadingCosts::new();
        for (i, out) in chunk.chunks_mut(RAYS).enumerate() {
            costs.floor(rays, t * PLACES_PER_TASK + i, &lf);
            out.copy_from_slice(&costs.cost);
        }
    });
    let bound: Vec<f32> =
        floor.chunks(RAYS).map(|c| c.iter().copied().fold(f32::INFINITY, f32::min)).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| bound[a].total_cmp(&bound[b]).then(a.cmp(&b)));
    let wc = params.ceiling_weight.max(0.0);
    let ceilings: Vec<Vec<f32>> = candidates
        .iter()
        .map(|&c| {
            Some(log_distances(&at(c)).1).filter(|lc| lc.len() == COLUMNS && wc > 0.0).unwrap_or_default()
        })
        .collect();
    let total = |costs: &mut HeadingCosts, k: usize, lc: &[f32]| {
        costs.cost.copy_from_slice(&floor[k * RAYS..(k + 1) * RAYS]);
        costs.add_ceiling(rays, k, lc, wc);
        costs.best().0
    };
    // A total some height reaches (its best on the places of lowest floor cost): no height's
    // place that does better can have a floor cost above it.
    let mut costs = HeadingCosts::new();
    let mut reach = f32::INFINITY;
    for lc in &ceilings {
        for &k in order.iter().take(CEILING_SEARCH_WARM_PLACES) {
            reach = reach.min(total(&mut costs, k, lc));
        }
    }
    // Per height its best place (the first of equal ones) among the places whose floor cost
    // is at most the lower of `reach` and its own best so far: exact for every height that
    // reaches `reach` or better, and above `reach` (or none) for the others, which cannot win.
    let tops: Vec<(f32, usize)> = ceilings
        .par_iter()
        .map(|lc| {
            let mut costs = HeadingCosts::new();
            let mut top = (f32::INFINITY, usize::MAX);
            for &k in &order {
                if bound[k] > top.0.min(reach) {
                    break;
                }
                let v = total(&mut costs, k, lc);
                if v < top.0 || (v == top.0 && k < top.1) {
                    top = (v, k);
                }
            }
            top
        })
        .collect();
    let mut best: Option<(f64, f64)> = None;
    for ((&c, lc), top) in candidates.iter().zip(&ceilings).zip(tops) {
        let s =
            if top.1 == usize::MAX { f64::NEG_INFINITY } else { fit_score(top.0, cost_terms(lc.len(), wc)) };
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((c, s));
        }
    }
    best.map(|(c, _)| c)
}

/// Per place the best (cost, heading in rays) → per place its score, and the `top` best places
/// at least `min_sep_m` apart.
fn top_poses(
    rays: &PlanRays,
    best: &[(f32, usize)],
    score: impl Fn(f32) -> f64,
    top: usize,
    min_sep_m: f64,
) -> (Vec<f64>, Vec<PoseHypothesis>) {
    let n = best.len();
    let scores: Vec<f64> = best.iter().map(|b| score(b.0)).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| best[a].0.total_cmp(&best[b].0).then(a.cmp(&b)));
    let mut out: Vec<PoseHypothesis> = Vec::new();
    for k in order {
        if out.len() >= top {
            break;
        }
        let p = rays.points[k];
        if out.iter().any(|h| (h.x_m - p[0]).hypot(h.y_m - p[1]) < min_sep_m) {
            continue;
        }
        out.push(PoseHypothesis {
            x_m: p[0],
            y_m: p[1],
            yaw_deg: 360.0 * best[k].1 as f64 / RAYS as f64,
            score: scores[k],
        });
    }
    (scores, out)
}

/// Per column and bin of `logp` (`COLUMNS × bins` log-probabilities), the likelihood match's
/// cost: `ln(p_max / p)` of the distribution blurred by a Gaussian of `blur` bins, capped at
/// `cap`.
fn bin_costs(logp: &[f32], bins: usize, blur: f32, cap: f32) -> Vec<f32> {
    let reach = (3.0 * blur).ceil() as isize;
    let kernel: Vec<f32> = (-reach..=reach)
        .map(|d| if blur > 0.0 { (-0.5 * (d as f32 / blur).powi(2)).exp() } else { 1.0 })
        .collect();
    let mut out = vec![0.0f32; logp.len()];
    let mut p = vec![0.0f32; bins];
    for (col, cost) in logp.chunks(bins).zip(out.chunks_mut(bins)) {
        for b in 0..bins as isize {
            let mut acc = 0.0f32;
            for (k, d) in (-reach..=reach).enumerate() {
                let j = (b + d).clamp(0, bins as isize - 1) as usize;
                acc += kernel[k] * col[j].exp();
            }
            p[b as usize] = acc;
        }
        let max = p.iter().copied().fold(f32::MIN_POSITIVE, f32::max);
        for (c, &q) in cost.iter_mut().zip(&p) {
            *c = (max.ln() - q.max(1e-30).ln()).clamp(0.0, cap);
        }
    }
    out
}

/// Scores every place and heading of `rays` against the network's distribution over elevations
/// (`lik`), for a camera `camera_height_m` above the floor under a ceiling `ceiling_height_m`:
/// each plan ray's distance is the elevation it would be seen at, and a column costs
/// `ln(p_max / p)` of that elevation (capped; [`MatchParams`]), the ceiling's columns weighed by
/// `params.ceiling_weight`. A column whose distribution has two peaks (a picture's lower edge
/// and the floor behind a sofa) costs little at either, and the plan decides between them.
/// Returns what [`match_layout`] does; the score is exp(−mean cost).
pub fn match_likelihood(
    rays: &PlanRays,
    lik: &BinLikelihood,
    camera_height_m: f64,
    ceiling_height_m: f64,
    top: usize,
    params: &MatchParams,
) -> (Vec<f64>, Vec<PoseHypothesis>) {
    let bins = lik.bins.max(1);
    let step = RAYS / COLUMNS;
    let width = std::f32::consts::FRAC_PI_2 / bins as f32;
    let fcost = bin_costs(&lik.floor_logp, bins, params.likelihood_blur, params.likelihood_cap);
    let ccost = bin_costs(&lik.ceiling_logp, bins, params.likelihood_blur, params.likelihood_cap);
    let wc = params.ceiling_weight.max(0.0);
    let up = (ceiling_height_m - camera_height_m).max(0.01) as f32;
    let h = camera_height_m as f32;
    let use_ceiling = wc > 0.0 && lik.ceiling_logp.len() == COLUMNS * bins;
    let bin = |e: f32| ((e / width) as usize).min(bins - 1);
    let n = rays.points.len();
    let mut best = vec![(f32::INFINITY, 0usize); n];
    let (mut fb, mut cb) = (vec![0usize; 2 * RAYS], vec![0usize; 2 * RAYS]);
    for (k, b) in best.iter_mut().enumerate() {
        for r in 0..RAYS {
            let df = rays.floor[k * RAYS + r].exp();
            // Floor bins count up from straight down; ceiling bins up from the horizon.
            fb[r] = bin(std::f32::consts::FRAC_PI_2 - (h / df).atan());
            fb[r + RAYS] = fb[r];
            let dc = rays.ceiling[k * RAYS + r].exp();
            cb[r] = bin((up / dc).atan());
            cb[r + RAYS] = cb[r];
        }
        for s in 0..RAYS {
            let mut cost = 0.0f32;
            for c in 0..COLUMNS {
                cost += fcost[c * bins + fb[s + step * c]];
            }
            if use_ceiling {
                for c in 0..COLUMNS {
                    cost += wc * ccost[c * bins + cb[s + step * c]];
                }
            }
            if cost < b.0 {
                *b = (cost, s);
            }
        }
    }
    let terms = COLUMNS as f64 * if use_ceiling { 1.0 + wc as f64 } else { 1.0 };
    top_poses(rays, &best, |cost| (-(cost as f64 / terms)).exp(), top, params.min_sep_m)
}

/// The per-column boundaries a camera at `pose` would see in `building` (for tests and for the
/// simulator's side of the real-photo check): the exact layout, no network.
pub fn true_boundaries(
    building: &Building,
    origin: Point,
    yaw_rad: f64,
    camera: &Camera,
    ceiling_m: f64,
) -> Boundaries {
    let caster = RayCaster::new(building.plan());
    let mut hits = Vec::new();
    let (mut floor_rad, mut ceiling_rad) = (Vec::with_capacity(COLUMNS), Vec::with_capacity(COLUMNS));
    for c in 0..COLUMNS {
        let bearing = yaw_rad + std::f64::consts::TAU * c as f64 / COLUMNS as f64;
        caster.cast(origin, bearing, MAX_RANGE_M, &mut hits);
        let f = hits.iter().find(|h| h.kind != HitKind::OpenDoor).map_or(MAX_RANGE_M, |h| h.dist_m);
        let u = hits.first().map_or(MAX_RANGE_M, |h| h.dist_m);
        floor_rad.push(-(camera.height_m / f).atan() as f32);
        ceiling_rad.push(((ceiling_m - camera.height_m) / u).atan() as f32);
    }
    Boundaries { floor_rad, ceiling_rad, likelihood: None }
}
