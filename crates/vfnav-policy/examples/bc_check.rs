//! Diagnostic: can the network fit one rollout of expert labels? Prints the BC loss per pass.
#![allow(clippy::print_stdout)]
use rand::SeedableRng;
use tch::nn::OptimizerConfig;
use vfnav_policy::train::{TrainConfig, Trainer, bc_update};

fn main() {
    let cfg = TrainConfig { houses: 4, ..TrainConfig::default() };
    let mut t = Trainer::new(cfg).expect("trainer");
    let mut ro = t.collect(Some(1.0)).expect("rollout");
    if std::env::args().any(|a| a == "--no-images") {
        ro.images = ro.images.zeros_like();
    }
    let mut counts = [0usize; 4];
    for &l in &ro.labels {
        counts[l as usize] += 1;
    }
    println!("labels {counts:?}");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut opt = tch::nn::Adam::default().build(t.var_store(), 2e-3).expect("opt");
    for pass in 0..30 {
        let s = bc_update(t.net(), &mut opt, &ro, 1, 4, t.aux(), &mut rng, tch::Device::Cpu);
        if pass % 5 == 0 {
            println!("pass {pass}: loss {:.3} entropy {:.3}", s.policy, s.entropy);
        }
    }
}
