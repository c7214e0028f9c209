//! `vfnav loc-eval`: localization alone along expert trajectories, several methods watching the
//! same steps.

use std::path::PathBuf;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use vfnav_cann::LocalizerParams;
use vfnav_descriptor::torch::{Encoders, default_cache_dir};
use vfnav_metrics::{LocAccumulator, LocSummary};
use vfnav_sim::{EpisodeParams, sample_episode, stable_hash};

use crate::episode::PlanContext;
use crate::files::{collect_plans, write_atomic};
use crate::work::{bar, work_queue};
use vfnav_nav::Init;

/// Localization method of `loc-eval`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum LocMethod {
    /// Grid cells and head direction (the paper's method).
    Cann,
    /// The best cell of each score map.
    Matching,
    /// Dead reckoning.
    Odometry,
}

/// The output of `vfnav loc-eval`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocResults {
    /// `cann`, `matching` or `odometry`.
    pub method: String,
    /// Trajectories driven.
    pub trajectories: u64,
    /// Steps scored.
    pub steps: u64,
    /// Total trajectory length, m.
    pub distance_m: f64,
    /// The `localization` object of results.json.
    pub localization: Option<LocSummary>,
    /// The raw sums (for merging).
    pub localization_sums: LocAccumulator,
    /// The localizer's parameters.
    pub params: LocalizerParams,
}

/// What `vfnav loc-eval` is asked to do.
#[derive(Clone, Debug)]
pub struct LocJob {
    /// Plans.
    pub plans: Vec<PathBuf>,
    /// Methods, each watching the same trajectories (one pass; the image descriptor computed
    /// once per step).
    pub methods: Vec<LocMethod>,
    /// Trajectories per plan.
    pub per_plan: u64,
    /// Seed.
    pub seed: u64,
    /// Output JSON; with several methods it holds `{method}`, replaced by each one's name.
    pub out: PathBuf,
    /// Models folder.
    pub models: PathBuf,
    /// Localizer parameters (mode set from each method).
    pub params: LocalizerParams,
    /// Start.
    pub init: Init,
}

impl LocMethod {
    /// The localizer's mode.
    pub fn mode(self) -> vfnav_cann::Mode {
        match self {
            Self::Cann => vfnav_cann::Mode::Cann,
            Self::Matching => vfnav_cann::Mode::Matching,
            Self::Odometry => vfnav_cann::Mode::Odometry,
        }
    }
}

/// `job.out` for `method`: `{method}` replaced by its name (checked by [`loc_eval`]).
pub fn loc_out(job: &LocJob, method: LocMethod) -> PathBuf {
    PathBuf::from(job.out.to_string_lossy().replace("{method}", method.mode().name()))
}

/// Drives the shortest-path expert along evaluation episodes (true pose; the localizers only
/// watch), feeding each localizer noisy odometry and score maps, and scores every step; writes
/// one results file per method. Several methods share one pass over the trajectories and the
/// image descriptor of each step, with the figures of separate runs (tested).
pub fn loc_eval(job: &LocJob) -> anyhow::Result<Vec<LocResults>> {
    if job.methods.is_empty() {
        bail!("--method: give at least one of cann, matching, odometry");
    }
    for (k, m) in job.methods.iter().enumerate() {
        if job.methods[..k].contains(m) {
            bail!("--method: {} given twice", m.mode().name());
        }
    }
    if job.methods.len() > 1 && !job.out.to_string_lossy().contains("{method}") {
        bail!(
            "--out {}: with several methods the output path must contain {{method}} (e.g. loc-{{method}}.json)",
            job.out.display()
        );
    }
    let plans = collect_plans(&job.plans)?;
    let enc_dir = &job.models;
    let load_enc = || {
        Encoders::load(enc_dir).with_context(|| format!("loading the encoders from {}", enc_dir.display()))
    };
    let visual = job.methods.iter().any(|&m| m != LocMethod::Odometry);
    vfnav_models::set_threads(1);
    let main = if visual { Some(load_enc()?) } else { None };
    let cache = default_cache_dir();
    let params: Vec<LocalizerParams> =
        job.methods.iter().map(|m| LocalizerParams { mode: m.mode(), ..job.params.clone() }).collect();
    let pb = bar(plans.len() as u64 * job.per_plan, "trajectories");
    let mut accs = vec![LocAccumulator::default(); params.len()];
    let mut contexts = Vec::with_capacity(plans.len());
    for plan in &plans {
        pb.set_message(format!("preparing {}", plan.name));
        contexts.push(PlanContext::new(plan, job.seed, main.as_ref(), Some(&cache))?);
    }
    pb.set_message(format!("{} plans", plans.len()));
    let items: Vec<(usize, u64)> =
        (0..plans.len()).flat_map(|pi| (0..job.per_plan).map(move |k| (pi, k))).collect();
    let parts = work_queue(
        &items,
        rayon::current_num_threads(),
        || if visual { load_enc().map(Some) } else { Ok(None) },
        |enc: &mut Option<Encoders>, (pi, k)| -> anyhow::Result<Vec<LocAccumulator>> {
            let (plan, ctx) = (&plans[pi], &contexts[pi]);
            let ep = sample_episode(&ctx.world, job.seed, k, &EpisodeParams::evaluation())
                .with_context(|| format!("plan {}: cannot sample trajectory {k}", plan.name))?;
            let seed = stable_hash(format!("{}/loc/{}/{k}", plan.name, job.seed).as_bytes());
            let a = crate::episode::expert_trajectory(ctx, enc.as_ref(), ep, &params, job.init, seed)?;
            pb.inc(1);
            Ok(a)
        },
    )?;
    let mut n = 0;
    for p in parts {
        for (acc, a) in accs.iter_mut().zip(p?) {
            acc.merge(&a);
        }
        n += 1;
    }
    pb.finish_and_clear();
    let mut out = Vec::with_capacity(params.len());
    for ((&m, p), acc) in job.methods.iter().zip(params).zip(accs) {
        let res = LocResults {
            method: m.mode().name().into(),
            trajectories: n,
            steps: acc.steps,
            distance_m: acc.distance_m,
            localization: acc.summary(),
            localization_sums: acc,
            params: p,
        };
        write_atomic(&loc_out(job, m), &(serde_json::to_string_pretty(&res)? + "\n"))?;
        out.push(res);
    }
    Ok(out)
}
