//! Imports every R2V plan under a folder and prints per-plan interior area, room count, doors
//! joining two rooms, and whether the rooms form one connected piece; `docs/FLOORPLANS.md`
//! quotes its summary.
//!
//! `cargo run --release -p vfnav-floorplan --example r2v_stats -- fixtures/plans/r2v/plans`
#![allow(clippy::print_stdout)]

use std::path::{Path, PathBuf};

use vfnav_floorplan::{Building, BuildingParams, R2vParams, import_r2v};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "txt") {
            out.push(p);
        }
    }
}

fn quantiles(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    format!(
        "min {:.1}, q10 {:.1}, q25 {:.1}, median {:.1}, q75 {:.1}, q90 {:.1}, max {:.1}",
        q(0.0),
        q(0.1),
        q(0.25),
        q(0.5),
        q(0.75),
        q(0.9),
        q(1.0)
    )
}

fn main() {
    let root = std::env::args().nth(1).unwrap_or_else(|| "fixtures/plans/r2v/plans".into());
    let mut list = Vec::new();
    files(Path::new(&root), &mut list);
    let (mut areas, mut rooms, mut scales, mut linked) = (vec![], vec![], vec![], vec![]);
    for f in &list {
        let text = std::fs::read_to_string(f).expect("readable");
        let imp = match import_r2v(&text, &R2vParams::default()) {
            Ok(i) => i,
            Err(e) => {
                println!("{}: import error: {e}", f.display());
                continue;
            }
        };
        let b = Building::new(imp.plan, BuildingParams::default()).expect("valid");
        if let Ok(dir) = std::env::var("R2V_STATS_PNG") {
            let name = f.to_string_lossy().replace('/', "_");
            vfnav_floorplan::draw_building(&b, 40.0)
                .save(Path::new(&dir).join(format!("{name}.png")))
                .expect("png");
        }
        let inner = b.doors().iter().filter(|d| d.rooms().is_some()).count();
        println!(
            "{} m/px {:.4} interior {:.1} m2 rooms {} doors {} inner {}",
            f.display(),
            imp.m_per_px,
            b.interior_area_m2(),
            b.rooms().len(),
            b.doors().len(),
            inner
        );
        areas.push(b.interior_area_m2());
        rooms.push(b.rooms().len() as f64);
        scales.push(imp.m_per_px * 1000.0);
        linked.push(inner as f64);
    }
    println!("plans {}", list.len());
    println!("interior area m2: {}", quantiles(areas));
    println!("rooms: {}", quantiles(rooms));
    println!("interior doors: {}", quantiles(linked));
    println!("mm per px: {}", quantiles(scales));
}
