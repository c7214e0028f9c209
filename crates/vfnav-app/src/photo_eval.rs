//! `vfnav photo-eval`: `vfnav localize` on photo-like renders at random places of whole plans,
//! the simulator's stand-in for a real home's photographs (docs/LAYOUT.md, "Whole plans").

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use vfnav_floorplan::Building;
use vfnav_layout::{Camera, PhotoLocalizer, PoseHypothesis};
use vfnav_sim::photo::CameraEffects;

/// What `vfnav photo-eval` renders and how it localizes.
#[derive(Clone, Debug)]
pub struct PhotoEvalOptions {
    /// Photos per plan.
    pub per_plan: usize,
    /// The camera's height above the floor, metres.
    pub camera_height_m: f64,
    /// The range each plan's ceiling is drawn from (uniform), metres.
    pub ceiling_range_m: [f64; 2],
    /// Give the localizer the true ceiling (else it is estimated from the panorama, as
    /// `vfnav localize` does without `--ceiling-m` on a plan without `ceiling_m`).
    pub tell_ceiling: bool,
    /// Furniture density of the scenes (0: a vacant home; 1: the benchmark's furnishing).
    pub furniture_density: f64,
    /// Random camera effects (exposure, white balance, noise, blur, vignetting, a seam) and a
    /// tilt of up to this many degrees; `None`: a clean render.
    pub effects_tilt_deg: Option<f32>,
    /// Poses listed besides the best (a hit within 1 m among the best `1 + top` counts for the
    /// top-k recall).
    pub top: usize,
    /// Seed of the scenes, poses and effects.
    pub seed: u64,
    /// A folder for one picture per plan: every photo's place and where it was placed.
    pub png_dir: Option<PathBuf>,
    /// The photos as an ordinary camera takes them in a plan seen from above: the renders (or
    /// the exact layouts) flipped left to right about column 0, so that their bearing turns
    /// clockwise with the columns.
    pub photos_cw: bool,
    /// The match's parameters.
    pub matching: vfnav_layout::MatchParams,
    /// Real photographs' errors ([`real_errors`]): when given, nothing is rendered; each place's
    /// exact boundaries get one photo's per-column errors added, turned by a random number of
    /// columns, and are matched as the network's would be.
    pub real_errors: Vec<ErrorProfile>,
}

/// What the layout network got wrong on one real photo: per output column, predicted less true
/// elevation of the floor and of the ceiling boundary, radians.
#[derive(Clone, Debug, Serialize)]
pub struct ErrorProfile {
    /// The photo's name.
    pub name: String,
    /// Floor boundary errors, one per column.
    pub floor_rad: Vec<f32>,
    /// Ceiling boundary errors, one per column.
    pub ceiling_rad: Vec<f32>,
}

/// `truth` with `profile`'s errors added, the profile's column `c + shift` on column `c`, each
/// boundary kept on its side of the horizon.
pub fn with_errors(
    truth: &vfnav_layout::Boundaries,
    profile: &ErrorProfile,
    shift: usize,
) -> vfnav_layout::Boundaries {
    let n = truth.floor_rad.len();
    let lim = std::f32::consts::FRAC_PI_2 - 0.01;
    let add = |v: &[f32], e: &[f32], floor: bool| -> Vec<f32> {
        (0..n)
            .map(|c| {
                let x = v[c] + e[(c + shift) % e.len().max(1)];
                if floor { x.clamp(-lim, -0.01) } else { x.clamp(0.01, lim) }
            })
            .collect()
    };
    vfnav_layout::Boundaries {
        floor_rad: add(&truth.floor_rad, &profile.floor_rad, true),
        ceiling_rad: add(&truth.ceiling_rad, &profile.ceiling_rad, false),
        likelihood: None,
    }
}

impl Default for PhotoEvalOptions {
    fn default() -> Self {
        Self {
            per_plan: 8,
            camera_height_m: 1.435,
            ceiling_range_m: [2.2, 2.6],
            tell_ceiling: false,
            furniture_density: 0.0,
            effects_tilt_deg: Some(2.0),
            top: 4,
            seed: 0,
            png_dir: None,
            photos_cw: true,
            matching: vfnav_layout::MatchParams::default(),
            real_errors: Vec::new(),
        }
    }
}

impl PhotoEvalOptions {
    /// One line naming the first option out of range.
    pub fn validate(&self) -> anyhow::Result<()> {
        let [lo, hi] = self.ceiling_range_m;
        if self.per_plan == 0 {
            bail!("--per-plan 0: give at least one photo per plan");
        }
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo > 0.0) {
            bail!("--ceiling-range {lo},{hi}: give LO,HI with 0 < LO ≤ HI");
        }
        if !(self.camera_height_m.is_finite()
            && self.camera_height_m > 0.0
            && self.camera_height_m < lo - 0.05)
        {
            bail!(
                "--camera-height-m {}: give a height above 0 and at least 0.05 m below the lowest ceiling ({lo} m)",
                self.camera_height_m
            );
        }
        if !(self.furniture_density.is_finite() && (0.0..=4.0).contains(&self.furniture_density)) {
            bail!("--furniture-density {}: give a density of 0 to 4", self.furniture_density);
        }
        if let Some(t) = self.effects_tilt_deg
            && !(t.is_finite() && (0.0..=10.0).contains(&t))
        {
            bail!("--tilt-deg {t}: give a tilt of 0 to 10 degrees");
        }
        self.matching.validate()?;
        Ok(())
    }
}

/// One photo of `vfnav photo-eval`.
#[derive(Clone, Debug, Serialize)]
pub struct PhotoEvalRow {
    /// The plan's name.
    pub plan: String,
    /// The photo's index in its plan.
    pub index: usize,
    /// Where the photo was taken: x, y (metres) and the heading of column 0 (degrees).
    pub truth: [f64; 3],
    /// The plan's ceiling, metres.
    pub ceiling_m: f64,
    /// The ceiling the localizer used (given or estimated), metres.
    pub ceiling_used_m: f64,
    /// The best pose and the next ones.
    pub poses: Vec<PoseHypothesis>,
    /// Distance of the best pose from the truth, metres.
    pub error_m: f64,
    /// Heading error of the best pose, degrees.
    pub yaw_error_deg: f64,
    /// Whether the best pose is in the photo's room.
    pub same_room: bool,
    /// Rank (1 = best) of the first listed pose within 1 m of the truth, if any.
    pub hit_rank: Option<usize>,
    /// The share of the plan's places within 1 m of the truth (a random place's chance).
    pub chance_1m: f64,
    /// Whether the match took the columns clockwise.
    pub clockwise: bool,
}

/// The figures over a set of rows.
#[derive(Clone, Debug, Serialize)]
pub struct PhotoEvalSummary {
    /// Photos.
    pub photos: usize,
    /// Share of photos whose best pose is within 0.5 m.
    pub recall_0_5m: f64,
    /// Within 1 m.
    pub recall_1m: f64,
    /// Within 1 m and 30° of heading.
    pub recall_1m_30deg: f64,
    /// Share with one of the listed poses within 1 m.
    pub recall_1m_top: f64,
    /// Share whose best pose is in the photo's room.
    pub same_room: f64,
    /// Median position error, metres.
    pub median_error_m: f64,
    /// Mean chance of a random place to be within 1 m.
    pub chance_1m: f64,
}

/// The figures of `rows`.
pub fn summarize(rows: &[PhotoEvalRow]) -> PhotoEvalSummary {
    let n = rows.len().max(1) as f64;
    let share = |f: &dyn Fn(&PhotoEvalRow) -> bool| rows.iter().filter(|r| f(r)).count() as f64 / n;
    PhotoEvalSummary {
        photos: rows.len(),
        recall_0_5m: share(&|r| r.error_m <= 0.5),
        recall_1m: share(&|r| r.error_m <= 1.0),
        recall_1m_30deg: share(&|r| r.error_m <= 1.0 && r.yaw_error_deg <= 30.0),
        recall_1m_top: share(&|r| r.hit_rank.is_some()),
        same_room: share(&|r| r.same_room),
        median_error_m: crate::photo_cmds::median(rows.iter().map(|r| r.error_m).collect()),
        chance_1m: rows.iter().map(|r| r.chance_1m).sum::<f64>() / n,
    }
}

/// The photos' random places: uniform over the free cells of the furnished scene (where a robot
/// or a tripod stands) and within each cell, each with a uniform heading.
fn random_poses(world: &vfnav_sim::World, n: usize, rng: &mut ChaCha8Rng) -> anyhow::Result<Vec<[f64; 3]>> {
    let nav = world.nav();
    let spec = *nav.spec();
    let free: Vec<usize> = nav
        .free_cells()
        .iter()
        .enumerate()
        .filter(|(k, f)| {
            **f && world.building().room_at(spec.center(spec.cell(*k).0, spec.cell(*k).1)).is_some()
        })
        .map(|(k, _)| k)
        .collect();
    if free.is_empty() {
        bail!("no free place to stand in {}", world.scene().plan.name);
    }
    Ok((0..n)
        .map(|_| {
            let (i, j) = spec.cell(free[rng.random_range(0..free.len())]);
            let c = spec.center(i, j);
            // Anywhere in the cell, not only at its centre (the match's places are cell centres).
            let h = 0.5 * spec.res;
            let p = [c[0] + rng.random_range(-h..h), c[1] + rng.random_range(-h..h)];
            let p = if nav.is_free(p) && world.building().room_at(p).is_some() { p } else { c };
            [p[0], p[1], rng.random_range(0.0..std::f64::consts::TAU)]
        })
        .collect())
}

/// `img` flipped left to right about its column 0 (column `c` becomes column `(W − c) mod W`).
pub fn flip_columns(img: &mut vfnav_core::Image) {
    let (w, h) = (img.width, img.height);
    let src = img.data.clone();
    for v in 0..h {
        for c in 0..w {
            let from = (w - c) % w.max(1);
            let (d, s) = ((v * w + c) * 3, (v * w + from) * 3);
            img.data[d..d + 3].copy_from_slice(&src[s..s + 3]);
        }
    }
}

/// Colour of a photo placed within 1 m of where it was taken.
pub const PLACED: [u8; 3] = [20, 160, 60];
/// Colour of a photo placed farther off.
pub const MISPLACED: [u8; 3] = [220, 30, 30];

/// A plan with every photo of `rows`: where it was taken (a black disc with its heading) and a
/// line to where it was placed, green within 1 m, red farther.
fn places_picture(building: &Building, rows: &[PhotoEvalRow]) -> image::RgbImage {
    let mut c = vfnav_floorplan::draw_building(building, 40.0);
    for r in rows {
        let (p, best) = ([r.truth[0], r.truth[1]], &r.poses[0]);
        let col = if r.error_m <= 1.0 { PLACED } else { MISPLACED };
        c.line(p, [best.x_m, best.y_m], 2.0, col);
        c.disc([best.x_m, best.y_m], 4.0, col);
        let yaw = r.truth[2].to_radians();
        c.line(p, [p[0] + 0.4 * yaw.cos(), p[1] + 0.4 * yaw.sin()], 2.0, vfnav_floorplan::palette::TRUTH);
        c.disc(p, 4.0, vfnav_floorplan::palette::TRUTH);
    }
    let legend = [
        (
            "where a photo was taken, and the heading of its column 0".to_string(),
            vfnav_floorplan::palette::TRUTH,
        ),
        ("placed within 1 m: the line to where".to_string(), PLACED),
        ("placed farther off".to_string(), MISPLACED),
    ];
    vfnav_eval::plot::with_legend(c.image(), &legend)
}

/// `vfnav photo-eval`: `opts.per_plan` photo-like renders in each plan of `plans`, each
/// localized in its whole plan by `loc`.
pub fn photo_eval(
    plans: &[PathBuf],
    loc: &PhotoLocalizer,
    opts: &PhotoEvalOptions,
    out: Option<&Path>,
) -> anyhow::Result<(Vec<PhotoEvalRow>, PhotoEvalSummary)> {
    opts.validate()?;
    if let Some(o) = out {
        vfnav_eval::ensure_parent(o)?;
    }
    let plans = vfnav_eval::collect_plans(plans)?;
    if let Some(d) = &opts.png_dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let bar = ProgressBar::new((plans.len() * opts.per_plan) as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} photos ({eta} left) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    for (p, plan) in plans.iter().enumerate() {
        bar.set_message(plan.name.clone());
        let seed = opts.seed.wrapping_mul(1_000_003).wrapping_add(p as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5048_4556_414c_0001);
        let [lo, hi] = opts.ceiling_range_m;
        let ceiling = if hi > lo { rng.random_range(lo..hi) } else { lo };
        let furnish = vfnav_sim::FurnishParams { density: opts.furniture_density, ..Default::default() };
        let scene =
            vfnav_sim::furnish(plan, &furnish, seed).with_context(|| format!("furnishing {}", plan.name))?;
        let world = vfnav_sim::World::from_scene(scene.clone())?;
        // The building and its rays, once for all the plan's photos.
        let prepared = loc.prepare(plan).with_context(|| format!("preparing {}", plan.name))?;
        let building = prepared.building();
        let scene = vfnav_sim::photo::realistic_scene(&scene, seed);
        let cam_sim = vfnav_sim::CameraParams {
            height_m: opts.camera_height_m,
            wall_height_m: ceiling,
            door_height_m: (ceiling - 0.1).min(2.1),
            window_m: [0.8, (ceiling - 0.3).min(2.1)],
            projection: vfnav_sim::Projection::Equirect { vfov_deg: 180.0 },
            ..vfnav_sim::CameraParams::default()
        };
        let renderer = vfnav_sim::Renderer::for_building(&scene, building, cam_sim)
            .with_realism(vfnav_sim::photo::realism(building, seed));
        let cam = Camera { height_m: opts.camera_height_m, ceiling_m: opts.tell_ceiling.then_some(ceiling) };
        let cam_exact = Camera { height_m: opts.camera_height_m, ceiling_m: Some(ceiling) };
        let rays = prepared.rays();
        for (k, pose) in random_poses(&world, opts.per_plan, &mut rng)?.into_iter().enumerate() {
            // The poses, the ceiling used and the column order: without rendering the plan's
            // rays are matched here, rendering `loc` does it.
            let (poses, ceiling_used_m, clockwise) = if !opts.real_errors.is_empty() {
                let profile = &opts.real_errors[rng.random_range(0..opts.real_errors.len())];
                let shift = rng.random_range(0..vfnav_layout::COLUMNS);
                let truth =
                    vfnav_layout::true_boundaries(building, [pose[0], pose[1]], pose[2], &cam_exact, ceiling);
                let boundaries = with_errors(&truth, profile, shift);
                let boundaries = if opts.photos_cw { boundaries.mirrored() } else { boundaries };
                let (_, poses, distances, clockwise) = vfnav_layout::locate_either(
                    building,
                    rays,
                    &boundaries,
                    &cam,
                    opts.top + 1,
                    &opts.matching,
                );
                (poses, distances.ceiling_height_m, clockwise)
            } else {
                let (w, h) = (1024, 512);
                let mut img = vfnav_core::Image::new(w, h);
                renderer.panorama(vfnav_sim::Pose { x: pose[0], y: pose[1], yaw: pose[2] }, w, h, &mut img);
                if let Some(t) = opts.effects_tilt_deg {
                    CameraEffects::random(&mut rng, w, t).apply(&mut img, 180.0);
                }
                if opts.photos_cw {
                    flip_columns(&mut img);
                }
                let fix = loc
                    .localize_detailed_prepared(&prepared, &img, &cam, opts.top + 1)
                    .with_context(|| format!("localizing photo {k} of {}", plan.name))?;
                (fix.poses, fix.distances.ceiling_height_m, fix.clockwise)
            };
            let Some(best) = poses.first().copied() else {
                bail!("plan {} has no place to stand", plan.name)
            };
            let dist = |h: &PoseHypothesis| (h.x_m - pose[0]).hypot(h.y_m - pose[1]);
            let yaw_err = ((best.yaw_deg - pose[2].to_degrees() + 540.0).rem_euclid(360.0) - 180.0).abs();
            let near = rays.points.iter().filter(|q| (q[0] - pose[0]).hypot(q[1] - pose[1]) <= 1.0).count();
            let room = building.room_at([best.x_m, best.y_m]);
            rows.push(PhotoEvalRow {
                plan: plan.name.clone(),
                index: k,
                truth: [pose[0], pose[1], pose[2].to_degrees()],
                ceiling_m: ceiling,
                ceiling_used_m,
                error_m: dist(&best),
                yaw_error_deg: yaw_err,
                same_room: room.is_some() && room == building.room_at([pose[0], pose[1]]),
                hit_rank: poses.iter().position(|h| dist(h) <= 1.0).map(|r| r + 1),
                chance_1m: near as f64 / rays.points.len().max(1) as f64,
                clockwise,
                poses,
            });
            bar.inc(1);
        }
        if let Some(d) = &opts.png_dir {
            let path = d.join(format!("{}.png", plan.name));
            let start = rows.len() - opts.per_plan;
            places_picture(building, &rows[start..])
                .save(&path)
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    bar.finish_and_clear();
    let summary = summarize(&rows);
    if let Some(o) = out {
        let doc = serde_json::json!({
            "options": {
                "per_plan": opts.per_plan,
                "camera_height_m": opts.camera_height_m,
                "ceiling_range_m": opts.ceiling_range_m,
                "tell_ceiling": opts.tell_ceiling,
                "furniture_density": opts.furniture_density,
                "effects_tilt_deg": opts.effects_tilt_deg,
                "top": opts.top,
                "seed": opts.seed,
                "ceiling_weight": opts.matching.ceiling_weight,
                "ceiling_search_steps": opts.matching.ceiling_search_steps,
                "ceiling_search_m": opts.matching.ceiling_search_m,
                "refine": opts.matching.refine,
                "columns": format!("{:?}", opts.matching.columns),
                "photos_cw": opts.photos_cw,
            },
            "photos": rows,
            "summary": summary,
        });
        vfnav_eval::write_atomic(o, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    }
    Ok((rows, summary))
}
