//! Short-goal evaluation of a checkpoint (`policy.ot` + `progress.json` in a folder), the
//! trainer's final evaluation: greedy once, then sampled with each generator seed given, and the
//! mean and spread over the seeds. The sampled figures move with the seed by a few points on 256
//! episodes; compare checkpoints over several seeds, not one.
//!
//! `cargo run --release -p vfnav-policy --example eval_seeds -- CKPT_DIR EPISODES SEED...`
//! (every checkpoint meets the same episodes with the same actuation noise; seed 0 is the
//! trainer's own sampled figure).
#![allow(clippy::print_stdout)]
use tch::{Device, nn};
use vfnav_policy::net::PolicyNet;
use vfnav_policy::train::{TrainConfig, evaluate_net};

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
    let mut runs = Vec::new();
    for &seed in &seeds {
        let r = evaluate_net(&net, &cfg, episodes, Some(seed), Device::Cpu)?;
        println!("sampled, seed {seed}: success {:.3}, SPL {:.3}", r.success, r.spl);
        runs.push((r.success, r.spl));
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
