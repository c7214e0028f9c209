//! The plan-only occupancy grid of the A* and D* Lite baselines (paper §5.3): walls, windows and
//! closed doors occupied, open doors between rooms passable, the outside occupied, everything
//! inflated by the robot's radius. The plan does not know the furniture; that is the point.

use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Point};

use crate::error::{Result, TopoError};

/// A grid of free / blocked cells: cell (i, j) covers x in [x0 + i·res, x0 + (i+1)·res).
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// West edge, m.
    pub x0: f64,
    /// South edge, m.
    pub y0: f64,
    /// Cell size, m.
    pub res: f64,
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    blocked: Vec<bool>,
}

/// Offsets of the 8 neighbours: 4 straight, then 4 diagonal.
pub(crate) const NEIGHBOURS: [(i64, i64); 8] =
    [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

impl OccupancyGrid {
    /// A grid from explicit cells (row-major, `true` = blocked).
    pub fn new(nx: usize, ny: usize, res: f64, blocked: Vec<bool>) -> Result<Self> {
        if nx == 0 || ny == 0 || blocked.len() != nx * ny || !(res.is_finite() && res > 0.0) {
            return Err(TopoError::Param {
                name: "occupancy grid",
                reason: format!("{nx} x {ny} cells of {res} m with {} values", blocked.len()),
            });
        }
        Ok(Self { x0: 0.0, y0: 0.0, res, nx, ny, blocked })
    }

    /// The baselines' grid for `plan` at `res_m`, inflated by `robot_radius_m`.
    pub fn from_plan(plan: &FloorPlan, res_m: f64, robot_radius_m: f64) -> Result<Self> {
        if !(robot_radius_m.is_finite() && robot_radius_m >= 0.0) {
            return Err(TopoError::Param { name: "robot_radius_m", reason: format!("{robot_radius_m}") });
        }
        let b = Building::new(plan.clone(), BuildingParams { res_m, ..BuildingParams::default() })?;
        let spec = *b.spec();
        let pass = b.passable();
        let r = (robot_radius_m / res_m).ceil() as i64;
        let r2 = (robot_radius_m / res_m).powi(2);
        let (nx, ny) = (spec.nx as i64, spec.ny as i64);
        let mut blocked = vec![false; spec.len()];
        for j in 0..ny {
            for i in 0..nx {
                let c = (j * nx + i) as usize;
                if !pass[c] {
                    blocked[c] = true;
                    continue;
                }
                'disc: for dj in -r..=r {
                    for di in -r..=r {
                        if ((di * di + dj * dj) as f64) > r2 + 1e-9 {
                            continue;
                        }
                        let (a, bb) = (i + di, j + dj);
                        if a < 0 || bb < 0 || a >= nx || bb >= ny || !pass[(bb * nx + a) as usize] {
                            blocked[c] = true;
                            break 'disc;
                        }
                    }
                }
            }
        }
        Ok(Self { x0: spec.x0, y0: spec.y0, res: spec.res, nx: spec.nx, ny: spec.ny, blocked })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.blocked.len()
    }

    /// Whether there are no cells.
    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty()
    }

    /// Whether cell `c` is blocked.
    #[inline]
    pub fn is_blocked(&self, c: usize) -> bool {
        self.blocked[c]
    }

    /// Marks a cell blocked or free.
    pub fn set_blocked(&mut self, c: usize, blocked: bool) {
        self.blocked[c] = blocked;
    }

    /// Marks blocked every cell whose centre lies within `radius_m` of the segment `a`–`b`: a
    /// door found shut, as a wall of the grid (with `radius_m` the inflation). Cells off the grid
    /// are skipped; a non-finite input blocks nothing.
    pub fn block_segment(&mut self, a: Point, b: Point, radius_m: f64) {
        if self.is_empty()
            || !(a.iter().chain(&b).all(|v| v.is_finite()) && radius_m.is_finite() && radius_m >= 0.0)
        {
            return;
        }
        let col = |x: f64| ((x - self.x0) / self.res).floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let row = |y: f64| ((y - self.y0) / self.res).floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        let (i0, i1) = (col(a[0].min(b[0]) - radius_m), col(a[0].max(b[0]) + radius_m));
        let (j0, j1) = (row(a[1].min(b[1]) - radius_m), row(a[1].max(b[1]) + radius_m));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * self.nx + i;
                if vfnav_floorplan::dist_to_segment(self.center(c), a, b) <= radius_m {
                    self.blocked[c] = true;
                }
            }
        }
    }

    /// The distance from each cell's centre to the nearest blocked cell's centre, metres, row
    /// major (an exact Euclidean distance transform, two passes of the lower envelope of
    /// parabolas); `f32::INFINITY` everywhere when no cell is blocked. Blocked cells are 0.
    pub fn clearance(&self) -> Vec<f32> {
        let (nx, ny) = (self.nx, self.ny);
        // Squared distances in cells; "far" exceeds any distance on the grid.
        let far = ((nx * nx + ny * ny) as f64) + 1.0;
        let mut d: Vec<f64> = self.blocked.iter().map(|&b| if b { 0.0 } else { far }).collect();
        let mut line = Vec::with_capacity(nx.max(ny));
        let mut out = Vec::with_capacity(nx.max(ny));
        for i in 0..nx {
            line.clear();
            line.extend((0..ny).map(|j| d[j * nx + i]));
            squared_distance_1d(&line, &mut out);
            for j in 0..ny {
                d[j * nx + i] = out[j];
            }
        }
        for j in 0..ny {
            line.clear();
            line.extend_from_slice(&d[j * nx..(j + 1) * nx]);
            squared_distance_1d(&line, &mut out);
            d[j * nx..(j + 1) * nx].copy_from_slice(&out);
        }
        d.iter().map(|&v| if v >= far { f32::INFINITY } else { (v.sqrt() * self.res) as f32 }).collect()
    }

    /// The cell holding `p`.
    pub fn cell_of(&self, p: Point) -> Option<usize> {
        let i = ((p[0] - self.x0) / self.res).floor();
        let j = ((p[1] - self.y0) / self.res).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    /// The centre of cell `c`.
    pub fn center(&self, c: usize) -> Point {
        let (i, j) = (c % self.nx, c / self.nx);
        [self.x0 + (i as f64 + 0.5) * self.res, self.y0 + (j as f64 + 0.5) * self.res]
    }

    /// The free cell nearest `p` within `max_m` (an estimated pose may sit in an inflated cell).
    pub fn nearest_free(&self, p: Point, max_m: f64) -> Option<usize> {
        let r = (max_m / self.res).ceil() as i64;
        let fi = ((p[0] - self.x0) / self.res).floor() as i64;
        let fj = ((p[1] - self.y0) / self.res).floor() as i64;
        let mut best: Option<(f64, usize)> = None;
        for dj in -r..=r {
            for di in -r..=r {
                let (i, j) = (fi + di, fj + dj);
                if i < 0 || j < 0 || i as usize >= self.nx || j as usize >= self.ny {
                    continue;
                }
                let c = j as usize * self.nx + i as usize;
                if self.blocked[c] {
                    continue;
                }
                let q = self.center(c);
                let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                if d <= max_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, c));
                }
            }
        }
        best.map(|(_, c)| c)
    }

    /// The cost (in cells) of moving from `u` to its neighbour `k` (index into the 8 offsets),
    /// with the neighbour: 1 straight, √2 diagonal, `None` when blocked, off the grid, or a
    /// diagonal that cuts a blocked corner.
    #[inline]
    pub(crate) fn step(&self, u: usize, k: usize) -> Option<(usize, f64)> {
        self.step_at(u, (u % self.nx, u / self.nx), k)
    }

    /// [`OccupancyGrid::step`] from `u` at column and row `ij` (a search that expands `u`
    /// computes them once for its 8 neighbours).
    #[inline]
    pub(crate) fn step_at(&self, u: usize, ij: (usize, usize), k: usize) -> Option<(usize, f64)> {
        let (di, dj) = NEIGHBOURS[k];
        let (i, j) = (ij.0 as i64, ij.1 as i64);
        let (a, b) = (i + di, j + dj);
        if a < 0 || b < 0 || a >= self.nx as i64 || b >= self.ny as i64 {
            return None;
        }
        let v = b as usize * self.nx + a as usize;
        if self.blocked[u] || self.blocked[v] {
            return None;
        }
        if di != 0 && dj != 0 {
            let s1 = j as usize * self.nx + a as usize;
            let s2 = b as usize * self.nx + i as usize;
            if self.blocked[s1] || self.blocked[s2] {
                return None;
            }
            Some((v, std::f64::consts::SQRT_2))
        } else {
            Some((v, 1.0))
        }
    }

    /// The neighbour of `u` at offset `k`, if on the grid (blocked or not).
    #[inline]
    pub(crate) fn neighbour(&self, u: usize, k: usize) -> Option<usize> {
        let (di, dj) = NEIGHBOURS[k];
        let (i, j) = ((u % self.nx) as i64 + di, (u / self.nx) as i64 + dj);
        (i >= 0 && j >= 0 && i < self.nx as i64 && j < self.ny as i64)
            .then(|| j as usize * self.nx + i as usize)
    }

    /// The octile distance in cells: a consistent heuristic for these costs.
    #[inline]
    pub fn octile(&self, u: usize, v: usize) -> f64 {
        let dx = ((u % self.nx) as f64 - (v % self.nx) as f64).abs();
        let dy = ((u / self.nx) as f64 - (v / self.nx) as f64).abs();
        octile_cells(dx, dy)
    }
}

/// The octile distance of `dx` columns and `dy` rows apart (both ≥ 0).
#[inline]
pub(crate) fn octile_cells(dx: f64, dy: f64) -> f64 {
    dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
}

/// The 1-D squared distance transform of `f` (Felzenszwalb and Huttenlocher): `out[q]` =
/// min over p of (q − p)² + f(p), the lower envelope of the parabolas rooted at each p.
fn squared_distance_1d(f: &[f64], out: &mut Vec<f64>) {
    let n = f.len();
    out.clear();
    if n == 0 {
        return;
    }
    // Roots of the envelope's parabolas and where each starts to be the lowest.
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let meet = |q: usize, p: usize| {
        let (q2, p2) = ((q * q) as f64, (p * p) as f64);
        ((f[q] + q2) - (f[p] + p2)) / (2.0 * (q as f64 - p as f64))
    };
    for q in 1..n {
        let mut s = meet(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for q in 0..n {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dq = q as f64 - v[k] as f64;
        out.push(dq * dq + f[v[k]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random grid of about one blocked cell in `1/p`.
    fn scattered(nx: usize, ny: usize, p: u64, seed: u64) -> OccupancyGrid {
        let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let blocked = (0..nx * ny)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x.is_multiple_of(p)
            })
            .collect();
        OccupancyGrid::new(nx, ny, 0.05, blocked).unwrap()
    }

    #[test]
    fn clearance_is_the_distance_to_the_nearest_blocked_cell() {
        for (nx, ny, p, seed) in
            [(17, 9, 7, 1), (23, 31, 40, 2), (40, 5, 3, 3), (1, 12, 5, 4), (30, 30, 400, 5)]
        {
            let g = scattered(nx, ny, p, seed);
            let c = g.clearance();
            let blocked: Vec<usize> = (0..g.len()).filter(|&k| g.is_blocked(k)).collect();
            for (k, &got) in c.iter().enumerate() {
                let want = blocked
                    .iter()
                    .map(|&b| vfnav_floorplan::dist(g.center(k), g.center(b)))
                    .fold(f64::INFINITY, f64::min);
                if want.is_infinite() {
                    assert!(got.is_infinite(), "cell {k} of {nx} x {ny}: {got}");
                } else {
                    assert!(
                        (got as f64 - want).abs() < 1e-5,
                        "cell {k} of {nx} x {ny}: {got} against {want}"
                    );
                }
            }
        }
        let open = OccupancyGrid::new(4, 3, 0.1, vec![false; 12]).unwrap();
        assert!(open.clearance().iter().all(|v| v.is_infinite()), "nothing blocked: no finite clearance");
    }
}
