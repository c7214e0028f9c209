//! Doors found shut (docs/PLANNING.md): a door the plan marks open may be closed in the world.
//! The robot notices from what it can sense on its own (forward moves blocked near the door, or
//! many steps spent near it without getting through) and the planner marks the door shut and
//! replans round it over the topological graph, or reports that no other way exists.

use vfnav_core::{Action, Point};
use vfnav_floorplan::dist;

use crate::modules::Feedback;

/// When a door counts as shut.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoorCheckParams {
    /// Whether doors are checked at all (off: a shut door is kept as the goal until the step
    /// limit, as in the paper).
    pub enabled: bool,
    /// The robot counts as at the door within this distance of its centre (estimate), metres.
    pub near_m: f64,
    /// Blocked forward moves at the door after which it counts as shut.
    pub blocked: u32,
    /// Steps at the door, while it is the goal, after which it counts as shut (the policy may
    /// see the leaf and turn away rather than press into it).
    pub stall_steps: u32,
}

impl Default for DoorCheckParams {
    fn default() -> Self {
        Self { enabled: true, near_m: 0.8, blocked: 6, stall_steps: 60 }
    }
}

/// The evidence on the current door, counted while it stays the goal.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DoorWatch {
    door: Option<usize>,
    blocked: u32,
    near: u32,
}

impl DoorWatch {
    /// One step with `door` (centre `center`) the short-term goal, the estimate at `est`, the
    /// last action's outcome `last`. Whether the door now counts as shut.
    pub(crate) fn observe(
        &mut self,
        params: &DoorCheckParams,
        door: Option<(usize, Point)>,
        est: Point,
        last: Feedback,
    ) -> bool {
        let Some((d, center)) = door.filter(|_| params.enabled) else {
            *self = Self::default();
            return false;
        };
        if self.door != Some(d) {
            *self = Self { door: Some(d), ..Self::default() };
        }
        if dist(est, center) > params.near_m {
            return false;
        }
        self.near += 1;
        if last.collided && last.action == Action::Forward {
            self.blocked += 1;
        }
        self.blocked >= params.blocked || self.near >= params.stall_steps
    }

    /// Forget the evidence (the door was marked shut).
    pub(crate) fn clear(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fb(action: Action, collided: bool) -> Feedback {
        Feedback { action, collided }
    }

    #[test]
    fn blocked_moves_or_a_stall_at_the_door_count_far_ones_do_not() {
        let p = DoorCheckParams::default();
        let door = Some((3, [0.0, 0.0]));
        let mut w = DoorWatch::default();
        // Blocked far from the door: nothing.
        for _ in 0..20 {
            assert!(!w.observe(&p, door, [2.0, 0.0], fb(Action::Forward, true)));
        }
        // At the door: the sixth blocked move says shut.
        for k in 1..=p.blocked {
            let shut = w.observe(&p, door, [0.3, 0.0], fb(Action::Forward, true));
            assert_eq!(shut, k == p.blocked, "{k}");
        }
        // A new door starts afresh, and turns are not blocked moves.
        let mut w = DoorWatch::default();
        for k in 1..=p.stall_steps {
            let shut = w.observe(&p, Some((4, [0.0, 0.0])), [0.2, 0.1], fb(Action::Left, false));
            assert_eq!(shut, k == p.stall_steps, "{k}");
        }
        w.clear();
        assert!(!w.observe(&p, Some((4, [0.0, 0.0])), [0.2, 0.1], fb(Action::Forward, true)));
        // Off: never.
        let off = DoorCheckParams { enabled: false, ..p };
        let mut w = DoorWatch::default();
        assert!((0..100).all(|_| !w.observe(&off, door, [0.0, 0.0], fb(Action::Forward, true))));
    }
}
