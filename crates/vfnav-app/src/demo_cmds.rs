//! `vfnav demo` and `vfnav bench step` / `bench score`.

use std::path::Path;

use anyhow::{Context, bail};
use vfnav_descriptor::torch::default_cache_dir;
use vfnav_floorplan::FloorPlan;
use vfnav_metrics::NavResults;
use vfnav_sim::{EpisodeParams, sample_episode, stable_hash};

use vfnav_eval::episode::{EpisodeOptions, PlanContext, draw_episode, run_episode};
use vfnav_eval::{summary_line, write_atomic};
use vfnav_models::ModelPaths;
use vfnav_nav::Method;

/// The committed real plan of the demo (an R2V apartment).
pub const DEMO_R2V: &str = "fixtures/plans/r2v/plans/03/b1/679c72ca802a4390dc1b2d60f792/0004.txt";

/// Loads a plan file (`vfnav-floorplan/1`) or, with none given, imports the demo's R2V plan.
fn demo_plan(plan: Option<&Path>) -> anyhow::Result<FloorPlan> {
    match plan {
        Some(p) => vfnav_eval::read_plan(p),
        None => {
            let text = std::fs::read_to_string(DEMO_R2V).with_context(|| {
                format!("reading {DEMO_R2V} (run from the repository root, or give --plan)")
            })?;
            Ok(vfnav_floorplan::import_r2v(
                &text,
                &vfnav_floorplan::R2vParams { m_per_px: None, name: "r2v-demo".into() },
            )?
            .plan)
        }
    }
}

/// `vfnav demo`: one navigation episode with the committed models, metrics printed, a trajectory
/// picture and results.json written to `out`.
pub fn demo(
    plan: Option<&Path>,
    models: &Path,
    out: &Path,
    seed: u64,
    method: Method,
) -> anyhow::Result<NavResults> {
    let plan = demo_plan(plan)?;
    let models = ModelPaths::new(models)?;
    let enc = models.encoders()?;
    let mut ctl = models.controller()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let ctx = PlanContext::new(&plan, seed, Some(&enc), Some(&default_cache_dir()))?;
    let ep = sample_episode(&ctx.world, seed, 0, &EpisodeParams::evaluation())
        .with_context(|| format!("plan {}: cannot sample a navigation episode", plan.name))?;
    let (goal, start, geo) = (ep.goal, ep.start, ep.geodesic_m);
    println!(
        "{}: from ({:.2}, {:.2}) to ({:.2}, {:.2}), {:.2} m apart along the shortest path",
        plan.name, start.x, start.y, goal[0], goal[1], geo
    );
    let opts = EpisodeOptions { record_trajectory: true, ..EpisodeOptions::default() };
    vfnav_models::set_threads(1);
    let log = run_episode(&ctx, Some(&enc), &mut ctl, ep, method, &opts, stable_hash(b"demo"))?;
    let png = out.join("trajectory.png");
    let caption: Vec<_> = vfnav_eval::episode_caption(&log).into_iter().map(|l| (l, [0, 0, 0])).collect();
    vfnav_eval::plot::with_caption_and_key(
        draw_episode(&ctx, &log, goal).image(),
        &caption,
        &vfnav_eval::episode::episode_key(),
    )
    .save(&png)
    .with_context(|| format!("writing {}", png.display()))?;
    ctx.map.topo().write_json(&out.join("topo.json"))?;
    let res = NavResults::aggregate(method.name(), vec![log.record.clone()], log.loc.clone());
    write_atomic(&out.join("results.json"), &(res.to_json() + "\n"))?;
    println!("{}", summary_line(&res));
    println!(
        "{} steps, {:.1} ms per step (render + encode + localize + plan + act); wrote {}",
        log.record.steps,
        log.times.total_ms() / log.record.steps.max(1) as f64,
        png.display()
    );
    Ok(res)
}

/// `vfnav bench step`: the whole navigation step of `vfnav` and its parts, one thread.
pub fn bench_step(plan: &Path, models: &Path, steps: u64, json: bool) -> anyhow::Result<()> {
    let plan = vfnav_eval::read_plan(plan)?;
    let models = ModelPaths::new(models)?;
    vfnav_models::set_threads(1);
    let enc = models.encoders()?;
    let mut ctl = models.controller()?;
    let ctx = PlanContext::new(&plan, 0, Some(&enc), Some(&default_cache_dir()))?;
    let mut total = vfnav_nav::StepTimes::default();
    let mut n = 0u64;
    let mut k = 0u64;
    while n < steps {
        let ep = sample_episode(&ctx.world, 0, k, &EpisodeParams::evaluation())?;
        let log = run_episode(&ctx, Some(&enc), &mut ctl, ep, Method::Vfnav, &EpisodeOptions::default(), k)?;
        total += log.times;
        n += log.record.steps;
        k += 1;
    }
    let per = |v: f64| v / n as f64;
    let report = serde_json::json!({
        "plan": plan.name, "steps": n, "episodes": k,
        "step_ms": per(total.total_ms()),
        "parts_ms": {
            "simulate_and_render": per(total.sim_ms), "image_descriptor": per(total.describe_ms),
            "score_map": per(total.score_ms), "localizer": per(total.localize_ms),
            "planner": per(total.plan_ms), "policy": per(total.act_ms),
        },
    });
    if json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// `vfnav bench score`: the full score map and its best cell against
/// [`vfnav_descriptor::MapDescriptors::best_window`] (what matching reads), on panoramas from the
/// start poses of evaluation episodes, one thread. Both must find the same cell; the report has
/// both times and the share of points the bounds left to score. With `max_points`, also the
/// budgeted search ([`vfnav_descriptor::MapDescriptors::best_window_within`]): its times, and in
/// how many views it found the full map's cell and said it was complete.
pub fn bench_score(
    plan: &Path,
    models: &Path,
    views: u64,
    max_points: Option<usize>,
    json: bool,
) -> anyhow::Result<()> {
    use std::time::Instant;
    use vfnav_descriptor::ScoreMap;
    use vfnav_sim::{Env, EnvConfig};
    let plan = vfnav_eval::read_plan(plan)?;
    let models = ModelPaths::new(models)?;
    vfnav_models::set_threads(1);
    let enc = models.encoders()?;
    let ctx = PlanContext::new(&plan, 0, Some(&enc), Some(&default_cache_dir()))?;
    let (map, peak) = match (ctx.map.descriptors(), ctx.map.peak()) {
        (Some(m), Some(p)) => (m, p),
        _ => bail!("plan {} has no map descriptors", plan.name),
    };
    let cfg = EnvConfig {
        panorama: Some((enc.config().width as usize, enc.config().height as usize)),
        forward: None,
        jitter: false,
        ..EnvConfig::default()
    };
    let mut env = Env::new(std::sync::Arc::clone(&ctx.world), cfg, 0);
    let (mut full_ms, mut best_ms, mut exact, mut differ) = (0.0, 0.0, 0usize, 0u64);
    let mut per_view = Vec::with_capacity(views as usize);
    let (mut capped, mut same, mut complete) = (Vec::new(), 0u64, 0u64);
    let mut win = ScoreMap::zeros(map.spec(), map.v);
    for k in 0..views {
        let ep = sample_episode(&ctx.world, 0, k, &EpisodeParams::evaluation())?;
        env.reset(ep)?;
        let pano = env.observation().panorama.as_ref().context("no panorama")?;
        let desc = enc.describe(pano)?;
        let t0 = Instant::now();
        let grid = map.score_map(&desc)?.grid_scores();
        // The first best cell, as matching's scan keeps it.
        let top = (0..grid.len()).fold(0, |b, c| if grid[c] > grid[b] { c } else { b });
        full_ms += t0.elapsed().as_secs_f64() * 1e3;
        let t0 = Instant::now();
        let b = map.best_window(peak, &desc, 4, &mut win)?.context("a map without points")?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        best_ms += ms;
        per_view.push(ms);
        exact += b.exact_points;
        if map.spec().index(b.i, b.j) != top {
            differ += 1;
        }
        if let Some(cap) = max_points {
            let t0 = Instant::now();
            let w = map.best_window_within(peak, &desc, 0, &mut win, cap)?.context("a map without points")?;
            capped.push(t0.elapsed().as_secs_f64() * 1e3);
            same += u64::from(map.spec().index(w.i, w.j) == top);
            complete += u64::from(w.complete);
        }
    }
    if differ > 0 {
        bail!("best_window found another cell than the full map in {differ} of {views} views");
    }
    let n = views.max(1) as f64;
    // The median and the slowest of a run's per-view times (0 without views).
    let median_max = |t: &mut Vec<f64>| {
        t.sort_by(f64::total_cmp);
        (t.get(t.len() / 2).copied().unwrap_or(0.0), t.last().copied().unwrap_or(0.0))
    };
    let (median, max) = median_max(&mut per_view);
    let budget = max_points.map(|cap| {
        let mean = capped.iter().sum::<f64>() / n;
        let (median, max) = median_max(&mut capped);
        serde_json::json!({
            "max_points": cap, "mean_ms": mean, "median_ms": median, "max_ms": max,
            "same_cell_as_full_map": same, "complete": complete,
        })
    });
    let report = serde_json::json!({
        "plan": plan.name, "views": views, "points": map.len(),
        "full_map_and_argmax_ms": full_ms / n, "best_window_ms": best_ms / n,
        "best_window_median_ms": median, "best_window_max_ms": max,
        "speedup": full_ms / best_ms.max(1e-9),
        "points_scored_share": exact as f64 / n / map.len().max(1) as f64,
        "budgeted": budget,
    });
    if json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
