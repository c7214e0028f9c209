//! On-disk cache of map descriptors (bincode 2), keyed by the hashes of the plan and the model.
//! A stale or corrupt file is detected and rebuilt, never trusted.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::map::MapDescriptors;

const MAGIC: &str = "vfnav-map-descriptors/4";

/// The default cache folder for map descriptors: `$VFNAV_CACHE`, else
/// `$XDG_CACHE_HOME/vfnav/map-descriptors`, else `$HOME/.cache/vfnav/map-descriptors` (the same
/// folder whichever folder a command runs from), else `fixtures/cache` under the working folder.
pub fn default_cache_dir() -> PathBuf {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = var("VFNAV_CACHE") {
        return dir;
    }
    var("XDG_CACHE_HOME")
        .or_else(|| var("HOME").map(|h| h.join(".cache")))
        .map(|c| c.join("vfnav").join("map-descriptors"))
        .unwrap_or_else(|| PathBuf::from("fixtures/cache"))
}

#[derive(Serialize, Deserialize)]
struct Entry {
    magic: String,
    plan_hash: u64,
    model_hash: u64,
    checksum: u64,
    map: MapDescriptors,
}

fn checksum(map: &MapDescriptors) -> u64 {
    let mut bytes = Vec::with_capacity(map.spectrum.len() * 2 + map.cells.len() * 4);
    for x in &map.spectrum {
        bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    }
    for c in &map.cells {
        bytes.extend_from_slice(&c.to_le_bytes());
    }
    vfnav_core::stable_hash(&bytes)
}

/// The cache file for a (plan, model) pair in `dir`.
pub fn cache_path(dir: &Path, plan_hash: u64, model_hash: u64) -> PathBuf {
    dir.join(format!("map-{plan_hash:016x}-{model_hash:016x}.bin"))
}

/// Reads a cached entry if it exists, matches both hashes and its checksum; `None` otherwise.
pub fn load(dir: &Path, plan_hash: u64, model_hash: u64) -> Option<MapDescriptors> {
    let bytes = std::fs::read(cache_path(dir, plan_hash, model_hash)).ok()?;
    let (entry, _): (Entry, usize) =
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).ok()?;
    (entry.magic == MAGIC
        && entry.plan_hash == plan_hash
        && entry.model_hash == model_hash
        && entry.checksum == checksum(&entry.map)
        && entry.map.spectrum.len() == entry.map.cells.len() * entry.map.v * entry.map.d)
        .then_some(entry.map)
}

/// Writes an entry (through a temporary file, so a cut-off write leaves no half file).
pub fn store(dir: &Path, plan_hash: u64, model_hash: u64, map: &MapDescriptors) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let entry =
        Entry { magic: MAGIC.into(), plan_hash, model_hash, checksum: checksum(map), map: map.clone() };
    let bytes =
        bincode::serde::encode_to_vec(&entry, bincode::config::standard()).map_err(std::io::Error::other)?;
    let path = cache_path(dir, plan_hash, model_hash);
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, &path)?;
    trim(dir, max_bytes(), Some(&path)).map(|_| ())
}

/// The default size cap of the cache folder: 4 GB.
pub const DEFAULT_MAX_BYTES: u64 = 4_000_000_000;

/// The cache's size cap: `$VFNAV_CACHE_MAX_GB` (gigabytes, decimal) when set and a number ≥ 0,
/// else [`DEFAULT_MAX_BYTES`].
pub fn max_bytes() -> u64 {
    std::env::var("VFNAV_CACHE_MAX_GB")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|g| g.is_finite() && *g >= 0.0)
        .map_or(DEFAULT_MAX_BYTES, |g| (g * 1e9) as u64)
}

/// One file of the cache folder.
#[derive(Clone, Debug, PartialEq)]
pub struct CacheFile {
    /// Its path.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// When it was written.
    pub modified: std::time::SystemTime,
}

/// Whether a file name is one vfnav's caches write (map descriptors, layout rays).
fn is_cache_file(name: &str) -> bool {
    name.ends_with(".bin") && (name.starts_with("map-") || name.starts_with("layout-rays-"))
}

/// The cache files in `dir`, oldest first (none when the folder does not exist); other files in
/// the folder are not vfnav's and are left out.
pub fn files(dir: &Path) -> std::io::Result<Vec<CacheFile>> {
    let read = match std::fs::read_dir(dir) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let mut out = Vec::new();
    for e in read {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        let meta = e.metadata()?;
        if meta.is_file() && is_cache_file(&name) {
            out.push(CacheFile {
                path: e.path(),
                bytes: meta.len(),
                modified: meta.modified().unwrap_or(std::time::UNIX_EPOCH),
            });
        }
    }
    out.sort_by(|a, b| a.modified.cmp(&b.modified).then_with(|| a.path.cmp(&b.path)));
    Ok(out)
}

/// Removes the oldest cache files of `dir` until the rest take at most `max_bytes`, never
/// `keep` (the file just written); returns what it removed.
pub fn trim(dir: &Path, max_bytes: u64, keep: Option<&Path>) -> std::io::Result<Vec<CacheFile>> {
    let all = files(dir)?;
    let mut total: u64 = all.iter().map(|f| f.bytes).sum();
    let mut removed = Vec::new();
    for f in all {
        if total <= max_bytes {
            break;
        }
        if keep.is_some_and(|k| k == f.path) {
            continue;
        }
        std::fs::remove_file(&f.path)?;
        total -= f.bytes;
        removed.push(f);
    }
    Ok(removed)
}

/// Removes every cache file of `dir`; returns what it removed.
pub fn clear(dir: &Path) -> std::io::Result<Vec<CacheFile>> {
    trim(dir, 0, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_floorplan::GridSpec;

    fn map() -> MapDescriptors {
        let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 4, ny: 4 };
        MapDescriptors::new(&spec, 2, 3, vec![1, 5, 9], (0..18).map(|x| x as f32 + 1.0).collect()).unwrap()
    }

    #[test]
    fn round_trip_and_stale_or_corrupt_entries_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let m = map();
        store(dir.path(), 1, 2, &m).unwrap();
        assert_eq!(load(dir.path(), 1, 2), Some(m.clone()));
        assert_eq!(load(dir.path(), 1, 3), None, "another model");
        assert_eq!(load(dir.path(), 9, 2), None, "another plan");
        // Corrupt a byte in the middle: refused.
        let p = cache_path(dir.path(), 1, 2);
        let mut bytes = std::fs::read(&p).unwrap();
        let mid = bytes.len() - 20;
        bytes[mid] ^= 0x55;
        std::fs::write(&p, &bytes).unwrap();
        assert_eq!(load(dir.path(), 1, 2), None);
        std::fs::write(&p, b"garbage").unwrap();
        assert_eq!(load(dir.path(), 1, 2), None);
    }

    #[test]
    fn the_cache_keeps_under_its_cap_oldest_first_and_clears() {
        let dir = tempfile::tempdir().unwrap();
        let m = map();
        for k in 0..4 {
            store(dir.path(), k, 2, &m).unwrap();
            // Distinct modification times, oldest first.
            let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000 + k);
            std::fs::File::options()
                .write(true)
                .open(cache_path(dir.path(), k, 2))
                .unwrap()
                .set_modified(t)
                .unwrap();
        }
        std::fs::write(dir.path().join("notes.txt"), "not the cache's").unwrap();
        let all = files(dir.path()).unwrap();
        assert_eq!(all.len(), 4);
        let one = all[0].bytes;
        // Room for two: the two oldest go.
        let removed = trim(dir.path(), 2 * one, None).unwrap();
        assert_eq!(
            removed.iter().map(|f| f.path.clone()).collect::<Vec<_>>(),
            [cache_path(dir.path(), 0, 2), cache_path(dir.path(), 1, 2)]
        );
        assert_eq!(load(dir.path(), 3, 2), Some(m.clone()));
        // The file just written is kept even when it alone is over the cap.
        let keep = cache_path(dir.path(), 2, 2);
        trim(dir.path(), 0, Some(&keep)).unwrap();
        assert_eq!(files(dir.path()).unwrap().len(), 1);
        assert_eq!(clear(dir.path()).unwrap().len(), 1);
        assert!(files(dir.path()).unwrap().is_empty());
        assert!(dir.path().join("notes.txt").exists(), "other files are left alone");
        assert!(files(&dir.path().join("absent")).unwrap().is_empty());
    }
}
