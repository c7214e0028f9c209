//! `vfnav eval`, `vfnav loc-eval`, `vfnav merge`, `vfnav demo` and `vfnav bench step`.

use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use vfnav_cann::LocalizerParams;
use vfnav_descriptor::torch::{Encoders, default_cache_dir};
use vfnav_floorplan::FloorPlan;
use vfnav_metrics::{EpisodeRecord, LocAccumulator, LocSummary, NavResults};
use vfnav_sim::{EpisodeParams, sample_episode, stable_hash};

use crate::config::RunConfig;
use crate::navigator::{EpisodeOptions, Nets, PlanContext, draw_episode, run_episode, run_episode_with};
use vfnav_models::Batcher;
use vfnav_models::ModelPaths;
use vfnav_nav::{Init, Method};
use vfnav_policy::TorchController;

/// Settings of an evaluation: what a partial run must match to be resumed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSettings {
    /// Method name.
    pub method: String,
    /// Plan names, in order.
    pub plans: Vec<String>,
    /// Episodes per plan.
    pub episodes_per_plan: u64,
    /// Seed (furnishing and episodes).
    pub seed: u64,
    /// `known` or `global`.
    pub init: String,
    /// `I/N` or empty.
    pub shard: String,
    /// Episodes side by side per core with batched network calls.
    pub batch: usize,
    /// Step limit.
    pub max_steps: usize,
    /// The navigator's options and the research knobs.
    pub config: RunConfig,
}

/// Reads plans from files and folders (recursively, `*.json`), sorted by name; plan names must
/// be unique.
pub fn collect_plans(paths: &[PathBuf]) -> anyhow::Result<Vec<FloorPlan>> {
    fn walk(p: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
        if p.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .collect();
            entries.sort();
            for e in entries {
                if e.is_dir() || e.extension().is_some_and(|x| x == "json") {
                    walk(&e, out)?;
                }
            }
        } else if p.is_file() {
            out.push(p.to_path_buf());
        } else {
            bail!("{}: no such plan file or folder", p.display());
        }
        Ok(())
    }
    let mut files = Vec::new();
    for p in paths {
        walk(p, &mut files)?;
    }
    if files.is_empty() {
        bail!("no plans found in {:?}", paths);
    }
    let mut plans = Vec::new();
    let mut names = HashMap::new();
    for f in files {
        let plan = crate::plan_cmds::read_plan(&f)?;
        if let Some(other) = names.insert(plan.name.clone(), f.clone()) {
            bail!("plan name {:?} is used by both {} and {}", plan.name, other.display(), f.display());
        }
        plans.push(plan);
    }
    plans.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(plans)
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

fn bar(len: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {what} ({{eta}} left) {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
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
    /// Episodes run side by side per core, their image-encoder and policy calls batched (1: one
    /// episode per core, every call on its own; see `crate::batch`). Results depend on it.
    pub batch: usize,
}

/// The default of `vfnav eval --batch`.
pub const DEFAULT_BATCH: usize = 1;

/// The legend above an episode's picture: outcome, steps and collisions; for a localizing
/// method, the mean position error and the share of steps within 1 m.
pub fn episode_caption(log: &crate::navigator::EpisodeLog) -> Vec<String> {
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
    let settings = EvalSettings {
        method: job.method.name().into(),
        plans: plans.iter().map(|p| p.name.clone()).collect(),
        episodes_per_plan: job.episodes_per_plan,
        seed: job.seed,
        init: format!("{:?}", job.init).to_lowercase(),
        shard: job.shard.map(|(i, n)| format!("{i}/{n}")).unwrap_or_default(),
        batch: job.batch,
        max_steps: job.max_steps,
        config: job.config.clone(),
    };
    anyhow::ensure!(job.batch >= 1, "--batch must be at least 1");
    let models = ModelPaths::new(&job.models)?;
    let partial = partial_path(&job.out);
    let mut done: Vec<PartialLine> = Vec::new();
    if partial.is_file() {
        let text =
            std::fs::read_to_string(&partial).with_context(|| format!("reading {}", partial.display()))?;
        let mut lines = text.lines();
        let head: EvalSettings =
            lines.next().and_then(|l| serde_json::from_str(l).ok()).with_context(|| {
                format!("{}: not a partial results file (delete it to start over)", partial.display())
            })?;
        if head != settings {
            bail!(
                "{} holds a partial run with other settings ({:?}); delete it or rerun with the same settings",
                partial.display(),
                head
            );
        }
        // A line cut off by an interruption is dropped; its episode runs again.
        done.extend(lines.filter_map(|l| serde_json::from_str::<PartialLine>(l).ok()));
    } else {
        if let Some(dir) = partial.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::write(&partial, serde_json::to_string(&settings)? + "\n")
            .with_context(|| format!("writing {}", partial.display()))?;
    }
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
    let visual = job.method.localization().is_visual() && !job.config.true_pose;
    let writer = Mutex::new(
        std::fs::OpenOptions::new()
            .append(true)
            .open(&partial)
            .with_context(|| format!("opening {}", partial.display()))?,
    );
    let opts = EpisodeOptions {
        nav: job.config.navigator.clone(),
        pose_gt: job.config.true_pose,
        init: job.init,
        record_trajectory: job.plots.is_some(),
        max_steps: job.max_steps,
        actions: job.config.actions,
        temperature: job.config.temperature,
    };
    let cache = default_cache_dir();
    let started = std::time::Instant::now();
    // Every plan's context first (each built once, in plan order: map descriptors may be
    // computed and cached), then one queue of all episodes for all workers, so that no core waits
    // at the end of a plan for its last episode.
    let mut contexts: Vec<Option<PlanContext>> = Vec::with_capacity(plans.len());
    for (pi, plan) in plans.iter().enumerate() {
        contexts.push(if todo.iter().any(|(p, _)| *p == pi) {
            pb.set_message(format!("preparing {}", plan.name));
            Some(PlanContext::new(plan, job.seed, visual.then_some(&main_enc), Some(&cache))?)
        } else {
            None
        });
    }
    pb.set_message(format!("{} plans", plans.len()));
    let run_one = |nets: Nets<'_>,
                   ctl: &mut TorchController,
                   (pi, e): (usize, u64)|
     -> anyhow::Result<PartialLine> {
        let (plan, ctx) = (&plans[pi], contexts[pi].as_ref().context("plan context")?);
        let ep = sample_episode(&ctx.world, job.seed, e, &EpisodeParams::evaluation())
            .with_context(|| format!("plan {}: cannot sample navigation episode {e}", plan.name))?;
        let goal = ep.goal;
        let env_seed = episode_env_seed(&plan.name, job.seed, e);
        let log = run_episode_with(ctx, nets, ctl, ep, job.method, &opts, env_seed)
            .with_context(|| format!("plan {} episode {e}", plan.name))?;
        if let Some(dir) = &job.plots {
            let f = dir.join(format!("{}-{}-{e:03}.png", job.method.name(), plan.name.replace('/', "_")));
            let caption: Vec<_> = episode_caption(&log).into_iter().map(|l| (l, [0, 0, 0])).collect();
            crate::plot::with_legend(draw_episode(ctx, &log, goal).image(), &caption).save(&f)?;
            write_atomic(&f.with_extension("csv"), &trajectory_csv(&log.trajectory))?;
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
        let workers = cores * 2 * job.batch;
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
    let mut loc: Option<LocAccumulator> = None;
    let mut records = Vec::new();
    for l in done {
        if let Some(a) = &l.loc {
            loc.get_or_insert_with(LocAccumulator::default).merge(a);
        }
        records.push(l.record);
    }
    let res = NavResults::aggregate(job.method.name(), records, loc);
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
pub fn trajectory_csv(t: &[crate::navigator::TrajPoint]) -> String {
    let mut s = String::from("step,truth_x,truth_y,truth_yaw,est_x,est_y,est_yaw,odo_x,odo_y,odo_yaw\n");
    for (k, p) in t.iter().enumerate() {
        let row: Vec<String> =
            p.truth.iter().chain(&p.est).chain(&p.odo).map(|v| format!("{v:.4}")).collect();
        s += &format!("{k},{}\n", row.join(","));
    }
    s
}

/// Runs `job` on every item of `items` with `workers` threads (at most one per item), each with
/// its worker made once by `init` on its thread, taking the next item as it gets free.
/// The results come back in the items' order; a worker that cannot be made fails the whole run.
fn work_queue<I: Copy + Sync, W, R: Send>(
    items: &[I],
    workers: usize,
    init: impl Fn() -> anyhow::Result<W> + Sync,
    job: impl Fn(&mut W, I) -> R + Sync,
) -> anyhow::Result<Vec<R>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let workers = workers.clamp(1, items.len().max(1));
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> anyhow::Result<()> {
                    let mut w = init().inspect_err(|_| {
                        // The others stop after their current item.
                        next.store(items.len(), std::sync::atomic::Ordering::Relaxed);
                    })?;
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&item) = items.get(k) else { return Ok(()) };
                        let r = job(&mut w, item);
                        if let Ok(mut slot) = slots[k].lock() {
                            *slot = Some(r);
                        }
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().map_err(|_| anyhow::anyhow!("an evaluation worker panicked"))??;
        }
        Ok(())
    })?;
    slots
        .into_iter()
        .map(|m| m.into_inner().ok().flatten().context("an evaluation job did not run"))
        .collect()
}

fn partial_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial.jsonl");
    PathBuf::from(s)
}

/// Writes through a temporary file in the same folder, then renames.
pub fn write_atomic(path: &Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

/// One-line summary of results.
pub fn summary_line(r: &NavResults) -> String {
    let loc = r
        .localization
        .as_ref()
        .map(|l| format!(", t_error {:.3} m, recall@0.25 m {:.3}", l.t_error_m, l.recall_0_25m))
        .unwrap_or_default();
    format!(
        "{}: {} episodes, success {:.3}, SPL {:.3}, SoftSPL {:.3}, d_G {:.2} m{loc}",
        r.method, r.episodes, r.success_rate, r.spl, r.soft_spl, r.d_g_m
    )
}

/// `vfnav merge`: shards into one results.json.
pub fn merge(inputs: &[PathBuf], out: &Path) -> anyhow::Result<NavResults> {
    let mut parts = Vec::new();
    for p in inputs {
        let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        parts.push(NavResults::from_json(&p.display().to_string(), &text)?);
    }
    let r = NavResults::merge(&parts)?;
    write_atomic(out, &(r.to_json() + "\n"))?;
    Ok(r)
}

/// Localization method of `loc-eval`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LocMethod {
    /// Grid cells and head direction (the paper's method).
    Cann,
    /// The best cell of each score map.
    Matching,
    /// Dead reckoning.
    Odometry,
}

/// The output of `vfnav loc-eval`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocResults {
    /// `cann`, `matching` or `odometry`.
    pub method: String,
    /// Trajectories driven.
    pub trajectories: u64,
    /// Steps scored.
    pub steps: u64,
    /// Total trajectory length, m.
    pub distance_m: f64,
    /// The `localization` object of results.json.
    pub localization: Option<LocSummary>,
    /// The raw sums (for merging).
    pub localization_sums: LocAccumulator,
    /// The localizer's parameters.
    pub params: LocalizerParams,
}

/// What `vfnav loc-eval` is asked to do.
#[derive(Clone, Debug)]
pub struct LocJob {
    /// Plans.
    pub plans: Vec<PathBuf>,
    /// Methods, each watching the same trajectories (one pass; the image descriptor computed
    /// once per step).
    pub methods: Vec<LocMethod>,
    /// Trajectories per plan.
    pub per_plan: u64,
    /// Seed.
    pub seed: u64,
    /// Output JSON; with several methods it holds `{method}`, replaced by each one's name.
    pub out: PathBuf,
    /// Models folder.
    pub models: PathBuf,
    /// Localizer parameters (mode set from each method).
    pub params: LocalizerParams,
    /// Start.
    pub init: Init,
}

impl LocMethod {
    /// The localizer's mode.
    pub fn mode(self) -> vfnav_cann::Mode {
        match self {
            Self::Cann => vfnav_cann::Mode::Cann,
            Self::Matching => vfnav_cann::Mode::Matching,
            Self::Odometry => vfnav_cann::Mode::Odometry,
        }
    }
}

/// `job.out` for `method`: `{method}` replaced by its name (checked by [`loc_eval`]).
pub fn loc_out(job: &LocJob, method: LocMethod) -> PathBuf {
    PathBuf::from(job.out.to_string_lossy().replace("{method}", method.mode().name()))
}

/// Drives the shortest-path expert along evaluation episodes (true pose; the localizers only
/// watch), feeding each localizer noisy odometry and score maps, and scores every step; writes
/// one results file per method. Several methods share one pass over the trajectories and the
/// image descriptor of each step, with the figures of separate runs (tested).
pub fn loc_eval(job: &LocJob) -> anyhow::Result<Vec<LocResults>> {
    if job.methods.is_empty() {
        bail!("--method: give at least one of cann, matching, odometry");
    }
    for (k, m) in job.methods.iter().enumerate() {
        if job.methods[..k].contains(m) {
            bail!("--method: {} given twice", m.mode().name());
        }
    }
    if job.methods.len() > 1 && !job.out.to_string_lossy().contains("{method}") {
        bail!(
            "--out {}: with several methods the output path must contain {{method}} (e.g. loc-{{method}}.json)",
            job.out.display()
        );
    }
    let plans = collect_plans(&job.plans)?;
    let enc_dir = &job.models;
    let load_enc = || {
        Encoders::load(enc_dir).with_context(|| format!("loading the encoders from {}", enc_dir.display()))
    };
    let visual = job.methods.iter().any(|&m| m != LocMethod::Odometry);
    vfnav_models::set_threads(1);
    let main = if visual { Some(load_enc()?) } else { None };
    let cache = default_cache_dir();
    let params: Vec<LocalizerParams> =
        job.methods.iter().map(|m| LocalizerParams { mode: m.mode(), ..job.params.clone() }).collect();
    let pb = bar(plans.len() as u64 * job.per_plan, "trajectories");
    let mut accs = vec![LocAccumulator::default(); params.len()];
    let mut contexts = Vec::with_capacity(plans.len());
    for plan in &plans {
        pb.set_message(format!("preparing {}", plan.name));
        contexts.push(PlanContext::new(plan, job.seed, main.as_ref(), Some(&cache))?);
    }
    pb.set_message(format!("{} plans", plans.len()));
    let items: Vec<(usize, u64)> =
        (0..plans.len()).flat_map(|pi| (0..job.per_plan).map(move |k| (pi, k))).collect();
    let parts = work_queue(
        &items,
        rayon::current_num_threads(),
        || if visual { load_enc().map(Some) } else { Ok(None) },
        |enc: &mut Option<Encoders>, (pi, k)| -> anyhow::Result<Vec<LocAccumulator>> {
            let (plan, ctx) = (&plans[pi], &contexts[pi]);
            let ep = sample_episode(&ctx.world, job.seed, k, &EpisodeParams::evaluation())
                .with_context(|| format!("plan {}: cannot sample trajectory {k}", plan.name))?;
            let seed = stable_hash(format!("{}/loc/{}/{k}", plan.name, job.seed).as_bytes());
            let a = crate::navigator::expert_trajectory(ctx, enc.as_ref(), ep, &params, job.init, seed)?;
            pb.inc(1);
            Ok(a)
        },
    )?;
    let mut n = 0;
    for p in parts {
        for (acc, a) in accs.iter_mut().zip(p?) {
            acc.merge(&a);
        }
        n += 1;
    }
    pb.finish_and_clear();
    let mut out = Vec::with_capacity(params.len());
    for ((&m, p), acc) in job.methods.iter().zip(params).zip(accs) {
        let res = LocResults {
            method: m.mode().name().into(),
            trajectories: n,
            steps: acc.steps,
            distance_m: acc.distance_m,
            localization: acc.summary(),
            localization_sums: acc,
            params: p,
        };
        write_atomic(&loc_out(job, m), &(serde_json::to_string_pretty(&res)? + "\n"))?;
        out.push(res);
    }
    Ok(out)
}

/// The committed real plan of the demo (an R2V apartment).
pub const DEMO_R2V: &str = "fixtures/plans/r2v/plans/03/b1/679c72ca802a4390dc1b2d60f792/0004.txt";

/// Loads a plan file (`vfnav-floorplan/1`) or, with none given, imports the demo's R2V plan.
fn demo_plan(plan: Option<&Path>) -> anyhow::Result<FloorPlan> {
    match plan {
        Some(p) => crate::plan_cmds::read_plan(p),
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
    draw_episode(&ctx, &log, goal).save(&png)?;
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
    let plan = crate::plan_cmds::read_plan(plan)?;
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
/// both times and the share of points the bounds left to score.
pub fn bench_score(plan: &Path, models: &Path, views: u64, json: bool) -> anyhow::Result<()> {
    use std::time::Instant;
    use vfnav_descriptor::ScoreMap;
    use vfnav_sim::{Env, EnvConfig};
    let plan = crate::plan_cmds::read_plan(plan)?;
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
        best_ms += t0.elapsed().as_secs_f64() * 1e3;
        exact += b.exact_points;
        if map.spec().index(b.i, b.j) != top {
            differ += 1;
        }
    }
    if differ > 0 {
        bail!("best_window found another cell than the full map in {differ} of {views} views");
    }
    let n = views.max(1) as f64;
    let report = serde_json::json!({
        "plan": plan.name, "views": views, "points": map.len(),
        "full_map_and_argmax_ms": full_ms / n, "best_window_ms": best_ms / n,
        "speedup": full_ms / best_ms.max(1e-9),
        "points_scored_share": exact as f64 / n / map.len().max(1) as f64,
    });
    if json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_work_queue_keeps_order_makes_each_worker_once_and_fails_on_a_bad_worker() {
        let items: Vec<u64> = (0..50).collect();
        let made = std::sync::atomic::AtomicUsize::new(0);
        let out = work_queue(
            &items,
            3,
            || {
                made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Ok(Vec::<u64>::new())
            },
            |seen: &mut Vec<u64>, k| {
                seen.push(k);
                k * k
            },
        )
        .unwrap_or_default();
        assert_eq!(out, items.iter().map(|k| k * k).collect::<Vec<_>>());
        let workers = made.load(std::sync::atomic::Ordering::Relaxed);
        assert_eq!(workers, 3);
        let e = work_queue(&items, 2, || -> anyhow::Result<()> { bail!("no models here") }, |_, k| k);
        assert!(e.is_err_and(|e| e.to_string().contains("no models here")));
        let none: Vec<u64> = work_queue(&[], 2, || Ok(()), |_, k: u64| k).unwrap_or_default();
        assert!(none.is_empty());
    }
}
