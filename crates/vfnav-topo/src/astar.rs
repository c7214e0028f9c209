//! A* on the occupancy grid, and the look-ahead point of the A* baseline.

use std::collections::BinaryHeap;

use vfnav_floorplan::Point;

use crate::heap::MinEntry;
use crate::occupancy::{NEIGHBOURS, OccupancyGrid, octile_cells};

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
/// cannot be reached (or either end is blocked). One search with fresh working arrays; a caller
/// searching the same grid again and again keeps an [`AstarSearch`] instead.
pub fn astar(grid: &OccupancyGrid, start: usize, goal: usize) -> Option<GridPath> {
    AstarSearch::default().search(grid, start, goal)
}

/// A* whose working arrays (costs, parents, the open list) are kept from one search to the
/// next, reset by a stamp instead of cleared: what a planner replanning every step on one grid
/// uses. It returns exactly what [`astar`] returns: the open list pops the smallest f, then the
/// larger g (deeper), then the smaller cell, a total order, so the search does not depend on
/// how the list is kept (here a 4-ary heap holding each cell once, its key lowered in place).
#[derive(Clone, Debug, Default)]
pub struct AstarSearch {
    /// Cost from the start, valid where `seen` holds the current stamp.
    g: Vec<f64>,
    parent: Vec<usize>,
    /// The stamp of the search that last reached the cell.
    seen: Vec<u32>,
    /// The stamp of the search that last closed the cell.
    closed: Vec<u32>,
    stamp: u32,
    open: OpenList,
}

/// The open list: a 4-ary min-heap of (f's bits, g's bits complemented, cell), each cell at most
/// once. Both costs are ≥ 0, where a float's bits order as its value.
#[derive(Clone, Debug, Default)]
struct OpenList {
    heap: Vec<(u64, u64, u32)>,
    /// Where each cell stands in `heap` (`u32::MAX`: not in it); all `u32::MAX` between searches.
    pos: Vec<u32>,
}

impl OpenList {
    /// Empties the list for a grid of `n` cells.
    fn reset(&mut self, n: usize) {
        if self.pos.len() == n {
            for &(_, _, c) in &self.heap {
                self.pos[c as usize] = u32::MAX;
            }
        } else {
            self.pos = vec![u32::MAX; n];
        }
        self.heap.clear();
    }

    /// Adds `cell` with the key of `f` and `g`, or lowers its key when it is in the list already.
    fn push_or_lower(&mut self, f: f64, g: f64, cell: usize) {
        let e = (f.to_bits(), !g.to_bits(), cell as u32);
        let i = match self.pos[cell] {
            u32::MAX => {
                self.heap.push(e);
                self.heap.len() - 1
            }
            p => p as usize,
        };
        self.sift_up(i, e);
    }

    /// Removes the smallest entry: its cell and g.
    fn pop(&mut self) -> Option<(usize, f64)> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        self.pos[top.2 as usize] = u32::MAX;
        if !self.heap.is_empty() {
            self.sift_down(last);
        }
        Some((top.2 as usize, f64::from_bits(!top.1)))
    }

    fn place(&mut self, i: usize, e: (u64, u64, u32)) {
        self.heap[i] = e;
        self.pos[e.2 as usize] = i as u32;
    }

    /// Puts `e` at `i` or above, moving larger parents down.
    fn sift_up(&mut self, mut i: usize, e: (u64, u64, u32)) {
        while i > 0 {
            let p = (i - 1) / 4;
            if self.heap[p] <= e {
                break;
            }
            self.place(i, self.heap[p]);
            i = p;
        }
        self.place(i, e);
    }

    /// Puts `e` at the root or below, moving smaller children up.
    fn sift_down(&mut self, e: (u64, u64, u32)) {
        let n = self.heap.len();
        let mut i = 0;
        loop {
            let first = 4 * i + 1;
            if first >= n {
                break;
            }
            let mut m = first;
            for c in first + 1..(first + 4).min(n) {
                if self.heap[c] < self.heap[m] {
                    m = c;
                }
            }
            if self.heap[m] >= e {
                break;
            }
            self.place(i, self.heap[m]);
            i = m;
        }
        self.place(i, e);
    }
}

impl AstarSearch {
    /// A* from `start` to `goal` on `grid`: the same path as [`astar`].
    pub fn search(&mut self, grid: &OccupancyGrid, start: usize, goal: usize) -> Option<GridPath> {
        let n = grid.len();
        if start >= n || goal >= n || grid.is_blocked(start) || grid.is_blocked(goal) {
            return None;
        }
        if self.seen.len() != n {
            *self = Self {
                g: vec![0.0; n],
                parent: vec![0; n],
                seen: vec![0; n],
                closed: vec![0; n],
                ..Self::default()
            };
        }
        if self.stamp == u32::MAX {
            self.seen.fill(0);
            self.closed.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        let stamp = self.stamp;
        self.open.reset(n);
        let nx = grid.nx;
        let (ti, tj) = ((goal % nx) as f64, (goal / nx) as f64);
        // The octile distance to the goal from cell (i, j), as `OccupancyGrid::octile` computes it.
        let h = |i: i64, j: i64| octile_cells((i as f64 - ti).abs(), (j as f64 - tj).abs());
        self.g[start] = 0.0;
        self.seen[start] = stamp;
        self.open.push_or_lower(h((start % nx) as i64, (start / nx) as i64), 0.0, start);
        let mut expansions = 0;
        while let Some((u, gu)) = self.open.pop() {
            self.closed[u] = stamp;
            expansions += 1;
            if u == goal {
                let mut cells = vec![goal];
                let mut c = goal;
                while c != start {
                    c = self.parent[c];
                    cells.push(c);
                }
                cells.reverse();
                return Some(GridPath { cells, cost: self.g[goal], expansions });
            }
            let (i, j) = (u % nx, u / nx);
            for (k, (di, dj)) in NEIGHBOURS.into_iter().enumerate() {
                let Some((v, c)) = grid.step_at(u, (i, j), k) else { continue };
                let nv = gu + c;
                if self.seen[v] != stamp || nv < self.g[v] {
                    self.seen[v] = stamp;
                    self.g[v] = nv;
                    self.parent[v] = u;
                    // A closed cell reached more cheaply (float rounding only: the heuristic is
                    // consistent) takes the new parent but is not opened again, as the plain
                    // search skips its second entry.
                    if self.closed[v] != stamp {
                        self.open.push_or_lower(nv + h(i as i64 + di, j as i64 + dj), nv, v);
                    }
                }
            }
        }
        None
    }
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use std::collections::BinaryHeap;

    use proptest::prelude::*;

    use super::{AstarSearch, GridPath, astar};
    use crate::heap::MinEntry;
    use crate::occupancy::OccupancyGrid;

    /// A* as first written: fresh arrays, the shared `MinEntry` keys `[f, −g]`, the grid's own
    /// moves and heuristic. The search kept between calls must give exactly its paths.
    fn plain_astar(grid: &OccupancyGrid, start: usize, goal: usize) -> Option<GridPath> {
        if grid.is_blocked(start) || grid.is_blocked(goal) {
            return None;
        }
        let n = grid.len();
        let (mut g, mut parent, mut closed) = (vec![f64::INFINITY; n], vec![usize::MAX; n], vec![false; n]);
        let mut heap = BinaryHeap::new();
        g[start] = 0.0;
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
                while *cells.last().unwrap() != start {
                    cells.push(parent[*cells.last().unwrap()]);
                }
                cells.reverse();
                return Some(GridPath { cells, cost: g[goal], expansions });
            }
            for k in 0..8 {
                if let Some((v, c)) = grid.step(u, k)
                    && gu + c < g[v]
                {
                    g[v] = gu + c;
                    parent[v] = u;
                    heap.push(MinEntry { key: [g[v] + grid.octile(v, goal), -g[v]], cell: v });
                }
            }
        }
        None
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// Open rooms (many equally short paths, where the tie order decides) and cluttered
        /// ones, one kept search over a run of start / goal pairs and a second grid size.
        #[test]
        fn the_kept_search_gives_exactly_the_plain_searchs_paths(
            nx in 3usize..40, ny in 3usize..40, density in 0.0f64..0.35, seed in any::<u64>(),
            pairs in proptest::collection::vec((any::<u32>(), any::<u32>()), 1..12),
        ) {
            let mut state = seed | 1;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let blocked: Vec<bool> = (0..nx * ny).map(|_| next() < density).collect();
            let grid = OccupancyGrid::new(nx, ny, 0.05, blocked).unwrap();
            let small = OccupancyGrid::new(3, 2, 0.05, vec![false; 6]).unwrap();
            let mut kept = AstarSearch::default();
            for (k, (s, t)) in pairs.into_iter().enumerate() {
                let (s, t) = (s as usize % grid.len(), t as usize % grid.len());
                prop_assert_eq!(kept.search(&grid, s, t), plain_astar(&grid, s, t));
                prop_assert_eq!(astar(&grid, s, t), plain_astar(&grid, s, t));
                if k == 1 {
                    // Another grid in between: the arrays are resized, the paths unchanged.
                    prop_assert_eq!(kept.search(&small, 0, 5), plain_astar(&small, 0, 5));
                }
            }
        }
    }

    #[test]
    fn a_search_after_the_stamps_run_out_still_starts_clean() {
        let grid = OccupancyGrid::new(6, 5, 0.05, vec![false; 30]).unwrap();
        let mut kept = AstarSearch::default();
        assert_eq!(kept.search(&grid, 0, 29), plain_astar(&grid, 0, 29));
        kept.stamp = u32::MAX;
        for (s, t) in [(29, 0), (3, 26), (0, 29)] {
            assert_eq!(kept.search(&grid, s, t), plain_astar(&grid, s, t));
        }
    }
}
