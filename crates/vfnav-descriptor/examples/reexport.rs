//! Re-exports committed encoders from their weights, for a change of the traced forward that
//! leaves the function unchanged (an exact rewrite of an op, such as the
//! channels-last max-pool). The TorchScript files keep the weights as constants, not named
//! variables, so this recovers them in two steps with `reexport.py` beside this file:
//!
//! ```sh
//! cargo run --release -p vfnav-descriptor --features torch --example reexport -- markers fixtures/models /tmp/markers
//! python crates/vfnav-descriptor/examples/reexport.py fixtures/models /tmp/markers /tmp/weights.safetensors
//! cargo run --release -p vfnav-descriptor --features torch --example reexport -- export fixtures/models /tmp/weights.safetensors /tmp/out
//! ```
//!
//! `markers` traces the same network with every variable filled with its own marker value (k + 1
//! for the k-th name) and writes the names; the script pairs the committed module's constants with
//! the marker module's by where the traced code uses them, and writes the weights by name;
//! `export` loads them and traces the encoders with the current code.

use std::path::PathBuf;

use tch::{Device, nn};
use vfnav_descriptor::torch::{EncoderConfig, ImageEncoder, MapEncoder, export_encoders};

fn config(models: &std::path::Path) -> anyhow::Result<(EncoderConfig, serde_json::Value)> {
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(models.join("descriptor.json"))?)?;
    Ok((serde_json::from_value(doc["encoder"].clone())?, doc["training"].clone()))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: reexport markers MODELS OUT | reexport export MODELS WEIGHTS.safetensors OUT";
    let (mode, models) = match args.as_slice() {
        [m, d, ..] => (m.as_str(), PathBuf::from(d)),
        _ => anyhow::bail!(usage),
    };
    let (cfg, training) = config(&models)?;
    let mut vs = nn::VarStore::new(Device::Cpu);
    let _image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
    let _map = MapEncoder::new(&(vs.root() / "map"), &cfg);
    match (mode, &args[2..]) {
        ("markers", [out]) => {
            let mut vars: Vec<(String, tch::Tensor)> = vs.variables().into_iter().collect();
            vars.sort_by(|a, b| a.0.cmp(&b.0));
            tch::no_grad(|| {
                for (k, (_, t)) in vars.iter_mut().enumerate() {
                    let _ = t.fill_((k + 1) as f64);
                }
            });
            let out = PathBuf::from(out);
            export_encoders(&vs, &cfg, &out, serde_json::Value::Null)?;
            let names: Vec<&String> = vars.iter().map(|(n, _)| n).collect();
            std::fs::write(out.join("names.json"), serde_json::to_string(&names)?)?;
        }
        ("export", [weights, out]) => {
            vs.load(weights)?;
            export_encoders(&vs, &cfg, &PathBuf::from(out), training)?;
        }
        _ => anyhow::bail!(usage),
    }
    Ok(())
}
