//! PPO's pieces as plain functions: generalized advantage estimation and the clipped loss.

use serde::{Deserialize, Serialize};
use tch::Tensor;

/// PPO hyper-parameters (habitat-baselines DD-PPO defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PpoParams {
    /// Discount γ.
    pub gamma: f64,
    /// GAE λ.
    pub lambda: f64,
    /// Surrogate and value clipping ε.
    pub clip: f64,
    /// Entropy bonus coefficient.
    pub entropy_coef: f64,
    /// Value loss coefficient.
    pub value_coef: f64,
    /// Adam learning rate.
    pub lr: f64,
    /// Gradient L2-norm clip.
    pub max_grad_norm: f64,
    /// Epochs over each rollout.
    pub epochs: usize,
    /// Minibatches per epoch (environments are split, sequences stay whole).
    pub minibatches: usize,
}

impl Default for PpoParams {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.2,
            entropy_coef: 0.01,
            value_coef: 0.5,
            lr: 2.5e-4,
            max_grad_norm: 0.5,
            epochs: 2,
            minibatches: 2,
        }
    }
}

/// Generalized advantage estimation over a rollout of `T` steps and `N` environments, row-major
/// `[t * n + e]`. `not_done[t*n+e]` is 0 when step t ended the episode (no bootstrap across it).
/// `last_values[e]` bootstraps after the last step. Returns (advantages, returns).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    not_done: &[f32],
    last_values: &[f32],
    n: usize,
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let t_len = rewards.len() / n.max(1);
    let mut adv = vec![0.0f32; rewards.len()];
    let mut running = vec![0.0f64; n];
    for t in (0..t_len).rev() {
        for e in 0..n {
            let k = t * n + e;
            let next_v = if t + 1 < t_len { values[k + n] } else { last_values[e] } as f64;
            let nd = not_done[k] as f64;
            let delta = rewards[k] as f64 + gamma * next_v * nd - values[k] as f64;
            running[e] = delta + gamma * lambda * nd * running[e];
            adv[k] = running[e] as f32;
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// The PPO loss pieces, each a scalar tensor.
#[derive(Debug)]
pub struct PpoLoss {
    /// `policy + value_coef · value − entropy_coef · entropy`.
    pub total: Tensor,
    /// Clipped surrogate (to minimise: its negative).
    pub policy: Tensor,
    /// Clipped value loss, ½·max((V − R)², (V_clip − R)²).
    pub value: Tensor,
    /// Mean entropy.
    pub entropy: Tensor,
}

/// The clipped PPO objective for flat batches.
#[allow(clippy::too_many_arguments)]
pub fn ppo_loss(
    new_log_prob: &Tensor,
    old_log_prob: &Tensor,
    advantages: &Tensor,
    new_values: &Tensor,
    old_values: &Tensor,
    returns: &Tensor,
    entropy: &Tensor,
    p: &PpoParams,
) -> PpoLoss {
    let ratio = (new_log_prob - old_log_prob).exp();
    let s1 = &ratio * advantages;
    let s2 = ratio.clamp(1.0 - p.clip, 1.0 + p.clip) * advantages;
    let policy = -s1.minimum(&s2).mean(tch::Kind::Float);
    let v_clipped = old_values + (new_values - old_values).clamp(-p.clip, p.clip);
    let l1 = (new_values - returns).square();
    let l2 = (v_clipped - returns).square();
    let value = 0.5 * l1.maximum(&l2).mean(tch::Kind::Float);
    let entropy = entropy.mean(tch::Kind::Float);
    let total = &policy + p.value_coef * &value - p.entropy_coef * &entropy;
    PpoLoss { total, policy, value, entropy }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_hand_computation() {
        // One environment, 3 steps, the episode ends at step 1 (index 1).
        let rewards = [1.0, 2.0, 3.0];
        let values = [0.5, 1.0, 1.5];
        let not_done = [1.0, 0.0, 1.0];
        let (g, l) = (0.9, 0.8);
        let (adv, ret) = gae(&rewards, &values, &not_done, &[2.0], 1, g, l);
        // t = 2: δ = 3 + 0.9·2 − 1.5 = 3.3; A = 3.3
        // t = 1: δ = 2 + 0 − 1.0 = 1.0 (done: no bootstrap); A = 1.0
        // t = 0: δ = 1 + 0.9·1.0 − 0.5 = 1.4; A = 1.4 + 0.9·0.8·1.0 = 2.12
        let want = [2.12f32, 1.0, 3.3];
        for k in 0..3 {
            assert!((adv[k] - want[k]).abs() < 1e-5, "{k}: {} vs {}", adv[k], want[k]);
            assert!((ret[k] - (want[k] + values[k])).abs() < 1e-5);
        }
    }

    #[test]
    fn gae_keeps_environments_apart() {
        // Two environments interleaved: [t0e0, t0e1, t1e0, t1e1].
        let (adv, _) = gae(&[1.0, 0.0, 1.0, 0.0], &[0.0; 4], &[1.0; 4], &[0.0, 0.0], 2, 1.0, 1.0);
        assert_eq!(adv, vec![2.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn ppo_loss_matches_hand_computation() {
        let p = PpoParams { clip: 0.2, value_coef: 0.5, entropy_coef: 0.01, ..PpoParams::default() };
        let t = |v: &[f32]| Tensor::from_slice(v);
        // Ratios e^0.5 = 1.6487 (clipped to 1.2 for A > 0) and e^-0.5 = 0.6065 (A < 0: clip 0.8).
        let new_lp = t(&[0.0, -1.0]);
        let old_lp = t(&[-0.5, -0.5]);
        let adv = t(&[1.0, -1.0]);
        let loss = ppo_loss(
            &new_lp,
            &old_lp,
            &adv,
            &t(&[1.0, 0.0]),
            &t(&[0.5, 0.0]),
            &t(&[2.0, 1.0]),
            &t(&[1.0, 1.0]),
            &p,
        );
        // policy: −mean(min(1.6487, 1.2), min(−0.6065, −0.8)) = −(1.2 − 0.8)/2 = −0.2
        let policy = loss.policy.double_value(&[]);
        assert!((policy + 0.2).abs() < 1e-5, "{policy}");
        // value: env0 V = 1.0, clipped 0.5 + 0.2 = 0.7, R = 2: max(1, 1.69) = 1.69;
        //        env1 V = 0, clipped 0, R = 1: 1. ½·mean = ½·1.345 = 0.6725
        let value = loss.value.double_value(&[]);
        assert!((value - 0.6725).abs() < 1e-5, "{value}");
        let total = loss.total.double_value(&[]);
        assert!((total - (-0.2 + 0.5 * 0.6725 - 0.01)).abs() < 1e-5, "{total}");
    }
}
