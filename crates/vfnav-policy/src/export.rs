//! TorchScript export of a trained [`PolicyNet`]: one traced `forward(image, goal, prev_action,
//! mask, h, c)` returning one packed tensor (logits, value, LSTM state), with a sidecar JSON.

use std::path::Path;

use tch::{CModule, Device, Kind, Tensor, nn};

use crate::controller::sidecar;
use crate::error::{PolicyError, Result};
use crate::net::{PolicyConfig, PolicyNet};

/// Traces `vs`'s network (a frozen copy) and saves it to `path`, with `path.json` holding the
/// config and `extra` (training figures).
pub fn export_policy(
    vs: &nn::VarStore,
    config: &PolicyConfig,
    path: &Path,
    extra: serde_json::Value,
) -> Result<()> {
    let mut frozen = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&frozen.root(), config);
    frozen.copy(vs)?;
    frozen.freeze();
    let s = config.image_size;
    let hid = config.hidden;
    let inputs = [
        Tensor::rand([1, 3, s, s], (Kind::Float, Device::Cpu)) * 255.0,
        Tensor::from_slice(&[2.0f32, 1.0, 0.0]).view([1, 3]),
        Tensor::from_slice(&[1i64]),
        Tensor::from_slice(&[1.0f32]),
        Tensor::zeros([1, 2 * hid], (Kind::Float, Device::Cpu)),
        Tensor::zeros([1, 2 * hid], (Kind::Float, Device::Cpu)),
    ];
    let mut f = |x: &[Tensor]| vec![net.packed_step(&x[0], &x[1], &x[2], &x[3], &x[4], &x[5])];
    let module = CModule::create_by_tracing("VfnavPolicy", "forward", &inputs, &mut f)?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| PolicyError::Io { path: dir.to_path_buf(), source })?;
    }
    module.save(path)?;
    let side = sidecar(path);
    let doc = serde_json::json!({ "policy": config, "training": extra });
    std::fs::write(&side, serde_json::to_string_pretty(&doc).unwrap_or_default())
        .map_err(|source| PolicyError::Io { path: side, source })?;
    Ok(())
}
