//! `vfnav doctor`: is libtorch usable here, on which device, and which committed models exist.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use tch::{CModule, Device, Kind, Tensor, nn, nn::Module};

/// The models `cargo xtask fixtures` commits, by file name.
pub const MODEL_FILES: &[&str] = &["image_encoder.pt", "map_encoder.pt", "policy.pt"];

/// Where the committed models are: `$VFNAV_MODELS`, else `fixtures/models` under the current
/// folder, else the one of the source tree this binary was built from.
pub fn models_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("VFNAV_MODELS") {
        return PathBuf::from(dir);
    }
    let here = PathBuf::from("fixtures/models");
    if here.is_dir() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models")
}

/// Traces a tiny network from Rust, saves it as TorchScript in `dir`, loads it back with
/// `CModule` and returns the largest absolute difference between the two outputs.
pub fn torchscript_round_trip(dir: &Path) -> anyhow::Result<f64> {
    tch::manual_seed(0);
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = nn::seq()
        .add(nn::linear(vs.root() / "l1", 4, 8, Default::default()))
        .add_fn(|x| x.relu())
        .add(nn::linear(vs.root() / "l2", 8, 3, Default::default()));
    vs.freeze();
    let x = Tensor::randn([5, 4], (Kind::Float, Device::Cpu));
    let want = net.forward(&x);
    let mut closure = |inputs: &[Tensor]| vec![net.forward(&inputs[0])];
    let traced = CModule::create_by_tracing("Tiny", "forward", std::slice::from_ref(&x), &mut closure)?;
    let path = dir.join("tiny.pt");
    traced.save(&path).with_context(|| format!("saving {}", path.display()))?;
    let loaded = CModule::load(&path).with_context(|| format!("loading {}", path.display()))?;
    let got = loaded.forward_ts(&[&x])?;
    if got.size() != want.size() {
        bail!("TorchScript output has shape {:?}, expected {:?}", got.size(), want.size());
    }
    Ok((got - want).abs().max().double_value(&[]))
}

/// Prints the report.
pub fn run() -> anyhow::Result<()> {
    let device = Device::cuda_if_available();
    println!("libtorch: built for PyTorch 2.15.0 (tch 0.27), {} CPU threads", tch::get_num_threads());
    println!("device: {device:?} (CUDA available: {})", tch::Cuda::is_available());
    let dir = std::env::temp_dir().join(format!("vfnav-doctor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let diff = torchscript_round_trip(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    let diff = diff?;
    println!("TorchScript round trip: traced, saved, loaded, max |difference| {diff:.2e}");
    if diff > 1e-6 {
        bail!("TorchScript round trip differs by {diff}");
    }
    let models = models_dir();
    for name in MODEL_FILES {
        let p = models.join(name);
        match std::fs::metadata(&p) {
            Ok(m) => println!("model {name}: present ({:.1} MB)", m.len() as f64 / 1e6),
            Err(_) => println!("model {name}: missing (run `cargo xtask fixtures`)"),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn torchscript_round_trip_matches() {
        let dir = tempfile::tempdir().unwrap();
        let diff = super::torchscript_round_trip(dir.path()).unwrap();
        assert!(diff < 1e-6, "traced and loaded outputs differ by {diff}");
        assert!(dir.path().join("tiny.pt").exists());
    }
}
