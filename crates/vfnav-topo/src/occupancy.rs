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
