//! The TorchScript-backed control module: [`TorchController`] implements
//! [`vfnav_core::Controller`] with an exported policy.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{CModule, Device, Kind, Tensor};
use vfnav_core::{Action, ControlInput, Controller, Image, ModuleError, PolarGoal};

use crate::error::{PolicyError, Result};
use crate::net::{LSTM_LAYERS, NUM_ACTIONS, PolicyConfig, START_TOKEN};

/// Converts images (RGB u8, all the same size) to a float tensor `[B, 3, H, W]` of 0–255.
pub fn images_to_tensor(images: &[&Image]) -> Result<Tensor> {
    let Some(first) = images.first() else {
        return Err(PolicyError::Input { what: "images", reason: "empty batch".into() });
    };
    let (w, h) = (first.width as i64, first.height as i64);
    let mut data = Vec::with_capacity(images.len() * first.data.len());
    for img in images {
        if img.width != first.width
            || img.height != first.height
            || img.data.len() != img.width * img.height * 3
        {
            return Err(PolicyError::Input {
                what: "images",
                reason: "images of different sizes in one batch".into(),
            });
        }
        data.extend_from_slice(&img.data);
    }
    Ok(Tensor::from_slice(&data)
        .view([images.len() as i64, h, w, 3])
        .permute([0, 3, 1, 2])
        .to_kind(Kind::Float))
}

/// The sidecar file next to a TorchScript policy, holding its [`PolicyConfig`].
pub fn sidecar(model: &Path) -> PathBuf {
    model.with_extension("json")
}

/// A policy exported by [`crate::export::export_policy`], run with `tch::CModule`; greedy
/// (highest-probability action) unless [`TorchController::sample_actions`] is called.
/// The exported network of a [`TorchController`], shared (not reloaded) and usable from any
/// thread: [`SharedPolicy::forward_batch`] runs it on a batch of
/// [`TorchController::step_inputs`] rows.
#[derive(Clone, Debug)]
pub struct SharedPolicy {
    module: Arc<CModule>,
}

impl SharedPolicy {
    /// See [`TorchController::forward_batch`].
    pub fn forward_batch(&self, inputs: &[Tensor]) -> Result<Tensor> {
        Ok(tch::no_grad(|| self.module.forward_ts(inputs))?)
    }
}

#[derive(Debug)]
pub struct TorchController {
    module: Arc<CModule>,
    config: PolicyConfig,
    h: Tensor,
    c: Tensor,
    prev: i64,
    mask: f32,
    /// Draws actions from the policy's distribution (as PPO trains it) instead of taking the most
    /// likely one.
    sampler: Option<ChaCha8Rng>,
    /// The softmax temperature of the drawn actions (1: the policy's own distribution).
    temperature: f32,
}

impl TorchController {
    /// Loads `model` (TorchScript) and its sidecar `.json`; checks that it runs and gives outputs of
    /// the right width. Errors name the file.
    pub fn load(model: &Path) -> Result<Self> {
        if !model.is_file() {
            return Err(PolicyError::Model {
                path: model.to_path_buf(),
                reason: "not found (run `cargo xtask fixtures` to train and export it)".into(),
            });
        }
        let side = sidecar(model);
        let text = std::fs::read_to_string(&side).map_err(|e| PolicyError::Model {
            path: side.clone(),
            reason: format!("cannot read the policy's config: {e}"),
        })?;
        let config: PolicyConfig = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| serde_json::from_value(v.get("policy").cloned().unwrap_or(v)).ok())
            .ok_or_else(|| PolicyError::Model { path: side.clone(), reason: "not a policy config".into() })?;
        let module = CModule::load_on_device(model, Device::Cpu).map_err(|e| PolicyError::Model {
            path: model.to_path_buf(),
            reason: format!("not a TorchScript module: {}", e.to_string().lines().next().unwrap_or_default()),
        })?;
        let mut ctl = Self {
            module: Arc::new(module),
            h: Tensor::zeros([1, LSTM_LAYERS * config.hidden], (Kind::Float, Device::Cpu)),
            c: Tensor::zeros([1, LSTM_LAYERS * config.hidden], (Kind::Float, Device::Cpu)),
            config,
            prev: START_TOKEN,
            mask: 0.0,
            sampler: None,
            temperature: 1.0,
        };
        let probe = Image::new(ctl.config.image_size as usize, ctl.config.image_size as usize);
        let out = ctl.forward(&probe, PolarGoal { rho_m: 1.0, phi_rad: 0.0 }).map_err(|e| {
            PolicyError::Model { path: model.to_path_buf(), reason: format!("does not run: {e}") }
        })?;
        if out.size() != [1, ctl.config.packed_width()] {
            return Err(PolicyError::Model {
                path: model.to_path_buf(),
                reason: format!("output shape {:?}, expected [1, {}]", out.size(), ctl.config.packed_width()),
            });
        }
        ctl.reset();
        Ok(ctl)
    }

    /// From now on draws each action from the policy's softmax with a generator seeded by `seed`
    /// (seed it per episode for results that do not depend on the order episodes run in). A
    /// greedy policy can repeat one action forever, turning in place for instance, where the
    /// distribution it was trained with would break out.
    pub fn sample_actions(&mut self, seed: u64) {
        self.sampler = Some(ChaCha8Rng::seed_from_u64(seed));
        self.temperature = 1.0;
    }

    /// [`TorchController::sample_actions`] from the policy's softmax at `temperature` (the logits
    /// divided by it: below 1 sharper, towards the greedy choice; above 1 flatter). Refuses a
    /// temperature that is not a positive number.
    pub fn sample_actions_at(&mut self, seed: u64, temperature: f32) -> Result<()> {
        let temperature = crate::actions::check_temperature(temperature)?;
        self.sample_actions(seed);
        self.temperature = temperature;
        Ok(())
    }

    /// From now on takes the most likely action (the default).
    pub fn greedy_actions(&mut self) {
        self.sampler = None;
    }

    /// The network's sizes.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    fn forward(&self, image: &Image, goal: PolarGoal) -> Result<Tensor> {
        let inputs = self.step_inputs(&ControlInput { image, goal })?;
        self.forward_batch(&inputs)
    }

    /// A controller of the same network (shared, not reloaded) with its own state, reset and
    /// greedy: one per episode run side by side.
    pub fn fresh(&self) -> Self {
        let mut ctl = Self {
            module: Arc::clone(&self.module),
            config: self.config.clone(),
            h: self.h.zeros_like(),
            c: self.c.zeros_like(),
            prev: START_TOKEN,
            mask: 0.0,
            sampler: None,
            temperature: 1.0,
        };
        ctl.reset();
        ctl
    }

    /// The exported network's inputs for one step from the current state (each with a leading
    /// dimension of 1): image, goal, previous action, mask, h, c. Rows of many controllers
    /// concatenated make a batch for [`TorchController::forward_batch`].
    pub fn step_inputs(&self, input: &ControlInput<'_>) -> Result<Vec<Tensor>> {
        let (image, goal) = (input.image, input.goal);
        let s = self.config.image_size as usize;
        if image.width != s || image.height != s {
            return Err(PolicyError::Input {
                what: "image",
                reason: format!("is {}x{}, the policy takes {s}x{s}", image.width, image.height),
            });
        }
        let img = images_to_tensor(&[image])?;
        let g = Tensor::from_slice(&goal.features()).view([1, 3]);
        let prev = Tensor::from_slice(&[self.prev]);
        let mask = Tensor::from_slice(&[self.mask]);
        Ok(vec![img, g, prev, mask, self.h.shallow_clone(), self.c.shallow_clone()])
    }

    /// The exported network on a batch of inputs → `[B, 4 + 1 + 4·hidden]` (logits, value, new
    /// h, new c). A row's output depends on the batch's size, not on the other rows.
    pub fn forward_batch(&self, inputs: &[Tensor]) -> Result<Tensor> {
        self.shared_network().forward_batch(inputs)
    }

    /// The network alone, to run batches from any thread.
    pub fn shared_network(&self) -> SharedPolicy {
        SharedPolicy { module: Arc::clone(&self.module) }
    }

    /// Logits and value of the next step without advancing the state.
    pub fn peek(&self, input: &ControlInput<'_>) -> Result<([f32; 4], f32)> {
        let out = self.forward(input.image, input.goal)?;
        let v: Vec<f32> = Vec::<f32>::try_from(out.narrow(1, 0, NUM_ACTIONS + 1).flatten(0, -1))?;
        Ok(([v[0], v[1], v[2], v[3]], v[4]))
    }
}

impl Controller for TorchController {
    fn reset(&mut self) {
        self.h = self.h.zeros_like();
        self.c = self.c.zeros_like();
        self.prev = START_TOKEN;
        self.mask = 0.0;
    }

    fn act(&mut self, input: &ControlInput<'_>) -> std::result::Result<Action, ModuleError> {
        Ok(self.act_with(input, true)?)
    }

    /// STOP's probability is taken out and the rest renormalized (greedy: the likeliest moving
    /// action; sampled: drawn among the moving actions).
    fn act_moving(&mut self, input: &ControlInput<'_>) -> std::result::Result<Action, ModuleError> {
        Ok(self.act_with(input, false)?)
    }
}

impl TorchController {
    fn act_with(&mut self, input: &ControlInput<'_>, allow_stop: bool) -> Result<Action> {
        let out = self.forward(input.image, input.goal)?;
        self.act_on_output(&out, allow_stop)
    }

    /// The action from the network's output row for this controller's step (`[1, packed]`, from
    /// [`TorchController::forward_batch`] on its [`TorchController::step_inputs`]), the state
    /// moved on: what [`Controller::act`] (`allow_stop`) or [`Controller::act_moving`] does after
    /// its forward pass.
    pub fn act_on_output(&mut self, out: &Tensor, allow_stop: bool) -> Result<Action> {
        if out.size() != [1, self.config.packed_width()] {
            return Err(PolicyError::Input {
                what: "network output",
                reason: format!("shape {:?}, expected [1, {}]", out.size(), self.config.packed_width()),
            });
        }
        let state = LSTM_LAYERS * self.config.hidden;
        let mut logits: Vec<f32> = Vec::<f32>::try_from(out.narrow(1, 0, NUM_ACTIONS).flatten(0, -1))?;
        if !allow_stop {
            logits[0] = f32::NEG_INFINITY;
        }
        let a = crate::actions::choose_at(&logits, self.sampler.as_mut(), self.temperature).0 as i64;
        self.h = out.narrow(1, NUM_ACTIONS + 1, state);
        self.c = out.narrow(1, NUM_ACTIONS + 1 + state, state);
        self.prev = a;
        self.mask = 1.0;
        Action::from_index(a as usize).ok_or_else(|| PolicyError::Input {
            what: "action",
            reason: format!("policy returned action {a}"),
        })
    }
}
