//! Every R2V plan in `fixtures/plans/r2v/` imports and gives a plausible building.
//!
//! Bounds, defended in `docs/FLOORPLANS.md`: the slice holds flats of 1–4 bedrooms, so the
//! interior (floor inside the outer walls) lies between 8 and 400 m² and every plan has at least
//! two rooms and one door between rooms; over the slice the median interior is that of a
//! typical flat (25–90 m²) and the median room count 4–12.

use std::path::{Path, PathBuf};

use vfnav_floorplan::{Building, BuildingParams, FloorPlan, R2vParams, import_r2v};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("fixture folder exists") {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "txt") {
            out.push(p);
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn every_r2v_plan_imports_into_a_plausible_building() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/r2v/plans");
    let mut list = Vec::new();
    files(&root, &mut list);
    assert_eq!(list.len(), 357, "the committed slice");
    let (mut areas, mut rooms) = (Vec::new(), Vec::new());
    for f in &list {
        let text = std::fs::read_to_string(f).expect("readable");
        let imp = import_r2v(&text, &R2vParams { m_per_px: None, name: "r2v".into() })
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(imp.estimated_scale);
        // The JSON form reads back to the same plan.
        assert_eq!(FloorPlan::from_json(&imp.plan.to_json()).expect("valid"), imp.plan);
        let b = Building::new(imp.plan, BuildingParams::default()).expect("valid plan");
        let area = b.interior_area_m2();
        assert!((8.0..=400.0).contains(&area), "{}: interior {area:.1} m2", f.display());
        assert!(b.rooms().len() >= 2, "{}: {} rooms", f.display(), b.rooms().len());
        let inner = b.doors().iter().filter(|d| d.rooms().is_some()).count();
        assert!(inner >= 1, "{}: no door between two rooms", f.display());
        areas.push(area);
        rooms.push(b.rooms().len() as f64);
    }
    let (ma, mr) = (median(areas), median(rooms));
    assert!((25.0..=90.0).contains(&ma), "median interior {ma:.1} m2");
    assert!((4.0..=12.0).contains(&mr), "median rooms {mr}");
}
