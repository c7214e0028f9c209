//! How an action is chosen from the policy's logits: the most likely one, or drawn from the
//! softmax (at a temperature). The controller and the trainer's evaluations share these rules.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::error::{PolicyError, Result};

/// Samples from categorical logits with `rng`; returns (action, its log-probability).
pub fn sample(logits: &[f32], rng: &mut impl Rng) -> (usize, f32) {
    let m = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exps: Vec<f64> = logits.iter().map(|&l| ((l - m) as f64).exp()).collect();
    let z: f64 = exps.iter().sum();
    let mut u = rng.random::<f64>() * z;
    let mut a = exps.len() - 1;
    for (k, e) in exps.iter().enumerate() {
        if u < *e {
            a = k;
            break;
        }
        u -= e;
    }
    (a, ((exps[a] / z).ln()) as f32)
}

/// An action of categorical logits: drawn with `sampler` when there is one ([`sample`]), else
/// the most likely ([`greedy`]); with its log-probability.
pub fn choose(logits: &[f32], sampler: Option<&mut ChaCha8Rng>) -> (usize, f32) {
    choose_at(logits, sampler, 1.0)
}

/// [`choose`] with the logits divided by `temperature` before drawing: 1 is the policy's own
/// distribution, below 1 sharper (towards the greedy choice), above 1 flatter. The
/// log-probability returned is of the tempered distribution. A temperature that is not a
/// positive finite number draws as 1 would; [`check_temperature`] refuses it first.
pub fn choose_at(logits: &[f32], sampler: Option<&mut ChaCha8Rng>, temperature: f32) -> (usize, f32) {
    match sampler {
        Some(rng) if temperature != 1.0 && temperature.is_finite() && temperature > 0.0 => {
            let scaled: Vec<f32> = logits.iter().map(|&l| l / temperature).collect();
            sample(&scaled, rng)
        }
        Some(rng) => sample(logits, rng),
        None => greedy(logits),
    }
}

/// A sampling temperature as [`choose_at`] takes it: a positive finite number.
pub fn check_temperature(temperature: f32) -> Result<f32> {
    if temperature.is_finite() && temperature > 0.0 {
        Ok(temperature)
    } else {
        Err(PolicyError::Input {
            what: "sampling temperature",
            reason: format!(
                "must be a positive number (1: the policy's own distribution), got {temperature}"
            ),
        })
    }
}

/// The most likely action of categorical logits and its log-probability.
pub fn greedy(logits: &[f32]) -> (usize, f32) {
    let mut a = 0;
    for (k, &l) in logits.iter().enumerate() {
        if l > logits[a] {
            a = k;
        }
    }
    let m = logits[a];
    let z: f32 = logits.iter().map(|l| (l - m).exp()).sum();
    (a, -z.ln())
}
