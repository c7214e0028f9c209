//! The trained layout network at run time (TorchScript).

use std::path::{Path, PathBuf};

use tch::{CModule, Device, Kind, Tensor};
use vfnav_core::Image;

use crate::error::{LayoutError, Result};
use crate::geometry::{BinLikelihood, Boundaries, COLUMNS};
use crate::net::LayoutConfig;
use crate::panorama::network_input;

/// The sidecar of a layout model: `layout.pt` → `layout.json`.
pub fn sidecar(model: &Path) -> PathBuf {
    model.with_extension("json")
}

/// A layout network exported by the trainer.
#[derive(Debug)]
pub struct LayoutModel {
    module: CModule,
    cfg: LayoutConfig,
}

impl LayoutModel {
    /// Loads `model` and its sidecar and runs it once on a blank panorama; errors name the file.
    pub fn load(model: &Path) -> Result<Self> {
        let bad = |path: &Path, reason: String| LayoutError::Model { path: path.to_path_buf(), reason };
        if !model.is_file() {
            return Err(bad(model, "not found (train it with `vfnav train-layout`)".into()));
        }
        let side = sidecar(model);
        let text = std::fs::read_to_string(&side).map_err(|e| bad(&side, format!("cannot read: {e}")))?;
        let doc: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(&side, format!("not JSON: {e}")))?;
        let cfg: LayoutConfig = serde_json::from_value(doc.get("config").cloned().unwrap_or_default())
            .map_err(|e| bad(&side, format!("no layout config: {e}")))?;
        let module = CModule::load_on_device(model, Device::Cpu)
            .map_err(|e| bad(model, format!("not a TorchScript module: {}", first_line(&e.to_string()))))?;
        let m = Self { module, cfg };
        let probe = Image::new(m.cfg.width as usize, m.cfg.height as usize);
        let b = m.predict(&probe).map_err(|e| bad(model, format!("does not run: {e}")))?;
        if b.floor_rad.len() != COLUMNS {
            return Err(bad(model, format!("gives {} columns, expected {COLUMNS}", b.floor_rad.len())));
        }
        Ok(m)
    }

    /// Its sizes.
    pub fn config(&self) -> &LayoutConfig {
        &self.cfg
    }

    /// The boundaries of an equirectangular panorama (any size; resampled).
    pub fn predict(&self, pano: &Image) -> Result<Boundaries> {
        let (w, h) = (self.cfg.width, self.cfg.height);
        let x = Tensor::from_slice(&network_input(pano, w as usize, h as usize))
            .view([1, 3, h, w])
            .to_kind(Kind::Float);
        let out = tch::no_grad(|| self.module.forward_ts(&[x]))?;
        let v: Vec<f32> = Vec::<f32>::try_from(out.flatten(0, -1))?;
        let bins = self.cfg.bins.max(0) as usize;
        if v.len() != 2 * COLUMNS * (1 + bins) {
            return Err(LayoutError::Input {
                what: "network output",
                reason: format!("{} values, expected {}", v.len(), 2 * COLUMNS * (1 + bins)),
            });
        }
        // Channel-major: the two elevations, then the floor's bins, then the ceiling's.
        let likelihood = (bins > 0).then(|| {
            let per_column = |first: usize| -> Vec<f32> {
                let mut out = vec![0.0f32; COLUMNS * bins];
                for b in 0..bins {
                    for c in 0..COLUMNS {
                        out[c * bins + b] = v[(first + b) * COLUMNS + c];
                    }
                }
                out
            };
            BinLikelihood { bins, floor_logp: per_column(2), ceiling_logp: per_column(2 + bins) }
        });
        Ok(Boundaries {
            floor_rad: v[..COLUMNS].to_vec(),
            ceiling_rad: v[COLUMNS..2 * COLUMNS].to_vec(),
            likelihood,
        })
    }
}

/// The first line of a libtorch message (its backtrace follows).
pub fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s)
}

/// What [`PhotoLocalizer::localize_detailed`] finds.
#[derive(Clone, Debug)]
pub struct PhotoFix {
    /// The best poses, at least 0.5 m apart, best first.
    pub poses: Vec<crate::geometry::PoseHypothesis>,
    /// Per interior cell of the plan (in [`crate::PlanRays::points`]' order), the best score over
    /// headings.
    pub scores: Vec<f64>,
    /// The places scored (the prepared plan's rays, shared).
    pub rays: std::sync::Arc<crate::geometry::PlanRays>,
    /// The network's boundaries.
    pub boundaries: crate::geometry::Boundaries,
    /// The distances they mean for the camera (with the ceiling height used), in the column
    /// order matched.
    pub distances: crate::geometry::ColumnDistances,
    /// Whether the panorama's columns were matched clockwise ([`crate::ColumnOrder`]).
    pub clockwise: bool,
}

/// Localizes panoramas in floor plans with a layout network (see the crate docs).
#[derive(Debug)]
pub struct PhotoLocalizer {
    model: LayoutModel,
    cache_dir: Option<PathBuf>,
    params: crate::geometry::MatchParams,
}

impl PhotoLocalizer {
    /// With `model`, caching the plans' rays in `cache_dir`.
    pub fn new(model: LayoutModel, cache_dir: Option<PathBuf>) -> Self {
        Self { model, cache_dir, params: crate::geometry::MatchParams::default() }
    }

    /// With other matching parameters (checked by [`crate::MatchParams::validate`] when localizing).
    pub fn with_params(self, params: crate::geometry::MatchParams) -> Self {
        Self { params, ..self }
    }

    /// The matching parameters.
    pub fn params(&self) -> &crate::geometry::MatchParams {
        &self.params
    }

    /// The network.
    pub fn model(&self) -> &LayoutModel {
        &self.model
    }

    /// `plan` made ready for [`PhotoLocalizer::localize_prepared`]: its rays read from this
    /// localizer's cache folder (or cast and stored there).
    pub fn prepare(&self, plan: &vfnav_floorplan::FloorPlan) -> Result<crate::geometry::PreparedPlan> {
        crate::geometry::PreparedPlan::new(plan, self.cache_dir.as_deref())
    }

    /// The `top` most likely poses of `image` in `plan` (camera height given; the ceiling from
    /// `camera`, else the plan's, else found by matching). Prepares the plan on every call: for
    /// many photos of one plan, [`PhotoLocalizer::prepare`] it once and call
    /// [`PhotoLocalizer::localize_prepared`].
    pub fn localize(
        &self,
        plan: &vfnav_floorplan::FloorPlan,
        image: &Image,
        camera: &crate::geometry::Camera,
        top: usize,
    ) -> Result<Vec<crate::geometry::PoseHypothesis>> {
        Ok(self.localize_detailed(plan, image, camera, top)?.poses)
    }

    /// [`PhotoLocalizer::localize`] with the score of every place and the network's view.
    pub fn localize_detailed(
        &self,
        plan: &vfnav_floorplan::FloorPlan,
        image: &Image,
        camera: &crate::geometry::Camera,
        top: usize,
    ) -> Result<PhotoFix> {
        // Bad input is refused before the plan is prepared.
        self.check(image, camera)?;
        self.localize_detailed_prepared(&self.prepare(plan)?, image, camera, top)
    }

    /// Refuses a camera, matching parameters or a picture that cannot be localized with.
    fn check(&self, image: &Image, camera: &crate::geometry::Camera) -> Result<()> {
        camera.validate()?;
        self.params.validate()?;
        crate::panorama::check_aspect(image.width, image.height)
            .map_err(|reason| LayoutError::Input { what: "panorama", reason })
    }

    /// [`PhotoLocalizer::localize`] in a prepared plan: the network and the match only.
    pub fn localize_prepared(
        &self,
        plan: &crate::geometry::PreparedPlan,
        image: &Image,
        camera: &crate::geometry::Camera,
        top: usize,
    ) -> Result<Vec<crate::geometry::PoseHypothesis>> {
        Ok(self.localize_detailed_prepared(plan, image, camera, top)?.poses)
    }

    /// [`PhotoLocalizer::localize_detailed`] in a prepared plan.
    pub fn localize_detailed_prepared(
        &self,
        plan: &crate::geometry::PreparedPlan,
        image: &Image,
        camera: &crate::geometry::Camera,
        top: usize,
    ) -> Result<PhotoFix> {
        self.check(image, camera)?;
        let (building, rays) = (plan.building(), plan.rays());
        let plan = building.plan();
        let boundaries = self.model.predict(image)?;
        let camera = crate::geometry::Camera { ceiling_m: camera.ceiling_m.or(plan.ceiling_m), ..*camera };
        camera.validate()?;
        if self.params.likelihood && boundaries.likelihood.is_none() {
            return Err(LayoutError::Input {
                what: "layout model",
                reason: "has no likelihood head to match on: train one with `vfnav train-layout --bins N`, or match without --likelihood".into(),
            });
        }
        let (scores, poses, distances, clockwise) =
            crate::geometry::locate_either(building, rays, &boundaries, &camera, top, &self.params);
        Ok(PhotoFix { poses, scores, rays: rays.clone(), boundaries, distances, clockwise })
    }
}
