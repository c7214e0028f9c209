//! Doors found shut (docs/PLANNING.md): a door the plan marks open may be closed in the world.
//! The robot notices from what it senses on its own: forward moves blocked in the door's mouth
//! while facing through it (an open doorway does not block a robot square in it), or many steps
//! spent at the door without getting through. The planner then marks the door shut and replans
//! round it over the topological graph, or reports that no other way exists. A door found shut
//! by staying alone is weak evidence: before reporting, the robot tries such doors once more.

use vfnav_core::{Action, Point, Pose};
use vfnav_floorplan::dist;

use crate::modules::Feedback;

/// When a door counts as shut.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoorCheckParams {
    /// Whether doors are checked at all (off: a shut door is kept as the goal until the step
    /// limit, as in the paper).
    pub enabled: bool,
    /// Blocked forward moves in the door's mouth, facing through it, after which it counts as
    /// shut. The mouth: within `mouth_m` of the door line, at least `jamb_m` inside either
    /// jamb, heading within 35° of the door's normal.
    pub blocked: u32,
    /// Depth of the mouth on either side of the door line, metres.
    pub mouth_m: f64,
    /// Clearance from the jambs, metres (the robot's radius and some estimate error).
    pub jamb_m: f64,
    /// Steps with the door the goal (or the one just before it) and the estimate within
    /// `near_m` of its centre, after which it counts as shut: the policy may see the leaf and
    /// stay in the room rather than press into it.
    pub stall_steps: u32,
    /// The radius of "at the door" for `stall_steps`, metres.
    pub near_m: f64,
    /// A slide through a shut leaf: the estimate entered a goal door's mouth and is now past the
    /// door line, but the robot's own motion, dead-reckoned from where the estimate entered,
    /// is more than this short of it, metres. The map's
    /// views see through a door the plan marks open, so in front of its shut leaf the estimate
    /// can drift through while the robot turns or presses. Counts as shut, the way replanned
    /// from the dead-reckoned point. 0 (the default) turns it off: at 0.4 m it reported more
    /// shut doors on validation, but with noisier odometry or after a kidnap it raised false
    /// alarms (docs/PLANNING.md).
    pub slide_m: f64,
}

impl Default for DoorCheckParams {
    fn default() -> Self {
        Self {
            enabled: true,
            blocked: 3,
            mouth_m: 0.5,
            jamb_m: 0.2,
            stall_steps: 100,
            near_m: 2.0,
            slide_m: 0.0,
        }
    }
}

/// How far on the side it came from a robot that slid through a door is put for replanning,
/// at least, metres (the dead-reckoned point can lie a few centimetres past the door line).
const SLIDE_BACK_M: f64 = 0.3;

/// A door as the check sees it: plan index and its two ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoorSpan {
    /// Plan door index.
    pub door: usize,
    /// One end.
    pub a: Point,
    /// The other end.
    pub b: Point,
}

impl DoorSpan {
    fn center(&self) -> Point {
        [(self.a[0] + self.b[0]) / 2.0, (self.a[1] + self.b[1]) / 2.0]
    }

    /// The door's centre, unit vectors along its line and across it (the normal), and its
    /// length; `None` for a door of no length.
    fn axes(&self) -> Option<(Point, Point, Point, f64)> {
        let (dx, dy) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let len = dx.hypot(dy);
        (len >= 1e-9).then(|| (self.center(), [dx / len, dy / len], [-dy / len, dx / len], len))
    }

    /// `p` in the door's frame: along the door line from its centre, and across it (along the
    /// normal), with the door's half length and unit normal; `None` for a door of no length.
    fn frame(&self, p: Point) -> Option<(f64, f64, f64, Point)> {
        let (c, u, n, len) = self.axes()?;
        let (rx, ry) = (p[0] - c[0], p[1] - c[1]);
        Some((u[0] * rx + u[1] * ry, n[0] * rx + n[1] * ry, len / 2.0, n))
    }

    /// The point `s` along the door line from its centre and `t` across it (the centre for a
    /// door of no length).
    fn at(&self, s: f64, t: f64) -> Point {
        match self.axes() {
            Some((c, u, n, _)) => [c[0] + u[0] * s + n[0] * t, c[1] + u[1] * s + n[1] * t],
            None => self.center(),
        }
    }

    /// Whether `pose` stands in the door's mouth facing through it.
    fn in_mouth_facing(&self, p: &DoorCheckParams, pose: Pose) -> bool {
        let Some((s, t, half, n)) = self.frame([pose.x, pose.y]) else {
            return false;
        };
        if s.abs() > half - p.jamb_m || t.abs() > p.mouth_m {
            return false;
        }
        // Facing the door line: along −n on the +n side, along +n on the other.
        let along_n = pose.yaw.cos() * n[0] + pose.yaw.sin() * n[1];
        let towards = if t >= 0.0 { -along_n } else { along_n };
        towards >= 35f64.to_radians().cos()
    }
}

/// The evidence per door, counted while the robot is at it.
#[derive(Clone, Debug, Default)]
pub(crate) struct DoorWatch {
    /// (door, blocked moves in the mouth, steps near).
    seen: Vec<(usize, u32, u32)>,
    /// The estimate inside a goal door's mouth: (door, the side it came in from, the robot's
    /// own position dead-reckoned from where the estimate came in).
    inside: Option<(usize, f64, Point)>,
}

impl DoorWatch {
    /// One step for the slide check ([`DoorCheckParams::slide_m`]): a goal door among `doors`
    /// the estimate `est` has just crossed while the robot's own motion (`last.moved_m` along
    /// the estimate's heading) did not, with the dead-reckoned point.
    pub(crate) fn slid(
        &mut self,
        params: &DoorCheckParams,
        doors: &[DoorSpan],
        goals: &[usize],
        est: Pose,
        last: Feedback,
    ) -> Option<(usize, Point)> {
        if !params.enabled || params.slide_m <= 0.0 {
            self.inside = None;
            return None;
        }
        let e = [est.x, est.y];
        if let Some((door, side, mut odo)) = self.inside.take() {
            odo = [odo[0] + last.moved_m * est.yaw.cos(), odo[1] + last.moved_m * est.yaw.sin()];
            let span = doors.iter().find(|s| s.door == door)?;
            let (s, t, half, _) = span.frame(e)?;
            let (s_odo, t_odo, _, _) = span.frame(odo)?;
            // Past the door line: the robot's own motion must have come about as far.
            if t * side < 0.0 && t.abs() - t_odo * t.signum() > params.slide_m {
                // The robot is still on the side it came from (it could not pass the leaf):
                // the dead-reckoned point, kept at least `SLIDE_BACK_M` on that side.
                let back = (t_odo * side).max(SLIDE_BACK_M) * side;
                return Some((door, span.at(s_odo.clamp(-half, half), back)));
            }
            if t.abs() <= params.mouth_m && s.abs() <= half {
                self.inside = Some((door, side, odo));
                return None;
            }
        }
        for span in doors.iter().filter(|s| goals.contains(&s.door)) {
            if let Some((s, t, half, _)) = span.frame(e)
                && t.abs() <= params.mouth_m
                && s.abs() <= half
                && t != 0.0
            {
                self.inside = Some((span.door, t.signum(), e));
                break;
            }
        }
        None
    }

    /// One step at `est` after an action with outcome `last`, among `doors` (the plan's open
    /// doors between rooms), the doors in `goals` being the robot's goals (steps near count for
    /// those only). The doors that now count as shut, each with whether the robot pressed
    /// into it (strong evidence) rather than stayed at it.
    pub(crate) fn observe(
        &mut self,
        params: &DoorCheckParams,
        doors: &[DoorSpan],
        goals: &[usize],
        est: Pose,
        last: Feedback,
    ) -> Vec<(usize, bool)> {
        if !params.enabled {
            return Vec::new();
        }
        let blocked = last.collided && last.action == Action::Forward;
        let mut out = Vec::new();
        for span in doors {
            let near = goals.contains(&span.door) && dist([est.x, est.y], span.center()) <= params.near_m;
            let mouth = blocked && span.in_mouth_facing(params, est);
            if !near && !mouth {
                continue;
            }
            let k = match self.seen.iter().position(|s| s.0 == span.door) {
                Some(k) => k,
                None => {
                    self.seen.push((span.door, 0, 0));
                    self.seen.len() - 1
                }
            };
            let e = &mut self.seen[k];
            e.1 += u32::from(mouth);
            e.2 += u32::from(near);
            if e.1 >= params.blocked || e.2 >= params.stall_steps {
                out.push((span.door, e.1 >= params.blocked));
            }
        }
        out
    }

    /// Forget the evidence on `door` (it was marked shut, or it is not on the way).
    pub(crate) fn clear(&mut self, door: usize) {
        self.seen.retain(|s| s.0 != door);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fb(action: Action, collided: bool) -> Feedback {
        Feedback { action, collided, moved_m: 0.0 }
    }

    /// A door 0.9 m wide across x = 0, from y = −0.45 to 0.45.
    const DOOR: DoorSpan = DoorSpan { door: 3, a: [0.0, -0.45], b: [0.0, 0.45] };

    fn pose(x: f64, y: f64, yaw_deg: f64) -> Pose {
        Pose { x, y, yaw: yaw_deg.to_radians() }
    }

    #[test]
    fn only_blocked_moves_square_in_the_doorway_count_and_a_long_stay_does() {
        let p = DoorCheckParams::default();
        let mut w = DoorWatch::default();
        let blocked = fb(Action::Forward, true);
        // A bump at the jamb (0.35 m off the centre line), or facing along the wall: nothing.
        for _ in 0..10 {
            assert!(w.observe(&p, &[DOOR], &[3], pose(-0.3, 0.35, 0.0), blocked).is_empty());
            assert!(w.observe(&p, &[DOOR], &[3], pose(-0.3, 0.0, 90.0), blocked).is_empty());
        }
        // Square in the doorway, facing through it from either side: the third says shut.
        let mut w = DoorWatch::default();
        assert!(w.observe(&p, &[DOOR], &[3], pose(-0.25, 0.1, 10.0), blocked).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], pose(0.25, -0.1, 175.0), blocked).is_empty());
        assert_eq!(w.observe(&p, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), blocked), vec![(3, true)]);
        // Moves that were not blocked are no evidence; far away nothing counts.
        let mut w = DoorWatch::default();
        assert!((0..5).all(|_| {
            w.observe(&p, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), fb(Action::Forward, false)).is_empty()
        }));
        assert!((0..200).all(|_| w.observe(&p, &[DOOR], &[3], pose(-2.5, 0.0, 0.0), blocked).is_empty()));
        // Near a door that is not a goal: no stall.
        assert!(
            (0..200).all(|_| w
                .observe(&p, &[DOOR], &[], pose(-0.6, 0.3, 0.0), fb(Action::Left, false))
                .is_empty())
        );
        // A long stay at the door: shut on the 100th step near it (5 counted already).
        for k in 6..=p.stall_steps {
            let shut = w.observe(&p, &[DOOR], &[3], pose(-0.6, 0.3, 0.0), fb(Action::Left, false));
            assert_eq!(shut, if k == p.stall_steps { vec![(3, false)] } else { vec![] }, "{k}");
        }
        w.clear(3);
        assert!(w.observe(&p, &[DOOR], &[3], pose(-0.6, 0.3, 0.0), fb(Action::Left, false)).is_empty());
        // Off: never.
        let off = DoorCheckParams { enabled: false, ..p };
        let mut w = DoorWatch::default();
        assert!((0..200).all(|_| w.observe(&off, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), blocked).is_empty()));
    }

    /// The estimate crosses the doorway while the robot's own motion stays short of it: a slide
    /// through a shut leaf, reported with the dead-reckoned point; a crossing the odometry
    /// follows, or a return to the side it came from, is none.
    #[test]
    fn an_estimate_crossing_a_door_the_robot_did_not_drive_through_is_a_slide() {
        let p = DoorCheckParams { slide_m: 0.4, ..DoorCheckParams::default() };
        let moved = |m: f64| Feedback { action: Action::Forward, collided: m == 0.0, moved_m: m };
        let walk = |w: &mut DoorWatch, xs: &[f64], m: f64| -> Vec<Option<(usize, Point)>> {
            xs.iter().map(|&x| w.slid(&p, &[DOOR], &[3], pose(x, 0.1, 0.0), moved(m))).collect()
        };
        // Standing at the leaf (nothing moved) while the estimate drifts through.
        let mut w = DoorWatch::default();
        let out = walk(&mut w, &[-0.8, -0.4, -0.1, 0.2, 0.45, 0.7], 0.0);
        assert!(out[..3].iter().all(Option::is_none), "{out:?}");
        let (door, at) = out[3].expect("a slide, 0.6 m ahead of the robot's motion");
        assert_eq!(door, 3);
        assert!(
            (at[0] + 0.4).abs() < 1e-9 && (at[1] - 0.1).abs() < 1e-9,
            "dead-reckoned from the entry: {at:?}"
        );
        // Pressed a little past the line, the point to replan from stays on the side it came from.
        let mut w = DoorWatch::default();
        let mut out = walk(&mut w, &[-0.4], 0.0);
        out.extend(walk(&mut w, &[0.0, 0.7], 0.25));
        let (_, at) = out[2].expect("a slide");
        assert!((at[0] + SLIDE_BACK_M).abs() < 1e-9, "kept on its side: {at:?}");
        // Driving through: the odometry follows the estimate.
        let mut w = DoorWatch::default();
        let mut out = walk(&mut w, &[-0.8], 0.0);
        out.extend(walk(&mut w, &[-0.4, -0.1, 0.2, 0.45, 0.7], 0.3));
        assert!(out.iter().all(Option::is_none), "{out:?}");
        // Back out the side it came in from; a door that is not a goal; the check off.
        let mut w = DoorWatch::default();
        assert!(walk(&mut w, &[-0.4, -0.1, -0.3, -0.7], 0.0).iter().all(Option::is_none));
        let mut w = DoorWatch::default();
        let other: Vec<_> = [-0.4, 0.0, 0.7]
            .iter()
            .map(|&x| w.slid(&p, &[DOOR], &[], pose(x, 0.1, 0.0), moved(0.0)))
            .collect();
        assert!(other.iter().all(Option::is_none));
        let off = DoorCheckParams { slide_m: 0.0, ..p };
        let mut w = DoorWatch::default();
        let none: Vec<_> = [-0.4, 0.0, 0.7]
            .iter()
            .map(|&x| w.slid(&off, &[DOOR], &[3], pose(x, 0.1, 0.0), moved(0.0)))
            .collect();
        assert!(none.iter().all(Option::is_none));
    }
}
