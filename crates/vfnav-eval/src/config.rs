//! `vfnav eval --config FILE`: the navigator's options and the episode's research knobs in one
//! TOML file. Every key is optional; a key left out keeps the default of the benchmark, and a
//! key that names no option is refused with its path.

use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use vfnav_nav::NavOptions;

use crate::episode::Actions;

/// What `--config` sets (docs/PROTOCOL.md lists the keys and the commands that use them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The navigator's options: localizer, planner, watchdog.
    pub navigator: NavOptions,
    /// How the policy's actions are chosen.
    pub actions: Actions,
    /// The softmax temperature of sampled actions (1: the policy's own distribution).
    pub temperature: f32,
    /// Use the true pose whatever the method (a diagnostic).
    pub true_pose: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            navigator: NavOptions::default(),
            actions: Actions::Sample,
            temperature: 1.0,
            true_pose: false,
        }
    }
}

impl RunConfig {
    /// Reads a TOML file over the defaults.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::from_toml(&text).with_context(|| format!("config {}", path.display()))
    }

    /// [`RunConfig::read`] of `path` when one is given (`--config`), else the defaults.
    pub fn read_or_default(path: Option<&Path>) -> anyhow::Result<Self> {
        path.map_or_else(|| Ok(Self::default()), Self::read)
    }

    /// Parses TOML text over the defaults.
    pub fn from_toml(text: &str) -> anyhow::Result<Self> {
        let user: toml::Table =
            toml::from_str(text).map_err(|e| anyhow::anyhow!("not TOML: {}", e.message()))?;
        let user = serde_json::to_value(user)?;
        let mut merged = serde_json::to_value(Self::default())?;
        merge(&mut merged, &user, "")?;
        let c: Self = serde_json::from_value(merged).context("a value of the wrong type")?;
        vfnav_policy::actions::check_temperature(c.temperature)?;
        let (w, d) = (&c.navigator.waypoints, &c.navigator.doors);
        for (name, v) in [
            ("waypoints.clearance_m", w.clearance_m),
            ("waypoints.clearance_weight", w.clearance_weight),
            ("doors.seen_apart_m", d.seen_apart_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("`navigator.{name}` = {v}: a distance or weight of 0 or more");
            }
        }
        Ok(c)
    }
}

/// Lays `user` over `base` key by key; a key `base` lacks is refused with its dotted path.
fn merge(base: &mut Value, user: &Value, path: &str) -> anyhow::Result<()> {
    match (base, user) {
        (Value::Object(b), Value::Object(u)) => {
            for (k, v) in u {
                let here = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match b.get_mut(k) {
                    Some(slot) => merge(slot, v, &here)?,
                    None => bail!("unknown option `{here}`"),
                }
            }
            Ok(())
        }
        (Value::Object(_), _) => bail!("`{path}` is a table of options, not a value"),
        (b, u) => {
            if u.is_object() {
                bail!("`{path}` is a value, not a table");
            }
            *b = u.clone();
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_committed_configuration_reads() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/configs");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = e.unwrap_or_else(|e| panic!("{e}")).path();
            if path.extension().is_some_and(|x| x == "toml") {
                RunConfig::read(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
                n += 1;
            }
        }
        assert!(n >= 7, "{n} configurations");
        let always = RunConfig::read(&dir.join("relocalize-always.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(
            always.navigator.relocalize.after_known_start
                && !RunConfig::default().navigator.relocalize.after_known_start
        );
        let smooth = RunConfig::read(&dir.join("smooth-heading.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(
            smooth.navigator.localizer.hd.smooth_input
                && !RunConfig::default().navigator.localizer.hd.smooth_input
        );
    }

    /// docs/PROTOCOL.md's table of keys gives each one's default: every value it states is the
    /// code's (a key, or `prefix.{a, b}` with one value per name; rows pointing elsewhere are
    /// skipped), and every key it names exists.
    #[test]
    fn the_documented_defaults_are_the_code_defaults() {
        let doc = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/PROTOCOL.md");
        let doc = std::fs::read_to_string(&doc).unwrap_or_else(|e| panic!("{}: {e}", doc.display()));
        let defaults = serde_json::to_value(RunConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        let lookup = |key: &str| key.split('.').try_fold(&defaults, |v, k| v.get(k));
        let start = doc.find("| key | default | meaning |").expect("the table of keys");
        let mut checked = 0;
        for line in doc[start..].lines().skip(2).take_while(|l| l.starts_with('|')) {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let (key, value) = (cells[1].trim_matches('`'), cells[2].trim_matches('`'));
            if key.contains('*') || value.contains("docs/") {
                continue;
            }
            let (keys, values): (Vec<String>, Vec<&str>) = match key.split_once(".{") {
                Some((prefix, names)) => (
                    names
                        .trim_end_matches('}')
                        .split(',')
                        .map(|n| format!("{prefix}.{}", n.trim()))
                        .collect(),
                    value.split(',').map(str::trim).collect(),
                ),
                None => (vec![key.to_string()], vec![value]),
            };
            assert_eq!(keys.len(), values.len(), "{line}");
            for (k, v) in keys.iter().zip(values) {
                let actual =
                    lookup(k).unwrap_or_else(|| panic!("docs/PROTOCOL.md names {k}, which is no option"));
                let stated: Value = serde_json::from_str(v).unwrap_or_else(|e| panic!("{k}: {v}: {e}"));
                let same = match (actual.as_f64(), stated.as_f64()) {
                    (Some(a), Some(b)) => (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
                    _ => *actual == stated,
                };
                assert!(same, "docs/PROTOCOL.md gives {k} = {v}, the code {actual}");
                checked += 1;
            }
        }
        assert!(checked >= 30, "{checked} defaults checked");
    }

    #[test]
    fn a_partial_table_keeps_the_other_defaults() {
        let c = RunConfig::from_toml("[navigator.planner]\ncross_m = 0.0\n").unwrap();
        let d = RunConfig::default();
        assert_eq!(c.navigator.planner.cross_m, 0.0);
        assert_eq!(c.navigator.planner.arrive_m, d.navigator.planner.arrive_m);
        assert_eq!(c.navigator.planner.replan_off_path, d.navigator.planner.replan_off_path);
        assert_eq!(c.navigator.localizer, d.navigator.localizer);
    }

    #[test]
    fn an_empty_file_is_the_default() {
        assert_eq!(RunConfig::from_toml("").unwrap(), RunConfig::default());
    }

    #[test]
    fn typos_and_wrong_types_are_refused_by_name() {
        let e = RunConfig::from_toml("[navigator.planner]\ncros_m = 0.0\n").unwrap_err();
        assert!(format!("{e:#}").contains("navigator.planner.cros_m"), "{e:#}");
        let e = RunConfig::from_toml("actions = \"sometimes\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("wrong type"), "{e:#}");
        let e = RunConfig::from_toml("navigator = 3\n").unwrap_err();
        assert!(format!("{e:#}").contains("table"), "{e:#}");
        assert!(RunConfig::from_toml("temperature = -1.0\n").is_err());
        let e = RunConfig::from_toml("[navigator.waypoints]\nclearance_weight = -3.0\n").unwrap_err();
        assert!(format!("{e:#}").contains("navigator.waypoints.clearance_weight"), "{e:#}");
        let c = RunConfig::from_toml("[navigator.waypoints]\nclearance_weight = 0.0\n").unwrap();
        assert_eq!(c.navigator.waypoints.clearance_weight, 0.0);
        let e = RunConfig::from_toml("[navigator.doors]\nseen_apart_m = -1.0\n").unwrap_err();
        assert!(format!("{e:#}").contains("navigator.doors.seen_apart_m"), "{e:#}");
        let c = RunConfig::from_toml("[navigator.doors]\nseen_apart_m = 1.2\n").unwrap();
        assert_eq!(c.navigator.doors.seen_apart_m, 1.2);
        // Options recorded before the clearance keys existed read as what that build ran.
        let mut old = serde_json::to_value(NavOptions::default()).unwrap();
        for k in ["clearance_m", "clearance_weight"] {
            old["waypoints"].as_object_mut().unwrap().remove(k);
        }
        let old: NavOptions = serde_json::from_value(old).unwrap();
        assert_eq!((old.waypoints.clearance_m, old.waypoints.clearance_weight), (0.0, 0.0));
        let c = RunConfig::from_toml("actions = \"greedy\"\n[navigator.unstick]\nenabled = false\n").unwrap();
        assert_eq!(c.actions, Actions::Greedy);
        assert!(!c.navigator.unstick.enabled);
    }
}
