//! Short-goal evaluation of a checkpoint (`policy.ot` + `progress.json` in a folder), the
//! trainer's final evaluation: greedy once, then sampled with each generator seed given, and the
//! mean and spread over the seeds. The sampled figures move with the seed by a few points on 256
//! episodes; compare checkpoints over several seeds, not one.
//!
//! `cargo run --release -p vfnav-policy --example eval_seeds -- CKPT_DIR EPISODES SEED...
//! [--temperature T[,T...]] [--houses test|validation|FIRST_SEED:COUNT]` (every checkpoint meets
//! the same episodes with the same actuation noise; seed 0 is the trainer's own sampled figure).
//! `--temperature` divides the logits before drawing (1, the default: the policy's own
//! distribution; a list runs each); `--houses validation` runs 8 other unseen houses, to choose
//! such a setting by before measuring it on the test houses, and `--houses FIRST_SEED:COUNT` any
//! other set (the episodes go round the houses in turn; `1400000:256` is the trainer's
//! `broad_eval`). It also tells where the SPL goes: failures (STOP away from the goal, or the step
//! limit) against longer paths than the shortest one, and how the figures spread over the houses.
#![allow(clippy::print_stdout)]
use tch::{Device, nn};
use vfnav_policy::actions::check_temperature;
use vfnav_policy::net::PolicyNet;
use vfnav_policy::train::{
    EvalEpisode, EvalSpec, NEAR_GOAL_M, TEST_HOUSES, TrainConfig, VALIDATION_HOUSES, evaluate_net_spec,
};

/// Where the SPL goes: the share lost to failures (by kind) and to longer paths, and how much
/// longer the successful paths are.
fn breakdown(label: &str, eps: &[EvalEpisode]) {
    let n = eps.len().max(1) as f64;
    let ok: Vec<&EvalEpisode> = eps.iter().filter(|e| e.outcome.success).collect();
    let wrong_stop = eps.iter().filter(|e| !e.outcome.success && e.stopped).count();
    let timeout = eps.iter().filter(|e| !e.stopped).count();
    let lost_fail = (eps.len() - ok.len()) as f64 / n;
    let lost_path = ok.iter().map(|e| 1.0 - e.outcome.spl()).sum::<f64>() / n;
    let mut ratio: Vec<f64> = ok.iter().map(|e| e.outcome.path_m / e.outcome.geodesic_m.max(1e-9)).collect();
    ratio.sort_by(f64::total_cmp);
    let q =
        |p: f64| ratio.get(((ratio.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(f64::NAN);
    let (mut short, mut long) = ((0.0, 0usize), (0.0, 0usize));
    for e in &ok {
        let b = if e.outcome.geodesic_m < 3.0 { &mut short } else { &mut long };
        b.0 += e.outcome.spl();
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

/// Where the longer paths come from: the SPL lost to them in same-room and through-door episodes,
/// and the successes' extra metres before first coming within `NEAR_GOAL_M` of the goal (over the
/// geodesic less that radius) and after it (the end game, over the radius less the success
/// radius a direct approach would need).
fn path_excess(label: &str, eps: &[EvalEpisode]) {
    let n = eps.len().max(1) as f64;
    let lost = |cross: bool| {
        let of: Vec<&EvalEpisode> = eps.iter().filter(|e| e.cross_room == cross).collect();
        let path = of.iter().filter(|e| e.outcome.success).map(|e| 1.0 - e.outcome.spl()).sum::<f64>();
        let fail = of.iter().filter(|e| !e.outcome.success).count() as f64;
        (
            of.len(),
            path / n,
            fail / n,
            of.iter().map(|e| e.outcome.spl()).sum::<f64>() / of.len().max(1) as f64,
        )
    };
    let (same, cross) = (lost(false), lost(true));
    let ok: Vec<&EvalEpisode> = eps.iter().filter(|e| e.outcome.success).collect();
    let k = ok.len().max(1) as f64;
    let before = ok
        .iter()
        .filter_map(|e| e.path_near_m.map(|p| p - (e.outcome.geodesic_m - NEAR_GOAL_M).max(0.0)))
        .sum::<f64>()
        / k;
    let after = ok.iter().filter_map(|e| e.path_near_m.map(|p| e.outcome.path_m - p)).sum::<f64>() / k;
    let geo = ok.iter().map(|e| e.outcome.geodesic_m).sum::<f64>() / k;
    println!(
        "{label}: same room {} episodes (SPL {:.3}; lost to longer paths {:.3}, to failures {:.3}), through a door {} \
         (SPL {:.3}; lost {:.3}, {:.3}) of the whole; successes: mean geodesic {geo:.2} m, extra metres before \
         coming within {NEAR_GOAL_M} m {before:.2}, metres driven after it {after:.2}",
        same.0, same.3, same.1, same.2, cross.0, cross.3, cross.1, cross.2
    );
}

/// Mean and sample standard deviation of `f` over `rows` (at least two).
fn mean_sd(rows: &[(f64, f64)], f: &dyn Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let n = rows.len() as f64;
    let m = rows.iter().map(f).sum::<f64>() / n;
    (m, (rows.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

/// How much of the figure is the choice of houses: success and SPL per house (episode `i` is in
/// house `i % houses`; seeds pooled), their spread over the houses, and the standard error of the
/// mean that spread gives (the episodes of one house are not independent draws).
fn by_house(label: &str, eps: &[EvalEpisode], houses: usize) {
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); houses];
    for e in eps {
        let h = &mut sums[e.index % houses];
        h.0 += f64::from(u8::from(e.outcome.success));
        h.1 += e.outcome.spl();
        h.2 += 1;
    }
    let per: Vec<(f64, f64)> =
        sums.iter().filter(|h| h.2 > 0).map(|h| (h.0 / h.2 as f64, h.1 / h.2 as f64)).collect();
    if per.len() < 2 {
        return;
    }
    let stat = |f: &dyn Fn(&(f64, f64)) -> f64| {
        let (m, sd) = mean_sd(&per, f);
        let (lo, hi) =
            per.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        (m, sd, sd / (per.len() as f64).sqrt(), lo, hi)
    };
    let (s, p) = (stat(&|r| r.0), stat(&|r| r.1));
    println!(
        "{label}, per house ({} houses): success {:.3} (sd over houses {:.3}, standard error {:.3}, range \
         {:.2}–{:.2}), SPL {:.3} (sd {:.3}, standard error {:.3}, range {:.2}–{:.2})",
        per.len(),
        s.0,
        s.1,
        s.2,
        s.3,
        s.4,
        p.0,
        p.1,
        p.2,
        p.3,
        p.4
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let usage = "usage: eval_seeds CKPT_DIR EPISODES SEED... [--temperature T[,T...]] [--houses test|validation|FIRST_SEED:COUNT]";
    let mut args = std::env::args().skip(1);
    let (mut positional, mut temperatures) = (Vec::new(), vec![1.0f32]);
    let (mut first_house, mut houses) = (TEST_HOUSES, 8usize);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--temperature" => {
                let list = args.next().ok_or(usage)?;
                temperatures = list
                    .split(',')
                    .map(|t| t.parse::<f32>().map_err(|e| format!("--temperature {t}: {e}")))
                    .collect::<Result<_, _>>()?;
                for &t in &temperatures {
                    check_temperature(t)?;
                }
            }
            "--houses" => {
                (first_house, houses) = match args.next().as_deref() {
                    Some("test") => (TEST_HOUSES, 8),
                    Some("validation") => (VALIDATION_HOUSES, 8),
                    Some(range) => {
                        let (a, n) = range.split_once(':').ok_or(usage)?;
                        (a.parse()?, n.parse()?)
                    }
                    None => return Err(usage.into()),
                }
            }
            _ => positional.push(a),
        }
    }
    let dir = std::path::PathBuf::from(positional.first().ok_or(usage)?);
    let episodes: usize = positional.get(1).ok_or(usage)?.parse()?;
    let seeds = positional[2..].iter().map(|s| s.parse::<u64>()).collect::<Result<Vec<_>, _>>()?;
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json"))?)?;
    let cfg: TrainConfig = serde_json::from_value(doc["config"].clone())?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    // The auxiliary head is not needed to act.
    vs.load_partial(dir.join("policy.ot"))?;
    let base = EvalSpec { first_house, houses, ..EvalSpec::test(episodes) };
    let houses = match (first_house, houses) {
        (TEST_HOUSES, 8) => "test".to_string(),
        (VALIDATION_HOUSES, 8) => "validation".to_string(),
        (a, n) => format!("{n} ({a}..{})", a + n as u64),
    };
    let g = evaluate_net_spec(&net, &cfg, &base, Device::Cpu)?;
    println!(
        "{houses} houses, greedy: success {:.3}, SPL {:.3} over {} episodes",
        g.success, g.spl, g.episodes
    );
    breakdown("greedy", &g.outcomes);
    path_excess("greedy", &g.outcomes);
    by_house("greedy", &g.outcomes, base.houses);
    for &temperature in &temperatures {
        let (mut runs, mut pooled) = (Vec::new(), Vec::new());
        for &seed in &seeds {
            let spec = EvalSpec { sample_seed: Some(seed), temperature, ..base };
            let r = evaluate_net_spec(&net, &cfg, &spec, Device::Cpu)?;
            println!(
                "sampled at temperature {temperature}, seed {seed}: success {:.3}, SPL {:.3}",
                r.success, r.spl
            );
            runs.push((r.success, r.spl));
            pooled.extend(r.outcomes);
        }
        if !pooled.is_empty() {
            breakdown(&format!("sampled at temperature {temperature}, all seeds"), &pooled);
            path_excess(&format!("sampled at temperature {temperature}, all seeds"), &pooled);
            by_house(&format!("sampled at temperature {temperature}, all seeds"), &pooled, base.houses);
        }
        if runs.len() > 1 {
            let ((sm, ss), (pm, ps)) = (mean_sd(&runs, &|r| r.0), mean_sd(&runs, &|r| r.1));
            println!(
                "{houses} houses, sampled at temperature {temperature} over {} seeds: success {sm:.3} ± {ss:.3}, \
                 SPL {pm:.3} ± {ps:.3} (mean ± sd)",
                runs.len()
            );
        }
    }
    Ok(())
}
