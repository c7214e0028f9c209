//! What the navigator knows of a building, built once per floor plan and shared by its episodes.

use std::sync::OnceLock;

use vfnav_descriptor::{Descriptor, MapDescriptors, PeakIndex};
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, GridSpec};
use vfnav_topo::{OccupancyGrid, TopoGraph};

use crate::error::Result;

/// Cell size of the grid baselines' plan-only occupancy grid, metres.
pub const GRID_RES_M: f64 = 0.05;
/// Robot radius the occupancy grid is inflated by, metres.
pub const ROBOT_RADIUS_M: f64 = 0.15;
/// The ends of a line [`NavMap::in_sight`] does not check, metres.
pub const SIGHT_END_M: f64 = 0.15;
/// How far from a door's centre its closed-door view is sampled ([`NavMap::door_view_cells`]),
/// metres: a little beyond where the check looks (`DoorCheckParams::seen_m`).
pub const DOOR_VIEW_RADIUS_M: f64 = 1.5;
/// The closed-door view takes every this many cells along each axis (0.2 m at 0.1 m cells).
pub const DOOR_VIEW_STRIDE: usize = 2;
/// The closed-door view leaves out cells this close to the door line, metres (inside the leaf).
pub const DOOR_VIEW_GAP_M: f64 = 0.15;
/// An estimate's closed-door evidence reads the view's cells within this of it, metres.
pub const DOOR_VIEW_READ_M: f64 = 0.2;

/// How a panorama fits a door's closed-door view ([`NavMap::door_looks_shut`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoorLook {
    /// The best score (Eq. 6) among the closed-door view's cells near the estimate.
    pub closed: f64,
    /// The best among the same cells as the plan has them and other doors' closed views.
    pub other: f64,
}

impl DoorLook {
    /// How much better the closed door fits.
    pub fn margin(&self) -> f64 {
        self.closed - self.other
    }
}

/// The highest of `scores` (−∞ for none).
fn best_of(scores: Vec<f32>) -> f32 {
    scores.into_iter().fold(f32::NEG_INFINITY, f32::max)
}

/// The cells of `spec` whose centres lie within `radius_m` of `c`, row by row.
fn cells_within(
    spec: &GridSpec,
    c: vfnav_core::Point,
    radius_m: f64,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let r = (radius_m / spec.res).ceil() as i64 + 1;
    let (ci, cj) =
        (((c[0] - spec.x0) / spec.res).floor() as i64, ((c[1] - spec.y0) / spec.res).floor() as i64);
    let (i0, i1) = ((ci - r).max(0), (ci + r + 1).min(spec.nx as i64));
    (((cj - r).max(0))..(cj + r + 1).min(spec.ny as i64))
        .flat_map(move |j| (i0..i1.max(i0)).map(move |i| (i as usize, j as usize)))
        .filter(move |&(i, j)| vfnav_floorplan::dist(spec.center(i, j), c) <= radius_m)
}

/// A floor plan as the navigator uses it: the building (rooms, doors, passable cells), its
/// topological graph, the plan-only occupancy grid of the grid baselines and, for the methods
/// that localize visually, the map descriptors.
pub struct NavMap {
    building: Building,
    topo: TopoGraph,
    occupancy: OccupancyGrid,
    descriptors: Option<MapDescriptors>,
    /// Per door (plan index): the map descriptors of cells near it with that door closed.
    door_views: Vec<(usize, MapDescriptors)>,
    /// Bounds for finding a score map's best cell without the full map: built on first use
    /// (only matching needs it).
    peak: OnceLock<Option<PeakIndex>>,
    /// [`OccupancyGrid::clearance`] of the occupancy grid: built on first use (only
    /// intermediate goals need it).
    clearance: OnceLock<Vec<f32>>,
}

impl std::fmt::Debug for NavMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NavMap").field("plan", &self.building.plan().name).finish()
    }
}

impl NavMap {
    /// The navigator's view of `plan` (the building with default parameters, as the simulator
    /// builds it).
    pub fn new(plan: &FloorPlan) -> Result<Self> {
        Self::from_building(Building::new(plan.clone(), BuildingParams::default())?)
    }

    /// The navigator's view of an already built `building`.
    pub fn from_building(building: Building) -> Result<Self> {
        let topo = TopoGraph::new(building.clone())?;
        let occupancy = OccupancyGrid::from_plan(building.plan(), GRID_RES_M, ROBOT_RADIUS_M)?;
        Ok(Self {
            building,
            topo,
            occupancy,
            descriptors: None,
            door_views: Vec::new(),
            peak: OnceLock::new(),
            clearance: OnceLock::new(),
        })
    }

    /// With the plan's map descriptors (from the map branch of the same encoders that describe
    /// the robot's panoramas).
    pub fn with_descriptors(mut self, descriptors: MapDescriptors) -> Self {
        self.descriptors = Some(descriptors);
        self.peak = OnceLock::new();
        self
    }

    /// With closed-door views: per door (plan index), the map descriptors of its
    /// [`NavMap::door_view_cells`] computed with that door closed (by the same map branch as
    /// the map descriptors: `vfnav_descriptor::torch::Encoders::closed_door_descriptors`). They
    /// let the planner see a shut leaf (`DoorCheckParams::seen_steps`); views of cells other than
    /// the map's are ignored.
    pub fn with_door_views(mut self, views: Vec<(usize, MapDescriptors)>) -> Self {
        self.door_views = views;
        self
    }

    /// The closed-door view of `door`, if the map has one.
    pub fn door_view(&self, door: usize) -> Option<&MapDescriptors> {
        self.door_views.iter().find(|(d, _)| *d == door).map(|(_, v)| v)
    }

    /// The cells a closed-door view of `door` describes: map sample cells within
    /// `DOOR_VIEW_RADIUS_M` of the door's centre, every `DOOR_VIEW_STRIDE`-th along each axis,
    /// leaving out those within `DOOR_VIEW_GAP_M` of the door line (sorted, row-major). Empty for
    /// a door the plan does not have or of no length.
    pub fn door_view_cells(&self, door: usize) -> Vec<u32> {
        let Some(d) = self.building.plan().doors.get(door) else { return Vec::new() };
        let Some((c, _, n, _)) = (crate::doors::DoorSpan { door, a: d.a, b: d.b, cuts: Vec::new() }).axes()
        else {
            return Vec::new();
        };
        let spec = self.building.spec();
        let pass = self.building.passable();
        cells_within(spec, c, DOOR_VIEW_RADIUS_M)
            .filter(|&(i, j)| {
                i % DOOR_VIEW_STRIDE == 0 && j % DOOR_VIEW_STRIDE == 0 && pass[spec.index(i, j)]
            })
            .filter(|&(i, j)| {
                let p = spec.center(i, j);
                ((p[0] - c[0]) * n[0] + (p[1] - c[1]) * n[1]).abs() >= DOOR_VIEW_GAP_M
            })
            .map(|(i, j)| spec.index(i, j) as u32)
            .collect()
    }

    /// How the panorama's descriptor `view` fits the plan with `door` closed against any other
    /// reading of the place, at `at`: the best score over headings among the
    /// closed-door view's cells within `DOOR_VIEW_READ_M` of `at`, minus the best of the same
    /// cells in the map's descriptors (the plan as it is) and in the closed-door views of every
    /// other door that has cells there (a shut door nearby changes the view around this one
    /// too: the door whose closing fits best is the one seen shut). Positive: the robot sees a
    /// leaf where the plan has this opening. `None` without a view of that door or a view cell
    /// near `at`.
    pub fn door_looks_shut(
        &self,
        door: usize,
        view: &Descriptor,
        at: vfnav_core::Point,
    ) -> Result<Option<DoorLook>> {
        let Some(open) = self.descriptors.as_ref() else { return Ok(None) };
        if self.door_view(door).is_none() {
            return Ok(None);
        }
        let (mut this, mut other) = (None::<f32>, f32::NEG_INFINITY);
        // The map's points of every view cell read, each scored once (the views share cells).
        let mut as_plan = Vec::new();
        for (d, closed) in &self.door_views {
            let spec = closed.spec();
            if spec != open.spec() {
                continue;
            }
            let mut near = Vec::new();
            for (k, &c) in closed.cells.iter().enumerate() {
                let (i, j) = spec.cell(c as usize);
                if vfnav_floorplan::dist(spec.center(i, j), at) <= DOOR_VIEW_READ_M
                    && let Some(p) = open.point_of_cell(c)
                {
                    near.push(k);
                    as_plan.push(p);
                }
            }
            if near.is_empty() {
                continue;
            }
            let shut = best_of(closed.best_scores(view, &near)?);
            if *d == door {
                this = Some(shut);
            } else {
                other = other.max(shut);
            }
        }
        as_plan.sort_unstable();
        as_plan.dedup();
        other = other.max(best_of(open.best_scores(view, &as_plan)?));
        Ok(this.map(|s| DoorLook { closed: f64::from(s), other: f64::from(other) }))
    }

    /// The best score over headings (Eq. 6) of `view` among the map descriptors' points (the
    /// plan as it is) within `radius_m` of `at`: how well the plan explains the panorama
    /// anywhere the estimate could be off by that much unnoticed. `None` without map
    /// descriptors or a point within the radius.
    pub fn plan_fit_near(
        &self,
        view: &Descriptor,
        at: vfnav_core::Point,
        radius_m: f64,
    ) -> Result<Option<f64>> {
        let Some(open) = self.descriptors.as_ref() else { return Ok(None) };
        let spec = open.spec();
        if !(radius_m.is_finite() && radius_m >= 0.0) {
            return Ok(None);
        }
        let points: Vec<usize> = cells_within(&spec, at, radius_m)
            .filter_map(|(i, j)| open.point_of_cell(spec.index(i, j) as u32))
            .collect();
        if points.is_empty() {
            return Ok(None);
        }
        Ok(Some(f64::from(best_of(open.best_scores(view, &points)?))))
    }

    /// The building.
    pub fn building(&self) -> &Building {
        &self.building
    }

    /// The topological graph (rooms and doors).
    pub fn topo(&self) -> &TopoGraph {
        &self.topo
    }

    /// The plan-only occupancy grid.
    pub fn occupancy(&self) -> &OccupancyGrid {
        &self.occupancy
    }

    /// The distance from each cell of [`NavMap::occupancy`] to its nearest blocked cell,
    /// metres (computed once).
    pub fn clearance(&self) -> &[f32] {
        self.clearance.get_or_init(|| self.occupancy.clearance())
    }

    /// The map descriptors, if given.
    pub fn descriptors(&self) -> Option<&MapDescriptors> {
        self.descriptors.as_ref()
    }

    /// The map descriptors' [`PeakIndex`] (built on the first call), if there are descriptors.
    pub fn peak(&self) -> Option<&PeakIndex> {
        self.peak.get_or_init(|| self.descriptors.as_ref().map(MapDescriptors::peak_index)).as_ref()
    }

    /// Whether [`NavMap::peak`] has built the index yet (only matching and the relocalization's
    /// checks need it; building it takes seconds on a 5,000 m² floor).
    pub fn peak_built(&self) -> bool {
        self.peak.get().is_some()
    }

    /// Whether the straight line from `a` to `b` runs over passable cells only (no wall, window,
    /// closed door or outside between them), checked every half cell: what a bump of the
    /// attractor networks could reach by moving straight, and what a panorama at `a` could see
    /// of `b`. The first and last `SIGHT_END_M` are not checked (an estimate may stand a little
    /// inside a wall's cells); a point off the grid is not in sight.
    pub fn in_sight(&self, a: vfnav_core::Point, b: vfnav_core::Point) -> bool {
        let spec = self.building.spec();
        let pass = self.building.passable();
        let len = vfnav_floorplan::dist(a, b);
        let n = (2.0 * len / spec.res).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            if t * len < SIGHT_END_M || (1.0 - t) * len < SIGHT_END_M {
                return true;
            }
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            spec.locate(p).is_some_and(|(i, j)| pass[spec.index(i, j)])
        })
    }

    /// Cells that may hold the robot (interior floor and open doorways): a localizer's bump
    /// must be able to cross a door.
    pub fn mask(&self) -> &[bool] {
        self.building.passable()
    }
}
