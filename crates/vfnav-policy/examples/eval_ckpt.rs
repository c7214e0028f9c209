//! Diagnostic: greedy (or sampled) episodes of a checkpoint (`policy.ot` + `progress.json` in a folder) in
//! unseen houses; prints per-episode outcome and action counts.
//!
//! `cargo run --release -p vfnav-policy --example eval_ckpt -- CKPT_DIR [EPISODES] [sample]`
//! (`sample`: draw actions from the policy's distribution instead of taking the most likely).
#![allow(clippy::print_stdout)]
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor, nn};
use vfnav_core::PolarGoal;
use vfnav_policy::actions::choose;
use vfnav_policy::images_to_tensor;
use vfnav_policy::net::{PolicyNet, START_TOKEN};
use vfnav_policy::train::{TrainConfig, make_worlds};
use vfnav_sim::{Action, Env, EnvConfig, EpisodeParams, sample_episode};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::PathBuf::from(args.get(1).ok_or("usage: eval_ckpt CKPT_DIR [EPISODES] [sample]")?);
    let episodes: usize = args.get(2).map_or(Ok(16), |s| s.parse())?;
    let mut sampler = args.get(3).is_some_and(|s| s == "sample").then(|| ChaCha8Rng::seed_from_u64(0));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json"))?)?;
    let cfg: TrainConfig = serde_json::from_value(doc["config"].clone())?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    vs.load(dir.join("policy.ot"))?;
    let worlds = make_worlds(vfnav_policy::train::TEST_HOUSES, 8)?;
    let s = cfg.policy.image_size as usize;
    let ecfg = EnvConfig {
        panorama: None,
        forward: Some((s, s)),
        max_steps: 500,
        jitter: false,
        ..EnvConfig::default()
    };
    let (mut succ, mut total) = (0, 0);
    // (episodes, SPL sum, successes) by geodesic distance: 1-2, 2-4, 4-8 m.
    let mut bins = [(0usize, 0.0f64, 0usize); 3];
    for k in 0..episodes {
        let w = worlds[k % worlds.len()].clone();
        let ep = sample_episode(&w, 99, k as u64, &EpisodeParams::short_goals())?;
        let geo = ep.geodesic_m;
        let mut env = Env::new(Arc::clone(&w), ecfg, 7_000 + k as u64);
        env.reset(ep)?;
        let mut state = net.zero_state(1);
        let mut prev = START_TOKEN;
        let mut mask = 0.0f32;
        let mut counts = [0usize; 4];
        let mut agree = 0usize;
        let mut confusion = [[0usize; 4]; 4];
        let field = vfnav_policy::expert::expert_field(w.nav(), env.episode().ok_or("no episode")?.goal)?;
        let mut steps = 0;
        let r = loop {
            let o = env.observation();
            let img = o.forward.as_ref().ok_or("no image")?;
            let images = images_to_tensor(&[img])?;
            let g = PolarGoal::from_pose(o.pose, o.goal).features();
            let (logits, _, ns) = tch::no_grad(|| {
                net.step(
                    &images,
                    &Tensor::from_slice(&g).view([1, 3]),
                    &Tensor::from_slice(&[prev]),
                    &Tensor::from_slice(&[mask]),
                    &state,
                )
            });
            state = ns;
            let row: Vec<f32> = Vec::<f32>::try_from(logits.flatten(0, -1))?;
            let a = choose(&row, sampler.as_mut()).0 as i64;
            counts[a as usize] += 1;
            let label = vfnav_policy::expert::expert_action(&field, w.nav(), o.pose, 0.2) as usize;
            agree += usize::from(label == a as usize);
            confusion[label][a as usize] += 1;
            let r = env.step(Action::ALL[a as usize])?;
            steps += 1;
            prev = a;
            mask = 1.0;
            if r.done {
                break r;
            }
        };
        total += 1;
        succ += usize::from(r.success);
        let spl = if r.success { geo / env.path_m().max(geo).max(1e-9) } else { 0.0 };
        let bin = if geo < 2.0 {
            0
        } else if geo < 4.0 {
            1
        } else {
            2
        };
        bins[bin].0 += 1;
        bins[bin].1 += spl;
        bins[bin].2 += usize::from(r.success);
        println!(
            "ep {k}: geo {geo:.2} m, path {:.2} m, spl {spl:.3}, {steps} steps, success {}, final d {:.2} m, collisions {}, actions [stop fwd left right] {counts:?}, agree {agree}, confusion label->act {confusion:?}",
            env.path_m(),
            r.success,
            env.distance_to_goal(),
            env.collisions()
        );
    }
    println!("success {succ}/{total}");
    for (name, (n, spl, ok)) in ["1-2 m", "2-4 m", "4-8 m"].iter().zip(bins) {
        println!(
            "geodesic {name}: {n} episodes, success {ok}, SPL sum {spl:.2} (mean {:.3})",
            spl / n.max(1) as f64
        );
    }
    Ok(())
}
