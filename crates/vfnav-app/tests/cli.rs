//! The `vfnav` binary end to end: importing a real plan, drawing it, and failing cleanly.

use std::process::Command;

fn vfnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vfnav"))
}

const R2V: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/plans/r2v/plans/03/b1/679c72ca802a4390dc1b2d60f792/0004.txt"
);

#[test]
fn import_then_render_a_real_plan() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let png = dir.path().join("plan.png");
    let out = vfnav().args(["import", "r2v", R2V, "--out"]).arg(&plan).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&plan).unwrap();
    assert!(text.contains("\"format\": \"vfnav-floorplan/1\""));
    let out = vfnav().arg("render-plan").arg(&plan).arg("--out").arg(&png).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn bad_input_exits_non_zero_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0, 0], "b": [0, 0]}]}"#)
        .unwrap();
    let out =
        vfnav().arg("render-plan").arg(&bad).arg("--out").arg(dir.path().join("x.png")).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("walls[0]") && err.contains("zero-length"), "{err}");
    assert!(!dir.path().join("x.png").exists(), "no output on failure");
    let out = vfnav().args(["import", "r2v", "/nonexistent/plan.txt", "--out", "x.json"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/plan.txt"));
    // A configuration with a sampling temperature that is not a positive number, an unknown key
    // or a value of the wrong type is refused before anything runs, naming what is wrong.
    let res = dir.path().join("r.json");
    for (text, want) in [
        ("temperature = 0.0", "temperature"),
        ("temperature = -1.0", "temperature"),
        ("temperature = \"warm\"", "wrong type"),
        ("[navigator.planner]\ncros_m = 0.0", "navigator.planner.cros_m"),
    ] {
        let config = dir.path().join("config.toml");
        std::fs::write(&config, text).unwrap();
        let out = vfnav()
            .args(["eval", "--plans"])
            .arg(&bad)
            .args(["--method", "vfnav", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&res)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want) && err.contains("config.toml") && err.lines().count() == 1, "{err}");
        assert!(!res.exists(), "no output on failure");
    }
}

#[test]
fn generate_buildings_takes_larger_floors_and_refuses_sizes_it_cannot_build() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let size = |args: &[&str], name: &str| {
        let out = vfnav()
            .args(["generate-buildings", "--count", "1", "--seed", "1000293", "--out"])
            .arg(d.join(name))
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let plan: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(name).join("office-1000293.json")).unwrap())
                .unwrap();
        // The walls' span along axis k.
        let span = |k: usize| {
            let v: Vec<f64> = plan["walls"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|w| [w["a"][k].as_f64().unwrap(), w["b"][k].as_f64().unwrap()])
                .collect();
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        (plan["rooms"].as_array().unwrap().len(), span(0).max(span(1)))
    };
    let (rooms, extent) = size(&[], "default");
    assert!(rooms <= 80 && extent <= 100.5, "{rooms} rooms, {extent} m");
    let (big_rooms, big_extent) = size(&["--max-rooms", "200", "--max-extent-m", "200"], "big");
    assert!(big_rooms > 80 && big_extent > 100.5 && big_extent <= 200.5, "{big_rooms} rooms, {big_extent} m");
    for (flag, value) in
        [("--max-rooms", "201"), ("--max-rooms", "3"), ("--max-extent-m", "40"), ("--max-extent-m", "NaN")]
    {
        let out = vfnav()
            .args(["generate-buildings", "--count", "1", "--seed", "1", "--out"])
            .arg(d.join("bad"))
            .args([flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(flag) && err.lines().count() == 1,
            "{flag} {value}: {err}"
        );
        assert!(!d.join("bad").exists(), "nothing written on a refusal");
    }
}

/// The training curves are drawn again from the committed reports; a folder without reports or
/// a report without its curve is refused in one line naming it.
#[test]
fn curves_are_redrawn_from_the_training_reports() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let committed = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/models"));
    for f in ["policy_report.json", "descriptor_report.json"] {
        std::fs::copy(committed.join(f), d.join(f)).unwrap();
    }
    let out = vfnav().arg("curves").arg("--models").arg(d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["policy_curve.png", "descriptor_curve.png"] {
        let img = image::open(d.join(f)).unwrap().to_rgb8();
        assert!(img.width() >= 900 && img.height() > 520, "{f}: {}x{}", img.width(), img.height());
    }
    let empty = d.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = vfnav().arg("curves").arg("--models").arg(&empty).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("empty") && err.lines().count() == 1, "{err}");
    std::fs::write(d.join("descriptor_report.json"), "{\"steps\": 3}").unwrap();
    let out = vfnav().arg("curves").arg("--models").arg(d).arg("--out").arg(d.join("o")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("descriptor_report.json") && err.contains("loss_curve"),
        "{err}"
    );
}

/// An office floor is furnished with desks by default and with home furniture on request.
#[test]
fn furnish_gives_office_floors_desks_unless_told_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = vfnav()
        .args(["generate-buildings", "--count", "1", "--seed", "1000000", "--out"])
        .arg(d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let kinds = |style: Option<&str>| -> Vec<String> {
        let mut cmd = vfnav();
        cmd.arg("furnish").arg(d.join("office-1000000.json")).arg("--out").arg(d.join("s.json"));
        if let Some(s) = style {
            cmd.args(["--style", s]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let scene: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
        scene["furniture"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["kind"].as_str().unwrap().to_string())
            .collect()
    };
    let auto = kinds(None);
    assert!(auto.iter().any(|k| k == "desk") && auto.iter().all(|k| k != "bed"), "{auto:?}");
    assert_eq!(kinds(Some("office")), auto);
    let home = kinds(Some("home"));
    assert!(home.iter().all(|k| k != "desk"), "{home:?}");
    let out = vfnav()
        .arg("furnish")
        .arg(d.join("office-1000000.json"))
        .args(["--style", "castle", "--out"])
        .arg(d.join("t.json"))
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("castle"));
    assert!(!d.join("t.json").exists());
}

#[test]
fn generate_furnish_render() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = vfnav()
        .args(["generate-houses", "--count", "2", "--seed", "5", "--out"])
        .arg(d.join("h"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = d.join("h/house-5.json");
    assert!(plan.exists() && d.join("h/house-6.json").exists());
    let out = vfnav()
        .arg("furnish")
        .arg(&plan)
        .args(["--seed", "3", "--out"])
        .arg(d.join("s.json"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let scene = std::fs::read_to_string(d.join("s.json")).unwrap();
    assert!(scene.contains("\"format\": \"vfnav-scene/1\""));
    let out = vfnav()
        .args(["render-plan", "--scene"])
        .arg(d.join("s.json"))
        .arg("--out")
        .arg(d.join("p.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A pose inside the first room: its label point.
    let plan_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let at = &plan_json["rooms"][0]["at"];
    let pose = format!("{},{},-30", at[0], at[1]);
    let out = vfnav()
        .args(["render", "--scene"])
        .arg(d.join("s.json"))
        .args(["--pose", &pose, "--out"])
        .arg(d.join("pano.png"))
        .arg("--forward")
        .arg(d.join("fwd.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(d.join("pano.png").exists() && d.join("fwd.png").exists());
    let out = vfnav()
        .args(["render", "--plan"])
        .arg(&plan)
        .args(["--pose", "-50,0,0", "--out"])
        .arg(d.join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not inside the building"));
    let out = vfnav()
        .args(["render", "--plan"])
        .arg(&plan)
        .args(["--pose", "1,2", "--out"])
        .arg(d.join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("X,Y,YAW_DEG"));
}

/// `vfnav doctor` loads and runs every model of the folder `eval` would use, and fails with one
/// line naming the file when one is missing or broken.
#[test]
fn doctor_checks_every_model_of_the_folder_eval_uses() {
    let committed = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/models");
    let dir = tempfile::tempdir().unwrap();
    let models = dir.path().join("models");
    std::fs::create_dir_all(&models).unwrap();
    for f in [
        "image_encoder.pt",
        "map_encoder.pt",
        "descriptor.json",
        "policy.pt",
        "policy.json",
        "layout.pt",
        "layout.json",
    ] {
        std::fs::copy(std::path::Path::new(committed).join(f), models.join(f)).unwrap();
    }
    let ok = vfnav().arg("doctor").env("VFNAV_MODELS", &models).output().unwrap();
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(text.contains(&format!("models in {}: load and run", models.display())), "{text}");
    // A truncated policy: one line naming it, from `$VFNAV_MODELS` as from `--models`.
    let policy = std::fs::read(models.join("policy.pt")).unwrap();
    std::fs::write(models.join("policy.pt"), &policy[..policy.len() / 3]).unwrap();
    for out in [
        vfnav().arg("doctor").env("VFNAV_MODELS", &models).output().unwrap(),
        vfnav().args(["doctor", "--models"]).arg(&models).output().unwrap(),
    ] {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(err.contains("policy.pt") && err.trim().lines().count() == 1, "{err}");
    }
    // A missing one.
    std::fs::remove_file(models.join("policy.pt")).unwrap();
    let out = vfnav().args(["doctor", "--models"]).arg(&models).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("policy.pt"), "{err}");
}

/// `vfnav export ros-map` writes what `map_server` reads, and reading it back gives the plan's
/// own raster: every pixel from the building grid's cell at the same place.
#[test]
fn a_ros_map_export_reads_back_as_the_plans_raster() {
    use vfnav_floorplan::{Building, BuildingParams, CellKind, FloorPlan};
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let out = vfnav().args(["import", "r2v", R2V, "--out"]).arg(&plan).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let maps = dir.path().join("ros");
    let out = vfnav().args(["export", "ros-map"]).arg(&plan).arg("--out").arg(&maps).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The YAML, as map_server reads it.
    let yaml = std::fs::read_to_string(maps.join("map.yaml")).unwrap();
    let field = |k: &str| yaml.lines().find_map(|l| l.strip_prefix(&format!("{k}: "))).unwrap().to_string();
    assert_eq!(field("image"), "map.pgm");
    let res: f64 = field("resolution").parse().unwrap();
    let origin: Vec<f64> =
        field("origin").trim_matches(['[', ']']).split(',').map(|x| x.trim().parse().unwrap()).collect();
    assert!((res - 0.05).abs() < 1e-9 && origin.len() == 3);
    // The PGM: P5, a comment, width height, 255, then the pixels.
    let pgm = std::fs::read(maps.join("map.pgm")).unwrap();
    let mut tokens = Vec::new();
    let mut k = 0;
    while tokens.len() < 4 {
        if pgm[k] == b'#' {
            while pgm[k] != b'\n' {
                k += 1;
            }
        } else if !pgm[k].is_ascii_whitespace() {
            let s = k;
            while !pgm[k].is_ascii_whitespace() {
                k += 1;
            }
            tokens.push(String::from_utf8_lossy(&pgm[s..k]).into_owned());
            continue;
        }
        k += 1;
    }
    let pixels = &pgm[k + 1..];
    assert_eq!(tokens[0], "P5");
    let (w, h): (usize, usize) = (tokens[1].parse().unwrap(), tokens[2].parse().unwrap());
    assert_eq!(pixels.len(), w * h);
    let b = Building::new(
        FloorPlan::read(&plan).unwrap(),
        BuildingParams { res_m: 0.05, ..BuildingParams::default() },
    )
    .unwrap();
    let spec = b.spec();
    assert_eq!((w, h), (spec.nx, spec.ny));
    let (mut free, mut occupied) = (0, 0);
    for row in 0..h {
        for i in 0..w {
            // Pixel (i, row) covers the world point at its centre; the grid's cell there.
            let p = [origin[0] + (i as f64 + 0.5) * res, origin[1] + ((h - 1 - row) as f64 + 0.5) * res];
            let (ci, cj) = spec.locate(p).unwrap();
            let c = spec.index(ci, cj);
            let want = if b.passable()[c] || (b.interior()[c] && b.raster().kind(c) == CellKind::Free) {
                254
            } else if b.raster().kind(c) != CellKind::Free {
                0
            } else {
                205
            };
            assert_eq!(pixels[row * w + i], want, "pixel ({i}, {row})");
            free += usize::from(want == 254);
            occupied += usize::from(want == 0);
        }
    }
    // The interior is most of a real apartment's picture, and it has walls.
    assert!(free as f64 * res * res > 0.8 * b.interior_area_m2(), "{free} free pixels");
    assert!(occupied > 0);
    // A bad resolution is one line, and nothing is written.
    let out = vfnav()
        .args(["export", "ros-map"])
        .arg(&plan)
        .args(["--res-m", "0"])
        .arg("--out")
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--res-m"));
    assert!(!dir.path().join("x").exists());
}

/// `vfnav cache` lists vfnav's cache files and `--clear` removes them, leaving other files.
#[test]
fn the_cache_command_lists_and_clears() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("map-00000000000000aa-00000000000000bb.bin"), vec![0u8; 2_000_000])
        .unwrap();
    std::fs::write(dir.path().join("layout-rays-00000000000000aa.bin"), vec![0u8; 1_000_000]).unwrap();
    std::fs::write(dir.path().join("mine.txt"), "x").unwrap();
    let out = vfnav().arg("cache").env("VFNAV_CACHE", dir.path()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("2 files, 3.0 MB"), "{text}");
    let out = vfnav().args(["cache", "--clear", "--dir"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("removed 2 files"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "mine.txt stays");
}

const IMPORT_DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../vfnav-import/tests/data");

#[test]
fn import_indoorgml_and_osm_files_and_folders() {
    let dir = tempfile::tempdir().unwrap();
    let gml = format!("{IMPORT_DATA}/FJK-Haus_IndoorGML_withEXR-corrected.gml");
    let plan = dir.path().join("fjk.json");
    let out =
        vfnav().args(["import", "indoorgml", &gml, "--storey", "0", "--out"]).arg(&plan).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("6 rooms") && stdout.contains("5 between rooms"), "{stdout}");
    // The plan is read by the rest of vfnav: its topological graph.
    let topo =
        vfnav().arg("topo").arg(&plan).arg("--out").arg(dir.path().join("topo.json")).output().unwrap();
    assert!(topo.status.success(), "{}", String::from_utf8_lossy(&topo.stderr));

    // A folder: every .osm file, each plan at its relative path; the level chosen for all.
    let plans = dir.path().join("plans");
    let out = vfnav()
        .args(["import", "osm", "--dir", IMPORT_DATA, "--level", "0", "--out"])
        .arg(&plans)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for name in ["sit-two-levels.json", "indoorosm-two-levels.json"] {
        let text = std::fs::read_to_string(plans.join(name)).unwrap();
        assert!(text.contains("\"format\": \"vfnav-floorplan/1\""), "{name}");
    }
    // The cut-short IndoorGML file in a folder fails alone: the good one is still written, the
    // command fails naming the bad one.
    let gmls = dir.path().join("gml");
    let out =
        vfnav().args(["import", "indoorgml", "--dir", IMPORT_DATA, "--out"]).arg(&gmls).output().unwrap();
    assert!(!out.status.success());
    assert!(gmls.join("FJK-Haus_IndoorGML_withEXR-corrected.json").is_file());
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("v103-PNU-bldg201_3d.gml") && text.contains("cut short"), "{text}");
}

#[test]
fn a_file_of_another_format_given_as_a_plan_names_its_importer() {
    let gml = format!("{IMPORT_DATA}/FJK-Haus_IndoorGML_withEXR-corrected.gml");
    let dir = tempfile::tempdir().unwrap();
    for (file, cmd) in [(gml.as_str(), "vfnav import indoorgml"), (R2V, "vfnav import r2v")] {
        let out =
            vfnav().args(["render-plan", file, "--out"]).arg(dir.path().join("x.png")).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(cmd), "{err}");
    }
}

#[test]
fn topo_warns_of_a_door_that_leads_into_no_room() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    let osm = format!("{IMPORT_DATA}/indoorosm-two-levels.osm");
    let out = vfnav().args(["import", "osm", &osm, "--level", "0", "--out"]).arg(&plan).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut p: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    p["doors"].as_array_mut().unwrap().push(serde_json::json!({"a": [40.0, 40.0], "b": [40.9, 40.0]}));
    let stray = dir.path().join("stray.json");
    std::fs::write(&stray, p.to_string()).unwrap();
    for (file, warned) in [(&plan, false), (&stray, true)] {
        let out = vfnav().arg("topo").arg(file).arg("--out").arg(dir.path().join("t.json")).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(text.contains("warning: 1 door leads into no room"), warned, "{text}");
    }
}

/// `vfnav replay` and `vfnav robustness` refuse what they cannot use in one line, writing nothing.
#[test]
fn replay_and_robustness_refuse_bad_input_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("episode.html");
    let o =
        vfnav().args(["replay"]).arg(dir.path().join("nothing")).arg("--out").arg(&page).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no such file or folder"), "{err}");
    let o = vfnav().args(["replay"]).arg(dir.path()).arg("--out").arg(&page).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no replay.json"), "{err}");
    let bad = dir.path().join("bad.replay.json");
    std::fs::write(&bad, r#"{"format":"vfnav-floorplan/1"}"#).unwrap();
    let o = vfnav().args(["replay"]).arg(&bad).arg("--out").arg(&page).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("expected `vfnav-replay/1`"), "{err}");
    assert!(!page.exists());
    let o = vfnav()
        .args(["robustness", "--plans"])
        .arg(dir.path())
        .arg("--out")
        .arg(dir.path().join("rob"))
        .args(["--rows", "baseline,rain"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no row `rain`") && err.contains("noise-3"), "{err}");
    let o = vfnav()
        .args(["eval", "--plans"])
        .arg(dir.path())
        .args(["--method", "vfnav", "--perturb", "wall-shift=3", "--out"])
        .arg(dir.path().join("r.json"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("wall-shift=3: must be in [0, 1]"), "{err}");
}
