//! The policy network, PPO and export, end to end on small problems.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::nn::OptimizerConfig;
use tch::{Device, Kind, Tensor, nn};
use vfnav_core::{ControlInput, Controller, PolarGoal};
use vfnav_policy::actions::sample;
use vfnav_policy::aux::AuxParams;
use vfnav_policy::net::{PolicyConfig, PolicyNet, START_TOKEN};
use vfnav_policy::ppo::PpoParams;
use vfnav_policy::train::{Rollout, TrainConfig, Trainer, ppo_lr, ppo_update};
use vfnav_policy::{TorchController, export::export_policy};

fn tiny() -> PolicyConfig {
    PolicyConfig {
        image_size: 8,
        stem_stride: 1,
        channels: vec![4, 4],
        visual_dim: 8,
        goal_dim: 8,
        action_dim: 8,
        hidden: 16,
        groups: 2,
    }
}

#[test]
fn lstm_state_resets_at_episode_boundaries() {
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &tiny());
    let images = Tensor::rand([3, 2, 3, 8, 8], (Kind::Float, Device::Cpu)) * 255.0;
    let goals = Tensor::rand([3, 2, 3], (Kind::Float, Device::Cpu));
    let prev = Tensor::from_slice(&[START_TOKEN, START_TOKEN, 1, 2, 3, 1]).view([3, 2]);
    // Environment 0 starts a new episode at t = 2; environment 1 does not.
    let masks = Tensor::from_slice(&[0.0f32, 0.0, 1.0, 1.0, 0.0, 1.0]).view([3, 2]);
    let (logits, _) = net.sequence(&images, &goals, &prev, &masks, &net.zero_state(2));
    // Env 0 at t = 2 equals a fresh run of that single step.
    let (fresh, _, _) = net.step(
        &images.get(2),
        &goals.get(2),
        &prev.get(2),
        &Tensor::zeros([2], (Kind::Float, Device::Cpu)),
        &net.zero_state(2),
    );
    let d0 = (logits.get(2).get(0) - fresh.get(0)).abs().max().double_value(&[]);
    assert!(d0 < 1e-6, "reset state: {d0}");
    // Env 1 at t = 2 remembers: it differs from the fresh run.
    let d1 = (logits.get(2).get(1) - fresh.get(1)).abs().max().double_value(&[]);
    assert!(d1 > 1e-7, "kept state must matter: {d1}");
}

/// A bandit through the real update path: the goal's bearing says which of FORWARD / LEFT / RIGHT
/// pays 1; every step is a one-step episode.
#[test]
fn ppo_solves_a_bandit() {
    tch::manual_seed(1);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &tiny());
    let mut opt = nn::Adam::default().build(&vs, 3e-3).unwrap();
    let p = PpoParams { epochs: 4, minibatches: 2, ..PpoParams::default() };
    let (t, n) = (4usize, 16usize);
    let bearing = [0.0f32, std::f32::consts::FRAC_PI_2, -std::f32::consts::FRAC_PI_2];
    let mut accuracy = 0.0;
    for update in 0..300 {
        let mut ro = Rollout {
            t,
            n,
            images: Tensor::zeros([t as i64, n as i64, 3, 8, 8], (Kind::Float, Device::Cpu)),
            goals: vec![],
            prev_actions: vec![START_TOKEN; t * n],
            masks: vec![0.0; t * n],
            actions: vec![],
            log_probs: vec![],
            values: vec![],
            rewards: vec![],
            not_done: vec![0.0; t * n],
            last_values: vec![0.0; n],
            labels: vec![0; t * n],
            aux: vec![],
            init_state: net.zero_state(n as i64),
        };
        let mut correct = 0;
        for _ in 0..t {
            let targets: Vec<usize> = (0..n).map(|_| rand::Rng::random_range(&mut rng, 0..3)).collect();
            let goals: Vec<f32> =
                targets.iter().flat_map(|&k| [1.0, bearing[k].cos(), bearing[k].sin()]).collect();
            let (logits, values, _) = tch::no_grad(|| {
                net.step(
                    &Tensor::zeros([n as i64, 3, 8, 8], (Kind::Float, Device::Cpu)),
                    &Tensor::from_slice(&goals).view([n as i64, 3]),
                    &Tensor::from_slice(&vec![START_TOKEN; n]),
                    &Tensor::zeros([n as i64], (Kind::Float, Device::Cpu)),
                    &net.zero_state(n as i64),
                )
            });
            let logits: Vec<f32> = Vec::<f32>::try_from(logits.flatten(0, -1)).unwrap();
            let values: Vec<f32> = Vec::<f32>::try_from(values).unwrap();
            for e in 0..n {
                let row = &logits[e * 4..e * 4 + 4];
                let (a, lp) = sample(row, &mut rng);
                let greedy = (0..4).max_by(|&x, &y| row[x].total_cmp(&row[y])).unwrap();
                correct += usize::from(greedy == targets[e] + 1);
                ro.actions.push(a as i64);
                ro.log_probs.push(lp);
                ro.rewards.push(if a == targets[e] + 1 { 1.0 } else { 0.0 });
            }
            ro.goals.extend(goals);
            ro.values.extend(values);
        }
        accuracy = correct as f64 / (t * n) as f64;
        if accuracy > 0.95 {
            eprintln!("solved after {update} updates");
            break;
        }
        ppo_update(&net, &mut opt, &ro, &p, false, None, &mut rng, Device::Cpu);
    }
    assert!(accuracy > 0.95, "greedy accuracy {accuracy}");
}

#[test]
fn torchscript_export_equals_the_training_network() {
    tch::manual_seed(2);
    let cfg = tiny();
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.pt");
    export_policy(&vs, &cfg, &path, serde_json::json!({})).unwrap();
    let ctl = TorchController::load(&path).unwrap();
    let mut image = vfnav_sim::Image::new(8, 8);
    for (k, b) in image.data.iter_mut().enumerate() {
        *b = (k * 37 % 251) as u8;
    }
    let goal = PolarGoal { rho_m: 2.5, phi_rad: 0.7 };
    let (logits, value) = ctl.peek(&ControlInput { image: &image, goal }).unwrap();
    let img_t = vfnav_policy::images_to_tensor(&[&image]).unwrap();
    let (want_l, want_v, _) = net.step(
        &img_t,
        &Tensor::from_slice(&goal.features()).view([1, 3]),
        &Tensor::from_slice(&[START_TOKEN]),
        &Tensor::zeros([1], (Kind::Float, Device::Cpu)),
        &net.zero_state(1),
    );
    let want_l: Vec<f32> = Vec::<f32>::try_from(want_l.flatten(0, -1)).unwrap();
    for k in 0..4 {
        assert!((logits[k] - want_l[k]).abs() < 1e-5, "logit {k}: {} vs {}", logits[k], want_l[k]);
    }
    assert!((value - want_v.double_value(&[0]) as f32).abs() < 1e-5);
    // Greedy by default: the most likely action.
    let mut ctl = ctl;
    let input = ControlInput { image: &image, goal };
    let best = (0..4).max_by(|&a, &b| logits[a].total_cmp(&logits[b])).unwrap();
    ctl.reset();
    assert_eq!((ctl.act(&input).unwrap() as usize), best);
    // Sampling: the first action's frequencies follow the softmax, and a seed replays an episode.
    let z: f32 = logits.iter().map(|l| l.exp()).sum();
    let mut counts = [0usize; 4];
    let draws = 2000;
    for seed in 0..draws {
        ctl.reset();
        ctl.sample_actions(seed);
        counts[ctl.act(&input).unwrap() as usize] += 1;
    }
    for k in 0..4 {
        let (got, want) = (counts[k] as f32 / draws as f32, logits[k].exp() / z);
        assert!((got - want).abs() < 0.04, "action {k}: sampled {got}, softmax {want}");
    }
    let mut run = |seed| {
        ctl.reset();
        ctl.sample_actions(seed);
        (0..20).map(|_| ctl.act(&input).unwrap() as usize).collect::<Vec<_>>()
    };
    assert_eq!(run(7), run(7));
    ctl.greedy_actions();
    ctl.reset();
    assert_eq!((ctl.act(&input).unwrap() as usize), best);
    // A corrupt model file is refused with its name.
    std::fs::write(&path, b"not a model").unwrap();
    let e = TorchController::load(&path).unwrap_err().to_string();
    assert!(e.contains("policy.pt"), "{e}");
    let e = TorchController::load(&dir.path().join("missing.pt")).unwrap_err().to_string();
    assert!(e.contains("missing.pt") && e.contains("not found"), "{e}");
}

#[test]
fn trainer_smoke_run_checkpoints_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = TrainConfig::smoke();
    let mut t = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    let mut points = 0;
    t.run(dir.path(), 1, &mut |_, _| points += 1).unwrap();
    assert!(points >= 4, "{points} learning-curve points");
    // The auxiliary task is on by default, from the start.
    assert_eq!(t.progress.aux_since, Some(0));
    assert!(dir.path().join("policy.ot").exists());
    let done = t.progress.clone();
    assert!(done.bc_steps >= cfg.bc_steps && done.ppo_steps >= cfg.ppo_steps);
    // Resuming a finished run does nothing more.
    let mut again = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    assert_eq!(again.progress, done);
    let mut more = 0;
    again.run(dir.path(), 1, &mut |_, _| more += 1).unwrap();
    assert_eq!(more, 0);
    let e = again.evaluate(2).unwrap();
    assert_eq!(e.episodes, 2);

    // A run cut off after the first DART pass (as its checkpoint then reads) resumes with the
    // second pass, not from scratch.
    let path = dir.path().join("progress.json");
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let dart_points = done.log.iter().filter(|p| p.phase.starts_with("dart-epoch-")).count();
    assert_eq!(dart_points, cfg.dart_epochs);
    let first: Vec<_> = done.log.iter().take(1).cloned().collect();
    doc["progress"]["dart_done"] = false.into();
    doc["progress"]["dart_epochs_done"] = 1.into();
    doc["progress"]["bc_steps"] = 0.into();
    doc["progress"]["ppo_steps"] = 0.into();
    doc["progress"]["ppo_updates"] = 0.into();
    doc["progress"]["log"] = serde_json::to_value(&first).unwrap();
    std::fs::write(&path, doc.to_string()).unwrap();
    let mut cut = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    assert_eq!(cut.progress.dart_epochs_done, 1);
    let mut phases = Vec::new();
    cut.run(dir.path(), 1, &mut |p, _| phases.push(p.phase.clone())).unwrap();
    assert_eq!(phases.first().map(String::as_str), Some("dart-epoch-1"), "{phases:?}");
    assert_eq!(phases.iter().filter(|p| p.starts_with("dart-epoch-")).count(), 1, "{phases:?}");
    assert!(cut.progress.dart_done && cut.progress.ppo_steps >= cfg.ppo_steps);
}

#[test]
fn a_checkpoint_of_another_configuration_is_refused_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = TrainConfig { dart_rollouts: 0, ..TrainConfig::smoke() };
    let mut t = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    t.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    let progress = std::fs::read(dir.path().join("progress.json")).unwrap();
    let weights = std::fs::read(dir.path().join("policy.ot")).unwrap();
    // Another seed and another width: not the same run, so not resumed, and not started over
    // on top of it either.
    let mut other = TrainConfig { seed: cfg.seed + 1, ..cfg.clone() };
    other.policy.hidden += 8;
    let e = Trainer::resume_or_new(other, dir.path()).expect_err("another configuration resumed").to_string();
    assert!(e.contains("progress.json") && e.contains("another configuration"), "{e}");
    assert!(e.contains("seed") && e.contains("policy.hidden") && !e.contains("ppo_steps"), "{e}");
    assert_eq!(std::fs::read(dir.path().join("progress.json")).unwrap(), progress);
    assert_eq!(std::fs::read(dir.path().join("policy.ot")).unwrap(), weights);
    // What may change for a continuation still resumes.
    let mut longer = TrainConfig {
        ppo_steps: cfg.ppo_steps + 64,
        lr_final: Some(0.0),
        door_goals: 0.5,
        envs: cfg.envs * 2,
        ..cfg.clone()
    };
    longer.ppo.lr /= 2.0;
    let mut more = Trainer::resume_or_new(longer.clone(), dir.path()).unwrap();
    assert_eq!(more.progress, t.progress);
    // ... and trains on with the new batch: 64 more steps are two updates of 4 × 8.
    let (before, mut lrs) = (more.progress.ppo_steps, Vec::new());
    more.run(dir.path(), 1, &mut |p, _| lrs.push(p.lr)).unwrap();
    assert_eq!(lrs.len(), 64 / (longer.envs * longer.rollout), "{lrs:?}");
    assert_eq!(more.progress.ppo_steps - before, (longer.envs * longer.rollout * lrs.len()) as u64);
    assert_eq!(lrs.first().copied().flatten(), Some(longer.ppo.lr), "{lrs:?}");
    assert!(!dir.path().join("progress.json.tmp").exists());
    // A checkpoint whose configuration cannot be read is an error too, not a fresh start.
    let mut doc: serde_json::Value = serde_json::from_slice(&progress).unwrap();
    doc["config"] = serde_json::json!({ "envs": "eight" });
    std::fs::write(dir.path().join("progress.json"), doc.to_string()).unwrap();
    let e =
        Trainer::resume_or_new(cfg, dir.path()).expect_err("unreadable configuration resumed").to_string();
    assert!(e.contains("corrupt checkpoint"), "{e}");
}

#[test]
fn a_run_widened_to_a_bigger_lstm_acts_as_before_and_trains_on_from_its_step_counts() {
    let (src, dst) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let cfg = TrainConfig { dart_rollouts: 0, ..TrainConfig::smoke() };
    let mut t = Trainer::resume_or_new(cfg.clone(), src.path()).unwrap();
    t.run(src.path(), 1, &mut |_, _| {}).unwrap();
    let before = t.evaluate(8).unwrap();
    let kept = (
        std::fs::read(src.path().join("progress.json")).unwrap(),
        std::fs::read(src.path().join("policy.ot")).unwrap(),
    );

    let mut wide = TrainConfig { ppo_steps: cfg.ppo_steps + 64, ..cfg.clone() };
    wide.policy.hidden = cfg.policy.hidden * 2;
    let mut w = Trainer::widen_from(wide.clone(), src.path()).unwrap();
    // The same policy: the same greedy episodes, step for step.
    let after = w.evaluate(8).unwrap();
    assert_eq!(after.outcomes, before.outcomes);
    assert_eq!(w.progress.ppo_steps, t.progress.ppo_steps);
    assert_eq!(w.progress.widened, vec![(t.progress.ppo_steps, cfg.policy.hidden)]);
    // It trains on into its own folder; the narrow run's checkpoint is untouched.
    let steps = w.progress.ppo_steps;
    w.run(dst.path(), 1, &mut |_, _| {}).unwrap();
    assert_eq!(w.progress.ppo_steps, steps + 64);
    assert_eq!(std::fs::read(src.path().join("progress.json")).unwrap(), kept.0);
    assert_eq!(std::fs::read(src.path().join("policy.ot")).unwrap(), kept.1);
    // The widened run resumes as any run does.
    let again = Trainer::resume_or_new(wide.clone(), dst.path()).unwrap();
    assert_eq!(again.progress, w.progress);
    assert_eq!(again.net().config().hidden, wide.policy.hidden);

    // Narrowing, or widening into another configuration, is refused with the reason.
    let mut narrow = cfg.clone();
    narrow.policy.hidden = cfg.policy.hidden / 2;
    let e = Trainer::widen_from(narrow, src.path()).expect_err("narrowed").to_string();
    assert!(e.contains("can only be widened"), "{e}");
    let other = TrainConfig { seed: cfg.seed + 1, ..wide };
    let e = Trainer::widen_from(other, src.path()).expect_err("another run widened").to_string();
    assert!(e.contains("seed") && !e.contains("policy.hidden"), "{e}");
    let e = Trainer::widen_from(cfg, dst.path().join("nothing").as_path())
        .expect_err("no checkpoint")
        .to_string();
    assert!(e.contains("progress.json"), "{e}");
}

#[test]
fn a_run_without_the_auxiliary_task_continues_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let off = TrainConfig { aux: AuxParams::off(), dart_rollouts: 0, ..TrainConfig::smoke() };
    let mut t = Trainer::resume_or_new(off.clone(), dir.path()).unwrap();
    t.run(dir.path(), 1, &mut |p, _| assert_eq!(p.update.aux, 0.0)).unwrap();
    assert_eq!(t.progress.aux_since, None);
    assert!(!t.var_store().variables().keys().any(|k| k.starts_with("aux")));
    let actor = t.var_store().variables()["actor.weight"].copy();
    let done = t.progress.clone();

    // The same run, longer, with the task on: resumed (weights and progress kept), a fresh head.
    let on = TrainConfig { aux: AuxParams::default(), ppo_steps: off.ppo_steps + 32, ..off.clone() };
    let mut more = Trainer::resume_or_new(on.clone(), dir.path()).unwrap();
    assert_eq!(more.progress, done);
    assert!(more.var_store().variables()["actor.weight"].allclose(&actor, 0.0, 0.0, false));
    assert!(more.var_store().variables().keys().any(|k| k.starts_with("aux")));
    let mut aux = Vec::new();
    more.run(dir.path(), 1, &mut |p, _| aux.push(p.update.aux)).unwrap();
    // The progress says from which step on the task was trained.
    assert_eq!(more.progress.aux_since, Some(done.bc_steps + done.ppo_steps));
    assert_eq!(aux.len(), 2, "{aux:?}");
    assert!(aux.iter().all(|a| a.is_finite() && *a > 0.0), "{aux:?}");
    // Its checkpoint now holds the head, and says so.
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("progress.json")).unwrap()).unwrap();
    assert_eq!(doc["config"]["aux"]["bearings"], 16);
    let again = Trainer::resume_or_new(on, dir.path()).unwrap();
    assert_eq!(again.progress.ppo_steps, more.progress.ppo_steps);
}

#[test]
fn a_sequence_equals_its_steps_one_by_one() {
    tch::manual_seed(1);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &tiny());
    let (t, b) = (12i64, 3i64);
    let images = Tensor::rand([t, b, 3, 8, 8], (Kind::Float, Device::Cpu)) * 255.0;
    let goals = Tensor::rand([t, b, 3], (Kind::Float, Device::Cpu));
    let prev = Tensor::randint(5, [t, b], (Kind::Int64, Device::Cpu));
    // Episode starts at different times in different environments, and none in the last one.
    let mut m = vec![1.0f32; (t * b) as usize];
    for (k, e) in [(0, 0), (3, 0), (4, 1), (9, 1), (9, 0)] {
        m[k * b as usize + e] = 0.0;
    }
    let masks = Tensor::from_slice(&m).view([t, b]);
    let state = (
        Tensor::randn([2, b, 16], (Kind::Float, Device::Cpu)),
        Tensor::randn([2, b, 16], (Kind::Float, Device::Cpu)),
    );
    let (logits, values) = net.sequence(&images, &goals, &prev, &masks, &state);
    let mut s = (state.0.shallow_clone(), state.1.shallow_clone());
    for k in 0..t {
        let (l, v, next) = net.step(&images.get(k), &goals.get(k), &prev.get(k), &masks.get(k), &s);
        s = next;
        let dl = (logits.get(k) - l).abs().max().double_value(&[]);
        let dv = (values.get(k) - v).abs().max().double_value(&[]);
        assert!(dl < 1e-5 && dv < 1e-5, "step {k}: logits {dl}, values {dv}");
    }
}

#[test]
fn acting_among_moving_actions_never_stops() {
    // A policy that wants to stop: STOP's bias dominates, LEFT comes second.
    let (cfg, vs, _net) = biased_net(3, [20.0, 0.0, 10.0, 0.0]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.pt");
    export_policy(&vs, &cfg.policy, &path, serde_json::json!({})).unwrap();
    let mut ctl = TorchController::load(&path).unwrap();
    let image = vfnav_sim::Image::new(8, 8);
    let input = ControlInput { image: &image, goal: PolarGoal { rho_m: 1.0, phi_rad: 0.3 } };
    assert_eq!(ctl.act(&input).unwrap(), vfnav_sim::Action::Stop);
    ctl.reset();
    assert_eq!(ctl.act_moving(&input).unwrap(), vfnav_sim::Action::Left);
    ctl.sample_actions(0);
    let mut counts = [0usize; 4];
    for _ in 0..500 {
        ctl.reset();
        counts[ctl.act_moving(&input).unwrap() as usize] += 1;
    }
    assert_eq!(counts[0], 0, "{counts:?}");
    assert!(counts[2] > 450, "LEFT is e^10 times as likely as the others: {counts:?}");
}

/// The committed checkpoint is the committed model's: training resumed from it continues the run
/// that made `policy.pt` (issue 7: "commits `fixtures/models/policy.pt`", resumable).
#[test]
fn the_committed_checkpoint_holds_the_committed_models_weights() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("policy_report.json")).unwrap()).unwrap();
    let cfg: TrainConfig = serde_json::from_value(report["config"].clone()).unwrap();
    let ckpt = dir.join("policy.pt.ckpt");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("progress.json")).unwrap()).unwrap();
    assert_eq!(doc["progress"]["ppo_steps"], report["ppo_env_steps"], "checkpoint and report disagree");
    let mut vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    // Every variable of the network must be there (the training-only auxiliary head is not part
    // of it: a checkpoint without one, like the one once rebuilt from policy.pt, resumes with a
    // fresh head).
    let missing = vs.load_partial(ckpt.join("policy.ot")).unwrap();
    assert!(missing.is_empty(), "checkpoint lacks {missing:?}");
    let module = tch::CModule::load(dir.join("policy.pt")).unwrap();
    let (s, hid) = (cfg.policy.image_size, cfg.policy.hidden);
    tch::manual_seed(3);
    for k in 0..3i64 {
        let image = Tensor::rand([1, 3, s, s], (Kind::Float, Device::Cpu)) * 255.0;
        let goal = Tensor::from_slice(&[1.0f32 + k as f32, 0.6, 0.8]).view([1, 3]);
        let prev = Tensor::from_slice(&[k % 4]);
        let mask = Tensor::from_slice(&[(k % 2) as f32]);
        let h = Tensor::randn([1, 2 * hid], (Kind::Float, Device::Cpu)) * 0.3;
        let c = Tensor::randn([1, 2 * hid], (Kind::Float, Device::Cpu)) * 0.3;
        let ours = tch::no_grad(|| net.packed_step(&image, &goal, &prev, &mask, &h, &c));
        let theirs = module.forward_ts(&[image, goal, prev, mask, h, c]).unwrap();
        let d = (ours - theirs).abs().max().double_value(&[]);
        assert!(d < 1e-4, "checkpoint and policy.pt differ by {d}");
    }
    // The committed file takes any batch (`vfnav eval --batch`): three rows, each its own.
    let b = 3;
    let image = Tensor::rand([b, 3, s, s], (Kind::Float, Device::Cpu)) * 255.0;
    let goal = Tensor::rand([b, 3], (Kind::Float, Device::Cpu));
    let prev = Tensor::from_slice(&[0i64, 1, 2]);
    let mask = Tensor::ones([b], (Kind::Float, Device::Cpu));
    let h = Tensor::randn([b, 2 * hid], (Kind::Float, Device::Cpu)) * 0.3;
    let c = Tensor::randn([b, 2 * hid], (Kind::Float, Device::Cpu)) * 0.3;
    let batch = module.forward_ts(&[&image, &goal, &prev, &mask, &h, &c].map(|t| t.shallow_clone())).unwrap();
    assert_eq!(batch.size()[0], b);
    for k in 0..b {
        let row = |t: &Tensor| t.narrow(0, k, 1);
        let one =
            module.forward_ts(&[row(&image), row(&goal), row(&prev), row(&mask), row(&h), row(&c)]).unwrap();
        let d = (batch.narrow(0, k, 1) - one).abs().max().double_value(&[]);
        assert!(d < 1e-4, "row {k} of a batch differs from its own pass by {d}");
    }
}

#[test]
fn a_run_continues_with_door_goals_and_says_from_when() {
    let dir = tempfile::tempdir().unwrap();
    let free = TrainConfig { dart_rollouts: 0, ..TrainConfig::smoke() };
    let mut t = Trainer::resume_or_new(free.clone(), dir.path()).unwrap();
    t.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    assert_eq!(t.progress.door_goals_since, None);
    let done = t.progress.clone();

    // The same run, longer, half of its goals at doors: resumed, and the change recorded.
    let doors = TrainConfig { door_goals: 0.5, ppo_steps: free.ppo_steps + 32, ..free.clone() };
    let mut more = Trainer::resume_or_new(doors.clone(), dir.path()).unwrap();
    assert_eq!(more.progress, done);
    more.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    let at = done.bc_steps + done.ppo_steps;
    assert_eq!(more.progress.door_goals_since, Some((at, 0.5)));
    assert!(more.progress.ppo_steps > done.ppo_steps);
    // Resumed again with the same share: the record stands.
    let mut again = Trainer::resume_or_new(doors, dir.path()).unwrap();
    again.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    assert_eq!(again.progress.door_goals_since, Some((at, 0.5)));
    // Door-goal evaluation runs and counts its episodes.
    let e = again.evaluate_door_goals(4, 0).unwrap();
    assert_eq!(e.episodes, 4);
    assert!((0.0..=1.0).contains(&e.success) && e.spl <= e.success + 1e-12);
}

#[test]
fn the_learning_rate_decays_linearly_from_where_a_continuation_asks() {
    // The schedule itself: constant without a decay, linear from its start to the end.
    assert_eq!(ppo_lr(2e-4, None, 500, 1000), 2e-4);
    assert_eq!(ppo_lr(2e-4, Some((200, 0.0)), 100, 1000), 2e-4);
    assert!((ppo_lr(2e-4, Some((200, 0.0)), 600, 1000) - 1e-4).abs() < 1e-15);
    assert!((ppo_lr(2e-4, Some((200, 5e-5)), 1000, 1000) - 5e-5).abs() < 1e-15);
    assert!((ppo_lr(2e-4, Some((200, 5e-5)), 4000, 1000) - 5e-5).abs() < 1e-15);

    let dir = tempfile::tempdir().unwrap();
    let flat = TrainConfig { dart_rollouts: 0, ppo_steps: 64, ..TrainConfig::smoke() };
    let mut t = Trainer::resume_or_new(flat.clone(), dir.path()).unwrap();
    t.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    let lr0 = flat.ppo.lr;
    let ppo_points = |p: &vfnav_policy::train::Progress| {
        p.log.iter().filter(|l| l.phase == "ppo").map(|l| l.lr.unwrap()).collect::<Vec<_>>()
    };
    assert!(ppo_points(&t.progress).iter().all(|&lr| lr == lr0));
    let done = t.progress.clone();

    // Continued four updates longer with a decay to zero: resumed, not restarted, and the rate
    // falls from lr0 by a quarter per update.
    let decay = TrainConfig { lr_final: Some(0.0), ppo_steps: flat.ppo_steps + 64, ..flat };
    let mut more = Trainer::resume_or_new(decay.clone(), dir.path()).unwrap();
    assert_eq!(more.progress, done);
    more.run(dir.path(), 1, &mut |_, _| {}).unwrap();
    assert_eq!(more.progress.lr_decay_since, Some((done.ppo_steps, 0.0)));
    let lrs = ppo_points(&more.progress);
    let new = &lrs[lrs.len() - 4..];
    for (k, lr) in new.iter().enumerate() {
        assert!((lr - lr0 * (1.0 - k as f64 / 4.0)).abs() < 1e-12, "update {k}: {lr}");
    }
}

/// A tiny network (seeded with `seed`) whose actor bias is `bias` (STOP, FORWARD, LEFT, RIGHT), so
/// its action distribution is about the softmax of `bias` whatever the input.
fn biased_net(seed: i64, bias: [f32; 4]) -> (TrainConfig, nn::VarStore, PolicyNet) {
    tch::manual_seed(seed);
    let cfg = TrainConfig { policy: tiny(), ..TrainConfig::smoke() };
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(&vs.root(), &cfg.policy);
    tch::no_grad(|| {
        let mut b = vs.variables()["actor.bias"].shallow_clone();
        b.copy_(&Tensor::from_slice(&bias));
    });
    (cfg, vs, net)
}

/// Tempered sampling (`--temperature`): below 1 the likeliest action is drawn more often, above
/// 1 less, with the log-probability of the tempered distribution; the controller and the
/// evaluation both use it, and refuse a temperature that is not a positive number.
#[test]
fn the_sampling_temperature_sharpens_or_flattens_the_policy_and_bad_ones_are_refused() {
    use vfnav_policy::actions::{check_temperature, choose_at};
    use vfnav_policy::train::{EvalSpec, evaluate_net_spec};
    // FORWARD one nat above the others: at T the probability is e^(1/T) / (e^(1/T) + 3).
    let logits = [0.0f32, 1.0, 0.0, 0.0];
    let expected = |t: f64| (1.0 / t).exp() / ((1.0 / t).exp() + 3.0);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for t in [0.25f32, 1.0, 4.0] {
        let n = 4000;
        let mut hits = 0;
        for _ in 0..n {
            let (a, logp) = choose_at(&logits, Some(&mut rng), t);
            let p = if a == 1 { expected(f64::from(t)) } else { (1.0 - expected(f64::from(t))) / 3.0 };
            assert!(
                (f64::from(logp) - p.ln()).abs() < 1e-5,
                "T {t}: log-probability {logp} of {a}, expected {}",
                p.ln()
            );
            hits += usize::from(a == 1);
        }
        let f = hits as f64 / n as f64;
        assert!(
            (f - expected(f64::from(t))).abs() < 0.03,
            "T {t}: FORWARD drawn {f}, expected {}",
            expected(f64::from(t))
        );
    }
    // Greedy ignores the temperature.
    assert_eq!(choose_at(&logits, None, 0.25).0, 1);
    for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
        let e = check_temperature(bad).unwrap_err().to_string();
        assert!(e.contains("temperature"), "{e}");
    }

    // A network that mostly stops at once: STOP 1.5 nats above each other action (p 0.6).
    let (cfg, vs, net) = biased_net(3, [1.5, 0.0, 0.0, 0.0]);
    let base = EvalSpec { houses: 1, ..EvalSpec::test(16) };
    let steps = |spec: &EvalSpec| -> Vec<usize> {
        evaluate_net_spec(&net, &cfg, spec, Device::Cpu).unwrap().outcomes.iter().map(|o| o.steps).collect()
    };
    assert!(steps(&base).iter().all(|&s| s == 1), "greedy stops at once");
    let drawn = steps(&EvalSpec { sample_seed: Some(1), ..base });
    assert!(drawn.iter().any(|&s| s > 1), "at T 1 some episodes move first: {drawn:?}");
    let sharp = steps(&EvalSpec { sample_seed: Some(1), temperature: 0.05, ..base });
    assert!(sharp.iter().all(|&s| s == 1), "at T 0.05 the draw is the greedy choice: {sharp:?}");
    for bad in [EvalSpec { temperature: 0.0, ..base }, EvalSpec { houses: 0, ..base }] {
        assert!(evaluate_net_spec(&net, &cfg, &bad, Device::Cpu).is_err(), "{bad:?} accepted");
    }

    // The controller: the same sharpening, a refused temperature named.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.pt");
    export_policy(&vs, &cfg.policy, &path, serde_json::json!({})).unwrap();
    let mut ctl = TorchController::load(&path).unwrap();
    let image = vfnav_sim::Image::new(8, 8);
    let input = ControlInput { image: &image, goal: PolarGoal { rho_m: 1.0, phi_rad: 0.3 } };
    let stops = |ctl: &mut TorchController| {
        (0..400)
            .filter(|_| {
                ctl.reset();
                ctl.act(&input).unwrap() == vfnav_sim::Action::Stop
            })
            .count()
    };
    ctl.sample_actions_at(2, 0.05).unwrap();
    assert_eq!(stops(&mut ctl), 400);
    ctl.sample_actions(2);
    let at_one = stops(&mut ctl);
    assert!((200..280).contains(&at_one), "p 0.6 at T 1: {at_one} of 400");
    let e = ctl.sample_actions_at(2, -0.5).unwrap_err().to_string();
    assert!(e.contains("temperature") && e.contains("-0.5"), "{e}");
}

#[test]
fn the_evaluation_records_the_end_game_and_whether_the_goal_is_through_a_door() {
    use vfnav_policy::train::{EvalSpec, NEAR_GOAL_M, evaluate_net_spec, make_worlds};
    // A network that never stops and draws FORWARD a little more often than a turn: a random walk for the
    // whole step limit, which now and then passes near the goal.
    let (cfg, _vs, net) = biased_net(4, [-20.0, 0.7, 0.0, 0.0]);
    let spec = EvalSpec { houses: 1, sample_seed: Some(1), ..EvalSpec::test(24) };
    let r = evaluate_net_spec(&net, &cfg, &spec, Device::Cpu).unwrap();
    let world = &make_worlds(spec.first_house, 1).unwrap()[0];
    let (mut near, mut kinds) = (0, [0usize; 2]);
    for o in &r.outcomes {
        let ep = vfnav_sim::sample_episode(world, 99, o.index as u64, &spec.params).unwrap();
        assert_eq!(o.cross_room, ep.start_room != ep.goal_room, "episode {}", o.index);
        kinds[usize::from(o.cross_room)] += 1;
        if o.outcome.d_end_m <= NEAR_GOAL_M {
            assert!(o.path_near_m.is_some(), "episode {} ends near the goal: {o:?}", o.index);
        }
        if let Some(p) = o.path_near_m {
            near += 1;
            assert!(p > 0.0 && p <= o.outcome.path_m + 1e-9, "episode {}: {o:?}", o.index);
        }
    }
    println!("{near} of {} came near; same room / through a door: {kinds:?}", r.outcomes.len());
    assert!(near > 0 && kinds[0] > 0 && kinds[1] > 0, "{near} near, {kinds:?}");
}
