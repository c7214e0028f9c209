//! A plan analysed on a grid: its interior, its rooms, and which rooms each door joins.

use crate::error::{FloorPlanError, Result};
use crate::geom::{self, Point};
use crate::model::FloorPlan;
use crate::raster::{CellKind, GridSpec, Raster};

/// Knobs of [`Building::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildingParams {
    /// Grid resolution, metres per cell.
    pub res_m: f64,
    /// Interior pieces smaller than this are not rooms (wall junction pockets, shafts), m².
    pub min_room_area_m2: f64,
}

impl Default for BuildingParams {
    fn default() -> Self {
        Self { res_m: 0.1, min_room_area_m2: 0.5 }
    }
}

/// What lies on one side of a door.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// A room, by index into [`Building::rooms`].
    Room(usize),
    /// Free space outside the building.
    Outside,
    /// No free cell touches the door on this side (a wall, or a pocket too small to be a room).
    Nothing,
}

/// A door of the plan and the two sides it joins.
#[derive(Clone, Debug, PartialEq)]
pub struct DoorLink {
    /// Index into the plan's `doors`.
    pub door: usize,
    /// Centre of the door, metres.
    pub center: Point,
    /// Width of the opening, metres.
    pub width_m: f64,
    /// Whether the door is open.
    pub open: bool,
    /// Left and right of the door line (seen from `a` towards `b`).
    pub sides: [Side; 2],
}

impl DoorLink {
    /// The two distinct rooms the door joins, if it joins two rooms.
    pub fn rooms(&self) -> Option<(usize, usize)> {
        match self.sides {
            [Side::Room(a), Side::Room(b)] if a != b => Some((a.min(b), a.max(b))),
            _ => None,
        }
    }

    /// Whether the door leads from a room to the outside.
    pub fn is_exterior(&self) -> bool {
        matches!(self.sides, [Side::Room(_), Side::Outside] | [Side::Outside, Side::Room(_)])
    }
}

/// A room: a connected piece of interior free space with every door closed.
#[derive(Clone, Debug, PartialEq)]
pub struct Room {
    /// Index in [`Building::rooms`].
    pub id: usize,
    /// Number of grid cells.
    pub cells: usize,
    /// Floor area, m².
    pub area_m2: f64,
    /// Mean of the cell centres (may lie outside a non-convex room).
    pub centroid: Point,
    /// The room's cell centre nearest the centroid: always inside the room.
    pub anchor: Point,
    /// Labels of the plan's `rooms` entries that fall inside it, in plan order.
    pub labels: Vec<String>,
    /// Doors on its boundary, as indices into [`Building::doors`] (= the plan's `doors`).
    pub doors: Vec<usize>,
}

impl Room {
    /// The first label, if any.
    pub fn label(&self) -> Option<&str> {
        self.labels.first().map(String::as_str)
    }
}

const NO_ROOM: u32 = u32::MAX;

/// A floor plan with its raster, interior and rooms: what the simulator and planners work on.
#[derive(Clone, Debug)]
pub struct Building {
    plan: FloorPlan,
    params: BuildingParams,
    raster: Raster,
    interior: Vec<bool>,
    room_of: Vec<u32>,
    rooms: Vec<Room>,
    doors: Vec<DoorLink>,
    passable: Vec<bool>,
}

impl Building {
    /// Rasterizes and analyses `plan` (which is validated first).
    pub fn new(plan: FloorPlan, params: BuildingParams) -> Result<Self> {
        plan.validate()?;
        if !(params.min_room_area_m2.is_finite() && params.min_room_area_m2 >= 0.0) {
            return Err(FloorPlanError::Param {
                name: "min_room_area_m2",
                reason: format!("is {}; it must be finite and >= 0", params.min_room_area_m2),
            });
        }
        let raster = Raster::new(&plan, params.res_m)?;
        let spec = *raster.spec();
        let n = spec.len();

        // Outside: free cells reachable from the grid border with doors and windows closed.
        let mut outside = vec![false; n];
        let mut stack = Vec::new();
        for i in 0..spec.nx {
            stack.push(spec.index(i, 0));
            stack.push(spec.index(i, spec.ny - 1));
        }
        for j in 0..spec.ny {
            stack.push(spec.index(0, j));
            stack.push(spec.index(spec.nx - 1, j));
        }
        while let Some(k) = stack.pop() {
            if outside[k] || raster.kind(k) != CellKind::Free {
                continue;
            }
            outside[k] = true;
            stack.extend(spec.neighbours4(k));
        }
        let interior: Vec<bool> = (0..n).map(|k| raster.kind(k) == CellKind::Free && !outside[k]).collect();

        // Rooms: 4-connected components of the interior, large enough.
        let cell_area = spec.res * spec.res;
        let mut room_of = vec![NO_ROOM; n];
        let mut seen = vec![false; n];
        let mut rooms = Vec::new();
        let mut members = Vec::new();
        for start in 0..n {
            if !interior[start] || seen[start] {
                continue;
            }
            members.clear();
            seen[start] = true;
            stack.push(start);
            while let Some(k) = stack.pop() {
                members.push(k);
                for nb in spec.neighbours4(k) {
                    if interior[nb] && !seen[nb] {
                        seen[nb] = true;
                        stack.push(nb);
                    }
                }
            }
            let area = members.len() as f64 * cell_area;
            if area < params.min_room_area_m2 {
                continue;
            }
            let id = rooms.len();
            let mut c = [0.0; 2];
            for &k in &members {
                room_of[k] = id as u32;
                let (i, j) = spec.cell(k);
                let p = spec.center(i, j);
                c[0] += p[0];
                c[1] += p[1];
            }
            let centroid = [c[0] / members.len() as f64, c[1] / members.len() as f64];
            let anchor = members
                .iter()
                .map(|&k| {
                    let (i, j) = spec.cell(k);
                    spec.center(i, j)
                })
                .min_by(|a, b| geom::dist(*a, centroid).total_cmp(&geom::dist(*b, centroid)))
                .unwrap_or(centroid);
            rooms.push(Room {
                id,
                cells: members.len(),
                area_m2: area,
                centroid,
                anchor,
                labels: Vec::new(),
                doors: Vec::new(),
            });
        }

        // Doors: tally what touches each door's cells on either side of its line.
        let mut door_cells: Vec<Vec<usize>> = vec![Vec::new(); plan.doors.len()];
        for k in 0..n {
            if let Some(d) = raster.door_at(k) {
                door_cells[d].push(k);
            }
        }
        let mut doors = Vec::with_capacity(plan.doors.len());
        for (di, door) in plan.doors.iter().enumerate() {
            let u = geom::sub(door.b, door.a);
            // (side, label) counts; label: room index, or rooms.len() for outside.
            let mut tally: [std::collections::BTreeMap<usize, usize>; 2] = Default::default();
            for &k in &door_cells[di] {
                for nb in spec.neighbours4(k) {
                    if raster.kind(nb) != CellKind::Free {
                        continue;
                    }
                    let label = if outside[nb] {
                        rooms.len()
                    } else if room_of[nb] != NO_ROOM {
                        room_of[nb] as usize
                    } else {
                        continue;
                    };
                    let (i, j) = spec.cell(nb);
                    let side = usize::from(geom::cross(u, geom::sub(spec.center(i, j), door.a)) < 0.0);
                    *tally[side].entry(label).or_default() += 1;
                }
            }
            let pick = |t: &std::collections::BTreeMap<usize, usize>| -> Side {
                match t.iter().max_by_key(|(label, count)| (**count, std::cmp::Reverse(**label))) {
                    None => Side::Nothing,
                    Some((&l, _)) if l == rooms.len() => Side::Outside,
                    Some((&l, _)) => Side::Room(l),
                }
            };
            let sides = [pick(&tally[0]), pick(&tally[1])];
            for s in sides {
                if let Side::Room(r) = s
                    && !rooms[r].doors.contains(&di)
                {
                    rooms[r].doors.push(di);
                }
            }
            doors.push(DoorLink {
                door: di,
                center: geom::midpoint(door.a, door.b),
                width_m: geom::dist(door.a, door.b),
                open: door.open,
                sides,
            });
        }

        // Passable: interior floor, and the cells of open doors between two rooms.
        let mut passable = interior.clone();
        for k in 0..n {
            if let Some(d) = raster.door_at(k)
                && doors[d].open
                && doors[d].rooms().is_some()
            {
                passable[k] = true;
            }
        }

        let mut building = Self { plan, params, raster, interior, room_of, rooms, doors, passable };
        for label in building.plan.rooms.clone() {
            if let Some(r) = building.room_near(label.at, 0.5) {
                building.rooms[r].labels.push(label.label);
            }
        }
        Ok(building)
    }

    /// The plan.
    pub fn plan(&self) -> &FloorPlan {
        &self.plan
    }

    /// The parameters it was analysed with.
    pub fn params(&self) -> &BuildingParams {
        &self.params
    }

    /// The raster.
    pub fn raster(&self) -> &Raster {
        &self.raster
    }

    /// The grid.
    pub fn spec(&self) -> &GridSpec {
        self.raster.spec()
    }

    /// Per cell: free floor inside the building (doors and windows closed).
    pub fn interior(&self) -> &[bool] {
        &self.interior
    }

    /// Per cell: interior floor, or a cell of an open door between two rooms. The robot's free
    /// space before inflation by its radius (exterior doors are not passable).
    pub fn passable(&self) -> &[bool] {
        &self.passable
    }

    /// The rooms, ordered by their first cell in row-major order.
    pub fn rooms(&self) -> &[Room] {
        &self.rooms
    }

    /// One entry per plan door, in plan order.
    pub fn doors(&self) -> &[DoorLink] {
        &self.doors
    }

    /// The room of a cell, if it belongs to one.
    #[inline]
    pub fn room_of_cell(&self, index: usize) -> Option<usize> {
        let r = self.room_of[index];
        (r != NO_ROOM).then_some(r as usize)
    }

    /// The room containing point `p`, if any.
    pub fn room_at(&self, p: Point) -> Option<usize> {
        let spec = self.spec();
        let (i, j) = spec.locate(p)?;
        self.room_of_cell(spec.index(i, j))
    }

    /// The room at `p`, or else the room of the nearest room cell within `radius_m` (Chebyshev
    /// rings of cells, nearest centre first).
    pub fn room_near(&self, p: Point, radius_m: f64) -> Option<usize> {
        if let Some(r) = self.room_at(p) {
            return Some(r);
        }
        let spec = self.spec();
        let fi = ((p[0] - spec.x0) / spec.res).floor() as i64;
        let fj = ((p[1] - spec.y0) / spec.res).floor() as i64;
        let rings = (radius_m / spec.res).ceil() as i64;
        let mut best: Option<(f64, usize)> = None;
        for di in -rings..=rings {
            for dj in -rings..=rings {
                let (i, j) = (fi + di, fj + dj);
                if i < 0 || j < 0 || i as usize >= spec.nx || j as usize >= spec.ny {
                    continue;
                }
                let (i, j) = (i as usize, j as usize);
                if let Some(r) = self.room_of_cell(spec.index(i, j)) {
                    let d = geom::dist(spec.center(i, j), p);
                    if d <= radius_m && best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, r));
                    }
                }
            }
        }
        best.map(|(_, r)| r)
    }

    /// Total interior floor area, m².
    pub fn interior_area_m2(&self) -> f64 {
        let res = self.spec().res;
        self.interior.iter().filter(|&&b| b).count() as f64 * res * res
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Door, RoomLabel, Wall};

    fn wall(a: Point, b: Point) -> Wall {
        Wall { a, b, thickness: 0.1 }
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Wall> {
        vec![
            wall([x0, y0], [x1, y0]),
            wall([x1, y0], [x1, y1]),
            wall([x1, y1], [x0, y1]),
            wall([x0, y1], [x0, y0]),
        ]
    }

    /// Two 4 × 4 m rooms side by side, a door in the shared wall.
    pub(crate) fn two_rooms(open: bool) -> FloorPlan {
        let mut walls = rect(0.0, 0.0, 8.0, 4.0);
        walls.push(wall([4.0, 0.0], [4.0, 4.0]));
        FloorPlan {
            name: "two-rooms".into(),
            walls,
            doors: vec![Door { a: [4.0, 1.5], b: [4.0, 2.4], open }],
            windows: vec![],
            rooms: vec![
                RoomLabel { label: "west".into(), at: [2.0, 2.0] },
                RoomLabel { label: "east".into(), at: [6.0, 2.0] },
            ],
            ceiling_m: None,
        }
    }

    fn build(plan: FloorPlan) -> Building {
        Building::new(plan, BuildingParams::default()).unwrap()
    }

    #[test]
    fn two_rooms_and_a_door() {
        let b = build(two_rooms(true));
        assert_eq!(b.rooms().len(), 2);
        let west = b.room_at([2.0, 2.0]).unwrap();
        let east = b.room_at([6.0, 2.0]).unwrap();
        assert_ne!(west, east);
        assert_eq!(b.rooms()[west].label(), Some("west"));
        assert_eq!(b.rooms()[east].label(), Some("east"));
        assert_eq!(b.doors()[0].rooms(), Some((west.min(east), west.max(east))));
        assert_eq!(b.rooms()[west].doors, vec![0]);
        // Each room: 3.8 m of floor inside 0.1 m walls drawn two cells thick: 3.8 × 3.8 m.
        for r in b.rooms() {
            assert!((r.area_m2 - 3.8 * 3.8).abs() < 0.01, "area {}", r.area_m2);
        }
        let (i, j) = b.spec().locate([4.0, 2.0]).unwrap();
        assert!(b.passable()[b.spec().index(i, j)], "open door between rooms is passable");
        assert!(!b.interior()[b.spec().index(i, j)], "a door cell is not floor");
    }

    #[test]
    fn closed_door_still_joins_rooms_but_is_not_passable() {
        let b = build(two_rooms(false));
        assert_eq!(b.rooms().len(), 2);
        assert!(b.doors()[0].rooms().is_some());
        let (i, j) = b.spec().locate([4.0, 2.0]).unwrap();
        assert!(!b.passable()[b.spec().index(i, j)]);
    }

    #[test]
    fn room_reachable_only_through_another() {
        // West room with an exterior door; middle room; east room reached through the middle.
        let mut walls = rect(0.0, 0.0, 9.0, 3.0);
        walls.push(wall([3.0, 0.0], [3.0, 3.0]));
        walls.push(wall([6.0, 0.0], [6.0, 3.0]));
        let plan = FloorPlan {
            name: "chain".into(),
            walls,
            doors: vec![
                Door { a: [0.0, 1.0], b: [0.0, 2.0], open: true },
                Door { a: [3.0, 1.0], b: [3.0, 2.0], open: true },
                Door { a: [6.0, 1.0], b: [6.0, 2.0], open: true },
            ],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let b = build(plan);
        assert_eq!(b.rooms().len(), 3);
        assert!(b.doors()[0].is_exterior());
        assert!(b.doors()[0].rooms().is_none());
        let (w, m, e) =
            (b.room_at([1.5, 1.5]).unwrap(), b.room_at([4.5, 1.5]).unwrap(), b.room_at([7.5, 1.5]).unwrap());
        assert_eq!(b.doors()[1].rooms(), Some((w.min(m), w.max(m))));
        assert_eq!(b.doors()[2].rooms(), Some((m.min(e), m.max(e))));
        assert_eq!(b.rooms()[e].doors, vec![2]);
        let (i, j) = b.spec().locate([0.0, 1.5]).unwrap();
        assert!(!b.passable()[b.spec().index(i, j)], "exterior doors are not passable");
    }

    #[test]
    fn gap_in_outer_wall_makes_that_part_outside() {
        // Two rooms; the east room's outer wall has a 0.6 m gap with no door in it.
        let mut walls = vec![
            wall([0.0, 0.0], [8.0, 0.0]),
            wall([0.0, 4.0], [8.0, 4.0]),
            wall([0.0, 0.0], [0.0, 4.0]),
            wall([8.0, 0.0], [8.0, 1.7]),
            wall([8.0, 2.3], [8.0, 4.0]),
        ];
        walls.push(wall([4.0, 0.0], [4.0, 4.0]));
        let plan = FloorPlan {
            name: "gap".into(),
            walls,
            doors: vec![Door { a: [4.0, 1.5], b: [4.0, 2.4], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let b = build(plan);
        assert_eq!(b.rooms().len(), 1, "only the closed west room is a room");
        assert!(b.room_at([2.0, 2.0]).is_some());
        assert!(b.room_at([6.0, 2.0]).is_none());
        assert!(b.doors()[0].is_exterior());
    }

    #[test]
    fn room_near_finds_the_room_from_a_wall() {
        let b = build(two_rooms(true));
        assert_eq!(b.room_at([0.0, 2.0]), None);
        let r = b.room_near([0.0, 2.0], 0.5).unwrap();
        assert_eq!(Some(r), b.room_at([2.0, 2.0]));
        assert_eq!(b.room_near([-3.0, 2.0], 0.5), None);
    }
}
