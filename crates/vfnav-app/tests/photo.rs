//! `vfnav localize`, `vfnav real-rooms` and `vfnav photo-eval` end to end on a synthetic stand-in for the real
//! photographs (the simulator's render of a room, written as a PNG with a room file in the
//! real-rooms format), with a smoke layout model trained here; and the refusals of bad input.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use vfnav_app::photo_cmds::{RealRoomsOptions, RoomSet, distance_bias, real_rooms, room_plan, select_rooms};
use vfnav_floorplan::{Building, BuildingParams};

/// A models folder with a smoke layout model, trained once.
fn models() -> PathBuf {
    static M: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    M.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("photo-models");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let run = vfnav_app::train_cmds::LayoutRun {
            ckpt: Some(dir.join("ckpt")),
            furniture_clutter: true,
            smoke: true,
            ..Default::default()
        };
        vfnav_app::train_cmds::train_layout(&dir.join("layout.pt"), &run).unwrap();
        dir
    })
    .clone()
}

/// An L-shaped room of 16 m² (5 × 4 m less a 2 × 2 m corner) and its photo-like render from
/// the outline's origin at heading 90°.
fn stand_in(dir: &Path) -> PathBuf {
    let poly = [[-1.0, -1.0], [4.0, -1.0], [4.0, 1.0], [2.0, 1.0], [2.0, 3.0], [-1.0, 3.0]];
    let plan = room_plan("l-room", &poly).unwrap();
    let building = Building::new(plan.clone(), BuildingParams::default()).unwrap();
    assert_eq!(building.rooms().len(), 1, "the outline is one room");
    let scene =
        vfnav_sim::furnish(&plan, &vfnav_sim::FurnishParams { density: 0.0, ..Default::default() }, 1)
            .unwrap();
    let scene = vfnav_sim::photo::realistic_scene(&scene, 1);
    let cam = vfnav_sim::CameraParams {
        height_m: 1.6,
        wall_height_m: 2.6,
        projection: vfnav_sim::Projection::Equirect { vfov_deg: 180.0 },
        ..Default::default()
    };
    let r = vfnav_sim::Renderer::for_building(&scene, &building, cam);
    let mut img = vfnav_core::Image::new(512, 256);
    // Camera at the outline's origin, as the real-rooms files have it.
    r.panorama(vfnav_sim::Pose { x: 0.0, y: 0.0, yaw: std::f64::consts::FRAC_PI_2 }, 512, 256, &mut img);
    let rooms = dir.join("rooms");
    std::fs::create_dir_all(&rooms).unwrap();
    vfnav_sim::save_png(&img, rooms.join("l-room.png")).unwrap();
    let json = serde_json::json!({
        "image": "l-room.png", "camera_height_m": 1.6, "room_height_m": 2.6,
        "floor_polygon_m": poly, "camera_m": [0.0, 0.0], "source": "synthetic"
    });
    std::fs::write(rooms.join("l-room.json"), json.to_string()).unwrap();
    plan.write(dir.join("l-room-plan.json")).unwrap();
    rooms
}

#[test]
fn real_rooms_measures_photo_and_render_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let rooms = stand_in(dir.path());
    let out = dir.path().join("real.json");
    let pics = dir.path().join("pics");
    let rows = real_rooms(
        &rooms,
        &models(),
        Some(&out),
        &RealRoomsOptions { png_dir: Some(pics.clone()), ..Default::default() },
    )
    .unwrap();
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    assert!((r.area_m2 - 16.0).abs() < 0.8, "{}", r.area_m2);
    for x in [r.floor_boundary_deg, r.ceiling_boundary_deg, r.photo_error_m, r.sim_error_m, r.chance_m] {
        assert!(x.is_finite() && x >= 0.0, "{r:?}");
    }
    // A ratio less 1: never below −1.
    assert!(r.floor_distance_bias.is_finite() && r.floor_distance_bias > -1.0, "{r:?}");
    assert!(r.ceiling_distance_bias.is_finite() && r.ceiling_distance_bias > -1.0, "{r:?}");
    // Every answer lies in the room: no error exceeds its diagonal.
    assert!(r.photo_error_m < 6.5 && r.sim_error_m < 6.5, "{r:?}");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["median"]["rooms"], 1);
    let bad = RealRoomsOptions {
        matching: vfnav_layout::MatchParams { ceiling_weight: -1.0, ..Default::default() },
        ..Default::default()
    };
    let err = real_rooms(&rooms, &models(), None, &bad).unwrap_err().to_string();
    assert!(err.contains("--ceiling-weight"), "{err}");
    // One picture per room: photo and render (256 rows each) above a legend, both boundaries drawn.
    let pic = image::open(pics.join("l-room.png")).unwrap().to_rgb8();
    assert_eq!(pic.width(), 512);
    assert!(pic.height() > 512, "{}", pic.height());
    let count = |c: [u8; 3]| pic.pixels().filter(|p| p.0 == c).count();
    assert!(count([0, 220, 0]) > 400 && count([255, 30, 30]) > 400);
}

#[test]
fn the_distance_bias_says_long_or_short() {
    let truth = [1.0, 2.0, 4.0, 3.0, 0.5];
    let long: Vec<f64> = truth.iter().map(|t| 1.25 * t).collect();
    assert!((distance_bias(&long, &truth) - 0.25).abs() < 1e-12);
    let short: Vec<f64> = truth.iter().map(|t| 0.8 * t).collect();
    assert!((distance_bias(&short, &truth) + 0.2).abs() < 1e-12);
    // The median: one wild column does not move it; unusable columns are left out.
    let mut mixed = long.clone();
    mixed[0] = 40.0;
    mixed[1] = f64::NAN;
    assert!((distance_bias(&mixed, &truth) - 0.25).abs() < 1e-12);
    assert!(distance_bias(&[0.0], &[1.0]).is_nan());
}

#[test]
fn the_validation_and_benchmark_rooms_split_by_home() {
    let files: Vec<PathBuf> = ["b_1.json", "a_2.json", "a_1.json", "c_1.json", "d_1.json", "b_2.json"]
        .iter()
        .map(PathBuf::from)
        .collect();
    let mut sorted = files.clone();
    sorted.sort();
    let names = |set| -> Vec<String> {
        select_rooms(sorted.clone(), set).iter().map(|p| p.display().to_string()).collect()
    };
    // Homes a, b, c, d: b and d (2nd and 4th) are validation.
    assert_eq!(names(RoomSet::Validation), ["b_1.json", "b_2.json", "d_1.json"]);
    assert_eq!(names(RoomSet::Benchmark), ["a_1.json", "a_2.json", "c_1.json"]);
    assert_eq!(names(RoomSet::All).len(), 6);
}

#[test]
fn localize_prints_json_with_the_documented_keys_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let rooms = stand_in(dir.path());
    let bin = env!("CARGO_BIN_EXE_vfnav");
    let plan = dir.path().join("l-room-plan.json");
    let image = rooms.join("l-room.png");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let m = models();
    let base = [
        "localize",
        "--plan",
        plan.to_str().unwrap(),
        "--image",
        image.to_str().unwrap(),
        "--models",
        m.to_str().unwrap(),
    ];
    let png = dir.path().join("heat.png");
    let mut args = base.to_vec();
    args.extend(["--camera-height-m", "1.6", "--json", "--top", "2", "--png", png.to_str().unwrap()]);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys, ["score", "top", "x_m", "y_m", "yaw_deg"]);
    assert_eq!(v["top"].as_array().unwrap().len(), 2);
    assert!(png.is_file());
    // A camera below the floor, one above the given ceiling, a picture that is not 2:1.
    for (flag, value, want) in
        [("--camera-height-m", "0", "camera height"), ("--camera-height-m", "2.0", "ceiling")]
    {
        let mut a = base.to_vec();
        a.extend([flag, value]);
        if want == "ceiling" {
            a.extend(["--ceiling-m", "1.8"]);
        }
        let o = run(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(want) && err.lines().count() == 1, "{err}");
    }
    // A plan that carries its ceiling: used when --ceiling-m is not given, and a camera above it
    // is refused as above a given one.
    let mut with = vfnav_floorplan::FloorPlan::read(&plan).unwrap();
    with.ceiling_m = Some(2.4);
    let plan_c = dir.path().join("with-ceiling.json");
    with.write(&plan_c).unwrap();
    let mut a = base.to_vec();
    a[2] = plan_c.to_str().unwrap();
    a.extend(["--camera-height-m", "1.6"]);
    let o = run(&a);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("ceiling 2.40 m (the plan's)"),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut a = base.to_vec();
    a[2] = plan_c.to_str().unwrap();
    a.extend(["--camera-height-m", "2.5"]);
    let err = String::from_utf8_lossy(&run(&a).stderr).into_owned();
    assert!(err.contains("ceiling") && err.lines().count() == 1, "{err}");
    let square = dir.path().join("square.png");
    vfnav_sim::save_png(&vfnav_core::Image::new(64, 64), &square).unwrap();
    let mut a = vec!["localize", "--plan", plan.to_str().unwrap(), "--image", square.to_str().unwrap()];
    a.extend(["--camera-height-m", "1.5", "--models", m.to_str().unwrap()]);
    let o = run(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("2:1") && err.lines().count() == 1, "{err}");
}

#[test]
fn a_model_with_a_likelihood_head_gives_distributions_and_localizes_with_them() {
    let dir = tempfile::tempdir().unwrap();
    let rooms = stand_in(dir.path());
    let run = vfnav_app::train_cmds::LayoutRun {
        ckpt: Some(dir.path().join("ckpt")),
        furniture_clutter: true,
        bins: 16,
        smoke: true,
        ..Default::default()
    };
    let model = dir.path().join("layout.pt");
    vfnav_app::train_cmds::train_layout(&model, &run).unwrap();
    let m = vfnav_layout::LayoutModel::load(&model).unwrap();
    assert_eq!(m.config().bins, 16);
    let image = vfnav_layout::read_panorama(&rooms.join("l-room.png")).unwrap();
    let b = m.predict(&image).unwrap();
    assert_eq!(b.floor_rad.len(), vfnav_layout::COLUMNS);
    let lik = b.likelihood.clone().unwrap();
    assert_eq!(lik.bins, 16);
    for logp in [&lik.floor_logp, &lik.ceiling_logp] {
        assert_eq!(logp.len(), 16 * vfnav_layout::COLUMNS);
        for col in logp.chunks(16) {
            let total: f32 = col.iter().map(|l| l.exp()).sum();
            assert!((total - 1.0).abs() < 1e-4, "{total}");
        }
    }
    // Both matches answer inside the room, the likelihood's with its own score.
    let plan = vfnav_floorplan::FloorPlan::read(dir.path().join("l-room-plan.json")).unwrap();
    let cam = vfnav_layout::Camera { height_m: 1.6, ceiling_m: Some(2.6) };
    for likelihood in [true, false] {
        let params = vfnav_layout::MatchParams { likelihood, ..Default::default() };
        let loc = vfnav_layout::PhotoLocalizer::new(vfnav_layout::LayoutModel::load(&model).unwrap(), None)
            .with_params(params);
        let poses = loc.localize(&plan, &image, &cam, 3).unwrap();
        assert_eq!(poses.len(), 3);
        for p in &poses {
            assert!((-1.0..=4.0).contains(&p.x_m) && (-1.0..=3.0).contains(&p.y_m), "{p:?}");
            assert!(p.score > 0.0 && p.score <= 1.0, "{p:?}");
        }
    }
    // A bad knob is refused by name.
    let bad = RealRoomsOptions {
        matching: vfnav_layout::MatchParams { likelihood_cap: 0.0, ..Default::default() },
        ..Default::default()
    };
    let err = real_rooms(&rooms, dir.path(), None, &bad).unwrap_err().to_string();
    assert!(err.contains("--likelihood-cap"), "{err}");
    // `vfnav localize --likelihood`: the documented JSON with this model; one line and a
    // non-zero exit with a model that has no head (never the other match in silence).
    let bin = env!("CARGO_BIN_EXE_vfnav");
    let plan_path = dir.path().join("l-room-plan.json");
    let image_path = rooms.join("l-room.png");
    let run = |m: &Path| {
        std::process::Command::new(bin)
            .args([
                "localize",
                "--plan",
                plan_path.to_str().unwrap(),
                "--image",
                image_path.to_str().unwrap(),
            ])
            .args(["--camera-height-m", "1.6", "--json", "--likelihood", "--models", m.to_str().unwrap()])
            .output()
            .unwrap()
    };
    let o = run(dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["score"].as_f64().is_some_and(|s| s > 0.0 && s <= 1.0), "{v}");
    let o = run(&models());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("likelihood head") && err.lines().count() == 1, "{err}");
}

#[test]
fn photo_eval_localizes_renders_in_whole_plans_and_carries_a_photos_errors_over() {
    use vfnav_app::photo_eval::{ErrorProfile, PhotoEvalOptions, photo_eval, with_errors};
    let dir = tempfile::tempdir().unwrap();
    stand_in(dir.path());
    let plan = dir.path().join("l-room-plan.json");
    let loc =
        vfnav_layout::PhotoLocalizer::new(vfnav_app::photo_cmds::layout_model(&models()).unwrap(), None);
    // Renders: one row per photo, every figure a share, the results file with its summary.
    let out = dir.path().join("pe.json");
    let pics = dir.path().join("pe-pics");
    let opts = PhotoEvalOptions { per_plan: 3, png_dir: Some(pics.clone()), ..Default::default() };
    let (rows, s) = photo_eval(std::slice::from_ref(&plan), &loc, &opts, Some(&out)).unwrap();
    assert_eq!((rows.len(), s.photos), (3, 3));
    for r in &rows {
        assert!((2.2..=2.6).contains(&r.ceiling_m), "{r:?}");
        assert!(r.chance_1m > 0.0 && r.chance_1m <= 1.0 && r.error_m < 6.5, "{r:?}");
        assert_eq!(r.poses.len(), 5);
        assert!(r.hit_rank.is_none_or(|k| (1..=5).contains(&k) && r.poses[k - 1].score > 0.0));
    }
    for x in [s.recall_0_5m, s.recall_1m, s.recall_1m_30deg, s.recall_1m_top, s.same_room] {
        assert!((0.0..=1.0).contains(&x), "{s:?}");
    }
    assert!(s.recall_1m_top >= s.recall_1m && s.recall_1m >= s.recall_0_5m);
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["photos"].as_array().unwrap().len(), 3);
    assert_eq!(doc["summary"]["photos"], 3);
    // One picture per plan: the places (black) and a line in green or red per photo.
    let pic = image::open(pics.join("l-room.png")).unwrap().to_rgb8();
    let count = |c: [u8; 3]| pic.pixels().filter(|p| p.0 == c).count();
    let lines = count(vfnav_app::photo_eval::PLACED) + count(vfnav_app::photo_eval::MISPLACED);
    assert!(lines > 30 && count([0, 0, 0]) > 30, "{lines}");
    // A photo's errors carried over: none at all finds every place of this L-shaped room (not
    // symmetric), whatever the ceiling, so places, headings and columns agree.
    let zero = ErrorProfile {
        name: "exact".into(),
        floor_rad: vec![0.0; vfnav_layout::COLUMNS],
        ceiling_rad: vec![0.0; vfnav_layout::COLUMNS],
    };
    let exact = PhotoEvalOptions { per_plan: 6, real_errors: vec![zero], ..Default::default() };
    let (rows, s) = photo_eval(std::slice::from_ref(&plan), &loc, &exact, None).unwrap();
    assert_eq!(s.recall_0_5m, 1.0, "{rows:?}");
    assert!(
        rows.iter().all(|r| r.yaw_error_deg < 5.0 && (r.ceiling_used_m - r.ceiling_m).abs() < 0.06),
        "{rows:?}"
    );
    // The profile's column c + shift lands on column c; each boundary stays on its side.
    let building =
        Building::new(vfnav_floorplan::FloorPlan::read(&plan).unwrap(), BuildingParams::default()).unwrap();
    let cam = vfnav_layout::Camera { height_m: 1.4, ceiling_m: Some(2.5) };
    let truth = vfnav_layout::true_boundaries(&building, [0.0, 0.0], 0.3, &cam, 2.5);
    let mut ramp = ErrorProfile { name: "ramp".into(), floor_rad: vec![0.0; 64], ceiling_rad: vec![0.0; 64] };
    ramp.floor_rad[10] = 0.05;
    ramp.ceiling_rad[10] = -5.0;
    let moved = with_errors(&truth, &ramp, 7);
    assert!((moved.floor_rad[3] - truth.floor_rad[3] - 0.05).abs() < 1e-6);
    assert_eq!(moved.floor_rad[4], truth.floor_rad[4]);
    assert!(moved.ceiling_rad[3] > 0.0);
    // Bad options: one line each, nothing written.
    for (bad, flag) in [
        (PhotoEvalOptions { per_plan: 0, ..Default::default() }, "--per-plan"),
        (PhotoEvalOptions { camera_height_m: 2.3, ..Default::default() }, "--camera-height-m"),
        (PhotoEvalOptions { ceiling_range_m: [2.6, 2.2], ..Default::default() }, "--ceiling-range"),
    ] {
        let o = dir.path().join("bad.json");
        let err = photo_eval(std::slice::from_ref(&plan), &loc, &bad, Some(&o)).unwrap_err().to_string();
        assert!(err.contains(flag) && !err.contains('\n') && !o.exists(), "{err}");
    }
}

#[test]
fn a_prepared_plan_localizes_as_the_plan_does_and_shares_its_rays() {
    let dir = tempfile::tempdir().unwrap();
    let rooms = stand_in(dir.path());
    let plan = vfnav_floorplan::FloorPlan::read(dir.path().join("l-room-plan.json")).unwrap();
    let photo = vfnav_layout::read_panorama(&rooms.join("l-room.png")).unwrap();
    let cache = dir.path().join("cache");
    let loc = vfnav_layout::PhotoLocalizer::new(
        vfnav_app::photo_cmds::layout_model(&models()).unwrap(),
        Some(cache.clone()),
    );
    let cam = vfnav_layout::Camera { height_m: 1.6, ceiling_m: None };
    let prepared = loc.prepare(&plan).unwrap();
    assert_eq!(prepared.plan(), &plan);
    // The rays were cast and stored once; the prepared plan's are the cached ones.
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1);
    let once = loc.localize_detailed(&plan, &photo, &cam, 3).unwrap();
    for _ in 0..2 {
        let again = loc.localize_detailed_prepared(&prepared, &photo, &cam, 3).unwrap();
        assert_eq!(again.poses, once.poses);
        assert_eq!(again.scores, once.scores);
        assert!(std::sync::Arc::ptr_eq(&again.rays, prepared.rays()));
    }
    assert_eq!(loc.localize_prepared(&prepared, &photo, &cam, 3).unwrap(), once.poses);
    // `vfnav bench localize` times the same: its best pose is the best above; --repeats 0 is
    // refused in one line.
    let bench = |repeats: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_vfnav"))
            .args(["bench", "localize", "--plan"])
            .arg(dir.path().join("l-room-plan.json"))
            .arg("--image")
            .arg(rooms.join("l-room.png"))
            .args(["--camera-height-m", "1.6", "--repeats", repeats, "--json", "--models"])
            .arg(models())
            .env("VFNAV_CACHE", &cache)
            .output()
            .unwrap()
    };
    let o = bench("2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["places"].as_u64(), Some(prepared.rays().points.len() as u64), "{v}");
    assert_eq!(v["best"]["x_m"].as_f64(), Some(once.poses[0].x_m), "{v}");
    assert!(v["localize_ms"].as_f64().is_some_and(|t| t > 0.0) && v["network_ms"].as_f64().is_some(), "{v}");
    let o = bench("0");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--repeats") && err.lines().count() == 1, "{err}");
    // A bad photo or camera is refused in a prepared plan too.
    let tall = vfnav_core::Image::new(64, 64);
    let err = loc.localize_prepared(&prepared, &tall, &cam, 1).unwrap_err().to_string();
    assert!(err.contains("panorama"), "{err}");
    let low = vfnav_layout::Camera { height_m: 0.0, ceiling_m: None };
    assert!(loc.localize_prepared(&prepared, &photo, &low, 1).is_err());
    // A plan that is not one (no walls) cannot be prepared: the plan's own error.
    let empty = vfnav_floorplan::FloorPlan { walls: vec![], doors: vec![], windows: vec![], ..plan };
    let err = loc.prepare(&empty).map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("`walls` is empty"), "{err}");
}

#[test]
fn the_localizer_takes_the_plans_ceiling_when_the_camera_gives_none_and_refuses_bad_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let rooms = stand_in(dir.path());
    let mut plan = vfnav_floorplan::FloorPlan::read(dir.path().join("l-room-plan.json")).unwrap();
    let photo = vfnav_layout::read_panorama(&rooms.join("l-room.png")).unwrap();
    let loc =
        vfnav_layout::PhotoLocalizer::new(vfnav_app::photo_cmds::layout_model(&models()).unwrap(), None);
    let cam = vfnav_layout::Camera { height_m: 1.6, ceiling_m: None };
    plan.ceiling_m = Some(2.45);
    assert_eq!(loc.localize_detailed(&plan, &photo, &cam, 1).unwrap().distances.ceiling_height_m, 2.45);
    // The camera's own ceiling comes first; without either, one of the searched heights.
    let given = vfnav_layout::Camera { ceiling_m: Some(2.9), ..cam };
    assert_eq!(loc.localize_detailed(&plan, &photo, &given, 1).unwrap().distances.ceiling_height_m, 2.9);
    plan.ceiling_m = None;
    let c = loc.localize_detailed(&plan, &photo, &cam, 1).unwrap().distances.ceiling_height_m;
    let cands = vfnav_layout::ceiling_candidates(&vfnav_layout::MatchParams::default(), 1.6);
    assert!(cands.iter().any(|x| (x - c).abs() < 1e-9), "{c}");
    // Parameters out of range are refused, not matched with.
    let bad = vfnav_layout::MatchParams { ceiling_search_m: [3.0, 2.0], ..Default::default() };
    let loc = loc.with_params(bad);
    let err = loc.localize_detailed(&plan, &photo, &cam, 1).unwrap_err().to_string();
    assert!(err.contains("match parameters") && err.contains("ceiling_search_m"), "{err}");
}

#[test]
fn a_models_validation_error_is_what_its_run_reported_and_a_missing_model_is_one_line() {
    let dir = models();
    let model = vfnav_app::photo_cmds::layout_model(&dir).unwrap();
    let (f, c) =
        vfnav_layout::train::validation_errors(&model, &vfnav_layout::train::TrainConfig::default()).unwrap();
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("layout.json")).unwrap()).unwrap();
    let reported = &side["extra"]["validation_median_deg"];
    assert!((f - reported["floor"].as_f64().unwrap()).abs() < 1e-3, "{f} vs {reported}");
    assert!((c - reported["ceiling"].as_f64().unwrap()).abs() < 1e-3, "{c} vs {reported}");
    // The same panoramas with fittings are other panoramas: another error.
    let fit = vfnav_layout::train::TrainConfig { fittings: true, ..Default::default() };
    let (ff, _) = vfnav_layout::train::validation_errors(&model, &fit).unwrap();
    assert_ne!(ff, f);
    let empty = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vfnav"))
        .args(["train-layout", "--validate"])
        .arg(empty.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("layout.pt") && err.lines().count() == 1, "{err}");
}

#[test]
fn an_average_of_runs_is_one_model_and_of_one_run_twice_that_run() {
    let dir = models();
    let out = tempfile::tempdir().unwrap();
    let avg = out.path().join("avg/layout.pt");
    let ckpt = dir.join("ckpt");
    vfnav_app::photo_cmds::average_layout(&[ckpt.clone(), ckpt.clone()], &avg).unwrap();
    let (one, two) =
        (vfnav_app::photo_cmds::layout_model(&dir).unwrap(), vfnav_layout::LayoutModel::load(&avg).unwrap());
    let rooms = stand_in(out.path());
    let photo = vfnav_layout::read_panorama(&rooms.join("l-room.png")).unwrap();
    let (a, b) = (one.predict(&photo).unwrap(), two.predict(&photo).unwrap());
    for c in 0..vfnav_layout::COLUMNS {
        assert!((a.floor_rad[c] - b.floor_rad[c]).abs() < 1e-5, "column {c}");
        assert!((a.ceiling_rad[c] - b.ceiling_rad[c]).abs() < 1e-5, "column {c}");
    }
    // The sidecar names the members and carries the validation figures.
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("avg/layout.json")).unwrap()).unwrap();
    assert_eq!(side["average_of"].as_array().map(Vec::len), Some(2));
    assert!(side["extra"]["validation_median_deg"]["floor"].as_f64().is_some(), "{side}");
    // One member is no average; a folder that is no checkpoint is named.
    let err =
        vfnav_app::photo_cmds::average_layout(std::slice::from_ref(&ckpt), &avg).unwrap_err().to_string();
    assert!(err.contains("2 or more"), "{err}");
    let err = vfnav_app::photo_cmds::average_layout(&[ckpt, out.path().to_path_buf()], &avg)
        .unwrap_err()
        .to_string();
    assert!(err.contains("progress.json"), "{err}");
}
