//! The evaluation runner end to end on a small real plan: results.json schema, plots, shards and
//! merge, resume after an interruption, and clear errors for bad input. The policy is a smoke
//! model trained here (seconds); the encoders are the committed ones.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use tch::Tensor;
use vfnav_eval::config::RunConfig;
use vfnav_eval::episode::{EpisodeOptions, Nets, PlanContext, run_episode, run_episode_with};
use vfnav_eval::{EvalJob, EvalSettings, eval, merge};
use vfnav_floorplan::{FloorPlan, R2vParams, Wall, import_r2v};
use vfnav_models::{Batcher, ModelPaths, Net};
use vfnav_nav::{Init, Method};
use vfnav_policy::export::export_policy;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A models folder shared by the tests: the committed encoders and a smoke policy trained once.
fn models() -> PathBuf {
    static MODELS: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    MODELS
        .get_or_init(|| {
            let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("eval-models");
            let m = root.join("models");
            std::fs::create_dir_all(&m).unwrap();
            for f in ["image_encoder.pt", "map_encoder.pt", "descriptor.json"] {
                std::fs::copy(repo().join("fixtures/models").join(f), m.join(f)).unwrap();
            }
            let _ = std::fs::remove_dir_all(root.join("ckpt"));
            let ckpt = root.join("ckpt");
            let cfg =
                vfnav_policy::TrainConfig { lr_final: Some(1e-4), ..vfnav_policy::TrainConfig::smoke() };
            let mut t = vfnav_policy::Trainer::resume_or_new(cfg.clone(), &ckpt).unwrap();
            t.run(&ckpt, 10, &mut |_, _| {}).unwrap();
            let policy = m.join("policy.pt");
            export_policy(t.var_store(), &cfg.policy, &policy, serde_json::json!({})).unwrap();
            m
        })
        .clone()
}

fn plan(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(
        repo().join("fixtures/plans/r2v/plans/03/b1/679c72ca802a4390dc1b2d60f792/0004.txt"),
    )
    .unwrap();
    let p = import_r2v(&text, &R2vParams { m_per_px: None, name: "r2v-test".into() }).unwrap().plan;
    let d = dir.join("plans");
    std::fs::create_dir_all(&d).unwrap();
    p.write(d.join("r2v-test.json")).unwrap();
    d
}

fn job(plans: &Path, models: &Path, out: PathBuf, method: Method, shard: Option<(u64, u64)>) -> EvalJob {
    EvalJob {
        plans: vec![plans.to_path_buf()],
        method,
        episodes_per_plan: 2,
        seed: 3,
        out,
        init: Init::Known,
        models: models.to_path_buf(),
        plots: None,
        shard,
        config: RunConfig::default(),
        max_steps: 500,
        max_steps_per_m: None,
        min_geodesic_m: None,
        shut_door: false,
        kidnap: false,
        perturb: vfnav_eval::Perturbation::None,
        batch: 1,
    }
}

#[test]
fn eval_writes_results_shards_merge_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let m = models();
    let plans = plan(dir.path());
    // The whole run, with plots.
    let mut j = job(&plans, &m, dir.path().join("all.json"), Method::Vfnav, None);
    j.plots = Some(dir.path().join("plots"));
    let all = eval(&j).unwrap();
    assert_eq!(all.episodes, 2);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("all.json")).unwrap()).unwrap();
    for k in ["method", "episodes", "success_rate", "spl", "soft_spl", "d_g_m", "localization", "per_episode"]
    {
        assert!(v.get(k).is_some(), "results.json lacks {k}");
    }
    assert_eq!(v["method"], "vfnav");
    let loc = &v["localization"];
    assert!(loc["t_error_m"].as_f64().unwrap() >= 0.0 && loc["recall_0_25m"].as_f64().unwrap() <= 1.0);
    let pictures = std::fs::read_dir(dir.path().join("plots"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(pictures, 2);
    // Beside them, each episode's record and its own localization figures.
    let lines = std::fs::read_to_string(dir.path().join("plots/vfnav-episodes.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = lines.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    let mut errors = Vec::new();
    for l in &lines {
        errors.push(l["localization"]["t_error_m"].as_f64().unwrap());
        let k = l["record"]["episode"].as_u64().unwrap() as usize;
        assert_eq!(l["record"], v["per_episode"][k], "{l}");
        // And its per-step CSV: a row per pose (the start and one per step), ending where the
        // record says the robot ended (d_G from the last true position, within the CSV's rounding
        // and the geodesic ≥ straight-line bound).
        let csv =
            std::fs::read_to_string(dir.path().join(format!("plots/vfnav-r2v-test-{k:03}.csv"))).unwrap();
        let rows: Vec<Vec<f64>> =
            csv.lines().skip(1).map(|r| r.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        assert_eq!(csv.lines().next().unwrap().split(',').count(), 10);
        assert_eq!(rows.len() as u64, l["record"]["steps"].as_u64().unwrap() + 1);
        assert!(rows.iter().all(|r| r.len() == 10 && r.iter().all(|x| x.is_finite())));
        assert_eq!(rows[0][1..4], rows[0][4..7], "the estimate starts at the known start pose");
    }
    // The run's error is the step-weighted mean of the episodes' errors.
    let (lo, hi) = (errors[0].min(errors[1]), errors[0].max(errors[1]));
    let overall = loc["t_error_m"].as_f64().unwrap();
    assert!(lo - 1e-9 <= overall && overall <= hi + 1e-9, "{errors:?} vs {overall}");
    assert!(!dir.path().join("all.json.partial.jsonl").exists(), "the partial file is removed when done");

    // One episode replayed outside the runner with its seeds (what `vfnav figure` does) is the
    // runner's episode, plotted trajectory and all.
    let p = vfnav_floorplan::FloorPlan::read(plans.join("r2v-test.json")).unwrap();
    let paths = ModelPaths::new(&m).unwrap();
    let enc = paths.encoders().unwrap();
    let mut ctl = paths.controller().unwrap();
    let ctx = PlanContext::new(&p, 3, Some(&enc), None).unwrap();
    let ep = vfnav_sim::sample_episode(&ctx.world, 3, 1, &vfnav_sim::EpisodeParams::evaluation()).unwrap();
    let opts = EpisodeOptions { record_trajectory: true, ..EpisodeOptions::default() };
    let env_seed = vfnav_eval::episode_env_seed(&p.name, 3, 1);
    let log = run_episode(&ctx, Some(&enc), &mut ctl, ep, Method::Vfnav, &opts, env_seed).unwrap();
    assert_eq!(log.record, all.per_episode[1]);
    // The caption over its picture: outcome first, then the localization of a localizing method.
    let caption = vfnav_eval::episode_caption(&log);
    assert!(caption[0].starts_with(if log.record.success { "success" } else { "fail" }), "{caption:?}");
    assert!(caption[0].contains(&format!("{} steps", log.record.steps)), "{caption:?}");
    assert!(caption.len() == 2 && caption[1].starts_with("pose error"), "{caption:?}");

    // Two shards merge to the same figures.
    let a = dir.path().join("s0.json");
    let b = dir.path().join("s1.json");
    eval(&job(&plans, &m, a.clone(), Method::Vfnav, Some((0, 2)))).unwrap();
    eval(&job(&plans, &m, b.clone(), Method::Vfnav, Some((1, 2)))).unwrap();
    let merged = merge(&[a.clone(), b], &dir.path().join("merged.json")).unwrap();
    assert_eq!(merged.per_episode, all.per_episode);
    assert_eq!(merged.localization, all.localization);
    assert_eq!(merged.provenance, all.provenance, "the merged shards are the whole run");
    let merge_err = |files: &[PathBuf]| merge(files, &dir.path().join("bad.json")).unwrap_err().to_string();
    // Merging a shard with itself, a lone shard, or shards of another seed is refused.
    assert!(merge_err(&[a.clone(), a.clone()]).contains("both shard 0/2"));
    assert!(merge_err(std::slice::from_ref(&a)).contains("shards 1/2 are missing"));
    let c = dir.path().join("s1-seed4.json");
    eval(&EvalJob { seed: 4, ..job(&plans, &m, c.clone(), Method::Vfnav, Some((1, 2))) }).unwrap();
    assert!(merge_err(&[a.clone(), c]).contains("`seed` differ"));
    assert!(!dir.path().join("bad.json").exists());

    // An interrupted run: the partial file holds the settings and episode 0 (plus a cut line).
    let out = dir.path().join("resumed.json");
    let full = std::fs::read_to_string(dir.path().join("all.json")).unwrap();
    let r: vfnav_metrics::NavResults = serde_json::from_str(&full).unwrap();
    let settings = EvalSettings { method: "vfnav".into(), provenance: r.provenance.clone().unwrap() };
    let line = serde_json::json!({"record": r.per_episode[0], "loc": null});
    let partial = dir.path().join("resumed.json.partial.jsonl");
    // A partial run of another configuration is not mixed into this one, and the refusal names
    // what differs.
    let text = |s: &EvalSettings| serde_json::to_string(s).unwrap();
    let refused = |s: &EvalSettings| {
        std::fs::write(&partial, format!("{}\n{line}\n", text(s))).unwrap();
        format!("{:#}", eval(&job(&plans, &m, out.clone(), Method::Vfnav, None)).unwrap_err())
    };
    let mut other = settings.clone();
    other.provenance.options["config"]["navigator"]["planner"]["cross_m"] = serde_json::json!(0.0);
    let e = refused(&other);
    assert!(e.contains("`provenance.options.config.navigator.planner.cross_m` differ"), "{e}");
    let mut other = settings.clone();
    other.provenance.options["max_steps"] = serde_json::json!(400);
    assert!(refused(&other).contains("`provenance.options.max_steps`"));
    let mut other = settings.clone();
    other.provenance.models.insert("policy.pt".into(), "0123456789abcdef".into());
    assert!(refused(&other).contains("`provenance.models.policy.pt`"), "other models");
    let mut other = settings.clone();
    other.provenance.plans.insert("r2v-test".into(), "0123456789abcdef".into());
    assert!(refused(&other).contains("`provenance.plans.r2v-test`"), "a changed plan of the same name");
    // The localization sums of a resumed run are those of the uninterrupted run, and so is
    // every byte of results.json.
    let first = eval(&job(&plans, &m, dir.path().join("first.json"), Method::Vfnav, Some((0, 2)))).unwrap();
    assert_eq!(first.per_episode, all.per_episode[..1], "shard 0 of 2 is episode 0");
    let line = serde_json::json!({"record": r.per_episode[0], "loc": first.localization_sums});
    std::fs::write(&partial, format!("{}\n{line}\n{{\"rec", text(&settings))).unwrap();
    let res = eval(&job(&plans, &m, out.clone(), Method::Vfnav, None)).unwrap();
    assert_eq!(res.episodes, 2);
    assert_eq!(res.per_episode, all.per_episode, "the resumed run keeps episode 0 and runs episode 1");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), full, "resumed and uninterrupted, to the byte");
}

/// A run refused at its start (a corrupt model) leaves no partial file behind.
#[test]
fn a_refused_start_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let plans = plan(dir.path());
    let bad = dir.path().join("models");
    std::fs::create_dir_all(&bad).unwrap();
    for f in vfnav_models::MODEL_FILES {
        std::fs::copy(models().join(f), bad.join(f)).unwrap();
    }
    let policy = std::fs::read(bad.join("policy.pt")).unwrap();
    std::fs::write(bad.join("policy.pt"), &policy[..policy.len() / 2]).unwrap();
    let out = dir.path().join("out/results.json");
    let e = eval(&job(&plans, &bad, out.clone(), Method::Vfnav, None)).unwrap_err();
    assert!(format!("{e:#}").contains("policy.pt"), "{e:#}");
    assert!(!out.exists());
    assert!(!dir.path().join("out/results.json.partial.jsonl").exists(), "nothing left behind");
    // A global start for a method that cannot localize is refused, not silently ignored.
    for method in [Method::VfnavWoTopoWoLoc, Method::DdppoGt] {
        let j = EvalJob { init: Init::Global, ..job(&plans, &models(), out.clone(), method, None) };
        assert!(eval(&j).unwrap_err().to_string().contains("--init global needs"), "{method:?}");
    }
    assert!(!dir.path().join("out/results.json.partial.jsonl").exists());
    // A batch beyond the limit is refused with the limit.
    let j = EvalJob { batch: 100_000, ..job(&plans, &models(), out.clone(), Method::Vfnav, None) };
    assert!(eval(&j).unwrap_err().to_string().contains("between 1 and"));
}

#[test]
fn batched_episodes_do_not_depend_on_their_companions() {
    let dir = tempfile::tempdir().unwrap();
    let m = models();
    let plans = plan(dir.path());
    let batched = |out: &str, shard| EvalJob {
        episodes_per_plan: 5,
        batch: 3,
        ..job(&plans, &m, dir.path().join(out), Method::Vfnav, shard)
    };
    // All five episodes side by side (twelve threads on two cores), then split in two shards
    // whose episodes share their passes with others.
    let all = eval(&batched("all.json", None)).unwrap();
    assert_eq!(all.episodes, 5);
    let a = eval(&batched("s0.json", Some((0, 2)))).unwrap();
    let b = eval(&batched("s1.json", Some((1, 2)))).unwrap();
    assert_eq!((a.episodes, b.episodes), (3, 2));
    let merged =
        merge(&[dir.path().join("s0.json"), dir.path().join("s1.json")], &dir.path().join("m.json")).unwrap();
    assert_eq!(merged.per_episode, all.per_episode);

    // One episode alone through a batcher of the same size (its passes padded with zero rows)
    // is the same episode, step for step.
    let p = vfnav_floorplan::FloorPlan::read(plans.join("r2v-test.json")).unwrap();
    let paths = ModelPaths::new(&m).unwrap();
    let enc = paths.encoders().unwrap();
    let master = paths.controller().unwrap();
    let batcher = Batcher::new(3, 1, Some(&enc), &master).unwrap();
    // One policy row: a blank image and a goal `rho` m away at bearing `phi`.
    let blank_step = |rho_m: f64, phi_rad: f64| {
        let s = master.config().image_size as usize;
        let image = vfnav_sim::Image::new(s, s);
        let goal = vfnav_core::PolarGoal { rho_m, phi_rad };
        master.step_inputs(&vfnav_core::ControlInput { image: &image, goal }).unwrap()
    };
    // A thread that has not joined is refused, not left waiting.
    let rows = blank_step(1.0, 0.0);
    assert!(batcher.call(Net::Policy, rows).unwrap_err().to_string().contains("not joined"));
    let ctx = PlanContext::new(&p, 3, Some(&enc), None).unwrap();
    let ep = vfnav_sim::sample_episode(&ctx.world, 3, 4, &vfnav_sim::EpisodeParams::evaluation()).unwrap();
    let opts = EpisodeOptions::default();
    let env_seed = vfnav_eval::episode_env_seed(&p.name, 3, 4);
    let mut ctl = master.fresh();
    let member = batcher.join();
    let nets = Nets { encoders: Some(&enc), batch: Some(member.batcher()) };
    let log = run_episode_with(&ctx, nets, &mut ctl, ep, Method::Vfnav, &opts, env_seed).unwrap();
    assert_eq!(log.record, all.per_episode[4]);
    let (passes, rows) = batcher.counts();
    assert_eq!(rows[1], passes[1], "alone, one policy row per pass");
    // A pass that fails (here: two of the policy's six inputs) answers with its error, and the
    // batcher goes on serving.
    let bad: Vec<Tensor> =
        (0..2).map(|_| Tensor::zeros([1, 3], (tch::Kind::Float, tch::Device::Cpu))).collect();
    assert!(batcher.call(Net::Policy, bad).is_err());
    let good = blank_step(2.0, 0.5);
    assert_eq!(batcher.call(Net::Policy, good).unwrap().size(), vec![1, master.config().packed_width()]);
    assert!(rows[0] > 0 && rows[1] >= log.record.steps / 2, "{rows:?}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let plans = plan(dir.path());
    // A models folder without models.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = eval(&job(&plans, &empty, dir.path().join("x.json"), Method::Vfnav, None)).unwrap_err();
    assert!(format!("{e:#}").contains("lacks image_encoder.pt"), "{e:#}");
    assert!(!dir.path().join("x.json").exists());
    // A corrupt results file to merge.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"method\": ").unwrap();
    let e = merge(&[bad], &dir.path().join("m.json")).unwrap_err();
    assert!(format!("{e:#}").contains("not a results file"), "{e:#}");
    assert!(!dir.path().join("m.json").exists());
    // A plan with one room: no navigation episode (start and goal in different rooms).
    let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
    let one = FloorPlan {
        name: "one-room".into(),
        walls: vec![
            w([0.0, 0.0], [4.0, 0.0]),
            w([4.0, 0.0], [4.0, 4.0]),
            w([4.0, 4.0], [0.0, 4.0]),
            w([0.0, 4.0], [0.0, 0.0]),
        ],
        doors: vec![],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    };
    let d = dir.path().join("one");
    std::fs::create_dir_all(&d).unwrap();
    one.write(d.join("one.json")).unwrap();
    let m = models();
    let e = eval(&job(&d, &m, dir.path().join("y.json"), Method::DdppoGt, None)).unwrap_err();
    assert!(format!("{e:#}").contains("cannot sample"), "{e:#}");
    assert!(!dir.path().join("y.json").exists());
    // No plans at all.
    let e = eval(&job(&dir.path().join("nowhere"), &m, dir.path().join("z.json"), Method::Vfnav, None))
        .unwrap_err();
    assert!(format!("{e:#}").contains("no such plan"), "{e:#}");
}

#[test]
fn localization_methods_in_one_pass_equal_their_own_runs() {
    use vfnav_eval::{LocJob, LocMethod, loc_eval};
    let dir = tempfile::tempdir().unwrap();
    let plans = plan(dir.path());
    let loc_job = |methods: Vec<LocMethod>, out: PathBuf| LocJob {
        plans: vec![plans.clone()],
        methods,
        per_plan: 2,
        seed: 4,
        out,
        models: repo().join("fixtures/models"),
        params: vfnav_cann::LocalizerParams::default(),
        init: Init::Known,
    };
    let all = [LocMethod::Cann, LocMethod::Matching, LocMethod::Odometry];
    let together = loc_eval(&loc_job(all.to_vec(), dir.path().join("loc-{method}.json"))).unwrap();
    assert_eq!(together.len(), 3);
    for (m, t) in all.iter().zip(&together) {
        let name = m.mode().name();
        let alone = loc_eval(&loc_job(vec![*m], dir.path().join(format!("alone-{name}.json")))).unwrap();
        assert_eq!(alone, vec![t.clone()], "{name}");
        assert!(t.steps > 0 && t.localization.is_some(), "{name}");
        let written = std::fs::read(dir.path().join(format!("loc-{name}.json"))).unwrap();
        assert_eq!(written, std::fs::read(dir.path().join(format!("alone-{name}.json"))).unwrap(), "{name}");
    }
    // The methods see different things on the same trajectories.
    assert_eq!(together[0].distance_m, together[2].distance_m);
    assert_ne!(together[0].localization, together[2].localization);
    // Several methods need {method} in the output path; a method twice is refused.
    let e = loc_eval(&loc_job(all.to_vec(), dir.path().join("one.json"))).unwrap_err();
    assert!(format!("{e:#}").contains("{method}"), "{e:#}");
    let e = loc_eval(&loc_job(vec![LocMethod::Cann, LocMethod::Cann], dir.path().join("l-{method}.json")))
        .unwrap_err();
    assert!(format!("{e:#}").contains("given twice"), "{e:#}");
    assert!(!dir.path().join("one.json").exists() && !dir.path().join("l-cann.json").exists());
}

#[test]
fn grid_planners_run_the_policy_once_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let m = models();
    let plans = plan(dir.path());
    let p = vfnav_floorplan::FloorPlan::read(plans.join("r2v-test.json")).unwrap();
    let paths = ModelPaths::new(&m).unwrap();
    let enc = paths.encoders().unwrap();
    let ctx = PlanContext::new(&p, 3, Some(&enc), None).unwrap();
    let opts = EpisodeOptions::default();
    let mut passes = 0;
    for method in [Method::Astar, Method::DstarLite] {
        for k in 0..3 {
            let ep =
                vfnav_sim::sample_episode(&ctx.world, 3, k, &vfnav_sim::EpisodeParams::evaluation()).unwrap();
            let env_seed = vfnav_eval::episode_env_seed(&p.name, 3, k);
            let mut ctl = paths.controller().unwrap();
            let log = run_episode(&ctx, Some(&enc), &mut ctl, ep, method, &opts, env_seed).unwrap();
            // The smoke policy stops often; at a look-ahead point that used to cost a second
            // pass on the same observation (its recurrent state moved twice in one step).
            assert!(
                log.policy_calls <= log.record.steps,
                "{method:?} episode {k}: {} passes in {} steps",
                log.policy_calls,
                log.record.steps
            );
            passes += log.policy_calls;
        }
    }
    assert!(passes > 0);
}

#[test]
fn a_door_shut_at_run_time_is_one_of_the_path_and_episodes_without_a_way_count_apart() {
    let dir = tempfile::tempdir().unwrap();
    let m = models();
    let plans = plan(dir.path());
    let mut j = job(&plans, &m, dir.path().join("shut.json"), Method::Vfnav, None);
    j.shut_door = true;
    j.episodes_per_plan = 3;
    let r = eval(&j).unwrap();
    let opts = &r.provenance.as_ref().unwrap().options;
    assert_eq!(opts["shut_door"], true, "{opts}");
    let no_way = r.no_way.map_or(0, |n| n.episodes);
    assert_eq!(r.episodes + no_way, 3);
    // Each episode again: the door shut is on its plan path, and "reachable" is the shut world's.
    let plan = FloorPlan::read(plans.join("r2v-test.json")).unwrap();
    let ctx = PlanContext::new(&plan, j.seed, None, None).unwrap();
    for rec in &r.per_episode {
        let ep = vfnav_sim::sample_episode(
            &ctx.world,
            j.seed,
            rec.episode,
            &vfnav_sim::EpisodeParams::evaluation(),
        )
        .unwrap();
        let start = [ep.start.x, ep.start.y];
        let path = ctx.map.topo().door_path(start, ep.goal).unwrap();
        let d = rec.shut_door.expect("every episode crosses a door (different rooms)");
        assert!(path.doors.contains(&d), "door {d} is not on {:?}", path.doors);
        let shut = ctx.world.with_doors_shut(&[d]).unwrap();
        assert_eq!(rec.reachable, shut.distance_field(ep.goal).unwrap().at(start).is_finite());
        // Without a way, success is the report.
        if !rec.reachable {
            assert_eq!(rec.success, rec.reported_no_way);
        }
    }
    // The same run without it: no door shut, no field written.
    let plain = eval(&job(&plans, &m, dir.path().join("plain.json"), Method::Vfnav, None)).unwrap();
    assert!(plain.per_episode.iter().all(|e| e.shut_door.is_none() && e.reachable));
    let text = std::fs::read_to_string(dir.path().join("plain.json")).unwrap();
    assert!(!text.contains("shut_door") && !text.contains("reachable"));
}

/// `vfnav navigate` of evaluation episode `episode` of the test plan (written into `dir`) with
/// `max_steps`, into `dir/nav`; and the plan's world.
fn navigate_job(dir: &Path, episode: u64, max_steps: usize) -> (vfnav_eval::NavigateJob, vfnav_sim::World) {
    let plan_file = plan(dir).join("r2v-test.json");
    let world = vfnav_sim::World::furnished(&FloorPlan::read(&plan_file).unwrap(), 0).unwrap();
    let ep = vfnav_sim::sample_episode(&world, 0, episode, &vfnav_sim::EpisodeParams::evaluation()).unwrap();
    let job = vfnav_eval::NavigateJob {
        plan: Some(plan_file),
        scene: None,
        from: ep.start,
        to: ep.goal,
        method: Method::Vfnav,
        init: Init::Known,
        models: models(),
        seed: 0,
        max_steps,
        max_steps_per_m: None,
        config: RunConfig::default(),
        out: dir.join("nav"),
    };
    (job, world)
}

#[test]
fn navigate_runs_one_episode_between_chosen_points_and_refuses_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (job, world) = navigate_job(dir.path(), 0, 30);
    let out = job.out.clone();
    let done = vfnav_eval::navigate(&job).unwrap();
    assert!(done.record.steps >= 1 && done.record.steps <= 30, "{:?}", done.record);
    let csv = std::fs::read_to_string(out.join("steps.csv")).unwrap();
    assert!(csv.starts_with("step,truth_x") && csv.lines().count() >= 2);
    let png = std::fs::read(out.join("trajectory.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let res: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(res["per_episode"].as_array().map(Vec::len), Some(1));
    assert_eq!(res["provenance"]["options"]["max_steps"], 30);
    // A start inside a wall, a goal outside the building, and no plan at all are refused by name.
    let wall = &world.building().plan().walls[0];
    let in_wall = vfnav_sim::Pose { x: wall.a[0], y: wall.a[1], yaw: 0.0 };
    let e = vfnav_eval::navigate(&vfnav_eval::NavigateJob { from: in_wall, ..job.clone() }).unwrap_err();
    assert!(format!("{e:#}").contains("--from"), "{e:#}");
    let e = vfnav_eval::navigate(&vfnav_eval::NavigateJob { to: [-50.0, -50.0], ..job.clone() }).unwrap_err();
    assert!(format!("{e:#}").contains("--to") && format!("{e:#}").contains("not inside a room"), "{e:#}");
    let e = vfnav_eval::navigate(&vfnav_eval::NavigateJob { plan: None, ..job }).unwrap_err();
    assert!(format!("{e:#}").contains("--plan"), "{e:#}");
}

#[test]
fn loc_eval_resumes_to_the_byte_and_refuses_another_configuration() {
    use vfnav_eval::{LocJob, LocMethod, loc_eval};
    let dir = tempfile::tempdir().unwrap();
    let plans = plan(dir.path());
    let job = |out: PathBuf, seed: u64| LocJob {
        plans: vec![plans.clone()],
        methods: vec![LocMethod::Cann, LocMethod::Odometry],
        per_plan: 3,
        seed,
        out,
        models: repo().join("fixtures/models"),
        params: vfnav_cann::LocalizerParams::default(),
        init: Init::Known,
    };
    let d = dir.path();
    loc_eval(&job(d.join("whole-{method}.json"), 4)).unwrap();
    assert!(!d.join("whole-cann.json.partial.jsonl").exists(), "the partial file is removed at the end");
    // A run that fails at its very end (its second output is a folder) keeps its partial file.
    std::fs::create_dir_all(d.join("part-odometry.json")).unwrap();
    assert!(loc_eval(&job(d.join("part-{method}.json"), 4)).is_err());
    std::fs::remove_dir(d.join("part-odometry.json")).unwrap();
    std::fs::remove_file(d.join("part-cann.json")).unwrap();
    let partial = d.join("part-cann.json.partial.jsonl");
    let text = std::fs::read_to_string(&partial).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "a header and three trajectories");
    // As an interruption leaves it: the header, one trajectory and half of the next line.
    std::fs::write(&partial, format!("{}\n{}\n{}", lines[0], lines[2], &lines[3][..lines[3].len() / 2]))
        .unwrap();
    // Another configuration is refused, naming what differs, and writes nothing.
    let e = loc_eval(&job(d.join("part-{method}.json"), 5)).unwrap_err();
    let msg = format!("{e:#}");
    assert!(msg.contains("`seed`") && msg.contains("another configuration"), "{msg}");
    assert!(!d.join("part-cann.json").exists());
    // The same one resumes, and gives the uninterrupted run's files to the byte.
    loc_eval(&job(d.join("part-{method}.json"), 4)).unwrap();
    for m in ["cann", "odometry"] {
        assert_eq!(
            std::fs::read(d.join(format!("part-{m}.json"))).unwrap(),
            std::fs::read(d.join(format!("whole-{m}.json"))).unwrap(),
            "{m}"
        );
    }
    assert!(!partial.exists());
}

/// Chromium, as `cargo xtask test` installs it (`$VFNAV_CHROMIUM` or `chromium` on `PATH`).
fn chromium() -> PathBuf {
    let exe = std::env::var_os("VFNAV_CHROMIUM").map_or_else(|| PathBuf::from("chromium"), PathBuf::from);
    let ok = std::process::Command::new(&exe).arg("--version").output().is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "no Chromium at {}: `cargo xtask test` installs it (Debian's chromium), or set VFNAV_CHROMIUM",
        exe.display()
    );
    exe
}

/// Chromium headless on `url` with `args` (a fresh profile, no network chatter).
fn headless(url: &str, args: &[&str], profile: &Path) -> std::process::Output {
    let mut cmd = std::process::Command::new(chromium());
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ]);
    cmd.arg(format!("--user-data-dir={}", profile.display()));
    cmd.args(args).arg(url);
    cmd.output().unwrap()
}

#[test]
fn the_replay_page_opens_in_chromium_draws_each_step_and_shows_the_episode() {
    use vfnav_eval::replay::{Replay, page};
    let dir = tempfile::tempdir().unwrap();
    let (job, _) = navigate_job(dir.path(), 1, 40);
    let out = job.out.clone();
    let done = vfnav_eval::navigate(&job).unwrap();
    // The record: one row per state (start and after each action), every row but the last with
    // its action and short-term goal, pictures and both heat maps on each.
    let r = Replay::read(&out.join("replay.json")).unwrap();
    assert_eq!(r.steps.len() as u64, done.record.steps + 1);
    let heat = r.heat.unwrap();
    for (k, s) in r.steps.iter().enumerate() {
        let last = k + 1 == r.steps.len();
        assert_eq!(s.action.is_none(), last, "step {k}");
        assert_eq!(s.target.is_none(), last, "step {k}");
        assert!(s.panorama.as_deref().is_some_and(|p| p.starts_with("data:image/png;base64,")));
        assert!(s.forward.is_some());
        for m in [&s.scores, &s.activity] {
            assert_eq!(m.as_ref().unwrap().len(), (heat.nx * heat.ny).div_ceil(3) * 4, "step {k}");
        }
    }
    let csv = std::fs::read_to_string(out.join("steps.csv")).unwrap();
    let row1: Vec<f64> = csv.lines().nth(2).unwrap().split(',').skip(1).map(|v| v.parse().unwrap()).collect();
    assert!((row1[0] - r.steps[1].truth[0]).abs() < 1e-3 && (row1[3] - r.steps[1].est[0]).abs() < 1e-3);

    // The command line: a navigate folder gives its page.
    let html = dir.path().join("episode.html");
    vfnav_eval::replay::write_page(&out, None, &html).unwrap();
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(!text.contains("src=\"http") && !text.contains("href=\"http"), "the page loads nothing");

    // 500 steps (this episode's rows over and over, so with real pictures and heat maps): every
    // step drawn once inside Chromium, each change timed with the layout it forces.
    let mut long = r.clone();
    long.steps = (0..500).map(|k| r.steps[k % r.steps.len()].clone()).collect();
    for s in long.steps.iter_mut().take(499) {
        s.action = s.action.clone().or(Some("forward".into()));
        s.target = s.target.or(Some(r.goal));
    }
    let long_html = dir.path().join("long.html");
    std::fs::write(&long_html, page(&long).unwrap()).unwrap();
    let o = headless(
        &format!("file://{}#selftest", long_html.display()),
        &["--dump-dom", "--virtual-time-budget=60000"],
        &dir.path().join("profile-a"),
    );
    let dom = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(dom.contains("data-status=\"ok\""), "the page did not finish: {dom:.2000}\n{stderr:.2000}");
    assert!(!stderr.contains("Uncaught") && !stderr.contains("CONSOLE("), "console messages: {stderr:.3000}");
    let status = dom.split("selftest ok ").nth(1).unwrap_or_else(|| panic!("no selftest line: {dom:.2000}"));
    assert!(status.starts_with("steps=500 "), "{status:.80}");
    let max_ms: f64 = status.split("max_ms=").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(max_ms < 1000.0, "a step change took {max_ms} ms");

    // A screenshot at a middle step (where each part is comes from the page itself, laid out at
    // the same window size): the plan's walls, the estimate's red path and robot, the heat maps'
    // colour ramp and the panorama are all on it.
    let k = r.steps.len() / 2;
    let url = format!("file://{}#step={k}", html.display());
    let o = headless(&url, &["--dump-dom", "--window-size=1280,1000"], &dir.path().join("profile-b"));
    let dom = String::from_utf8_lossy(&o.stdout);
    let shown = dom.split("shown ").nth(1).unwrap_or_else(|| panic!("no layout line: {dom:.2000}"));
    assert!(shown.starts_with(&format!("step={k} ")), "{shown:.80}");
    let rect = |name: &str| -> [u32; 4] {
        let v = shown.split(&format!("{name}=")).nth(1).unwrap().split([' ', '<']).next().unwrap();
        let n: Vec<u32> = v.split(',').map(|x| x.parse().unwrap()).collect();
        [n[0], n[1], n[2], n[3]]
    };
    let shot = dir.path().join("shot.png");
    let o = headless(
        &url,
        &[&format!("--screenshot={}", shot.display()), "--window-size=1280,1000"],
        &dir.path().join("profile-c"),
    );
    assert!(shot.exists(), "no screenshot: {}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).unwrap().to_rgb8();
    let pixels = |r: [u32; 4]| -> Vec<[u8; 3]> {
        (r[1]..(r[1] + r[3]).min(img.height()))
            .flat_map(|y| (r[0]..(r[0] + r[2]).min(img.width())).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y).0)
            .collect()
    };
    let near = |c: [u8; 3], t: [u8; 3], d: i32| {
        c.iter().zip(t).all(|(a, b)| (i32::from(*a) - i32::from(b)).abs() <= d)
    };
    let plan_px = pixels(rect("plan"));
    let walls = plan_px.iter().filter(|c| near(**c, [0x22, 0x22, 0x22], 6)).count();
    let red = plan_px.iter().filter(|c| near(**c, [0xd0, 0x1c, 0x1c], 30)).count();
    assert!(walls > 1000, "{walls} wall pixels");
    assert!(red > 20, "{red} pixels of the estimate");
    for name in ["scores", "activity"] {
        let px = pixels(rect(name));
        let dark = px.iter().filter(|c| near(**c, [13, 8, 135], 25) || near(**c, [84, 2, 163], 25)).count();
        let bright =
            px.iter().filter(|c| near(**c, [253, 231, 37], 40) || near(**c, [122, 209, 81], 40)).count();
        assert!(dark > 500 && bright > 4, "{name}: {dark} dark, {bright} bright pixels");
    }
    let colours: std::collections::BTreeSet<[u8; 3]> = pixels(rect("pano")).into_iter().collect();
    assert!(colours.len() > 100, "{} colours in the panorama", colours.len());
}
