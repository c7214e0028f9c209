//! `train-policy` end to end with the smoke preset: the report it writes beside the model.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use vfnav_app::train_cmds::{Overrides, TrainPreset, train_policy};

/// `train-policy`'s report measures the target on many houses too (a smoke run: two).
#[test]
fn the_policy_report_holds_the_evaluation_on_many_houses() {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train-report");
    let _ = std::fs::remove_dir_all(&root);
    let m = root.join("models");
    let over = Overrides { lr_final: Some(1e-4), ..Overrides::default() };
    train_policy(&m.join("policy.pt"), TrainPreset::Smoke, over, 0, Some(root.join("ckpt")), None).unwrap();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(m.join("policy_report.json")).unwrap()).unwrap();
    let broad = &report["broad_eval"];
    assert_eq!(broad["houses"], 2, "{broad}");
    assert_eq!(broad["first_house_seed"], vfnav_policy::train::BROAD_HOUSES);
    for kind in ["greedy", "sampled"] {
        let e = &broad[kind];
        assert!(e["episodes"].as_u64().unwrap() > 0, "{kind}: {e}");
        for k in ["success", "spl"] {
            let v = e[k].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{kind} {k} {v}");
        }
    }
    // The 8 test houses' figures stay where they were.
    assert!(report["final_eval"]["episodes"].as_u64().unwrap() > 0);
}
