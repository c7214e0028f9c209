//! Where a results file came from: the vfnav version, the seed, every option, a hash of each
//! plan's bytes and of each model file, and the shard. A resume, a merge and a table compare it,
//! so that episodes of different runs are never mixed.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::{MetricsError, Result};

/// The provenance of one run (or of one shard of it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The vfnav version that wrote the file.
    pub vfnav_version: String,
    /// The run's seed (furnishing, episodes, noise).
    pub seed: u64,
    /// `[i, n]`: this file holds the episodes `g` with `g % n == i`; absent for a whole run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<[u64; 2]>,
    /// Plan name → stable hash of its file's bytes (16 hex digits).
    pub plans: BTreeMap<String, String>,
    /// Model file → stable hash of its bytes (16 hex digits); empty for a method without networks.
    pub models: BTreeMap<String, String>,
    /// Every other option of the run (episodes per plan, start, step limit, the navigator's
    /// configuration…), as the tool that ran it wrote them.
    pub options: serde_json::Value,
}

/// A hash as the provenance writes it.
pub fn hash_hex(bytes: &[u8]) -> String {
    format!("{:016x}", vfnav_core::stable_hash(bytes))
}

/// The dotted paths at which two JSON values differ (`options.config.navigator.planner.cross_m`),
/// sorted; a key present on one side only counts as a difference.
pub fn json_differences(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    fn walk(prefix: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                let null = serde_json::Value::Null;
                for k in keys {
                    let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&name, x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null), out);
                }
            }
            _ if a != b => {
                out.push(if prefix.is_empty() { "(the whole value)".into() } else { prefix.into() })
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", a, b, &mut out);
    out
}

/// The differences of two serializable values as [`json_differences`] names them.
pub fn differences<T: Serialize>(a: &T, b: &T) -> Vec<String> {
    let value = |t: &T| serde_json::to_value(t).unwrap_or(serde_json::Value::Null);
    json_differences(&value(a), &value(b))
}

/// "`a`, `b` and 2 more" for an error message.
pub fn name_fields(fields: &[String]) -> String {
    let shown: Vec<String> = fields.iter().take(4).map(|f| format!("`{f}`")).collect();
    match fields.len() {
        0 => "nothing".into(),
        n if n > 4 => format!("{} and {} more", shown.join(", "), n - 4),
        _ => shown.join(", "),
    }
}

impl Provenance {
    /// The same run, shards aside: `Ok` when `self` and `other` differ in nothing but their shard,
    /// else an error naming what differs.
    pub fn check_same_run(&self, other: &Self, a: &str, b: &str) -> Result<()> {
        let blank = |p: &Self| Self { shard: None, ..p.clone() };
        let diff = differences(&blank(self), &blank(other));
        if diff.is_empty() {
            Ok(())
        } else {
            Err(MetricsError::Mismatch {
                a: a.to_owned(),
                b: b.to_owned(),
                reason: format!("they are different runs: {} differ", name_fields(&diff)),
            })
        }
    }
}

/// Checks that the shards `parts` (with their names, for messages) form one complete run: all
/// whole-run files of one run (exactly one), or shards `0..n` of one `n`, each exactly once.
pub fn check_complete(parts: &[(&str, &Provenance)]) -> Result<()> {
    let Some(&(first_name, first)) = parts.first() else {
        return Err(MetricsError::Parse { what: "merge".into(), message: "no results given".into() });
    };
    for &(name, p) in &parts[1..] {
        first.check_same_run(p, first_name, name)?;
    }
    let mismatch = |reason: String| MetricsError::Mismatch {
        a: first_name.to_owned(),
        b: parts.last().map_or(first_name, |p| p.0).to_owned(),
        reason,
    };
    match first.shard {
        None => {
            if let Some(&(name, _)) = parts.iter().find(|(_, p)| p.shard.is_some()) {
                return Err(mismatch(format!("{name} is a shard, {first_name} a whole run")));
            }
            if parts.len() > 1 {
                return Err(mismatch(format!("{} whole runs of the same run given; give one", parts.len())));
            }
            Ok(())
        }
        Some([_, n]) => {
            let mut seen = vec![None::<&str>; n as usize];
            for &(name, p) in parts {
                let Some([i, m]) = p.shard else {
                    return Err(mismatch(format!("{name} is a whole run, {first_name} a shard")));
                };
                if m != n || i >= n {
                    return Err(mismatch(format!("{name} is shard {i}/{m}, {first_name} one of {n}")));
                }
                if let Some(other) = seen[i as usize].replace(name) {
                    return Err(mismatch(format!("{other} and {name} are both shard {i}/{n}")));
                }
            }
            let missing: Vec<String> =
                (0..n).filter(|&i| seen[i as usize].is_none()).map(|i| format!("{i}/{n}")).collect();
            if missing.is_empty() {
                Ok(())
            } else {
                Err(mismatch(format!("shards {} are missing", missing.join(", "))))
            }
        }
    }
}
