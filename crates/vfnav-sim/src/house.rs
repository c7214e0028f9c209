//! Procedural houses: rectangular, L- and U-shaped footprints cut into rooms and corridors by
//! binary space partitioning, doors along a random spanning tree plus some loops, windows on
//! outer walls, and on purpose pairs of identical rooms ("twins", §5.5's similar structures).

use std::ops::Range;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_floorplan::{Door, FloorPlan, RoomLabel, Wall, Window};

use crate::error::{Result, SimError};

/// House seeds for training (descriptors, policy). Never used for evaluation.
pub const TRAIN_SEEDS: Range<u64> = 0..1_000_000;
/// House seeds for evaluation. Never used for training.
pub const EVAL_SEEDS: Range<u64> = 1_000_000..2_000_000;

/// Knobs of [`generate_house`].
#[derive(Clone, Debug, PartialEq)]
pub struct HouseParams {
    /// Fewest rooms (corridors count as rooms).
    pub min_rooms: usize,
    /// Most rooms.
    pub max_rooms: usize,
    /// Smallest side of the footprint's bounding box, metres.
    pub min_extent_m: f64,
    /// Largest side, metres.
    pub max_extent_m: f64,
    /// Chance that a house has a corridor.
    pub corridor_prob: f64,
    /// How many of the last splits make identical twin rooms (at most).
    pub max_twin_pairs: usize,
    /// Chance that an adjacency not on the spanning tree still gets a door (loops).
    pub loop_prob: f64,
    /// Chance that an outer wall of a room at least 2 m long gets a window.
    pub window_prob: f64,
    /// Wall thickness, metres.
    pub wall_thickness_m: f64,
}

impl Default for HouseParams {
    fn default() -> Self {
        Self {
            min_rooms: 4,
            max_rooms: 14,
            min_extent_m: 8.0,
            max_extent_m: 30.0,
            corridor_prob: 0.5,
            max_twin_pairs: 2,
            loop_prob: 0.25,
            window_prob: 0.6,
            wall_thickness_m: 0.1,
        }
    }
}

/// An axis-aligned rectangle in decimetres (exact coordinates).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rect {
    pub(crate) x0: i32,
    pub(crate) y0: i32,
    pub(crate) x1: i32,
    pub(crate) y1: i32,
}

impl Rect {
    fn w(&self) -> i32 {
        self.x1 - self.x0
    }
    fn h(&self) -> i32 {
        self.y1 - self.y0
    }
    fn area(&self) -> i64 {
        self.w() as i64 * self.h() as i64
    }
}

/// The smallest side of a room, decimetres.
const MIN_SIDE_DM: i32 = 22;

pub(crate) fn dm(x: i32) -> f64 {
    x as f64 / 10.0
}

/// Splits `r` across its longer side: in half for twins, else at a random point in the middle
/// 35–65 % (narrowed to keep both parts at least [`MIN_SIDE_DM`]). `None` if too small.
fn split(r: Rect, twin: bool, rng: &mut ChaCha8Rng) -> Option<(Rect, Rect)> {
    let horizontal_cut = r.w() < r.h();
    let len = if horizontal_cut { r.h() } else { r.w() };
    if len < 2 * MIN_SIDE_DM {
        return None;
    }
    let at = if twin {
        if len % 2 != 0 {
            return None;
        }
        len / 2
    } else {
        let lo = ((len as f64 * 0.35).round() as i32).max(MIN_SIDE_DM);
        let hi = ((len as f64 * 0.65).round() as i32).min(len - MIN_SIDE_DM);
        if lo > hi { MIN_SIDE_DM.max(len / 2) } else { rng.random_range(lo..=hi) }
    };
    Some(if horizontal_cut {
        (Rect { y1: r.y0 + at, ..r }, Rect { y0: r.y0 + at, ..r })
    } else {
        (Rect { x1: r.x0 + at, ..r }, Rect { x0: r.x0 + at, ..r })
    })
}

/// The interval two rooms share on a common wall line: (horizontal?, line, from, to) in dm.
pub(crate) fn shared_edge(a: &Rect, b: &Rect) -> Option<(bool, i32, i32, i32)> {
    let overlap = |a0: i32, a1: i32, b0: i32, b1: i32| (a0.max(b0), a1.min(b1));
    if a.x1 == b.x0 || b.x1 == a.x0 {
        let x = if a.x1 == b.x0 { a.x1 } else { a.x0 };
        let (lo, hi) = overlap(a.y0, a.y1, b.y0, b.y1);
        return (hi > lo).then_some((false, x, lo, hi));
    }
    if a.y1 == b.y0 || b.y1 == a.y0 {
        let y = if a.y1 == b.y0 { a.y1 } else { a.y0 };
        let (lo, hi) = overlap(a.x0, a.x1, b.x0, b.x1);
        return (hi > lo).then_some((true, y, lo, hi));
    }
    None
}

/// Walls along every edge of `rooms`, merged per line (a shared edge is one wall).
pub(crate) fn walls_of(rooms: &[Rect], t: f64) -> Vec<Wall> {
    let mut horizontal: std::collections::BTreeMap<i32, Vec<(i32, i32)>> = Default::default();
    let mut vertical: std::collections::BTreeMap<i32, Vec<(i32, i32)>> = Default::default();
    for r in rooms {
        horizontal.entry(r.y0).or_default().push((r.x0, r.x1));
        horizontal.entry(r.y1).or_default().push((r.x0, r.x1));
        vertical.entry(r.x0).or_default().push((r.y0, r.y1));
        vertical.entry(r.x1).or_default().push((r.y0, r.y1));
    }
    let merge = |mut v: Vec<(i32, i32)>| {
        v.sort();
        let mut out: Vec<(i32, i32)> = Vec::new();
        for (a, b) in v {
            match out.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        out
    };
    let mut walls = Vec::new();
    for (y, v) in horizontal {
        for (a, b) in merge(v) {
            walls.push(Wall { a: [dm(a), dm(y)], b: [dm(b), dm(y)], thickness: t });
        }
    }
    for (x, v) in vertical {
        for (a, b) in merge(v) {
            walls.push(Wall { a: [dm(x), dm(a)], b: [dm(x), dm(b)], thickness: t });
        }
    }
    walls
}

/// Windows on the outer edges of `rooms` (edges no other room shares) at least 2 m long, each
/// with chance `prob`, 0.8–2 m wide.
pub(crate) fn outer_windows(rooms: &[Rect], prob: f64, rng: &mut ChaCha8Rng) -> Vec<Window> {
    let mut windows = Vec::new();
    for (i, r) in rooms.iter().enumerate() {
        let edges = [
            (true, r.y0, r.x0, r.x1),
            (true, r.y1, r.x0, r.x1),
            (false, r.x0, r.y0, r.y1),
            (false, r.x1, r.y0, r.y1),
        ];
        for (horiz, line, lo, hi) in edges {
            if hi - lo < 20 {
                continue;
            }
            let shared = rooms.iter().enumerate().any(|(j, o)| {
                j != i
                    && shared_edge(r, o).is_some_and(|e| e.0 == horiz && e.1 == line && e.3 > lo && e.2 < hi)
            });
            if shared || !rng.random_bool(prob.clamp(0.0, 1.0)) {
                continue;
            }
            let width = rng.random_range(8..=(hi - lo - 6).min(20));
            let start = rng.random_range(lo + 3..=hi - 3 - width);
            let (a, b) = if horiz {
                ([dm(start), dm(line)], [dm(start + width), dm(line)])
            } else {
                ([dm(line), dm(start)], [dm(line), dm(start + width)])
            };
            windows.push(Window { a, b });
        }
    }
    windows
}

pub(crate) fn find(parent: &mut [usize], i: usize) -> usize {
    let mut r = i;
    while parent[r] != r {
        r = parent[r];
    }
    let mut i = i;
    while parent[i] != r {
        let next = parent[i];
        parent[i] = r;
        i = next;
    }
    r
}

/// Generates a house from `seed`. Deterministic: the same params and seed give the same plan.
/// Use seeds from [`TRAIN_SEEDS`] for training and [`EVAL_SEEDS`] for evaluation.
pub fn generate_house(params: &HouseParams, seed: u64) -> Result<FloorPlan> {
    if params.min_rooms < 2 || params.max_rooms < params.min_rooms || params.max_rooms > 64 {
        return Err(SimError::Param {
            name: "min_rooms/max_rooms",
            reason: format!("are {}..={}; need 2 <= min <= max <= 64", params.min_rooms, params.max_rooms),
        });
    }
    if !(params.min_extent_m >= 6.0
        && params.max_extent_m >= params.min_extent_m
        && params.max_extent_m <= 200.0)
    {
        return Err(SimError::Param {
            name: "min_extent_m/max_extent_m",
            reason: format!(
                "are {}..{}; need 6 <= min <= max <= 200",
                params.min_extent_m, params.max_extent_m
            ),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x484f_5553_4500_0000);
    let n_rooms = rng.random_range(params.min_rooms..=params.max_rooms);
    // Footprint: about 9–16 m² per room, aspect 1–1.8, within the extent limits.
    let area = n_rooms as f64 * rng.random_range(9.0..16.0);
    let aspect = rng.random_range(1.0..1.8);
    let clamp = |v: f64| v.clamp(params.min_extent_m, params.max_extent_m);
    let w_m = clamp((area * aspect).sqrt());
    let h_m = clamp(area / w_m);
    let (w, h) = ((w_m * 10.0).round() as i32, (h_m * 10.0).round() as i32);
    let shape = rng.random_range(0..3); // 0 rectangle, 1 L, 2 U
    let mut parts: Vec<Rect> = match shape {
        1 => {
            let cw = (w as f64 * rng.random_range(0.35..0.5)).round() as i32;
            let ch = (h as f64 * rng.random_range(0.35..0.5)).round() as i32;
            vec![Rect { x0: 0, y0: 0, x1: w, y1: h - ch }, Rect { x0: 0, y0: h - ch, x1: w - cw, y1: h }]
        }
        2 => {
            let nw = (w as f64 * rng.random_range(0.3..0.4)).round() as i32;
            let nd = (h as f64 * rng.random_range(0.3..0.45)).round() as i32;
            let xl = (w - nw) / 2;
            vec![
                Rect { x0: 0, y0: 0, x1: w, y1: h - nd },
                Rect { x0: 0, y0: h - nd, x1: xl, y1: h },
                Rect { x0: xl + nw, y0: h - nd, x1: w, y1: h },
            ]
        }
        _ => vec![Rect { x0: 0, y0: 0, x1: w, y1: h }],
    };
    // A corridor through the middle of the main part, along its long side.
    let mut corridor = None;
    if rng.random_bool(params.corridor_prob.clamp(0.0, 1.0)) && n_rooms >= 5 {
        let main = parts[0];
        let cw = rng.random_range(12..=15);
        if main.w() >= main.h() && main.h() >= 2 * MIN_SIDE_DM + cw {
            let y = main.y0 + (main.h() - cw) / 2;
            parts[0] = Rect { y1: y, ..main };
            parts.push(Rect { y0: y + cw, ..main });
            corridor = Some(Rect { y0: y, y1: y + cw, ..main });
        } else if main.h() > main.w() && main.w() >= 2 * MIN_SIDE_DM + cw {
            let x = main.x0 + (main.w() - cw) / 2;
            parts[0] = Rect { x1: x, ..main };
            parts.push(Rect { x0: x + cw, ..main });
            corridor = Some(Rect { x0: x, x1: x + cw, ..main });
        }
    }
    let target = n_rooms - usize::from(corridor.is_some());
    let twins_wanted = rng.random_range(0..=params.max_twin_pairs);
    let mut rooms = parts;
    let mut twin_of: Vec<Option<usize>> = vec![None; rooms.len()];
    let mut failures = 0;
    while rooms.len() < target && failures < 50 {
        let remaining = target - rooms.len();
        let twin = remaining <= twins_wanted;
        // Split the largest room that can be split.
        let mut order: Vec<usize> = (0..rooms.len()).filter(|&i| twin_of[i].is_none()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(rooms[i].area()));
        let Some(&i) = order.first() else { break };
        let cut = split(rooms[i], twin, &mut rng)
            .map(|c| (c, twin))
            .or_else(|| split(rooms[i], false, &mut rng).map(|c| (c, false)));
        match cut {
            Some(((a, b), twin)) => {
                rooms[i] = a;
                rooms.push(b);
                twin_of.push(None);
                if twin {
                    let j = rooms.len() - 1;
                    twin_of[i] = Some(j);
                    twin_of[j] = Some(i);
                }
            }
            None => {
                // Too small to split: mark so that the next largest is tried.
                twin_of[i] = Some(i);
                failures += 1;
            }
        }
    }
    for (i, t) in twin_of.iter_mut().enumerate() {
        if *t == Some(i) {
            *t = None;
        }
    }
    let corridor_index = corridor.map(|c| {
        rooms.push(c);
        twin_of.push(None);
        rooms.len() - 1
    });

    let walls = walls_of(&rooms, params.wall_thickness_m);

    // Doors: a random spanning tree over adjacent rooms, plus loops.
    let mut candidates = Vec::new();
    for i in 0..rooms.len() {
        for j in i + 1..rooms.len() {
            if let Some(e) = shared_edge(&rooms[i], &rooms[j])
                && e.3 - e.2 >= 12
            {
                candidates.push((i, j, e));
            }
        }
    }
    candidates.shuffle(&mut rng);
    // Corridor links first so that the corridor connects the house.
    candidates.sort_by_key(|c| !(Some(c.0) == corridor_index || Some(c.1) == corridor_index));
    let mut parent: Vec<usize> = (0..rooms.len()).collect();
    let mut doors = Vec::new();
    let mut door_between = |e: (bool, i32, i32, i32), rng: &mut ChaCha8Rng| {
        let (horiz, line, lo, hi) = e;
        let width = rng.random_range(8..=10).min(hi - lo - 2);
        let start = rng.random_range(lo + 1..=hi - 1 - width);
        let (a, b) = if horiz {
            ([dm(start), dm(line)], [dm(start + width), dm(line)])
        } else {
            ([dm(line), dm(start)], [dm(line), dm(start + width)])
        };
        doors.push(Door { a, b, open: true });
    };
    for &(i, j, e) in &candidates {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            parent[ri] = rj;
            door_between(e, &mut rng);
        } else if rng.random_bool(params.loop_prob.clamp(0.0, 1.0)) {
            door_between(e, &mut rng);
        }
    }

    let windows = outer_windows(&rooms, params.window_prob, &mut rng);

    // Labels: the largest room is the living room; twins share a label (and so a look).
    let mut order: Vec<usize> = (0..rooms.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(rooms[i].area()));
    const KINDS: &[&str] = &["bedroom", "kitchen", "bathroom", "office", "dining_room", "storage", "bedroom"];
    let mut labels: Vec<String> = vec![String::new(); rooms.len()];
    let mut twin_count = 0;
    for (rank, &i) in order.iter().enumerate() {
        if !labels[i].is_empty() {
            continue;
        }
        labels[i] = if Some(i) == corridor_index {
            "corridor".into()
        } else if rank == 0 {
            "living_room".into()
        } else if let Some(j) = twin_of[i] {
            twin_count += 1;
            let l = format!("bedroom-twin-{twin_count}");
            labels[j] = l.clone();
            l
        } else {
            KINDS[rng.random_range(0..KINDS.len())].into()
        };
    }
    let rooms_labels = rooms
        .iter()
        .zip(labels)
        .map(|(r, label)| RoomLabel { label, at: [dm(r.x0 + r.x1) / 2.0, dm(r.y0 + r.y1) / 2.0] })
        .collect();
    let plan = FloorPlan {
        name: format!("house-{seed}"),
        walls,
        doors,
        windows,
        rooms: rooms_labels,
        ceiling_m: None,
    };
    plan.validate()?;
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_floorplan::{Building, BuildingParams};

    fn connected(b: &Building) -> bool {
        let n = b.rooms().len();
        let mut parent: Vec<usize> = (0..n).collect();
        for d in b.doors() {
            if let Some((x, y)) = d.rooms() {
                let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
                parent[rx] = ry;
            }
        }
        (0..n).all(|i| find(&mut parent, i) == find(&mut parent, 0))
    }

    #[test]
    fn houses_are_valid_connected_and_varied() {
        let params = HouseParams::default();
        let mut shapes = std::collections::BTreeSet::new();
        let mut with_twins = 0;
        let mut with_corridor = 0;
        let mut loops = 0;
        for seed in 0..40 {
            let plan = generate_house(&params, seed).unwrap();
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            let n = b.rooms().len();
            assert!(
                (4..=14).contains(&n),
                "seed {seed}: {n} rooms from {} generated\n{}",
                plan.rooms.len(),
                plan.to_json()
            );
            assert_eq!(n, plan.rooms.len(), "seed {seed}: every generated room is a room");
            assert!(connected(&b), "seed {seed}: not connected");
            let (lo, hi) = plan.bounds();
            for k in 0..2 {
                let e = hi[k] - lo[k];
                assert!((8.0 - 1e-9..=30.0 + 1e-9).contains(&e), "seed {seed}: extent {e}");
            }
            let bbox = (hi[0] - lo[0]) * (hi[1] - lo[1]);
            shapes.insert((b.interior_area_m2() / bbox * 10.0).round() as i32);
            if plan.rooms.iter().any(|r| r.label.contains("twin")) {
                with_twins += 1;
            }
            if plan.rooms.iter().any(|r| r.label == "corridor") {
                with_corridor += 1;
            }
            let inner = b.doors().iter().filter(|d| d.rooms().is_some()).count();
            assert!(inner >= n - 1, "seed {seed}: a spanning tree needs {} doors, got {inner}", n - 1);
            if inner > n - 1 {
                loops += 1;
            }
            assert!(!plan.windows.is_empty() || n < 6, "seed {seed}: no windows");
        }
        assert!(shapes.len() >= 3, "footprints fill their box to varied degrees (L, U): {shapes:?}");
        assert!(with_twins >= 10, "{with_twins} of 40 houses have twin rooms");
        assert!(with_corridor >= 8, "{with_corridor} of 40 have a corridor");
        assert!(loops >= 8, "{loops} of 40 have loops");
    }

    #[test]
    fn twins_have_identical_shape() {
        let params = HouseParams::default();
        let mut checked = 0;
        for seed in 0..30 {
            let plan = generate_house(&params, seed).unwrap();
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            let mut by_label: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
            for r in b.rooms() {
                if let Some(l) = r.label().filter(|l| l.contains("twin")) {
                    by_label.entry(l).or_default().push(r.area_m2);
                }
            }
            for areas in by_label.values() {
                assert_eq!(areas.len(), 2);
                // Equal up to where doors and neighbouring walls meet them (a few cells).
                assert!((areas[0] - areas[1]).abs() < 0.3, "seed {seed}: twin areas {areas:?}");
                checked += 1;
            }
        }
        assert!(checked > 5);
    }

    #[test]
    fn same_seed_same_plan_and_bad_params() {
        let p = HouseParams::default();
        assert_eq!(generate_house(&p, 7).unwrap().to_json(), generate_house(&p, 7).unwrap().to_json());
        assert_ne!(generate_house(&p, 7).unwrap().to_json(), generate_house(&p, 8).unwrap().to_json());
        let bad = HouseParams { min_rooms: 5, max_rooms: 3, ..HouseParams::default() };
        assert!(generate_house(&bad, 0).is_err());
    }
}
