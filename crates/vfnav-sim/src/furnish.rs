//! `furnish`: furniture along walls and in room centres (never blocking a door, never cutting a
//! room apart) and materials per room, all from a seed. Homes get home furniture; office floors
//! ([`FurnishStyle::resolve`]) get desks, shelves and cabinets, and their corridors only shallow
//! pieces along the walls with a clear passage kept.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_core::stable_hash;
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Point, RayCaster};

use crate::error::{Result, SimError};
use crate::navgrid::{NavGrid, NavParams};
use crate::scene::{Furniture, FurnitureKind, Look, Materials, Rgb, Scene, Shape, Texture};

/// Which furniture a plan gets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FurnishStyle {
    /// Office furniture on what looks like a building rather than a home (see
    /// [`FurnishStyle::resolve`]), home furniture otherwise.
    #[default]
    Auto,
    /// Beds, sofas, shelves, cabinets, tables and plants in every room.
    Home,
    /// Desks, shelves, cabinets and plants by room: by label (`office`, `open_plan`, `lobby`,
    /// `corridor`, `stairwell`), else by shape (long and at most 3.2 m wide: a corridor; 40 m²
    /// or more: an open-plan room; else an office).
    Office,
}

impl FurnishStyle {
    /// The style `building` gets. [`FurnishStyle::Auto`] is office furniture when
    /// [`OFFICE_FLOOR_ROOMS`] rooms or more are labelled `office`, `open_plan` or `lobby` (as
    /// `vfnav generate-buildings` labels them; a home's one or two home offices do not count), or
    /// the building has [`BUILDING_ROOMS`] rooms or more, or [`BUILDING_AREA_M2`] of floor or
    /// more (an imported office, school or hospital floor, whose rooms carry names or numbers).
    pub fn resolve(self, building: &Building) -> Self {
        match self {
            Self::Auto => {
                let labelled = building
                    .rooms()
                    .iter()
                    .filter(|r| r.label().is_some_and(|l| OFFICE_LABELS.contains(&l)))
                    .count();
                let area: f64 = building.rooms().iter().map(|r| r.area_m2).sum();
                if labelled >= OFFICE_FLOOR_ROOMS
                    || building.rooms().len() >= BUILDING_ROOMS
                    || area >= BUILDING_AREA_M2
                {
                    Self::Office
                } else {
                    Self::Home
                }
            }
            s => s,
        }
    }
}

/// Room labels that make [`FurnishStyle::Auto`] furnish a plan as an office floor.
pub const OFFICE_LABELS: [&str; 3] = ["office", "open_plan", "lobby"];

/// How many rooms with [`OFFICE_LABELS`] make a plan an office floor for [`FurnishStyle::Auto`].
pub const OFFICE_FLOOR_ROOMS: usize = 8;

/// How many rooms make a plan a building (not a home) for [`FurnishStyle::Auto`].
pub const BUILDING_ROOMS: usize = 20;

/// How much floor (m², all rooms) makes a plan a building (not a home) for [`FurnishStyle::Auto`].
pub const BUILDING_AREA_M2: f64 = 600.0;

/// Knobs of [`furnish`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FurnishParams {
    /// Pieces of furniture per 10 m² of room (0 for an empty scene); an office floor's corridors
    /// get a fifth of it.
    pub density: f64,
    /// Free distance kept from every point of each door between rooms, metres.
    pub door_clearance_m: f64,
    /// The robot the scene must stay navigable for.
    pub nav: NavParams,
    /// Home or office furniture.
    pub style: FurnishStyle,
    /// In an office floor's corridors, the free width kept between a piece and every other piece,
    /// metres (corridors are escape routes: no piece narrows one to a chicane).
    pub corridor_gap_m: f64,
}

impl Default for FurnishParams {
    fn default() -> Self {
        Self {
            density: 1.2,
            door_clearance_m: 0.6,
            nav: NavParams::default(),
            style: FurnishStyle::Auto,
            corridor_gap_m: 1.2,
        }
    }
}

/// How one room of an office floor is furnished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OfficeRoom {
    Office,
    OpenPlan,
    Lobby,
    Corridor,
    Empty,
}

impl OfficeRoom {
    /// By label where the label is one of `vfnav generate-buildings`'; else by shape: at most
    /// 3.2 m across at its widest point and four times as long (by area) as wide, a corridor;
    /// 40 m² or more, an open-plan room; else an office.
    /// `half_width_m`: the room's half-width at its widest point, asked for only when the label
    /// does not tell.
    fn of(room: &vfnav_floorplan::Room, half_width_m: impl FnOnce() -> f64) -> Self {
        match room.label() {
            Some("office") => Self::Office,
            Some("open_plan") => Self::OpenPlan,
            Some("lobby") => Self::Lobby,
            Some("corridor") => Self::Corridor,
            Some("stairwell") => Self::Empty,
            _ => {
                let width = 2.0 * half_width_m();
                if width <= 3.2 && room.area_m2 >= 4.0 * width * width {
                    Self::Corridor
                } else if room.area_m2 >= 40.0 {
                    Self::OpenPlan
                } else {
                    Self::Office
                }
            }
        }
    }

    /// Pieces per 10 m² relative to the plan's density.
    fn density(self) -> f64 {
        match self {
            Self::Corridor => 0.2,
            Self::Empty => 0.0,
            _ => 1.0,
        }
    }
}

/// Per room, the radius of the largest disc inside it (its half-width at its widest point),
/// metres: one two-pass chamfer distance from each room cell to the nearest cell of another room
/// or none, on the building's grid.
fn half_widths_m(building: &Building) -> Vec<f64> {
    let s = building.spec();
    let (nx, ny) = (s.nx, s.ny);
    let mut d: Vec<f64> =
        (0..s.len()).map(|k| if building.room_of_cell(k).is_some() { f64::INFINITY } else { 0.0 }).collect();
    let diag = std::f64::consts::SQRT_2;
    let relax = |d: &mut [f64], i: usize, j: usize, di: isize, dj: isize, c: f64| {
        let k = j * nx + i;
        let Some(room) = building.room_of_cell(k) else { return };
        let (a, b) = (i as isize + di, j as isize + dj);
        // Outside the grid or in another room counts as outside the room.
        let n = if a < 0 || b < 0 || a as usize >= nx || b as usize >= ny {
            0.0
        } else {
            let m = b as usize * nx + a as usize;
            if building.room_of_cell(m) == Some(room) { d[m] } else { 0.0 }
        };
        if n + c < d[k] {
            d[k] = n + c;
        }
    };
    for j in 0..ny {
        for i in 0..nx {
            for (di, dj, c) in [(-1, 0, 1.0), (0, -1, 1.0), (-1, -1, diag), (1, -1, diag)] {
                relax(&mut d, i, j, di, dj, c);
            }
        }
    }
    for j in (0..ny).rev() {
        for i in (0..nx).rev() {
            for (di, dj, c) in [(1, 0, 1.0), (0, 1, 1.0), (1, 1, diag), (-1, 1, diag)] {
                relax(&mut d, i, j, di, dj, c);
            }
        }
    }
    let mut out = vec![0.0f64; building.rooms().len()];
    for (k, &v) in d.iter().enumerate() {
        if let Some(r) = building.room_of_cell(k) {
            out[r] = out[r].max(v * s.res);
        }
    }
    out
}

fn range(rng: &mut ChaCha8Rng, r: std::ops::Range<f64>) -> f64 {
    rng.random_range(r)
}

/// A box `w` wide and `d` deep with its back 5 cm off the nearest wall of the four axis
/// directions seen from `p`; `None` when no wall is within 8 m.
fn against_wall(caster: &RayCaster, p: Point, w: f64, d: f64) -> Option<Shape> {
    let mut best: Option<(f64, f64)> = None;
    for k in 0..4 {
        let a = k as f64 * std::f64::consts::FRAC_PI_2;
        if let Some(hit) = caster.first_hit(p, a, 8.0)
            && best.is_none_or(|(bd, _)| hit.dist_m < bd)
        {
            best = Some((hit.dist_m, a));
        }
    }
    let (dist, a) = best?;
    let off = dist - 0.05 - d * 0.5;
    let center: Point = [p[0] + off * a.cos(), p[1] + off * a.sin()];
    Some(Shape::Box { center, half_extents: [w * 0.5, d * 0.5], yaw_rad: a - std::f64::consts::FRAC_PI_2 })
}

/// One candidate piece for a room of an office floor, drawn around the room cell `p`:
/// `(kind, shape, height)`.
fn office_piece(
    rng: &mut ChaCha8Rng,
    caster: &RayCaster,
    kind: OfficeRoom,
    p: Point,
    first: bool,
) -> Option<(FurnitureKind, Shape, f64)> {
    use FurnitureKind as K;
    let desk = |rng: &mut ChaCha8Rng| (range(rng, 1.2..1.6), range(rng, 0.6..0.8), range(rng, 0.72..0.76));
    let shelf = |rng: &mut ChaCha8Rng| (range(rng, 0.8..1.6), range(rng, 0.3..0.45), range(rng, 1.2..2.0));
    let cabinet = |rng: &mut ChaCha8Rng| (range(rng, 0.5..1.2), range(rng, 0.4..0.6), range(rng, 0.7..1.3));
    let plant = |rng: &mut ChaCha8Rng| {
        (K::Plant, Shape::Cylinder { center: p, radius_m: range(rng, 0.15..0.3) }, range(rng, 0.3..1.2))
    };
    let wall = |k: K, (w, d, h): (f64, f64, f64)| against_wall(caster, p, w, d).map(|s| (k, s, h));
    match kind {
        OfficeRoom::Empty => None,
        // Every office has a desk against a wall first; then storage, a second desk, a plant.
        OfficeRoom::Office => match if first { 0 } else { rng.random_range(0..10) } {
            0 | 1 => {
                let d = desk(rng);
                wall(K::Desk, d)
            }
            2..=4 => {
                let d = shelf(rng);
                wall(K::Shelf, d)
            }
            5..=7 => {
                let d = cabinet(rng);
                wall(K::Cabinet, d)
            }
            _ => Some(plant(rng)),
        },
        // Desks standing free in the room (rows and islands form as they pack), storage along the
        // walls.
        OfficeRoom::OpenPlan => match rng.random_range(0..10) {
            0..=5 => {
                let (w, d, h) = desk(rng);
                let yaw = if rng.random_bool(0.5) { 0.0 } else { std::f64::consts::FRAC_PI_2 };
                Some((K::Desk, Shape::Box { center: p, half_extents: [w * 0.5, d * 0.5], yaw_rad: yaw }, h))
            }
            6 | 7 => {
                let d = cabinet(rng);
                wall(K::Cabinet, d)
            }
            8 => {
                let d = shelf(rng);
                wall(K::Shelf, d)
            }
            _ => Some(plant(rng)),
        },
        // Seats along the walls, a low table, plants.
        OfficeRoom::Lobby => match rng.random_range(0..10) {
            0..=4 => {
                let d = (range(rng, 1.6..2.2), range(rng, 0.8..0.95), range(rng, 0.7..0.9));
                wall(K::Sofa, d)
            }
            5 | 6 => {
                let half = [range(rng, 0.4..0.7), range(rng, 0.3..0.5)];
                Some((
                    K::Table,
                    Shape::Box { center: p, half_extents: half, yaw_rad: 0.0 },
                    range(rng, 0.4..0.75),
                ))
            }
            _ => Some(plant(rng)),
        },
        // Only shallow pieces, backs to the walls: cabinets, a bench, a bin or a plant.
        OfficeRoom::Corridor => match rng.random_range(0..3) {
            0 => {
                let d = (range(rng, 0.5..1.2), range(rng, 0.35..0.45), range(rng, 0.8..1.3));
                wall(K::Cabinet, d)
            }
            1 => {
                let d = (range(rng, 1.2..1.8), range(rng, 0.4..0.45), range(rng, 0.42..0.48));
                wall(K::Bench, d)
            }
            _ => {
                let r = range(rng, 0.15..0.22);
                let s = against_wall(caster, p, 2.0 * r, 2.0 * r)?;
                Some((K::Plant, Shape::Cylinder { center: s.center(), radius_m: r }, range(rng, 0.4..1.1)))
            }
        },
    }
}

/// Whether no cell taken by another piece lies within `gap` of `shape`.
fn clear_of_others(building: &Building, shape: &Shape, taken: &[bool], gap: f64) -> bool {
    let s = building.spec();
    let (lo, hi) = shape.bounds();
    let (lo, hi) = ([lo[0] - gap, lo[1] - gap], [hi[0] + gap, hi[1] + gap]);
    let (i0, j0) = s.locate(lo).unwrap_or((0, 0));
    let (i1, j1) = s.locate(hi).unwrap_or((s.nx - 1, s.ny - 1));
    for j in j0..=j1.min(s.ny - 1) {
        for i in i0..=i1.min(s.nx - 1) {
            if taken[s.index(i, j)] && shape.contains(s.center(i, j), gap) {
                return false;
            }
        }
    }
    true
}

fn color(rng: &mut ChaCha8Rng, lo: u8, hi: u8) -> Rgb {
    [rng.random_range(lo..=hi), rng.random_range(lo..=hi), rng.random_range(lo..=hi)]
}

fn random_look(rng: &mut ChaCha8Rng) -> Look {
    let texture = match rng.random_range(0..4) {
        0 => Texture::Plain,
        1 => Texture::Stripes { period_m: rng.random_range(0.1..0.6) },
        2 => Texture::Wainscot { height_m: rng.random_range(0.6..1.2) },
        _ => Texture::Tiles { period_m: rng.random_range(0.15..0.5) },
    };
    Look { wall: color(rng, 90, 240), texture, contrast: rng.random_range(0.1..0.35) }
}

/// Materials for the rooms of `building`: a room with a label gets the look of that label (so
/// rooms labelled alike, as generated twins, look alike); others a look of their own.
fn materials(building: &Building, seed: u64) -> Materials {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4d41_5445_5249_414c);
    let rooms = building
        .rooms()
        .iter()
        .map(|r| {
            let key = match r.label() {
                Some(l) => stable_hash(l.as_bytes()),
                None => stable_hash(&(r.id as u64).to_le_bytes()) ^ 0x9e37_79b9,
            };
            random_look(&mut ChaCha8Rng::seed_from_u64(seed ^ key))
        })
        .collect();
    Materials {
        rooms,
        other: random_look(&mut rng),
        floor: color(&mut rng, 60, 170),
        ceiling: color(&mut rng, 200, 250),
        door: [rng.random_range(90..160), rng.random_range(50..100), rng.random_range(20..60)],
        window: [rng.random_range(150..200), rng.random_range(200..235), 250],
    }
}

/// Whether every 0.1 m cell under `shape` belongs to room `room`, no other furniture is there,
/// and it keeps clear of the room's doors.
fn fits(building: &Building, room: usize, shape: &Shape, taken: &[bool], clearance: f64) -> bool {
    let s = building.spec();
    let (lo, hi) = shape.bounds();
    let (Some((i0, j0)), Some((i1, j1))) = (s.locate(lo), s.locate(hi)) else { return false };
    for j in j0.saturating_sub(1)..=(j1 + 1).min(s.ny - 1) {
        for i in i0.saturating_sub(1)..=(i1 + 1).min(s.nx - 1) {
            if !shape.contains(s.center(i, j), 0.0) {
                continue;
            }
            let k = s.index(i, j);
            if building.room_of_cell(k) != Some(room) || taken[k] {
                return false;
            }
        }
    }
    // Keep `clearance` from every point of the doors that join rooms (exterior ones are shut).
    for &d in &building.rooms()[room].doors {
        if building.doors()[d].rooms().is_none() {
            continue;
        }
        let door = &building.plan().doors[d];
        let n = (vfnav_floorplan::dist(door.a, door.b) / 0.05).ceil() as usize;
        for k in 0..=n {
            let p = vfnav_floorplan::add_scaled(
                door.a,
                k as f64 / n as f64,
                vfnav_floorplan::sub(door.b, door.a),
            );
            if shape.contains(p, clearance) {
                return false;
            }
        }
    }
    true
}

fn mark(building: &Building, shape: &Shape, taken: &mut [bool]) {
    let s = *building.spec();
    for k in 0..s.len() {
        let (i, j) = s.cell(k);
        if shape.contains(s.center(i, j), s.res * 0.75) {
            taken[k] = true;
        }
    }
}

/// Furnishes `plan` from `seed`: furniture along walls (beds, shelves, sofas, cabinets) and in
/// room centres (tables, plants), materials per room. Every piece lies inside one room, keeps
/// `door_clearance_m` around doors, and is kept only if free space keeps the same connected
/// pieces (checked on the robot's configuration-space grid).
pub fn furnish(plan: &FloorPlan, params: &FurnishParams, seed: u64) -> Result<Scene> {
    if !(params.density.is_finite() && (0.0..=10.0).contains(&params.density)) {
        return Err(SimError::Param {
            name: "density",
            reason: format!("is {}; need [0, 10]", params.density),
        });
    }
    if !(params.corridor_gap_m.is_finite() && (0.0..=5.0).contains(&params.corridor_gap_m)) {
        return Err(SimError::Param {
            name: "corridor_gap_m",
            reason: format!("is {}; need [0, 5]", params.corridor_gap_m),
        });
    }
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let office = params.style.resolve(&building) == FurnishStyle::Office;
    let materials = materials(&building, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4655_524e_4953_4800);
    let caster = RayCaster::new(plan);
    let mut nav = NavGrid::new(plan, &[], params.nav)?;
    let baseline = nav.components(20).len();
    let mut taken = vec![false; building.spec().len()];
    let mut furniture = Vec::new();
    // Rooms' widths, for office rooms told by their shape (computed once, when first needed).
    let widths = std::cell::OnceCell::new();
    for room in building.rooms() {
        let cells: Vec<usize> =
            (0..building.spec().len()).filter(|&k| building.room_of_cell(k) == Some(room.id)).collect();
        let office_room =
            office.then(|| OfficeRoom::of(room, || widths.get_or_init(|| half_widths_m(&building))[room.id]));
        let expected = room.area_m2 / 10.0 * params.density * office_room.map_or(1.0, OfficeRoom::density);
        let least = usize::from(room.area_m2 >= 6.0 && office_room.is_none_or(|k| k != OfficeRoom::Empty));
        let n = ((expected * rng.random_range(0.6..1.4)).round() as usize).max(least);
        let mut has_bed = false;
        for piece in 0..n {
            for _attempt in 0..24 {
                let (i, j) = building.spec().cell(cells[rng.random_range(0..cells.len())]);
                let p = building.spec().center(i, j);
                let (kind, shape, height) = if let Some(k) = office_room {
                    let Some(drawn) = office_piece(&mut rng, &caster, k, p, piece == 0) else { continue };
                    drawn
                } else if rng.random_bool(0.65) {
                    // Against a wall.
                    let kind = if !has_bed && room.area_m2 > 8.0 && rng.random_bool(0.4) {
                        FurnitureKind::Bed
                    } else {
                        [FurnitureKind::Shelf, FurnitureKind::Sofa, FurnitureKind::Cabinet]
                            [rng.random_range(0..3)]
                    };
                    let (w, d, h) = match kind {
                        FurnitureKind::Bed => (
                            rng.random_range(1.0..1.6),
                            rng.random_range(1.9..2.1),
                            rng.random_range(0.45..0.6),
                        ),
                        FurnitureKind::Shelf => (
                            rng.random_range(0.8..1.6),
                            rng.random_range(0.3..0.45),
                            rng.random_range(1.2..2.0),
                        ),
                        FurnitureKind::Sofa => (
                            rng.random_range(1.6..2.2),
                            rng.random_range(0.8..0.95),
                            rng.random_range(0.7..0.9),
                        ),
                        _ => (
                            rng.random_range(0.6..1.2),
                            rng.random_range(0.4..0.6),
                            rng.random_range(0.5..1.0),
                        ),
                    };
                    // Back against the nearest wall of the four axis directions.
                    let Some(shape) = against_wall(&caster, p, w, d) else { continue };
                    (kind, shape, h)
                } else if rng.random_bool(0.6) {
                    let center = [
                        room.anchor[0] + rng.random_range(-0.6..0.6),
                        room.anchor[1] + rng.random_range(-0.6..0.6),
                    ];
                    let yaw = if rng.random_bool(0.5) { 0.0 } else { std::f64::consts::FRAC_PI_2 };
                    let half = [rng.random_range(0.4..0.8), rng.random_range(0.3..0.5)];
                    (
                        FurnitureKind::Table,
                        Shape::Box { center, half_extents: half, yaw_rad: yaw },
                        rng.random_range(0.7..0.8),
                    )
                } else {
                    (
                        FurnitureKind::Plant,
                        Shape::Cylinder { center: p, radius_m: rng.random_range(0.15..0.3) },
                        rng.random_range(0.3..1.2),
                    )
                };
                if !fits(&building, room.id, &shape, &taken, params.door_clearance_m)
                    || (office_room == Some(OfficeRoom::Corridor)
                        && !clear_of_others(&building, &shape, &taken, params.corridor_gap_m))
                {
                    continue;
                }
                let before = nav.clone();
                nav.add_obstacle(&shape);
                if nav.components(20).len() != baseline {
                    nav = before;
                    continue;
                }
                mark(&building, &shape, &mut taken);
                has_bed |= kind == FurnitureKind::Bed;
                let color = color(&mut rng, 40, 220);
                furniture.push(Furniture { kind, shape, height_m: height, color });
                break;
            }
        }
    }
    Ok(Scene { plan: plan.clone(), furniture, materials, seed })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::house::{HouseParams, generate_house};

    #[test]
    fn furnished_houses_stay_connected_and_doors_clear() {
        for seed in 0..6 {
            let plan = generate_house(&HouseParams::default(), seed).unwrap();
            let scene = furnish(&plan, &FurnishParams::default(), seed).unwrap();
            assert!(scene.furniture.len() >= 3, "seed {seed}: {} pieces", scene.furniture.len());
            let empty = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
            let full = NavGrid::new(&plan, &scene.furniture, NavParams::default()).unwrap();
            assert_eq!(empty.components(20).len(), full.components(20).len(), "seed {seed}");
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            for f in &scene.furniture {
                assert!((0.3..=2.0).contains(&f.height_m));
                for d in b.doors().iter().filter(|d| d.rooms().is_some()) {
                    let door = &plan.doors[d.door];
                    for k in 0..=10 {
                        let p = vfnav_floorplan::add_scaled(
                            door.a,
                            k as f64 / 10.0,
                            vfnav_floorplan::sub(door.b, door.a),
                        );
                        assert!(!f.shape.contains(p, 0.55), "seed {seed}: {f:?} blocks door {door:?}");
                    }
                }
            }
        }
    }

    /// The room of `b` a piece stands in (its centre's).
    fn room_of(b: &Building, shape: &Shape) -> usize {
        b.room_at(shape.center()).expect("a piece stands in a room")
    }

    #[test]
    fn office_floors_get_desks_and_corridors_stay_clear() {
        use crate::office::{OfficeParams, generate_office};
        let params = FurnishParams::default();
        for seed in 0..3 {
            let plan = generate_office(&OfficeParams::default(), 1_000_000 + seed).unwrap();
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            assert_eq!(params.style.resolve(&b), FurnishStyle::Office);
            let scene = furnish(&plan, &params, seed).unwrap();
            let empty = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
            let full = NavGrid::new(&plan, &scene.furniture, NavParams::default()).unwrap();
            assert_eq!(empty.components(20).len(), full.components(20).len(), "seed {seed}");
            assert!(scene.furniture.iter().all(|f| f.kind != FurnitureKind::Bed), "seed {seed}: a bed");
            let label = |f: &Furniture| b.rooms()[room_of(&b, &f.shape)].label().unwrap_or("").to_string();
            // Every office big enough has a desk; stairwells stay empty.
            for r in b.rooms().iter().filter(|r| r.label() == Some("office") && r.area_m2 >= 6.0) {
                assert!(
                    scene
                        .furniture
                        .iter()
                        .any(|f| f.kind == FurnitureKind::Desk && room_of(&b, &f.shape) == r.id),
                    "seed {seed}: office {} has no desk",
                    r.id
                );
            }
            assert!(scene.furniture.iter().all(|f| label(f) != "stairwell"), "seed {seed}");
            // Corridor pieces are shallow and keep the passage between them.
            let corridor: Vec<&Furniture> =
                scene.furniture.iter().filter(|f| label(f) == "corridor").collect();
            assert!(!corridor.is_empty(), "seed {seed}: no corridor piece");
            for (k, f) in corridor.iter().enumerate() {
                let depth = match f.shape {
                    Shape::Box { half_extents, .. } => 2.0 * half_extents[1],
                    Shape::Cylinder { radius_m, .. } => 2.0 * radius_m,
                };
                assert!(depth <= 0.45 + 1e-9, "seed {seed}: {f:?} is {depth} m deep");
                let (lo, hi) = f.shape.bounds();
                for g in &corridor[k + 1..] {
                    let mut y = lo[1];
                    while y <= hi[1] {
                        let mut x = lo[0];
                        while x <= hi[0] {
                            if f.shape.contains([x, y], 0.0) {
                                // The gap is kept on the 0.1 m cells the pieces take.
                                assert!(
                                    !g.shape.contains([x, y], params.corridor_gap_m - 0.2),
                                    "seed {seed}: {f:?} and {g:?} narrow the corridor"
                                );
                            }
                            x += 0.05;
                        }
                        y += 0.05;
                    }
                }
            }
        }
    }

    /// An office floor whose rooms carry numbers instead of kinds (as an imported building's do)
    /// is still furnished as offices: its corridors are told by their shape and stay clear.
    #[test]
    fn an_unlabelled_office_floor_is_told_by_its_shape() {
        use crate::office::{OfficeParams, generate_office};
        for seed in 0..2 {
            let labelled = generate_office(&OfficeParams::default(), 1_000_000 + seed).unwrap();
            let mut plan = labelled.clone();
            for (k, r) in plan.rooms.iter_mut().enumerate() {
                r.label = format!("{}", 100 + k);
            }
            let b = Building::new(plan.clone(), BuildingParams::default()).unwrap();
            assert_eq!(FurnishStyle::Auto.resolve(&b), FurnishStyle::Office, "seed {seed}");
            let truth = Building::new(labelled, BuildingParams::default()).unwrap();
            let mut corridors = 0;
            for r in b.rooms() {
                let kind = OfficeRoom::of(r, || half_widths_m(&b)[r.id]);
                match truth.rooms()[r.id].label() {
                    Some("corridor") => {
                        assert_eq!(kind, OfficeRoom::Corridor, "seed {seed}: room {}", r.id);
                        corridors += 1;
                    }
                    Some("office") => assert_eq!(kind, OfficeRoom::Office, "seed {seed}: room {}", r.id),
                    _ => assert_ne!(kind, OfficeRoom::Corridor, "seed {seed}: room {}", r.id),
                }
            }
            assert!(corridors >= 1);
            let scene = furnish(&plan, &FurnishParams::default(), seed).unwrap();
            assert!(scene.furniture.iter().any(|f| f.kind == FurnitureKind::Desk));
            assert!(scene.furniture.iter().all(|f| f.kind != FurnitureKind::Bed));
        }
    }

    #[test]
    fn homes_are_furnished_as_before_and_the_style_can_be_forced() {
        use crate::office::{OfficeParams, generate_office};
        let home = FurnishParams { style: FurnishStyle::Home, ..FurnishParams::default() };
        // No house the committed models learnt in or were chosen on (the first training seeds and
        // the descriptors' at +500,000; the benchmark's and the policy's evaluation houses) is
        // taken for an office floor, though some have a room labelled `office`.
        let seeds = (0..300)
            .chain(500_000..500_100)
            .chain(1_000_000..1_000_100)
            .chain(1_400_000..1_400_256)
            .chain(1_700_000..1_700_008)
            .chain(1_900_000..1_900_008);
        for seed in seeds {
            let plan = generate_house(&HouseParams::default(), seed).unwrap();
            let b = Building::new(plan, BuildingParams::default()).unwrap();
            assert_eq!(FurnishStyle::Auto.resolve(&b), FurnishStyle::Home, "house {seed}");
        }
        for seed in 0..4 {
            let plan = generate_house(&HouseParams::default(), seed).unwrap();
            assert_eq!(
                furnish(&plan, &FurnishParams::default(), seed).unwrap().to_json(),
                furnish(&plan, &home, seed).unwrap().to_json()
            );
        }
        let plan = generate_office(&OfficeParams::default(), 1_000_000).unwrap();
        let homely = furnish(&plan, &home, 0).unwrap();
        assert!(homely.furniture.iter().all(|f| f.kind != FurnitureKind::Desk));
        let office = furnish(&plan, &FurnishParams { style: FurnishStyle::Office, ..home }, 0).unwrap();
        assert_eq!(office.to_json(), furnish(&plan, &FurnishParams::default(), 0).unwrap().to_json());
        let bad = FurnishParams { corridor_gap_m: f64::NAN, ..FurnishParams::default() };
        assert!(furnish(&plan, &bad, 0).unwrap_err().to_string().contains("corridor_gap_m"));
    }

    #[test]
    fn same_seed_same_bytes() {
        let plan = generate_house(&HouseParams::default(), 3).unwrap();
        let a = furnish(&plan, &FurnishParams::default(), 11).unwrap().to_json();
        let b = furnish(&plan, &FurnishParams::default(), 11).unwrap().to_json();
        assert_eq!(a, b);
        let c = furnish(&plan, &FurnishParams::default(), 12).unwrap().to_json();
        assert_ne!(a, c);
        let back = Scene::from_json(&a).unwrap();
        assert_eq!(back.to_json(), a, "scene JSON round trip");
    }

    /// A scene whose furniture reaches far outside its plan is refused, naming the piece: the
    /// same size limit as plans (a 1 km box once hung `render-plan --scene`, a 10 km cylinder made
    /// `render --scene` ask for 6.9 GB).
    #[test]
    fn furniture_far_outside_the_plan_is_refused() {
        let plan = generate_house(&HouseParams::default(), 3).unwrap();
        let scene = furnish(&plan, &FurnishParams::default(), 11).unwrap();
        let mut doc: serde_json::Value = serde_json::from_str(&scene.to_json()).unwrap();
        let n = doc["furniture"].as_array().unwrap().len();
        for (shape, value) in [
            (
                "box",
                serde_json::json!({ "type": "box", "center": [3.0, 3.0], "half_extents": [1000.0, 0.5], "yaw_rad": 0.0 }),
            ),
            (
                "cylinder",
                serde_json::json!({ "type": "cylinder", "center": [3.0, 3.0], "radius_m": 10000.0 }),
            ),
        ] {
            let mut d = doc.clone();
            d["furniture"][n - 1]["shape"] = value;
            let e = Scene::from_json(&d.to_string()).unwrap_err().to_string();
            assert!(
                e.contains(&format!("furniture[{}]", n - 1)) && e.contains("outside the plan"),
                "{shape}: {e}"
            );
        }
        // Within the margin is fine.
        doc["furniture"][0]["height_m"] = serde_json::json!(1.0);
        assert!(Scene::from_json(&doc.to_string()).is_ok());
    }
}
