//! Planning on a floor plan (VF-Nav §4.3 and the §5.3 baselines).
//!
//! - [`TopoGraph`]: rooms as nodes, open doors between two rooms as edges (petgraph), the
//!   location-to-room map `l2t`, and the shortest door sequence ([`TopoGraph::door_path`]).
//! - [`ShortTermGoalPlanner`]: Algorithm 1, holding its state across steps.
//! - [`OccupancyGrid`], [`astar`], [`DStarLite`]: the plan-only grid baselines.
//!
//! ```
//! use vfnav_floorplan::{Door, FloorPlan, Wall};
//! use vfnav_topo::{PlannerParams, ShortTermGoalPlanner, TopoGraph};
//!
//! // Two 3 × 3 m rooms side by side, a door in the middle wall.
//! let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
//! let plan = FloorPlan {
//!     name: "two-rooms".into(),
//!     walls: vec![w([0.0, 0.0], [6.0, 0.0]), w([6.0, 0.0], [6.0, 3.0]), w([6.0, 3.0], [0.0, 3.0]),
//!                 w([0.0, 3.0], [0.0, 0.0]), w([3.0, 0.0], [3.0, 3.0])],
//!     doors: vec![Door { a: [3.0, 1.1], b: [3.0, 1.9], open: true }],
//!     windows: vec![],
//!     rooms: vec![],
//!     ceiling_m: None,
//! };
//! let graph = TopoGraph::from_plan(plan)?;
//! assert_eq!(graph.graph().node_count(), 2);
//! let (mut planner, first) = ShortTermGoalPlanner::new(&graph, PlannerParams::default(), [1.0, 1.5], [5.0, 1.5])?;
//! assert_eq!(first.door, Some(0)); // the door first
//! let next = planner.update([3.0, 1.5])?; // at the door: the goal's room, so the goal
//! assert_eq!(next.point, [5.0, 1.5]);
//! # Ok::<(), vfnav_topo::TopoError>(())
//! ```

mod astar;
mod draw;
mod dstar;
mod error;
mod field;
mod graph;
mod heap;
mod occupancy;
mod planner;

pub use astar::{AstarSearch, GridPath, astar, dijkstra_costs};
pub use draw::{PX_PER_M, draw_graph, draw_points_path, draw_topo_path};
pub use dstar::DStarLite;
pub use error::{Result, TopoError};
pub use field::{CellWindow, CostField, line_of_sight};
pub use graph::{DoorEdge, FORMAT, PAST_CLEAR_M, RoomNode, TopoGraph, TopoPath};
pub use occupancy::OccupancyGrid;
pub use planner::{Branch, PlannerParams, ShortTermGoal, ShortTermGoalPlanner};
