//! Training: rollouts from the batched simulator, a DAgger warm start from the shortest-path
//! expert, then recurrent PPO (whole sequences with stored LSTM states and episode masks).
//! Checkpoints and resumes.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn};
use vfnav_sim::{
    Action, BatchEnv, DistanceField, Env, EnvConfig, EpisodeParams, HouseParams, TRAIN_SEEDS, World,
    generate_house, sample_episode,
};

use crate::actions::{greedy, sample};
use crate::aux::{AUX_PATH, AuxHead, AuxParams, free_distances};
use crate::controller::images_to_tensor;
use crate::error::{PolicyError, Result};
use crate::expert::expert_action;
use crate::net::{PolicyConfig, PolicyNet, START_TOKEN, State};
use crate::ppo::PpoParams;
use vfnav_core::PolarGoal;
use vfnav_metrics::EpisodeOutcome;

mod checkpoint;
mod eval;
mod run;
mod update;

pub use checkpoint::checkpoint_dir;
pub use eval::*;
pub use update::*;

fn one() -> f64 {
    1.0
}

/// What the trainer does and how long.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Network sizes.
    pub policy: PolicyConfig,
    /// PPO knobs.
    pub ppo: PpoParams,
    /// Parallel environments.
    pub envs: usize,
    /// Steps per rollout.
    pub rollout: usize,
    /// Training houses (seeds from the start of the training range).
    pub houses: usize,
    /// Rollouts of the DART data set collected before DAgger: the expert drives, with a random
    /// action instead in a share `dart_noise` of the steps (0: no DART phase).
    #[serde(default)]
    pub dart_rollouts: usize,
    /// Share of random actions while collecting DART rollouts.
    #[serde(default)]
    pub dart_noise: f64,
    /// Passes of behaviour cloning over the DART data set.
    #[serde(default)]
    pub dart_epochs: usize,
    /// β (share of expert actions) at the start of DAgger, falling linearly to 0 at half of it.
    #[serde(default = "one")]
    pub dagger_beta0: f64,
    /// Environment steps of DAgger warm start (0: pure PPO).
    pub bc_steps: u64,
    /// Learning rate of the warm start.
    pub bc_lr: f64,
    /// Environment steps of PPO.
    pub ppo_steps: u64,
    /// PPO updates at the start that train only the critic.
    pub value_warmup_updates: usize,
    /// Episode length limit in training.
    pub max_episode_steps: usize,
    /// Evaluate every this many updates (0: only at the end).
    pub eval_every: usize,
    /// Evaluation episodes (unseen houses from the evaluation range, ground-truth pose).
    pub eval_episodes: usize,
    /// The auxiliary free-space task (off in runs written before it existed).
    #[serde(default = "AuxParams::off")]
    pub aux: AuxParams,
    /// Share of training episodes whose goal is a door centre (the navigator's short-term goals,
    /// `EpisodeParams::door_goals`); 0 in runs written before it existed. A run may be continued
    /// with another share.
    #[serde(default)]
    pub door_goals: f64,
    /// Learning rate at the last PPO step: from where this is first set (a continuation may set
    /// it) the rate falls linearly from `ppo.lr` to it; none: constant `ppo.lr`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_final: Option<f64>,
    /// Seed of everything.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            policy: PolicyConfig::default(),
            ppo: PpoParams::default(),
            envs: 8,
            rollout: 64,
            houses: 48,
            dart_rollouts: 120,
            dart_noise: 0.25,
            dart_epochs: 6,
            dagger_beta0: 0.0,
            // The committed model's schedule (docs/RESULTS.md): 40 DAgger rollouts, 25,909 PPO
            // updates (the committed run had the auxiliary task on only from 768,000 PPO steps;
            // its learning rate fell linearly to 0 from 10,193,408 steps to 11,729,408, and again
            // from 1.25e-4 at 11,729,408 to 0 at 13,265,408, `--lr-final 0` twice; then from the
            // full 2.5e-4 again to 1e-6 at 14,601,216, `--lr-final 0.000001`, a run first aimed at
            // about 15.27 M steps and shortened at 13,701,120, where the rate stepped from 1.96e-4
            // to 1.69e-4; then from 2.5e-4 to 2e-6 at the last, `--lr-final 0.000002`).
            bc_steps: 20_480,
            bc_lr: 2e-3,
            ppo_steps: 15_941_632,
            value_warmup_updates: 10,
            max_episode_steps: 200,
            eval_every: 150,
            eval_episodes: 64,
            aux: AuxParams::default(),
            door_goals: 0.0,
            lr_final: None,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// A tiny run that proves the code path (CI).
    pub fn smoke() -> Self {
        Self {
            policy: PolicyConfig {
                image_size: 32,
                stem_stride: 1,
                channels: vec![8, 8, 8],
                visual_dim: 32,
                goal_dim: 8,
                action_dim: 8,
                hidden: 32,
                groups: 4,
            },
            envs: 2,
            rollout: 8,
            houses: 2,
            dart_rollouts: 2,
            dart_epochs: 2,
            bc_steps: 32,
            ppo_steps: 32,
            value_warmup_updates: 1,
            max_episode_steps: 30,
            eval_every: 0,
            eval_episodes: 2,
            ..Self::default()
        }
    }
}

/// One point of the learning curve.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LogPoint {
    /// `bc` or `ppo`.
    pub phase: String,
    /// Environment steps so far (both phases).
    pub env_steps: u64,
    /// Success rate of training episodes finished in this update's window.
    pub train_success: f64,
    /// Their SPL.
    pub train_spl: f64,
    /// Mean reward per step.
    pub reward: f64,
    /// The update's figures.
    pub update: UpdateStats,
    /// Evaluation in unseen houses, when run.
    pub eval: Option<EvalResult>,
    /// Seconds spent collecting the rollout and updating.
    pub seconds: [f64; 2],
    /// The PPO update's learning rate (absent in points written before it was recorded and in
    /// the warm start's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr: Option<f64>,
}

/// Where a run is; saved with each checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Whether the DART phase is done.
    #[serde(default)]
    pub dart_done: bool,
    /// DART cloning passes done (checkpointed after each; a resumed run collects its DART data
    /// afresh and goes on with the next pass).
    #[serde(default)]
    pub dart_epochs_done: usize,
    /// DAgger steps done.
    pub bc_steps: u64,
    /// PPO steps done.
    pub ppo_steps: u64,
    /// PPO updates done.
    pub ppo_updates: usize,
    /// Episodes started (their sampling index).
    pub episodes: u64,
    /// The learning curve.
    pub log: Vec<LogPoint>,
    /// Wall-clock seconds spent, summed over resumed runs.
    pub seconds: f64,
    /// Learning-curve step (DAgger + PPO steps) from which the auxiliary task was on (0: from
    /// the start; none: never).
    #[serde(default)]
    pub aux_since: Option<u64>,
    /// The last change of the training goals' door share: from this learning-curve step (DAgger +
    /// PPO steps) on, this share (none: door goals never on).
    #[serde(default)]
    pub door_goals_since: Option<(u64, f64)>,
    /// The last change of the learning-rate decay: from this PPO step on the rate fell linearly
    /// from `ppo.lr` to this final rate at the run's last PPO step (none: constant rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_decay_since: Option<(u64, f64)>,
    /// Each widening of the LSTM ([`Trainer::widen_from`]): the PPO step at which it was done
    /// and the hidden size before.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub widened: Vec<(u64, i64)>,
}

/// The PPO learning rate at `step` of a run of `total` steps: `lr0`, or falling linearly from
/// `lr0` at `decay.0` to `decay.1` at `total`.
pub fn ppo_lr(lr0: f64, decay: Option<(u64, f64)>, step: u64, total: u64) -> f64 {
    match decay {
        Some((from, end)) if total > from => {
            let t = (step.saturating_sub(from) as f64 / (total - from) as f64).min(1.0);
            lr0 + (end - lr0) * t
        }
        Some((_, end)) => end,
        None => lr0,
    }
}

/// Images, goals, previous actions, masks.
type Observed = (Tensor, Vec<f32>, Vec<i64>, Vec<f32>);

struct Slot {
    field: Arc<DistanceField>,
    prev: i64,
    mask: f32,
}

/// The trainer: a network, an optimizer, training worlds and a batch of environments.
pub struct Trainer {
    cfg: TrainConfig,
    device: Device,
    vs: nn::VarStore,
    net: PolicyNet,
    aux_head: Option<AuxHead>,
    worlds: Vec<Arc<World>>,
    batch: BatchEnv,
    slots: Vec<Slot>,
    state: State,
    rng: ChaCha8Rng,
    /// Progress (restored on resume).
    pub progress: Progress,
    window: Vec<(bool, f64)>,
    timing: [f64; 2],
    lr: Option<f64>,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer").field("cfg", &self.cfg).field("progress", &self.progress).finish()
    }
}

fn env_config(cfg: &TrainConfig) -> EnvConfig {
    let s = cfg.policy.image_size as usize;
    EnvConfig {
        panorama: None,
        forward: Some((s, s)),
        max_steps: cfg.max_episode_steps,
        jitter: true,
        ..EnvConfig::default()
    }
}

/// Furnished worlds of houses with seeds `first..first + count`.
pub fn make_worlds(first: u64, count: usize) -> Result<Vec<Arc<World>>> {
    (first..first + count as u64)
        .map(|s| {
            let plan = generate_house(&HouseParams::default(), s)?;
            Ok(Arc::new(World::furnished(&plan, s)?))
        })
        .collect()
}

impl Trainer {
    /// A fresh trainer (device: CUDA if available).
    pub fn new(cfg: TrainConfig) -> Result<Self> {
        if cfg.envs == 0 || cfg.rollout == 0 || cfg.houses == 0 {
            return Err(PolicyError::Input {
                what: "train config",
                reason: "envs, rollout and houses must be > 0".into(),
            });
        }
        tch::manual_seed(cfg.seed as i64);
        let device = Device::cuda_if_available();
        let vs = nn::VarStore::new(device);
        let net = PolicyNet::new(&vs.root(), &cfg.policy);
        let aux_head = cfg
            .aux
            .is_on()
            .then(|| AuxHead::new(&(vs.root() / AUX_PATH), cfg.policy.hidden, cfg.aux.bearings));
        let worlds = make_worlds(TRAIN_SEEDS.start + cfg.seed * 10_000, cfg.houses)?;
        let ecfg = env_config(&cfg);
        let envs = (0..cfg.envs)
            .map(|k| Env::new(worlds[k % worlds.len()].clone(), ecfg, cfg.seed * 1000 + k as u64))
            .collect();
        let state = net.zero_state(cfg.envs as i64);
        let mut t = Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            device,
            vs,
            net,
            aux_head,
            worlds,
            batch: BatchEnv { envs },
            slots: Vec::new(),
            state,
            progress: Progress::default(),
            window: Vec::new(),
            timing: [0.0; 2],
            lr: None,
            cfg,
        };
        for e in 0..t.cfg.envs {
            let slot = t.new_episode(e)?;
            t.slots.push(slot);
        }
        Ok(t)
    }

    /// The network.
    pub fn net(&self) -> &PolicyNet {
        &self.net
    }

    /// The variables.
    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// The auxiliary head and its weight, when the task is on.
    pub fn aux(&self) -> Aux<'_> {
        aux_of(&self.aux_head, &self.cfg.aux)
    }

    fn new_episode(&mut self, e: usize) -> Result<Slot> {
        let w = self.worlds[self.rng.random_range(0..self.worlds.len())].clone();
        let idx = self.progress.episodes;
        self.progress.episodes += 1;
        let params = EpisodeParams::short_goals().with_door_goals(self.cfg.door_goals);
        let ep = sample_episode(&w, self.cfg.seed, idx, &params)?;
        let field = Arc::new(crate::expert::expert_field(w.nav(), ep.goal)?);
        let env = &mut self.batch.envs[e];
        env.set_world(w);
        env.reset(ep)?;
        Ok(Slot { field, prev: START_TOKEN, mask: 0.0 })
    }

    /// Images, goals, previous actions and masks of the current observations.
    fn observe(&self) -> Result<Observed> {
        let imgs: Vec<&vfnav_sim::Image> = self
            .batch
            .envs
            .iter()
            .map(|e| e.observation().forward.as_ref())
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| PolicyError::Input { what: "observation", reason: "no forward image".into() })?;
        let images = images_to_tensor(&imgs)?;
        let mut goals = Vec::with_capacity(3 * imgs.len());
        for e in &self.batch.envs {
            let o = e.observation();
            goals.extend_from_slice(&PolarGoal::from_pose(o.pose, o.goal).features());
        }
        let prev = self.slots.iter().map(|s| s.prev).collect();
        let masks = self.slots.iter().map(|s| s.mask).collect();
        Ok((images, goals, prev, masks))
    }

    /// One step of the network on the current observations, without gradients.
    fn forward(
        &self,
        images: &Tensor,
        goals: &[f32],
        prev: &[i64],
        masks: &[f32],
    ) -> (Tensor, Tensor, State) {
        let dev = self.device;
        tch::no_grad(|| {
            self.net.step(
                &images.to_device(dev),
                &Tensor::from_slice(goals).view([prev.len() as i64, 3]).to_device(dev),
                &Tensor::from_slice(prev).to_device(dev),
                &Tensor::from_slice(masks).to_device(dev),
                &self.state,
            )
        })
    }

    /// Collects one rollout. `beta`: probability of executing the expert's action (DAgger);
    /// `None` for PPO (the policy's own samples).
    pub fn collect(&mut self, beta: Option<f64>) -> Result<Rollout> {
        self.collect_with(beta, 0.0)
    }

    /// As [`Trainer::collect`]; with `noise` > 0 (and β = 1) a random moving action replaces
    /// the expert's in that share of the steps (DART), the label staying the expert's.
    pub fn collect_with(&mut self, beta: Option<f64>, noise: f64) -> Result<Rollout> {
        let (t_len, n) = (self.cfg.rollout, self.cfg.envs);
        let init_state = (self.state.0.shallow_clone(), self.state.1.shallow_clone());
        let mut ro_images = Vec::with_capacity(t_len);
        let mut ro = Rollout {
            t: t_len,
            n,
            images: Tensor::zeros([1], (Kind::Float, Device::Cpu)),
            goals: Vec::new(),
            prev_actions: Vec::new(),
            masks: Vec::new(),
            actions: Vec::new(),
            log_probs: Vec::new(),
            values: Vec::new(),
            rewards: Vec::new(),
            not_done: Vec::new(),
            last_values: Vec::new(),
            labels: Vec::new(),
            aux: Vec::new(),
            init_state,
        };
        for _ in 0..t_len {
            let (images, goals, prev, masks) = self.observe()?;
            let (logits, values, new_state) = self.forward(&images, &goals, &prev, &masks);
            let logits: Vec<f32> = Vec::<f32>::try_from(logits.to_device(Device::Cpu).flatten(0, -1))?;
            let values: Vec<f32> = Vec::<f32>::try_from(values.to_device(Device::Cpu))?;
            let mut actions = Vec::with_capacity(n);
            for e in 0..n {
                let row = &logits[e * 4..e * 4 + 4];
                // PPO samples; DAgger executes the policy's greedy choice (sampling a
                // high-entropy early policy would end episodes by random STOPs and visit states
                // the final greedy policy never sees).
                let (mut a, mut lp) = if beta.is_some() { greedy(row) } else { sample(row, &mut self.rng) };
                let env = &self.batch.envs[e];
                let label =
                    expert_action(&self.slots[e].field, env.world().nav(), env.observation().pose, 0.2)
                        as usize;
                if let Some(b) = beta
                    && self.rng.random::<f64>() < b
                {
                    a = label;
                    if noise > 0.0 && self.rng.random::<f64>() < noise {
                        a = self.rng.random_range(1..4);
                    }
                    let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    let z: f32 = row.iter().map(|l| (l - m).exp()).sum();
                    lp = row[a] - m - z.ln();
                }
                if self.aux_head.is_some() {
                    let (b, r) = (self.cfg.aux.bearings, self.cfg.aux.range_m);
                    ro.aux.extend(free_distances(env.world().nav(), env.observation().pose, b, r));
                }
                actions.push(Action::ALL[a]);
                ro.actions.push(a as i64);
                ro.log_probs.push(lp);
                ro.labels.push(label as i64);
            }
            ro_images.push(images);
            ro.goals.extend_from_slice(&goals);
            ro.prev_actions.extend_from_slice(&prev);
            ro.masks.extend_from_slice(&masks);
            ro.values.extend_from_slice(&values);
            let results = self.batch.step(&actions)?;
            self.state = new_state;
            for (e, r) in results.iter().enumerate() {
                ro.rewards.push(r.reward as f32);
                ro.not_done.push(if r.done { 0.0 } else { 1.0 });
                if r.done {
                    let env = &self.batch.envs[e];
                    let geo = env.episode().map_or(0.0, |ep| ep.geodesic_m);
                    let outcome = EpisodeOutcome {
                        success: r.success,
                        geodesic_m: geo,
                        path_m: env.path_m(),
                        d_start_m: geo,
                        d_end_m: r.distance_m,
                    };
                    self.window.push((r.success, outcome.spl()));
                    self.slots[e] = self.new_episode(e)?;
                } else {
                    self.slots[e].prev = ro.actions[ro.actions.len() - n + e];
                    self.slots[e].mask = 1.0;
                }
            }
        }
        let (images, goals, prev, masks) = self.observe()?;
        let (_, last, _) = self.forward(&images, &goals, &prev, &masks);
        ro.last_values = Vec::<f32>::try_from(last.to_device(Device::Cpu))?;
        ro.images = Tensor::stack(&ro_images, 0);
        Ok(ro)
    }
}
