//! One update of the network: a rollout's tensors, PPO epochs and behaviour cloning.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn};

use crate::aux::{AuxHead, AuxParams};
use crate::net::{NUM_ACTIONS, PolicyNet, START_TOKEN, State, entropy, log_prob};
use crate::ppo::{PpoParams, gae, ppo_loss};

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
pub(super) const BC_BUFFER: usize = 8;
/// Older rollouts trained on per new one.
pub(super) const BC_REPLAYS: usize = 3;
/// Minibatches per rollout pass in behaviour cloning.
pub(super) const BC_MINIBATCHES: usize = 4;
/// Share of steps whose previous action is hidden (replaced by the start token) in behaviour
/// cloning.
pub(super) const BC_PREV_DROPOUT: f64 = 0.5;
/// Greedy evaluation every this many DAgger updates (when evaluation is on).
pub(super) const BC_EVAL_EVERY: u64 = 40;
/// Episodes of those evaluations.
pub(super) const BC_EVAL_EPISODES: usize = 32;

impl Rollout {
    /// A copy sharing the image tensor.
    pub(super) fn shallow(&self) -> Self {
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
pub(super) fn aux_of<'a>(head: &'a Option<AuxHead>, params: &AuxParams) -> Aux<'a> {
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
