//! On-disk cache of map descriptors (bincode 2), keyed by the hashes of the plan and the model.
//! A stale or corrupt file is detected and rebuilt, never trusted.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::map::MapDescriptors;

const MAGIC: &str = "vfnav-map-descriptors/3";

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
    std::fs::rename(tmp, path)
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
}
