//! Training: rollouts from the batched simulator, a DAgger warm start from the shortest-path
//! expert, then recurrent PPO (whole sequences with stored LSTM states and episode masks).
//! Checkpoints and resumes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn, nn::OptimizerConfig};
use vfnav_sim::{
    Action, BatchEnv, DistanceField, EVAL_SEEDS, Env, EnvConfig, EpisodeParams, HouseParams, TRAIN_SEEDS,
    World, generate_house, sample_episode,
};

use crate::actions::{check_temperature, choose_at, greedy, sample};
use crate::aux::{AUX_PATH, AuxHead, AuxParams, free_distances};
use crate::controller::images_to_tensor;
use crate::error::{PolicyError, Result};
use crate::expert::expert_action;
use crate::net::{NUM_ACTIONS, PolicyConfig, PolicyNet, START_TOKEN, State, entropy, log_prob};
use crate::ppo::{PpoParams, gae, ppo_loss};
use vfnav_core::PolarGoal;

/// A rollout of `t` steps in `n` environments, row-major `[step][env]`.
#[derive(Debug)]
pub struct Rollout {
    /// Steps.
    pub t: usize,
    /// Environments.
    pub n: usize,
    /// Images `[t, n, 3, s, s]`, floats 0–255.
    pub images: Tensor,
    /// Goals `[t, n, 3]`.
    pub goals: Vec<f32>,
    /// Previous actions (START_TOKEN after a reset).
    pub prev_actions: Vec<i64>,
    /// 0 where a new episode starts at this step (the state is reset), else 1.
    pub masks: Vec<f32>,
    /// Actions taken.
    pub actions: Vec<i64>,
    /// Their log-probabilities when taken.
    pub log_probs: Vec<f32>,
    /// Value estimates.
    pub values: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// 0 where the step ended the episode.
    pub not_done: Vec<f32>,
    /// Values after the last step, per environment.
    pub last_values: Vec<f32>,
    /// Expert actions (DAgger labels).
    pub labels: Vec<i64>,
    /// Targets of the auxiliary task `[t, n, bearings]` (empty when it is off).
    pub aux: Vec<f32>,
    /// LSTM state before the first step.
    pub init_state: State,
}

/// Rollouts kept for DAgger's aggregated data set.
const BC_BUFFER: usize = 8;
/// Older rollouts trained on per new one.
const BC_REPLAYS: usize = 3;
/// Minibatches per rollout pass in behaviour cloning.
const BC_MINIBATCHES: usize = 4;
/// Share of steps whose previous action is hidden (replaced by the start token) in behaviour
/// cloning.
const BC_PREV_DROPOUT: f64 = 0.5;
/// Greedy evaluation every this many DAgger updates (when evaluation is on).
const BC_EVAL_EVERY: u64 = 40;
/// Episodes of those evaluations.
const BC_EVAL_EPISODES: usize = 32;

impl Rollout {
    /// A copy sharing the image tensor.
    fn shallow(&self) -> Self {
        Self {
            t: self.t,
            n: self.n,
            images: self.images.shallow_clone(),
            goals: self.goals.clone(),
            prev_actions: self.prev_actions.clone(),
            masks: self.masks.clone(),
            actions: self.actions.clone(),
            log_probs: self.log_probs.clone(),
            values: self.values.clone(),
            rewards: self.rewards.clone(),
            not_done: self.not_done.clone(),
            last_values: self.last_values.clone(),
            labels: self.labels.clone(),
            aux: self.aux.clone(),
            init_state: (self.init_state.0.shallow_clone(), self.init_state.1.shallow_clone()),
        }
    }

    fn select(&self, envs: &[i64], device: Device) -> Batch {
        let (t, n) = (self.t as i64, self.n as i64);
        let idx = Tensor::from_slice(envs);
        let pick_f =
            |v: &[f32], w: i64| Tensor::from_slice(v).view([t, n, w]).index_select(1, &idx).to_device(device);
        let pick_i = |v: &[i64]| Tensor::from_slice(v).view([t, n]).index_select(1, &idx).to_device(device);
        let images = self.images.index_select(1, &idx).to_device(device);
        let k = self.aux.len() as i64 / (t * n).max(1);
        Batch {
            aux: (k > 0).then(|| pick_f(&self.aux, k)),
            images,
            goals: pick_f(&self.goals, 3),
            prev: pick_i(&self.prev_actions),
            masks: pick_f(&self.masks, 1).squeeze_dim(2),
            actions: pick_i(&self.actions),
            labels: pick_i(&self.labels),
            log_probs: pick_f(&self.log_probs, 1).squeeze_dim(2),
            values: pick_f(&self.values, 1).squeeze_dim(2),
            state: (
                self.init_state
                    .0
                    .index_select(1, &idx.to_device(self.init_state.0.device()))
                    .to_device(device),
                self.init_state
                    .1
                    .index_select(1, &idx.to_device(self.init_state.1.device()))
                    .to_device(device),
            ),
        }
    }
}

struct Batch {
    images: Tensor,
    goals: Tensor,
    prev: Tensor,
    masks: Tensor,
    actions: Tensor,
    labels: Tensor,
    log_probs: Tensor,
    values: Tensor,
    aux: Option<Tensor>,
    state: State,
}

/// Figures of one update.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// Mean total loss.
    pub loss: f64,
    /// Mean policy loss (PPO) or cross-entropy (BC).
    pub policy: f64,
    /// Mean value loss.
    pub value: f64,
    /// Mean entropy.
    pub entropy: f64,
    /// Mean auxiliary loss (0 when the task is off).
    #[serde(default)]
    pub aux: f64,
}

fn env_groups(n: usize, minibatches: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<i64>> {
    let mut order: Vec<i64> = (0..n as i64).collect();
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    let m = minibatches.clamp(1, n.max(1));
    (0..m).map(|k| order.iter().skip(k).step_by(m).copied().collect()).collect()
}

/// An auxiliary head and the weight of its loss.
pub type Aux<'a> = Option<(&'a AuxHead, f64)>;

/// The head and its weight, when there is a head.
fn aux_of<'a>(head: &'a Option<AuxHead>, params: &AuxParams) -> Aux<'a> {
    head.as_ref().map(|h| (h, params.weight))
}

/// `base` plus the weighted auxiliary loss of a batch (counted in `stats`), when there is a head
/// and the batch has targets.
fn with_aux(base: Tensor, aux: Aux<'_>, core: &Tensor, b: &Batch, stats: &mut UpdateStats) -> Tensor {
    let (Some((head, w)), Some(target)) = (aux, b.aux.as_ref()) else {
        return base;
    };
    let a = w * head.loss(core, target);
    stats.aux += a.double_value(&[]);
    base + a
}

/// PPO epochs over a rollout: GAE, normalized advantages, clipped surrogate and value loss,
/// entropy bonus, gradient-norm clipping; plus the auxiliary loss when `aux` is given. With
/// `value_only` the policy term is left out (critic warm-up after behaviour cloning).
#[allow(clippy::too_many_arguments)]
pub fn ppo_update(
    net: &PolicyNet,
    opt: &mut nn::Optimizer,
    ro: &Rollout,
    p: &PpoParams,
    value_only: bool,
    aux: Aux<'_>,
    rng: &mut ChaCha8Rng,
    device: Device,
) -> UpdateStats {
    let (adv, ret) = gae(&ro.rewards, &ro.values, &ro.not_done, &ro.last_values, ro.n, p.gamma, p.lambda);
    let mean = adv.iter().map(|&a| a as f64).sum::<f64>() / adv.len().max(1) as f64;
    let var = adv.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / adv.len().max(1) as f64;
    let std = var.sqrt().max(1e-8);
    let adv: Vec<f32> = adv.iter().map(|&a| ((a as f64 - mean) / std) as f32).collect();
    let (t, n) = (ro.t as i64, ro.n as i64);
    let adv_t = Tensor::from_slice(&adv).view([t, n]);
    let ret_t = Tensor::from_slice(&ret).view([t, n]);
    let mut stats = UpdateStats::default();
    let mut count = 0.0;
    for _ in 0..p.epochs {
        for envs in env_groups(ro.n, p.minibatches, rng) {
            let b = ro.select(&envs, device);
            let idx = Tensor::from_slice(&envs);
            let a = adv_t.index_select(1, &idx).to_device(device);
            let r = ret_t.index_select(1, &idx).to_device(device);
            let (logits, values, core) =
                net.sequence_with_core(&b.images, &b.goals, &b.prev, &b.masks, &b.state);
            let lp = log_prob(&logits, &b.actions);
            let ent = entropy(&logits);
            let loss = ppo_loss(
                &lp.flatten(0, -1),
                &b.log_probs.flatten(0, -1),
                &a.flatten(0, -1),
                &values.flatten(0, -1),
                &b.values.flatten(0, -1),
                &r.flatten(0, -1),
                &ent.flatten(0, -1),
                p,
            );
            let base = if value_only { p.value_coef * &loss.value } else { loss.total.shallow_clone() };
            let objective = with_aux(base, aux, &core, &b, &mut stats);
            opt.zero_grad();
            objective.backward();
            opt.clip_grad_norm(p.max_grad_norm);
            opt.step();
            stats.loss += objective.double_value(&[]);
            stats.policy += loss.policy.double_value(&[]);
            stats.value += loss.value.double_value(&[]);
            stats.entropy += loss.entropy.double_value(&[]);
            count += 1.0;
        }
    }
    stats.loss /= count;
    stats.policy /= count;
    stats.value /= count;
    stats.entropy /= count;
    stats.aux /= count;
    stats
}

/// Behaviour cloning on a rollout's expert labels (cross-entropy over whole sequences), plus the
/// auxiliary loss when `aux` is given.
#[allow(clippy::too_many_arguments)]
pub fn bc_update(
    net: &PolicyNet,
    opt: &mut nn::Optimizer,
    ro: &Rollout,
    epochs: usize,
    minibatches: usize,
    aux: Aux<'_>,
    rng: &mut ChaCha8Rng,
    device: Device,
) -> UpdateStats {
    let mut stats = UpdateStats::default();
    let mut count = 0.0;
    for _ in 0..epochs {
        for envs in env_groups(ro.n, minibatches, rng) {
            let b = ro.select(&envs, device);
            // Previous-action dropout: the expert's labels repeat the previous action most of the
            // time, and a network that copies it ("causal confusion") spins in place once it
            // drives itself. Hiding the previous action in half the steps makes the goal and the
            // image carry the decision.
            let n = b.prev.numel();
            let keep: Vec<bool> = (0..n).map(|_| rng.random::<f64>() >= BC_PREV_DROPOUT).collect();
            let keep = Tensor::from_slice(&keep).view(b.prev.size().as_slice()).to_device(device);
            let prev = b.prev.where_self(&keep, &Tensor::from(START_TOKEN).to_device(device));
            let (logits, _, core) = net.sequence_with_core(&b.images, &b.goals, &prev, &b.masks, &b.state);
            let ce = logits.view([-1, NUM_ACTIONS]).cross_entropy_for_logits(&b.labels.view([-1]));
            stats.policy += ce.double_value(&[]);
            let loss = with_aux(ce, aux, &core, &b, &mut stats);
            opt.zero_grad();
            loss.backward();
            opt.clip_grad_norm(1.0);
            opt.step();
            stats.entropy += entropy(&logits).mean(Kind::Float).double_value(&[]);
            count += 1.0;
        }
    }
    stats.policy /= count;
    stats.loss = stats.policy;
    stats.entropy /= count;
    stats.aux /= count;
    stats
}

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

/// Evaluation figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// Episodes.
    pub episodes: usize,
    /// Success rate.
    pub success: f64,
    /// SPL.
    pub spl: f64,
    /// Each episode's outcome, in the order they ended (not saved in the progress).
    #[serde(skip)]
    pub outcomes: Vec<EpisodeOutcome>,
}

/// How one evaluation episode ended.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeOutcome {
    /// Index of the episode (its draw from the evaluation houses).
    pub index: usize,
    /// STOP within the success radius.
    pub success: bool,
    /// Whether the policy chose STOP (else the step limit ended it).
    pub stopped: bool,
    /// Shortest-path length from start to goal, metres.
    pub geodesic_m: f64,
    /// Length driven, metres.
    pub path_m: f64,
    /// Actions taken, STOP included.
    pub steps: usize,
    /// Blocked moves.
    pub collisions: usize,
    /// Geodesic distance to the goal at the end, metres.
    pub final_distance_m: f64,
    /// Whether start and goal are in different rooms (the goal is through a door).
    pub cross_room: bool,
    /// Length driven until the robot first came within [`NEAR_GOAL_M`] (geodesic) of the goal,
    /// metres; `None` when it never did. What it drove after that is the end game.
    pub path_near_m: Option<f64>,
}

/// The geodesic distance to the goal at which [`EpisodeOutcome::path_near_m`] is taken, metres.
pub const NEAR_GOAL_M: f64 = 1.0;

impl EpisodeOutcome {
    /// The episode's SPL term: `geodesic / max(path, geodesic)` on success, else 0.
    pub fn spl(&self) -> f64 {
        if self.success { self.geodesic_m / self.path_m.max(self.geodesic_m).max(1e-9) } else { 0.0 }
    }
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
                    let spl = if r.success { geo / env.path_m().max(geo).max(1e-9) } else { 0.0 };
                    self.window.push((r.success, spl));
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

    fn log(&mut self, phase: &str, ro: &Rollout, update: UpdateStats, eval: Option<EvalResult>) -> LogPoint {
        let k = self.window.len().max(1) as f64;
        let point = LogPoint {
            phase: phase.into(),
            env_steps: self.progress.bc_steps + self.progress.ppo_steps,
            train_success: self.window.iter().filter(|w| w.0).count() as f64 / k,
            train_spl: self.window.iter().map(|w| w.1).sum::<f64>() / k,
            reward: ro.rewards.iter().map(|&r| r as f64).sum::<f64>() / ro.rewards.len().max(1) as f64,
            update,
            // The figures only: the progress file does not keep the episodes, so neither does
            // the progress in memory (a resumed run's equals the one that saved it).
            eval: eval.map(|e| EvalResult { outcomes: Vec::new(), ..e }),
            seconds: self.timing,
            lr: if phase == "ppo" { self.lr } else { None },
        };
        self.window.clear();
        self.progress.log.push(point.clone());
        point
    }

    /// Runs (or resumes) training to the configured step counts, checkpointing into `ckpt` every
    /// `ckpt_every` updates; `on_point` sees every learning-curve point.
    pub fn run(
        &mut self,
        ckpt: &Path,
        ckpt_every: usize,
        on_point: &mut dyn FnMut(&LogPoint, &Progress),
    ) -> Result<()> {
        let per = (self.cfg.rollout * self.cfg.envs) as u64;
        let start = std::time::Instant::now();
        let base_seconds = self.progress.seconds;
        let mut since = 0;
        if self.cfg.aux.is_on() && self.progress.aux_since.is_none() {
            self.progress.aux_since = Some(self.progress.bc_steps + self.progress.ppo_steps);
        }
        let at = self.progress.bc_steps + self.progress.ppo_steps;
        // Runs without the field trained on free-point goals only.
        let share = self.progress.door_goals_since.map_or(0.0, |d| d.1);
        if share != self.cfg.door_goals {
            self.progress.door_goals_since = Some((at, self.cfg.door_goals));
        }
        match self.cfg.lr_final {
            Some(end) if self.progress.lr_decay_since.map(|d| d.1) != Some(end) => {
                self.progress.lr_decay_since = Some((self.progress.ppo_steps, end));
            }
            // Continued at the constant rate: the record goes (the curve keeps each update's rate).
            None if self.progress.ppo_steps < self.cfg.ppo_steps => self.progress.lr_decay_since = None,
            _ => {}
        }
        if self.cfg.dart_rollouts > 0 && !self.progress.dart_done {
            self.dart(
                ckpt,
                &mut |t: &mut Self| t.progress.seconds = base_seconds + start.elapsed().as_secs_f64(),
                on_point,
            )?;
            self.save_checkpoint(ckpt)?;
        }
        if self.progress.bc_steps < self.cfg.bc_steps {
            let mut opt = nn::Adam::default().build(&self.vs, self.cfg.bc_lr)?;
            let mut buffer: Vec<Rollout> = Vec::new();
            while self.progress.bc_steps < self.cfg.bc_steps {
                let frac = self.progress.bc_steps as f64 / self.cfg.bc_steps.max(1) as f64;
                // Expert only at first, then less and less: the last half is the policy's own.
                let beta = (self.cfg.dagger_beta0 * (1.0 - 2.0 * frac)).max(0.0);
                let t0 = std::time::Instant::now();
                let ro = self.collect(Some(beta))?;
                let t1 = std::time::Instant::now();
                // DAgger aggregates: train on the new rollout and on older ones from a buffer.
                let mut stats = bc_update(
                    &self.net,
                    &mut opt,
                    &ro,
                    1,
                    BC_MINIBATCHES,
                    aux_of(&self.aux_head, &self.cfg.aux),
                    &mut self.rng,
                    self.device,
                );
                for _ in 0..BC_REPLAYS.min(buffer.len()) {
                    let old = &buffer[self.rng.random_range(0..buffer.len())];
                    let s = bc_update(
                        &self.net,
                        &mut opt,
                        old,
                        1,
                        BC_MINIBATCHES,
                        aux_of(&self.aux_head, &self.cfg.aux),
                        &mut self.rng,
                        self.device,
                    );
                    stats.policy = 0.5 * (stats.policy + s.policy);
                }
                stats.loss = stats.policy;
                let ro_log = ro.shallow();
                if buffer.len() >= BC_BUFFER {
                    buffer.remove(0);
                }
                buffer.push(ro);
                let ro = ro_log;
                self.timing = [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()];
                self.progress.bc_steps += per;
                let updates = self.progress.bc_steps / per;
                let eval = if self.cfg.eval_every > 0 && updates.is_multiple_of(BC_EVAL_EVERY) {
                    Some(self.evaluate(BC_EVAL_EPISODES.min(self.cfg.eval_episodes))?)
                } else {
                    None
                };
                self.progress.seconds = base_seconds + start.elapsed().as_secs_f64();
                let p = self.log("bc", &ro, stats, eval);
                on_point(&p, &self.progress);
                since += 1;
                if since >= ckpt_every {
                    self.save_checkpoint(ckpt)?;
                    since = 0;
                }
            }
            self.save_checkpoint(ckpt)?;
        }
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.ppo.lr)?;
        while self.progress.ppo_steps < self.cfg.ppo_steps {
            let lr = ppo_lr(
                self.cfg.ppo.lr,
                self.progress.lr_decay_since,
                self.progress.ppo_steps,
                self.cfg.ppo_steps,
            );
            opt.set_lr(lr);
            self.lr = Some(lr);
            let t0 = std::time::Instant::now();
            let ro = self.collect(None)?;
            let t1 = std::time::Instant::now();
            let warm = self.progress.ppo_updates < self.cfg.value_warmup_updates && self.cfg.bc_steps > 0;
            let ppo = self.cfg.ppo.clone();
            let aux = aux_of(&self.aux_head, &self.cfg.aux);
            let stats = ppo_update(&self.net, &mut opt, &ro, &ppo, warm, aux, &mut self.rng, self.device);
            self.timing = [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()];
            self.progress.ppo_steps += per;
            self.progress.ppo_updates += 1;
            let eval =
                if self.cfg.eval_every > 0 && self.progress.ppo_updates.is_multiple_of(self.cfg.eval_every) {
                    Some(self.evaluate(self.cfg.eval_episodes)?)
                } else {
                    None
                };
            self.progress.seconds = base_seconds + start.elapsed().as_secs_f64();
            let p = self.log("ppo", &ro, stats, eval);
            on_point(&p, &self.progress);
            since += 1;
            if since >= ckpt_every {
                self.save_checkpoint(ckpt)?;
                since = 0;
            }
        }
        self.save_checkpoint(ckpt)
    }

    /// DART warm start: collect `dart_rollouts` rollouts with the noisy expert driving, then
    /// `dart_epochs` passes of behaviour cloning over all of them, checkpointing after each.
    fn dart(
        &mut self,
        ckpt: &Path,
        clock: &mut dyn FnMut(&mut Self),
        on_point: &mut dyn FnMut(&LogPoint, &Progress),
    ) -> Result<()> {
        let per = (self.cfg.rollout * self.cfg.envs) as u64;
        let mut data = Vec::with_capacity(self.cfg.dart_rollouts);
        let t0 = std::time::Instant::now();
        for _ in 0..self.cfg.dart_rollouts {
            data.push(self.collect_with(Some(1.0), self.cfg.dart_noise)?);
        }
        let collect_s = t0.elapsed().as_secs_f64();
        self.window.clear();
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.bc_lr)?;
        for epoch in self.progress.dart_epochs_done..self.cfg.dart_epochs {
            let t1 = std::time::Instant::now();
            let mut order: Vec<usize> = (0..data.len()).collect();
            for i in (1..order.len()).rev() {
                let j = self.rng.random_range(0..=i);
                order.swap(i, j);
            }
            let mut stats = UpdateStats::default();
            for &k in &order {
                let s = bc_update(
                    &self.net,
                    &mut opt,
                    &data[k],
                    1,
                    BC_MINIBATCHES,
                    aux_of(&self.aux_head, &self.cfg.aux),
                    &mut self.rng,
                    self.device,
                );
                stats.policy += s.policy / order.len() as f64;
                stats.entropy += s.entropy / order.len() as f64;
            }
            stats.loss = stats.policy;
            self.timing = [collect_s, t1.elapsed().as_secs_f64()];
            let eval = if self.cfg.eval_every > 0 {
                Some(self.evaluate(BC_EVAL_EPISODES.min(self.cfg.eval_episodes))?)
            } else {
                None
            };
            // On the curve, pass k of n sits at k/n of the DART data.
            let p = LogPoint {
                phase: format!("dart-epoch-{epoch}"),
                env_steps: per * data.len() as u64 * (epoch as u64 + 1) / self.cfg.dart_epochs.max(1) as u64,
                update: stats,
                eval,
                seconds: self.timing,
                ..LogPoint::default()
            };
            self.progress.log.push(p.clone());
            self.progress.dart_epochs_done = epoch + 1;
            clock(self);
            on_point(&p, &self.progress);
            self.save_checkpoint(ckpt)?;
        }
        self.progress.dart_done = true;
        Ok(())
    }

    /// Greedy evaluation with the ground-truth pose on short goals in unseen houses (evaluation
    /// seeds), `episodes` episodes over 8 houses.
    pub fn evaluate(&self, episodes: usize) -> Result<EvalResult> {
        evaluate_net(&self.net, &self.cfg, episodes, None, self.device)
    }

    /// The same episodes with actions drawn from the policy's distribution (generator seeded by
    /// `seed`), as the navigator runs it by default.
    pub fn evaluate_sampled(&self, episodes: usize, seed: u64) -> Result<EvalResult> {
        evaluate_net(&self.net, &self.cfg, episodes, Some(seed), self.device)
    }

    /// Sampled evaluation (generator seeded by `seed`) on door-centre goals only: the
    /// navigator's short-term goals.
    pub fn evaluate_door_goals(&self, episodes: usize, seed: u64) -> Result<EvalResult> {
        let params = EpisodeParams::short_goals().with_door_goals(1.0);
        evaluate_net_on(&self.net, &self.cfg, &params, episodes, Some(seed), self.device)
    }

    /// An evaluation as `spec` says (other houses, a sampling temperature, more episodes).
    pub fn evaluate_spec(&self, spec: &EvalSpec) -> Result<EvalResult> {
        evaluate_net_spec(&self.net, &self.cfg, spec, self.device)
    }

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
                        config_differences(&theirs, &ours).join(", ")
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
            let mut diff = config_differences(&theirs, &ours);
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

/// Ground-truth-pose evaluation of `net` on short goals in 8 unseen houses: greedy, or with
/// actions sampled from a generator seeded by `sample_seed`.
pub fn evaluate_net(
    net: &PolicyNet,
    cfg: &TrainConfig,
    episodes: usize,
    sample_seed: Option<u64>,
    device: Device,
) -> Result<EvalResult> {
    evaluate_net_on(net, cfg, &EpisodeParams::short_goals(), episodes, sample_seed, device)
}

/// [`evaluate_net`] on episodes drawn with `params` (e.g. door goals only).
pub fn evaluate_net_on(
    net: &PolicyNet,
    cfg: &TrainConfig,
    params: &EpisodeParams,
    episodes: usize,
    sample_seed: Option<u64>,
    device: Device,
) -> Result<EvalResult> {
    let spec = EvalSpec { params: *params, sample_seed, ..EvalSpec::test(episodes) };
    evaluate_net_spec(net, cfg, &spec, device)
}

/// The first seed of the 8 unseen houses of the policy's final evaluation (the test houses:
/// report on them, do not choose by them).
pub const TEST_HOUSES: u64 = EVAL_SEEDS.start + 900_000;
/// The first seed of 8 other unseen houses, to choose settings by (the sampling temperature,
/// say) before measuring them on [`TEST_HOUSES`].
pub const VALIDATION_HOUSES: u64 = EVAL_SEEDS.start + 700_000;
/// The first seed of the 256 unseen houses of [`EvalSpec::broad`].
pub const BROAD_HOUSES: u64 = EVAL_SEEDS.start + 400_000;

/// Which episodes a ground-truth-pose evaluation runs and how it chooses actions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalSpec {
    /// How the episodes are drawn (short goals, door goals).
    pub params: EpisodeParams,
    /// How many.
    pub episodes: usize,
    /// Draw the actions with a generator of this seed; `None`: take the most likely action.
    pub sample_seed: Option<u64>,
    /// Softmax temperature of the drawn actions ([`choose_at`]; 1: the policy's own distribution).
    pub temperature: f32,
    /// The seed of the first house ([`TEST_HOUSES`], [`VALIDATION_HOUSES`], [`BROAD_HOUSES`]).
    pub first_house: u64,
    /// How many houses, seeds `first_house..first_house + houses` (8, 8 and 256 for those); the
    /// episodes go round them in turn.
    pub houses: usize,
}

impl EvalSpec {
    /// The trainer's final evaluation: `episodes` short goals in the test houses, greedy.
    pub fn test(episodes: usize) -> Self {
        Self {
            params: EpisodeParams::short_goals(),
            episodes,
            sample_seed: None,
            temperature: 1.0,
            first_house: TEST_HOUSES,
            houses: 8,
        }
    }

    /// The target measured on many buildings: 2,048 short goals, 8 in each of 256 unseen
    /// houses ([`BROAD_HOUSES`]), greedy. Eight houses are a small sample of buildings: their
    /// SPL differs from house to house by about 0.1 (sd), so the mean of 8 has a standard
    /// error near 0.035 and of 256 near 0.006 (docs/RESULTS.md).
    pub fn broad() -> Self {
        Self { first_house: BROAD_HOUSES, houses: 256, ..Self::test(2048) }
    }
}

/// A ground-truth-pose evaluation of `net` as `spec` says.
pub fn evaluate_net_spec(
    net: &PolicyNet,
    cfg: &TrainConfig,
    spec: &EvalSpec,
    device: Device,
) -> Result<EvalResult> {
    let (params, episodes, temperature) = (&spec.params, spec.episodes, check_temperature(spec.temperature)?);
    let mut sampler = spec.sample_seed.map(ChaCha8Rng::seed_from_u64);
    if spec.houses == 0 {
        return Err(PolicyError::Input { what: "evaluation", reason: "needs at least one house".into() });
    }
    let worlds = make_worlds(spec.first_house, spec.houses)?;
    let ecfg = EnvConfig { jitter: false, max_steps: 500, ..env_config(cfg) };
    let n = 8.min(episodes.max(1));
    let mut envs: Vec<Env> =
        (0..n).map(|k| Env::new(worlds[k % worlds.len()].clone(), ecfg, 7_000 + k as u64)).collect();
    let (mut done_eps, mut started) = (Vec::<EpisodeOutcome>::new(), 0usize);
    let mut index = vec![0usize; n];
    let mut near = vec![None::<f64>; n];
    let mut active = vec![false; n];
    let mut prev = vec![START_TOKEN; n];
    let mut mask = vec![0.0f32; n];
    let mut state = net.zero_state(n as i64);
    for (e, env) in envs.iter_mut().enumerate() {
        if started < episodes {
            let w = worlds[started % worlds.len()].clone();
            let ep = sample_episode(&w, 99, started as u64, params)?;
            env.set_world(w);
            env.reset(ep)?;
            active[e] = true;
            index[e] = started;
            started += 1;
        }
    }
    while active.iter().any(|&a| a) {
        let imgs: Vec<&vfnav_sim::Image> =
            envs.iter().filter_map(|e| e.observation().forward.as_ref()).collect();
        let images = images_to_tensor(&imgs)?;
        let goals: Vec<f32> = envs
            .iter()
            .flat_map(|e| {
                let o = e.observation();
                PolarGoal::from_pose(o.pose, o.goal).features()
            })
            .collect();
        let (logits, _, ns) = tch::no_grad(|| {
            net.step(
                &images.to_device(device),
                &Tensor::from_slice(&goals).view([n as i64, 3]).to_device(device),
                &Tensor::from_slice(&prev).to_device(device),
                &Tensor::from_slice(&mask).to_device(device),
                &state,
            )
        });
        state = ns;
        let rows: Vec<f32> = Vec::<f32>::try_from(logits.to_device(Device::Cpu).flatten(0, -1))?;
        let acts: Vec<i64> = rows
            .chunks(NUM_ACTIONS as usize)
            .map(|row| choose_at(row, sampler.as_mut(), temperature).0 as i64)
            .collect();
        for e in 0..n {
            if !active[e] {
                continue;
            }
            let r = envs[e].step(Action::ALL[acts[e] as usize])?;
            prev[e] = acts[e];
            mask[e] = 1.0;
            if near[e].is_none() && r.distance_m <= NEAR_GOAL_M {
                near[e] = Some(envs[e].path_m());
            }
            if r.done {
                let env = &envs[e];
                done_eps.push(EpisodeOutcome {
                    index: index[e],
                    success: r.success,
                    stopped: acts[e] == Action::Stop as i64,
                    geodesic_m: env.episode().map_or(0.0, |ep| ep.geodesic_m),
                    path_m: env.path_m(),
                    steps: env.observation().steps,
                    collisions: env.collisions(),
                    final_distance_m: r.distance_m,
                    cross_room: env.episode().is_some_and(|ep| ep.start_room != ep.goal_room),
                    path_near_m: near[e].take(),
                });
                if started < episodes {
                    let w = worlds[started % worlds.len()].clone();
                    let ep = sample_episode(&w, 99, started as u64, params)?;
                    envs[e].set_world(w);
                    envs[e].reset(ep)?;
                    index[e] = started;
                    started += 1;
                    prev[e] = START_TOKEN;
                    mask[e] = 0.0;
                } else {
                    active[e] = false;
                }
            }
        }
    }
    let k = done_eps.len().max(1) as f64;
    Ok(EvalResult {
        episodes: done_eps.len(),
        success: done_eps.iter().filter(|d| d.success).count() as f64 / k,
        spl: done_eps.iter().map(EpisodeOutcome::spl).sum::<f64>() / k,
        outcomes: done_eps,
    })
}

/// The dotted names of the fields in which two configurations differ (e.g. `policy.hidden`).
fn config_differences(a: &TrainConfig, b: &TrainConfig) -> Vec<String> {
    fn walk(prefix: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    let null = serde_json::Value::Null;
                    walk(&name, x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null), out);
                }
            }
            _ if a != b => out.push(prefix.to_string()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    let value = |c: &TrainConfig| serde_json::to_value(c).unwrap_or_default();
    walk("", &value(a), &value(b), &mut out);
    out
}

/// The default checkpoint folder for a model file: `<model>.ckpt/`.
pub fn checkpoint_dir(model: &Path) -> PathBuf {
    let mut s = model.as_os_str().to_owned();
    s.push(".ckpt");
    PathBuf::from(s)
}
