//! Diagnostic: where a PPO minibatch's time goes (CNN features vs the step-by-step LSTM), on
//! the default network (or one with another LSTM hidden size) with a `[64, 4]` sequence batch.
//!
//! `cargo run --release -p vfnav-policy --example update_profile [HIDDEN]`
#![allow(clippy::print_stdout)]
use std::time::Instant;

use tch::{Device, Kind, Tensor, nn};
use vfnav_policy::net::{PolicyConfig, PolicyNet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut cfg = PolicyConfig::default();
    if let Some(h) = std::env::args().nth(1) {
        cfg.hidden = h.parse().map_err(|_| format!("HIDDEN must be a whole number, not {h:?}"))?;
    }
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg);
    let (t, b) = (64i64, 4i64);
    let s = cfg.image_size;
    let images = Tensor::rand([t, b, 3, s, s], (Kind::Float, Device::Cpu)) * 255.0;
    let goals = Tensor::rand([t, b, 3], (Kind::Float, Device::Cpu));
    let prev = Tensor::zeros([t, b], (Kind::Int64, Device::Cpu));
    let masks = Tensor::ones([t, b], (Kind::Float, Device::Cpu));
    let state = net.zero_state(b);
    for round in 0..3 {
        let t0 = Instant::now();
        let f = net.features(&images.view([t * b, 3, s, s]), &goals.view([t * b, 3]), &prev.view([t * b]));
        f.sum(Kind::Float).backward();
        let cnn = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let (logits, values) = net.sequence(&images, &goals, &prev, &masks, &state);
        (logits.sum(Kind::Float) + values.sum(Kind::Float)).backward();
        let all = t0.elapsed().as_secs_f64();
        println!("round {round}: features fwd+bwd {:.3} s, whole sequence fwd+bwd {all:.3} s", cnn);
    }
    Ok(())
}
