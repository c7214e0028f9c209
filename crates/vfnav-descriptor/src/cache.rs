//! On-disk cache of map descriptors (a bincode 2 head, then the raw arrays), keyed by the hashes
//! of the plan and the model.
//! A stale or corrupt file is detected and rebuilt, never trusted.

use std::path::{Path, PathBuf};

use half::bf16;
use serde::{Deserialize, Serialize};

use crate::map::MapDescriptors;

const MAGIC: &str = "vfnav-map-descriptors/5";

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

/// The file's head (bincode); the arrays follow it as raw little-endian words: the cell
/// indices (`u32`), then the spectrum (`u16`, bfloat16 bits). Raw arrays read at the speed of
/// a copy, where bincode decodes a variable-length integer per value.
#[derive(Serialize, Deserialize)]
struct Head {
    magic: String,
    plan_hash: u64,
    model_hash: u64,
    checksum: u64,
    grid: (f64, f64, f64, usize, usize),
    v: usize,
    d: usize,
    cells: usize,
    spectrum: usize,
}

/// FNV-1a over 64-bit words (the cell indices two to a word, the spectrum four to a word, a
/// short last word zero-filled): a change to any one word changes the sum, since each step is
/// a bijection of the running value.
fn checksum(map: &MapDescriptors) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |w: u64| {
        h ^= w;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for c in map.cells.chunks(2) {
        mix(c.iter().enumerate().fold(0, |w, (k, &x)| w | u64::from(x) << (32 * k)));
    }
    for c in map.spectrum.chunks(4) {
        mix(c.iter().enumerate().fold(0, |w, (k, x)| w | u64::from(x.to_bits()) << (16 * k)));
    }
    h
}

/// The cache file for a (plan, model) pair in `dir`.
pub fn cache_path(dir: &Path, plan_hash: u64, model_hash: u64) -> PathBuf {
    dir.join(format!("map-{plan_hash:016x}-{model_hash:016x}.bin"))
}

/// Reads a cached entry if it exists, matches both hashes and its checksum; `None` otherwise.
/// The arrays are read in pieces straight into the map, so a large floor's file (1.6 GB for
/// 5,000 m²) is never in memory twice.
pub fn load(dir: &Path, plan_hash: u64, model_hash: u64) -> Option<MapDescriptors> {
    use std::io::{Read, Seek};
    let file = std::fs::File::open(cache_path(dir, plan_hash, model_hash)).ok()?;
    let len = file.metadata().ok()?.len();
    let mut r = std::io::BufReader::with_capacity(1 << 20, file);
    let head: Head = bincode::serde::decode_from_std_read(&mut r, bincode::config::standard()).ok()?;
    if head.magic != MAGIC || head.plan_hash != plan_hash || head.model_hash != model_hash {
        return None;
    }
    let cell_bytes = head.cells.checked_mul(4)?;
    let spectrum_bytes = head.spectrum.checked_mul(2)?;
    // The sizes the head claims must be what the file holds (checked before allocating them).
    let at = r.stream_position().ok()?;
    if len.checked_sub(at)? != u64::try_from(cell_bytes.checked_add(spectrum_bytes)?).ok()?
        || head.spectrum != head.cells.checked_mul(head.v)?.checked_mul(head.d)?
    {
        return None;
    }
    let cells = read_words(&mut r, head.cells, |b: [u8; 4]| u32::from_le_bytes(b))?;
    let spectrum = read_words(&mut r, head.spectrum, |b: [u8; 2]| bf16::from_bits(u16::from_le_bytes(b)))?;
    // Nothing after the arrays (the file may have grown since its length was read).
    if r.read(&mut [0u8; 1]).ok()? != 0 {
        return None;
    }
    let map = MapDescriptors { grid: head.grid, v: head.v, d: head.d, cells, spectrum };
    (checksum(&map) == head.checksum).then_some(map)
}

/// `n` little-endian words of `N` bytes from `r`, in pieces of 1 MiB (`None` if `r` ends
/// first): how the cache files' raw arrays are read.
pub fn read_words<T, const N: usize>(
    r: &mut impl std::io::Read,
    n: usize,
    word: impl Fn([u8; N]) -> T,
) -> Option<Vec<T>> {
    let mut out = Vec::with_capacity(n);
    let mut buf = vec![0u8; (1 << 20) / N * N];
    while out.len() < n {
        let take = ((n - out.len()) * N).min(buf.len());
        r.read_exact(&mut buf[..take]).ok()?;
        out.extend(buf[..take].chunks_exact(N).map(|b| word(b.try_into().unwrap_or([0; N]))));
    }
    Some(out)
}

/// Writes a cache file of `dir` (map descriptors, layout rays): through a temporary file named
/// by the process and thread, renamed into place, so a cut-off write leaves no half file and two
/// writers of one entry never share a file; then keeps the folder under its cap ([`max_bytes`]),
/// never removing `path`.
pub fn write_entry(dir: &Path, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_entry_with(dir, path, |w| w.write_all(bytes))
}

/// [`write_entry`] with the file's bytes written by `write` (through a buffer), so that a large
/// entry need not be built in memory first. A failed write (a full disk) removes its temporary
/// file.
pub fn write_entry_with(
    dir: &Path,
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let tmp = tmp_path(path);
    let written = std::fs::File::create(&tmp).and_then(|f| {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        write(&mut w)?;
        w.flush()
    });
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    trim(dir, max_bytes(), Some(path)).map(|_| ())
}

/// This process and thread as a part of a file name (`<pid>-<thread>`): what names a writer's
/// temporary file, so that two writers of one file never share one.
pub fn writer_tag() -> String {
    let thread =
        format!("{:?}", std::thread::current().id()).replace(|c: char| !c.is_ascii_alphanumeric(), "");
    format!("{}-{thread}", std::process::id())
}

/// The temporary file a writer of the cache file `path` writes before renaming it into place.
fn tmp_path(path: &Path) -> PathBuf {
    path.with_extension(format!("{}.tmp", writer_tag()))
}

/// Writes an entry ([`write_entry_with`]), the arrays in pieces: never a second copy of the map
/// in memory.
pub fn store(dir: &Path, plan_hash: u64, model_hash: u64, map: &MapDescriptors) -> std::io::Result<()> {
    let head = Head {
        magic: MAGIC.into(),
        plan_hash,
        model_hash,
        checksum: checksum(map),
        grid: map.grid,
        v: map.v,
        d: map.d,
        cells: map.cells.len(),
        spectrum: map.spectrum.len(),
    };
    let head =
        bincode::serde::encode_to_vec(&head, bincode::config::standard()).map_err(std::io::Error::other)?;
    write_entry_with(dir, &cache_path(dir, plan_hash, model_hash), |w| {
        w.write_all(&head)?;
        let mut buf = Vec::with_capacity(1 << 20);
        for part in map.cells.chunks(1 << 18) {
            buf.clear();
            buf.extend(part.iter().flat_map(|c| c.to_le_bytes()));
            w.write_all(&buf)?;
        }
        for part in map.spectrum.chunks(1 << 19) {
            buf.clear();
            buf.extend(part.iter().flat_map(|x| x.to_bits().to_le_bytes()));
            w.write_all(&buf)?;
        }
        Ok(())
    })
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

/// Whether a file name is one vfnav's caches write (map descriptors, layout rays), or one of
/// their temporary files.
fn is_cache_file(name: &str) -> bool {
    (name.ends_with(".bin") || name.ends_with(".tmp"))
        && (name.starts_with("map-") || name.starts_with("layout-rays-"))
}

/// A temporary file this old is left by a write that was cut off (a write takes seconds), not
/// one in progress: it is listed, counted against the cap and removed like an entry.
const STALE_TMP: std::time::Duration = std::time::Duration::from_secs(3600);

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
        let modified = meta.modified().unwrap_or(std::time::UNIX_EPOCH);
        let in_progress = name.ends_with(".tmp") && modified.elapsed().is_ok_and(|age| age < STALE_TMP);
        if meta.is_file() && is_cache_file(&name) && !in_progress {
            out.push(CacheFile { path: e.path(), bytes: meta.len(), modified });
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
        match std::fs::remove_file(&f.path) {
            // Another run trimming the same folder took it first.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            r => r?,
        }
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
        // Cut short, one byte too many, a cell index changed: refused.
        store(dir.path(), 1, 2, &m).unwrap();
        let good = std::fs::read(&p).unwrap();
        std::fs::write(&p, &good[..good.len() - 1]).unwrap();
        assert_eq!(load(dir.path(), 1, 2), None, "cut short");
        std::fs::write(&p, [&good[..], &[0][..]].concat()).unwrap();
        assert_eq!(load(dir.path(), 1, 2), None, "a byte too many");
        let mut cell = good.clone();
        let first_cell = good.len() - m.spectrum.len() * 2 - m.cells.len() * 4;
        cell[first_cell] ^= 1;
        std::fs::write(&p, &cell).unwrap();
        assert_eq!(load(dir.path(), 1, 2), None, "a cell index changed");
        std::fs::write(&p, &good).unwrap();
        assert_eq!(load(dir.path(), 1, 2), Some(m.clone()));
        assert!(
            std::fs::read_dir(dir.path())
                .unwrap()
                .all(|e| { !e.unwrap().file_name().to_string_lossy().ends_with(".tmp") })
        );
    }

    /// Arrays longer than the 1 MiB pieces they are written and read in come back whole, and the
    /// file is the head followed by the raw little-endian words.
    #[test]
    fn large_entries_round_trip_in_pieces() {
        let dir = tempfile::tempdir().unwrap();
        let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 700, ny: 700 };
        let cells: Vec<u32> = (0..300_000).map(|k| k + k / 3).collect();
        let (v, d) = (2, 2);
        let values: Vec<f32> = (0..cells.len() * v * d).map(|k| (k % 1000) as f32 * 0.01).collect();
        let m = MapDescriptors::new(&spec, v, d, cells, values).unwrap();
        store(dir.path(), 7, 8, &m).unwrap();
        assert_eq!(load(dir.path(), 7, 8), Some(m.clone()));
        let bytes = std::fs::read(cache_path(dir.path(), 7, 8)).unwrap();
        let tail = m.cells.len() * 4 + m.spectrum.len() * 2;
        let words = &bytes[bytes.len() - tail..];
        assert_eq!(words[..4], m.cells[0].to_le_bytes());
        let last = m.spectrum[m.spectrum.len() - 1].to_bits().to_le_bytes();
        assert_eq!(words[tail - 2..], last);
    }

    /// A write that fails part-way (a full disk) leaves neither the entry nor its temporary file.
    #[test]
    fn a_failed_write_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = cache_path(dir.path(), 1, 1);
        let err = write_entry_with(dir.path(), &path, |w| {
            w.write_all(&[0u8; 3_000_000])?;
            Err(std::io::Error::other("no space left on device"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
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

    /// A temporary file left by a cut-off write is listed and cleared once it is an hour old;
    /// a younger one (a write in progress) is left alone.
    #[test]
    fn temporary_files_of_cut_off_writes_are_cleared_once_stale() {
        let dir = tempfile::tempdir().unwrap();
        let stale = dir.path().join("map-00000000000000aa-00000000000000bb.123-ThreadId1.tmp");
        let fresh = dir.path().join("map-00000000000000aa-00000000000000bb.456-ThreadId2.tmp");
        for p in [&stale, &fresh] {
            std::fs::write(p, vec![0u8; 1000]).unwrap();
        }
        let old = std::time::SystemTime::now() - STALE_TMP - std::time::Duration::from_secs(60);
        std::fs::File::options().write(true).open(&stale).unwrap().set_modified(old).unwrap();
        let listed: Vec<PathBuf> = files(dir.path()).unwrap().into_iter().map(|f| f.path).collect();
        assert_eq!(listed, std::slice::from_ref(&stale));
        assert_eq!(clear(dir.path()).unwrap().len(), 1);
        assert!(!stale.exists());
        assert!(fresh.exists(), "a write in progress is not touched");
    }
}
