//! What the navigator knows of a building, built once per floor plan and shared by its episodes.

use std::sync::OnceLock;

use vfnav_descriptor::{MapDescriptors, PeakIndex};
use vfnav_floorplan::{Building, BuildingParams, FloorPlan};
use vfnav_topo::{OccupancyGrid, TopoGraph};

use crate::error::Result;

/// Cell size of the grid baselines' plan-only occupancy grid, metres.
pub const GRID_RES_M: f64 = 0.05;
/// Robot radius the occupancy grid is inflated by, metres.
pub const ROBOT_RADIUS_M: f64 = 0.15;
/// The ends of a line [`NavMap::in_sight`] does not check, metres.
pub const SIGHT_END_M: f64 = 0.15;

/// A floor plan as the navigator uses it: the building (rooms, doors, passable cells), its
/// topological graph, the plan-only occupancy grid of the grid baselines and, for the methods
/// that localize visually, the map descriptors.
pub struct NavMap {
    building: Building,
    topo: TopoGraph,
    occupancy: OccupancyGrid,
    descriptors: Option<MapDescriptors>,
    /// Bounds for finding a score map's best cell without the full map: built on first use
    /// (only matching needs it).
    peak: OnceLock<Option<PeakIndex>>,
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
        Ok(Self { building, topo, occupancy, descriptors: None, peak: OnceLock::new() })
    }

    /// With the plan's map descriptors (from the map branch of the same encoders that describe
    /// the robot's panoramas).
    pub fn with_descriptors(mut self, descriptors: MapDescriptors) -> Self {
        self.descriptors = Some(descriptors);
        self.peak = OnceLock::new();
        self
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
