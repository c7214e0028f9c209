//! D* Lite (Koenig and Likhachev 2002, the version with k_m) on the occupancy grid: a backward
//! search from the goal that repairs the robot's path incrementally when cells turn out blocked
//! (or free) and the robot moves. Its path costs equal A* from scratch after every change (a
//! property test holds it).

use std::collections::BinaryHeap;

use crate::astar::GridPath;
use crate::heap::MinEntry;
use crate::occupancy::OccupancyGrid;

type Key = [f64; 2];

/// Keys are sums of 1s, √2s and k_m in different orders: two that are equal in exact arithmetic
/// can differ in the last bits, and then a tie that the second component should break is
/// decided by rounding noise (a vertex left unexpanded, a stale path). Snapping to 1e-9 cells
/// makes such ties exact.
fn snap(x: f64) -> f64 {
    if x.is_finite() { (x * 1e9).round() / 1e9 } else { x }
}

fn key_less(a: Key, b: Key) -> bool {
    a[0] < b[0] || (a[0] == b[0] && a[1] < b[1])
}

/// The planner's state: g and rhs per cell, the priority queue (lazy deletion: an entry counts
/// only if it carries the cell's current key), k_m and the last start.
#[derive(Clone, Debug)]
pub struct DStarLite {
    grid: OccupancyGrid,
    start: usize,
    goal: usize,
    last: usize,
    km: f64,
    g: Vec<f64>,
    rhs: Vec<f64>,
    queued: Vec<Option<Key>>,
    heap: BinaryHeap<MinEntry<Key>>,
    expansions: u64,
}

impl DStarLite {
    /// Initializes a search from `start` to `goal` on `grid` (Initialize(); call
    /// [`DStarLite::compute`] or [`DStarLite::path`] next).
    pub fn new(grid: OccupancyGrid, start: usize, goal: usize) -> Self {
        let n = grid.len();
        let mut s = Self {
            grid,
            start,
            goal,
            last: start,
            km: 0.0,
            g: vec![f64::INFINITY; n],
            rhs: vec![f64::INFINITY; n],
            queued: vec![None; n],
            heap: BinaryHeap::new(),
            expansions: 0,
        };
        if goal < n {
            s.rhs[goal] = 0.0;
            let k = s.key(goal);
            s.push(goal, k);
        }
        s
    }

    /// The grid as the planner knows it now.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Vertices expanded so far (all searches and repairs).
    pub fn expansions(&self) -> u64 {
        self.expansions
    }

    /// The start cell.
    pub fn start(&self) -> usize {
        self.start
    }

    fn h(&self, a: usize, b: usize) -> f64 {
        self.grid.octile(a, b)
    }

    fn key(&self, s: usize) -> Key {
        let m = self.g[s].min(self.rhs[s]);
        [snap(m + self.h(self.start, s) + self.km), snap(m)]
    }

    fn push(&mut self, s: usize, k: Key) {
        self.queued[s] = Some(k);
        self.heap.push(MinEntry { key: k, cell: s });
    }

    /// The smallest live entry, stale ones discarded.
    fn top(&mut self) -> Option<MinEntry<Key>> {
        while let Some(e) = self.heap.peek() {
            if self.queued[e.cell] == Some(e.key) {
                return Some(*e);
            }
            self.heap.pop();
        }
        None
    }

    /// UpdateVertex with rhs recomputed from all successors.
    fn update_vertex(&mut self, u: usize) {
        if u != self.goal {
            let mut best = f64::INFINITY;
            for k in 0..8 {
                if let Some((v, c)) = self.grid.step(u, k) {
                    best = best.min(c + self.g[v]);
                }
            }
            self.rhs[u] = best;
        }
        self.requeue(u);
    }

    /// Puts `u` in the queue with its current key if it is inconsistent, else takes it out.
    fn requeue(&mut self, u: usize) {
        if self.g[u] != self.rhs[u] {
            let k = self.key(u);
            if self.queued[u] != Some(k) {
                self.push(u, k);
            }
        } else {
            self.queued[u] = None;
        }
    }

    /// ComputeShortestPath().
    pub fn compute(&mut self) {
        if self.start >= self.grid.len() || self.goal >= self.grid.len() {
            return;
        }
        loop {
            let top = self.top();
            let start_key = self.key(self.start);
            let go = match &top {
                Some(e) => key_less(e.key, start_key) || self.rhs[self.start] != self.g[self.start],
                None => false,
            };
            if !go {
                break;
            }
            let Some(MinEntry { key: k_old, cell: u }) = top else { break };
            self.heap.pop();
            self.queued[u] = None;
            self.expansions += 1;
            let k_new = self.key(u);
            if key_less(k_old, k_new) {
                self.push(u, k_new);
            } else if self.g[u] > self.rhs[u] {
                // Over-consistent: g falls to rhs, and a predecessor's rhs can only fall to
                // c(s, u) + g(u) (the optimized D* Lite's incremental update).
                self.g[u] = self.rhs[u];
                let gu = self.g[u];
                for k in 0..8 {
                    if let Some((v, c)) = self.grid.step(u, k)
                        && v != self.goal
                        && c + gu < self.rhs[v]
                    {
                        self.rhs[v] = c + gu;
                        self.requeue(v);
                    }
                }
            } else {
                self.g[u] = f64::INFINITY;
                self.update_vertex(u);
                for k in 0..8 {
                    if let Some(v) = self.grid.neighbour(u, k) {
                        self.update_vertex(v);
                    }
                }
            }
        }
    }

    /// The robot moved to `cell`: k_m grows by h(last, new) (Koenig and Likhachev, Fig. 4).
    pub fn move_start(&mut self, cell: usize) {
        if cell == self.start || cell >= self.grid.len() {
            return;
        }
        self.start = cell;
        self.km += self.h(self.last, self.start);
        self.last = self.start;
    }

    /// Cells turned out blocked (or free): updates the edges around them. Call
    /// [`DStarLite::compute`] (or [`DStarLite::path`]) to repair.
    pub fn set_cells(&mut self, changes: &[(usize, bool)]) {
        let mut touched = Vec::new();
        for &(c, blocked) in changes {
            if c >= self.grid.len() || self.grid.is_blocked(c) == blocked {
                continue;
            }
            self.grid.set_blocked(c, blocked);
            touched.push(c);
        }
        // Every edge whose cost can change has an end in the cell or its 8 neighbours (the
        // corner-cutting rule ties diagonals between two neighbours to the cell).
        for c in touched {
            self.update_vertex(c);
            for k in 0..8 {
                if let Some(v) = self.grid.neighbour(c, k) {
                    self.update_vertex(v);
                }
            }
        }
    }

    /// The cost-to-goal of the start (cells), after [`DStarLite::compute`].
    pub fn start_cost(&self) -> f64 {
        if self.start < self.g.len() { self.g[self.start] } else { f64::INFINITY }
    }

    /// Repairs, then follows the cheapest successors from the start to the goal. `None` when the
    /// goal cannot be reached.
    pub fn path(&mut self) -> Option<GridPath> {
        let before = self.expansions;
        self.compute();
        let cost = self.start_cost();
        if !cost.is_finite() {
            return None;
        }
        let mut cells = vec![self.start];
        let mut u = self.start;
        while u != self.goal {
            let mut best = (f64::INFINITY, usize::MAX);
            for k in 0..8 {
                if let Some((v, c)) = self.grid.step(u, k)
                    && c + self.g[v] < best.0
                {
                    best = (c + self.g[v], v);
                }
            }
            if best.1 == usize::MAX || cells.len() > self.grid.len() {
                return None;
            }
            u = best.1;
            cells.push(u);
        }
        Some(GridPath { cells, cost, expansions: (self.expansions - before) as usize })
    }
}
