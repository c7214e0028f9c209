//! Checkpoints: saving, resuming (refusing another configuration), widening.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, nn};

use super::{Progress, TrainConfig, Trainer};
use crate::aux::{AUX_PATH, AuxHead, AuxParams};
use crate::error::{PolicyError, Result};
use crate::net::{PolicyConfig, PolicyNet};
use crate::ppo::PpoParams;

impl Trainer {
    /// Saves the variables and the progress into `dir`.
    pub fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| PolicyError::Io { path: dir.to_path_buf(), source })?;
        let tmp = dir.join("policy.ot.tmp");
        self.vs.save(&tmp)?;
        std::fs::rename(&tmp, dir.join("policy.ot"))
            .map_err(|source| PolicyError::Io { path: dir.join("policy.ot"), source })?;
        let doc = serde_json::json!({ "config": self.cfg, "progress": self.progress });
        // Written beside and renamed over, as the weights: a run cut off mid-write keeps the last
        // whole progress.
        let path = dir.join("progress.json");
        let tmp = dir.join("progress.json.tmp");
        std::fs::write(&tmp, serde_json::to_string(&doc).unwrap_or_default())
            .map_err(|source| PolicyError::Io { path: tmp.clone(), source })?;
        std::fs::rename(&tmp, &path).map_err(|source| PolicyError::Io { path, source })
    }

    /// Resumes from `dir` if it holds a checkpoint of the same configuration (the step counts may
    /// differ: a run can be extended or shortened, and the auxiliary task, the share of door goals
    /// and the learning-rate decay may change); a fresh start if `dir` holds no checkpoint. A
    /// checkpoint of another configuration is an error naming the fields that differ, never
    /// overwritten.
    pub fn resume_or_new(cfg: TrainConfig, dir: &Path) -> Result<Self> {
        let mut t = Self::new(cfg)?;
        let path = dir.join("progress.json");
        if let Ok(text) = std::fs::read_to_string(&path) {
            let (saved, progress) = read_checkpoint(&path, &text)?;
            let (theirs, ours) = (neutral_config(&saved), neutral_config(&t.cfg));
            if theirs != ours {
                // Going on would overwrite another run's weights and learning curve with a fresh run.
                return Err(PolicyError::Model {
                    path: path.clone(),
                    reason: format!(
                        "this checkpoint holds a run of another configuration (it differs in {}); \
                         pass another checkpoint folder (--ckpt) or model path, or delete this one",
                        vfnav_metrics::differences(&theirs, &ours).join(", ")
                    ),
                });
            }
            // A run continued with the auxiliary task on has no head in its checkpoint yet: the
            // head starts fresh; anything else missing is an error.
            let missing = t.vs.load_partial(dir.join("policy.ot"))?;
            refuse_missing(&missing, &dir.join("policy.ot"))?;
            t.adopt(progress);
        }
        Ok(t)
    }

    /// Starts a run from the checkpoint in `src` of a run with a narrower LSTM (the same
    /// configuration but `policy.hidden`, up to what [`Trainer::resume_or_new`] lets change):
    /// its weights widened to `cfg.policy.hidden` ([`crate::widen`]; the network acts exactly as
    /// before) and its progress carried on, so the learning curve goes on from its step counts.
    /// `src` is only read.
    pub fn widen_from(cfg: TrainConfig, src: &Path) -> Result<Self> {
        let path = src.join("progress.json");
        let text = std::fs::read_to_string(&path)
            .map_err(|source| PolicyError::Io { path: path.clone(), source })?;
        let (saved, mut progress) = read_checkpoint(&path, &text)?;
        let (old_h, new_h) = (saved.policy.hidden, cfg.policy.hidden);
        let as_ours =
            TrainConfig { policy: PolicyConfig { hidden: new_h, ..saved.policy.clone() }, ..saved.clone() };
        let (theirs, ours) = (neutral_config(&as_ours), neutral_config(&cfg));
        if theirs != ours || old_h > new_h {
            let mut diff = vfnav_metrics::differences(&theirs, &ours);
            if old_h > new_h {
                diff.push(format!("policy.hidden ({old_h} > {new_h}: a network can only be widened)"));
            }
            return Err(PolicyError::Model {
                path,
                reason: format!(
                    "cannot widen this run into the one asked for: it differs in {}",
                    diff.join(", ")
                ),
            });
        }
        let mut old_vs = nn::VarStore::new(Device::Cpu);
        let _old_net = PolicyNet::new(&old_vs.root(), &saved.policy);
        let _old_aux =
            cfg.aux.is_on().then(|| AuxHead::new(&(old_vs.root() / AUX_PATH), old_h, cfg.aux.bearings));
        let missing = old_vs.load_partial(src.join("policy.ot"))?;
        refuse_missing(&missing, &src.join("policy.ot"))?;
        let mut t = Self::new(cfg)?;
        // A head the old checkpoint lacked stays fresh in the old store too, then is widened
        // like the rest.
        crate::widen::widen_vars(&old_vs, old_h, &mut t.vs, new_h)?;
        progress.widened.push((progress.ppo_steps, old_h));
        t.adopt(progress);
        Ok(t)
    }

    fn adopt(&mut self, progress: Progress) {
        self.rng = ChaCha8Rng::seed_from_u64(self.cfg.seed ^ progress.episodes.wrapping_mul(0x9e37_79b9));
        self.progress = progress;
    }
}

/// A checkpoint's configuration and progress (`text` is `path`'s content).
fn read_checkpoint(path: &Path, text: &str) -> Result<(TrainConfig, Progress)> {
    let corrupt = |e: serde_json::Error| PolicyError::Model {
        path: path.to_path_buf(),
        reason: format!("corrupt checkpoint: {e}"),
    };
    let doc: serde_json::Value = serde_json::from_str(text).map_err(corrupt)?;
    let saved = serde_json::from_value::<TrainConfig>(doc["config"].clone()).map_err(corrupt)?;
    let progress: Progress = serde_json::from_value(doc["progress"].clone()).map_err(corrupt)?;
    Ok((saved, progress))
}

/// A configuration with what may change for a continuation blanked: the same run is one of
/// equal configuration except for how long each phase lasts; the auxiliary task, the share of
/// door goals, the learning rate and the number of environments per update may also change.
fn neutral_config(c: &TrainConfig) -> TrainConfig {
    TrainConfig {
        bc_steps: 0,
        ppo_steps: 0,
        aux: AuxParams::off(),
        door_goals: 0.0,
        lr_final: None,
        envs: 0,
        ppo: PpoParams { lr: 0.0, ..c.ppo.clone() },
        ..c.clone()
    }
}

/// Only the auxiliary head may be missing from a checkpoint's weights.
fn refuse_missing(missing: &[String], path: &Path) -> Result<()> {
    match missing.iter().find(|n| !n.starts_with(AUX_PATH)) {
        Some(name) => Err(PolicyError::Model {
            path: path.to_path_buf(),
            reason: format!("checkpoint lacks the variable {name}"),
        }),
        None => Ok(()),
    }
}

/// The default checkpoint folder for a model file: `<model>.ckpt/`.
pub fn checkpoint_dir(model: &Path) -> PathBuf {
    let mut s = model.as_os_str().to_owned();
    s.push(".ckpt");
    PathBuf::from(s)
}
