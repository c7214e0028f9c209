//! `vfnav doctor`: is libtorch usable here, on which device, and do the models load and run.

use std::path::Path;

use anyhow::{Context, bail};
use vfnav_models::{MODEL_FILES, ModelPaths, torch_info, torchscript_round_trip};

/// The layout network of `vfnav localize`.
const LAYOUT_FILE: &str = "layout.pt";

/// Prints the report for the models in `models` (the folder `eval` takes by default:
/// `$VFNAV_MODELS`, else `fixtures/models`); fails on the first thing that does not work.
pub fn run(models: &Path) -> anyhow::Result<()> {
    let info = torch_info();
    println!("libtorch: built for PyTorch 2.15.0 (tch 0.27), {} CPU threads", info.threads);
    println!("device: {} (CUDA available: {})", if info.cuda { "Cuda(0)" } else { "Cpu" }, info.cuda);
    let dir = std::env::temp_dir().join(format!("vfnav-doctor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let diff = torchscript_round_trip(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    let diff = diff?;
    println!("TorchScript round trip: traced, saved, loaded, max |difference| {diff:.2e}");
    if diff > 1e-6 {
        bail!("TorchScript round trip differs by {diff}");
    }
    for name in MODEL_FILES.iter().chain(&[LAYOUT_FILE]) {
        let p = models.join(name);
        match std::fs::metadata(&p) {
            Ok(m) => println!("model {name}: present ({:.1} MB)", m.len() as f64 / 1e6),
            Err(_) => println!("model {name}: missing (run `cargo xtask fixtures`)"),
        }
    }
    // Loading runs each network once on a blank input: a truncated or foreign file fails here.
    let paths = ModelPaths::new(models)?;
    paths.encoders().with_context(|| format!("loading the encoders from {}", models.display()))?;
    paths.controller().with_context(|| format!("loading {}", paths.policy.display()))?;
    let layout = models.join(LAYOUT_FILE);
    vfnav_layout::LayoutModel::load(&layout).with_context(|| format!("loading {}", layout.display()))?;
    println!("models in {}: load and run", models.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn torchscript_round_trip_matches() {
        let dir = tempfile::tempdir().unwrap();
        let diff = vfnav_models::torchscript_round_trip(dir.path()).unwrap();
        assert!(diff < 1e-6, "traced and loaded outputs differ by {diff}");
        assert!(dir.path().join("tiny.pt").exists());
    }
}
