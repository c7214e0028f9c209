//! Diagnostic: behaviour cloning on expert rollouts, accuracy on a held-out rollout, with and
//! without the previous action and the images.
//! `cargo run --release -p vfnav-policy --example bc_heldout -- [ROLLOUTS] [PASSES]`
#![allow(clippy::print_stdout)]
use rand::SeedableRng;
use tch::nn::OptimizerConfig;
use tch::{Kind, Tensor};
use vfnav_policy::net::START_TOKEN;
use vfnav_policy::train::{Rollout, TrainConfig, Trainer, bc_update};

fn accuracy(t: &Trainer, ro: &Rollout, hide_prev: bool) -> (f64, f64) {
    let (tt, n) = (ro.t as i64, ro.n as i64);
    let goals = Tensor::from_slice(&ro.goals).view([tt, n, 3]);
    let mut prev = Tensor::from_slice(&ro.prev_actions).view([tt, n]);
    if hide_prev {
        prev = prev.full_like(START_TOKEN);
    }
    let masks = Tensor::from_slice(&ro.masks).view([tt, n]);
    let labels = Tensor::from_slice(&ro.labels).view([tt, n]);
    let (logits, _) = tch::no_grad(|| t.net().sequence(&ro.images, &goals, &prev, &masks, &ro.init_state));
    let acc =
        logits.argmax(-1, false).eq_tensor(&labels).to_kind(Kind::Float).mean(Kind::Float).double_value(&[]);
    let loss = logits.view([-1, 4]).cross_entropy_for_logits(&labels.view([-1])).double_value(&[]);
    (acc, loss)
}

fn main() {
    let k: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(6);
    let passes: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    for variant in ["normal", "no-prev", "no-images"] {
        let cfg = TrainConfig { houses: 16, ..TrainConfig::default() };
        let mut t = Trainer::new(cfg).expect("trainer");
        let mut data: Vec<Rollout> = (0..=k).map(|_| t.collect(Some(1.0)).expect("rollout")).collect();
        if variant == "no-images" {
            for ro in &mut data {
                ro.images = ro.images.zeros_like();
            }
        }
        if variant == "no-prev" {
            for ro in &mut data {
                ro.prev_actions.iter_mut().for_each(|a| *a = START_TOKEN);
            }
        }
        let held = data.pop().expect("held-out");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut opt = tch::nn::Adam::default().build(t.var_store(), 1e-3).expect("opt");
        for pass in 0..passes {
            for ro in &data {
                bc_update(t.net(), &mut opt, ro, 1, 4, t.aux(), &mut rng, tch::Device::Cpu);
            }
            if pass % 5 == 4 {
                let (a, l) = accuracy(&t, &held, variant == "no-prev");
                let (ta, tl) = accuracy(&t, &data[0], variant == "no-prev");
                println!(
                    "{variant} pass {pass}: train acc {ta:.3} loss {tl:.3} | held-out acc {a:.3} loss {l:.3}"
                );
            }
        }
    }
}
