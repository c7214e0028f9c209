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

/// The attractor networks (mode [`Mode::Cann`]), plain matching ([`Mode::Matching`]) or dead
/// reckoning ([`Mode::Odometry`]) on a plan's grid, with the score maps of its map descriptors.
pub struct MapLocalizer<'m> {
    map: &'m NavMap,
    loc: Localizer,
    scores: ScoreMap,
    first_fix: bool,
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
        Ok(Self { map, loc, scores: ScoreMap::zeros(spec, v), first_fix })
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
            match (self.loc.params().mode, self.map.peak()) {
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
                }
            }
            times.score_ms += t0.elapsed().as_secs_f64() * 1e3;
        }
        let t0 = Instant::now();
        let sm = &self.scores;
        let s = visual.then_some(Scores { nx: sm.spec.nx, ny: sm.spec.ny, v: sm.v, values: &sm.values });
        let e = self.loc.step(odo, s)?;
        times.localize_ms += t0.elapsed().as_secs_f64() * 1e3;
        Ok(Pose { x: e.x, y: e.y, yaw: e.yaw })
    }
}

impl PoseSource for MapLocalizer<'_> {
    fn needs_descriptor(&self) -> bool {
        self.loc.params().mode != Mode::Odometry
    }

    fn needs_first_fix(&self) -> bool {
        self.first_fix
    }

    fn update(&mut self, input: &PoseInput<'_>, times: &mut StepTimes) -> Result<Option<Pose>, ModuleError> {
        Ok(Some(self.step(input, times)?))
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
