//! `vfnav eval` and `vfnav merge`: the navigation benchmark over plans, sharded, resumable, with
//! per-episode pictures and trajectories.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use vfnav_descriptor::torch::{Encoders, default_cache_dir};
use vfnav_floorplan::FloorPlan;
use vfnav_metrics::{EpisodeRecord, LocAccumulator, NavResults, Provenance, hash_hex};
use vfnav_sim::{EpisodeParams, sample_episode, stable_hash};

use crate::config::RunConfig;
use crate::episode::{EpisodeOptions, Nets, PlanContext, draw_episode, run_episode_with};
use crate::files::{collect_plans, open_partial, partial_path, read_partial, write_atomic};
use crate::perturb::Perturbation;
use crate::work::{bar, work_queue};
use vfnav_models::Batcher;
use vfnav_models::ModelPaths;
use vfnav_nav::{Init, Method};
use vfnav_policy::TorchController;

/// Settings of an evaluation: what a partial run must match to be resumed, and what results.json
/// records as its provenance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSettings {
    /// Method name.
    pub method: String,
    /// Version, seed, shard, plan and model hashes, and [`EvalOptions`] as `options`.
    pub provenance: Provenance,
}

/// The options of an evaluation besides its seed and shard (`provenance.options`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Episodes per plan.
    pub episodes_per_plan: u64,
    /// `known` or `global`.
    pub init: String,
    /// Episodes side by side per core with batched network calls (results depend on it).
    pub batch: usize,
    /// Step limit.
    pub max_steps: usize,
    /// The step budget per forward step of geodesic, when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps_per_m: Option<f64>,
    /// The shortest start–goal geodesic, when not the protocol's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_geodesic_m: Option<f64>,
    /// Whether a door of each episode's path was shut at run time (`--shut-door`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shut_door: bool,
    /// Whether the robot was carried elsewhere halfway (`--kidnap`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub kidnap: bool,
    /// The robustness factor (`--perturb`), when one is applied.
    #[serde(default, skip_serializing_if = "is_none")]
    pub perturb: Perturbation,
    /// The navigator's options and the research knobs.
    pub config: RunConfig,
}

fn is_none(p: &Perturbation) -> bool {
    *p == Perturbation::None
}

/// The step limit of an episode of geodesic length `geodesic_m` (see [`EvalJob::max_steps_per_m`]).
pub fn step_budget(max_steps: usize, per_m: Option<f64>, geodesic_m: f64) -> usize {
    per_m.map_or(max_steps, |k| max_steps.max((k * geodesic_m / STEP_M).ceil() as usize))
}

/// The robot's forward step, m (docs/PROTOCOL.md).
const STEP_M: f64 = 0.25;

/// The largest `--batch`: a pass of that many panoramas is about 100 MB of input.
pub const MAX_BATCH: usize = 64;

/// The provenance of an evaluation of `plans` with the models in `models`.
/// Model file → hash of its bytes, for the provenance.
pub(crate) fn model_hashes(models: &Path) -> anyhow::Result<std::collections::BTreeMap<String, String>> {
    hashes_of(models, vfnav_models::MODEL_FILES)
}

/// File → hash of its bytes, for `files` of the models folder `models`.
pub(crate) fn hashes_of(
    models: &Path,
    files: &[&str],
) -> anyhow::Result<std::collections::BTreeMap<String, String>> {
    let mut out = std::collections::BTreeMap::new();
    for f in files {
        let path = models.join(f);
        let bytes = std::fs::read(&path).with_context(|| format!("reading model {}", path.display()))?;
        out.insert((*f).to_string(), hash_hex(&bytes));
    }
    Ok(out)
}

fn provenance(job: &EvalJob, plans: &[FloorPlan], models: &Path) -> anyhow::Result<Provenance> {
    let model_hashes = model_hashes(models)?;
    let options = EvalOptions {
        episodes_per_plan: job.episodes_per_plan,
        init: format!("{:?}", job.init).to_lowercase(),
        batch: job.batch,
        max_steps: job.max_steps,
        max_steps_per_m: job.max_steps_per_m,
        min_geodesic_m: job.min_geodesic_m,
        shut_door: job.shut_door,
        kidnap: job.kidnap,
        perturb: job.perturb,
        config: job.config.clone(),
    };
    Ok(Provenance {
        vfnav_version: env!("CARGO_PKG_VERSION").into(),
        seed: job.seed,
        shard: job.shard.map(|(i, n)| [i, n]),
        plans: plans.iter().map(|p| (p.name.clone(), hash_hex(p.to_json().as_bytes()))).collect(),
        models: model_hashes,
        options: serde_json::to_value(&options)?,
    })
}

/// The provenance `job` would record (what its results file must hold to be the same run).
pub(crate) fn provenance_of(job: &EvalJob) -> anyhow::Result<Provenance> {
    provenance(job, &collect_plans(&job.plans)?, &job.models)
}

/// Parses `I/N`.
pub fn parse_shard(s: &str) -> anyhow::Result<(u64, u64)> {
    let (a, b) = s.split_once('/').with_context(|| format!("--shard `{s}`: expected I/N, e.g. 0/4"))?;
    let (i, n): (u64, u64) = (
        a.trim().parse().with_context(|| format!("--shard `{s}`: I is not a number"))?,
        b.trim().parse().with_context(|| format!("--shard `{s}`: N is not a number"))?,
    );
    if n == 0 || i >= n {
        bail!("--shard `{s}`: need 0 <= I < N");
    }
    Ok((i, n))
}

/// One line of the partial file.
#[derive(Serialize, Deserialize)]
struct PartialLine {
    record: EpisodeRecord,
    loc: Option<LocAccumulator>,
}

/// What `vfnav eval` is asked to do.
#[derive(Clone, Debug)]
pub struct EvalJob {
    /// Plan files or folders.
    pub plans: Vec<PathBuf>,
    /// The method.
    pub method: Method,
    /// Episodes per plan.
    pub episodes_per_plan: u64,
    /// Seed.
    pub seed: u64,
    /// results.json to write.
    pub out: PathBuf,
    /// Localization start.
    pub init: Init,
    /// Models folder.
    pub models: PathBuf,
    /// Per-episode trajectory pictures and per-step CSVs (true pose, estimate, odometry), and
    /// `METHOD-episodes.jsonl` with each episode's record and localization figures.
    pub plots: Option<PathBuf>,
    /// `(I, N)`: only episodes with global index ≡ I (mod N).
    pub shard: Option<(u64, u64)>,
    /// The navigator's options and the research knobs (`--config`).
    pub config: RunConfig,
    /// Step limit of an episode.
    pub max_steps: usize,
    /// With `Some(K)`, an episode's step limit is `max(max_steps, ⌈K · geodesic / 0.25 m⌉)`: a
    /// budget that grows with the building (`--max-steps-per-m`).
    pub max_steps_per_m: Option<f64>,
    /// The shortest start–goal geodesic of an episode, m (`None`: the protocol's 3 m;
    /// `--min-geodesic-m`).
    pub min_geodesic_m: Option<f64>,
    /// Shut one door of each episode's door path in the world, the plan keeping it open (drawn
    /// per episode; episodes within one room are unchanged). `--shut-door`.
    pub shut_door: bool,
    /// Carry the robot, unknown to it, to a random place in another room once it has driven half
    /// the episode's geodesic (`--kidnap`).
    pub kidnap: bool,
    /// One robustness factor applied to every episode (`--perturb`).
    pub perturb: Perturbation,
    /// Episodes run side by side per core, their image-encoder and policy calls batched (1: one
    /// episode per core, every call on its own; see `crate::batch`). Results depend on it.
    pub batch: usize,
}

/// The default of `vfnav eval --batch`.
pub const DEFAULT_BATCH: usize = 1;

/// The legend above an episode's picture: outcome, steps and collisions; for a localizing
/// method, the mean position error and the share of steps within 1 m.
pub fn episode_caption(log: &crate::episode::EpisodeLog) -> Vec<String> {
    let r = &log.record;
    let mut lines = vec![format!(
        "{} SPL {:.2}, {} steps, {} collisions",
        if r.success { "success" } else { "fail" },
        r.spl,
        r.steps,
        r.collisions
    )];
    if let Some(l) = log.loc.as_ref().and_then(LocAccumulator::summary) {
        lines.push(format!("pose error {:.2} m, {:.0}% of steps < 1 m", l.t_error_m, 100.0 * l.recall_1m));
    }
    lines
}

/// The simulator's (and the action sampler's) seed of navigation episode `episode` of `plan`
/// under `seed`: what `vfnav eval` runs, so `vfnav figure` can replay the same episode.
pub fn episode_env_seed(plan: &str, seed: u64, episode: u64) -> u64 {
    stable_hash(format!("{plan}/{seed}/{episode}").as_bytes())
}

/// Runs an evaluation, resumable: finished episodes go to `OUT.partial.jsonl` as they finish, and
/// a rerun with the same settings skips them. results.json is written only when every episode is
/// done (through a temporary file, so a reader never sees half of it).
pub fn eval(job: &EvalJob) -> anyhow::Result<NavResults> {
    let plans = collect_plans(&job.plans)?;
    if job.episodes_per_plan == 0 {
        bail!("--episodes-per-plan must be at least 1");
    }
    anyhow::ensure!(
        (1..=MAX_BATCH).contains(&job.batch),
        "--batch must be between 1 and {MAX_BATCH}, got {}",
        job.batch
    );
    if let Some(k) = job.max_steps_per_m
        && !(k.is_finite() && k > 0.0 && k <= 1000.0)
    {
        bail!("--max-steps-per-m must be a number in (0, 1000], got {k}");
    }
    if let Some(d) = job.min_geodesic_m
        && !(d.is_finite() && (0.5..=500.0).contains(&d))
    {
        bail!("--min-geodesic-m must be a distance in [0.5, 500] m, got {d}");
    }
    let episode_params = {
        let protocol = EpisodeParams::evaluation();
        EpisodeParams { min_geodesic_m: job.min_geodesic_m.unwrap_or(protocol.min_geodesic_m), ..protocol }
    };
    let localizes = job.method.localization().is_visual() && !job.config.true_pose;
    if job.init == Init::Global && !localizes {
        bail!(
            "--init global needs a method that localizes from images (vfnav, vfnav-wo-topo, vfnav-wo-topo-wo-cann, astar, dstar-lite); {} {}",
            job.method.name(),
            if job.config.true_pose {
                "is given the true pose by the config"
            } else {
                "knows its start by design"
            }
        );
    }
    let models = ModelPaths::new(&job.models)?;
    let settings =
        EvalSettings { method: job.method.name().into(), provenance: provenance(job, &plans, &job.models)? };
    let partial = partial_path(&job.out);
    let previous = read_partial::<EvalSettings, PartialLine>(&partial, &settings, "results")?;
    let resumed = previous.is_some();
    let mut done: Vec<PartialLine> = previous.unwrap_or_default();
    let finished: BTreeSet<(String, u64)> =
        done.iter().map(|l| (l.record.plan.clone(), l.record.episode)).collect();
    // The jobs of this shard not yet done.
    let mut todo: Vec<(usize, u64)> = Vec::new();
    for (pi, p) in plans.iter().enumerate() {
        for e in 0..job.episodes_per_plan {
            let g = pi as u64 * job.episodes_per_plan + e;
            if job.shard.is_some_and(|(i, n)| g % n != i) {
                continue;
            }
            if !finished.contains(&(p.name.clone(), e)) {
                todo.push((pi, e));
            }
        }
    }
    let total = todo.len() as u64 + done.len() as u64;
    let pb = bar(total, "episodes");
    pb.set_position(done.len() as u64);
    if let Some(dir) = &job.plots {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    vfnav_models::set_threads(1);
    let main_enc = models.encoders()?;
    // A model that does not load refuses the run before anything is written.
    drop(models.controller()?);
    let visual = job.method.localization().is_visual() && !job.config.true_pose;
    let opts = EpisodeOptions {
        nav: job.config.navigator.clone(),
        pose_gt: job.config.true_pose,
        init: job.init,
        record_trajectory: job.plots.is_some(),
        record_replay: job.plots.is_some(),
        max_steps: job.max_steps,
        actions: job.config.actions,
        temperature: job.config.temperature,
        shut_door: job.shut_door,
        kidnap: job.kidnap,
        perturb: job.perturb,
    };
    let cache = default_cache_dir();
    let started = std::time::Instant::now();
    // Every plan's context first (each built once, one plan per core at a time: map descriptors
    // may be computed and cached), then one queue of all episodes for all workers, so that no
    // core waits at the end of a plan for its last episode.
    let needed: Vec<usize> = (0..plans.len()).filter(|pi| todo.iter().any(|(p, _)| p == pi)).collect();
    let prepared = work_queue(
        &needed,
        rayon::current_num_threads().max(1),
        || Ok(()),
        |(), pi| {
            pb.set_message(format!("preparing {}", plans[pi].name));
            PlanContext::perturbed(
                &plans[pi],
                job.seed,
                &job.perturb,
                visual.then_some(&main_enc),
                Some(&cache),
            )
        },
    )?;
    let mut contexts: Vec<Option<PlanContext>> = (0..plans.len()).map(|_| None).collect();
    for (pi, r) in needed.into_iter().zip(prepared) {
        let (ctx, change) = r?;
        if let Some(change) = change {
            // Above the bar on a terminal; a plain line in a log (a hidden bar prints nothing).
            let line = format!("{}: {change}", plans[pi].name);
            if pb.is_hidden() { println!("{line}") } else { pb.println(line) }
        }
        contexts[pi] = Some(ctx);
    }
    pb.set_message(format!("{} plans", plans.len()));
    let writer = open_partial(&partial, &settings, resumed)?;
    let run_one = |nets: Nets<'_>,
                   ctl: &mut TorchController,
                   (pi, e): (usize, u64)|
     -> anyhow::Result<PartialLine> {
        let (plan, ctx) = (&plans[pi], contexts[pi].as_ref().context("plan context")?);
        let ep = sample_episode(&ctx.world, job.seed, e, &episode_params)
            .with_context(|| format!("plan {}: cannot sample navigation episode {e}", plan.name))?;
        let goal = ep.goal;
        let env_seed = episode_env_seed(&plan.name, job.seed, e);
        let opts = EpisodeOptions {
            max_steps: step_budget(job.max_steps, job.max_steps_per_m, ep.geodesic_m),
            ..opts.clone()
        };
        let log = run_episode_with(ctx, nets, ctl, ep, job.method, &opts, env_seed)
            .with_context(|| format!("plan {} episode {e}", plan.name))?;
        if let Some(dir) = &job.plots {
            let f = dir.join(format!("{}-{}-{e:03}.png", job.method.name(), plan.name.replace('/', "_")));
            let caption: Vec<_> = episode_caption(&log).into_iter().map(|l| (l, [0, 0, 0])).collect();
            let key = crate::episode::episode_key();
            crate::plot::with_caption_and_key(draw_episode(ctx, &log, goal).image(), &caption, &key)
                .save(&f)?;
            write_atomic(&f.with_extension("csv"), &trajectory_csv(&log.trajectory))?;
            if let Some(r) = &log.replay {
                write_atomic(&f.with_extension("replay.json"), &serde_json::to_string(r)?)?;
            }
        }
        let line = PartialLine { record: log.record, loc: log.loc };
        if let Ok(mut w) = writer.lock() {
            writeln!(w, "{}", serde_json::to_string(&line)?)?;
            w.flush()?;
        }
        pb.inc(1);
        if pb.is_hidden() && pb.position().is_multiple_of((total / 10).max(1)) {
            println!("{} of {total} episodes done ({:.0} s)", pb.position(), started.elapsed().as_secs_f64());
        }
        Ok(line)
    };
    let cores = rayon::current_num_threads().max(1);
    let results = if job.batch == 1 {
        work_queue(
            &todo,
            cores,
            || -> anyhow::Result<(Option<Encoders>, TorchController)> {
                let enc = if visual { Some(models.encoders()?) } else { None };
                Ok((enc, models.controller()?))
            },
            |(enc, ctl), item| run_one(Nets { encoders: enc.as_ref(), batch: None }, ctl, item),
        )?
    } else {
        // Twice the batch of episode threads per core, every call through one batcher.
        let master = models.controller()?;
        let shared_enc = visual.then_some(&main_enc);
        let batcher = Batcher::new(job.batch, cores, shared_enc, &master)?;
        // No more threads than episodes: a pass runs padded when every thread waits, so the
        // results still depend on the batch size alone.
        let workers = (cores * 2 * job.batch).min(todo.len()).max(1);
        let pool = Mutex::new((0..workers).map(|_| master.fresh()).collect::<Vec<_>>());
        let out = work_queue(
            &todo,
            workers,
            || -> anyhow::Result<(vfnav_models::Member<'_, '_>, TorchController)> {
                let ctl = pool.lock().ok().and_then(|mut p| p.pop()).context("controller pool")?;
                Ok((batcher.join(), ctl))
            },
            |(member, ctl), item| {
                run_one(Nets { encoders: shared_enc, batch: Some(member.batcher()) }, ctl, item)
            },
        )?;
        let (passes, rows) = batcher.counts();
        let fill = |k: usize| rows[k] as f64 / (passes[k].max(1) * job.batch as u64) as f64 * 100.0;
        println!(
            "batched calls: image encoder {} passes ({:.0} % of their rows real), policy {} passes ({:.0} %)",
            passes[0],
            fill(0),
            passes[1],
            fill(1)
        );
        out
    };
    for r in results {
        done.push(r?);
    }
    pb.finish_and_clear();
    if let Some(dir) = &job.plots {
        write_episode_lines(&dir.join(format!("{}-episodes.jsonl", job.method.name())), &done)?;
    }
    // In plan and episode order, whatever order they finished in: a resumed run sums its
    // localization errors as an uninterrupted one does, to the byte.
    done.sort_by(|a, b| a.record.plan.cmp(&b.record.plan).then(a.record.episode.cmp(&b.record.episode)));
    let mut loc: Option<LocAccumulator> = None;
    let mut records = Vec::new();
    for l in done {
        if let Some(a) = &l.loc {
            loc.get_or_insert_with(LocAccumulator::default).merge(a);
        }
        records.push(l.record);
    }
    let res = NavResults::aggregate(job.method.name(), records, loc).with_provenance(settings.provenance);
    write_atomic(&job.out, &(res.to_json() + "\n"))?;
    std::fs::remove_file(&partial).ok();
    Ok(res)
}

/// Beside the pictures: one JSON line per episode, its record (as in results.json's
/// `per_episode`) and, for a localizing method, its own localization figures.
fn write_episode_lines(path: &Path, done: &[PartialLine]) -> anyhow::Result<()> {
    let mut text = String::new();
    for l in done {
        let loc = l.loc.as_ref().and_then(LocAccumulator::summary);
        text += &serde_json::to_string(&serde_json::json!({ "record": l.record, "localization": loc }))?;
        text.push('\n');
    }
    write_atomic(path, &text)
}

/// A recorded trajectory as CSV: one row per step, true pose, estimate and integrated odometry
/// (metres, radians).
pub fn trajectory_csv(t: &[crate::episode::TrajPoint]) -> String {
    let mut s = String::from("step,truth_x,truth_y,truth_yaw,est_x,est_y,est_yaw,odo_x,odo_y,odo_yaw\n");
    for (k, p) in t.iter().enumerate() {
        let row: Vec<String> =
            p.truth.iter().chain(&p.est).chain(&p.odo).map(|v| format!("{v:.4}")).collect();
        s += &format!("{k},{}\n", row.join(","));
    }
    s
}

/// One-line summary of results.
pub fn summary_line(r: &NavResults) -> String {
    let loc = r
        .localization
        .as_ref()
        .map(|l| format!(", t_error {:.3} m, recall@0.25 m {:.3}", l.t_error_m, l.recall_0_25m))
        .unwrap_or_default();
    let fix = r
        .fix
        .map(|f| {
            format!(
                "; pose found within 30 steps in {}/{}, within 50 in {}/{}",
                f.within_30, f.episodes, f.within_50, f.episodes
            )
        })
        .unwrap_or_default();
    let restarts: u32 = r.per_episode.iter().map(|e| e.restarts).sum();
    let restarts = if restarts > 0 { format!("; {restarts} localizer restarts") } else { String::new() };
    format!(
        "{}: {} episodes, success {:.3}, SPL {:.3}, SoftSPL {:.3}, d_G {:.2} m{loc}{fix}{restarts}",
        r.method, r.episodes, r.success_rate, r.spl, r.soft_spl, r.d_g_m
    )
}

/// `vfnav merge`: shards into one results.json.
pub fn merge(inputs: &[PathBuf], out: &Path) -> anyhow::Result<NavResults> {
    let mut parts = Vec::new();
    let names: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    for (p, name) in inputs.iter().zip(&names) {
        let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        parts.push((name.as_str(), NavResults::from_json(name, &text)?));
    }
    let r = NavResults::merge(&parts)?;
    write_atomic(out, &(r.to_json() + "\n"))?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::step_budget;

    #[test]
    fn the_step_budget_grows_with_the_geodesic_only_when_asked() {
        assert_eq!(step_budget(500, None, 80.0), 500);
        // 80 m at K = 3: 3 × 320 forward steps.
        assert_eq!(step_budget(500, Some(3.0), 80.0), 960);
        // Never below the fixed limit.
        assert_eq!(step_budget(500, Some(3.0), 10.0), 500);
        assert_eq!(step_budget(500, Some(2.5), 50.1), 501);
    }
}
