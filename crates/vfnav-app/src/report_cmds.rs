//! `vfnav tables` (the paper's Tables 1–3 from results files, beside the paper's figures) and
//! `vfnav figure` (Fig. 6: one episode, every method; Fig. 7: truth, CANN and odometry).

use std::path::Path;

use anyhow::{Context, bail};
use vfnav_descriptor::torch::default_cache_dir;
use vfnav_floorplan::{Point, draw_building, palette};
use vfnav_metrics::{LocSummary, NavResults, loc_table, nav_table};
use vfnav_sim::{EpisodeParams, sample_episode};

use vfnav_eval::LocResults;
use vfnav_eval::episode::{EpisodeOptions, PlanContext, draw_episode, run_episode};
use vfnav_eval::plot::with_legend;
use vfnav_models::ModelPaths;
use vfnav_nav::Method;

/// The paper's Table 1 and 2 figures: SR %, SPL %, SoftSPL %, d_G m.
pub fn paper_nav(method: &str) -> Option<[f64; 4]> {
    Some(match method {
        "ddppo-gt" => [78.23, 56.39, 52.88, 1.42],
        "astar" => [63.71, 39.67, 38.79, 1.67],
        "dstar-lite" => [66.13, 47.68, 50.93, 1.43],
        "vfnav-wo-topo" => [79.84, 54.32, 51.83, 1.26],
        "vfnav" => [88.71, 71.54, 68.33, 0.77],
        "vfnav-wo-topo-wo-cann" => [68.95, 44.85, 42.89, 1.75],
        "vfnav-wo-topo-wo-loc" => [43.55, 26.70, 31.39, 1.92],
        _ => return None,
    })
}

/// The paper's Table 3: t_error m, r_error °, recall at 1, 0.5, 0.25 m.
pub fn paper_loc(method: &str) -> Option<[f64; 5]> {
    Some(match method {
        "cann" => [0.18, 12.80, 0.9875, 0.9706, 0.8752],
        "matching" => [0.65, 21.96, 0.8722, 0.8411, 0.7679],
        "odometry" => [0.88, 20.66, 0.7367, 0.5513, 0.3479],
        _ => return None,
    })
}

/// Refuses to put results of different runs into one table: every file must record its
/// provenance, and all must be of one run (seed, plans, models, options) but for their method.
fn check_one_run<'a>(rows: impl Iterator<Item = (&'a str, &'a NavResults)>) -> anyhow::Result<()> {
    let mut first: Option<(&str, &vfnav_metrics::Provenance)> = None;
    for (file, r) in rows {
        let Some(p) = &r.provenance else {
            bail!(
                "{file} records no provenance (seed, options, plans, models), so it cannot be checked against the other rows of its table; rerun it"
            );
        };
        match first {
            None => first = Some((file, p)),
            Some((f0, p0)) => p0.check_same_run(p, f0, file).context("one table holds one run's results")?,
        }
    }
    Ok(())
}

/// Markdown tables from a folder of `nav-<set>-<method>.json` and `loc-<method>.json` files; the
/// files of one set must be of one run ([`check_one_run`]).
pub fn tables(dir: &Path) -> anyhow::Result<String> {
    let mut nav: Vec<(String, NavResults)> = Vec::new();
    let mut files: Vec<String> = Vec::new();
    let mut loc: Vec<(String, LocResults)> = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    names.sort();
    for p in names {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        if let Some(rest) = stem.strip_prefix("nav-") {
            let set = rest.split('-').next().unwrap_or("").to_owned();
            nav.push((set, NavResults::from_json(&p.display().to_string(), &text)?));
            files.push(p.display().to_string());
        } else if stem.starts_with("loc-") {
            let r: LocResults = serde_json::from_str(&text)
                .with_context(|| format!("{}: not loc-eval output", p.display()))?;
            loc.push((r.method.clone(), r));
        }
    }
    if nav.is_empty() && loc.is_empty() {
        bail!("{}: no nav-*.json or loc-*.json results", dir.display());
    }
    let order = |m: &str| Method::ALL.iter().position(|x| x.name() == m).unwrap_or(99);
    let mut out = String::new();
    let mut sets: Vec<String> = nav.iter().map(|(s, _)| s.clone()).collect();
    sets.dedup();
    for set in &sets {
        check_one_run(
            nav.iter().zip(&files).filter(|((s, _), _)| s == set).map(|((_, r), f)| (f.as_str(), r)),
        )?;
        let mut rows: Vec<NavResults> =
            nav.iter().filter(|(s, _)| s == set).map(|(_, r)| r.clone()).collect();
        rows.sort_by_key(|r| order(&r.method));
        let t1: Vec<NavResults> = rows
            .iter()
            .filter(|r| {
                ["ddppo-gt", "astar", "dstar-lite", "vfnav-wo-topo", "vfnav"].contains(&r.method.as_str())
            })
            .cloned()
            .collect();
        let t2: Vec<NavResults> = rows.iter().filter(|r| r.method.starts_with("vfnav")).cloned().collect();
        out.push_str(&format!(
            "#### Table 1 ({set}): navigation, ours (paper's figure)\n\n{}\n",
            nav_table(&t1, &paper_nav)
        ));
        out.push_str(&format!(
            "#### Table 2 ({set}): ablation, ours (paper's figure)\n\n{}\n",
            nav_table(&t2, &paper_nav)
        ));
        let locs: Vec<(String, LocSummary)> =
            rows.iter().filter_map(|r| r.localization.clone().map(|l| (r.method.clone(), l))).collect();
        if !locs.is_empty() {
            out.push_str(&format!(
                "Localization during these navigation episodes ({set}):\n\n{}\n",
                loc_table(&locs, &|_| None)
            ));
        }
    }
    if !loc.is_empty() {
        let order = |m: &str| ["cann", "matching", "odometry"].iter().position(|x| *x == m).unwrap_or(9);
        loc.sort_by_key(|(m, _)| order(m));
        let km: Vec<String> = loc
            .iter()
            .map(|(m, r)| {
                format!(
                    "{m}: {} trajectories, {:.2} km, {} steps",
                    r.trajectories,
                    r.distance_m / 1e3,
                    r.steps
                )
            })
            .collect();
        let rows: Vec<(String, LocSummary)> =
            loc.iter().filter_map(|(m, r)| r.localization.clone().map(|l| (m.clone(), l))).collect();
        out.push_str(&format!(
            "#### Table 3: localization along shortest-path trajectories, ours (paper's figure)\n\n{}\n{}\n",
            loc_table(&rows, &paper_loc),
            km.join("; ")
        ));
    }
    Ok(out)
}

/// Colours of the methods in Fig. 6.
fn method_color(m: Method) -> [u8; 3] {
    match m {
        Method::Vfnav => [220, 30, 30],
        Method::VfnavWoTopo => [240, 140, 20],
        Method::VfnavWoTopoWoCann => [150, 60, 200],
        Method::VfnavWoTopoWoLoc => [30, 80, 220],
        Method::DdppoGt => [0, 0, 0],
        Method::Astar => [20, 160, 60],
        Method::DstarLite => [0, 170, 190],
    }
}

/// Fig. 6: one episode of `plan`, every method's true trajectory on the plan; Fig. 7: the
/// `vfnav` run's ground truth, estimate and odometry. Each run is the one `vfnav eval` makes of
/// that episode (same seeds).
pub fn figures(plan: &Path, models: &Path, episode: u64, seed: u64, out_dir: &Path) -> anyhow::Result<()> {
    let plan = vfnav_eval::read_plan(plan)?;
    let models = ModelPaths::new(models)?;
    vfnav_models::set_threads(1);
    let enc = models.encoders()?;
    let mut ctl = models.controller()?;
    let ctx = PlanContext::new(&plan, seed, Some(&enc), Some(&default_cache_dir()))?;
    let ep = sample_episode(&ctx.world, seed, episode, &EpisodeParams::evaluation())
        .with_context(|| format!("plan {}: cannot sample episode {episode}", plan.name))?;
    let goal: Point = ep.goal;
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let mut canvas = draw_building(ctx.world.building(), 40.0);
    vfnav_sim::draw_furniture(&mut canvas, ctx.world.scene());
    let opts = EpisodeOptions { record_trajectory: true, ..EpisodeOptions::default() };
    let mut legend = Vec::new();
    let mut fig7 = None;
    let env_seed = vfnav_eval::episode_env_seed(&plan.name, seed, episode);
    for m in Method::ALL {
        let log = run_episode(&ctx, Some(&enc), &mut ctl, ep.clone(), m, &opts, env_seed)?;
        let pts: Vec<Point> = log.trajectory.iter().map(|p| [p.truth[0], p.truth[1]]).collect();
        canvas.polyline(&pts, 2.5, method_color(m));
        legend.push((
            m,
            format!(
                "{} {} SPL {:.2}",
                m.name(),
                if log.record.success { "ok" } else { "fail" },
                log.record.spl
            ),
        ));
        if m == Method::Vfnav {
            fig7 = Some(log);
        }
    }
    canvas.disc([ep.start.x, ep.start.y], 7.0, palette::TRUTH);
    canvas.cross(goal, 14.0, 3.0, palette::ESTIMATE);
    let lines: Vec<(String, [u8; 3])> = legend.into_iter().map(|(m, s)| (s, method_color(m))).collect();
    let img = with_legend(canvas.image(), &lines);
    let f6 = out_dir.join("fig6-methods.png");
    img.save(&f6).with_context(|| format!("writing {}", f6.display()))?;
    if let Some(log) = fig7 {
        let c = draw_episode(&ctx, &log, goal);
        let caption: Vec<_> = vfnav_eval::episode_caption(&log)
            .into_iter()
            .map(|l| (format!("vfnav: {l}"), [0, 0, 0]))
            .collect();
        let img =
            vfnav_eval::plot::with_caption_and_key(c.image(), &caption, &vfnav_eval::episode::episode_key());
        let f7 = out_dir.join("fig7-localization.png");
        img.save(&f7).with_context(|| format!("writing {}", f7.display()))?;
    }
    println!("wrote {} and fig7-localization.png", f6.display());
    Ok(())
}

/// `vfnav cache`: lists the cache files of `dir` (oldest first) with their sizes, or removes them.
pub fn cache(dir: &Path, clear: bool) -> anyhow::Result<()> {
    use vfnav_descriptor::cache;
    let what = |e: std::io::Error| anyhow::Error::new(e).context(format!("cache folder {}", dir.display()));
    if clear {
        let removed = cache::clear(dir).map_err(what)?;
        let bytes: u64 = removed.iter().map(|f| f.bytes).sum();
        println!("{}: removed {} files, {:.1} MB", dir.display(), removed.len(), bytes as f64 / 1e6);
        return Ok(());
    }
    let files = cache::files(dir).map_err(what)?;
    let now = std::time::SystemTime::now();
    for f in &files {
        let age = now.duration_since(f.modified).map_or(0.0, |d| d.as_secs_f64() / 3600.0);
        let name = f.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        println!("{name}  {:.1} MB  {age:.1} h old", f.bytes as f64 / 1e6);
    }
    let total: u64 = files.iter().map(|f| f.bytes).sum();
    println!(
        "{}: {} files, {:.1} MB (cap {:.1} GB, `$VFNAV_CACHE_MAX_GB`)",
        dir.display(),
        files.len(),
        total as f64 / 1e6,
        cache::max_bytes() as f64 / 1e9
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::tables;
    use vfnav_metrics::{EpisodeOutcome, EpisodeRecord, NavResults, Provenance};

    fn results(method: &str, seed: u64) -> String {
        let o = EpisodeOutcome { success: true, geodesic_m: 5.0, path_m: 6.0, d_start_m: 5.0, d_end_m: 0.1 };
        let prov = Provenance {
            vfnav_version: "0.1.0".into(),
            seed,
            shard: None,
            plans: [("h".to_string(), "00000000000000aa".to_string())].into(),
            models: Default::default(),
            options: serde_json::json!({ "episodes_per_plan": 1 }),
        };
        NavResults::aggregate(method, vec![EpisodeRecord::new("h", 0, &o, 30, 0)], None)
            .with_provenance(prov)
            .to_json()
    }

    #[test]
    fn one_table_holds_one_runs_results() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
        write("nav-houses-vfnav.json", &results("vfnav", 0));
        write("nav-houses-astar.json", &results("astar", 0));
        let t = tables(dir.path()).unwrap();
        assert!(t.contains("`vfnav`") && t.contains("`astar`"), "{t}");
        // Another seed in the same set is refused, naming the field.
        write("nav-houses-astar.json", &results("astar", 1));
        let e = format!("{:#}", tables(dir.path()).unwrap_err());
        assert!(e.contains("`seed` differ"), "{e}");
        // A file without provenance cannot be checked, so it is refused too.
        let mut bare: serde_json::Value = serde_json::from_str(&results("astar", 0)).unwrap();
        bare.as_object_mut().unwrap().remove("provenance");
        write("nav-houses-astar.json", &bare.to_string());
        assert!(format!("{:#}", tables(dir.path()).unwrap_err()).contains("records no provenance"));
        // Another set is another table: its own run.
        write("nav-houses-astar.json", &results("astar", 0));
        write("nav-r2v-vfnav.json", &results("vfnav", 7));
        assert!(tables(dir.path()).is_ok());
    }
}
