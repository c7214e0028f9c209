//! `vfnav train-policy`: trains the control module (DAgger warm start, then PPO), resumable, and
//! writes the TorchScript model, its report (JSON) and its learning curve (PNG).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use vfnav_policy::export::export_policy;
use vfnav_policy::train::{EvalSpec, checkpoint_dir};
use vfnav_policy::{TrainConfig, Trainer};

use vfnav_eval::plot::{Series, line_chart};

/// Which training configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrainPreset {
    /// The committed model's configuration.
    Default,
    /// A few steps on a tiny network: proves the code path.
    Smoke,
}

/// Which encoder sizes `train-descriptors` trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EncoderPreset {
    /// The committed models' sizes (a slim ResNet, widths 16, 32, 64, over 256 × 64 panoramas): trains on a CPU.
    Default,
    /// The same ResNet at twice the default's widths: better alone, twice the cost per panorama.
    Small,
    /// The first committed models' plain strided CNN (no residual blocks), same sizes.
    Plain,
    /// Three strided convolutions over 128 × 32 panoramas: about half the default's cost, worse matching.
    Compact,
    /// The paper's ResNet-50 image branch over 512 × 128 panoramas (for a GPU).
    Resnet50,
}

/// Episodes of the final evaluation of the default preset.
pub const FINAL_EVAL_EPISODES: usize = 256;

/// The preset's settings a `train-policy` call may change.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overrides {
    /// DAgger warm-start steps.
    pub bc_steps: Option<u64>,
    /// PPO steps.
    pub ppo_steps: Option<u64>,
    /// Share of door-centre goals.
    pub door_goals: Option<f64>,
    /// PPO's learning rate at the last step (linear decay).
    pub lr_final: Option<f64>,
    /// PPO's learning rate (the start of a decay).
    pub lr: Option<f64>,
    /// Environments per update.
    pub envs: Option<usize>,
    /// LSTM hidden size.
    pub hidden: Option<i64>,
}

/// Trains, checkpointing next to `out` (`OUT.ckpt/`), and exports to `out`.
pub fn train_policy(
    out: &Path,
    preset: TrainPreset,
    over: Overrides,
    seed: u64,
    ckpt: Option<PathBuf>,
    widen_from: Option<&Path>,
) -> anyhow::Result<()> {
    let mut cfg = match preset {
        TrainPreset::Default => TrainConfig::default(),
        TrainPreset::Smoke => TrainConfig::smoke(),
    };
    cfg.seed = seed;
    if let Some(s) = over.bc_steps {
        cfg.bc_steps = s;
    }
    if let Some(s) = over.ppo_steps {
        cfg.ppo_steps = s;
    }
    if let Some(d) = over.door_goals {
        anyhow::ensure!((0.0..=1.0).contains(&d), "--door-goals must be a share between 0 and 1, got {d}");
        cfg.door_goals = d;
    }
    if let Some(lr) = over.lr {
        anyhow::ensure!(lr.is_finite() && lr > 0.0, "--lr must be a positive learning rate, got {lr}");
        cfg.ppo.lr = lr;
    }
    if let Some(n) = over.envs {
        anyhow::ensure!(n > 0, "--envs must be at least 1");
        cfg.envs = n;
    }
    if let Some(h) = over.hidden {
        anyhow::ensure!(h > 0, "--hidden must be at least 1, got {h}");
        cfg.policy.hidden = h;
    }
    if let Some(lr) = over.lr_final {
        anyhow::ensure!(
            lr.is_finite() && lr >= 0.0 && lr <= cfg.ppo.lr,
            "--lr-final must lie between 0 and the PPO learning rate {}, got {lr}",
            cfg.ppo.lr
        );
        cfg.lr_final = Some(lr);
    }
    let ckpt = ckpt.unwrap_or_else(|| checkpoint_dir(out));
    let mut trainer = match widen_from {
        Some(src) if !ckpt.join("progress.json").exists() => {
            println!(
                "widening the LSTM of the run in {} to {} hidden units; checkpoints go to {}",
                src.display(),
                cfg.policy.hidden,
                ckpt.display()
            );
            Trainer::widen_from(cfg.clone(), src).with_context(|| format!("checkpoint {}", src.display()))?
        }
        _ => {
            if let Some(src) = widen_from {
                println!(
                    "resuming the run in {} (--widen-from {} is for its start only)",
                    ckpt.display(),
                    src.display()
                );
            }
            Trainer::resume_or_new(cfg.clone(), &ckpt)
                .with_context(|| format!("checkpoint {}", ckpt.display()))?
        }
    };
    let total = cfg.bc_steps + cfg.ppo_steps;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps ({eta} left) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(trainer.progress.bc_steps + trainer.progress.ppo_steps);
    trainer.run(&ckpt, 10, &mut |p, prog| {
        bar.set_position(prog.bc_steps + prog.ppo_steps);
        let eval = p
            .eval
            .as_ref()
            .map(|e| format!(" eval SR {:.2} SPL {:.2}", e.success, e.spl))
            .unwrap_or_default();
        bar.set_message(format!(
            "{} SR {:.2} SPL {:.2} r {:.3}{eval}",
            p.phase, p.train_success, p.train_spl, p.reward
        ));
        if p.eval.is_some() {
            bar.println(format!("{} steps: {}{eval}", p.env_steps, p.phase));
        }
        // Without a terminal the bar is hidden: log a line now and then instead.
        if bar.is_hidden() && (prog.log.len() % 20 == 0 || p.eval.is_some()) {
            println!(
                "{} steps ({:.0} s): {} SR {:.2} SPL {:.2} reward {:.3} loss {:.3} aux {:.4}{eval}",
                p.env_steps,
                prog.seconds,
                p.phase,
                p.train_success,
                p.train_spl,
                p.reward,
                p.update.loss,
                p.update.aux
            );
        }
    })?;
    bar.finish();
    let final_episodes = if preset == TrainPreset::Smoke { cfg.eval_episodes } else { FINAL_EVAL_EPISODES };
    println!("evaluating on {final_episodes} short-goal episodes in unseen houses (ground-truth pose)...");
    let eval = trainer.evaluate(final_episodes)?;
    println!("greedy: success {:.3}, SPL {:.3} over {} episodes", eval.success, eval.spl, eval.episodes);
    let sampled = trainer.evaluate_sampled(final_episodes, 0)?;
    println!(
        "sampled: success {:.3}, SPL {:.3} over {} episodes",
        sampled.success, sampled.spl, sampled.episodes
    );
    let doors = trainer.evaluate_door_goals(final_episodes, 0)?;
    println!(
        "door goals, sampled: success {:.3}, SPL {:.3} over {} episodes",
        doors.success, doors.spl, doors.episodes
    );
    // The target measured on many buildings (a smoke run: two houses).
    let broad = if preset == TrainPreset::Smoke {
        EvalSpec { houses: 2, episodes: final_episodes, ..EvalSpec::broad() }
    } else {
        EvalSpec::broad()
    };
    println!(
        "evaluating on {} short-goal episodes in {} other unseen houses (ground-truth pose)...",
        broad.episodes, broad.houses
    );
    let broad_greedy = trainer.evaluate_spec(&broad)?;
    let broad_sampled = trainer.evaluate_spec(&EvalSpec { sample_seed: Some(0), ..broad })?;
    println!(
        "{} houses: greedy success {:.3}, SPL {:.3}; sampled success {:.3}, SPL {:.3}",
        broad.houses, broad_greedy.success, broad_greedy.spl, broad_sampled.success, broad_sampled.spl
    );
    let dart_steps = (cfg.dart_rollouts * cfg.rollout * cfg.envs) as u64;
    let driver = if cfg.dagger_beta0 > 0.0 {
        format!("the expert driving with probability {} falling to 0 over the first half", cfg.dagger_beta0)
    } else {
        "the policy driving".to_string()
    };
    let method = format!(
        "DART warm start ({} rollouts of the shortest-path expert with a random move in {:.0} % of the \
         steps: {dart_steps} labelled steps, {} cloning passes), DAgger ({} steps, {driver}, every \
         state labelled by the expert), then PPO ({} steps, {} updates); the exported weights are \
         those after the last PPO update",
        cfg.dart_rollouts,
        cfg.dart_noise * 100.0,
        cfg.dart_epochs,
        trainer.progress.bc_steps,
        trainer.progress.ppo_steps,
        trainer.progress.ppo_updates
    );
    let method = match (cfg.aux.is_on(), trainer.progress.aux_since) {
        (true, Some(since)) => {
            let when = if since == 0 {
                "every phase also trained".to_string()
            } else {
                format!("from step {since} of the learning curve (DAgger + PPO steps) on, PPO also trained")
            };
            format!(
                "{method}; {when} an auxiliary head on the LSTM's output to predict the free distance \
                 in {} directions around the robot (capped at {} m, weight {}), a head the exported \
                 policy does not contain",
                cfg.aux.bearings, cfg.aux.range_m, cfg.aux.weight
            )
        }
        _ => method,
    };
    let method = match trainer.progress.door_goals_since {
        Some((at, share)) => format!(
            "{method}; from step {at} of the learning curve on, {:.0} % of the training goals were the \
             centre of an open door between two rooms (the navigator's short-term goals), the rest free points",
            share * 100.0
        ),
        None => method,
    };
    let method = trainer.progress.widened.iter().fold(method, |m, (at, from)| {
        format!(
            "{m}; at PPO step {at} the LSTM was widened from {from} hidden units (the new units' \
             outgoing weights zero, so the network acted as before) and training went on"
        )
    });
    let method = match lr_schedule(&trainer.progress.log, trainer.progress.bc_steps, cfg.ppo.lr) {
        Some(text) => format!("{method}; {text}"),
        None => method,
    };
    let report = serde_json::json!({
        "config": cfg,
        "final_eval": eval,
        "final_eval_sampled": sampled,
        "final_eval_door_goals_sampled": doors,
        "broad_eval": {
            "houses": broad.houses,
            "first_house_seed": broad.first_house,
            "greedy": broad_greedy,
            "sampled": broad_sampled,
        },
        "bc_env_steps": trainer.progress.bc_steps,
        "ppo_env_steps": trainer.progress.ppo_steps,
        "ppo_updates": trainer.progress.ppo_updates,
        "train_seconds": trainer.progress.seconds,
        "dart_env_steps": if trainer.progress.dart_done { dart_steps } else { 0 },
        "method": method,
    });
    export_policy(trainer.var_store(), &cfg.policy, out, report.clone())?;
    let stem = out.with_extension("");
    let report_path = PathBuf::from(format!("{}_report.json", stem.display()));
    let mut full = report;
    full["curve"] = serde_json::to_value(&trainer.progress.log)?;
    std::fs::write(&report_path, serde_json::to_string_pretty(&full)?)
        .with_context(|| format!("writing {}", report_path.display()))?;
    let curve = PathBuf::from(format!("{}_curve.png", stem.display()));
    draw_policy_curve(&trainer.progress.log, &curve)?;
    println!("wrote {}, {}, {}", out.display(), report_path.display(), curve.display());
    Ok(())
}

/// The policy's learning curve (`policy_curve.png`) from its log: training success, SPL and
/// reward (smoothed over 10 points) and the evaluations, with its key.
pub fn draw_policy_curve(log: &[vfnav_policy::LogPoint], path: &Path) -> anyhow::Result<()> {
    let pts = |f: &dyn Fn(&vfnav_policy::LogPoint) -> Option<f64>| -> Vec<(f64, f64)> {
        log.iter().filter_map(|p| f(p).map(|v| (p.env_steps as f64, v))).collect()
    };
    let smooth = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        let k = 10usize;
        (0..v.len())
            .map(|i| {
                let lo = i.saturating_sub(k);
                let s: f64 = v[lo..=i].iter().map(|p| p.1).sum();
                (v[i].0, s / (i - lo + 1) as f64)
            })
            .collect()
    };
    line_chart(
        "policy training",
        "environment steps",
        &[
            Series {
                name: "train success".into(),
                color: [30, 120, 220],
                points: smooth(pts(&|p| Some(p.train_success))),
            },
            Series {
                name: "train SPL".into(),
                color: [30, 170, 80],
                points: smooth(pts(&|p| Some(p.train_spl))),
            },
            Series {
                name: "reward/step x10".into(),
                color: [220, 120, 20],
                points: smooth(pts(&|p| Some(10.0 * p.reward))),
            },
            Series {
                name: "eval success".into(),
                color: [200, 30, 30],
                points: pts(&|p| p.eval.as_ref().map(|e| e.success)),
            },
            Series {
                name: "eval SPL".into(),
                color: [120, 30, 160],
                points: pts(&|p| p.eval.as_ref().map(|e| e.spl)),
            },
        ],
        Some((-0.2, 1.0)),
        path,
    )?;
    Ok(())
}

/// The descriptors' triplet loss curve (`descriptor_curve.png`), with its key.
pub fn draw_descriptor_curve(loss: &[(usize, f64)], path: &Path) -> anyhow::Result<()> {
    let pts: Vec<(f64, f64)> = loss.iter().map(|&(s, l)| (s as f64, l)).collect();
    line_chart(
        "descriptor triplet loss (Eq. 4)",
        "optimizer steps",
        &[Series { name: "loss (mean of 50)".into(), color: [30, 120, 220], points: pts }],
        None,
        path,
    )?;
    Ok(())
}

/// Draws the training curves again from the reports in `models` (`policy_report.json`'s
/// `curve`, `descriptor_report.json`'s `loss_curve`) into `out`: the pictures of a model follow
/// the current drawing without training it again.
pub fn curves(models: &Path, out: &Path) -> anyhow::Result<()> {
    #[derive(serde::Deserialize)]
    struct PolicyReport {
        curve: Vec<vfnav_policy::LogPoint>,
    }
    #[derive(serde::Deserialize)]
    struct DescriptorReport {
        loss_curve: Vec<(usize, f64)>,
    }
    fn read<T: serde::de::DeserializeOwned>(path: &Path, field: &str) -> anyhow::Result<T> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{}: not a training report with a `{field}` list", path.display()))
    }
    let policy = models.join("policy_report.json");
    let descriptor = models.join("descriptor_report.json");
    if !policy.is_file() && !descriptor.is_file() {
        anyhow::bail!("{}: neither policy_report.json nor descriptor_report.json is there", models.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if policy.is_file() {
        let r: PolicyReport = read(&policy, "curve")?;
        let png = out.join("policy_curve.png");
        draw_policy_curve(&r.curve, &png)?;
        println!("wrote {} ({} points)", png.display(), r.curve.len());
    }
    if descriptor.is_file() {
        let r: DescriptorReport = read(&descriptor, "loss_curve")?;
        let png = out.join("descriptor_curve.png");
        draw_descriptor_curve(&r.loss_curve, &png)?;
        println!("wrote {} ({} points)", png.display(), r.loss_curve.len());
    }
    Ok(())
}

/// A progress bar over `total` training steps, `done` of them already.
fn steps_bar(total: usize, done: usize) -> ProgressBar {
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps ({eta} left) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done as u64);
    bar
}

/// Trains both descriptor encoders (resumable from `ckpt`, default `OUT_DIR/descriptor.ckpt`),
/// exports them into `out_dir`, evaluates single-panorama matching in unseen houses and on R2V
/// plans, and writes `descriptor_report.json` and `descriptor_curve.png`.
pub fn train_descriptors(
    out_dir: &Path,
    steps: Option<usize>,
    seed: u64,
    ckpt: Option<PathBuf>,
    smoke: bool,
    preset: EncoderPreset,
) -> anyhow::Result<()> {
    use vfnav_descriptor::torch::{
        EncoderConfig, Encoders, TrainConfig as DescConfig, Trainer as DescTrainer, evaluate_matching,
    };
    let mut cfg = if smoke {
        DescConfig { encoder: EncoderConfig::tiny(), batch: 4, houses: 2, steps: 4, ..DescConfig::default() }
    } else {
        let encoder = match preset {
            EncoderPreset::Default => EncoderConfig::default(),
            EncoderPreset::Small => EncoderConfig::small(),
            EncoderPreset::Plain => EncoderConfig::plain(),
            EncoderPreset::Compact => EncoderConfig::compact(),
            EncoderPreset::Resnet50 => EncoderConfig::resnet50(),
        };
        // The other presets keep the 8,000 steps they were measured with.
        let measured = if preset == EncoderPreset::Default { DescConfig::default().steps } else { 8000 };
        DescConfig { encoder, steps: measured, ..DescConfig::default() }
    };
    cfg.seed = seed;
    if let Some(s) = steps {
        cfg.steps = s;
    }
    let ckpt = ckpt.unwrap_or_else(|| out_dir.join("descriptor.ckpt"));
    let mut t = DescTrainer::resume_or_new(cfg.clone(), &ckpt)
        .with_context(|| format!("checkpoint {}", ckpt.display()))?;
    let bar = steps_bar(cfg.steps, t.progress.steps);
    let mut recent = Vec::new();
    t.run(&ckpt, &mut |step, loss| {
        bar.set_position(step as u64);
        recent.push(loss);
        if recent.len() >= 50 {
            let m = recent.iter().sum::<f64>() / recent.len() as f64;
            bar.set_message(format!("loss {m:.3}"));
            if bar.is_hidden() && step % 200 == 0 {
                println!("step {step}: loss {m:.3}");
            }
            recent.clear();
        }
    })?;
    bar.finish();
    t.export(
        out_dir,
        serde_json::json!({ "config": cfg, "steps": t.progress.steps, "train_seconds": t.progress.seconds }),
    )?;
    let enc = Encoders::load(out_dir)?;
    let (houses, per) = if smoke { (1, 2) } else { (8, 40) };
    let eval_worlds = vfnav_policy::train::make_worlds(vfnav_sim::EVAL_SEEDS.start + 800_000, houses)?;
    println!("evaluating single-panorama matching in {houses} unseen houses...");
    let cache = vfnav_descriptor::torch::default_cache_dir();
    let houses_eval = evaluate_matching(&enc, &eval_worlds, per, 1, Some(&cache))?;
    println!("unseen houses: {houses_eval:?}");
    let r2v_root = Path::new("fixtures/plans/r2v/plans");
    let mut r2v_worlds = Vec::new();
    if r2v_root.is_dir() {
        let mut files = Vec::new();
        collect_txt(r2v_root, &mut files);
        files.sort();
        for f in files.iter().step_by((files.len() / houses.max(1)).max(1)).take(houses) {
            let text = std::fs::read_to_string(f)?;
            let plan = vfnav_floorplan::import_r2v(
                &text,
                &vfnav_floorplan::R2vParams { m_per_px: None, name: f.display().to_string() },
            )?
            .plan;
            r2v_worlds.push(std::sync::Arc::new(vfnav_sim::World::furnished(&plan, 0)?));
        }
    }
    let r2v_eval = evaluate_matching(&enc, &r2v_worlds, per, 2, Some(&cache))?;
    println!("R2V plans: {r2v_eval:?}");
    let report = serde_json::json!({
        "config": cfg,
        "steps": t.progress.steps,
        "train_seconds": t.progress.seconds,
        "matching_unseen_houses": houses_eval,
        "matching_r2v": r2v_eval,
        "loss_curve": t.progress.loss,
    });
    let rp = out_dir.join("descriptor_report.json");
    std::fs::write(&rp, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", rp.display()))?;
    draw_descriptor_curve(&t.progress.loss, &out_dir.join("descriptor_curve.png"))?;
    println!("wrote {} and the encoders in {}", rp.display(), out_dir.display());
    Ok(())
}

/// The PPO learning rate over a run as the learning curve recorded it, in words: runs at a
/// constant rate and linear falls, a new one wherever the rate rose (a continuation that extended
/// a decay restarts it from a higher rate). Points without a rate ran at `lr0` (the constant rate
/// before rates were recorded). `None` for a run whose rate never changed.
fn lr_schedule(log: &[vfnav_policy::train::LogPoint], bc_steps: u64, lr0: f64) -> Option<String> {
    let pts: Vec<(u64, f64)> = log
        .iter()
        .filter(|p| p.phase == "ppo")
        .map(|p| (p.env_steps.saturating_sub(bc_steps), p.lr.unwrap_or(lr0)))
        .collect();
    if pts.iter().all(|&(_, r)| r == lr0) {
        return None;
    }
    let mut parts = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        // A run of equal rates, then a run of falling ones, up to the next rise.
        let start = pts[k];
        let mut j = k;
        while j + 1 < pts.len() && pts[j + 1].1 == start.1 {
            j += 1;
        }
        if j > k || j + 1 == pts.len() || pts[j + 1].1 > start.1 {
            parts.push(format!("{:.2e} from PPO step {} to {}", start.1, start.0, pts[j].0));
        }
        if j + 1 < pts.len() && pts[j + 1].1 < pts[j].1 {
            let from = pts[j];
            let mut e = j + 1;
            while e + 1 < pts.len() && pts[e + 1].1 < pts[e].1 {
                e += 1;
            }
            parts.push(format!(
                "falling linearly from {:.2e} at PPO step {} to {:.2e} at {}",
                from.1, from.0, pts[e].1, pts[e].0
            ));
            j = e;
        }
        k = j + 1;
    }
    Some(format!("the learning rate (each update's is on the learning curve): {}", parts.join(", then ")))
}

fn collect_txt(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                collect_txt(&p, out);
            } else if p.extension().is_some_and(|x| x == "txt") {
                out.push(p);
            }
        }
    }
}

/// Refuses a `--clutter` share outside [0, 1].
pub fn check_clutter(share: f64) -> anyhow::Result<()> {
    if !(0.0..=1.0).contains(&share) {
        bail!("--clutter {share} is not a share: give a number from 0 to 1");
    }
    Ok(())
}

/// The training panoramas' looks `vfnav train-layout --examples` and `--validate` render with:
/// the clutter share (checked), the furniture among it, the fittings.
pub fn layout_looks(
    clutter: f64,
    furniture_clutter: bool,
    fittings: bool,
) -> anyhow::Result<vfnav_layout::train::TrainConfig> {
    check_clutter(clutter)?;
    Ok(vfnav_layout::train::TrainConfig { clutter, furniture_clutter, fittings, ..Default::default() })
}

/// How `vfnav train-layout` runs (besides its output).
#[derive(Clone, Debug, Default)]
pub struct LayoutRun {
    /// Optimizer steps in all (default: the trainer's).
    pub steps: Option<usize>,
    /// Stop (and export) after this many minutes.
    pub minutes: Option<f64>,
    /// Checkpoint folder (default OUT.ckpt).
    pub ckpt: Option<PathBuf>,
    /// Start a new run from these weights.
    pub init_from: Option<PathBuf>,
    /// Share of panoramas with clutter.
    pub clutter: f64,
    /// Furniture pieces in the clutter.
    pub furniture_clutter: bool,
    /// Skirting boards, door leaves and JPEG compression in the training panoramas.
    pub fittings: bool,
    /// Dilations of the network's context blocks.
    pub context: Vec<i64>,
    /// Bins per boundary of the likelihood head (0: none).
    pub bins: i64,
    /// A tiny run that proves the code path.
    pub smoke: bool,
}

/// `vfnav train-layout`: trains (or continues) the layout network and exports it to `out`.
pub fn train_layout(out: &Path, run: &LayoutRun) -> anyhow::Result<()> {
    use vfnav_layout::net::LayoutConfig;
    let (steps, minutes, ckpt, init_from, smoke) =
        (run.steps, run.minutes, run.ckpt.clone(), run.init_from.as_deref(), run.smoke);
    use vfnav_layout::train::{TrainConfig, Trainer};
    let mut cfg = if smoke {
        TrainConfig {
            net: LayoutConfig { channels: vec![8, 8, 8, 8, 8], hidden: 16, ..LayoutConfig::default() },
            houses: 2,
            batch: 4,
            group: 2,
            steps: 3,
            ..TrainConfig::default()
        }
    } else {
        TrainConfig::default()
    };
    if let Some(s) = steps {
        cfg.steps = s;
    }
    check_clutter(run.clutter)?;
    if let Some(d) = run.context.iter().find(|&&d| !(1..32).contains(&d)) {
        bail!("--context {d}: a dilation is a number of columns from 1 to 31");
    }
    cfg.clutter = run.clutter;
    cfg.furniture_clutter = run.furniture_clutter;
    cfg.fittings = run.fittings;
    if !run.context.is_empty() {
        cfg.net.context = run.context.clone();
    }
    if !(0..=256).contains(&run.bins) {
        bail!("--bins {}: give a number of bins from 0 (no likelihood head) to 256", run.bins);
    }
    cfg.net.bins = run.bins;
    let ckpt = ckpt.unwrap_or_else(|| out.with_extension("pt.ckpt"));
    let mut t = Trainer::resume_or_new(cfg.clone(), &ckpt)
        .with_context(|| format!("checkpoint {}", ckpt.display()))?;
    if let Some(w) = init_from
        && t.progress.steps == 0
    {
        let fresh = t.init_from(w)?;
        println!("started from {}; new variables: {}", w.display(), fresh.len());
    }
    let bar = steps_bar(cfg.steps, t.progress.steps);
    let deadline = minutes.map(|m| std::time::Instant::now() + std::time::Duration::from_secs_f64(m * 60.0));
    let mut recent = Vec::new();
    t.run(&ckpt, deadline, &mut |step, loss| {
        bar.set_position(step as u64);
        recent.push(loss.to_degrees());
        if recent.len() >= 50 {
            let mean = recent.iter().sum::<f64>() / recent.len() as f64;
            bar.set_message(format!("loss {mean:.2}°"));
            if bar.is_hidden() {
                println!("step {step}: mean boundary error {mean:.2}°");
            }
            recent.clear();
        }
    })?;
    bar.finish_and_clear();
    let (f, c) = t.validate();
    t.export(out, serde_json::json!({ "validation_median_deg": { "floor": f, "ceiling": c } }))?;
    println!(
        "{} steps ({:.0} s); validation (8 unseen houses, 128 panoramas): median floor boundary error {f:.2}°, ceiling {c:.2}°; wrote {}",
        t.progress.steps,
        t.progress.seconds,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::lr_schedule;
    use vfnav_policy::train::LogPoint;

    fn ppo(step: u64, lr: Option<f64>) -> LogPoint {
        LogPoint { phase: "ppo".into(), env_steps: 100 + step, lr, ..LogPoint::default() }
    }

    #[test]
    fn the_learning_rate_is_told_as_the_curve_recorded_it() {
        let bc = LogPoint { phase: "bc".into(), env_steps: 100, ..LogPoint::default() };
        let flat = [bc.clone(), ppo(10, None), ppo(20, Some(2e-4))];
        assert_eq!(lr_schedule(&flat, 100, 2e-4), None);
        // Constant, a fall to near 0, then a continuation that restarted the fall from half.
        let log = [
            bc,
            ppo(10, None),
            ppo(20, None),
            ppo(30, Some(2e-4)),
            ppo(40, Some(1e-4)),
            ppo(50, Some(1e-8)),
            ppo(60, Some(1e-4)),
            ppo(70, Some(1e-8)),
        ];
        let text = lr_schedule(&log, 100, 2e-4).unwrap();
        assert_eq!(
            text,
            "the learning rate (each update's is on the learning curve): 2.00e-4 from PPO step 10 to 30, \
             then falling linearly from 2.00e-4 at PPO step 30 to 1.00e-8 at 50, then falling linearly \
             from 1.00e-4 at PPO step 60 to 1.00e-8 at 70"
        );
    }
}
