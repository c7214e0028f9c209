//! Rasterization of a plan into free / wall / window / door cells at any resolution.

use crate::error::{FloorPlanError, Result};
use crate::geom::Point;
use crate::model::FloorPlan;
use crate::slab::{SlabKind, slabs};

/// A regular grid over the plane: cell (i, j) covers x in [x0 + i·res, x0 + (i+1)·res) and
/// y in [y0 + j·res, y0 + (j+1)·res). Cells are stored row by row: index = j·nx + i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// West edge, metres.
    pub x0: f64,
    /// South edge, metres.
    pub y0: f64,
    /// Cell size, metres.
    pub res: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

impl GridSpec {
    /// A grid covering the plan's bounding box plus `margin_m` on every side, with its origin on
    /// a multiple of `res` so that round coordinates fall on cell boundaries.
    pub fn covering(plan: &FloorPlan, res: f64, margin_m: f64) -> Result<Self> {
        if !(res.is_finite() && (0.005..=10.0).contains(&res)) {
            return Err(FloorPlanError::Param {
                name: "res",
                reason: format!("is {res}; it must be in [0.005, 10] m"),
            });
        }
        let (lo, hi) = plan.bounds();
        let x0 = ((lo[0] - margin_m) / res).floor() * res;
        let y0 = ((lo[1] - margin_m) / res).floor() * res;
        let nx = (((hi[0] + margin_m) - x0) / res).ceil() as usize + 1;
        let ny = (((hi[1] + margin_m) - y0) / res).ceil() as usize + 1;
        if nx.saturating_mul(ny) > 200_000_000 {
            return Err(FloorPlanError::Param {
                name: "res",
                reason: format!("gives a {nx} x {ny} grid, too many cells"),
            });
        }
        Ok(Self { x0, y0, res, nx, ny })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row-major index of cell (i, j).
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    /// The cell (i, j) of an index.
    #[inline]
    pub fn cell(&self, index: usize) -> (usize, usize) {
        (index % self.nx, index / self.nx)
    }

    /// Centre of cell (i, j), metres.
    #[inline]
    pub fn center(&self, i: usize, j: usize) -> Point {
        [self.x0 + (i as f64 + 0.5) * self.res, self.y0 + (j as f64 + 0.5) * self.res]
    }

    /// The cell containing point `p`, if inside the grid.
    #[inline]
    pub fn locate(&self, p: Point) -> Option<(usize, usize)> {
        let fi = ((p[0] - self.x0) / self.res).floor();
        let fj = ((p[1] - self.y0) / self.res).floor();
        (fi >= 0.0 && fj >= 0.0 && (fi as usize) < self.nx && (fj as usize) < self.ny)
            .then_some((fi as usize, fj as usize))
    }

    /// The 4-neighbours of cell `index` that lie inside the grid.
    pub fn neighbours4(&self, index: usize) -> impl Iterator<Item = usize> + use<> {
        let (i, j) = self.cell(index);
        let nx = self.nx;
        let ny = self.ny;
        [
            (i > 0).then(|| index - 1),
            (i + 1 < nx).then(|| index + 1),
            (j > 0).then(|| index - nx),
            (j + 1 < ny).then(|| index + nx),
        ]
        .into_iter()
        .flatten()
    }
}

/// What one raster cell holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum CellKind {
    /// Nothing: floor (inside or outside the building).
    Free = 0,
    /// Wall.
    Wall = 1,
    /// Window.
    Window = 2,
    /// Door (see [`Raster::door_at`] for which, and the plan for open or closed).
    Door = 3,
}

/// Marks cells that hold no door.
const NO_DOOR: u32 = u32::MAX;

/// A plan rasterized on a grid. A cell is a wall, window or door when that slab's rectangle
/// overlaps the cell's square (so thin and diagonal walls never leak); doors are drawn last and
/// win over walls, windows over walls.
#[derive(Clone, Debug)]
pub struct Raster {
    spec: GridSpec,
    cells: Vec<CellKind>,
    door: Vec<u32>,
}

impl Raster {
    /// Rasterizes `plan` at `res` metres per cell, with a margin of free cells around it.
    pub fn new(plan: &FloorPlan, res: f64) -> Result<Self> {
        let margin = plan.max_thickness() + 2.0 * res;
        let spec = GridSpec::covering(plan, res, margin)?;
        let mut cells = vec![CellKind::Free; spec.len()];
        let mut door = vec![NO_DOOR; spec.len()];
        let mut slabs = slabs(plan);
        // Walls, then windows, then doors: later kinds overwrite earlier ones.
        slabs.sort_by_key(|s| match s.kind {
            SlabKind::Wall => 0,
            SlabKind::Window => 1,
            SlabKind::Door => 2,
        });
        for slab in &slabs {
            let c = slab.corners();
            let xmin = c.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let xmax = c.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
            let ymin = c.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
            let ymax = c.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
            let i0 = (((xmin - spec.x0) / res).floor().max(0.0) as usize).min(spec.nx - 1);
            let i1 = (((xmax - spec.x0) / res).floor().max(0.0) as usize).min(spec.nx - 1);
            let j0 = (((ymin - spec.y0) / res).floor().max(0.0) as usize).min(spec.ny - 1);
            let j1 = (((ymax - spec.y0) / res).floor().max(0.0) as usize).min(spec.ny - 1);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let lo = [spec.x0 + i as f64 * res, spec.y0 + j as f64 * res];
                    let hi = [lo[0] + res, lo[1] + res];
                    if slab.overlaps_box(lo, hi) {
                        let k = spec.index(i, j);
                        cells[k] = match slab.kind {
                            SlabKind::Wall => CellKind::Wall,
                            SlabKind::Window => CellKind::Window,
                            SlabKind::Door => CellKind::Door,
                        };
                        door[k] = if slab.kind == SlabKind::Door { slab.index as u32 } else { NO_DOOR };
                    }
                }
            }
        }
        Ok(Self { spec, cells, door })
    }

    /// The grid.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// All cells, row-major.
    pub fn cells(&self) -> &[CellKind] {
        &self.cells
    }

    /// Cell kind at an index.
    #[inline]
    pub fn kind(&self, index: usize) -> CellKind {
        self.cells[index]
    }

    /// Which door (index into the plan's `doors`) a door cell belongs to.
    #[inline]
    pub fn door_at(&self, index: usize) -> Option<usize> {
        let d = self.door[index];
        (d != NO_DOOR).then_some(d as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Door, Wall};

    #[test]
    fn axis_wall_on_cell_boundary_is_two_cells_thick() {
        let plan = FloorPlan {
            name: "t".into(),
            walls: vec![Wall { a: [0.0, 0.0], b: [2.0, 0.0], thickness: 0.1 }],
            doors: vec![Door { a: [0.5, 0.0], b: [1.5, 0.0], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let r = Raster::new(&plan, 0.1).unwrap();
        let s = *r.spec();
        let at = |x: f64, y: f64| {
            let (i, j) = s.locate([x, y]).unwrap();
            r.kind(s.index(i, j))
        };
        assert_eq!(at(0.25, 0.05), CellKind::Wall);
        assert_eq!(at(0.25, -0.05), CellKind::Wall);
        assert_eq!(at(0.25, 0.15), CellKind::Free);
        assert_eq!(at(1.0, 0.05), CellKind::Door);
        assert_eq!(at(1.0, -0.05), CellKind::Door);
        let (i, j) = s.locate([1.0, 0.05]).unwrap();
        assert_eq!(r.door_at(s.index(i, j)), Some(0));
        assert_eq!(at(-0.05, 0.0), CellKind::Wall, "the end is extended by half the thickness");
        assert_eq!(at(-0.15, 0.0), CellKind::Free);
    }

    #[test]
    fn bad_resolution_is_refused() {
        let plan = FloorPlan {
            name: "t".into(),
            walls: vec![Wall { a: [0.0, 0.0], b: [2.0, 0.0], thickness: 0.1 }],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        assert!(Raster::new(&plan, 0.0).is_err());
        assert!(Raster::new(&plan, f64::NAN).is_err());
    }
}
