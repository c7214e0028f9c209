//! `vfnav topo`, `vfnav plan-path` and `vfnav bench plan`.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail};
use vfnav_floorplan::Point;
use vfnav_topo::{
    AstarSearch, CellWindow, CostField, DStarLite, OccupancyGrid, TopoGraph, astar, draw_graph,
    draw_points_path, draw_topo_path,
};

use vfnav_eval::read_plan;

/// Occupancy grid resolution of the grid baselines, m.
pub const GRID_RES_M: f64 = 0.05;
/// Robot radius the grid baselines inflate by, m.
pub const ROBOT_RADIUS_M: f64 = 0.15;

/// Planning method of `plan-path`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PathMethod {
    /// Door sequence on the topological graph.
    Topo,
    /// A* on the plan-only occupancy grid.
    Astar,
}

/// Parses `X,Y` (metres).
pub fn parse_point(flag: &str, s: &str) -> anyhow::Result<Point> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{flag} `{s}`: expected X,Y (numbers, metres)"))?;
    if v.len() != 2 || v.iter().any(|x| !x.is_finite()) {
        bail!("{flag} `{s}`: expected two finite numbers X,Y");
    }
    Ok([v[0], v[1]])
}

/// Builds the graph of a plan, writes it as JSON (and a PNG), prints a summary.
pub fn topo(plan: &Path, out: &Path, png: Option<&Path>) -> anyhow::Result<()> {
    let g =
        TopoGraph::from_plan(read_plan(plan)?).with_context(|| format!("analysing {}", plan.display()))?;
    vfnav_eval::ensure_parent(out)?;
    g.write_json(out)?;
    if let Some(p) = png {
        vfnav_eval::ensure_parent(p)?;
        let mut key = vec![
            ("room node (its number)".to_string(), [40, 40, 40]),
            ("door edge".to_string(), vfnav_floorplan::palette::PATH),
            ("door".to_string(), vfnav_floorplan::palette::DOOR),
        ];
        key.extend(vfnav_floorplan::plan_key());
        save_with_key(draw_graph(&g).image(), &key, p)?;
    }
    let comps = g.components();
    println!(
        "{}: {} rooms, {} door edges, {} connected piece{}{}",
        out.display(),
        g.graph().node_count(),
        g.graph().edge_count(),
        comps.len(),
        if comps.len() == 1 { "" } else { "s" },
        if comps.len() > 1 {
            format!(" (rooms not reachable from the largest: {:?})", comps[1..].concat())
        } else {
            String::new()
        }
    );
    // Doors that lead into no room, or into nothing on one side: off every wall, or facing one.
    let stray: Vec<String> = g
        .building()
        .doors()
        .iter()
        .filter(|d| {
            let room = |s: &vfnav_floorplan::Side| matches!(s, vfnav_floorplan::Side::Room(_));
            d.sides.contains(&vfnav_floorplan::Side::Nothing) || !d.sides.iter().any(room)
        })
        .map(|d| format!("door {} at ({:.2}, {:.2})", d.door, d.center[0], d.center[1]))
        .collect();
    if !stray.is_empty() {
        println!(
            "  warning: {} door{} lead{} into no room on one side or both (off every wall, or facing a wall): {}",
            stray.len(),
            if stray.len() == 1 { "" } else { "s" },
            if stray.len() == 1 { "s" } else { "" },
            stray.join(", ")
        );
    }
    Ok(())
}

/// Writes `img` with a key of what its colours mean under it.
fn save_with_key(img: &image::RgbImage, key: &[(String, [u8; 3])], path: &Path) -> anyhow::Result<()> {
    vfnav_eval::plot::with_caption_and_key(img, &[], key)
        .save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

/// The key of a path picture.
fn path_key() -> Vec<(String, [u8; 3])> {
    let mut key = vec![
        ("path".to_string(), vfnav_floorplan::palette::PATH),
        ("start".to_string(), vfnav_floorplan::palette::TRUTH),
        ("goal".to_string(), vfnav_floorplan::palette::ESTIMATE),
        ("door passed".to_string(), vfnav_floorplan::palette::DOOR),
    ];
    key.extend(vfnav_floorplan::plan_key());
    key
}

/// Plans from `from` to `to` and prints the path; draws it with `png`.
pub fn plan_path(
    plan: &Path,
    from: Point,
    to: Point,
    method: PathMethod,
    png: Option<&Path>,
) -> anyhow::Result<()> {
    let plan = read_plan(plan)?;
    let g = TopoGraph::from_plan(plan.clone())?;
    match method {
        PathMethod::Topo => {
            let p = g.door_path(from, to)?;
            if let Some(f) = png {
                vfnav_eval::ensure_parent(f)?;
                save_with_key(draw_topo_path(&g, from, to, &p).image(), &path_key(), f)?;
            }
            println!(
                "room {} -> room {}: {} door{} {:?}, {:.2} m (geodesic legs inside rooms)",
                p.from_room,
                p.to_room,
                p.doors.len(),
                if p.doors.len() == 1 { "" } else { "s" },
                p.doors,
                p.cost_m
            );
            for (d, q) in p.doors.iter().zip(&p.points) {
                println!("  door {d} at ({:.2}, {:.2})", q[0], q[1]);
            }
        }
        PathMethod::Astar => {
            let grid = OccupancyGrid::from_plan(&plan, GRID_RES_M, ROBOT_RADIUS_M)?;
            let s = grid.nearest_free(from, 0.5).with_context(|| {
                format!("--from ({:.2}, {:.2}) is not within 0.5 m of free space", from[0], from[1])
            })?;
            let t = grid.nearest_free(to, 0.5).with_context(|| {
                format!("--to ({:.2}, {:.2}) is not within 0.5 m of free space", to[0], to[1])
            })?;
            let p = astar(&grid, s, t).ok_or(vfnav_topo::TopoError::NoGridPath { from, to })?;
            let pts: Vec<Point> = p.cells.iter().map(|&c| grid.center(c)).collect();
            if let Some(f) = png {
                vfnav_eval::ensure_parent(f)?;
                save_with_key(draw_points_path(&g, &pts).image(), &path_key(), f)?;
            }
            println!(
                "A* on the plan-only grid ({GRID_RES_M} m cells, robot radius {ROBOT_RADIUS_M} m): {:.2} m, {} cells, {} expansions",
                p.length_m(&grid),
                p.cells.len(),
                p.expansions
            );
        }
    }
    Ok(())
}

fn time_ms(mut f: impl FnMut(), min_s: f64) -> (f64, usize) {
    let t0 = Instant::now();
    let mut n = 0;
    while n == 0 || t0.elapsed().as_secs_f64() < min_s {
        f();
        n += 1;
    }
    (t0.elapsed().as_secs_f64() * 1e3 / n as f64, n)
}

/// A* from scratch against D* Lite repair, and the cost field the `astar` baseline walks, on
/// `plan`: start and goal are the anchors of the two rooms farthest apart; the change blocks a
/// 0.6 m square on the path, 40 % of the way.
pub fn bench_plan(plan: &Path, seconds: f64, json: bool) -> anyhow::Result<()> {
    let plan_v = read_plan(plan)?;
    let g = TopoGraph::from_plan(plan_v.clone())?;
    let grid = OccupancyGrid::from_plan(&plan_v, GRID_RES_M, ROBOT_RADIUS_M)?;
    let anchors: Vec<Point> = g.rooms().map(|r| r.anchor).collect();
    let mut best: Option<(f64, usize, usize)> = None;
    for a in 0..anchors.len() {
        for b in a + 1..anchors.len() {
            let (Some(s), Some(t)) = (grid.nearest_free(anchors[a], 0.5), grid.nearest_free(anchors[b], 0.5))
            else {
                continue;
            };
            if let Some(p) = astar(&grid, s, t)
                && best.is_none_or(|(c, _, _)| p.cost > c)
            {
                best = Some((p.cost, s, t));
            }
        }
    }
    let Some((_, s, t)) = best else {
        bail!("{}: no two rooms joined on the occupancy grid", plan.display())
    };
    let first = astar(&grid, s, t).context("path")?;
    let (astar_ms, _) = time_ms(
        || {
            std::hint::black_box(astar(&grid, s, t));
        },
        seconds,
    );
    // The same search with its arrays kept between calls.
    let mut kept = AstarSearch::default();
    let (astar_kept_ms, _) = time_ms(
        || {
            std::hint::black_box(kept.search(&grid, s, t));
        },
        seconds,
    );
    if kept.search(&grid, s, t).as_ref() != Some(&first) {
        bail!("the kept A* search and a fresh one disagree: a bug; please report it");
    }
    // What the `astar` baseline does: the costs to the goal from every cell, once per episode,
    // then each step the first 1.5 m of a shortest path down them.
    let (field_ms, _) = time_ms(
        || {
            std::hint::black_box(CostField::new(&grid, t, CellWindow::all(&grid)));
        },
        seconds,
    );
    let field = CostField::new(&grid, t, CellWindow::all(&grid)).context("cost field")?;
    let (walk_us, _) = time_ms(
        || {
            std::hint::black_box(field.shortest_cells(&grid, s, 1.5));
        },
        seconds.min(0.5),
    );
    let walk_us = walk_us * 1e3;
    if (field.cost(&grid, s) - first.cost).abs() > 1e-6 {
        bail!("the cost field and A* disagree on the path's cost: a bug; please report it");
    }
    let mut d = DStarLite::new(grid.clone(), s, t);
    let t0 = Instant::now();
    let dfirst = d.path().context("D* Lite path")?;
    let dstar_initial_ms = t0.elapsed().as_secs_f64() * 1e3;
    // The change: a 0.6 m square around the path cell 40 % along.
    let c = first.cells[first.cells.len() * 2 / 5];
    let centre = grid.center(c);
    let half = (0.3 / grid.res).round() as i64;
    let (ci, cj) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
    let mut changes = Vec::new();
    for dj in -half..=half {
        for di in -half..=half {
            let (i, j) = (ci + di, cj + dj);
            if i >= 0 && j >= 0 && (i as usize) < grid.nx && (j as usize) < grid.ny {
                let cell = j as usize * grid.nx + i as usize;
                if cell != s && cell != t {
                    changes.push((cell, true));
                }
            }
        }
    }
    let mut changed = grid.clone();
    for &(cell, b) in &changes {
        changed.set_blocked(cell, b);
    }
    let fresh = astar(&changed, s, t);
    let (astar_after_ms, _) = time_ms(
        || {
            std::hint::black_box(astar(&changed, s, t));
        },
        seconds,
    );
    // Repair timing: clone the solved planner outside the clock each round.
    let mut repair_total = 0.0;
    let mut rounds = 0;
    let mut repaired = None;
    let t_all = Instant::now();
    while rounds == 0 || t_all.elapsed().as_secs_f64() < seconds {
        let mut dd = d.clone();
        let t0 = Instant::now();
        dd.set_cells(&changes);
        let p = dd.path();
        repair_total += t0.elapsed().as_secs_f64();
        rounds += 1;
        repaired = p;
    }
    let repair_ms = repair_total * 1e3 / rounds as f64;
    let same = match (&fresh, &repaired) {
        (Some(a), Some(b)) => (a.cost - b.cost).abs() < 1e-9,
        (None, None) => true,
        _ => false,
    };
    if !same {
        bail!("D* Lite repair and A* disagree on the changed grid: a bug; please report it");
    }
    let report = serde_json::json!({
        "plan": plan_v.name,
        "grid": {"nx": grid.nx, "ny": grid.ny, "res_m": grid.res},
        "from": grid.center(s), "to": grid.center(t),
        "path_m": first.length_m(&grid),
        "blocked_at": centre,
        "astar_ms": astar_ms, "astar_expansions": first.expansions, "astar_kept_ms": astar_kept_ms,
        "cost_field_ms": field_ms, "lookahead_walk_us": walk_us,
        "dstar_initial_ms": dstar_initial_ms, "dstar_initial_expansions": dfirst.expansions,
        "astar_after_change_ms": astar_after_ms,
        "astar_after_change_expansions": fresh.as_ref().map(|p| p.expansions),
        "dstar_repair_ms": repair_ms,
        "dstar_repair_expansions": repaired.as_ref().map(|p| p.expansions),
        "path_after_change_m": fresh.as_ref().map(|p| p.length_m(&changed)),
    });
    if json {
        println!("{report}");
    } else {
        println!(
            "{}: {} × {} cells of {} m; path {:.2} m\n  A* from scratch {:.2} ms ({} expansions), with its arrays kept {:.2} ms\n  cost field from the goal {:.2} ms, then 1.5 m down it {:.1} µs\n  after blocking 0.6 m at 40 %: A* {:.2} ms ({} expansions), D* Lite repair {:.2} ms ({} expansions)",
            plan_v.name,
            grid.nx,
            grid.ny,
            grid.res,
            first.length_m(&grid),
            astar_ms,
            first.expansions,
            astar_kept_ms,
            field_ms,
            walk_us,
            astar_after_ms,
            fresh.as_ref().map_or(0, |p| p.expansions),
            repair_ms,
            repaired.as_ref().map_or(0, |p| p.expansions)
        );
    }
    Ok(())
}
