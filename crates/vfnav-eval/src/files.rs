//! Files: plans read with the file named in every error, folders created for outputs, results
//! written whole or not at all.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use vfnav_floorplan::FloorPlan;

/// Reads a plan (with a message naming the file on error).
pub fn read_plan(path: &Path) -> anyhow::Result<FloorPlan> {
    FloorPlan::read(path).map_err(|e| match e {
        // An I/O error names the file itself.
        vfnav_floorplan::FloorPlanError::Io { .. } => anyhow::Error::new(e).context("reading plan"),
        other => anyhow::Error::new(other).context(format!("reading plan {}", path.display())),
    })
}

/// Creates the folder a file is to be written to, if missing.
pub fn ensure_parent(path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating folder {}", dir.display()))?;
    }
    Ok(())
}

/// Writes through a temporary file in the same folder, then renames: a reader sees the old file
/// or the new one, never part of one. The temporary file is named by the process and thread, so
/// two writers of the same path never write into one file, and it is removed if writing fails.
pub fn write_atomic(path: &Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", vfnav_descriptor::cache::writer_tag()));
    let tmp = PathBuf::from(tmp);
    let written = std::fs::write(&tmp, text)
        .with_context(|| format!("writing {}", tmp.display()))
        .and_then(|()| std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display())));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Reads plans from files and folders (recursively, `*.json`), sorted by name; plan names must
/// be unique.
pub fn collect_plans(paths: &[PathBuf]) -> anyhow::Result<Vec<FloorPlan>> {
    fn walk(p: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
        if p.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .collect();
            entries.sort();
            for e in entries {
                if e.is_dir() || e.extension().is_some_and(|x| x == "json") {
                    walk(&e, out)?;
                }
            }
        } else if p.is_file() {
            out.push(p.to_path_buf());
        } else {
            bail!("{}: no such plan file or folder", p.display());
        }
        Ok(())
    }
    let mut files = Vec::new();
    for p in paths {
        walk(p, &mut files)?;
    }
    if files.is_empty() {
        bail!("no plans found in {:?}", paths);
    }
    let mut plans = Vec::new();
    let mut names = HashMap::new();
    for f in files {
        let plan = read_plan(&f)?;
        if let Some(other) = names.insert(plan.name.clone(), f.clone()) {
            bail!("plan name {:?} is used by both {} and {}", plan.name, other.display(), f.display());
        }
        plans.push(plan);
    }
    plans.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(plans)
}

/// The partial file of a resumable run writing `out`: `OUT.partial.jsonl`.
pub(crate) fn partial_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial.jsonl");
    PathBuf::from(s)
}

/// A resumable run's finished items from its partial file: the first line must hold `settings`
/// (another configuration is refused, naming the fields that differ); a line cut off by an
/// interruption is dropped, so its item runs again. `None` without a partial file.
pub(crate) fn read_partial<S, L>(partial: &Path, settings: &S, what: &str) -> anyhow::Result<Option<Vec<L>>>
where
    S: serde::Serialize + serde::de::DeserializeOwned,
    L: serde::de::DeserializeOwned,
{
    if !partial.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(partial).with_context(|| format!("reading {}", partial.display()))?;
    let mut lines = text.lines();
    let head: S = lines.next().and_then(|l| serde_json::from_str(l).ok()).with_context(|| {
        format!("{}: not a partial {what} file (delete it to start over)", partial.display())
    })?;
    let diff = vfnav_metrics::differences(&head, settings);
    if !diff.is_empty() {
        bail!(
            "{} holds a partial run of another configuration ({} differ); delete it or rerun with the same settings",
            partial.display(),
            vfnav_metrics::name_fields(&diff)
        );
    }
    Ok(Some(lines.filter_map(|l| serde_json::from_str::<L>(l).ok()).collect()))
}

/// Opens a resumable run's partial file for appending its finished items, writing `settings` as
/// its first line when the run is not a resumed one.
pub(crate) fn open_partial<S: serde::Serialize>(
    partial: &Path,
    settings: &S,
    resumed: bool,
) -> anyhow::Result<std::sync::Mutex<std::fs::File>> {
    if !resumed {
        ensure_parent(partial)?;
        std::fs::write(partial, serde_json::to_string(settings)? + "\n")
            .with_context(|| format!("writing {}", partial.display()))?;
    }
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(partial)
        .with_context(|| format!("opening {}", partial.display()))?;
    Ok(std::sync::Mutex::new(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ensure_parent_creates_missing_folders() {
        let dir = std::env::temp_dir().join(format!("vfnav-ensure-{}", std::process::id()));
        let file = dir.join("a/b/c.json");
        ensure_parent(&file).unwrap();
        assert!(dir.join("a/b").is_dir());
        ensure_parent(Path::new("bare.json")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writers_of_one_path_never_mix_and_leave_no_temporary_files() {
        let dir = std::env::temp_dir().join(format!("vfnav-atomic-{}", std::process::id()));
        let file = dir.join("results.json");
        let texts: Vec<String> = (0..4).map(|k| format!("{k}").repeat(200_000)).collect();
        std::thread::scope(|s| {
            for t in &texts {
                let file = &file;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(file, t).unwrap();
                    }
                });
            }
        });
        let got = std::fs::read_to_string(&file).unwrap();
        assert!(texts.contains(&got), "a mixed file of {} bytes", got.len());
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("results.json")]);
        // A write that cannot be renamed into place (the path is a folder) fails and cleans up.
        let blocked = dir.join("taken");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        assert!(write_atomic(&blocked, "x").is_err());
        let left = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(left, 2, "a temporary file was left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
