//! libtorch's set-up: threads, the device, and a check that TorchScript works here.

use std::path::Path;

use tch::{CModule, Device, Kind, Tensor, nn, nn::Module};

use crate::error::{ModelsError, Result};

/// Sets the threads libtorch uses inside one operation (the evaluation runs one episode per
/// core with one thread each).
pub fn set_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}

/// libtorch's threads and devices, for a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TorchInfo {
    /// Threads inside one operation.
    pub threads: i32,
    /// Whether a CUDA device is available.
    pub cuda: bool,
}

/// What libtorch has here.
pub fn torch_info() -> TorchInfo {
    TorchInfo { threads: tch::get_num_threads(), cuda: tch::Cuda::is_available() }
}

/// Traces a tiny network, saves it as TorchScript in `dir`, loads it back with `CModule` and
/// returns the largest absolute difference between the two outputs.
pub fn torchscript_round_trip(dir: &Path) -> Result<f64> {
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
    traced.save(&path)?;
    let loaded = CModule::load(&path)?;
    let got = loaded.forward_ts(&[&x])?;
    if got.size() != want.size() {
        return Err(ModelsError::Batch(format!(
            "TorchScript output has shape {:?}, expected {:?}",
            got.size(),
            want.size()
        )));
    }
    Ok((got - want).abs().max().double_value(&[]))
}
