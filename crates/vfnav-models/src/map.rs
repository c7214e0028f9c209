//! The navigator's map with what the encoders compute from the plan.

use std::path::Path;

use vfnav_descriptor::torch::Encoders;
use vfnav_nav::NavMap;

use crate::error::Result;

/// `map` with the plan's map descriptors and, per door of its topological graph, the
/// closed-door view the planner's sight check reads (`vfnav_nav::DoorCheckParams::seen_steps`),
/// both from the map branch of `encoders` and kept in `cache` when given (the descriptor cache:
/// a second call on the same plan reads them).
pub fn describe_map(map: NavMap, encoders: &Encoders, cache: Option<&Path>) -> Result<NavMap> {
    let descriptors = encoders.map_descriptors(map.building(), cache)?;
    let map = map.with_descriptors(descriptors);
    let doors = map.topo().door_ids();
    let mut views = Vec::with_capacity(doors.len());
    for door in doors {
        let cells = map.door_view_cells(door);
        views.push((door, encoders.closed_door_descriptors(map.building(), door, cells, cache)?));
    }
    Ok(map.with_door_views(views))
}
