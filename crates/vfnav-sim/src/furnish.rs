//! `furnish`: furniture along walls and in room centres (never blocking a door, never cutting a
//! room apart) and materials per room, all from a seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_core::stable_hash;
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Point, RayCaster};

use crate::error::{Result, SimError};
use crate::navgrid::{NavGrid, NavParams};
use crate::scene::{Furniture, FurnitureKind, Look, Materials, Rgb, Scene, Shape, Texture};

/// Knobs of [`furnish`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FurnishParams {
    /// Pieces of furniture per 10 m² of room (0 for an empty scene).
    pub density: f64,
    /// Free distance kept from every point of each door between rooms, metres.
    pub door_clearance_m: f64,
    /// The robot the scene must stay navigable for.
    pub nav: NavParams,
}

impl Default for FurnishParams {
    fn default() -> Self {
        Self { density: 1.2, door_clearance_m: 0.6, nav: NavParams::default() }
    }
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
    let building = Building::new(plan.clone(), BuildingParams::default())?;
    let materials = materials(&building, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4655_524e_4953_4800);
    let caster = RayCaster::new(plan);
    let mut nav = NavGrid::new(plan, &[], params.nav)?;
    let baseline = nav.components(20).len();
    let mut taken = vec![false; building.spec().len()];
    let mut furniture = Vec::new();
    for room in building.rooms() {
        let cells: Vec<usize> =
            (0..building.spec().len()).filter(|&k| building.room_of_cell(k) == Some(room.id)).collect();
        let expected = room.area_m2 / 10.0 * params.density;
        let n =
            ((expected * rng.random_range(0.6..1.4)).round() as usize).max(usize::from(room.area_m2 >= 6.0));
        let mut has_bed = false;
        for _ in 0..n {
            for _attempt in 0..24 {
                let (i, j) = building.spec().cell(cells[rng.random_range(0..cells.len())]);
                let p = building.spec().center(i, j);
                let along_wall = rng.random_bool(0.65);
                let (kind, shape, height) = if along_wall {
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
                    let mut best: Option<(f64, f64)> = None;
                    for k in 0..4 {
                        let a = k as f64 * std::f64::consts::FRAC_PI_2;
                        if let Some(hit) = caster.first_hit(p, a, 8.0)
                            && best.is_none_or(|(bd, _)| hit.dist_m < bd)
                        {
                            best = Some((hit.dist_m, a));
                        }
                    }
                    let Some((dist, a)) = best else { continue };
                    let off = dist - 0.05 - d * 0.5;
                    let center: Point = [p[0] + off * a.cos(), p[1] + off * a.sin()];
                    let shape = Shape::Box {
                        center,
                        half_extents: [w * 0.5, d * 0.5],
                        yaw_rad: a - std::f64::consts::FRAC_PI_2,
                    };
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
                if !fits(&building, room.id, &shape, &taken, params.door_clearance_m) {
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
