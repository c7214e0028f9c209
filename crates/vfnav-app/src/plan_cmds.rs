//! `vfnav import r2v` and `vfnav render-plan`.

use std::path::Path;

use anyhow::{Context, bail};
use vfnav_floorplan::{Building, BuildingParams, R2vParams, draw_building};

/// Imports an R2V annotation file and writes the plan; prints a one-line summary.
pub fn import_r2v(
    input: &Path,
    out: &Path,
    m_per_px: Option<f64>,
    name: Option<String>,
) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(input).with_context(|| format!("reading {}", input.display()))?;
    let name = name.unwrap_or_else(|| input.with_extension("").to_string_lossy().into_owned());
    let imp = vfnav_floorplan::import_r2v(&text, &R2vParams { m_per_px, name })
        .with_context(|| format!("importing {}", input.display()))?;
    let building = Building::new(imp.plan.clone(), BuildingParams::default())?;
    vfnav_eval::ensure_parent(out)?;
    imp.plan.write(out)?;
    println!(
        "{}: {} walls, {} doors, {} labels; {:.4} m/px ({}); interior {:.1} m², {} rooms",
        out.display(),
        imp.plan.walls.len(),
        imp.plan.doors.len(),
        imp.plan.rooms.len(),
        imp.m_per_px,
        if imp.estimated_scale { "estimated from door widths" } else { "given" },
        building.interior_area_m2(),
        building.rooms().len()
    );
    Ok(())
}

/// Draws a plan, or a scene's plan and furniture, to PNG.
pub fn render_plan(
    plan: Option<&Path>,
    scene: Option<&Path>,
    out: &Path,
    px_per_m: f64,
) -> anyhow::Result<()> {
    if !(px_per_m.is_finite() && px_per_m > 0.0 && px_per_m <= 1000.0) {
        bail!("--px-per-m must be in (0, 1000], got {px_per_m}");
    }
    let scene = match scene {
        Some(s) => Some(vfnav_sim::Scene::read(s).with_context(|| format!("reading scene {}", s.display()))?),
        None => None,
    };
    let plan = match (&scene, plan) {
        (Some(s), _) => s.plan.clone(),
        (None, Some(p)) => vfnav_eval::read_plan(p)?,
        (None, None) => bail!("give PLAN.json or --scene SCENE.json"),
    };
    let building = Building::new(plan, BuildingParams::default())?;
    let mut canvas = draw_building(&building, px_per_m);
    if let Some(s) = &scene {
        vfnav_sim::draw_furniture(&mut canvas, s);
    }
    vfnav_eval::ensure_parent(out)?;
    canvas.save(out)?;
    println!(
        "{}: {} × {} px, {} rooms",
        out.display(),
        canvas.image().width(),
        canvas.image().height(),
        building.rooms().len()
    );
    Ok(())
}

/// `vfnav export ros-map`: `map.pgm` and `map.yaml` of `plan` at `res_m` metres per pixel in the
/// folder `out`.
pub fn export_ros_map(plan: &Path, out: &Path, res_m: f64) -> anyhow::Result<()> {
    if !(res_m.is_finite() && (0.01..=1.0).contains(&res_m)) {
        bail!("--res-m must be between 0.01 and 1 metre per pixel, got {res_m}");
    }
    let plan = vfnav_eval::read_plan(plan)?;
    let building = Building::new(plan, BuildingParams { res_m, ..BuildingParams::default() })?;
    let map = vfnav_floorplan::ros::RosMap::of(&building);
    std::fs::create_dir_all(out).with_context(|| format!("creating folder {}", out.display()))?;
    let (pgm, yaml) = (out.join("map.pgm"), out.join("map.yaml"));
    std::fs::write(&pgm, map.pgm()).with_context(|| format!("writing {}", pgm.display()))?;
    vfnav_eval::write_atomic(&yaml, &map.yaml("map.pgm"))?;
    println!(
        "{} and {}: {} × {} pixels of {res_m} m, origin ({:.3}, {:.3}) m",
        pgm.display(),
        yaml.display(),
        map.width,
        map.height,
        map.origin[0],
        map.origin[1]
    );
    Ok(())
}
