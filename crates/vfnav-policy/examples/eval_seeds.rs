//! Short-goal evaluation of a checkpoint (`policy.ot` + `progress.json` in a folder), the
//! trainer's final evaluation: greedy once, then sampled with each generator seed given, and the
//! mean and spread over the seeds. The sampled figures move with the seed by a few points on 256
//! episodes; compare checkpoints over several seeds, not one.
//!
//! `cargo run --release -p vfnav-policy --example eval_seeds -- CKPT_DIR EPISODES SEED...`
//! (every checkpoint meets the same episodes with the same actuation noise; seed 0 is the
//! trainer's own sampled figure). It also tells where the SPL goes: failures (STOP away from the
//! goal, or the step limit) against longer paths than the shortest one.
#![allow(clippy::print_stdout)]
use tch::{Device, nn};
use vfnav_policy::net::PolicyNet;
use vfnav_policy::train::{EpisodeOutcome, TrainConfig, evaluate_net};

/// Where the SPL goes: the share lost to failures (by kind) and to longer paths, and how much
/// longer the successful paths are.
fn breakdown(label: &str, eps: &[EpisodeOutcome]) {
    let n = eps.len().max(1) as f64;
    let ok: Vec<&EpisodeOutcome> = eps.iter().filter(|e| e.success).collect();
    let wrong_stop = eps.iter().filter(|e| !e.success && e.stopped).count();
    let timeout = eps.iter().filter(|e| !e.stopped).count();
    let lost_fail = (eps.len() - ok.len()) as f64 / n;
    let lost_path = ok.iter().map(|e| 1.0 - e.spl()).sum::<f64>() / n;
    let mut ratio: Vec<f64> = ok.iter().map(|e| e.path_m / e.geodesic_m.max(1e-9)).collect();
    ratio.sort_by(f64::total_cmp);
    let q =
        |p: f64| ratio.get(((ratio.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(f64::NAN);
    let (mut short, mut long) = ((0.0, 0usize), (0.0, 0usize));
    for e in &ok {
        let b = if e.geodesic_m < 3.0 { &mut short } else { &mut long };
        b.0 += e.spl();
        b.1 += 1;
    }
    println!(
        "{label}: {} episodes; SPL lost to failures {lost_fail:.3} ({wrong_stop} STOP away from the goal, \
         {timeout} step limit), to longer paths {lost_path:.3}; path / geodesic of the successes: \
         median {:.2}, 75 % {:.2}, 90 % {:.2}, max {:.2}; SPL of the successes with geodesic < 3 m {:.3} \
         ({}), ≥ 3 m {:.3} ({}); steps per success {:.1}, collisions per success {:.2}",
        eps.len(),
        q(0.5),
        q(0.75),
        q(0.9),
        q(1.0),
        short.0 / short.1.max(1) as f64,
        short.1,
        long.0 / long.1.max(1) as f64,
        long.1,
        ok.iter().map(|e| e.steps as f64).sum::<f64>() / ok.len().max(1) as f64,
        ok.iter().map(|e| e.collisions as f64).sum::<f64>() / ok.len().max(1) as f64,
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: eval_seeds CKPT_DIR EPISODES SEED...";
    let dir = std::path::PathBuf::from(args.get(1).ok_or(usage)?);
    let episodes: usize = args.get(2).ok_or(usage)?.parse()?;
    let seeds = args[3..].iter().map(|s| s.parse::<u64>()).collect::<Result<Vec<_>, _>>()?;
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json"))?)?;
    let cfg: TrainConfig = serde_json::from_value(doc["config"].clone())?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    // The auxiliary head is not needed to act.
    vs.load_partial(dir.join("policy.ot"))?;
    let g = evaluate_net(&net, &cfg, episodes, None, Device::Cpu)?;
    println!("greedy: success {:.3}, SPL {:.3} over {} episodes", g.success, g.spl, g.episodes);
    breakdown("greedy", &g.outcomes);
    let (mut runs, mut pooled) = (Vec::new(), Vec::new());
    for &seed in &seeds {
        let r = evaluate_net(&net, &cfg, episodes, Some(seed), Device::Cpu)?;
        println!("sampled, seed {seed}: success {:.3}, SPL {:.3}", r.success, r.spl);
        runs.push((r.success, r.spl));
        pooled.extend(r.outcomes);
    }
    if !pooled.is_empty() {
        breakdown("sampled, all seeds", &pooled);
    }
    if runs.len() > 1 {
        let n = runs.len() as f64;
        let stat = |f: &dyn Fn(&(f64, f64)) -> f64| {
            let m = runs.iter().map(f).sum::<f64>() / n;
            let sd = (runs.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            (m, sd)
        };
        let ((sm, ss), (pm, ps)) = (stat(&|r| r.0), stat(&|r| r.1));
        println!(
            "sampled over {} seeds: success {sm:.3} ± {ss:.3}, SPL {pm:.3} ± {ps:.3} (mean ± sd)",
            runs.len()
        );
    }
    Ok(())
}
