//! An episode a person can replay: the per-step record `vfnav navigate` and `vfnav eval --plots`
//! write (`replay.json`, format `vfnav-replay/1`), and `vfnav replay`, which makes it one
//! self-contained HTML page (the plan as SVG, a slider and a play button over the steps; truth,
//! estimate, odometry, the topological path, the short-term goal, the panorama and forward
//! camera, the score map and the attractor network's activity). No network, no other file.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Building, Point};
use vfnav_nav::LocSnapshot;
use vfnav_sim::Image;

/// The format tag of a replay record.
pub const REPLAY_FORMAT: &str = "vfnav-replay/1";

/// Heat maps are pooled to at most this many cells along their longer side.
pub const HEAT_CELLS: usize = 96;

/// The grid of the heat maps of a replay.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeatGrid {
    /// West edge, metres.
    pub x0: f64,
    /// South edge, metres.
    pub y0: f64,
    /// Cell size, metres.
    pub cell_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

/// One step of a replay: the state after `k` actions and what the navigator then did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplayStep {
    /// True pose x, y (m), yaw (rad).
    pub truth: [f64; 3],
    /// The estimate.
    pub est: [f64; 3],
    /// Integrated odometry.
    pub odo: [f64; 3],
    /// The goal handed to the controller this step (the short-term goal); none after the end.
    pub target: Option<Point>,
    /// The action taken from here; none after the end.
    pub action: Option<String>,
    /// Whether the localizer trusted its estimate.
    pub trusted: bool,
    /// The score map's best score per heat cell, `nx · ny` bytes (0–255 of the step's maximum,
    /// row 0 south), base64.
    pub scores: Option<String>,
    /// The attractor network's activity per heat cell (square root of the share of the step's
    /// maximum, 0–255), base64.
    pub activity: Option<String>,
    /// The panorama the robot saw, a PNG data URL.
    pub panorama: Option<String>,
    /// The forward camera's image, a PNG data URL.
    pub forward: Option<String>,
}

/// The whole record of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    /// [`REPLAY_FORMAT`].
    pub format: String,
    /// The plan's name.
    pub plan: String,
    /// The method.
    pub method: String,
    /// The caption (outcome, SPL, steps, pose error).
    pub caption: Vec<String>,
    /// Walls: `[ax, ay, bx, by, thickness]`.
    pub walls: Vec<[f64; 5]>,
    /// Doors: `[ax, ay, bx, by, open (1/0)]`.
    pub doors: Vec<[f64; 5]>,
    /// Windows: `[ax, ay, bx, by]`.
    pub windows: Vec<[f64; 4]>,
    /// Room numbers (as `vfnav topo` prints them) and where to write them.
    pub rooms: Vec<(usize, Point)>,
    /// The goal.
    pub goal: Point,
    /// The topological path at the start (door points), empty for other planners.
    pub topo_path: Vec<Point>,
    /// The heat maps' grid, when there are heat maps.
    pub heat: Option<HeatGrid>,
    /// The steps, the start first.
    pub steps: Vec<ReplayStep>,
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// An image as a PNG data URL.
pub fn png_data_url(img: &Image) -> anyhow::Result<String> {
    let rgb = image::RgbImage::from_raw(img.width as u32, img.height as u32, img.data.clone())
        .context("an image whose buffer does not match its size")?;
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(rgb).write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(format!("data:image/png;base64,{}", base64(&bytes)))
}

/// The heat grid for a snapshot's grid: cells pooled by a whole factor.
pub fn heat_grid(s: &LocSnapshot) -> (HeatGrid, usize) {
    let f = s.nx.max(s.ny).div_ceil(HEAT_CELLS).max(1);
    let g = HeatGrid {
        x0: s.x0,
        y0: s.y0,
        cell_m: s.res_m * f as f64,
        nx: s.nx.div_ceil(f),
        ny: s.ny.div_ceil(f),
    };
    (g, f)
}

/// `values` (the snapshot's `nx × ny` cells) max-pooled by `f` and quantized to bytes of the
/// maximum (`sqrt`: of the square root of the share, so that tails show), base64.
pub fn pooled(values: &[f32], s: &LocSnapshot, f: usize, sqrt: bool) -> String {
    let (gx, gy) = (s.nx.div_ceil(f), s.ny.div_ceil(f));
    let mut out = vec![0f32; gx * gy];
    for j in 0..s.ny {
        for i in 0..s.nx {
            let v = values.get(j * s.nx + i).copied().unwrap_or(0.0);
            let o = &mut out[(j / f) * gx + i / f];
            if v > *o {
                *o = v;
            }
        }
    }
    let max = out.iter().copied().fold(0.0f32, f32::max);
    let bytes: Vec<u8> = out
        .iter()
        .map(|&v| {
            if max <= 0.0 {
                return 0;
            }
            let t = (v / max).max(0.0);
            ((if sqrt { t.sqrt() } else { t }) * 255.0).round() as u8
        })
        .collect();
    base64(&bytes)
}

impl Replay {
    /// The frame of a replay of `building`'s plan.
    pub fn new(building: &Building, method: &str, goal: Point, topo_path: Vec<Point>) -> Self {
        let plan = building.plan();
        Self {
            format: REPLAY_FORMAT.into(),
            plan: plan.name.clone(),
            method: method.into(),
            caption: Vec::new(),
            walls: plan.walls.iter().map(|w| [w.a[0], w.a[1], w.b[0], w.b[1], w.thickness]).collect(),
            doors: plan
                .doors
                .iter()
                .map(|d| [d.a[0], d.a[1], d.b[0], d.b[1], if d.open { 1.0 } else { 0.0 }])
                .collect(),
            windows: plan.windows.iter().map(|w| [w.a[0], w.a[1], w.b[0], w.b[1]]).collect(),
            rooms: building.rooms().iter().map(|r| (r.id, r.anchor)).collect(),
            goal,
            topo_path,
            heat: None,
            steps: Vec::new(),
        }
    }

    /// Reads `replay.json` (or a file of that format), refusing another format in one line.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        #[derive(Deserialize)]
        struct Head {
            format: Option<String>,
        }
        let head: Head = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!("{}: not a replay record (vfnav-replay/1 JSON): {e}", path.display())
        })?;
        match head.format.as_deref() {
            Some(REPLAY_FORMAT) => {}
            Some(f) => bail!("{}: format `{f}`, expected `{REPLAY_FORMAT}`", path.display()),
            None => bail!("{}: no `format` field: not a replay record ({REPLAY_FORMAT})", path.display()),
        }
        let r: Self = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if r.steps.is_empty() {
            bail!("{}: a replay record without steps", path.display());
        }
        Ok(r)
    }
}

/// The replay record `vfnav replay IN` means: `IN` itself when it is a file; in a folder its
/// `replay.json` (`vfnav navigate`), else its one `*.replay.json` (`vfnav eval --plots`), else
/// `episode` chosen among them.
pub fn find_replay(input: &Path, episode: Option<&str>) -> anyhow::Result<PathBuf> {
    if input.is_file() {
        return Ok(input.to_path_buf());
    }
    if !input.is_dir() {
        bail!("{}: no such file or folder", input.display());
    }
    let plain = input.join("replay.json");
    if episode.is_none() && plain.is_file() {
        return Ok(plain);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(input)
        .with_context(|| format!("reading {}", input.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(".replay.json")))
        .collect();
    found.sort();
    let names: Vec<String> = found
        .iter()
        .filter_map(|p| {
            p.file_name().and_then(|n| n.to_str()).map(|n| n.trim_end_matches(".replay.json").to_string())
        })
        .collect();
    if let Some(e) = episode {
        return found
            .into_iter()
            .zip(&names)
            .find(|(_, n)| n.as_str() == e)
            .map(|(p, _)| p)
            .with_context(|| format!("{}: no episode `{e}`; there are {}", input.display(), list(&names)));
    }
    match found.len() {
        0 => bail!(
            "{}: no replay.json or *.replay.json (written by `vfnav navigate --out` and `vfnav eval --plots`)",
            input.display()
        ),
        1 => Ok(found.remove(0)),
        _ => bail!(
            "{}: {} episodes; choose one with --episode ({})",
            input.display(),
            found.len(),
            list(&names)
        ),
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    let mut s = names.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 6 {
        s += &format!(", … ({} in all)", names.len());
    }
    s
}

const PAGE: &str = include_str!("replay.html");

/// The self-contained HTML page of `replay`.
pub fn page(replay: &Replay) -> anyhow::Result<String> {
    // Inside a <script> element only `</` can end it early: escape it.
    let json = serde_json::to_string(replay)?.replace("</", "<\\/");
    let title = format!("{} on {}", replay.method, replay.plan);
    let title = title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    Ok(PAGE.replace("{{TITLE}}", &title).replace("{{DATA}}", &json))
}

/// `vfnav replay`: the page of the record `input` means (see [`find_replay`]) into `out`.
pub fn write_page(input: &Path, episode: Option<&str>, out: &Path) -> anyhow::Result<(PathBuf, usize)> {
    let path = find_replay(input, episode)?;
    let r = Replay::read(&path)?;
    crate::files::write_atomic(out, &page(&r)?)?;
    Ok((path, r.steps.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), enc);
        }
    }

    #[test]
    fn pooling_keeps_the_peak_in_its_cell() {
        let mut values = vec![0.0f32; 200 * 100];
        values[57 * 200 + 151] = 0.5;
        values[3 * 200 + 4] = 0.25;
        let s = LocSnapshot { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 200, ny: 100, scores: None, activity: None };
        let (g, f) = heat_grid(&s);
        assert_eq!((f, g.nx, g.ny), (3, 67, 34));
        assert!((g.cell_m - 0.3).abs() < 1e-12);
        let b = pooled(&values, &s, f, false);
        assert_eq!(b.len(), (67 * 34usize).div_ceil(3) * 4);
        // Decode by hand: the peak's cell is 255, the quarter's 128, the rest 0.
        let decoded: Vec<u8> = {
            let a = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
            let v: Vec<u32> = b
                .bytes()
                .filter(|&c| c != b'=')
                .map(|c| a.iter().position(|&x| x == c).unwrap() as u32)
                .collect();
            let mut out = Vec::new();
            for c in v.chunks(4) {
                let n = c.iter().enumerate().fold(0u32, |n, (k, &x)| n | (x << (18 - 6 * k)));
                for k in 0..c.len() - 1 {
                    out.push((n >> (16 - 8 * k)) as u8);
                }
            }
            out
        };
        assert_eq!(decoded.len(), 67 * 34);
        assert_eq!(decoded[(57 / 3) * 67 + 151 / 3], 255);
        assert_eq!(decoded[67 + 1], 128);
        assert_eq!(decoded.iter().filter(|&&v| v > 0).count(), 2);
    }

    #[test]
    fn the_page_holds_its_record_and_cannot_be_cut_short_by_it() {
        let mut r = Replay {
            format: REPLAY_FORMAT.into(),
            plan: "a</script><b>".into(),
            method: "vfnav".into(),
            caption: vec![],
            walls: vec![],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            goal: [0.0, 0.0],
            topo_path: vec![],
            heat: None,
            steps: vec![],
        };
        r.caption.push("</script>".into());
        let p = page(&r).unwrap();
        assert_eq!(p.matches("</script>").count(), PAGE.matches("</script>").count());
        assert!(p.contains("vfnav on a&lt;/script&gt;&lt;b&gt;"));
        assert!(!p.contains("{{DATA}}") && !p.contains("{{TITLE}}"));
    }

    #[test]
    fn a_folder_of_many_episodes_asks_which_one() {
        let dir = tempfile::tempdir().unwrap();
        assert!(find_replay(dir.path(), None).unwrap_err().to_string().contains("no replay.json"));
        for n in ["vfnav-h-000", "vfnav-h-001"] {
            std::fs::write(dir.path().join(format!("{n}.replay.json")), "{}").unwrap();
        }
        let e = find_replay(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("--episode") && e.contains("vfnav-h-001"), "{e}");
        assert!(find_replay(dir.path(), Some("vfnav-h-001")).unwrap().ends_with("vfnav-h-001.replay.json"));
        assert!(find_replay(dir.path(), Some("x")).unwrap_err().to_string().contains("no episode `x`"));
        let f = dir.path().join("vfnav-h-000.replay.json");
        assert!(Replay::read(&f).unwrap_err().to_string().contains("no `format` field"));
    }
}
