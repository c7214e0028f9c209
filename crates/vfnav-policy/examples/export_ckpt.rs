//! Exports a training checkpoint (`policy.ot` + `progress.json` in a folder) to TorchScript with
//! the current export code, keeping the training figures of an existing sidecar: for a change of
//! the traced forward that leaves the function unchanged (a rewritten LSTM cell, say), or a
//! checkpoint whose run was stopped before its own export.
//!
//! `cargo run --release -p vfnav-policy --example export_ckpt -- CKPT_DIR OUT.pt [SIDECAR.json]`
//! (the sidecar's `training` section is copied; without one it is empty).
use tch::{Device, nn};
use vfnav_policy::export::export_policy;
use vfnav_policy::net::PolicyNet;
use vfnav_policy::train::TrainConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: export_ckpt CKPT_DIR OUT.pt [SIDECAR.json]";
    let (dir, out) = match (args.get(1), args.get(2)) {
        (Some(d), Some(o)) => (std::path::PathBuf::from(d), std::path::PathBuf::from(o)),
        _ => return Err(usage.into()),
    };
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("progress.json"))?)?;
    let cfg: TrainConfig = serde_json::from_value(doc["config"].clone())?;
    let training = match args.get(3) {
        Some(side) => {
            serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(side)?)?["training"].clone()
        }
        None => serde_json::Value::Null,
    };
    let mut vs = nn::VarStore::new(Device::Cpu);
    let _net = PolicyNet::new(&vs.root(), &cfg.policy);
    // The auxiliary head of a training checkpoint is not part of the exported network.
    vs.load_partial(dir.join("policy.ot"))?;
    export_policy(&vs, &cfg.policy, &out, training)?;
    Ok(())
}
