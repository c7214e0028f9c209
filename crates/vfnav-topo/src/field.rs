//! A cost-to-go field over a window of the occupancy grid (Dijkstra from one goal cell, the rest
//! of the grid left out, or the whole grid), and paths down it from any cell, computed once per
//! goal and followed in O(distance) per step: intermediate goals inside one room (steepest
//! descent) and the `astar` baseline's look-ahead (a true shortest path).

use std::collections::BinaryHeap;

use vfnav_floorplan::Point;

use crate::heap::MinEntry;
use crate::occupancy::OccupancyGrid;

/// A cell window `[i0, i1] × [j0, j1]` of the grid (inclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellWindow {
    /// First column.
    pub i0: usize,
    /// First row.
    pub j0: usize,
    /// Last column.
    pub i1: usize,
    /// Last row.
    pub j1: usize,
}

impl CellWindow {
    /// The cells of `grid` whose centres lie in the box `lo`–`hi` (metres), clipped to the grid.
    pub fn around(grid: &OccupancyGrid, lo: Point, hi: Point) -> Self {
        let col = |x: f64| (((x - grid.x0) / grid.res).floor().max(0.0) as usize).min(grid.nx - 1);
        let row = |y: f64| (((y - grid.y0) / grid.res).floor().max(0.0) as usize).min(grid.ny - 1);
        Self { i0: col(lo[0]), j0: row(lo[1]), i1: col(hi[0]), j1: row(hi[1]) }
    }

    /// The whole grid.
    pub fn all(grid: &OccupancyGrid) -> Self {
        Self { i0: 0, j0: 0, i1: grid.nx.saturating_sub(1), j1: grid.ny.saturating_sub(1) }
    }

    fn contains(&self, grid: &OccupancyGrid, c: usize) -> bool {
        let (i, j) = (c % grid.nx, c / grid.nx);
        (self.i0..=self.i1).contains(&i) && (self.j0..=self.j1).contains(&j)
    }
}

/// Costs to one goal cell inside a window (cells per cell: 1 straight, √2 diagonal).
#[derive(Clone, Debug)]
pub struct CostField {
    goal: usize,
    window: CellWindow,
    /// Row-major over the window.
    costs: Vec<f64>,
}

impl CostField {
    /// Dijkstra from `goal` over the free cells of `window`; `None` when the goal is blocked or
    /// outside the window.
    pub fn new(grid: &OccupancyGrid, goal: usize, window: CellWindow) -> Option<Self> {
        Self::build(grid, goal, window, |_| 1.0)
    }

    /// As [`CostField::new`], with each move into a cell nearer than `margin_m` to a blocked one
    /// costing up to `1 + weight` times as much (by `1 + weight · (margin_m − clearance) /
    /// margin_m`, with `clearance` from [`OccupancyGrid::clearance`]): paths down it keep off
    /// the walls where there is room and still pass where there is not. `None` also when
    /// `clearance` is not one value per cell; a margin or weight that is not positive and finite
    /// gives the plain field.
    pub fn with_clearance(
        grid: &OccupancyGrid,
        goal: usize,
        window: CellWindow,
        clearance: &[f32],
        margin_m: f64,
        weight: f64,
    ) -> Option<Self> {
        if clearance.len() != grid.len() {
            return None;
        }
        if !(margin_m.is_finite() && margin_m > 0.0 && weight.is_finite() && weight > 0.0) {
            return Self::new(grid, goal, window);
        }
        Self::build(grid, goal, window, |v| {
            1.0 + weight * ((margin_m - f64::from(clearance[v])) / margin_m).clamp(0.0, 1.0)
        })
    }

    /// Dijkstra from `goal`, a move into cell `v` costing its length times `factor(v)` (≥ 1).
    fn build(
        grid: &OccupancyGrid,
        goal: usize,
        window: CellWindow,
        factor: impl Fn(usize) -> f64,
    ) -> Option<Self> {
        if goal >= grid.len() || grid.is_blocked(goal) || !window.contains(grid, goal) {
            return None;
        }
        let w = window.i1 - window.i0 + 1;
        let h = window.j1 - window.j0 + 1;
        let local = |c: usize| (c / grid.nx - window.j0) * w + (c % grid.nx - window.i0);
        let mut costs = vec![f64::INFINITY; w * h];
        let mut heap = BinaryHeap::new();
        costs[local(goal)] = 0.0;
        heap.push(MinEntry { key: 0.0, cell: goal });
        while let Some(MinEntry { key, cell: u }) = heap.pop() {
            if key > costs[local(u)] {
                continue;
            }
            // Costs run from the goal outwards: the move entering `u` on the way to the goal is
            // the one from `v`, so `u`'s clearance prices it.
            let f = factor(u);
            for k in 0..8 {
                if let Some((v, c)) = grid.step(u, k)
                    && window.contains(grid, v)
                    && key + c * f < costs[local(v)]
                {
                    costs[local(v)] = key + c * f;
                    heap.push(MinEntry { key: key + c * f, cell: v });
                }
            }
        }
        Some(Self { goal, window, costs })
    }

    /// The goal cell.
    pub fn goal(&self) -> usize {
        self.goal
    }

    /// The cost from cell `c` to the goal, cells (infinite when unreachable or outside).
    pub fn cost(&self, grid: &OccupancyGrid, c: usize) -> f64 {
        if c >= grid.len() || !self.window.contains(grid, c) {
            return f64::INFINITY;
        }
        let w = self.window.i1 - self.window.i0 + 1;
        self.costs[(c / grid.nx - self.window.j0) * w + (c % grid.nx - self.window.i0)]
    }

    /// A path down the costs from `from` (steepest descent: each move to the neighbour of lowest
    /// cost, which can be a little longer than the shortest) for `max_m` metres or to the goal
    /// when it is nearer, as cell centres starting at `from`'s; `None` when `from` cannot reach
    /// the goal.
    pub fn path(&self, grid: &OccupancyGrid, from: usize, max_m: f64) -> Option<Vec<Point>> {
        self.descend(grid, from, max_m, false)
            .map(|cells| cells.into_iter().map(|c| grid.center(c)).collect())
    }

    /// A shortest path from `from` for `max_m` metres or to the goal when it is nearer, as cells
    /// starting at `from`; `None` when `from` cannot reach the goal. Each move goes to the
    /// neighbour whose cost plus the move's length is lowest, which is the cell's own cost (the
    /// field is Dijkstra's): the path is as short as A* from `from` finds; where several are
    /// equally short it may take another. (On a field [`CostField::with_clearance`] made, the
    /// path is a steepest one of its costs, not the shortest.)
    pub fn shortest_cells(&self, grid: &OccupancyGrid, from: usize, max_m: f64) -> Option<Vec<usize>> {
        self.descend(grid, from, max_m, true)
    }

    /// Moves to the neighbour of lowest cost (`with_step`: lowest cost plus move), while that is
    /// below the cell's own cost (ties: the first of the grid's eight neighbours).
    fn descend(&self, grid: &OccupancyGrid, from: usize, max_m: f64, with_step: bool) -> Option<Vec<usize>> {
        let mut cur = from;
        let mut cost = self.cost(grid, cur);
        if !cost.is_finite() {
            return None;
        }
        let mut out = vec![cur];
        let mut walked = 0.0;
        while cur != self.goal && walked < max_m {
            let mut best: Option<(usize, f64, f64)> = None;
            for k in 0..8 {
                if let Some((v, step)) = grid.step(cur, k) {
                    let c = self.cost(grid, v);
                    let rank = if with_step { c + step } else { c };
                    if c < cost && best.is_none_or(|b| rank < b.1) {
                        best = Some((v, rank, step));
                    }
                }
            }
            let Some((v, _, step)) = best else { break };
            cur = v;
            cost = self.cost(grid, v);
            walked += step * grid.res;
            out.push(cur);
        }
        Some(out)
    }

    /// The point `max_m` along [`CostField::path`], or the goal when it is nearer.
    pub fn lookahead(&self, grid: &OccupancyGrid, from: usize, max_m: f64) -> Option<Point> {
        self.path(grid, from, max_m).and_then(|p| p.last().copied())
    }
}

/// Whether the straight segment `a`–`b` crosses only free cells (sampled every half cell).
pub fn line_of_sight(grid: &OccupancyGrid, a: Point, b: Point) -> bool {
    let d = vfnav_floorplan::dist(a, b);
    let n = (d / (0.5 * grid.res)).ceil().max(1.0) as usize;
    (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        grid.cell_of(p).is_some_and(|c| !grid.is_blocked(c))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped corridor: 40 cells along x at the bottom, then up the right end.
    fn corridor() -> OccupancyGrid {
        let (nx, ny) = (44, 44);
        let mut blocked = vec![true; nx * ny];
        for j in 1..4 {
            for i in 1..43 {
                blocked[j * nx + i] = false;
            }
        }
        for j in 1..43 {
            for i in 40..43 {
                blocked[j * nx + i] = false;
            }
        }
        OccupancyGrid::new(nx, ny, 0.1, blocked).unwrap()
    }

    #[test]
    fn the_field_leads_round_the_corner_and_stays_in_its_window() {
        let g = corridor();
        let goal = 41 * 44 + 41; // top of the vertical arm
        let all = CellWindow { i0: 0, j0: 0, i1: 43, j1: 43 };
        let f = CostField::new(&g, goal, all).unwrap();
        let start = 2 * 44 + 2; // left end of the bottom arm
        // Around the corner: the cost is the path's, not the straight line's.
        assert!(f.cost(&g, start) > 70.0, "{}", f.cost(&g, start));
        assert!(!line_of_sight(&g, g.center(start), g.center(goal)));
        // 1 m along: still in the bottom arm, 1 m further right.
        let p = f.lookahead(&g, start, 1.0).unwrap();
        assert!(p[0] > g.center(start)[0] + 0.9 && (p[1] - g.center(start)[1]).abs() < 0.15, "{p:?}");
        assert!(line_of_sight(&g, g.center(start), p));
        // Far enough: the goal itself.
        assert_eq!(f.lookahead(&g, start, 100.0).unwrap(), g.center(goal));
        // A window without the vertical arm cannot reach the goal from the bottom arm.
        let bottom = CellWindow { i0: 0, j0: 0, i1: 43, j1: 5 };
        assert!(CostField::new(&g, goal, bottom).is_none(), "the goal is outside");
        let f = CostField::new(&g, 2 * 44 + 41, bottom).unwrap();
        assert!(f.cost(&g, 20 * 44 + 41).is_infinite(), "outside the window");
        assert!(f.lookahead(&g, 20 * 44 + 41, 1.0).is_none());
    }

    /// A room 3 m × 1.5 m (5 cm cells), split by a wall across it with a gap 0.2 m wide.
    fn split_room() -> OccupancyGrid {
        let (nx, ny) = (62, 32);
        let blocked = (0..nx * ny)
            .map(|c| {
                let (i, j) = (c % nx, c / nx);
                let edge = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
                let wall = i == 45 && !(2..=5).contains(&j);
                edge || wall
            })
            .collect();
        OccupancyGrid::new(nx, ny, 0.05, blocked).unwrap()
    }

    #[test]
    fn the_clearance_field_keeps_off_the_walls_where_there_is_room() {
        let g = split_room();
        let clear = g.clearance();
        let all = CellWindow::all(&g);
        let (start, goal) = (2 * 62 + 3, 2 * 62 + 40); // both 0.1 m off the bottom wall
        let plain = CostField::new(&g, goal, all).unwrap();
        let wide = CostField::with_clearance(&g, goal, all, &clear, 0.3, 3.0).unwrap();
        let middle_y = |f: &CostField| {
            let path = f.path(&g, start, 100.0).unwrap();
            assert_eq!(*path.last().unwrap(), g.center(goal));
            path[path.len() / 2][1]
        };
        // The plain field runs along the wall; the other one half way out of the margin or more.
        assert!(middle_y(&plain) < 0.15, "{}", middle_y(&plain));
        assert!(middle_y(&wide) > 0.25, "{}", middle_y(&wide));
        // Through a gap narrower than the margin all the same, at a cost above the length.
        let past = 3 * 62 + 55;
        let (p, w) = (plain.cost(&g, past), wide.cost(&g, past));
        assert!(p.is_finite() && w.is_finite() && w > p, "{p} {w}");
        // A weight or margin of nothing is the plain field; a clearance of the wrong size is refused.
        let same = CostField::with_clearance(&g, goal, all, &clear, 0.3, 0.0).unwrap();
        assert_eq!(same.cost(&g, past), p);
        assert!(CostField::with_clearance(&g, goal, all, &clear[1..], 0.3, 3.0).is_none());
    }
}
