//! Diagnostic: the checkpoint's action probabilities for chosen goals and previous actions on
//! a grey image. `cargo run --release -p vfnav-policy --example probe -- CKPT_DIR`
#![allow(clippy::print_stdout)]
use tch::{Device, Kind, Tensor, nn};
use vfnav_policy::net::{PolicyNet, START_TOKEN};
use vfnav_policy::train::TrainConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).ok_or("usage: probe CKPT_DIR")?);
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json"))?)?;
    let cfg: TrainConfig = serde_json::from_value(doc["config"].clone())?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    vs.load(dir.join("policy.ot"))?;
    let s = cfg.policy.image_size;
    let img = Tensor::full([1, 3, s, s], 128.0, (Kind::Float, Device::Cpu));
    for (rho, phi) in [(3.0f32, 0.0f32), (3.0, 1.2), (3.0, -1.2), (3.0, 3.0), (0.1, 0.0)] {
        for prev in [START_TOKEN, 1, 2, 3] {
            let g = Tensor::from_slice(&[rho, phi.cos(), phi.sin()]).view([1, 3]);
            let (logits, v, _) = tch::no_grad(|| {
                net.step(
                    &img,
                    &g,
                    &Tensor::from_slice(&[prev]),
                    &Tensor::from_slice(&[0.0f32]),
                    &net.zero_state(1),
                )
            });
            let p: Vec<f32> = Vec::try_from(logits.softmax(-1, Kind::Float).flatten(0, -1))?;
            println!(
                "rho {rho} phi {phi:+.1} prev {prev}: p [stop fwd left right] {:.2?} value {:.2}",
                p,
                v.double_value(&[0])
            );
        }
    }
    Ok(())
}
