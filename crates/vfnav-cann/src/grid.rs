//! The grid-cell network: a 2D continuous attractor network on the plan's grid (§4.2.2).
//!
//! One step is path integration (Eq. 8–11), activation from a score map (Eq. 12–14) and attractor
//! dynamics (Eq. 15–16). All buffers are allocated once; a step touches only the *active region*
//! (the bounding box of the non-zero cells, grown by what the step can reach), so its cost follows
//! the bump, not the grid. The results are bit for bit those of the computation over the whole grid
//! ([`GridCells::set_windowed`] switches between the two; a test holds them equal).

use serde::{Deserialize, Serialize};

use crate::error::{Result, param};
use crate::kernel::{Kernel, convolve_range};

/// The geometry of the cell grid: cell (i, j) covers x in [x0 + i·res, x0 + (i+1)·res), y likewise;
/// arrays are row-major, index `j * nx + i`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// West edge, metres.
    pub x0: f64,
    /// South edge, metres.
    pub y0: f64,
    /// Cell size, metres.
    pub res_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

impl Grid {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Fractional cell coordinates of a point (cell centres at integers).
    pub fn to_cell(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.x0) / self.res_m - 0.5, (y - self.y0) / self.res_m - 0.5)
    }

    /// The point at fractional cell coordinates.
    pub fn to_point(&self, i: f64, j: f64) -> (f64, f64) {
        (self.x0 + (i + 0.5) * self.res_m, self.y0 + (j + 0.5) * self.res_m)
    }

    pub(crate) fn check(&self) -> Result<()> {
        param("grid.nx/ny", self.nx > 0 && self.ny > 0, || format!("{} x {} cells", self.nx, self.ny))?;
        param("grid.res_m", self.res_m.is_finite() && self.res_m > 0.0, || format!("{}", self.res_m))?;
        param("grid.x0/y0", self.x0.is_finite() && self.y0.is_finite(), || "not finite".into())
    }
}

/// A half-open rectangle of cells `i0..i1` × `j0..j1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CellRect {
    /// First column.
    pub i0: usize,
    /// One past the last column.
    pub i1: usize,
    /// First row.
    pub j0: usize,
    /// One past the last row.
    pub j1: usize,
}

impl CellRect {
    /// The empty rectangle.
    pub const EMPTY: Self = Self { i0: 0, i1: 0, j0: 0, j1: 0 };

    /// Whether it holds no cell.
    pub fn is_empty(&self) -> bool {
        self.i0 >= self.i1 || self.j0 >= self.j1
    }

    /// Cells inside.
    pub fn area(&self) -> usize {
        if self.is_empty() { 0 } else { (self.i1 - self.i0) * (self.j1 - self.j0) }
    }

    /// The smallest rectangle holding both.
    pub fn union(self, o: Self) -> Self {
        if self.is_empty() {
            return o;
        }
        if o.is_empty() {
            return self;
        }
        Self { i0: self.i0.min(o.i0), i1: self.i1.max(o.i1), j0: self.j0.min(o.j0), j1: self.j1.max(o.j1) }
    }

    /// Grown by `r` cells on every side, clipped to `nx` × `ny`.
    pub fn grow(self, r: usize, nx: usize, ny: usize) -> Self {
        if self.is_empty() {
            return self;
        }
        Self {
            i0: self.i0.saturating_sub(r),
            i1: (self.i1 + r).min(nx),
            j0: self.j0.saturating_sub(r),
            j1: (self.j1 + r).min(ny),
        }
    }

    /// Moved by whole cells (the integer part of a path-integration shift) and widened by one
    /// cell towards +i and +j for the fractional part, clipped to the grid.
    fn shifted(self, sx: i64, sy: i64, nx: usize, ny: usize) -> Self {
        if self.is_empty() {
            return self;
        }
        let c = |v: i64, n: usize| v.clamp(0, n as i64) as usize;
        let r = Self {
            i0: c(self.i0 as i64 + sx, nx),
            i1: c(self.i1 as i64 + sx + 1, nx),
            j0: c(self.j0 as i64 + sy, ny),
            j1: c(self.j1 as i64 + sy + 1, ny),
        };
        if r.is_empty() { Self::EMPTY } else { r }
    }

    fn full(nx: usize, ny: usize) -> Self {
        Self { i0: 0, i1: nx, j0: 0, j1: ny }
    }
}

/// Parameters of the grid-cell network. Defaults: the paper's §5.2 values; where the paper is
/// silent, the choice is documented on the field and in `docs/LOCALIZATION.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridCellParams {
    /// Excitation Gaussian σ, cells (paper: 1.5).
    pub excitation_sigma_cells: f32,
    /// Inhibition Gaussian σ, cells (paper: 2).
    pub inhibition_sigma_cells: f32,
    /// Total weight of the inhibition kernel, the excitation kernel's being 1 (paper: silent).
    /// Below 1 the difference of Gaussians has positive mass and holds a bump of a few cells.
    pub inhibition_gain: f32,
    /// Global inhibition φ subtracted from every cell (paper: 0.015).
    pub global_inhibition: f32,
    /// σ of the inhibition matrix Q (Eq. 13; paper: 10).
    pub q_sigma: f32,
    /// η of Q (Eq. 13; paper: 80).
    pub q_eta: f32,
    /// The unit, in metres, of the distance in Eq. 13 (paper: silent). Q is positive within
    /// `q_unit_m · ln(σ) / η` of the peak (0.72 m at the default 25 m) and negative beyond, where
    /// any positive score silences the cell.
    pub q_unit_m: f32,
    /// Scores at or below this are no evidence: Eq. 14 adds `Q · max(s − floor, 0)` (paper: 0).
    pub score_floor: f32,
    /// Kernels are truncated where a tap is below this fraction of the centre tap.
    pub kernel_cutoff: f32,
}

impl Default for GridCellParams {
    fn default() -> Self {
        Self {
            excitation_sigma_cells: 1.5,
            inhibition_sigma_cells: 2.0,
            inhibition_gain: 0.5,
            global_inhibition: 0.015,
            q_sigma: 10.0,
            q_eta: 80.0,
            q_unit_m: 25.0,
            score_floor: 0.0,
            kernel_cutoff: 1e-4,
        }
    }
}

impl GridCellParams {
    pub(crate) fn check(&self) -> Result<()> {
        let pos = |v: f32| v.is_finite() && v > 0.0;
        param("excitation_sigma_cells", pos(self.excitation_sigma_cells), || {
            format!("{} (must be > 0)", self.excitation_sigma_cells)
        })?;
        param("inhibition_sigma_cells", pos(self.inhibition_sigma_cells), || {
            format!("{} (must be > 0)", self.inhibition_sigma_cells)
        })?;
        param("inhibition_gain", self.inhibition_gain.is_finite() && self.inhibition_gain >= 0.0, || {
            format!("{} (must be ≥ 0)", self.inhibition_gain)
        })?;
        param(
            "global_inhibition",
            self.global_inhibition.is_finite() && self.global_inhibition >= 0.0,
            || format!("{} (must be ≥ 0)", self.global_inhibition),
        )?;
        param("q_sigma", self.q_sigma.is_finite() && self.q_sigma > 1.0, || {
            format!("{} (must be > 1 so that Q is positive at the peak)", self.q_sigma)
        })?;
        param("q_eta", pos(self.q_eta), || format!("{} (must be > 0)", self.q_eta))?;
        param("q_unit_m", pos(self.q_unit_m), || format!("{} (must be > 0)", self.q_unit_m))?;
        param("score_floor", self.score_floor.is_finite(), || "not finite".into())?;
        param("kernel_cutoff", self.kernel_cutoff > 0.0 && self.kernel_cutoff < 1.0, || {
            format!("{} (must be in (0, 1))", self.kernel_cutoff)
        })
    }

    /// Radius (metres) within which Q is positive.
    pub fn q_radius_m(&self) -> f64 {
        f64::from(self.q_unit_m) * f64::from(self.q_sigma).ln() / f64::from(self.q_eta)
    }
}

/// A score map borrowed from the caller: `values[(j * nx + i) * v + k]` is the similarity at cell
/// (i, j) for rotation k (heading `2πk/v`). Cells the caller did not compute must hold 0.
#[derive(Clone, Copy, Debug)]
pub struct Scores<'a> {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Rotations.
    pub v: usize,
    /// The values.
    pub values: &'a [f32],
}

impl Scores<'_> {
    /// Eq. 12 at one cell: the best rotation's score.
    #[inline]
    pub fn best(&self, cell: usize) -> f32 {
        self.values[cell * self.v..(cell + 1) * self.v].iter().copied().fold(0.0, f32::max)
    }
}

/// The grid-cell network's state and scratch buffers.
#[derive(Clone, Debug)]
pub struct GridCells {
    grid: Grid,
    params: GridCellParams,
    exc: Kernel,
    inh: Kernel,
    /// Allowed cells (false: outside the building, always 0).
    mask: Option<Vec<bool>>,
    p: Vec<f32>,
    active: CellRect,
    // Scratch, each zero outside the rectangle noted beside it.
    tmp: Vec<f32>,
    tmp_rect: CellRect,
    he: Vec<f32>,
    hi: Vec<f32>,
    h_rect: CellRect,
    windowed: bool,
    collapses: u64,
}

impl GridCells {
    /// A network over `grid`, activity zero until initialized. `mask` (row-major, `grid.len()`)
    /// marks the cells that may hold activity.
    pub fn new(grid: Grid, params: GridCellParams, mask: Option<Vec<bool>>) -> Result<Self> {
        grid.check()?;
        params.check()?;
        if let Some(m) = &mask {
            if m.len() != grid.len() {
                return Err(crate::CannError::Shape {
                    what: "mask",
                    expected: vec![grid.ny, grid.nx],
                    got: vec![m.len()],
                });
            }
            param("mask", m.iter().any(|&b| b), || "no cell is allowed".into())?;
        }
        let n = grid.len();
        let exc = Kernel::gaussian(params.excitation_sigma_cells, 1.0, params.kernel_cutoff, 2);
        let inh =
            Kernel::gaussian(params.inhibition_sigma_cells, params.inhibition_gain, params.kernel_cutoff, 2);
        Ok(Self {
            grid,
            params,
            exc,
            inh,
            mask,
            p: vec![0.0; n],
            active: CellRect::EMPTY,
            tmp: vec![0.0; n],
            tmp_rect: CellRect::EMPTY,
            he: vec![0.0; n],
            hi: vec![0.0; n],
            h_rect: CellRect::EMPTY,
            windowed: true,
            collapses: 0,
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The parameters.
    pub fn params(&self) -> &GridCellParams {
        &self.params
    }

    /// The activity, row-major, non-negative, summing to 1.
    pub fn activity(&self) -> &[f32] {
        &self.p
    }

    /// The bounding box of the non-zero cells (the whole grid when not windowed).
    pub fn active_region(&self) -> CellRect {
        self.active
    }

    /// Steps where the dynamics silenced every cell and the step fell back (see
    /// [`GridCells::dynamics`]).
    pub fn collapses(&self) -> u64 {
        self.collapses
    }

    /// Whether steps follow the active region (default) or compute over the whole grid.
    pub fn set_windowed(&mut self, on: bool) {
        self.windowed = on;
        if !on {
            self.active = CellRect::full(self.grid.nx, self.grid.ny);
        }
    }

    /// The larger of the two kernels' radii, cells: how far one dynamics step spreads activity.
    pub fn kernel_radius(&self) -> usize {
        self.exc.radius.max(self.inh.radius)
    }

    fn allowed(&self, c: usize) -> bool {
        self.mask.as_ref().is_none_or(|m| m[c])
    }

    fn region(&self, r: CellRect) -> CellRect {
        if self.windowed { r } else { CellRect::full(self.grid.nx, self.grid.ny) }
    }

    /// Activity concentrated at a point: a Gaussian of the excitation σ around it, normalized.
    pub fn set_bump(&mut self, i: f64, j: f64) {
        self.p.iter_mut().for_each(|v| *v = 0.0);
        let s = f64::from(self.params.excitation_sigma_cells);
        let r = (3.0 * s).ceil() as i64;
        let (ci, cj) = (i.round() as i64, j.round() as i64);
        let (nx, ny) = (self.grid.nx as i64, self.grid.ny as i64);
        let mut rect = CellRect::EMPTY;
        for b in (cj - r).max(0)..(cj + r + 1).min(ny) {
            for a in (ci - r).max(0)..(ci + r + 1).min(nx) {
                let c = (b * nx + a) as usize;
                if !self.allowed(c) {
                    continue;
                }
                let d2 = (a as f64 - i).powi(2) + (b as f64 - j).powi(2);
                self.p[c] = (-d2 / (2.0 * s * s)).exp() as f32;
                rect = rect.union(CellRect {
                    i0: a as usize,
                    i1: a as usize + 1,
                    j0: b as usize,
                    j1: b as usize + 1,
                });
            }
        }
        self.active = self.region(rect);
        if !self.normalize() {
            // The point is far outside the allowed cells: fall back to uniform.
            self.set_uniform();
        }
    }

    /// Uniform activity over the allowed cells (no prior).
    pub fn set_uniform(&mut self) {
        let n = (0..self.grid.len()).filter(|&c| self.allowed(c)).count().max(1);
        for c in 0..self.grid.len() {
            self.p[c] = if self.allowed(c) { 1.0 / n as f32 } else { 0.0 };
        }
        self.active = CellRect::full(self.grid.nx, self.grid.ny);
    }

    /// Path integration (Eq. 8–11): shifts the activity by (`dx`, `dy`) cells, any size, with the
    /// integer part moved exactly and the fractional part split over neighbours by the residual
    /// weights γ. Activity shifted off the grid is lost.
    pub fn path_integrate(&mut self, dx: f64, dy: f64) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let (sx, sy) = (dx.floor(), dy.floor());
        let (fx, fy) = ((dx - sx) as f32, (dy - sy) as f32);
        // Far shifts move everything off the grid.
        let (sx, sy) = (
            sx.clamp(-(nx as f64) - 2.0, nx as f64 + 2.0) as i64,
            sy.clamp(-(ny as f64) - 2.0, ny as f64 + 2.0) as i64,
        );
        let out = self.region(self.active.shifted(sx, sy, nx, ny));
        clear(&mut self.tmp, self.tmp_rect, nx);
        // γ of Eq. 11 for source offsets (0, 0), (1, 0), (0, 1), (1, 1) behind the target.
        let w = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
        let p = &self.p;
        let at = |a: i64, b: i64| -> f32 {
            if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                0.0
            } else {
                p[b as usize * nx + a as usize]
            }
        };
        for j in out.j0..out.j1 {
            for i in out.i0..out.i1 {
                let (a, b) = (i as i64 - sx, j as i64 - sy);
                let v = w[0] * at(a, b) + w[1] * at(a - 1, b) + w[2] * at(a, b - 1) + w[3] * at(a - 1, b - 1);
                self.tmp[j * nx + i] = v;
            }
        }
        self.tmp_rect = out;
        std::mem::swap(&mut self.p, &mut self.tmp);
        std::mem::swap(&mut self.active, &mut self.tmp_rect);
        self.apply_mask();
    }

    fn apply_mask(&mut self) {
        if let Some(m) = &self.mask {
            let nx = self.grid.nx;
            let r = self.active;
            for j in r.j0..r.j1 {
                for i in r.i0..r.i1 {
                    if !m[j * nx + i] {
                        self.p[j * nx + i] = 0.0;
                    }
                }
            }
        }
    }

    /// The cell of highest activity (the first in row-major order on ties).
    pub fn peak(&self) -> (usize, usize) {
        let nx = self.grid.nx;
        let r = self.active;
        let mut best = (f32::NEG_INFINITY, r.i0, r.j0);
        for j in r.j0..r.j1 {
            for i in r.i0..r.i1 {
                let v = self.p[j * nx + i];
                if v > best.0 {
                    best = (v, i, j);
                }
            }
        }
        (best.1, best.2)
    }

    /// The rectangle of cells that [`GridCells::activate`] reads: the active region and the disc
    /// where Q is positive around the current peak.
    pub fn activation_region(&self) -> CellRect {
        let (pi, pj) = self.peak();
        let r = (self.params.q_radius_m() / self.grid.res_m).ceil() as usize + 1;
        let disc = CellRect { i0: pi, i1: pi + 1, j0: pj, j1: pj + 1 }.grow(r, self.grid.nx, self.grid.ny);
        self.region(self.active.union(disc))
    }

    /// Q of Eq. 13 at a distance of `d_cells` from the peak; capped so that it stays finite.
    #[inline]
    fn q(&self, d_cells: f64) -> f32 {
        let p = &self.params;
        let r = d_cells * self.grid.res_m / f64::from(p.q_unit_m);
        let e = (f64::from(p.q_eta) * r).min(80.0).exp();
        ((f64::from(p.q_sigma) - e) / f64::from(p.q_sigma)) as f32
    }

    /// Activation (Eq. 12–14): `P += Q · s` with s the best rotation's score (less the floor)
    /// and Q centred on the activity's peak; with `uniform_q` Q is 1 everywhere (no prior yet,
    /// after a global initialization). Negative results are clamped to 0, so where Q < 0 a score
    /// only silences. `scores` must be validated by the caller.
    pub fn activate(&mut self, scores: &Scores<'_>, uniform_q: bool) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let (pi, pj) = self.peak();
        let region = if uniform_q { CellRect::full(nx, ny) } else { self.activation_region() };
        let floor = self.params.score_floor;
        for j in region.j0..region.j1 {
            for i in region.i0..region.i1 {
                let c = j * nx + i;
                let s = (scores.best(c) - floor).max(0.0);
                let q = if uniform_q {
                    1.0
                } else {
                    let d = ((i as f64 - pi as f64).powi(2) + (j as f64 - pj as f64).powi(2)).sqrt();
                    self.q(d)
                };
                let v = self.p[c] + q * s;
                self.p[c] = if v > 0.0 { v } else { 0.0 };
            }
        }
        self.active = region.union(self.active);
        self.apply_mask();
    }

    /// Attractor dynamics (Eq. 15–16): Gaussian excitation minus Gaussian inhibition (separable
    /// convolutions), minus the global inhibition, clamped at 0 and normalized to sum 1. If this
    /// silences every cell, the step keeps the activity from before the dynamics (normalized)
    /// and counts a collapse; if that is zero too, the activity is reset to uniform.
    pub fn dynamics(&mut self) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let src = self.active;
        let r = self.exc.radius.max(self.inh.radius);
        let out = self.region(src.grow(r, nx, ny));
        // Horizontal pass over the source rows, into the output columns.
        clear(&mut self.he, self.h_rect, nx);
        clear(&mut self.hi, self.h_rect, nx);
        let hrect = CellRect { i0: out.i0, i1: out.i1, j0: src.j0, j1: src.j1 };
        for j in hrect.j0..hrect.j1 {
            let row = &self.p[j * nx..(j + 1) * nx];
            convolve_range(row, &self.exc, out.i0, out.i1, &mut self.he[j * nx..(j + 1) * nx]);
            convolve_range(row, &self.inh, out.i0, out.i1, &mut self.hi[j * nx..(j + 1) * nx]);
        }
        self.h_rect = hrect;
        // Vertical pass, difference, global inhibition, clamp.
        clear(&mut self.tmp, self.tmp_rect, nx);
        let phi = self.params.global_inhibition;
        let (re, ri) = (self.exc.radius as isize, self.inh.radius as isize);
        for j in out.j0..out.j1 {
            for i in out.i0..out.i1 {
                let mut e = 0.0f32;
                for (t, w) in self.exc.taps.iter().enumerate() {
                    let b = j as isize + t as isize - re;
                    if b >= 0 && (b as usize) < ny {
                        e += w * self.he[b as usize * nx + i];
                    }
                }
                let mut h = 0.0f32;
                for (t, w) in self.inh.taps.iter().enumerate() {
                    let b = j as isize + t as isize - ri;
                    if b >= 0 && (b as usize) < ny {
                        h += w * self.hi[b as usize * nx + i];
                    }
                }
                let v = e - h - phi;
                self.tmp[j * nx + i] = if v > 0.0 { v } else { 0.0 };
            }
        }
        self.tmp_rect = out;
        std::mem::swap(&mut self.p, &mut self.tmp);
        std::mem::swap(&mut self.active, &mut self.tmp_rect);
        self.apply_mask();
        if !self.normalize() {
            // Undo: back to the activity before the dynamics.
            std::mem::swap(&mut self.p, &mut self.tmp);
            std::mem::swap(&mut self.active, &mut self.tmp_rect);
            self.collapses += 1;
            if !self.normalize() {
                self.set_uniform();
            }
        }
    }

    /// Divides by the sum and shrinks the active region to the non-zero cells; false (and nothing
    /// changed) when the sum is not positive and finite.
    fn normalize(&mut self) -> bool {
        let nx = self.grid.nx;
        let r = self.active;
        let mut sum = 0.0f64;
        for j in r.j0..r.j1 {
            for i in r.i0..r.i1 {
                sum += f64::from(self.p[j * nx + i]);
            }
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return false;
        }
        let inv = (1.0 / sum) as f32;
        let mut tight = CellRect::EMPTY;
        let (mut lo_i, mut hi_i, mut lo_j, mut hi_j) = (usize::MAX, 0, usize::MAX, 0);
        for j in r.j0..r.j1 {
            for i in r.i0..r.i1 {
                let v = &mut self.p[j * nx + i];
                if *v > 0.0 {
                    *v *= inv;
                    lo_i = lo_i.min(i);
                    hi_i = hi_i.max(i + 1);
                    lo_j = lo_j.min(j);
                    hi_j = hi_j.max(j + 1);
                }
            }
        }
        if lo_i != usize::MAX {
            tight = CellRect { i0: lo_i, i1: hi_i, j0: lo_j, j1: hi_j };
        }
        self.active = self.region(tight);
        true
    }

    /// The decoded position in fractional cells: the peak refined by the activity-weighted mean
    /// of the cells within `radius` cells of it (a sub-cell population average), and the share of
    /// the activity in that window (the confidence).
    pub fn decode(&self, radius: usize) -> (f64, f64, f64) {
        let (pi, pj) = self.peak();
        let nx = self.grid.nx;
        let w = CellRect { i0: pi, i1: pi + 1, j0: pj, j1: pj + 1 }.grow(radius, nx, self.grid.ny);
        let (mut sx, mut sy, mut s) = (0.0f64, 0.0f64, 0.0f64);
        for j in w.j0..w.j1 {
            for i in w.i0..w.i1 {
                let v = f64::from(self.p[j * nx + i]);
                sx += v * i as f64;
                sy += v * j as f64;
                s += v;
            }
        }
        if s > 0.0 { (sx / s, sy / s, s) } else { (pi as f64, pj as f64, 0.0) }
    }
}

/// Zeroes `rect` of a row-major buffer of width `nx`.
fn clear(buf: &mut [f32], rect: CellRect, nx: usize) {
    if rect.is_empty() {
        return;
    }
    for j in rect.j0..rect.j1 {
        buf[j * nx + rect.i0..j * nx + rect.i1].iter_mut().for_each(|v| *v = 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Grid {
        Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: n, ny: n }
    }

    #[test]
    fn q_is_positive_only_near_the_peak() {
        let g = GridCells::new(grid(10), GridCellParams::default(), None).unwrap();
        let r = GridCellParams::default().q_radius_m();
        assert!((r - 25.0 * 10f64.ln() / 80.0).abs() < 1e-9);
        assert!((g.q(0.0) - 0.9).abs() < 1e-6);
        assert!(g.q(r / 0.1 - 0.1) > 0.0);
        assert!(g.q(r / 0.1 + 0.1) < 0.0);
        assert!(g.q(1e6).is_finite());
    }

    #[test]
    fn integer_shift_moves_the_activity_exactly() {
        let mut g = GridCells::new(grid(30), GridCellParams::default(), None).unwrap();
        g.set_bump(10.0, 12.0);
        let before = g.activity().to_vec();
        g.path_integrate(3.0, -2.0);
        for j in 0..30 {
            for i in 0..30 {
                let src = if i >= 3 && j + 2 < 30 { before[(j + 2) * 30 + i - 3] } else { 0.0 };
                assert_eq!(g.activity()[j * 30 + i], src, "({i}, {j})");
            }
        }
    }

    #[test]
    fn a_mask_keeps_activity_out() {
        let mut mask = vec![true; 100];
        for j in 0..10 {
            mask[j * 10 + 9] = false;
        }
        let mut g = GridCells::new(grid(10), GridCellParams::default(), Some(mask)).unwrap();
        g.set_bump(8.0, 5.0);
        g.path_integrate(0.6, 0.0);
        g.dynamics();
        for j in 0..10 {
            assert_eq!(g.activity()[j * 10 + 9], 0.0);
        }
        assert!((g.activity().iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let p = GridCellParams { q_sigma: 0.5, ..GridCellParams::default() };
        assert!(GridCells::new(grid(4), p, None).is_err());
        assert!(GridCells::new(Grid { nx: 0, ..grid(4) }, GridCellParams::default(), None).is_err());
        assert!(GridCells::new(grid(4), GridCellParams::default(), Some(vec![true; 3])).is_err());
        assert!(GridCells::new(grid(4), GridCellParams::default(), Some(vec![false; 16])).is_err());
    }
}
