//! The models folder: which files it holds, where it is, and loading them.

use std::path::{Path, PathBuf};

use vfnav_descriptor::torch::Encoders;
use vfnav_policy::TorchController;

use crate::error::{ModelsError, Result};

/// The files of a models folder that the navigator runs.
pub const MODEL_FILES: &[&str] =
    &["image_encoder.pt", "map_encoder.pt", "descriptor.json", "policy.pt", "policy.json"];

/// The models folder when none is given: `$VFNAV_MODELS`, else `fixtures/models` under the
/// current folder, else the one of the source tree this crate was built from.
pub fn default_models_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("VFNAV_MODELS") {
        return PathBuf::from(dir);
    }
    let here = PathBuf::from("fixtures/models");
    if here.is_dir() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models")
}

/// The model files of a models folder.
#[derive(Clone, Debug)]
pub struct ModelPaths {
    /// The folder (image_encoder.pt, map_encoder.pt, descriptor.json).
    pub dir: PathBuf,
    /// policy.pt (with policy.json beside it).
    pub policy: PathBuf,
}

impl ModelPaths {
    /// The committed layout of `dir`; checks that the files are there.
    pub fn new(dir: &Path) -> Result<Self> {
        let missing: Vec<&str> = MODEL_FILES.iter().copied().filter(|f| !dir.join(f).is_file()).collect();
        if !missing.is_empty() {
            return Err(ModelsError::Folder {
                dir: dir.to_path_buf(),
                reason: format!(
                    "lacks {} (train them with `cargo xtask fixtures`, or point --models at a folder that has them)",
                    missing.join(", ")
                ),
            });
        }
        Ok(Self { dir: dir.to_path_buf(), policy: dir.join("policy.pt") })
    }

    /// Loads the encoders.
    pub fn encoders(&self) -> Result<Encoders> {
        Ok(Encoders::load(&self.dir)?)
    }

    /// Loads the policy.
    pub fn controller(&self) -> Result<TorchController> {
        Ok(TorchController::load(&self.policy)?)
    }
}
