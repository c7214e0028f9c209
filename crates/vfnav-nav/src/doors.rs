//! Doors found shut (docs/PLANNING.md): a door the plan marks open may be closed in the world.
//! The robot notices from what it senses on its own: forward moves blocked in the door's mouth
//! while facing through it (an open doorway does not block a robot square in it), or many steps
//! spent at the door without getting through. The planner then marks the door shut and replans
//! round it over the topological graph, or reports that no other way exists. A door found shut
//! by staying alone is weak evidence: before reporting, the robot tries such doors once more,
//! and it never reports no way on a stay at a door its panorama showed open.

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
    /// jamb, heading within 35° of the door's normal. A wall of the plan crossing or meeting
    /// the door between its ends (a partition under a wide door, a stub into a doorway:
    /// [`DoorSpan::cuts`]) is a jamb too: the robot scraping it is not pressing a leaf.
    pub blocked: u32,
    /// Depth of the mouth on either side of the door line, metres.
    pub mouth_m: f64,
    /// Clearance from the jambs, metres: the robot's radius, the jamb's half thickness and the
    /// estimate's error (at 0.2 a robot bumping a jamb of a narrow open doorway, its estimate a
    /// few centimetres towards the middle, was taken for one pressing a leaf; a doorway narrower
    /// than twice this is found shut by sight or by staying only).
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
    /// Steps in a row the robot sees the leaf, after which the door counts as shut (strong
    /// evidence, as pressing; 0 turns the sight check off): its panorama fits the plan with that
    /// door closed better, by more than `seen_margin`, than the plan as it is
    /// ([`crate::NavMap::door_looks_shut`]), while the door is a goal and the estimate within
    /// `seen_m` of its centre. Needs the map's closed-door views ([`crate::NavMap::with_door_views`]).
    pub seen_steps: u32,
    /// The radius of the sight check, metres (beyond about 1.5 m an open and a shut door look
    /// alike to the descriptors).
    pub seen_m: f64,
    /// How much better the closed-door view must fit, in score (Eq. 6) units.
    pub seen_margin: f64,
    /// The score the closed-door view itself must reach (Eq. 6, 1 = a perfect fit): a panorama
    /// the plan does not explain near the estimate at all (a robot carried away unnoticed)
    /// fits a closed door a little better by chance.
    pub seen_floor: f64,
    /// The sight check reads only an estimate from which the opening fills at least this angle
    /// of the panorama, degrees: from beside the door, along its wall, the opening is hardly in
    /// view (a leaf would change little of the panorama) and what stands behind it can look
    /// like one.
    pub seen_min_deg: f64,
    /// The sight check's allowance for an estimate found by a search of the plan (after an
    /// unknown start or a restart, [`crate::PoseSource::searched`]), metres (0 turns it off):
    /// the closed-door view must also fit better, by more than `seen_margin`, than the plan as
    /// it is anywhere within this of the estimate ([`crate::NavMap::plan_fit_near`]). Such an
    /// estimate can settle a metre or two off, where the localizer's checks (`relocalize.far_m`)
    /// tell little, and the plan with a nearby door closed
    /// may fit better than the plan itself. An estimate tracked from a known start is read
    /// without it: there it only delayed the reports of truly shut doors (docs/PLANNING.md).
    pub seen_near_m: f64,
    /// No way is reported on a door found shut by staying at it (after the retry) when the
    /// sight check read that door open in at least this many of the steps at it (0 turns this
    /// off): another reading (the plan as drawn, or another door closed) fitting the panorama
    /// better than the door closed, by more than `seen_margin` ([`Self::reads_open`]). The door
    /// counts as open again and the robot keeps trying: a robot lingering at an open door it
    /// cannot get through (a tight doorway, furniture behind it) sees it open. A stay still
    /// marks such a door shut while another way is left (that replan often helps).
    pub stay_open_sights: u32,
    /// Before no way is reported on doors found shut by pressing alone, every door found shut
    /// counts as open again and is tried once more (as doors found by staying always are): a
    /// robot pressed against a jamb with its estimate a little off (the estimate square in the
    /// mouth, the robot not) is blocked as it is at a leaf.
    #[serde(default)]
    pub retry_pressed: bool,
    /// An arrival doubted (0 turns this off): when the estimate reaches the final goal, but over
    /// the last [`ARRIVE_DRIFT_STEPS`] updates (or since the plan's start) it moved more than
    /// this, metres, away from where the robot's own dead-reckoned motion put it, the last door
    /// handed over counts as shut (the estimate slid through its leaf into the goal's room while
    /// the robot stayed behind) and the plan is made again from the dead-reckoned point.
    #[serde(default)]
    pub arrive_drift_m: f64,
    /// A sighting does not count for a door within this distance of a door already found shut
    /// (segment to segment), metres (0 turns this off): the map sees the found
    /// door open, so its leaf makes the panorama near it fit a neighbouring door closed better
    /// than the plan as drawn (two openings on one wall, a door beside the found one's end).
    /// Such a door can still be found shut by pressing or by staying.
    #[serde(default)]
    pub seen_apart_m: f64,
    /// Where the estimate was found by a search of the plan ([`crate::PoseSource::searched`]) a
    /// press counts only this much farther inside the jambs than `jamb_m`, metres (0: the same):
    /// such an estimate is off by 0.2 m and more where a tracked one is off by 0.1 m, and a
    /// robot scraping the end of an opening was taken for one pressing a leaf in its middle.
    /// Missing from a results file's options (one written before the key existed): 0.
    #[serde(default)]
    pub jamb_searched_m: f64,
}

/// The window of [`DoorCheckParams::arrive_drift_m`], updates.
pub const ARRIVE_DRIFT_STEPS: usize = 30;

impl DoorCheckParams {
    /// Whether a closed-door reading counts as seeing the leaf: the closed door fits better by
    /// more than `seen_margin` and reaches `seen_floor` itself.
    pub fn sees_leaf(&self, look: crate::DoorLook) -> bool {
        look.margin() > self.seen_margin && look.closed >= self.seen_floor
    }

    /// Whether a closed-door reading counts as seeing the door open: another reading fits
    /// better than the door closed, by more than `seen_margin`.
    pub fn reads_open(&self, look: crate::DoorLook) -> bool {
        look.margin() < -self.seen_margin
    }

    /// Whether a reading that [`DoorCheckParams::sees_leaf`] still holds against `near`, the
    /// plan's best fit within `seen_near_m` of the estimate (`None`: nothing to compare).
    pub fn sees_leaf_near(&self, look: crate::DoorLook, near: Option<f64>) -> bool {
        near.is_none_or(|n| look.closed - n > self.seen_margin)
    }
}

impl Default for DoorCheckParams {
    fn default() -> Self {
        Self {
            enabled: true,
            blocked: 3,
            mouth_m: 0.5,
            jamb_m: 0.3,
            stall_steps: 100,
            near_m: 2.0,
            slide_m: 0.0,
            seen_steps: 3,
            seen_m: 1.2,
            seen_margin: 0.03,
            seen_floor: 0.8,
            seen_min_deg: 35.0,
            seen_near_m: 2.0,
            stay_open_sights: 10,
            retry_pressed: false,
            arrive_drift_m: 0.0,
            seen_apart_m: 1.2,
            jamb_searched_m: 0.15,
        }
    }
}

/// One step's closed-door reading of a goal door ([`crate::NavMap::door_looks_shut`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sight {
    pub door: usize,
    /// The leaf seen: [`DoorCheckParams::sees_leaf`] (and its allowance).
    pub leaf: bool,
    /// The door read open: [`DoorCheckParams::reads_open`].
    pub open: bool,
}

/// How far on the side it came from a robot that slid through a door is put for replanning,
/// at least, metres (the dead-reckoned point can lie a few centimetres past the door line).
const SLIDE_BACK_M: f64 = 0.3;

/// A door as the check sees it: plan index, its two ends, and where walls split its opening.
#[derive(Clone, Debug, PartialEq)]
pub struct DoorSpan {
    /// Plan door index.
    pub door: usize,
    /// One end.
    pub a: Point,
    /// The other end.
    pub b: Point,
    /// Where walls of the plan cross or meet the door between its ends, metres from `a`,
    /// sorted ([`vfnav_floorplan::FloorPlan::door_cuts`]): a partition under a wide door, a stub
    /// of wall reaching into a doorway. Each part between them (and the ends) has jambs of its
    /// own for the blocked-move check.
    pub cuts: Vec<f64>,
}

impl DoorSpan {
    pub(crate) fn center(&self) -> Point {
        [(self.a[0] + self.b[0]) / 2.0, (self.a[1] + self.b[1]) / 2.0]
    }

    /// The door's centre, unit vectors along its line and across it (the normal), and its
    /// length; `None` for a door of no length.
    pub(crate) fn axes(&self) -> Option<(Point, Point, Point, f64)> {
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

    /// Whether `p` is within `seen_m` of the door's centre and the opening fills at least
    /// `seen_min_deg` of the view from there (the angle between the two jambs): the sight
    /// check's reach.
    pub(crate) fn in_view_from(&self, params: &DoorCheckParams, p: Point) -> bool {
        if dist(p, self.center()) > params.seen_m {
            return false;
        }
        let (u, v) = ([self.a[0] - p[0], self.a[1] - p[1]], [self.b[0] - p[0], self.b[1] - p[1]]);
        let angle = (u[0] * v[1] - u[1] * v[0]).abs().atan2(u[0] * v[0] + u[1] * v[1]);
        angle >= params.seen_min_deg.to_radians()
    }

    /// Whether `pose` stands in the door's mouth facing through it: at least `jamb_m` inside
    /// both ends of the part of the opening it is in (between the door's ends and its cuts).
    fn in_mouth_facing(&self, p: &DoorCheckParams, pose: Pose) -> bool {
        let Some((s, t, half, n)) = self.frame([pose.x, pose.y]) else {
            return false;
        };
        let along = s + half;
        let lo = self.cuts.iter().copied().filter(|&c| c <= along).fold(0.0, f64::max);
        let hi = self.cuts.iter().copied().filter(|&c| c > along).fold(2.0 * half, f64::min);
        if along < lo + p.jamb_m || along > hi - p.jamb_m || t.abs() > p.mouth_m {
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
    /// (door, blocked moves in the mouth, steps near, steps in a row the leaf was seen, steps
    /// it was read open).
    seen: Vec<(usize, u32, u32, u32, u32)>,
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
    /// those only), and `sights` this step's closed-door readings (door, whether its leaf was
    /// seen: [`DoorCheckParams::sees_leaf`]). The doors that now count as shut,
    /// each with whether the robot pressed into it or saw its leaf (strong evidence) rather than
    /// stayed at it.
    pub(crate) fn observe(
        &mut self,
        params: &DoorCheckParams,
        doors: &[DoorSpan],
        goals: &[usize],
        est: Pose,
        last: Feedback,
        sights: &[Sight],
    ) -> Vec<(usize, bool)> {
        if !params.enabled {
            return Vec::new();
        }
        let blocked = last.collided && last.action == Action::Forward;
        let mut out = Vec::new();
        for span in doors {
            let near = goals.contains(&span.door) && dist([est.x, est.y], span.center()) <= params.near_m;
            let mouth = blocked && span.in_mouth_facing(params, est);
            let reading = sights.iter().find(|s| s.door == span.door);
            let sight = reading.map(|s| s.leaf);
            let k = self.seen.iter().position(|s| s.0 == span.door);
            if !near && !mouth && sight.is_none() {
                // Out of sight: the leaf's evidence must come in a row.
                if let Some(k) = k {
                    self.seen[k].3 = 0;
                }
                continue;
            }
            let k = match k {
                Some(k) => k,
                None => {
                    self.seen.push((span.door, 0, 0, 0, 0));
                    self.seen.len() - 1
                }
            };
            let e = &mut self.seen[k];
            e.1 += u32::from(mouth);
            e.2 += u32::from(near);
            e.3 = if sight == Some(true) { e.3 + 1 } else { 0 };
            e.4 += u32::from(reading.is_some_and(|s| s.open));
            let seen = params.seen_steps > 0 && e.3 >= params.seen_steps;
            if e.1 >= params.blocked || e.2 >= params.stall_steps || seen {
                out.push((span.door, e.1 >= params.blocked || seen));
            }
        }
        out
    }

    /// Whether the sight check has read `door` open in at least `stay_open_sights` steps since
    /// its evidence was last cleared (never with `stay_open_sights` 0).
    pub(crate) fn read_open(&self, params: &DoorCheckParams, door: usize) -> bool {
        params.stay_open_sights > 0 && self.seen.iter().any(|s| s.0 == door && s.4 >= params.stay_open_sights)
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
    const DOOR: DoorSpan = DoorSpan { door: 3, a: [0.0, -0.45], b: [0.0, 0.45], cuts: Vec::new() };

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
            assert!(w.observe(&p, &[DOOR], &[3], pose(-0.3, 0.35, 0.0), blocked, &[]).is_empty());
            assert!(w.observe(&p, &[DOOR], &[3], pose(-0.3, 0.0, 90.0), blocked, &[]).is_empty());
        }
        // Square in the doorway, facing through it from either side: the third says shut.
        let mut w = DoorWatch::default();
        assert!(w.observe(&p, &[DOOR], &[3], pose(-0.25, 0.1, 10.0), blocked, &[]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], pose(0.25, -0.1, 175.0), blocked, &[]).is_empty());
        assert_eq!(w.observe(&p, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), blocked, &[]), vec![(3, true)]);
        // Moves that were not blocked are no evidence; far away nothing counts.
        let mut w = DoorWatch::default();
        assert!((0..5).all(|_| {
            w.observe(&p, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), fb(Action::Forward, false), &[]).is_empty()
        }));
        assert!(
            (0..200).all(|_| w.observe(&p, &[DOOR], &[3], pose(-2.5, 0.0, 0.0), blocked, &[]).is_empty())
        );
        // Near a door that is not a goal: no stall.
        assert!((0..200).all(|_| {
            w.observe(&p, &[DOOR], &[], pose(-0.6, 0.3, 0.0), fb(Action::Left, false), &[]).is_empty()
        }));
        // A long stay at the door: shut on the 100th step near it (5 counted already).
        for k in 6..=p.stall_steps {
            let shut = w.observe(&p, &[DOOR], &[3], pose(-0.6, 0.3, 0.0), fb(Action::Left, false), &[]);
            assert_eq!(shut, if k == p.stall_steps { vec![(3, false)] } else { vec![] }, "{k}");
        }
        w.clear(3);
        assert!(w.observe(&p, &[DOOR], &[3], pose(-0.6, 0.3, 0.0), fb(Action::Left, false), &[]).is_empty());
        // Off: never.
        let off = DoorCheckParams { enabled: false, ..p };
        let mut w = DoorWatch::default();
        assert!(
            (0..200).all(|_| w.observe(&off, &[DOOR], &[3], pose(-0.2, 0.0, 0.0), blocked, &[]).is_empty())
        );
    }

    /// A wall that crosses or meets the door between its ends is a jamb as well: blocked moves
    /// within `jamb_m` of it are the robot scraping that wall, not pressing a leaf; in the middle
    /// of the part beside it they count as before.
    #[test]
    fn a_wall_cutting_the_door_is_a_jamb_of_the_part_beside_it() {
        let p = DoorCheckParams::default();
        let blocked = fb(Action::Forward, true);
        // A door 1.8 m wide from y = −0.9 to 0.9, a partition meeting it at y = 0.4 (1.3 m
        // from its end a).
        let wide = DoorSpan { door: 5, a: [0.0, -0.9], b: [0.0, 0.9], cuts: vec![1.3] };
        let press = |w: &mut DoorWatch, y: f64| {
            (0..p.blocked)
                .map(|_| w.observe(&p, std::slice::from_ref(&wide), &[5], pose(-0.2, y, 0.0), blocked, &[]))
                .last()
        };
        // 0.1 m from the partition, on either side: inside the nominal mouth, never counted.
        for y in [0.3, 0.5] {
            let mut w = DoorWatch::default();
            assert_eq!(press(&mut w, y), Some(vec![]), "y = {y}");
        }
        // Without the cut the same presses would have counted.
        let plain = DoorSpan { cuts: Vec::new(), ..wide.clone() };
        let mut w = DoorWatch::default();
        let shut = (0..p.blocked)
            .map(|_| w.observe(&p, std::slice::from_ref(&plain), &[5], pose(-0.2, 0.3, 0.0), blocked, &[]));
        assert_eq!(shut.last(), Some(vec![(5, true)]));
        // In the middle of the wider part (y = −0.25, 0.65 m from either of its ends): counted.
        let mut w = DoorWatch::default();
        assert_eq!(press(&mut w, -0.25), Some(vec![(5, true)]));
        // The narrow part beside it (0.5 m, narrower than twice `jamb_m`) has no mouth at all.
        for y in [0.6, 0.65, 0.7] {
            let mut w = DoorWatch::default();
            assert_eq!(press(&mut w, y), Some(vec![]), "y = {y}");
        }
    }

    /// The open readings are counted per door (ten or more with `stay_open_sights` 10) and
    /// forgotten with its evidence; the stay marks the door shut either way.
    #[test]
    fn open_readings_are_counted_per_door_and_a_stay_still_marks_it() {
        let p = DoorCheckParams { stay_open_sights: 10, ..DoorCheckParams::default() };
        let at = pose(-0.6, 0.3, 0.0);
        let turn = fb(Action::Left, false);
        let open = [Sight { door: 3, leaf: false, open: true }];
        let mut w = DoorWatch::default();
        for k in 0..p.stall_steps {
            let sights: &[Sight] = if k < 9 { &open } else { &[neither(3)] };
            let shut = w.observe(&p, &[DOOR], &[3], at, turn, sights);
            assert_eq!(shut, if k + 1 == p.stall_steps { vec![(3, false)] } else { vec![] }, "{k}");
        }
        assert!(!w.read_open(&p, 3), "nine open readings");
        w.observe(&p, &[DOOR], &[3], at, turn, &open);
        assert!(w.read_open(&p, 3), "ten");
        assert!(!w.read_open(&p, 4), "another door");
        assert!(!w.read_open(&DoorCheckParams { stay_open_sights: 0, ..p }, 3), "off");
        w.clear(3);
        assert!(!w.read_open(&p, 3), "forgotten with the evidence");
        // A reading reads the door open when another fits better than it closed by the margin.
        let look = |closed: f64, other: f64| crate::DoorLook { closed, other };
        assert!(p.reads_open(look(0.8, 0.9)));
        assert!(!p.reads_open(look(0.8, 0.82)), "within the margin");
    }

    /// The estimate crosses the doorway while the robot's own motion stays short of it: a slide
    /// through a shut leaf, reported with the dead-reckoned point; a crossing the odometry
    /// follows, or a return to the side it came from, is none.
    #[test]
    fn the_leaf_is_looked_for_where_the_opening_fills_the_view_not_along_its_wall() {
        let p = DoorCheckParams::default();
        // The 0.9 m door across x = 0: 48° of the view 1 m in front of it, 28° from 0.4 m out
        // beside its jamb, 105° from 0.3 m in front.
        assert!(DOOR.in_view_from(&p, [-1.0, 0.0]));
        assert!(DOOR.in_view_from(&p, [0.3, 0.2]));
        assert!(!DOOR.in_view_from(&p, [-0.4, 0.85]), "along the wall beside it");
        assert!(!DOOR.in_view_from(&p, [-1.3, 0.0]), "beyond seen_m");
        let loose = DoorCheckParams { seen_min_deg: 25.0, ..p };
        assert!(DOOR.in_view_from(&loose, [-0.4, 0.85]));
    }

    fn leaf(door: usize) -> Sight {
        Sight { door, leaf: true, open: false }
    }

    fn neither(door: usize) -> Sight {
        Sight { door, leaf: false, open: false }
    }

    #[test]
    fn a_leaf_seen_steps_in_a_row_is_a_shut_door_and_a_break_starts_again() {
        let p = DoorCheckParams::default();
        let turn = fb(Action::Left, false);
        let at = pose(-0.8, 0.0, 0.0);
        // Two sightings, then one that fits the open door better: the count starts again.
        let mut w = DoorWatch::default();
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[neither(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        // The third in a row: shut, as strong evidence as pressing.
        assert_eq!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]), vec![(3, true)]);
        // A step without a reading (out of range) breaks the row too.
        let mut w = DoorWatch::default();
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[]).is_empty());
        assert!(w.observe(&p, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty());
        // The check off: never.
        let off = DoorCheckParams { seen_steps: 0, ..p };
        let mut w = DoorWatch::default();
        assert!((0..50).all(|_| w.observe(&off, &[DOOR], &[3], at, turn, &[leaf(3)]).is_empty()));
        // A reading sees the leaf when the closed door fits better by the margin and well itself.
        let look = |closed: f64, other: f64| crate::DoorLook { closed, other };
        assert!(p.sees_leaf(look(0.9, 0.8)));
        assert!(!p.sees_leaf(look(0.9, 0.89)), "within the margin");
        assert!(!p.sees_leaf(look(0.7, 0.6)), "below the floor: the view fits nothing here");
    }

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
