//! `vfnav robustness`: the benchmark's plans under one factor at a time (docs/PROTOCOL.md,
//! "Robustness suite"): one `vfnav eval` run per row, each resumable, then one table
//! (`robustness.md`), one JSON file of the rows and one picture of success, SPL and localization
//! against the factors.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use vfnav_floorplan::text;
use vfnav_metrics::NavResults;
use vfnav_nav::{Init, Method};

use crate::config::RunConfig;
use crate::files::write_atomic;
use crate::nav_eval::{EvalJob, eval, provenance_of};
use crate::perturb::Perturbation;

/// One row of the suite: a factor at one level.
#[derive(Clone, Debug, PartialEq)]
pub struct RowSpec {
    /// The row's name: its results file is `NAME.json`.
    pub name: &'static str,
    /// The factor, as the table says it.
    pub factor: &'static str,
    /// The level, as the table says it.
    pub level: &'static str,
    /// A robot, map, furniture or camera change.
    pub perturb: Perturbation,
    /// A door of each episode's path shut at run time.
    pub shut_door: bool,
    /// The robot carried to another room halfway.
    pub kidnap: bool,
    /// The localization start.
    pub init: Init,
}

const fn row(
    name: &'static str,
    factor: &'static str,
    level: &'static str,
    perturb: Perturbation,
) -> RowSpec {
    RowSpec { name, factor, level, perturb, shut_door: false, kidnap: false, init: Init::Known }
}

/// The suite's rows, in the table's order. The first is the reference every other row changes one
/// thing of.
pub fn rows() -> Vec<RowSpec> {
    use Perturbation as P;
    vec![
        row("baseline", "none (the benchmark as it is)", "", P::None),
        row("noise-2", "odometry and actuation noise", "× 2", P::Noise(2.0)),
        row("noise-3", "odometry and actuation noise", "× 3", P::Noise(3.0)),
        row("noise-5", "odometry and actuation noise", "× 5", P::Noise(5.0)),
        row("wall-shift-0.1", "map walls shifted", "0.1 m", P::WallShift(0.1)),
        row("wall-shift-0.2", "map walls shifted", "0.2 m", P::WallShift(0.2)),
        row("wall-shift-0.3", "map walls shifted", "0.3 m", P::WallShift(0.3)),
        row("door-missing", "a door missing from the map", "1 door", P::DoorMissing),
        row("extra-wall", "a wall in the map, not in the building", "1 m wall", P::ExtraWall),
        RowSpec {
            shut_door: true,
            ..row("shut-door", "a door of the path shut at run time", "1 door", P::None)
        },
        row("furniture-0", "furniture density", "× 0", P::Furniture(0.0)),
        row("furniture-2", "furniture density", "× 2", P::Furniture(2.0)),
        row("exposure-0.5", "camera exposure", "× 0.5", P::Exposure(0.5)),
        row("exposure-1.6", "camera exposure", "× 1.6", P::Exposure(1.6)),
        row("blur-2", "camera blur", "2 box passes", P::Blur(2)),
        row("pixel-noise-8", "camera sensor noise", "σ 8 levels", P::PixelNoise(8.0)),
        RowSpec { kidnap: true, ..row("kidnap", "kidnapped halfway (relocalization on)", "", P::None) },
        RowSpec { init: Init::Global, ..row("global", "unknown start (--init global)", "", P::None) },
    ]
}

/// What `vfnav robustness` is asked to do.
#[derive(Clone, Debug)]
pub struct RobustnessJob {
    /// Plan files or folders (the benchmark's).
    pub plans: Vec<PathBuf>,
    /// The output folder: one results file per row, `robustness.json`, `.md` and `.png`.
    pub out: PathBuf,
    /// The method.
    pub method: Method,
    /// Episodes per plan and row.
    pub episodes_per_plan: u64,
    /// Seed (the same episodes in every row).
    pub seed: u64,
    /// Models folder.
    pub models: PathBuf,
    /// The navigator's options (`--config`); the kidnap row also relocalizes after a known start.
    pub config: RunConfig,
    /// Batched episodes per core (`vfnav eval --batch`).
    pub batch: usize,
    /// Only these rows (names of [`rows`]); empty: all.
    pub only: Vec<String>,
}

/// One row's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowResult {
    /// The row's name.
    pub name: String,
    /// The factor.
    pub factor: String,
    /// Its level.
    pub level: String,
    /// Episodes.
    pub episodes: u64,
    /// Success rate.
    pub success: f64,
    /// SPL.
    pub spl: f64,
    /// Mean position error of the estimate, m (a localizing method).
    pub t_error_m: Option<f64>,
    /// Share of steps with the estimate within 1 m.
    pub recall_1m: Option<f64>,
    /// Of the episodes that had to find the pose (kidnap, unknown start): found within 30 and 50
    /// steps.
    pub fix_within_30: Option<f64>,
    /// See `fix_within_30`.
    pub fix_within_50: Option<f64>,
    /// Episodes whose every way was shut, and of them those the robot ended by reporting it.
    pub no_way: Option<[u64; 2]>,
    /// The row's results file.
    pub results: String,
}

impl RowResult {
    fn of(spec: &RowSpec, r: &NavResults, file: &Path) -> Self {
        let loc = r.localization.as_ref();
        let fix = r.fix.filter(|f| f.episodes > 0);
        let share = |n: u64| fix.map(|f| n as f64 / f.episodes as f64);
        Self {
            name: spec.name.into(),
            factor: spec.factor.into(),
            level: spec.level.into(),
            episodes: r.episodes,
            success: r.success_rate,
            spl: r.spl,
            t_error_m: loc.map(|l| l.t_error_m),
            recall_1m: loc.map(|l| l.recall_1m),
            fix_within_30: fix.and_then(|f| share(f.within_30)),
            fix_within_50: fix.and_then(|f| share(f.within_50)),
            no_way: spec.shut_door.then(|| r.no_way.map_or([0, 0], |n| [n.episodes, n.reported])),
            results: file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        }
    }
}

/// The `vfnav eval` job of one row.
fn row_job(job: &RobustnessJob, spec: &RowSpec) -> EvalJob {
    let mut config = job.config.clone();
    if spec.kidnap {
        config.navigator.relocalize.after_known_start = true;
    }
    EvalJob {
        plans: job.plans.clone(),
        method: job.method,
        episodes_per_plan: job.episodes_per_plan,
        seed: job.seed,
        out: job.out.join(format!("{}.json", spec.name)),
        init: spec.init,
        models: job.models.clone(),
        plots: None,
        shard: None,
        config,
        max_steps: 500,
        max_steps_per_m: None,
        min_geodesic_m: None,
        shut_door: spec.shut_door,
        kidnap: spec.kidnap,
        perturb: spec.perturb,
        batch: job.batch,
    }
}

/// Runs every row not yet done (a row's results file is kept when it holds exactly this row's
/// run; an interrupted row resumes from its partial file), then writes the table, the rows and
/// the picture.
pub fn robustness(job: &RobustnessJob) -> anyhow::Result<Vec<RowResult>> {
    let all = rows();
    for name in &job.only {
        if !all.iter().any(|r| r.name == name) {
            let names: Vec<_> = all.iter().map(|r| r.name).collect();
            bail!("--rows: no row `{name}`; the rows are {}", names.join(", "));
        }
    }
    let chosen: Vec<&RowSpec> =
        all.iter().filter(|r| job.only.is_empty() || job.only.iter().any(|n| n == r.name)).collect();
    let localizes = job.method.localization().is_visual() && !job.config.true_pose;
    std::fs::create_dir_all(&job.out).with_context(|| format!("creating {}", job.out.display()))?;
    let mut out = Vec::new();
    for (k, spec) in chosen.iter().enumerate() {
        if spec.init == Init::Global && !localizes {
            println!(
                "[{}/{}] {}: skipped ({} does not localize from images)",
                k + 1,
                chosen.len(),
                spec.name,
                job.method.name()
            );
            continue;
        }
        let ej = row_job(job, spec);
        let expected = provenance_of(&ej)?;
        let kept = std::fs::read_to_string(&ej.out)
            .ok()
            .and_then(|t| NavResults::from_json(&ej.out.display().to_string(), &t).ok())
            .filter(|r| r.provenance.as_ref() == Some(&expected) && r.method == job.method.name());
        let r = match kept {
            Some(r) => {
                println!("[{}/{}] {}: kept {}", k + 1, chosen.len(), spec.name, ej.out.display());
                r
            }
            None => {
                println!("[{}/{}] {} ({} {})", k + 1, chosen.len(), spec.name, spec.factor, spec.level);
                eval(&ej).with_context(|| format!("robustness row {}", spec.name))?
            }
        };
        let row = RowResult::of(spec, &r, &ej.out);
        println!("  {}", row_line(&row));
        out.push(row);
    }
    write_atomic(&job.out.join("robustness.json"), &(serde_json::to_string_pretty(&out)? + "\n"))?;
    write_atomic(&job.out.join("robustness.md"), &table(&out, job))?;
    let png = job.out.join("robustness.png");
    picture(
        &out,
        &format!("{} on {} episodes per plan, seed {}", job.method.name(), job.episodes_per_plan, job.seed),
    )
    .save(&png)
    .with_context(|| format!("writing {}", png.display()))?;
    Ok(out)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.digits$}"))
}

/// A row as one line.
pub fn row_line(r: &RowResult) -> String {
    let what = if r.level.is_empty() { r.factor.clone() } else { format!("{} {}", r.factor, r.level) };
    let mut s = format!(
        "{what}: success {:.3}, SPL {:.3}, pose error {} m, recall@1m {}",
        r.success,
        r.spl,
        opt(r.t_error_m, 2),
        opt(r.recall_1m, 3)
    );
    if r.fix_within_30.is_some() {
        s += &format!(
            ", pose found within 30 / 50 steps {} / {}",
            opt(r.fix_within_30, 2),
            opt(r.fix_within_50, 2)
        );
    }
    if let Some([n, said]) = r.no_way {
        s += &format!(", {said} of {n} episodes without a way reported it");
    }
    s
}

/// The rows as a Markdown table.
pub fn table(rows: &[RowResult], job: &RobustnessJob) -> String {
    let mut s = format!(
        "`vfnav robustness` — {}, {} episodes per plan, seed {}\n\n| factor | level | episodes | success | SPL | pose error (m) | recall at 1 m | pose found ≤ 30 / ≤ 50 steps | no way: reported |\n|---|---|---|---|---|---|---|---|---|\n",
        job.method.name(),
        job.episodes_per_plan,
        job.seed
    );
    for r in rows {
        let fix = if r.fix_within_30.is_some() {
            format!("{} / {}", opt(r.fix_within_30, 2), opt(r.fix_within_50, 2))
        } else {
            "–".into()
        };
        let no_way = r.no_way.map_or_else(|| "–".into(), |[n, said]| format!("{said} of {n}"));
        s += &format!(
            "| {} | {} | {} | {:.3} | {:.3} | {} | {} | {fix} | {no_way} |\n",
            r.factor,
            r.level,
            r.episodes,
            r.success,
            r.spl,
            opt(r.t_error_m, 2),
            opt(r.recall_1m, 3)
        );
    }
    s
}

/// One line per row: success (black), SPL (blue) and recall at 1 m (red) on a 0–1 axis, the
/// baseline's success as a dashed line, and the pose error written beside.
pub fn picture(rows: &[RowResult], title: &str) -> image::RgbImage {
    let label_w = 8 * 44;
    let (plot_w, row_h, top) = (420u32, 18u32, 44u32);
    let width = label_w + plot_w + 40 + 8 * 14;
    let height = top + row_h * rows.len().max(1) as u32 + 40;
    let mut img = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    // The axis starts at the tick below the lowest figure (at most 0.6): the rows differ by
    // tenths, not by the whole range.
    let lowest = rows
        .iter()
        .flat_map(|r| [Some(r.success), Some(r.spl), r.recall_1m])
        .flatten()
        .fold(1.0f64, f64::min);
    let lo = ((lowest * 5.0).floor() / 5.0).clamp(0.0, 0.6);
    let x_of = |v: f64| {
        label_w as i64 + 10 + (((v - lo) / (1.0 - lo)).clamp(0.0, 1.0) * plot_w as f64).round() as i64
    };
    text(&mut img, 6, 6, title, [0, 0, 0], 1);
    let put = |img: &mut image::RgbImage, x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    // Axis with ticks every 0.2.
    let axis_y = (top + row_h * rows.len() as u32 + 4) as i64;
    for x in x_of(0.0)..=x_of(1.0) {
        put(&mut img, x, axis_y, [0, 0, 0]);
    }
    let ticks = ((1.0 - lo) * 10.0).round() as usize;
    for t in 0..=ticks {
        let v = lo + t as f64 / 10.0;
        let x = x_of(v);
        for y in top as i64 - 4..axis_y {
            if y % 4 == 0 {
                put(&mut img, x, y, [215, 215, 215]);
            }
        }
        text(&mut img, x - 12, axis_y + 6, &format!("{v:.1}"), [0, 0, 0], 1);
    }
    if let Some(b) = rows.first() {
        let x = x_of(b.success);
        for y in (top as i64 - 4..axis_y).step_by(2) {
            put(&mut img, x, y, [90, 90, 90]);
        }
    }
    let dot = |img: &mut image::RgbImage, x: i64, y: i64, c: [u8; 3]| {
        for dy in -3i64..=3 {
            for dx in -3i64..=3 {
                if dx * dx + dy * dy <= 9 {
                    put(img, x + dx, y + dy, c);
                }
            }
        }
    };
    for (k, r) in rows.iter().enumerate() {
        let y = (top + row_h * k as u32) as i64;
        let label = if r.level.is_empty() { r.factor.clone() } else { format!("{} {}", r.factor, r.level) };
        let label: String = label.chars().take(43).collect();
        text(&mut img, 6, y - 3, &label, [0, 0, 0], 1);
        if let Some(v) = r.recall_1m {
            dot(&mut img, x_of(v), y, [200, 30, 30]);
        }
        dot(&mut img, x_of(r.spl), y, [30, 80, 200]);
        dot(&mut img, x_of(r.success), y, [0, 0, 0]);
        if let Some(e) = r.t_error_m {
            text(&mut img, x_of(1.0) + 14, y - 3, &format!("{e:.2} m"), [120, 120, 120], 1);
        }
    }
    let key = [
        ("success".to_string(), [0, 0, 0]),
        ("SPL".to_string(), [30, 80, 200]),
        ("steps within 1 m".to_string(), [200, 30, 30]),
        ("baseline success (dashed); grey: mean pose error".to_string(), [90, 90, 90]),
    ];
    let mut x = 6i64;
    let ky = 24i64;
    for (s, c) in &key {
        dot(&mut img, x + 4, ky + 3, *c);
        text(&mut img, x + 12, ky, s, [0, 0, 0], 1);
        x += 12 + 8 * s.chars().count() as i64 + 16;
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(name: &str, success: f64) -> RowResult {
        RowResult {
            name: name.into(),
            factor: name.into(),
            level: "× 2".into(),
            episodes: 10,
            success,
            spl: success * 0.8,
            t_error_m: Some(0.2),
            recall_1m: Some(0.9),
            fix_within_30: None,
            fix_within_50: None,
            no_way: Some([2, 1]),
            results: format!("{name}.json"),
        }
    }

    #[test]
    fn every_row_names_a_distinct_file_and_changes_one_thing() {
        let rows = rows();
        let mut names: Vec<_> = rows.iter().map(|r| r.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), rows.len());
        assert_eq!(rows[0].perturb, Perturbation::None);
        for r in &rows[1..] {
            let changes = usize::from(r.perturb != Perturbation::None)
                + usize::from(r.shut_door)
                + usize::from(r.kidnap)
                + usize::from(r.init != Init::Known);
            assert_eq!(changes, 1, "{}", r.name);
        }
    }

    #[test]
    fn the_picture_puts_each_figure_where_its_value_is() {
        let rows = vec![result("a", 1.0), result("b", 0.0)];
        let img = picture(&rows, "t");
        // Success 1.0 of the first row: a black dot at the axis' right end; row b's success 0.0
        // a black dot at its left end; nothing black at the first row's left end.
        let (label_w, plot_w, top, row_h) = (8 * 44, 420, 44, 18);
        let black = |x: u32, y: u32| img.get_pixel(x, y).0 == [0, 0, 0];
        // The axis runs 0–1 here (a row at 0).
        assert!(black(label_w + 10 + plot_w, top));
        assert!(black(label_w + 10, top + row_h));
        assert!(!black(label_w + 10, top));
        // Figures all above 0.7: the axis starts at 0.6, so 0.8 sits at a quarter.
        let high = vec![result("a", 1.0), result("b", 0.875)];
        let img = picture(&high, "t");
        let black = |x: u32, y: u32| img.get_pixel(x, y).0 == [0, 0, 0];
        assert!(black(label_w + 10 + plot_w * 275 / 400, top + row_h));
        assert!(!black(label_w + 10 + plot_w / 2, top + row_h));
        let t = table(
            &rows,
            &RobustnessJob {
                plans: vec![],
                out: PathBuf::new(),
                method: Method::Vfnav,
                episodes_per_plan: 10,
                seed: 0,
                models: PathBuf::new(),
                config: RunConfig::default(),
                batch: 1,
                only: vec![],
            },
        );
        assert!(t.contains("| b | × 2 | 10 | 0.000 | 0.000 | 0.20 | 0.900 | – | 1 of 2 |"), "{t}");
    }
}
