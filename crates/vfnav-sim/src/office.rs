//! Procedural office floors, the buildings robots are deployed in: 30–100 m across, long
//! single- or double-loaded corridors (straight, L, T or U), rows of identical offices, a few
//! lobbies and open-plan rooms with wide doors, and stairwells behind closed doors. Corridor arms
//! are rooms of their own, joined by openings the width of the corridor.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_floorplan::{Door, FloorPlan, RoomLabel};

use crate::error::{Result, SimError};
use crate::house::{Rect, dm, outer_windows, shared_edge, walls_of};

/// Knobs of [`generate_office`].
#[derive(Clone, Debug, PartialEq)]
pub struct OfficeParams {
    /// Fewest rooms (corridor arms count as rooms).
    pub min_rooms: usize,
    /// Most rooms.
    pub max_rooms: usize,
    /// Smallest length of the first corridor arm (and so of the floor), metres.
    pub min_extent_m: f64,
    /// Largest side of the floor's bounding box, metres.
    pub max_extent_m: f64,
    /// Chance that a corridor has rooms on one side only.
    pub single_loaded_prob: f64,
    /// Chance that a slot holds a lobby or an open-plan room (two to four offices wide).
    pub big_room_prob: f64,
    /// Chance that a slot holds a stairwell (a closed door).
    pub stairwell_prob: f64,
    /// Chance that two neighbouring offices also share a door.
    pub connecting_door_prob: f64,
    /// Chance that an outer wall at least 2 m long gets a window.
    pub window_prob: f64,
    /// Wall thickness, metres.
    pub wall_thickness_m: f64,
}

impl Default for OfficeParams {
    fn default() -> Self {
        Self {
            min_rooms: 20,
            max_rooms: 80,
            min_extent_m: 40.0,
            max_extent_m: 100.0,
            single_loaded_prob: 0.3,
            big_room_prob: 0.08,
            stairwell_prob: 0.04,
            connecting_door_prob: 0.1,
            window_prob: 0.8,
            wall_thickness_m: 0.15,
        }
    }
}

/// What a rectangle of the floor is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Corridor,
    Office,
    Big,
    Stairwell,
}

/// A corridor arm: its rectangle and whether it runs along x.
#[derive(Clone, Copy, Debug)]
struct Arm {
    rect: Rect,
    along_x: bool,
}

/// The corridor arms of a floor of shape `shape` (0 straight, 1 L, 2 T, 3 U) with arms `len`
/// long and `cw` wide (decimetres), the first along x from the origin.
fn arms(shape: u32, len: [i32; 3], cw: i32) -> Vec<Arm> {
    let a = Arm { rect: Rect { x0: 0, y0: 0, x1: len[0], y1: cw }, along_x: true };
    let up = |x0: i32, l: i32| Arm { rect: Rect { x0, y0: cw, x1: x0 + cw, y1: cw + l }, along_x: false };
    match shape {
        1 => vec![a, up(len[0] - cw, len[1])],
        2 => vec![a, up((len[0] - cw) / 2, len[1])],
        3 => vec![a, up(0, len[1]), up(len[0] - cw, len[2])],
        _ => vec![a],
    }
}

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1
}

/// A procedural office floor. Seeds from [`crate::EVAL_SEEDS`] are for evaluation, from
/// [`crate::TRAIN_SEEDS`] for training, as for houses. The same seed gives the same bytes.
pub fn generate_office(params: &OfficeParams, seed: u64) -> Result<FloorPlan> {
    if params.min_rooms < 4 || params.max_rooms < params.min_rooms || params.max_rooms > 200 {
        return Err(SimError::Param {
            name: "min_rooms/max_rooms",
            reason: format!("are {}..={}; need 4 <= min <= max <= 200", params.min_rooms, params.max_rooms),
        });
    }
    if !(params.min_extent_m >= 20.0
        && params.max_extent_m >= params.min_extent_m + 15.0
        && params.max_extent_m <= 200.0)
    {
        return Err(SimError::Param {
            name: "min_extent_m/max_extent_m",
            reason: format!(
                "are {}..{}; need 20 <= min, min + 15 <= max <= 200",
                params.min_extent_m, params.max_extent_m
            ),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4f46_4649_4345_0000);
    let target = rng.random_range(params.min_rooms..=params.max_rooms);
    let shape = rng.random_range(0..4u32);
    let cw = rng.random_range(18..=28);
    let depth = rng.random_range(40..=60);
    let office_w = rng.random_range(30..=45);
    let single = rng.random_bool(params.single_loaded_prob.clamp(0.0, 1.0));
    let n_arms = [1, 2, 2, 3][shape as usize];
    let sides = if single { 1 } else { 2 };
    // Arm lengths from the rooms wanted, within the extent (the rooms on both sides of the
    // floor add two depths to it).
    let max_dm = (params.max_extent_m * 10.0) as i32 - 2 * depth - cw;
    let per_arm = (target as f64 / (n_arms * sides) as f64).ceil() as i32;
    let len_of = |rng: &mut ChaCha8Rng| {
        (per_arm * office_w + rng.random_range(0..=2) * office_w).clamp(300 - 2 * depth, max_dm.max(300))
    };
    let first = len_of(&mut rng).max((params.min_extent_m * 10.0) as i32).min(max_dm.max(300));
    let len = [first, len_of(&mut rng), len_of(&mut rng)];
    let corridor = arms(shape, len, cw);
    let mut rects: Vec<(Rect, Kind)> = corridor.iter().map(|a| (a.rect, Kind::Corridor)).collect();
    // Rooms in slots along both sides (or one) of every arm, wherever nothing is yet.
    let mut door_of: Vec<Option<(usize, Door)>> = vec![None; rects.len()];
    for (ai, arm) in corridor.iter().enumerate() {
        let r = arm.rect;
        let side_list: &[bool] = if single { &[true] } else { &[true, false] };
        for &far in side_list {
            let (lo, hi) = if arm.along_x { (r.x0, r.x1) } else { (r.y0, r.y1) };
            let mut at = lo;
            while at + office_w <= hi {
                let roll: f64 = rng.random();
                let (kind, w) = if roll < params.big_room_prob {
                    (Kind::Big, office_w * rng.random_range(2..=4))
                } else if roll < params.big_room_prob + params.stairwell_prob {
                    (Kind::Stairwell, office_w)
                } else {
                    (Kind::Office, office_w)
                };
                let w = w.min(hi - at);
                // The last slot takes the rest of the arm when less than an office is left.
                let w = if hi - (at + w) < office_w { hi - at } else { w };
                let room = match (arm.along_x, far) {
                    (true, true) => Rect { x0: at, y0: r.y1, x1: at + w, y1: r.y1 + depth },
                    (true, false) => Rect { x0: at, y0: r.y0 - depth, x1: at + w, y1: r.y0 },
                    (false, true) => Rect { x0: r.x1, y0: at, x1: r.x1 + depth, y1: at + w },
                    (false, false) => Rect { x0: r.x0 - depth, y0: at, x1: r.x0, y1: at + w },
                };
                at += w;
                if rects.iter().any(|(o, _)| overlaps(o, &room)) {
                    continue;
                }
                // Its door onto the corridor: offices 0.9–1.0 m, big rooms 1.6 m, near one end.
                let door_w = if kind == Kind::Big { 16 } else { rng.random_range(9..=10) };
                let (s0, s1) = if arm.along_x { (room.x0, room.x1) } else { (room.y0, room.y1) };
                let start = if rng.random_bool(0.5) { s0 + 4 } else { s1 - 4 - door_w };
                let line = match (arm.along_x, far) {
                    (true, true) => r.y1,
                    (true, false) => r.y0,
                    (false, true) => r.x1,
                    (false, false) => r.x0,
                };
                let (a, b) = if arm.along_x {
                    ([dm(start), dm(line)], [dm(start + door_w), dm(line)])
                } else {
                    ([dm(line), dm(start)], [dm(line), dm(start + door_w)])
                };
                rects.push((room, kind));
                door_of.push(Some((ai, Door { a, b, open: kind != Kind::Stairwell })));
            }
        }
    }
    if rects.len() < params.min_rooms.min(8) {
        return Err(SimError::Param { name: "seed", reason: format!("gave only {} rooms", rects.len()) });
    }
    let boxes: Vec<Rect> = rects.iter().map(|(r, _)| *r).collect();
    let walls = walls_of(&boxes, params.wall_thickness_m);
    let mut doors: Vec<Door> = door_of.iter().flatten().map(|(_, d)| d.clone()).collect();
    // Corridor arms meet in openings as wide as the corridor (less the wall ends).
    for i in 0..corridor.len() {
        for j in i + 1..corridor.len() {
            if let Some((horiz, line, lo, hi)) = shared_edge(&boxes[i], &boxes[j])
                && hi - lo >= 12
            {
                let (a, b) = if horiz {
                    ([dm(lo + 1), dm(line)], [dm(hi - 1), dm(line)])
                } else {
                    ([dm(line), dm(lo + 1)], [dm(line), dm(hi - 1)])
                };
                doors.push(Door { a, b, open: true });
            }
        }
    }
    // Some neighbouring offices share a door as well.
    for i in corridor.len()..boxes.len() {
        for j in i + 1..boxes.len() {
            if rects[i].1 == Kind::Office
                && rects[j].1 == Kind::Office
                && let Some((horiz, line, lo, hi)) = shared_edge(&boxes[i], &boxes[j])
                && hi - lo >= 30
                && rng.random_bool(params.connecting_door_prob.clamp(0.0, 1.0))
            {
                let mid = (lo + hi) / 2;
                let (a, b) = if horiz {
                    ([dm(mid - 5), dm(line)], [dm(mid + 5), dm(line)])
                } else {
                    ([dm(line), dm(mid - 5)], [dm(line), dm(mid + 5)])
                };
                doors.push(Door { a, b, open: true });
            }
        }
    }
    let windows = outer_windows(&boxes, params.window_prob, &mut rng);
    let mut big = 0;
    let rooms = rects
        .iter()
        .map(|(r, kind)| {
            let label = match kind {
                Kind::Corridor => "corridor".to_string(),
                Kind::Office => "office".to_string(),
                Kind::Stairwell => "stairwell".to_string(),
                Kind::Big => {
                    big += 1;
                    if big % 2 == 1 { "lobby".to_string() } else { "open_plan".to_string() }
                }
            };
            RoomLabel { label, at: [dm(r.x0 + r.x1) / 2.0, dm(r.y0 + r.y1) / 2.0] }
        })
        .collect();
    let plan = FloorPlan { name: format!("office-{seed}"), walls, doors, windows, rooms, ceiling_m: None };
    plan.validate()?;
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_floorplan::{Building, BuildingParams};

    #[test]
    fn office_floors_are_large_connected_and_deterministic() {
        let mut shapes = std::collections::BTreeSet::new();
        for seed in 1_000_000..1_000_008u64 {
            let plan = generate_office(&OfficeParams::default(), seed).unwrap();
            assert_eq!(plan.to_json(), generate_office(&OfficeParams::default(), seed).unwrap().to_json());
            let (lo, hi) = plan.bounds();
            let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
            assert!((40.0..=101.0).contains(&extent), "seed {seed}: {extent:.1} m across");
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            let n = b.rooms().len();
            assert!(n >= 12, "seed {seed}: {n} rooms");
            // Every room but the stairwells reaches the first corridor through open doors.
            let mut parent: Vec<usize> = (0..n).collect();
            for d in b.doors() {
                if let Some((x, y)) = d.rooms()
                    && plan.doors[d.door].open
                {
                    let (rx, ry) = (crate::house::find(&mut parent, x), crate::house::find(&mut parent, y));
                    parent[rx] = ry;
                }
            }
            let corridor = b.room_at(plan.rooms[0].at).unwrap();
            let root = crate::house::find(&mut parent, corridor);
            for (k, r) in b.rooms().iter().enumerate() {
                let stair = r.label() == Some("stairwell");
                assert!(
                    stair || crate::house::find(&mut parent, k) == root,
                    "seed {seed}: room {k} is cut off"
                );
            }
            // Rows of identical offices.
            let offices = plan.rooms.iter().filter(|r| r.label == "office").count();
            assert!(offices >= 8, "seed {seed}: {offices} offices");
            shapes.insert(plan.rooms.iter().filter(|r| r.label == "corridor").count());
        }
        assert!(shapes.len() >= 2, "corridor shapes seen: {shapes:?}");
    }
}
