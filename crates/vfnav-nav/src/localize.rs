//! The pose sources: the paper's attractor networks, score-map matching and dead reckoning over
//! one [`vfnav_cann::Localizer`] ([`MapLocalizer`]), and the true pose ([`TruePose`]).

use std::time::Instant;

use vfnav_cann::{CellRect, Grid, Localizer, LocalizerParams, Mode, Odometry as CannOdometry, Scores};
use vfnav_core::{ModuleError, Pose};
use vfnav_descriptor::ScoreMap;

use crate::error::{NavError, Result};
use crate::map::NavMap;
use crate::modules::{PoseInput, PoseSource};
use crate::times::StepTimes;

/// The relocalization's global search reads at most this many points finely
/// ([`vfnav_descriptor::MapDescriptors::best_window_within`]): a bounded time on the largest
/// floors, where a view the bounds cannot prune would otherwise read most of the map
/// (docs/BENCHMARKS.md). No house or apartment has that many points to read.
pub const GLOBAL_SEARCH_POINTS: usize = 20_000;

/// The default [`RelocParams::path_steps`].
pub const PATH_STEPS: u32 = 20;

/// How the localization starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Init {
    /// The start pose is known (the goal is given relative to it): the default.
    #[default]
    Known,
    /// No prior: uniform activity (CANN); matching needs none; dead reckoning cannot start
    /// without a known pose.
    Global,
}

/// Noticing that the attractor networks have lost track, and finding the pose again
/// (docs/LOCALIZATION.md, "Relocalization"). The evidence is the localizer's own: every
/// `check_every` steps (`check_every_known_start` after a known start) the best cell of the whole
/// score map (found without scoring every cell) against the best score within `far_m / 2` of the
/// estimate. A check counts against the estimate
/// when the best cell lies more than `far_m` away and beats the estimate's by more than `margin`;
/// `lost_after` such checks among the last `window` mean lost. Then the networks restart as from
/// an unknown pose (uniform activity, the whole plan's evidence), and the estimate is not trusted
/// until `confirm` checks in a row agree with it (or `max_acquire_steps` have passed); meanwhile
/// `jump_after` checks in a row against it move the networks to the plan's best cell (a wrong
/// place locked onto from a look-alike). A global start begins the same way. Only the attractor networks relocalize: matching has no memory to
/// lose and dead reckoning no evidence to notice with.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RelocParams {
    /// On (`false`: the estimate is always trusted and never restarted).
    pub enabled: bool,
    /// Also after a known start (`false`: only after an unknown start, `--init global`). A known
    /// start needs it only when the robot may be carried away (`vfnav eval --kidnap`); among rows
    /// of identical rooms (office floors) its false alarms cost far more than it gains
    /// (docs/RESULTS.md).
    pub after_known_start: bool,
    /// Steps between two checks while tracking after an unknown start.
    pub check_every: u32,
    /// Steps between two checks while tracking after a known start (`after_known_start`: a
    /// robot that may be carried away). Chosen on validation houses and R2V plans: 2 found a
    /// kidnapped robot sooner than 3; after an unknown start on office floors, checks that
    /// often restart on look-alike offices (docs/RESULTS.md, "Relocalization").
    pub check_every_known_start: u32,
    /// How far the best cell must be from the estimate to count against it, metres (half of it:
    /// the radius of the estimate's own best score). Chosen on validation: 1.5 found a kidnapped
    /// robot's pose better than 2.0, where an estimate settled 1.5–2 m off stayed unnoticed
    /// (docs/LOCALIZATION.md).
    pub far_m: f64,
    /// How much better its score must be (scores are in [0, 1]).
    pub margin: f32,
    /// Checks remembered.
    pub window: u32,
    /// Checks against the estimate among them that mean lost.
    pub lost_after: u32,
    /// Checks in a row that agree with the estimate before it is trusted again.
    pub confirm: u32,
    /// Steps after which a restarted estimate is trusted anyway.
    pub max_acquire_steps: u32,
    /// While finding the pose: checks in a row against the estimate after which the networks
    /// jump to the plan's best cell (a wrong place locked onto from a look-alike).
    pub jump_after: u32,
    /// Walls count, after a known start (where the checks look for a robot carried away): a
    /// best cell behind a wall from the estimate counts as far however close (a robot carried
    /// into the next room), and the estimate's own score is the best within `far_m / 2` of it
    /// among the cells it can see ([`crate::NavMap::in_sight`]). After an unknown start the
    /// checks look for a wrong lock among look-alikes, and there walls counting added false
    /// alarms (docs/RESULTS.md, "Relocalization").
    pub walls: bool,
    /// After an unknown start, a check counts against the estimate only if the last
    /// `path_steps` panoramas, placed along the robot's own dead-reckoned path as it would run
    /// into the best cell (at that cell's best heading), fit the map better on average, by more
    /// than `path_margin`, than placed along the path into the estimate (0 turns this off). A
    /// single panorama cannot tell two identical offices apart; the way the robot came into
    /// one often can (the corridor behind it, a neighbour that differs). Chosen on validation
    /// (docs/LOCALIZATION.md): 20. Missing from a results file's options (one written before
    /// the key existed): 0.
    #[serde(default)]
    pub path_steps: u32,
    /// How much better the path into the best cell must fit (mean score, in [0, 1]).
    #[serde(default)]
    pub path_margin: f32,
    /// The path check also while finding the pose (for `confirm` and `jump_after`), not only
    /// while tracking.
    #[serde(default)]
    pub path_acquiring: bool,
}

impl Default for RelocParams {
    fn default() -> Self {
        Self {
            enabled: true,
            after_known_start: false,
            check_every: 3,
            check_every_known_start: 2,
            far_m: 1.5,
            margin: 0.02,
            window: 5,
            lost_after: 3,
            confirm: 3,
            max_acquire_steps: 40,
            jump_after: 3,
            walls: true,
            path_steps: PATH_STEPS,
            path_margin: 0.0,
            path_acquiring: true,
        }
    }
}

/// Where a relocalizing localizer stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Tracking: the estimate is trusted.
    Tracking,
    /// After a (re)start: steps so far, and checks in a row that agreed or were against.
    Acquiring { steps: u32, agree: u32, against: u32 },
}

/// The attractor networks (mode [`Mode::Cann`]), plain matching ([`Mode::Matching`]) or dead
/// reckoning ([`Mode::Odometry`]) on a plan's grid, with the score maps of its map descriptors.
pub struct MapLocalizer<'m> {
    map: &'m NavMap,
    loc: Localizer,
    scores: ScoreMap,
    first_fix: bool,
    reloc: RelocParams,
    phase: Phase,
    since_check: u32,
    checks: std::collections::VecDeque<bool>,
    restarts: u32,
    /// The last step's descriptor and estimate, for [`PoseSource::verify`].
    last: Option<(vfnav_descriptor::Descriptor, Pose)>,
    /// Started from a known pose.
    known_start: bool,
    /// The cells scored in the last step (`None`: the whole map, or none yet).
    scored: Option<CellRect>,
    /// The robot's pose dead-reckoned from its own odometry since the start.
    dead: Pose,
    /// The last `path_steps` steps' descriptors with the dead-reckoned pose of each, oldest
    /// first ([`RelocParams::path_steps`]).
    trail: std::collections::VecDeque<(vfnav_descriptor::Descriptor, Pose)>,
}

impl std::fmt::Debug for MapLocalizer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MapLocalizer").field("mode", &self.loc.params().mode).finish()
    }
}

impl<'m> MapLocalizer<'m> {
    /// A localizer on the grid of `map`'s descriptors (the building's grid without them), started
    /// at `start` ([`Init::Known`]) or with no prior ([`Init::Global`]). A visual mode needs the
    /// map's descriptors; a global start needs a visual mode.
    pub fn new(map: &'m NavMap, params: &LocalizerParams, init: Init, start: Pose) -> Result<Self> {
        let (spec, v) = match map.descriptors() {
            Some(m) => (m.spec(), m.v),
            None => (*map.building().spec(), 1),
        };
        let visual = params.mode != Mode::Odometry;
        if visual && map.descriptors().is_none() {
            return Err(NavError::Usage(
                "visual localization needs the plan's map descriptors (NavMap::with_descriptors)".into(),
            ));
        }
        let grid = Grid { x0: spec.x0, y0: spec.y0, res_m: spec.res, nx: spec.nx, ny: spec.ny };
        let mut loc = Localizer::new(grid, params.clone(), Some(map.mask().to_vec()))?;
        match init {
            Init::Global if visual => loc.init_global(),
            _ => loc.init_known(vfnav_cann::Pose { x: start.x, y: start.y, yaw: start.yaw })?,
        }
        let first_fix = visual && (init == Init::Global || params.mode == Mode::Matching);
        let phase = if init == Init::Global && params.mode == Mode::Cann {
            Phase::Acquiring { steps: 0, agree: 0, against: 0 }
        } else {
            Phase::Tracking
        };
        Ok(Self {
            map,
            loc,
            scores: ScoreMap::zeros(spec, v),
            first_fix,
            reloc: RelocParams { enabled: init == Init::Global, ..RelocParams::default() },
            phase,
            since_check: 0,
            checks: std::collections::VecDeque::new(),
            restarts: 0,
            last: None,
            known_start: init == Init::Known,
            scored: None,
            dead: Pose { x: 0.0, y: 0.0, yaw: 0.0 },
            trail: std::collections::VecDeque::new(),
        })
    }

    /// This localizer with relocalization set by `reloc` (by default on after an unknown start
    /// only).
    pub fn with_relocalization(mut self, reloc: RelocParams) -> Self {
        self.reloc = reloc;
        if self.known_start && !reloc.after_known_start {
            self.reloc.enabled = false;
        }
        if !self.relocalizes() {
            self.phase = Phase::Tracking;
        }
        self
    }

    /// Whether this localizer relocalizes (on, attractor networks, map descriptors).
    fn relocalizes(&self) -> bool {
        self.reloc.enabled && self.loc.params().mode == Mode::Cann && self.map.peak().is_some()
    }

    /// Times the networks were restarted after losing track.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// One check: the whole plan's best cell when it is far from `est` and clearly better than
    /// the best near it (the evidence against the estimate), else `None`.
    fn evidence_against(
        &mut self,
        desc: &vfnav_descriptor::Descriptor,
        est: Pose,
        path: bool,
    ) -> Result<Option<[f64; 2]>> {
        let (Some(map), Some(peak)) = (self.map.descriptors(), self.map.peak()) else {
            return Ok(None);
        };
        let spec = map.spec();
        let Some(best) = map.best_window_within(peak, desc, 0, &mut self.scores, GLOBAL_SEARCH_POINTS)?
        else {
            return Ok(None);
        };
        let b = spec.center(best.i, best.j);
        // The heading at the best cell, for the path check: its best rotation (the search's
        // window of radius 0 holds it until the estimate's window below is scored).
        let with_path = path && !self.known_start && self.reloc.path_steps > 0 && self.trail.len() >= 2;
        let best_rot = with_path.then(|| {
            let (k, v) = (best.j * spec.nx + best.i, self.scores.v);
            (0..v)
                .max_by(|&a, &c| self.scores.values[k * v + a].total_cmp(&self.scores.values[k * v + c]))
                .unwrap_or(0)
        });
        let e = [est.x, est.y];
        let walls = self.reloc.walls && self.known_start;
        // Close and in sight (or walls not counted): not against the estimate.
        let near = vfnav_floorplan::dist(b, e) <= self.reloc.far_m;
        if near && (!walls || self.map.in_sight(e, b)) {
            return Ok(None);
        }
        // The best score within far_m / 2 of the estimate.
        let r = (self.reloc.far_m * 0.5 / spec.res).ceil() as i64;
        let (ci, cj) =
            (((est.x - spec.x0) / spec.res).floor() as i64, ((est.y - spec.y0) / spec.res).floor() as i64);
        let c = |v: i64, n: usize| v.clamp(0, n as i64) as usize;
        let (i0, i1, j0, j1) =
            (c(ci - r, spec.nx), c(ci + r + 1, spec.nx), c(cj - r, spec.ny), c(cj + r + 1, spec.ny));
        map.score_window(desc, i0, i1, j0, j1, &mut self.scores)?;
        let v = self.scores.v;
        let mut here = 0.0f32;
        for j in j0..j1 {
            for i in i0..i1 {
                if walls && !self.map.in_sight(e, spec.center(i, j)) {
                    continue;
                }
                let k = j * spec.nx + i;
                for &s in &self.scores.values[k * v..(k + 1) * v] {
                    here = here.max(s);
                }
            }
        }
        if best.score <= here + self.reloc.margin {
            return Ok(None);
        }
        let Some(rot) = best_rot else { return Ok(Some(b)) };
        let yaw_b = std::f64::consts::TAU * rot as f64 / self.scores.v.max(1) as f64;
        let [along_best, along_est] = self.path_fits([Pose { x: b[0], y: b[1], yaw: yaw_b }, est])?;
        Ok((along_best > along_est + self.reloc.path_margin).then_some(b))
    }

    /// Per end, the mean score of the trail's panoramas placed along the robot's dead-reckoned
    /// path as it would have run to end there (the best over headings at each place; 0 off the
    /// map's points): each panorama scored once for both ends.
    fn path_fits(&self, ends: [Pose; 2]) -> Result<[f32; 2]> {
        let Some(map) = self.map.descriptors() else { return Ok([0.0; 2]) };
        let spec = map.spec();
        let now = self.dead;
        let turns = ends.map(|e| ((e.yaw - now.yaw).cos(), (e.yaw - now.yaw).sin()));
        let mut totals = [0.0f32; 2];
        let mut points = Vec::with_capacity(2);
        for (desc, at) in &self.trail {
            // Where the robot was then, seen from where it is now, turned onto each end.
            let (dx, dy) = (at.x - now.x, at.y - now.y);
            points.clear();
            for (k, (end, (c, s))) in ends.iter().zip(turns).enumerate() {
                let p = [end.x + c * dx - s * dy, end.y + s * dx + c * dy];
                if let Some(point) =
                    spec.locate(p).and_then(|(i, j)| map.point_of_cell(spec.index(i, j) as u32))
                {
                    points.push((k, point));
                }
            }
            if points.is_empty() {
                continue;
            }
            let found: Vec<usize> = points.iter().map(|&(_, p)| p).collect();
            for (&(k, _), score) in points.iter().zip(map.best_scores(desc, &found)?) {
                totals[k] += score;
            }
        }
        Ok(totals.map(|t| t / self.trail.len() as f32))
    }

    /// Restarts the networks as from an unknown pose: not trusted until checks agree again.
    fn restart(&mut self) {
        self.loc.init_global();
        self.phase = Phase::Acquiring { steps: 0, agree: 0, against: 0 };
        self.checks.clear();
        self.restarts += 1;
    }

    /// After a step: checks the estimate, restarts the networks when lost, and moves between
    /// tracking and acquiring.
    fn watch(&mut self, desc: &vfnav_descriptor::Descriptor, est: Pose, times: &mut StepTimes) -> Result<()> {
        if !self.relocalizes() {
            return Ok(());
        }
        let t0 = Instant::now();
        match self.phase {
            Phase::Tracking => {
                self.since_check += 1;
                let every = if self.known_start {
                    self.reloc.check_every_known_start
                } else {
                    self.reloc.check_every
                };
                if self.since_check >= every.max(1) {
                    self.since_check = 0;
                    let against = self.evidence_against(desc, est, true)?.is_some();
                    self.checks.push_back(against);
                    while self.checks.len() > self.reloc.window.max(1) as usize {
                        self.checks.pop_front();
                    }
                    if self.checks.iter().filter(|&&c| c).count() >= self.reloc.lost_after.max(1) as usize {
                        self.restart();
                    }
                }
            }
            Phase::Acquiring { steps, agree, against } => {
                let steps = steps + 1;
                // Nothing counts while the whole plan's evidence is still being gathered.
                let (mut agree, mut against, mut best) = (agree, against, None);
                if self.loc.in_global_phase() {
                    (agree, against) = (0, 0);
                } else {
                    best = self.evidence_against(desc, est, self.reloc.path_acquiring)?;
                    (agree, against) = if best.is_some() { (0, against + 1) } else { (agree + 1, 0) };
                }
                if let Some(b) = best
                    && against >= self.reloc.jump_after.max(1)
                {
                    // Locked onto the wrong place: start again at the plan's best cell.
                    self.loc.init_known(vfnav_cann::Pose { x: b[0], y: b[1], yaw: est.yaw })?;
                    self.restarts += 1;
                    against = 0;
                }
                self.phase = if agree >= self.reloc.confirm || steps >= self.reloc.max_acquire_steps {
                    self.since_check = 0;
                    Phase::Tracking
                } else {
                    Phase::Acquiring { steps, agree, against }
                };
            }
        }
        times.score_ms += t0.elapsed().as_secs_f64() * 1e3;
        Ok(())
    }

    /// The attractor networks' state (for pictures and diagnostics).
    pub fn localizer(&self) -> &Localizer {
        &self.loc
    }

    fn step(&mut self, input: &PoseInput<'_>, times: &mut StepTimes) -> Result<Pose> {
        let o = input.odometry;
        let odo = CannOdometry { d_m: o.d, theta_rad: o.theta, alpha_rad: o.alpha };
        let visual = self.loc.params().mode != Mode::Odometry;
        if visual {
            let (desc, map) = match (input.descriptor, self.map.descriptors()) {
                (Some(d), Some(m)) => (d, m),
                _ => {
                    return Err(NavError::Usage(
                        "visual localization needs this step's image descriptor".into(),
                    ));
                }
            };
            let t0 = Instant::now();
            let spec = map.spec();
            // Only matching reads the peak index: asking for it builds it (seconds on a large
            // floor), which the tracking step must not pay.
            let mode = self.loc.params().mode;
            let peak = if mode == Mode::Matching { self.map.peak() } else { None };
            match (mode, peak) {
                // Matching reads the best cell and Eq. 17's window around it: found without
                // scoring every point, the same estimate as from the full map.
                (Mode::Matching, Some(peak)) => {
                    let r = self.loc.params().heading_window_cells.ceil() as usize + 1;
                    map.best_window(peak, desc, r, &mut self.scores)?;
                }
                _ => {
                    let w = self.loc.needed_window(odo.d_m).unwrap_or(CellRect {
                        i0: 0,
                        i1: spec.nx,
                        j0: 0,
                        j1: spec.ny,
                    });
                    map.score_window(desc, w.i0, w.i1, w.j0, w.j1, &mut self.scores)?;
                    self.scored = Some(w);
                }
            }
            times.score_ms += t0.elapsed().as_secs_f64() * 1e3;
        }
        let t0 = Instant::now();
        let sm = &self.scores;
        let s = visual.then_some(Scores { nx: sm.spec.nx, ny: sm.spec.ny, v: sm.v, values: &sm.values });
        let e = self.loc.step(odo, s)?;
        times.localize_ms += t0.elapsed().as_secs_f64() * 1e3;
        let est = Pose { x: e.x, y: e.y, yaw: e.yaw };
        // The robot's own path (Eq. 7's motion on the odometry alone), for the path check.
        let a = self.dead.yaw + odo.alpha_rad;
        self.dead = Pose {
            x: self.dead.x + odo.d_m * a.cos(),
            y: self.dead.y + odo.d_m * a.sin(),
            yaw: self.dead.yaw + odo.theta_rad,
        };
        if let Some(d) = input.descriptor
            && self.reloc.path_steps > 0
            && !self.known_start
            && self.relocalizes()
        {
            self.trail.push_back((d.clone(), self.dead));
            while self.trail.len() > self.reloc.path_steps as usize {
                self.trail.pop_front();
            }
        }
        if let Some(d) = input.descriptor {
            self.watch(d, est, times)?;
            if self.relocalizes() {
                self.last = Some((d.clone(), est));
            }
        }
        Ok(est)
    }
}

impl PoseSource for MapLocalizer<'_> {
    fn needs_descriptor(&self) -> bool {
        self.loc.params().mode != Mode::Odometry
    }

    fn needs_first_fix(&self) -> bool {
        self.first_fix
    }

    fn trusted(&self) -> bool {
        self.phase == Phase::Tracking
    }

    fn doubted(&self) -> bool {
        self.checks.iter().any(|&c| c)
    }

    fn restarts(&self) -> u32 {
        self.restarts
    }

    fn searched(&self) -> bool {
        self.first_fix || self.restarts > 0
    }

    fn verify(&mut self) -> Result<bool, ModuleError> {
        let Some((d, est)) = self.last.take() else {
            return Ok(true);
        };
        let against = self.evidence_against(&d, est, self.phase == Phase::Tracking)?.is_some();
        self.last = Some((d, est));
        if against {
            self.restart();
        }
        Ok(!against)
    }

    fn update(&mut self, input: &PoseInput<'_>, times: &mut StepTimes) -> Result<Option<Pose>, ModuleError> {
        Ok(Some(self.step(input, times)?))
    }

    fn snapshot(&self) -> Option<crate::LocSnapshot> {
        let g = *self.loc.grid();
        // Matching scores only around its best cells (`best_window`): no map to show.
        let full = self.loc.params().mode == Mode::Cann;
        let scores = (full && self.scores.spec.nx == g.nx && self.scores.spec.ny == g.ny).then(|| {
            let mut s = self.scores.grid_scores();
            if let Some(w) = self.scored {
                for (k, v) in s.iter_mut().enumerate() {
                    let (i, j) = (k % g.nx, k / g.nx);
                    if !(w.i0..w.i1).contains(&i) || !(w.j0..w.j1).contains(&j) {
                        *v = 0.0;
                    }
                }
            }
            s
        });
        let activity =
            (self.loc.params().mode == Mode::Cann).then(|| self.loc.grid_cells().activity().to_vec());
        Some(crate::LocSnapshot { x0: g.x0, y0: g.y0, res_m: g.res_m, nx: g.nx, ny: g.ny, scores, activity })
    }
}

/// The true pose (the `ddppo-gt` baseline, or a diagnostic): whatever [`PoseInput::truth`] says.
#[derive(Clone, Copy, Debug, Default)]
pub struct TruePose;

impl PoseSource for TruePose {
    fn needs_descriptor(&self) -> bool {
        false
    }

    fn needs_first_fix(&self) -> bool {
        false
    }

    fn update(&mut self, input: &PoseInput<'_>, _: &mut StepTimes) -> Result<Option<Pose>, ModuleError> {
        match input.truth {
            Some(t) => Ok(Some(t)),
            None => Err("the true-pose source needs the true pose each step".into()),
        }
    }
}
