//! What a real deployment meets and the benchmark never shows, one factor at a time
//! (`vfnav eval --perturb`, `vfnav robustness`): more odometry and actuation noise, a map that is
//! wrong (walls off, a door of the building missing from the plan, a wall in the plan that is not
//! in the building), more or less furniture, and a camera that is not the simulator's.
//!
//! A map error changes what the navigator is given, never the world: the robot drives in the
//! plan's own building, localizes and plans in the wrong plan.

use std::fmt;
use std::str::FromStr;

use anyhow::{Context, bail};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Building, BuildingParams, Door, FloorPlan, Point, Wall};
use vfnav_sim::photo::CameraEffects;
use vfnav_sim::{FurnishParams, RobotParams, stable_hash};

/// One factor of the robustness suite, applied to every episode of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "factor", content = "value", rename_all = "kebab-case")]
pub enum Perturbation {
    /// Nothing changed.
    #[default]
    None,
    /// Odometry and actuation noise (every σ of [`RobotParams`]) times this factor; the
    /// localizer's model keeps the paper's.
    Noise(f64),
    /// Every wall corner of the map moved by this distance, metres, in a direction that turns
    /// smoothly across the plan (corners within 0.3 m of each other move together) (neighbouring rooms grow, shrink and shift differently; walls
    /// stay joined, doors and windows stay on their walls).
    WallShift(f64),
    /// The building has a door the map does not: a 0.9 m opening in a wall between two rooms.
    DoorMissing,
    /// The map has a 1 m wall the building does not, standing out of a room's wall.
    ExtraWall,
    /// Furniture density times this factor (0: empty rooms).
    Furniture(f64),
    /// Every picture's exposure times this gain (0.5: half as bright, clipped highlights above 1).
    Exposure(f32),
    /// Every picture blurred by this many passes of a 3 × 3 box filter.
    Blur(usize),
    /// Sensor noise on every picture, grey levels (σ), drawn anew each step.
    PixelNoise(f32),
}

impl fmt::Display for Perturbation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::Noise(k) => write!(f, "noise={k}"),
            Self::WallShift(m) => write!(f, "wall-shift={m}"),
            Self::DoorMissing => write!(f, "door-missing"),
            Self::ExtraWall => write!(f, "extra-wall"),
            Self::Furniture(k) => write!(f, "furniture={k}"),
            Self::Exposure(g) => write!(f, "exposure={g}"),
            Self::Blur(n) => write!(f, "blur={n}"),
            Self::PixelNoise(s) => write!(f, "pixel-noise={s}"),
        }
    }
}

/// The factors `--perturb` takes, for error messages.
pub const PERTURBATIONS: &str = "none, noise=K (0–20), wall-shift=M (0–1 m), door-missing, extra-wall, furniture=K (0–5), exposure=G (0.05–5), blur=N (0–5), pixel-noise=S (0–100)";

impl FromStr for Perturbation {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> anyhow::Result<Self> {
        let (name, value) = match s.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (s.trim(), None),
        };
        let num = |lo: f64, hi: f64| -> anyhow::Result<f64> {
            let v = value.with_context(|| {
                format!("--perturb {name} needs a value ({name}=…); one of {PERTURBATIONS}")
            })?;
            let x: f64 = v.parse().map_err(|_| anyhow::anyhow!("--perturb {name}={v}: not a number"))?;
            if !(x.is_finite() && (lo..=hi).contains(&x)) {
                bail!("--perturb {name}={v}: must be in [{lo}, {hi}]");
            }
            Ok(x)
        };
        let flag = |p: Perturbation| -> anyhow::Result<Perturbation> {
            match value {
                None => Ok(p),
                Some(v) => bail!("--perturb {name} takes no value (got ={v})"),
            }
        };
        Ok(match name {
            "none" => flag(Self::None)?,
            "noise" => Self::Noise(num(0.0, 20.0)?),
            "wall-shift" => Self::WallShift(num(0.0, 1.0)?),
            "door-missing" => flag(Self::DoorMissing)?,
            "extra-wall" => flag(Self::ExtraWall)?,
            "furniture" => Self::Furniture(num(0.0, 5.0)?),
            "exposure" => Self::Exposure(num(0.05, 5.0)? as f32),
            "blur" => {
                let n = num(0.0, 5.0)?;
                if n.fract() != 0.0 {
                    bail!("--perturb blur={n}: a whole number of passes");
                }
                Self::Blur(n as usize)
            }
            "pixel-noise" => Self::PixelNoise(num(0.0, 100.0)? as f32),
            other => bail!("--perturb `{other}`: unknown factor; one of {PERTURBATIONS}"),
        })
    }
}

/// The plans of a perturbed run: the building the robot drives in, and the map it is given.
#[derive(Clone, Debug)]
pub struct PerturbedPlans {
    /// The world's plan.
    pub world: FloorPlan,
    /// The navigator's plan (the same as `world` unless the factor is a map error).
    pub map: FloorPlan,
    /// What was changed, for the log: `None` when the factor leaves the plans alone.
    pub change: Option<String>,
}

impl Perturbation {
    /// The robot's noise under this factor.
    pub fn robot(&self, base: RobotParams) -> RobotParams {
        match *self {
            Self::Noise(k) => RobotParams {
                actuation_dist_sigma_m: base.actuation_dist_sigma_m * k,
                actuation_rot_sigma_rad: base.actuation_rot_sigma_rad * k,
                odom_dist_sigma_m: base.odom_dist_sigma_m * k,
                odom_turn_sigma_rad: base.odom_turn_sigma_rad * k,
                odom_dir_sigma_rad: base.odom_dir_sigma_rad * k,
                ..base
            },
            _ => base,
        }
    }

    /// The camera effects under this factor (`None`: the simulator's own pictures).
    pub fn effects(&self, seed: u64) -> Option<CameraEffects> {
        let e = CameraEffects { seed, ..CameraEffects::none() };
        match *self {
            Self::Exposure(g) => Some(CameraEffects { exposure: g, ..e }),
            Self::Blur(n) => Some(CameraEffects { blur: n, ..e }),
            Self::PixelNoise(s) => Some(CameraEffects { noise: s, ..e }),
            _ => None,
        }
    }

    /// How the world is furnished under this factor.
    pub fn furnish(&self) -> FurnishParams {
        let base = FurnishParams::default();
        match *self {
            Self::Furniture(k) => FurnishParams { density: base.density * k, ..base },
            _ => base,
        }
    }

    /// The world's and the map's plans under this factor, drawn from `seed` (and the plan's
    /// name). Fails when the plan has no place for the change (no wall between two rooms for a
    /// door, say), naming the plan.
    pub fn plans(&self, plan: &FloorPlan, seed: u64) -> anyhow::Result<PerturbedPlans> {
        let same = |change| PerturbedPlans { world: plan.clone(), map: plan.clone(), change };
        let seed = stable_hash(format!("{}/{seed}/{self}", plan.name).as_bytes());
        Ok(match *self {
            Self::WallShift(m) if m > 0.0 => {
                let map = shift_walls(plan, m, seed);
                check_plan(&map)
                    .with_context(|| format!("plan {} with its walls shifted {m} m", plan.name))?;
                PerturbedPlans { map, ..same(Some(format!("map walls shifted {m} m"))) }
            }
            Self::DoorMissing => {
                let (world, at) = with_extra_door(plan, seed)?;
                check_plan(&world).with_context(|| format!("plan {} with a door added", plan.name))?;
                let change = format!("building has a door at ({:.2}, {:.2}) the map lacks", at[0], at[1]);
                PerturbedPlans { world, map: plan.clone(), change: Some(change) }
            }
            Self::ExtraWall => {
                let (map, w) = with_extra_wall(plan, seed)?;
                check_plan(&map).with_context(|| format!("plan {} with a wall added", plan.name))?;
                let change = format!(
                    "map has a wall ({:.2}, {:.2})–({:.2}, {:.2}) the building lacks",
                    w.a[0], w.a[1], w.b[0], w.b[1]
                );
                PerturbedPlans { map, ..same(Some(change)) }
            }
            _ => same(None),
        })
    }
}

fn check_plan(plan: &FloorPlan) -> anyhow::Result<()> {
    plan.validate()?;
    Building::new(plan.clone(), BuildingParams::default())?;
    Ok(())
}

/// The displacement field of [`Perturbation::WallShift`]: length `m` everywhere, its direction
/// turning by up to a right angle every 3 m (two plane waves of random directions, 24 m long).
fn shift_field(m: f64, seed: u64) -> impl Fn(Point) -> Point {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = std::f64::consts::TAU / 24.0;
    let dirs: [f64; 2] =
        [rng.random_range(0.0..std::f64::consts::TAU), rng.random_range(0.0..std::f64::consts::TAU)];
    let phase: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    move |p: Point| {
        let th = phase + dirs.iter().map(|d| k * (p[0] * d.cos() + p[1] * d.sin())).sum::<f64>();
        [p[0] + m * th.cos(), p[1] + m * th.sin()]
    }
}

/// Where `p` lies along the wall `w`: the parameter of its projection, and its distance from the
/// wall's line.
fn along(w: &Wall, p: Point) -> (f64, f64) {
    let d = [w.b[0] - w.a[0], w.b[1] - w.a[1]];
    let len2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
    let t = ((p[0] - w.a[0]) * d[0] + (p[1] - w.a[1]) * d[1]) / len2;
    let q = [w.a[0] + t * d[0], w.a[1] + t * d[1]];
    (t, (p[0] - q[0]).hypot(p[1] - q[1]))
}

/// The wall an opening `a`–`b` lies on, if any, with the two ends' parameters along it.
fn host_wall(walls: &[Wall], a: Point, b: Point) -> Option<(usize, f64, f64)> {
    let mut best: Option<(usize, f64, f64, f64)> = None;
    for (i, w) in walls.iter().enumerate() {
        let (ta, da) = along(w, a);
        let (tb, db) = along(w, b);
        let off = da.max(db);
        let inside = ta.min(tb) > -0.05 && ta.max(tb) < 1.05;
        if inside && off <= w.thickness / 2.0 + 0.05 && best.is_none_or(|b| off < b.3) {
            best = Some((i, ta, tb, off));
        }
    }
    best.map(|(i, ta, tb, _)| (i, ta, tb))
}

/// The wall whose inside (not its ends) the end `p` of wall `own` meets, within the wall's
/// thickness: a T-junction. The parameter along it and the end's offset from its centre line.
fn junction(walls: &[Wall], own: usize, p: Point) -> Option<(usize, f64, Point)> {
    walls.iter().enumerate().find_map(|(j, w)| {
        let len = (w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]);
        let (t, off) = along(w, p);
        let q = [w.a[0] + t * (w.b[0] - w.a[0]), w.a[1] + t * (w.b[1] - w.a[1])];
        let inside = t * len > 0.05 && (1.0 - t) * len > 0.05;
        (j != own && off <= w.thickness / 2.0 + 0.05 && inside).then_some((j, t, [p[0] - q[0], p[1] - q[1]]))
    })
}

/// `plan` with every wall corner moved by `m` metres (see [`Perturbation::WallShift`]); a wall
/// ending on another's side (a T-junction) keeps its end there, doors and windows keep their
/// places along their walls, room labels move with the field.
pub fn shift_walls(plan: &FloorPlan, m: f64, seed: u64) -> FloorPlan {
    let f = shift_field(m, seed);
    let lerp = |a: Point, b: Point, t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    // Ends within 0.3 m of each other (a corner drawn as two ends a wall's thickness apart) move
    // by the field at the first of them: the corner stays closed.
    let mut anchors: Vec<Point> = Vec::new();
    let mut moved = |p: Point| -> Point {
        let a = match anchors.iter().find(|a| (a[0] - p[0]).hypot(a[1] - p[1]) <= 0.3) {
            Some(a) => *a,
            None => {
                anchors.push(p);
                p
            }
        };
        let q = f(a);
        [p[0] + q[0] - a[0], p[1] + q[1] - a[1]]
    };
    let mut walls: Vec<Wall> =
        plan.walls.iter().map(|w| Wall { a: moved(w.a), b: moved(w.b), ..w.clone() }).collect();
    type End = Option<(usize, f64, Point)>;
    let ends: Vec<[End; 2]> = plan
        .walls
        .iter()
        .enumerate()
        .map(|(i, w)| [junction(&plan.walls, i, w.a), junction(&plan.walls, i, w.b)])
        .collect();
    // A junction's host may itself end on another wall: a few passes settle chains of them.
    for _ in 0..6 {
        for (i, e) in ends.iter().enumerate() {
            if let Some((j, t, o)) = e[0] {
                let q = lerp(walls[j].a, walls[j].b, t);
                walls[i].a = [q[0] + o[0], q[1] + o[1]];
            }
            if let Some((j, t, o)) = e[1] {
                let q = lerp(walls[j].a, walls[j].b, t);
                walls[i].b = [q[0] + o[0], q[1] + o[1]];
            }
        }
    }
    // An opening on a wall keeps its place along it; one bridging a gap between walls moves with
    // the wall ends it meets (the same anchors), so it still closes the gap.
    let mut out = plan.clone();
    let openings = out.doors.iter_mut().map(|d| (&mut d.a, &mut d.b));
    for (a, b) in openings.chain(out.windows.iter_mut().map(|w| (&mut w.a, &mut w.b))) {
        match host_wall(&plan.walls, *a, *b) {
            Some((i, ta, tb)) => {
                (*a, *b) = (lerp(walls[i].a, walls[i].b, ta), lerp(walls[i].a, walls[i].b, tb));
            }
            None => (*a, *b) = (moved(*a), moved(*b)),
        }
    }
    for r in &mut out.rooms {
        r.at = f(r.at);
    }
    // A short wall between two ends on the same wall's side can shrink to a point: nothing left.
    out.walls = walls.into_iter().filter(|w| (w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]) > 1e-3).collect();
    out
}

/// The doors' and windows' spans of `plan`.
fn openings(plan: &FloorPlan) -> Vec<(Point, Point)> {
    plan.doors.iter().map(|d| (d.a, d.b)).chain(plan.windows.iter().map(|w| (w.a, w.b))).collect()
}

/// Whether a door or window of `openings` lies on wall `w` within `half_m` metres of the point
/// at parameter `t` along it.
fn opening_near(openings: &[(Point, Point)], w: &Wall, t: f64, half_m: f64) -> bool {
    let half = half_m / (w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]);
    openings.iter().any(|&(a, b)| {
        let (ta, da) = along(w, a);
        let (tb, db) = along(w, b);
        da.max(db) <= w.thickness / 2.0 + 0.05 && ta.max(tb) > t - half && ta.min(tb) < t + half
    })
}

/// Walls of `plan` at least `min_len` long whose middle `clear` metres hold no door or window,
/// with their length, unit direction and unit normal.
fn clear_walls(plan: &FloorPlan, min_len: f64, clear: f64) -> Vec<(usize, f64, Point, Point)> {
    let openings = openings(plan);
    let mut out = Vec::new();
    for (i, w) in plan.walls.iter().enumerate() {
        let len = (w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]);
        if len < min_len || opening_near(&openings, w, 0.5, clear / 2.0) {
            continue;
        }
        let u = [(w.b[0] - w.a[0]) / len, (w.b[1] - w.a[1]) / len];
        out.push((i, len, u, [-u[1], u[0]]));
    }
    out
}

/// `plan` with a 0.9 m door in the middle of a wall between two rooms, drawn from `seed` among
/// the walls with room for it; and the door's centre.
pub fn with_extra_door(plan: &FloorPlan, seed: u64) -> anyhow::Result<(FloorPlan, Point)> {
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let mut candidates = Vec::new();
    // Walls of 1.8 m with 1.6 m clear first; in small apartments 1.2 m with 1.0 m clear, and
    // looking 0.6 m past the wall (a partition drawn as two walls side by side).
    for (min_len, clear, past) in [(1.8, 1.6, 0.3), (1.2, 1.0, 0.3), (1.2, 1.0, 0.6)] {
        for (i, _, u, n) in clear_walls(plan, min_len, clear) {
            let w = &plan.walls[i];
            let mid = [(w.a[0] + w.b[0]) / 2.0, (w.a[1] + w.b[1]) / 2.0];
            let off = w.thickness / 2.0 + past;
            let side = |s: f64| building.room_at([mid[0] + s * off * n[0], mid[1] + s * off * n[1]]);
            if let (Some(r1), Some(r2)) = (side(1.0), side(-1.0))
                && r1 != r2
            {
                candidates.push((mid, u));
            }
        }
        if !candidates.is_empty() {
            break;
        }
    }
    if candidates.is_empty() {
        bail!("plan {}: no wall between two rooms has room for another door", plan.name);
    }
    let (mid, u) = candidates[ChaCha8Rng::seed_from_u64(seed).random_range(0..candidates.len())];
    let mut out = plan.clone();
    out.doors.push(Door {
        a: [mid[0] - 0.45 * u[0], mid[1] - 0.45 * u[1]],
        b: [mid[0] + 0.45 * u[0], mid[1] + 0.45 * u[1]],
        open: true,
    });
    Ok((out, mid))
}

/// `plan` with a 1 m wall standing out of one of its walls into a room (from its middle, or a
/// third along), drawn from `seed` among the places where it stays inside one room; and the
/// wall.
pub fn with_extra_wall(plan: &FloorPlan, seed: u64) -> anyhow::Result<(FloorPlan, Wall)> {
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let openings = openings(plan);
    let mut candidates = Vec::new();
    // From the middle, a third or two thirds along a wall of 1 m or more, away from its
    // openings; the stub's far end and 0.6 m beyond it (0.3 m in small apartments) in the same
    // room as its foot.
    for beyond in [0.6, 0.3] {
        for w in &plan.walls {
            let len = (w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]);
            if len < 1.0 {
                continue;
            }
            let n = [-(w.b[1] - w.a[1]) / len, (w.b[0] - w.a[0]) / len];
            for t in [0.5, 1.0 / 3.0, 2.0 / 3.0] {
                let foot = [w.a[0] + t * (w.b[0] - w.a[0]), w.a[1] + t * (w.b[1] - w.a[1])];
                if opening_near(&openings, w, t, 0.3) {
                    continue;
                }
                for s in [1.0, -1.0] {
                    let at = |d: f64| [foot[0] + s * d * n[0], foot[1] + s * d * n[1]];
                    let room = building.room_at(at(w.thickness / 2.0 + 0.15));
                    if room.is_some()
                        && building.room_at(at(1.0)) == room
                        && building.room_at(at(1.0 + beyond)) == room
                    {
                        candidates.push(Wall { a: foot, b: at(1.0), thickness: w.thickness });
                    }
                }
            }
        }
        if !candidates.is_empty() {
            break;
        }
    }
    if candidates.is_empty() {
        bail!("plan {}: no wall has room for another wall standing out of it", plan.name);
    }
    let wall = candidates[ChaCha8Rng::seed_from_u64(seed).random_range(0..candidates.len())].clone();
    let mut out = plan.clone();
    out.walls.push(wall.clone());
    Ok((out, wall))
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_sim::{HouseParams, generate_house};

    fn house() -> FloorPlan {
        generate_house(&HouseParams::default(), 1_000_010).unwrap()
    }

    #[test]
    fn factors_read_back_as_they_print_and_bad_ones_say_why() {
        for s in [
            "none",
            "noise=3",
            "wall-shift=0.2",
            "door-missing",
            "extra-wall",
            "furniture=0",
            "exposure=0.5",
            "blur=2",
            "pixel-noise=8",
        ] {
            let p: Perturbation = s.parse().unwrap();
            assert_eq!(p.to_string(), s);
            assert_eq!(p.to_string().parse::<Perturbation>().unwrap(), p);
        }
        for (bad, says) in [
            ("noise", "needs a value"),
            ("noise=x", "not a number"),
            ("noise=-1", "must be in"),
            ("wall-shift=5", "must be in"),
            ("blur=1.5", "whole number"),
            ("door-missing=1", "takes no value"),
            ("rain=2", "unknown factor"),
        ] {
            let e = bad.parse::<Perturbation>().unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn shifted_walls_move_by_the_distance_asked_and_keep_their_doors() {
        let plan = house();
        let out = shift_walls(&plan, 0.2, 7);
        // Corners move by exactly 0.2 m; ends on another wall's side by at most that.
        let (mut exact, mut hosted) = (0, 0);
        for (i, (w, v)) in plan.walls.iter().zip(&out.walls).enumerate() {
            for (p, q) in [(w.a, v.a), (w.b, v.b)] {
                let moved = (p[0] - q[0]).hypot(p[1] - q[1]);
                if junction(&plan.walls, i, p).is_some() {
                    hosted += 1;
                    assert!(moved <= 0.2 + 1e-9, "{moved}");
                } else {
                    exact += 1;
                    assert!((moved - 0.2).abs() < 1e-9, "{moved}");
                }
            }
        }
        assert!(exact > 0 && hosted > 0, "{exact} corners, {hosted} junctions");
        // Every door still lies on a wall of the shifted plan, as long as it was.
        for (d, e) in plan.doors.iter().zip(&out.doors) {
            assert!(host_wall(&out.walls, e.a, e.b).is_some(), "door {d:?} left its wall");
            let (l0, l1) =
                ((d.b[0] - d.a[0]).hypot(d.b[1] - d.a[1]), (e.b[0] - e.a[0]).hypot(e.b[1] - e.a[1]));
            assert!((l0 - l1).abs() < 0.5, "door {l0} m became {l1} m");
        }
        let b0 = Building::new(plan.clone(), BuildingParams::default()).unwrap();
        let b1 = Building::new(out, BuildingParams::default()).unwrap();
        assert_eq!(b0.rooms().len(), b1.rooms().len());
        assert_eq!(b0.doors().len(), b1.doors().len());
        // Not a plain translation: the rooms change shape.
        let areas = |b: &Building| -> Vec<f64> { b.rooms().iter().map(|r| r.area_m2).collect() };
        assert!(areas(&b0).iter().zip(&areas(&b1)).any(|(a, b)| (a - b).abs() > 0.3));
    }

    #[test]
    fn every_committed_r2v_plan_survives_each_map_error() {
        let mut files = Vec::new();
        let mut dirs =
            vec![std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/r2v/plans")];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.extension().is_some_and(|x| x == "txt") {
                    files.push(p);
                }
            }
        }
        files.sort();
        assert!(files.len() >= 30, "{} R2V plans", files.len());
        let mut shifted = 0;
        for (k, f) in files.iter().enumerate().filter(|(k, _)| k % 10 == 0) {
            let text = std::fs::read_to_string(f).unwrap();
            let params = vfnav_floorplan::R2vParams { m_per_px: None, name: format!("r2v-{k:03}") };
            let Ok(imported) = vfnav_floorplan::import_r2v(&text, &params) else { continue };
            let plan = imported.plan;
            let Ok(b0) = Building::new(plan.clone(), BuildingParams::default()) else { continue };
            for m in [0.1, 0.2, 0.3] {
                let p = Perturbation::WallShift(m)
                    .plans(&plan, 0)
                    .unwrap_or_else(|e| panic!("{}: {e:#}", f.display()));
                let b1 = Building::new(p.map, BuildingParams::default()).unwrap();
                let areas = |b: &Building| {
                    b.rooms().iter().map(|r| (r.area_m2 * 10.0).round() / 10.0).collect::<Vec<_>>()
                };
                // No two rooms run into each other: the anchors of the rooms of 2 m² or more, moved
                // as the walls around them, fall in as many different rooms of the shifted plan (a
                // closet under that may shrink away).
                let field = shift_field(m, stable_hash(format!("{}/0/wall-shift={m}", plan.name).as_bytes()));
                let mut seen = std::collections::BTreeMap::new();
                for r in b0.rooms().iter().filter(|r| r.area_m2 >= 2.0) {
                    if let Some(k) = b1.room_near(field(r.anchor), 0.3) {
                        let other = seen.insert(k, r.id);
                        assert!(
                            other.is_none(),
                            "{} shifted {m} m: rooms {} and {} ran into one: {:?} -> {:?}",
                            f.display(),
                            other.unwrap_or(0),
                            r.id,
                            areas(&b0),
                            areas(&b1)
                        );
                    }
                }
                shifted += 1;
            }
            for p in [Perturbation::DoorMissing, Perturbation::ExtraWall] {
                let pp = p.plans(&plan, 0).unwrap_or_else(|e| panic!("{}: {p}: {e:#}", f.display()));
                assert!(pp.change.is_some());
            }
        }
        assert!(shifted >= 30, "{shifted}");
    }

    #[test]
    fn a_missing_door_links_two_rooms_of_the_building_the_map_keeps_apart() {
        let plan = house();
        let (world, at) = with_extra_door(&plan, 3).unwrap();
        assert_eq!(world.doors.len(), plan.doors.len() + 1);
        let b0 = Building::new(plan, BuildingParams::default()).unwrap();
        let b1 = Building::new(world, BuildingParams::default()).unwrap();
        assert_eq!(b1.doors().len(), b0.doors().len() + 1, "the new door joins two rooms at {at:?}");
    }

    #[test]
    fn an_extra_wall_stands_inside_one_room_of_the_map() {
        let plan = house();
        let (map, w) = with_extra_wall(&plan, 5).unwrap();
        assert_eq!(map.walls.len(), plan.walls.len() + 1);
        assert!(((w.b[0] - w.a[0]).hypot(w.b[1] - w.a[1]) - 1.0).abs() < 1e-9);
        let b0 = Building::new(plan, BuildingParams::default()).unwrap();
        let b1 = Building::new(map, BuildingParams::default()).unwrap();
        assert_eq!(b0.rooms().len(), b1.rooms().len());
        // The wall's middle is solid in the map.
        let mid = [(w.a[0] + w.b[0]) / 2.0, (w.a[1] + w.b[1]) / 2.0];
        assert!(b0.room_at(mid).is_some() && b1.room_at(mid).is_none());
    }

    #[test]
    fn the_robot_and_the_camera_change_only_under_their_own_factor() {
        let base = RobotParams::default();
        assert_eq!(Perturbation::None.robot(base), base);
        assert_eq!(Perturbation::Blur(1).robot(base), base);
        let r = Perturbation::Noise(3.0).robot(base);
        assert!((r.odom_dist_sigma_m - 3.0 * base.odom_dist_sigma_m).abs() < 1e-12);
        assert!((r.actuation_rot_sigma_rad - 3.0 * base.actuation_rot_sigma_rad).abs() < 1e-12);
        assert_eq!(r.step_m, base.step_m);
        assert!(Perturbation::Noise(3.0).effects(1).is_none());
        assert_eq!(Perturbation::Exposure(0.5).effects(1).unwrap().exposure, 0.5);
        assert_eq!(Perturbation::Furniture(0.0).furnish().density, 0.0);
        let plans = Perturbation::Noise(2.0).plans(&house(), 0).unwrap();
        assert!(plans.change.is_none() && plans.world == plans.map);
    }
}
