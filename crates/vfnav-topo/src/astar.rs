//! A* on the occupancy grid, and the look-ahead point of the A* baseline.

use std::collections::BinaryHeap;

use vfnav_floorplan::Point;

use crate::heap::MinEntry;
use crate::occupancy::OccupancyGrid;

/// A path on the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal.
    pub cells: Vec<usize>,
    /// Length in cells (1 straight, √2 diagonal).
    pub cost: f64,
    /// Vertices expanded to find it.
    pub expansions: usize,
}

impl GridPath {
    /// Length in metres.
    pub fn length_m(&self, grid: &OccupancyGrid) -> f64 {
        self.cost * grid.res
    }

    /// The point `max_m` along the path from its start (the goal when the path is shorter): the
    /// intermediate goal of the baselines (paper: 1.5 m).
    pub fn lookahead(&self, grid: &OccupancyGrid, max_m: f64) -> Point {
        let mut acc = 0.0;
        for w in self.cells.windows(2) {
            let (a, b) = (grid.center(w[0]), grid.center(w[1]));
            let d = (b[0] - a[0]).hypot(b[1] - a[1]);
            if acc + d >= max_m {
                let t = ((max_m - acc) / d).clamp(0.0, 1.0);
                return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            }
            acc += d;
        }
        self.cells.last().map_or([grid.x0, grid.y0], |&c| grid.center(c))
    }
}

/// A* from `start` to `goal` (cells), octile heuristic, no corner cutting. `None` when the goal
/// cannot be reached (or either end is blocked).
pub fn astar(grid: &OccupancyGrid, start: usize, goal: usize) -> Option<GridPath> {
    if start >= grid.len() || goal >= grid.len() || grid.is_blocked(start) || grid.is_blocked(goal) {
        return None;
    }
    let n = grid.len();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let mut heap = BinaryHeap::new();
    g[start] = 0.0;
    // Keys [f, −g]: the smallest f first, ties to the larger g (deeper), then the cell.
    heap.push(MinEntry { key: [grid.octile(start, goal), -0.0], cell: start });
    let mut expansions = 0;
    while let Some(MinEntry { key: [_, neg_g], cell: u }) = heap.pop() {
        let gu = -neg_g;
        if closed[u] || gu > g[u] {
            continue;
        }
        closed[u] = true;
        expansions += 1;
        if u == goal {
            let mut cells = vec![goal];
            let mut c = goal;
            while c != start {
                c = parent[c];
                cells.push(c);
            }
            cells.reverse();
            return Some(GridPath { cells, cost: g[goal], expansions });
        }
        for k in 0..8 {
            if let Some((v, c)) = grid.step(u, k) {
                let nv = gu + c;
                if nv < g[v] {
                    g[v] = nv;
                    parent[v] = u;
                    heap.push(MinEntry { key: [nv + grid.octile(v, goal), -nv], cell: v });
                }
            }
        }
    }
    None
}

/// Dijkstra from `start` over the whole grid (the reference for tests): cost in cells per cell.
pub fn dijkstra_costs(grid: &OccupancyGrid, start: usize) -> Vec<f64> {
    let n = grid.len();
    let mut g = vec![f64::INFINITY; n];
    if start >= n || grid.is_blocked(start) {
        return g;
    }
    let mut heap = BinaryHeap::new();
    g[start] = 0.0;
    heap.push(MinEntry { key: 0.0, cell: start });
    while let Some(MinEntry { key: gu, cell: u }) = heap.pop() {
        if gu > g[u] {
            continue;
        }
        for k in 0..8 {
            if let Some((v, c)) = grid.step(u, k)
                && gu + c < g[v]
            {
                g[v] = gu + c;
                heap.push(MinEntry { key: g[v], cell: v });
            }
        }
    }
    g
}
