//! `vfnav navigate`: one episode on the user's own plan, from a start and to a goal they choose,
//! with the committed models; the trajectory picture, the per-step CSV and results.json.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use vfnav_descriptor::torch::default_cache_dir;
use vfnav_floorplan::Point;
use vfnav_metrics::{EpisodeRecord, NavResults, Provenance, hash_hex};
use vfnav_models::ModelPaths;
use vfnav_nav::{Init, Method};
use vfnav_sim::{Episode, NavParams, Pose, Scene, World};

use crate::config::RunConfig;
use crate::episode::{EpisodeOptions, Nets, PlanContext, draw_episode, run_episode_with};
use crate::files::{read_plan, write_atomic};
use crate::nav_eval::{episode_caption, episode_env_seed, model_hashes, step_budget, trajectory_csv};

/// What `vfnav navigate` is asked to do.
#[derive(Clone, Debug)]
pub struct NavigateJob {
    /// The plan (furnished from `seed`), unless `scene` is given.
    pub plan: Option<PathBuf>,
    /// A furnished scene (`vfnav-scene/1`) to run in instead.
    pub scene: Option<PathBuf>,
    /// The start: x, y (metres) and heading (radians, counter-clockwise from +x).
    pub from: Pose,
    /// The goal point, metres.
    pub to: Point,
    /// The method.
    pub method: Method,
    /// Localization start.
    pub init: Init,
    /// Models folder.
    pub models: PathBuf,
    /// Furnishing (without a scene), sensor noise and sampling seed.
    pub seed: u64,
    /// Step limit.
    pub max_steps: usize,
    /// With `Some(K)`, the step limit is `max(max_steps, ⌈K · geodesic / 0.25 m⌉)`.
    pub max_steps_per_m: Option<f64>,
    /// The navigator's options (`--config`).
    pub config: RunConfig,
    /// The folder for `trajectory.png`, `steps.csv` and `results.json`.
    pub out: PathBuf,
}

/// What [`navigate`] wrote.
#[derive(Clone, Debug)]
pub struct Navigated {
    /// The episode's record (as in results.json).
    pub record: EpisodeRecord,
    /// The files written.
    pub files: Vec<PathBuf>,
    /// The caption of the picture (outcome, SPL, steps; pose error for a localizing method).
    pub caption: Vec<String>,
}

/// Checks that the robot fits at `p` in `world`; names the option when it does not.
fn check_point(world: &World, p: Point, what: &str) -> anyhow::Result<usize> {
    let b = world.building();
    let Some(room) = b.room_at(p) else {
        bail!("{what} ({:.2}, {:.2}) is not inside a room of the plan", p[0], p[1]);
    };
    if !world.nav().is_free(p) {
        let label = b.rooms()[room].label().map(|l| format!(" ({l})")).unwrap_or_default();
        bail!(
            "{what} ({:.2}, {:.2}) is in room {room}{label} but too close to a wall or furniture for the robot (radius {:.2} m); `vfnav render-plan --scene` shows the furniture",
            p[0],
            p[1],
            NavParams::default().robot_radius_m
        );
    }
    Ok(room)
}

/// Runs one episode and writes its files into `job.out`.
pub fn navigate(job: &NavigateJob) -> anyhow::Result<Navigated> {
    for (v, what) in [
        (job.from.x, "--from x"),
        (job.from.y, "--from y"),
        (job.from.yaw, "--from yaw"),
        (job.to[0], "--to x"),
        (job.to[1], "--to y"),
    ] {
        if !v.is_finite() {
            bail!("{what} must be a finite number, got {v}");
        }
    }
    if job.max_steps == 0 {
        bail!("--max-steps must be at least 1");
    }
    let (world, plan_bytes) = match (&job.scene, &job.plan) {
        (Some(s), _) => {
            let scene = Scene::read(s).with_context(|| format!("reading scene {}", s.display()))?;
            let bytes = scene.plan.to_json();
            (World::from_scene(scene)?, bytes)
        }
        (None, Some(p)) => {
            let plan = read_plan(p)?;
            let bytes = plan.to_json();
            (
                World::furnished(&plan, job.seed)
                    .with_context(|| format!("furnishing plan {}", plan.name))?,
                bytes,
            )
        }
        (None, None) => bail!("give --plan PLAN.json or --scene SCENE.json"),
    };
    let start_room = check_point(&world, [job.from.x, job.from.y], "--from")?;
    let goal_room = check_point(&world, job.to, "--to")?;
    let geodesic_m = world.distance_field(job.to)?.at([job.from.x, job.from.y]);
    if !geodesic_m.is_finite() {
        bail!(
            "there is no way for the robot from --from (room {start_room}) to --to (room {goal_room}) in this plan"
        );
    }
    let localizes = job.method.localization().is_visual() && !job.config.true_pose;
    if job.init == Init::Global && !localizes {
        bail!("--init global needs a method that localizes from images; {} does not", job.method.name());
    }
    let models = ModelPaths::new(&job.models)?;
    let encoders = if localizes { Some(models.encoders()?) } else { None };
    let mut controller = models.controller()?;
    let name = world.scene().plan.name.clone();
    let world = Arc::new(world);
    let ctx = PlanContext::from_world(world, encoders.as_ref(), Some(&default_cache_dir()))?;
    let episode = Episode {
        plan: name.clone(),
        index: 0,
        start: job.from,
        goal: job.to,
        geodesic_m,
        start_room,
        goal_room,
    };
    let opts = EpisodeOptions {
        nav: job.config.navigator.clone(),
        pose_gt: job.config.true_pose,
        init: job.init,
        record_trajectory: true,
        record_replay: true,
        max_steps: step_budget(job.max_steps, job.max_steps_per_m, geodesic_m),
        actions: job.config.actions,
        temperature: job.config.temperature,
        shut_door: false,
        kidnap: false,
        perturb: crate::perturb::Perturbation::None,
    };
    let env_seed = episode_env_seed(&name, job.seed, 0);
    let log = run_episode_with(
        &ctx,
        Nets { encoders: encoders.as_ref(), batch: None },
        &mut controller,
        episode,
        job.method,
        &opts,
        env_seed,
    )?;

    std::fs::create_dir_all(&job.out).with_context(|| format!("creating folder {}", job.out.display()))?;
    let png = job.out.join("trajectory.png");
    let csv = job.out.join("steps.csv");
    let json = job.out.join("results.json");
    let caption = episode_caption(&log);
    let lines: Vec<_> = caption.iter().map(|l| (l.clone(), [0, 0, 0])).collect();
    crate::plot::with_caption_and_key(
        draw_episode(&ctx, &log, job.to).image(),
        &lines,
        &crate::episode::episode_key(),
    )
    .save(&png)
    .with_context(|| format!("writing {}", png.display()))?;
    write_atomic(&csv, &trajectory_csv(&log.trajectory))?;
    let replay = job.out.join("replay.json");
    if let Some(r) = &log.replay {
        write_atomic(&replay, &serde_json::to_string(r)?)?;
    }
    let options = serde_json::json!({
        "from": [job.from.x, job.from.y, job.from.yaw.to_degrees()],
        "to": job.to,
        "init": format!("{:?}", job.init).to_lowercase(),
        "max_steps": opts.max_steps,
        "scene": job.scene.as_ref().map(|s| s.display().to_string()),
        "config": job.config,
    });
    let provenance = Provenance {
        vfnav_version: env!("CARGO_PKG_VERSION").into(),
        seed: job.seed,
        shard: None,
        plans: [(name, hash_hex(plan_bytes.as_bytes()))].into_iter().collect(),
        models: model_hashes(&job.models)?,
        options,
    };
    let record = log.record.clone();
    let res = NavResults::aggregate(job.method.name(), vec![log.record], log.loc).with_provenance(provenance);
    write_atomic(&json, &(res.to_json() + "\n"))?;
    Ok(Navigated { record, files: vec![png, csv, json, replay], caption })
}
