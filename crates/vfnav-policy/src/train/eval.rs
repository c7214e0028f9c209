//! Ground-truth-pose evaluations of a policy network in unseen houses.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};
use vfnav_sim::{Action, EVAL_SEEDS, Env, EnvConfig, EpisodeParams, sample_episode};

use super::{TrainConfig, Trainer, env_config, make_worlds};
use crate::actions::{check_temperature, choose_at};
use crate::controller::images_to_tensor;
use crate::error::{PolicyError, Result};
use crate::net::{NUM_ACTIONS, PolicyNet, START_TOKEN};
use vfnav_core::PolarGoal;
use vfnav_metrics::EpisodeOutcome;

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
    pub outcomes: Vec<EvalEpisode>,
}

/// How one evaluation episode ended: its outcome (success, geodesic, path, distances; SPL and
/// SoftSPL are [`EpisodeOutcome`]'s) and what the trainer's evaluations look at besides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvalEpisode {
    /// Index of the episode (its draw from the evaluation houses).
    pub index: usize,
    /// Success, geodesic, path length, start and end distances to the goal.
    pub outcome: EpisodeOutcome,
    /// Whether the policy chose STOP (else the step limit ended it).
    pub stopped: bool,
    /// Actions taken, STOP included.
    pub steps: usize,
    /// Blocked moves.
    pub collisions: usize,
    /// Whether start and goal are in different rooms (the goal is through a door).
    pub cross_room: bool,
    /// Length driven until the robot first came within [`NEAR_GOAL_M`] (geodesic) of the goal,
    /// metres; `None` when it never did. What it drove after that is the end game.
    pub path_near_m: Option<f64>,
}

/// The geodesic distance to the goal at which [`EvalEpisode::path_near_m`] is taken, metres.
pub const NEAR_GOAL_M: f64 = 1.0;

impl Trainer {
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
    let (mut done_eps, mut started) = (Vec::<EvalEpisode>::new(), 0usize);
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
                let geodesic_m = env.episode().map_or(0.0, |ep| ep.geodesic_m);
                done_eps.push(EvalEpisode {
                    index: index[e],
                    outcome: EpisodeOutcome {
                        success: r.success,
                        geodesic_m,
                        path_m: env.path_m(),
                        d_start_m: geodesic_m,
                        d_end_m: r.distance_m,
                    },
                    stopped: acts[e] == Action::Stop as i64,
                    steps: env.observation().steps,
                    collisions: env.collisions(),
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
        success: done_eps.iter().filter(|d| d.outcome.success).count() as f64 / k,
        spl: done_eps.iter().map(|d| d.outcome.spl()).sum::<f64>() / k,
        outcomes: done_eps,
    })
}
