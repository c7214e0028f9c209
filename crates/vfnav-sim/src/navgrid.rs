//! The robot's configuration space on a fine grid (the furnished scene, inflated by the robot's
//! radius) and geodesic distance fields on it.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use vfnav_floorplan::{Building, BuildingParams, FloorPlan, GridSpec, Point};

use crate::error::{Result, SimError};
use crate::scene::{Furniture, Shape};

/// Knobs of [`NavGrid`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavParams {
    /// Grid resolution, metres (≤ 0.05 for geodesics).
    pub res_m: f64,
    /// Robot radius, metres.
    pub robot_radius_m: f64,
}

impl Default for NavParams {
    fn default() -> Self {
        Self { res_m: 0.05, robot_radius_m: 0.15 }
    }
}

/// The 16 moves of the distance fields, `(di, dj, length in cells)`: one-cell steps and knight's
/// moves, in scan order (dj, then di, from −2 to 2), the order [`DistanceField::path_from`]
/// breaks ties by.
const MOVES: [(i32, i32, f32); 16] = [
    (-1, -2, 2.236_068),
    (1, -2, 2.236_068),
    (-2, -1, 2.236_068),
    (-1, -1, std::f32::consts::SQRT_2),
    (0, -1, 1.0),
    (1, -1, std::f32::consts::SQRT_2),
    (2, -1, 2.236_068),
    (-1, 0, 1.0),
    (1, 0, 1.0),
    (-2, 1, 2.236_068),
    (-1, 1, std::f32::consts::SQRT_2),
    (0, 1, 1.0),
    (1, 1, std::f32::consts::SQRT_2),
    (2, 1, 2.236_068),
    (-1, 2, 2.236_068),
    (1, 2, 2.236_068),
];

/// Where the robot's centre may be: a cell is free when every point of it is at least the robot's
/// radius away from every obstacle cell (walls, windows, closed and exterior doors, outside,
/// furniture). Conservative: a robot whose centre is in a free cell touches nothing.
#[derive(Clone, Debug)]
pub struct NavGrid {
    spec: GridSpec,
    params: NavParams,
    /// Obstacles before inflation.
    blocked: Vec<bool>,
    /// Free configuration space.
    free: Vec<bool>,
    /// Offsets (di, dj) of obstacle cells that forbid a cell.
    offsets: Vec<(i32, i32)>,
}

impl NavGrid {
    /// The configuration space of `plan` with `furniture`.
    pub fn new(plan: &FloorPlan, furniture: &[Furniture], params: NavParams) -> Result<Self> {
        if !(params.res_m.is_finite() && params.res_m > 0.0 && params.res_m <= 0.1) {
            return Err(SimError::Param {
                name: "res_m",
                reason: format!("is {}; need (0, 0.1]", params.res_m),
            });
        }
        if !(params.robot_radius_m.is_finite() && (0.0..=1.0).contains(&params.robot_radius_m)) {
            return Err(SimError::Param {
                name: "robot_radius_m",
                reason: format!("is {}; need [0, 1]", params.robot_radius_m),
            });
        }
        let fine =
            Building::new(plan.clone(), BuildingParams { res_m: params.res_m, min_room_area_m2: 0.5 })?;
        let spec = *fine.spec();
        let blocked: Vec<bool> = fine.passable().iter().map(|&p| !p).collect();
        let r_cells = params.robot_radius_m / params.res_m;
        let reach = r_cells.ceil() as i32 + 1;
        let mut offsets = Vec::new();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let gx = (di.abs() - 1).max(0) as f64;
                let gy = (dj.abs() - 1).max(0) as f64;
                if (gx * gx + gy * gy).sqrt() < r_cells - 1e-9 || (di == 0 && dj == 0) {
                    offsets.push((di, dj));
                }
            }
        }
        let mut grid = Self { spec, params, free: vec![false; blocked.len()], blocked, offsets };
        for f in furniture {
            grid.mark_shape(&f.shape);
        }
        grid.inflate_all();
        Ok(grid)
    }

    fn mark_shape(&mut self, shape: &Shape) {
        let s = self.spec;
        let half_diag = s.res * std::f64::consts::FRAC_1_SQRT_2;
        let (lo, hi) = shape.bounds();
        let Some((i0, j0)) = s.locate([lo[0].max(s.x0), lo[1].max(s.y0)]) else { return };
        let top =
            [hi[0].min(s.x0 + (s.nx as f64 - 0.5) * s.res), hi[1].min(s.y0 + (s.ny as f64 - 0.5) * s.res)];
        let Some((i1, j1)) = s.locate(top) else { return };
        for j in j0..=j1 {
            for i in i0..=i1 {
                if shape.contains(s.center(i, j), half_diag) {
                    self.blocked[s.index(i, j)] = true;
                }
            }
        }
    }

    fn cell_free(&self, i: usize, j: usize) -> bool {
        let s = &self.spec;
        if self.blocked[s.index(i, j)] {
            return false;
        }
        for &(di, dj) in &self.offsets {
            let (a, b) = (i as i64 + di as i64, j as i64 + dj as i64);
            if a < 0
                || b < 0
                || a >= s.nx as i64
                || b >= s.ny as i64
                || self.blocked[s.index(a as usize, b as usize)]
            {
                return false;
            }
        }
        true
    }

    fn inflate_all(&mut self) {
        for j in 0..self.spec.ny {
            for i in 0..self.spec.nx {
                let k = self.spec.index(i, j);
                self.free[k] = self.cell_free(i, j);
            }
        }
    }

    /// Adds an obstacle and updates the free space around it.
    pub fn add_obstacle(&mut self, shape: &Shape) {
        self.mark_shape(shape);
        let s = self.spec;
        let margin = self.params.robot_radius_m + 2.0 * s.res;
        let (lo, hi) = shape.bounds();
        let (lo, hi) = ([lo[0] - margin, lo[1] - margin], [hi[0] + margin, hi[1] + margin]);
        let clampi = |v: f64, n: usize| ((v / s.res).floor().max(0.0) as usize).min(n - 1);
        let (i0, i1) = (clampi(lo[0] - s.x0, s.nx), clampi(hi[0] - s.x0, s.nx));
        let (j0, j1) = (clampi(lo[1] - s.y0, s.ny), clampi(hi[1] - s.y0, s.ny));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = s.index(i, j);
                self.free[k] = self.cell_free(i, j);
            }
        }
    }

    /// The grid.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// The parameters.
    pub fn params(&self) -> &NavParams {
        &self.params
    }

    /// Per cell: free configuration space.
    pub fn free_cells(&self) -> &[bool] {
        &self.free
    }

    /// Whether the robot may stand at `p`.
    pub fn is_free(&self, p: Point) -> bool {
        self.spec.locate(p).is_some_and(|(i, j)| self.free[self.spec.index(i, j)])
    }

    /// Connected pieces (4-connected) of free space with at least `min_cells` cells, largest first,
    /// as their cell counts.
    pub fn components(&self, min_cells: usize) -> Vec<usize> {
        let mut seen = vec![false; self.free.len()];
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for start in 0..self.free.len() {
            if !self.free[start] || seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut n = 0;
            while let Some(k) = stack.pop() {
                n += 1;
                for nb in self.spec.neighbours4(k) {
                    if self.free[nb] && !seen[nb] {
                        seen[nb] = true;
                        stack.push(nb);
                    }
                }
            }
            if n >= min_cells {
                sizes.push(n);
            }
        }
        sizes.sort_unstable_by(|a, b| b.cmp(a));
        sizes
    }

    /// The geodesic distance field to `goal` over free space (16-connected Dijkstra, no corner
    /// cutting). Fails if the goal is not free.
    pub fn distance_field(&self, goal: Point) -> Result<DistanceField> {
        self.weighted_field(goal, None)
    }

    /// Distance of every cell's centre to the nearest cell that is not free, metres (0 on
    /// blocked cells; a chamfer transform with weights 1, √2 and √5, exact to a few per cent).
    pub fn clearance(&self) -> Vec<f32> {
        let s = self.spec;
        let res = s.res as f32;
        let mut d: Vec<f32> = self.free.iter().map(|&f| if f { f32::INFINITY } else { 0.0 }).collect();
        const FWD: [(i64, i64, f32); 8] = [
            (-1, 0, 1.0),
            (0, -1, 1.0),
            (-1, -1, std::f32::consts::SQRT_2),
            (1, -1, std::f32::consts::SQRT_2),
            (-1, -2, 2.236_068),
            (1, -2, 2.236_068),
            (-2, -1, 2.236_068),
            (2, -1, 2.236_068),
        ];
        let (nx, ny) = (s.nx as i64, s.ny as i64);
        let mut pass = |sign: i64, order: &mut dyn Iterator<Item = (i64, i64)>| {
            for (i, j) in order {
                let k = s.index(i as usize, j as usize);
                let mut best = d[k];
                for &(di, dj, c) in &FWD {
                    let (a, b) = (i + sign * di, j + sign * dj);
                    if a >= 0 && b >= 0 && a < nx && b < ny {
                        best = best.min(d[s.index(a as usize, b as usize)] + c * res);
                    }
                }
                d[k] = best;
            }
        };
        pass(1, &mut (0..ny).flat_map(|j| (0..nx).map(move |i| (i, j))));
        pass(-1, &mut (0..ny).rev().flat_map(|j| (0..nx).rev().map(move |i| (i, j))));
        d
    }

    /// A distance field to `goal` whose moves cost more near obstacles: a move's length times
    /// `1 + weight · (margin_m − clearance) / margin_m` (the mean of its two cells, clearance
    /// from [`NavGrid::clearance`] capped at `margin_m`). Its shortest paths keep off walls,
    /// door frames and furniture where there is room; values are costs, not metres.
    pub fn clearance_field(&self, goal: Point, margin_m: f64, weight: f64) -> Result<DistanceField> {
        let m = margin_m.max(1e-6) as f32;
        let w: Vec<f32> =
            self.clearance().iter().map(|&c| 1.0 + weight as f32 * ((m - c.min(m)) / m)).collect();
        self.weighted_field(goal, Some(&w))
    }

    fn weighted_field(&self, goal: Point, weights: Option<&[f32]>) -> Result<DistanceField> {
        let s = self.spec;
        let wt = |k: usize| weights.map_or(1.0, |w| w[k]);
        let Some((gi, gj)) = s.locate(goal).filter(|&(i, j)| self.free[s.index(i, j)]) else {
            return Err(SimError::NotFree { what: "goal", x: goal[0], y: goal[1] });
        };
        let mut dist = vec![f32::INFINITY; s.len()];
        let mut heap = BinaryHeap::new();
        // The goal's cell and its free neighbours start at their straight-line distance.
        for dj in -1i64..=1 {
            for di in -1i64..=1 {
                let (a, b) = (gi as i64 + di, gj as i64 + dj);
                if a < 0 || b < 0 || a as usize >= s.nx || b as usize >= s.ny {
                    continue;
                }
                let k = s.index(a as usize, b as usize);
                if self.free[k] {
                    dist[k] = vfnav_floorplan::dist(goal, s.center(a as usize, b as usize)) as f32 * wt(k);
                    heap.push(Node(dist[k], k as u32));
                }
            }
        }
        let res = s.res as f32;
        let free_at = |i: i64, j: i64| -> bool {
            i >= 0
                && j >= 0
                && (i as usize) < s.nx
                && (j as usize) < s.ny
                && self.free[s.index(i as usize, j as usize)]
        };
        while let Some(Node(d, k)) = heap.pop() {
            let k = k as usize;
            if d > dist[k] {
                continue;
            }
            let (i, j) = s.cell(k);
            let (i, j) = (i as i64, j as i64);
            for &(di, dj, c) in &MOVES {
                let (ni, nj) = (i + di as i64, j + dj as i64);
                if !free_at(ni, nj) {
                    continue;
                }
                // The cells the move passes through must be free too.
                let through = match (di.abs(), dj.abs()) {
                    (1, 1) => free_at(i + di as i64, j) && free_at(i, j + dj as i64),
                    (2, 1) => free_at(i + (di / 2) as i64, j) && free_at(i + (di / 2) as i64, j + dj as i64),
                    (1, 2) => free_at(i, j + (dj / 2) as i64) && free_at(i + di as i64, j + (dj / 2) as i64),
                    _ => true,
                };
                if !through {
                    continue;
                }
                let nk = s.index(ni as usize, nj as usize);
                let nd = d + c * res * 0.5 * (wt(k) + wt(nk));
                if nd < dist[nk] {
                    dist[nk] = nd;
                    heap.push(Node(nd, nk as u32));
                }
            }
        }
        Ok(DistanceField { spec: s, dist, goal })
    }
}

#[derive(PartialEq)]
struct Node(f32, u32);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

/// Geodesic distances to one goal, per cell of a [`NavGrid`].
#[derive(Clone, Debug)]
pub struct DistanceField {
    spec: GridSpec,
    dist: Vec<f32>,
    goal: Point,
}

impl DistanceField {
    /// The goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Per-cell distances (metres; infinite where unreachable).
    pub fn cells(&self) -> &[f32] {
        &self.dist
    }

    /// The geodesic distance from `p` to the goal, metres: the best of the cell containing `p`
    /// and its 8 neighbours, plus the straight step to that cell's centre. Infinite when `p` is
    /// off the grid or cut off from the goal. Never below the straight-line distance.
    pub fn at(&self, p: Point) -> f64 {
        let s = &self.spec;
        let Some((i, j)) = s.locate(p) else { return f64::INFINITY };
        let mut best = f64::INFINITY;
        for dj in -1i64..=1 {
            for di in -1i64..=1 {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a as usize >= s.nx || b as usize >= s.ny {
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                let d = self.dist[s.index(a, b)] as f64;
                if d.is_finite() {
                    best = best.min(d + vfnav_floorplan::dist(p, s.center(a, b)));
                }
            }
        }
        // Next to the goal: the straight line.
        if vfnav_floorplan::dist(p, self.goal) <= s.res {
            best = best.min(vfnav_floorplan::dist(p, self.goal));
        }
        best
    }

    /// The shortest path from `p` towards the goal, at most `max_len_m` long: cell centres
    /// found by steepest descent of the field over the 16 moves of [`NavGrid::distance_field`]
    /// (ties to the first in `MOVES`),
    /// ending with the goal itself when it is reached. Empty when `p` is off the grid or cut off.
    pub fn path_from(&self, p: Point, max_len_m: f64) -> Vec<Point> {
        let s = &self.spec;
        let Some((mut i, mut j)) = s.locate(p) else { return Vec::new() };
        if !self.dist[s.index(i, j)].is_finite() {
            return Vec::new();
        }
        let mut out = Vec::new();
        let mut len = 0.0;
        let mut last = p;
        while len < max_len_m {
            let here = self.dist[s.index(i, j)];
            let mut best = (here, i, j);
            for &(di, dj, _) in &MOVES {
                let (a, b) = (i as i64 + i64::from(di), j as i64 + i64::from(dj));
                if a < 0 || b < 0 || a as usize >= s.nx || b as usize >= s.ny {
                    continue;
                }
                let d = self.dist[s.index(a as usize, b as usize)];
                if d < best.0 {
                    best = (d, a as usize, b as usize);
                }
            }
            if best.1 == i && best.2 == j {
                // A local minimum of the field: the goal's neighbourhood.
                out.push(self.goal);
                break;
            }
            (i, j) = (best.1, best.2);
            let c = s.center(i, j);
            len += vfnav_floorplan::dist(last, c);
            last = c;
            out.push(c);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfnav_floorplan::{Door, Wall};

    fn room(w: f64, h: f64) -> FloorPlan {
        let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        FloorPlan {
            name: "room".into(),
            walls: vec![
                wall([0.0, 0.0], [w, 0.0]),
                wall([w, 0.0], [w, h]),
                wall([w, h], [0.0, h]),
                wall([0.0, h], [0.0, 0.0]),
            ],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        }
    }

    #[test]
    fn clearance_from_walls() {
        let g = NavGrid::new(&room(4.0, 4.0), &[], NavParams::default()).unwrap();
        assert!(g.is_free([2.0, 2.0]));
        // The wall face is at 0.05 m; the robot's centre must stay 0.15 m from it.
        assert!(!g.is_free([0.15, 2.0]));
        assert!(g.is_free([0.3, 2.0]));
        assert!(!g.is_free([-1.0, 2.0]), "outside");
    }

    #[test]
    fn geodesic_in_an_empty_room_is_the_straight_line() {
        let g = NavGrid::new(&room(6.0, 6.0), &[], NavParams::default()).unwrap();
        let f = g.distance_field([1.0, 1.0]).unwrap();
        for p in
            [[5.0, 1.0], [5.0, 5.0], [1.3, 4.9], [1.0, 1.02], [4.2, 2.1], [4.2, 1.7], [4.2, 1.4], [4.2, 2.6]]
        {
            let straight = vfnav_floorplan::dist(p, [1.0, 1.0]);
            let d = f.at(p);
            assert!(d >= straight - 1e-5, "{p:?}: {d} below {straight} (beyond f32 rounding)");
            // 16-connected moves: at most 2.7 % longer, plus half a cell's diagonal at the start.
            assert!(d <= straight * 1.027 + 0.04, "{p:?}: {d} vs {straight}");
        }
    }

    #[test]
    fn clearance_is_the_distance_to_blocked_space() {
        let g = NavGrid::new(&room(4.0, 4.0), &[], NavParams::default()).unwrap();
        let c = g.clearance();
        let s = *g.spec();
        let at = |p: Point| {
            let (i, j) = s.locate(p).unwrap();
            f64::from(c[s.index(i, j)])
        };
        // Free space is [0.2, 3.8]² (wall faces at 0.05 m, radius 0.15 m): the centre is 1.8 m
        // from its edge, give or take a cell.
        assert!((at([2.0, 2.0]) - 1.8).abs() < 0.06, "{}", at([2.0, 2.0]));
        assert!((at([0.6, 2.0]) - 0.4).abs() < 0.06, "{}", at([0.6, 2.0]));
        assert_eq!(at([0.1, 2.0]), 0.0);
    }

    #[test]
    fn clearance_field_keeps_paths_off_door_frames() {
        let mut plan = room(8.0, 4.0);
        plan.walls.push(Wall { a: [4.0, 0.0], b: [4.0, 4.0], thickness: 0.1 });
        plan.doors.push(Door { a: [4.0, 1.0], b: [4.0, 2.0], open: true });
        let g = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
        // From low on the left to high on the right: the geodesic hugs the door's corners.
        let crossing = |f: &DistanceField| {
            let path = f.path_from([1.0, 0.5], 100.0);
            path.iter().find(|q| (q[0] - 4.0).abs() < 0.03).map(|q| q[1]).unwrap()
        };
        let geo = crossing(&g.distance_field([7.0, 3.5]).unwrap());
        let safe = crossing(&g.clearance_field([7.0, 3.5], 0.3, 3.0).unwrap());
        assert!((safe - 1.5).abs() < 0.1, "clearance path crosses at {safe}");
        assert!((safe - 1.5).abs() < (geo - 1.5).abs(), "{safe} vs geodesic {geo}");
        let f = g.clearance_field([7.0, 3.5], 0.3, 3.0).unwrap();
        assert!(f.at([1.0, 0.5]) >= g.distance_field([7.0, 3.5]).unwrap().at([1.0, 0.5]));
    }

    #[test]
    fn path_descends_to_the_goal_through_the_door() {
        let mut plan = room(8.0, 4.0);
        plan.walls.push(Wall { a: [4.0, 0.0], b: [4.0, 4.0], thickness: 0.1 });
        plan.doors.push(Door { a: [4.0, 1.5], b: [4.0, 2.4], open: true });
        let g = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
        let f = g.distance_field([6.0, 3.0]).unwrap();
        let path = f.path_from([1.0, 0.8], 100.0);
        assert_eq!(*path.last().unwrap(), [6.0, 3.0]);
        let mut prev = f.at([1.0, 0.8]);
        for q in &path {
            let d = f.at(*q);
            assert!(d < prev + 1e-6, "not descending: {d} after {prev}");
            assert!(g.is_free(*q), "{q:?} not free");
            prev = d;
        }
        // It passes the doorway.
        assert!(path.iter().any(|q| (q[0] - 4.0).abs() < 0.05 && (1.5..2.4).contains(&q[1])));
        let short = f.path_from([1.0, 0.8], 1.0);
        let len: f64 = short.windows(2).map(|w| vfnav_floorplan::dist(w[0], w[1])).sum();
        assert!(len <= 1.1, "{len}");
        assert!(f.path_from([-5.0, 0.0], 1.0).is_empty());
    }

    #[test]
    fn unreachable_is_infinite_and_goal_in_wall_refused() {
        let mut plan = room(8.0, 4.0);
        plan.walls.push(Wall { a: [4.0, 0.0], b: [4.0, 4.0], thickness: 0.1 });
        plan.doors.push(Door { a: [4.0, 1.5], b: [4.0, 2.4], open: false });
        let g = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
        let f = g.distance_field([2.0, 2.0]).unwrap();
        assert!(f.at([6.0, 2.0]).is_infinite());
        assert!(f.at([3.0, 2.0]).is_finite());
        assert!(g.distance_field([4.0, 2.0]).is_err());
        assert_eq!(g.components(10).len(), 2);
        plan.doors[0].open = true;
        let g = NavGrid::new(&plan, &[], NavParams::default()).unwrap();
        let f = g.distance_field([2.0, 2.0]).unwrap();
        let d = f.at([6.0, 2.0]);
        assert!((4.0..4.4).contains(&d), "through the door: {d}");
    }
}
