//! `vfnav localize` (where in a plan a panorama was taken) and `vfnav real-rooms` (the layout
//! network on real photographs of single rooms, beside the simulator's render of the same rooms).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use vfnav_descriptor::cache::default_cache_dir;
use vfnav_floorplan::{Building, BuildingParams, Door, FloorPlan, Point, Wall, draw_building, palette};
use vfnav_layout::{
    Camera, LayoutModel, PhotoFix, PhotoLocalizer, PoseHypothesis, read_panorama, true_boundaries,
};

/// The layout model of a models folder.
pub fn layout_model(models: &Path) -> anyhow::Result<LayoutModel> {
    let path = models.join("layout.pt");
    Ok(LayoutModel::load(&path)?)
}

/// The camera of a `localize` call: the user's height, and the ceiling from the user, else the
/// plan's `ceiling_m`, else estimated from the panorama.
fn camera(height_m: f64, ceiling_m: Option<f64>, plan: &FloorPlan) -> anyhow::Result<Camera> {
    let c = Camera { height_m, ceiling_m: ceiling_m.or(plan.ceiling_m) };
    c.validate()?;
    Ok(c)
}

/// `vfnav localize`'s JSON: the best pose's fields and `top`, the next-best ones.
#[derive(Debug, Serialize)]
struct LocalizeJson {
    x_m: f64,
    y_m: f64,
    yaw_deg: f64,
    score: f64,
    top: Vec<PoseHypothesis>,
}

/// `vfnav localize`.
#[allow(clippy::too_many_arguments)]
pub fn localize(
    plan_path: &Path,
    image_path: &Path,
    height_m: f64,
    ceiling_m: Option<f64>,
    top: usize,
    png: Option<&Path>,
    json: bool,
    matching: vfnav_layout::MatchParams,
    models: &Path,
) -> anyhow::Result<()> {
    let plan = vfnav_eval::read_plan(plan_path)?;
    let cam = camera(height_m, ceiling_m, &plan)?;
    let image = read_panorama(image_path)?;
    if let Some(p) = png {
        vfnav_eval::ensure_parent(p)?;
    }
    vfnav_models::set_threads(1);
    let loc = PhotoLocalizer::new(layout_model(models)?, Some(default_cache_dir())).with_params(matching);
    let fix = loc
        .localize_detailed(&plan, &image, &cam, top + 1)
        .with_context(|| format!("localizing {}", image_path.display()))?;
    let Some(best) = fix.poses.first().copied() else { bail!("plan {} has no place to stand", plan.name) };
    if let Some(p) = png {
        heat_picture(&plan, &fix)?.save(p).with_context(|| format!("writing {}", p.display()))?;
    }
    let rest: Vec<PoseHypothesis> = fix.poses[1..].to_vec();
    if json {
        let out = LocalizeJson {
            x_m: best.x_m,
            y_m: best.y_m,
            yaw_deg: best.yaw_deg,
            score: best.score,
            top: rest,
        };
        println!("{}", serde_json::to_string(&out)?);
    } else {
        let line = |h: &PoseHypothesis| {
            format!("x_m {:.2}  y_m {:.2}  yaw_deg {:.1}  score {:.3}", h.x_m, h.y_m, h.yaw_deg, h.score)
        };
        println!("best: {}", line(&best));
        for (k, h) in rest.iter().enumerate() {
            println!("{:>4}: {}", k + 2, line(h));
        }
        println!(
            "ceiling {:.2} m ({})",
            fix.distances.ceiling_height_m,
            match (ceiling_m, plan.ceiling_m) {
                (Some(_), _) => "given",
                (None, Some(_)) => "the plan's",
                (None, None) => "not given: the best fit of 2.2–3.2 m",
            }
        );
        println!(
            "bearing {} with the columns{}",
            if fix.clockwise { "clockwise" } else { "counter-clockwise" },
            if loc_either(&loc) { " (the better fit of both)" } else { "" }
        );
        if let Some(p) = png {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `vfnav train-layout --average-of CKPT,CKPT,... --out MODEL`: the members' mean written as one
/// model, its median boundary errors on the validation houses measured and put in its sidecar.
pub fn average_layout(members: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    vfnav_models::set_threads(1);
    vfnav_layout::train::export_average(members, out)?;
    let model = LayoutModel::load(out)?;
    let (f, c) =
        vfnav_layout::train::validation_errors(&model, &vfnav_layout::train::TrainConfig::default())?;
    let side = vfnav_layout::sidecar(out);
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&side)?)?;
    doc["extra"] = serde_json::json!({ "validation_median_deg": { "floor": f, "ceiling": c } });
    std::fs::write(&side, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("writing {}", side.display()))?;
    println!(
        "wrote {} (the mean of {} runs); validation (8 unseen houses, 128 panoramas): median floor boundary error {f:.2}°, ceiling {c:.2}°",
        out.display(),
        members.len()
    );
    Ok(())
}

/// What `vfnav bench localize` measures with.
#[derive(Clone, Debug)]
pub struct BenchLocalize {
    /// The camera's height, metres.
    pub camera_height_m: f64,
    /// The ceiling's, if given.
    pub ceiling_m: Option<f64>,
    /// The match's parameters.
    pub matching: vfnav_layout::MatchParams,
    /// Localizations timed.
    pub repeats: usize,
    /// One JSON line.
    pub json: bool,
}

/// `vfnav bench localize`: the plan prepared once (its rays read from the cache, or cast and
/// stored on a first call), then the photo localized `repeats` times in it, the median time of
/// one localization (the network and the match) and of the network alone.
pub fn bench_localize(
    plan_path: &Path,
    image_path: &Path,
    a: &BenchLocalize,
    models: &Path,
) -> anyhow::Result<()> {
    use std::time::Instant;
    if a.repeats == 0 {
        bail!("--repeats must be 1 or more");
    }
    let plan = vfnav_eval::read_plan(plan_path)?;
    let cam = camera(a.camera_height_m, a.ceiling_m, &plan)?;
    let image = read_panorama(image_path)?;
    vfnav_models::set_threads(1);
    let loc = PhotoLocalizer::new(layout_model(models)?, Some(default_cache_dir())).with_params(a.matching);
    let t = Instant::now();
    let prepared = loc.prepare(&plan)?;
    let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
    let (mut total, mut network) = (Vec::new(), Vec::new());
    let mut best = None;
    for _ in 0..a.repeats {
        let t = Instant::now();
        let poses = loc.localize_prepared(&prepared, &image, &cam, 5)?;
        total.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        loc.model().predict(&image)?;
        network.push(t.elapsed().as_secs_f64() * 1e3);
        best = poses.first().copied();
    }
    let (total_ms, network_ms) = (median(total), median(network));
    let places = prepared.rays().points.len();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "plan": plan.name, "places": places, "threads": rayon::current_num_threads(),
                "prepare_ms": prepare_ms, "localize_ms": total_ms, "network_ms": network_ms,
                "best": best,
            })
        );
    } else {
        println!("{}: {places} places, {} threads", plan.name, rayon::current_num_threads());
        println!("prepare (rays from the cache or cast)  {prepare_ms:8.1} ms");
        println!("localize (median of {})                 {total_ms:8.1} ms", a.repeats);
        println!("  of it the network                    {network_ms:8.1} ms");
    }
    Ok(())
}

fn loc_either(loc: &PhotoLocalizer) -> bool {
    loc.params().columns == vfnav_layout::ColumnOrder::Either
}

/// The score map's maximum over headings on the plan, the best pose (red, with its heading) and
/// the next ones (orange), a legend and a scale bar.
fn heat_picture(plan: &FloorPlan, fix: &PhotoFix) -> anyhow::Result<image::RgbImage> {
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let mut c = draw_building(&building, 40.0);
    let spec = *building.spec();
    let mut values = vec![0.0f32; spec.len()];
    for (p, s) in fix.rays.points.iter().zip(&fix.scores) {
        if let Some((i, j)) = spec.locate(*p) {
            values[spec.index(i, j)] = *s as f32;
        }
    }
    c.heatmap(&spec, &values, 0.7);
    for (k, h) in fix.poses.iter().enumerate().rev() {
        let col = if k == 0 { palette::ESTIMATE } else { palette::DOOR };
        let p = [h.x_m, h.y_m];
        c.disc(p, if k == 0 { 7.0 } else { 5.0 }, col);
        let yaw = h.yaw_deg.to_radians();
        c.line(p, [p[0] + 0.6 * yaw.cos(), p[1] + 0.6 * yaw.sin()], 2.0, col);
    }
    let legend = [
        ("fit of the layout, best heading (dark: poor, yellow: best)".to_string(), [230, 160, 0]),
        ("best pose and its heading".to_string(), palette::ESTIMATE),
        ("next-best poses".to_string(), palette::DOOR),
    ];
    Ok(vfnav_eval::plot::with_legend(c.image(), &legend))
}

/// One photo of a real-rooms folder (its JSON).
#[derive(Clone, Debug, Deserialize)]
struct RealRoom {
    image: String,
    camera_height_m: f64,
    room_height_m: f64,
    floor_polygon_m: Vec<[f64; 2]>,
    camera_m: [f64; 2],
}

/// A one-room plan whose wall faces are the outline `poly` (walls of 0.1 m outside it).
pub fn room_plan(name: &str, poly: &[Point]) -> anyhow::Result<FloorPlan> {
    if poly.len() < 3 {
        bail!("a room outline needs at least 3 corners, got {}", poly.len());
    }
    let area: f64 = (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0;
    let t = 0.1;
    // Offset each edge outwards by half the thickness; corners where neighbouring offset lines meet.
    let n = poly.len();
    let outward = |i: usize| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy).max(1e-9);
        let s = if area > 0.0 { 1.0 } else { -1.0 };
        [s * dy / l * t / 2.0, -s * dx / l * t / 2.0]
    };
    let corner = |i: usize| -> Point {
        // Corner i joins edge i−1 and edge i.
        let (pa, pb) = ((i + n - 1) % n, i);
        let (oa, ob) = (outward(pa), outward(pb));
        let a0 = [poly[pa][0] + oa[0], poly[pa][1] + oa[1]];
        let da = [poly[i][0] - poly[pa][0], poly[i][1] - poly[pa][1]];
        let b0 = [poly[i][0] + ob[0], poly[i][1] + ob[1]];
        let db = [poly[(i + 1) % n][0] - poly[i][0], poly[(i + 1) % n][1] - poly[i][1]];
        let den = da[0] * db[1] - da[1] * db[0];
        if den.abs() < 1e-9 {
            return b0;
        }
        let s = ((b0[0] - a0[0]) * db[1] - (b0[1] - a0[1]) * db[0]) / den;
        [a0[0] + s * da[0], a0[1] + s * da[1]]
    };
    let corners: Vec<Point> = (0..n).map(corner).collect();
    let walls = (0..n).map(|i| Wall { a: corners[i], b: corners[(i + 1) % n], thickness: t }).collect();
    let plan = FloorPlan {
        name: name.into(),
        walls,
        doors: Vec::<Door>::new(),
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    };
    plan.validate().with_context(|| format!("room outline {name}"))?;
    Ok(plan)
}

/// One row of `vfnav real-rooms`.
#[derive(Clone, Debug, Serialize)]
pub struct RealRoomResult {
    /// The photo's name.
    pub name: String,
    /// Room floor area, m².
    pub area_m2: f64,
    /// Median absolute error of the floor boundary over the columns, degrees.
    pub floor_boundary_deg: f64,
    /// Median absolute error of the ceiling boundary, degrees.
    pub ceiling_boundary_deg: f64,
    /// Median relative error of the distance from the floor boundary (|predicted / true − 1|).
    pub floor_distance_rel: f64,
    /// Whether the floor boundary's distances are read long (> 0) or short (< 0): the median
    /// ratio predicted / true over the columns, less 1 ([`distance_bias`]).
    pub floor_distance_bias: f64,
    /// The same for the ceiling boundary's distances.
    pub ceiling_distance_bias: f64,
    /// Position error of `localize` on the photo inside its room, metres.
    pub photo_error_m: f64,
    /// Heading error on the photo, degrees.
    pub photo_yaw_deg: f64,
    /// The ceiling height estimated from the photo (as `vfnav localize` does when neither the
    /// user nor the plan gives one), metres.
    pub ceiling_estimated_m: f64,
    /// The room's true floor-to-ceiling height, metres.
    pub room_height_m: f64,
    /// Position error of `localize` with the ceiling estimated rather than given, metres.
    pub photo_error_unknown_ceiling_m: f64,
    /// Position error on the simulator's render of the room from the same camera, metres.
    pub sim_error_m: f64,
    /// The median distance from the camera of a random point of the room (chance), metres.
    pub chance_m: f64,
}

/// The median over the columns of predicted / true distance, less 1: +0.2 when the network
/// reads the room a fifth larger than it is, −0.2 a fifth smaller (columns with a distance
/// that is not positive and finite are left out; NaN when none is left).
pub fn distance_bias(predicted: &[f64], truth: &[f64]) -> f64 {
    let ratios = predicted
        .iter()
        .zip(truth)
        .filter(|(p, t)| p.is_finite() && t.is_finite() && **p > 0.0 && **t > 0.0)
        .map(|(p, t)| p / t)
        .collect();
    median(ratios) - 1.0
}

/// The median of `v` (its upper middle for an even count; NaN when empty).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// Which rooms of a real-rooms folder to measure: the homes (a name's part before its first
/// `_`) are sorted, and those at odd places (the 2nd, 4th, …) are validation, the others the
/// benchmark, so no home has rooms on both sides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RoomSet {
    /// Every room.
    All,
    /// The homes at odd places: choose models and settings here.
    Validation,
    /// The others: report only.
    Benchmark,
}

/// The room files of `files` (sorted) that `set` holds.
pub fn select_rooms(files: Vec<PathBuf>, set: RoomSet) -> Vec<PathBuf> {
    let home = |p: &PathBuf| {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        stem.split('_').next().unwrap_or_default().to_string()
    };
    let mut homes: Vec<String> = files.iter().map(home).collect();
    homes.sort();
    homes.dedup();
    files
        .into_iter()
        .filter(|f| {
            let odd = homes.binary_search(&home(f)).is_ok_and(|i| i % 2 == 1);
            match set {
                RoomSet::All => true,
                RoomSet::Validation => odd,
                RoomSet::Benchmark => !odd,
            }
        })
        .collect()
}

/// What `vfnav real-rooms` measures besides its folder.
#[derive(Clone, Debug)]
pub struct RealRoomsOptions {
    /// A folder for one picture per room.
    pub png_dir: Option<PathBuf>,
    /// Which rooms.
    pub set: RoomSet,
    /// The match's parameters (the ceiling's weight, the likelihood match).
    pub matching: vfnav_layout::MatchParams,
}

impl Default for RealRoomsOptions {
    fn default() -> Self {
        Self {
            png_dir: None,
            set: RoomSet::All,
            // The real-rooms labels are drawn y down: their photos turn counter-clockwise.
            matching: vfnav_layout::MatchParams {
                columns: vfnav_layout::ColumnOrder::Ccw,
                ..Default::default()
            },
        }
    }
}

/// One room of a real-rooms folder, read.
struct LoadedRoom {
    name: String,
    room: RealRoom,
    plan: FloorPlan,
    building: Building,
    cam: Camera,
    photo: vfnav_core::Image,
}

fn load_room(dir: &Path, f: &Path) -> anyhow::Result<LoadedRoom> {
    let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let text = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
    let room: RealRoom =
        serde_json::from_str(&text).with_context(|| format!("{}: not a room file", f.display()))?;
    let plan = room_plan(&name, &room.floor_polygon_m)?;
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let cam = Camera { height_m: room.camera_height_m, ceiling_m: Some(room.room_height_m) };
    cam.validate().with_context(|| format!("{}", f.display()))?;
    let photo = read_panorama(&dir.join(&room.image))?;
    Ok(LoadedRoom { name, room, plan, building, cam, photo })
}

/// The room files of a real-rooms folder, sorted, of `set`.
fn room_files(dir: &Path, set: RoomSet) -> anyhow::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{} holds no NAME.json room files", dir.display());
    }
    let files = select_rooms(files, set);
    if files.is_empty() {
        bail!("{} holds no room of the {set:?} set (docs/LAYOUT.md)", dir.display());
    }
    Ok(files)
}

/// What the layout network of `loc` gets wrong on each real photo of `dir` (of `set`): per
/// column, its boundaries less the true ones (the photos look along +90° at column 0).
pub fn real_error_profiles(
    dir: &Path,
    set: RoomSet,
    loc: &PhotoLocalizer,
) -> anyhow::Result<Vec<crate::photo_eval::ErrorProfile>> {
    let mut out = Vec::new();
    for f in room_files(dir, set)? {
        let r = load_room(dir, &f)?;
        let truth = true_boundaries(
            &r.building,
            r.room.camera_m,
            std::f64::consts::FRAC_PI_2,
            &r.cam,
            r.room.room_height_m,
        );
        let pred = loc.model().predict(&r.photo)?;
        let diff = |p: &[f32], t: &[f32]| p.iter().zip(t).map(|(p, t)| p - t).collect();
        out.push(crate::photo_eval::ErrorProfile {
            name: r.name,
            floor_rad: diff(&pred.floor_rad, &truth.floor_rad),
            ceiling_rad: diff(&pred.ceiling_rad, &truth.ceiling_rad),
        });
    }
    Ok(out)
}

/// `vfnav real-rooms DIR`: every `NAME.json` with its photo (of `opts.set`), as documented in
/// docs/LAYOUT.md.
pub fn real_rooms(
    dir: &Path,
    models: &Path,
    out: Option<&Path>,
    opts: &RealRoomsOptions,
) -> anyhow::Result<Vec<RealRoomResult>> {
    let (png_dir, set) = (opts.png_dir.as_deref(), opts.set);
    let m = &opts.matching;
    if !(m.ceiling_weight.is_finite() && m.ceiling_weight >= 0.0) {
        bail!("--ceiling-weight {}: give a weight of 0 or more", m.ceiling_weight);
    }
    if !(m.likelihood_cap.is_finite() && m.likelihood_cap > 0.0) {
        bail!("--likelihood-cap {}: give a cost above 0", m.likelihood_cap);
    }
    if !(m.likelihood_blur.is_finite() && (0.0..=16.0).contains(&m.likelihood_blur)) {
        bail!("--likelihood-blur {}: give a blur of 0 to 16 bins", m.likelihood_blur);
    }
    if m.ceiling_search_steps > 100 {
        bail!("--ceiling-search-steps {}: give at most 100 heights", m.ceiling_search_steps);
    }
    m.validate()?;
    let files = room_files(dir, set)?;
    if let Some(o) = out {
        vfnav_eval::ensure_parent(o)?;
    }
    if let Some(d) = png_dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    vfnav_models::set_threads(1);
    let params = opts.matching;
    let loc = PhotoLocalizer::new(layout_model(models)?, None).with_params(params);
    let mut rows = Vec::new();
    for f in &files {
        let LoadedRoom { name, room, plan, building, cam, photo } = load_room(dir, f)?;
        // The photos look along +90° at column 0 (docs/LAYOUT.md).
        let yaw = std::f64::consts::FRAC_PI_2;
        let truth = true_boundaries(&building, room.camera_m, yaw, &cam, room.room_height_m);
        let fix = loc.localize_detailed(&plan, &photo, &cam, 1)?;
        // As `vfnav localize` does without `--ceiling-m` on a plan without one.
        let unknown = Camera { ceiling_m: None, ..cam };
        let fix_unknown = loc.localize_detailed(&plan, &photo, &unknown, 1)?;
        let err = |pred: &[f32], tru: &[f32]| {
            median(pred.iter().zip(tru).map(|(p, t)| ((p - t) as f64).abs().to_degrees()).collect())
        };
        let true_d = truth.distances(&cam);
        let rel = median(
            fix.distances.floor_m.iter().zip(&true_d.floor_m).map(|(p, t)| (p / t - 1.0).abs()).collect(),
        );
        let pos_err = |h: &PoseHypothesis| (h.x_m - room.camera_m[0]).hypot(h.y_m - room.camera_m[1]);
        let yaw_err = |h: &PoseHypothesis| ((h.yaw_deg - 90.0 + 540.0).rem_euclid(360.0) - 180.0).abs();
        let best = fix.poses[0];
        // The simulator's render of the room (photo-like look) from the same camera.
        let scene =
            vfnav_sim::furnish(&plan, &vfnav_sim::FurnishParams { density: 0.0, ..Default::default() }, 0)?;
        let scene = vfnav_sim::photo::realistic_scene(&scene, 0);
        let cam_sim = vfnav_sim::CameraParams {
            height_m: room.camera_height_m,
            wall_height_m: room.room_height_m,
            door_height_m: (room.room_height_m - 0.1).min(2.1),
            projection: vfnav_sim::Projection::Equirect { vfov_deg: 180.0 },
            ..vfnav_sim::CameraParams::default()
        };
        let r = vfnav_sim::Renderer::for_building(&scene, &building, cam_sim)
            .with_realism(vfnav_sim::photo::realism(&building, 0));
        let mut sim = vfnav_core::Image::new(512, 256);
        r.panorama(vfnav_sim::Pose { x: room.camera_m[0], y: room.camera_m[1], yaw }, 512, 256, &mut sim);
        let sim_fix = loc.localize_detailed(&plan, &sim, &cam, 1)?;
        if let Some(d) = png_dir {
            let sim_truth = true_boundaries(&building, room.camera_m, yaw, &cam, room.room_height_m);
            let pic = boundary_picture(&[
                (&photo, &truth, Some(&fix.boundaries)),
                (&sim, &sim_truth, Some(&sim_fix.boundaries)),
            ]);
            let path = d.join(format!("{name}.png"));
            pic.save(&path).with_context(|| format!("writing {}", path.display()))?;
        }
        let chance = median(
            fix.rays
                .points
                .iter()
                .map(|p| (p[0] - room.camera_m[0]).hypot(p[1] - room.camera_m[1]))
                .collect(),
        );
        rows.push(RealRoomResult {
            name,
            area_m2: building.interior_area_m2(),
            floor_boundary_deg: err(&fix.boundaries.floor_rad, &truth.floor_rad),
            ceiling_boundary_deg: err(&fix.boundaries.ceiling_rad, &truth.ceiling_rad),
            floor_distance_rel: rel,
            floor_distance_bias: distance_bias(&fix.distances.floor_m, &true_d.floor_m),
            ceiling_distance_bias: distance_bias(&fix.distances.ceiling_m, &true_d.ceiling_m),
            photo_error_m: pos_err(&best),
            photo_yaw_deg: yaw_err(&best),
            ceiling_estimated_m: fix_unknown.distances.ceiling_height_m,
            room_height_m: room.room_height_m,
            photo_error_unknown_ceiling_m: pos_err(&fix_unknown.poses[0]),
            sim_error_m: pos_err(&sim_fix.poses[0]),
            chance_m: chance,
        });
    }
    if let Some(o) = out {
        let summary = summarize(&rows);
        let doc = serde_json::json!({ "rooms": rows, "median": summary });
        vfnav_eval::write_atomic(o, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    }
    Ok(rows)
}

/// `vfnav train-layout --examples DIR`: `n` training panoramas, four to a picture, with their
/// labels drawn.
pub fn layout_examples(dir: &Path, cfg: &vfnav_layout::train::TrainConfig, n: usize) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let ex = vfnav_layout::train::examples(cfg, n)?;
    for (k, group) in ex.chunks(4).enumerate() {
        let rows: Vec<_> = group.iter().map(|(img, b)| (img, b, None)).collect();
        let path = dir.join(format!("examples-{k}.png"));
        boundary_picture(&rows).save(&path).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Panoramas (resampled to 512 × 256) one above the other, each with its true boundaries (green)
/// and the network's (red) drawn per output column, and a legend.
fn boundary_picture(
    rows: &[(&vfnav_core::Image, &vfnav_layout::Boundaries, Option<&vfnav_layout::Boundaries>)],
) -> image::RgbImage {
    let (w, h) = (512u32, 256u32);
    let mut pic = image::RgbImage::new(w, h * rows.len() as u32);
    for (k, (img, truth, pred)) in rows.iter().enumerate() {
        let r = vfnav_layout::resample(img, w as usize, h as usize);
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                pic.put_pixel(x, k as u32 * h + y, image::Rgb([r.data[i], r.data[i + 1], r.data[i + 2]]));
            }
        }
        let row_of =
            |e: f32| ((0.5 - e as f64 / std::f64::consts::PI) * h as f64).clamp(0.0, h as f64 - 1.0) as u32;
        let cols = truth.floor_rad.len();
        for (b, col) in std::iter::once((*truth, [0u8, 220, 0])).chain(pred.map(|p| (p, [255, 30, 30]))) {
            for c in 0..cols {
                for e in [b.floor_rad[c], b.ceiling_rad[c]] {
                    let y = k as u32 * h + row_of(e);
                    let x0 = (c as u32 * w) / cols as u32;
                    for x in x0..(x0 + w / cols as u32).min(w) {
                        for dy in 0..2 {
                            pic.put_pixel(x, (y + dy).min(pic.height() - 1), image::Rgb(col));
                        }
                    }
                }
            }
        }
    }
    let mut legend = vec![("true floor and ceiling boundaries".to_string(), [0, 220, 0])];
    if rows.iter().any(|r| r.2.is_some()) {
        legend.push(("the layout network's".to_string(), [255, 30, 30]));
    }
    vfnav_eval::plot::with_legend(&pic, &legend)
}

/// Medians over the rooms of every column of [`RealRoomResult`] and the share of photos within
/// 0.5 and 1 m.
pub fn summarize(rows: &[RealRoomResult]) -> serde_json::Value {
    let m = |f: &dyn Fn(&RealRoomResult) -> f64| median(rows.iter().map(f).collect());
    let within =
        |d: f64| rows.iter().filter(|r| r.photo_error_m <= d).count() as f64 / rows.len().max(1) as f64;
    serde_json::json!({
        "rooms": rows.len(),
        "floor_boundary_deg": m(&|r| r.floor_boundary_deg),
        "ceiling_boundary_deg": m(&|r| r.ceiling_boundary_deg),
        "floor_distance_rel": m(&|r| r.floor_distance_rel),
        "floor_distance_bias": m(&|r| r.floor_distance_bias),
        "ceiling_distance_bias": m(&|r| r.ceiling_distance_bias),
        "photo_error_m": m(&|r| r.photo_error_m),
        "photo_yaw_deg": m(&|r| r.photo_yaw_deg),
        "photo_within_0_5m": within(0.5),
        "photo_within_1m": within(1.0),
        "ceiling_estimate_error_m": m(&|r| r.ceiling_estimated_m - r.room_height_m),
        "photo_error_unknown_ceiling_m": m(&|r| r.photo_error_unknown_ceiling_m),
        "sim_error_m": m(&|r| r.sim_error_m),
        "chance_m": m(&|r| r.chance_m),
    })
}
