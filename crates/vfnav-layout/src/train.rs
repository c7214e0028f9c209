//! Training the layout network in the simulator: photo-like renders of furnished training houses
//! with random cameras, materials, lights and camera effects, labelled with the exact per-column
//! layout; L1 loss on the two boundary elevations; resumable checkpoints; validation on unseen
//! houses; TorchScript export.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{CModule, Device, Kind, Tensor, nn, nn::OptimizerConfig};
use vfnav_core::Image;
use vfnav_floorplan::{Building, BuildingParams, Point, RayCaster};
use vfnav_sim::photo::{CameraEffects, column_layout, random_camera, realism, realistic_scene};
use vfnav_sim::{EVAL_SEEDS, HouseParams, Pose, Renderer, TRAIN_SEEDS, World, generate_house};

use crate::error::{LayoutError, Result};
use crate::geometry::COLUMNS;
use crate::model::sidecar;
use crate::net::{LayoutConfig, LayoutNet};
use crate::panorama::network_input;

/// The first of the validation houses (unseen in training; report figures elsewhere).
pub const VALIDATION_HOUSES: u64 = EVAL_SEEDS.start + 600_000;

/// Training knobs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Network sizes.
    pub net: LayoutConfig,
    /// Training houses (from the start of the training seed range).
    pub houses: usize,
    /// Panoramas per step.
    pub batch: usize,
    /// Panoramas per (house, camera, look): a group shares one renderer.
    pub group: usize,
    /// Steps in all.
    pub steps: usize,
    /// Adam's rate.
    pub lr: f64,
    /// Share of panoramas in the scene's own flat look (no realism).
    pub flat_share: f64,
    /// Camera roll and pitch up to this, degrees.
    pub tilt_deg: f32,
    /// Share of panoramas with clutter painted in ([`crate::clutter`]).
    #[serde(default)]
    pub clutter: f64,
    /// Fittings in the photo-like looks (`vfnav_sim::photo::fittings`: skirting boards, hinged
    /// door leaves) and JPEG compression (quality 30–90) in half of the panoramas.
    #[serde(default)]
    pub fittings: bool,
    /// Whether the clutter includes furniture pieces over the floor boundary.
    #[serde(default)]
    pub furniture_clutter: bool,
    /// Weight of the likelihood head's cross-entropy against the elevations' L1 (radians), when
    /// the network has one ([`LayoutConfig::bins`]).
    #[serde(default = "default_bin_weight")]
    pub bin_weight: f64,
    /// Seed.
    pub seed: u64,
    /// Keep the pictures of the samples ([`examples`]).
    #[serde(skip)]
    pub keep_images: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            net: LayoutConfig::default(),
            houses: 48,
            batch: 24,
            group: 4,
            steps: 6000,
            lr: 1e-3,
            flat_share: 0.15,
            tilt_deg: 3.0,
            clutter: 0.0,
            furniture_clutter: true,
            fittings: false,
            bin_weight: default_bin_weight(),
            seed: 0,
            keep_images: false,
        }
    }
}

fn default_bin_weight() -> f64 {
    0.02
}

/// The likelihood head's targets for elevations `y` (`[B, 2, COLUMNS]`, radians): per boundary
/// and column a Gaussian of one bin's width over the `bins` bins of its half of the view
/// (`[B, 2, bins, COLUMNS]`, each summing to 1).
pub fn bin_targets(y: &Tensor, bins: i64) -> Tensor {
    let half_pi = std::f64::consts::FRAC_PI_2;
    let width = half_pi / bins as f64;
    let centre = |lo: f64| Tensor::arange(bins, (Kind::Float, y.device())) * width + (lo + 0.5 * width);
    let centres = Tensor::stack(&[centre(-half_pi), centre(0.0)], 0).view([1, 2, bins, 1]);
    let z = (y.unsqueeze(2) - centres) / width;
    let q = (z.square() * -0.5).exp();
    let total = q.sum_dim_intlist(2, true, Kind::Float).clamp_min(1e-12);
    q / total
}

/// Progress of a run (restored on resume).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Steps done.
    pub steps: usize,
    /// Seconds of training.
    pub seconds: f64,
    /// (step, mean loss over the last 50 steps), radians.
    pub loss: Vec<(usize, f64)>,
    /// (step, validation median floor error, median ceiling error), degrees.
    pub validation: Vec<(usize, f64, f64)>,
}

struct House {
    world: Arc<World>,
    building: Building,
    caster: RayCaster,
    free: Vec<Point>,
}

/// One labelled panorama: the network input and per column (floor, ceiling) elevations.
struct Sample {
    input: Vec<f32>,
    label: Vec<f32>,
    /// The picture (kept for [`examples`] only).
    image: Option<Image>,
}

fn houses(first: u64, count: usize) -> Result<Vec<House>> {
    let mut out = Vec::new();
    for s in first..first + count as u64 {
        let plan = generate_house(&HouseParams::default(), s)?;
        let world = Arc::new(World::furnished(&plan, s)?);
        let building = Building::new(plan.clone(), BuildingParams::default())?;
        let caster = RayCaster::new(&plan);
        let nav = world.nav();
        let spec = building.spec();
        let free: Vec<Point> = (0..spec.nx * spec.ny)
            .filter(|&k| building.interior()[k])
            .map(|k| spec.center(k % spec.nx, k / spec.nx))
            .filter(|&p| nav.is_free(p))
            .collect();
        if !free.is_empty() {
            out.push(House { world, building, caster, free });
        }
    }
    Ok(out)
}

/// `group` labelled panoramas from one house under one random camera and look.
fn render_group(h: &House, cfg: &TrainConfig, rng: &mut ChaCha8Rng, out: &mut Vec<Sample>) {
    let (w, ht) = (cfg.net.width as usize, cfg.net.height as usize);
    let cam = random_camera(rng, 180.0);
    let look: u64 = rng.random();
    let flat = rng.random_bool(cfg.flat_share);
    let mut scene = if flat { h.world.scene().clone() } else { realistic_scene(h.world.scene(), look) };
    let mut look_realism = realism(&h.building, look);
    if cfg.fittings && !flat {
        let (skirting, leaves) = vfnav_sim::photo::fittings(&scene, cam.door_height_m, look);
        look_realism.skirting = skirting;
        scene.furniture.extend(leaves);
    }
    let mut r = Renderer::for_building(&scene, &h.building, cam);
    if !flat {
        r = r.with_realism(look_realism);
    }
    let mut img = Image::new(w, ht);
    let mut hits = Vec::new();
    for _ in 0..cfg.group {
        let p = h.free[rng.random_range(0..h.free.len())];
        let yaw = rng.random_range(0.0..std::f64::consts::TAU);
        r.panorama(Pose { x: p[0], y: p[1], yaw }, w, ht, &mut img);
        let lay = column_layout(&h.caster, p, yaw, COLUMNS, 60.0, &mut hits);
        let level = |c: usize, t: f64| {
            let l = lay[c];
            (
                (-(cam.height_m / l.floor_m).atan() + t) as f32,
                (((cam.wall_height_m - cam.height_m) / l.ceiling_m).atan() + t) as f32,
            )
        };
        let fx = CameraEffects::random(rng, w, cfg.tilt_deg);
        // Drawn only when clutter is on: without it the random stream is the one the committed
        // model was trained on.
        if cfg.clutter > 0.0 && rng.random_bool(cfg.clutter) {
            // Painted before the camera's effects (they act on it too), on the level layout.
            let mut level_label = vec![0.0f32; 2 * COLUMNS];
            for c in 0..COLUMNS {
                (level_label[c], level_label[COLUMNS + c]) = level(c, 0.0);
            }
            crate::clutter::paint(&mut img, &level_label, COLUMNS, cfg.furniture_clutter, rng);
        }
        fx.apply(&mut img, 180.0);
        if cfg.fittings && rng.random_bool(0.5) {
            jpeg_round_trip(&mut img, rng.random_range(30..=90));
        }
        let mut label = vec![0.0f32; 2 * COLUMNS];
        for c in 0..COLUMNS {
            // The tilt moved column 4c's content up by its offset.
            (label[c], label[COLUMNS + c]) = level(c, fx.tilt_at(c * w / COLUMNS, w));
        }
        let image = cfg.keep_images.then(|| img.clone());
        out.push(Sample { input: network_input(&img, w, ht), label, image });
    }
}

/// `img` compressed as a JPEG of `quality` and read back (the blocks and ringing of a real
/// camera's files); left as it was if the encoder fails.
fn jpeg_round_trip(img: &mut Image, quality: u8) {
    let Some(buf) = image::RgbImage::from_raw(img.width as u32, img.height as u32, img.data.clone()) else {
        return;
    };
    let mut bytes = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
    if buf.write_with_encoder(enc).is_err() {
        return;
    }
    if let Ok(back) = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg) {
        let back = back.to_rgb8();
        if back.width() as usize == img.width && back.height() as usize == img.height {
            img.data.copy_from_slice(back.as_raw());
        }
    }
}

/// `n` training panoramas as the trainer makes them (from the first training houses, seeded by
/// `cfg.seed`) with their labels: what the network is trained on, to look at.
pub fn examples(cfg: &TrainConfig, n: usize) -> Result<Vec<(Image, crate::Boundaries)>> {
    let cfg = TrainConfig { keep_images: true, ..cfg.clone() };
    let hs = houses(TRAIN_SEEDS.start, cfg.houses.clamp(1, 4))?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut samples = Vec::new();
    let mut k = 0;
    while samples.len() < n && !hs.is_empty() {
        render_group(&hs[k % hs.len()], &cfg, &mut rng, &mut samples);
        k += 1;
    }
    samples.truncate(n);
    Ok(samples
        .into_iter()
        .filter_map(|s| {
            let b = crate::Boundaries {
                floor_rad: s.label[..COLUMNS].to_vec(),
                ceiling_rad: s.label[COLUMNS..].to_vec(),
                likelihood: None,
            };
            s.image.map(|i| (i, b))
        })
        .collect())
}

/// The trainer's validation panoramas as `cfg` renders them: 4 groups of 4 in each of the 8
/// validation houses, from a fixed seed (so two runs of one configuration see the same ones).
fn validation_samples(cfg: &TrainConfig) -> Result<Vec<Sample>> {
    let mut vrng = ChaCha8Rng::seed_from_u64(0x7a1);
    let mut val = Vec::new();
    for h in &houses(VALIDATION_HOUSES, 8)? {
        for _ in 0..4 {
            render_group(h, &TrainConfig { group: 4, ..cfg.clone() }, &mut vrng, &mut val);
        }
    }
    Ok(val)
}

/// The median boundary errors in degrees (floor, ceiling) of an exported `model` on the
/// trainer's validation panoramas as `cfg` renders them (its looks and options, e.g.
/// `fittings`; the sizes are the model's): what [`Trainer::validate`] reports at the end of
/// a run, for any model on any run's validation set.
pub fn validation_errors(model: &crate::LayoutModel, cfg: &TrainConfig) -> Result<(f64, f64)> {
    let cfg = TrainConfig { net: model.config().clone(), keep_images: true, ..cfg.clone() };
    let (mut floor, mut ceiling) = (Vec::new(), Vec::new());
    for s in validation_samples(&cfg)? {
        let Some(img) = &s.image else { continue };
        let b = model.predict(img)?;
        for c in 0..COLUMNS {
            floor.push(f64::from((b.floor_rad[c] - s.label[c]).abs()).to_degrees());
            ceiling.push(f64::from((b.ceiling_rad[c] - s.label[COLUMNS + c]).abs()).to_degrees());
        }
    }
    Ok((upper_median(floor), upper_median(ceiling)))
}

/// Writes to `model` (TorchScript, with its `.json` sidecar) the network whose boundaries are
/// the mean of those of the runs in the checkpoint folders `members` (each a trainer's
/// `OUT.ckpt`: `layout.ot` and `progress.json`): several runs averaged column by column, which
/// varies less between runs than any one of them (docs/LAYOUT.md). The members must see the
/// same input size and have no likelihood head. Returns the network sizes of the first.
pub fn export_average(members: &[PathBuf], model: &Path) -> Result<LayoutConfig> {
    let bad = |path: &Path, reason: String| LayoutError::Model { path: path.to_path_buf(), reason };
    if members.len() < 2 {
        return Err(bad(model, format!("an average needs 2 or more members, not {}", members.len())));
    }
    let mut nets = Vec::new();
    let mut docs = Vec::new();
    for dir in members {
        let path = dir.join("progress.json");
        let text = std::fs::read_to_string(&path).map_err(|e| bad(&path, format!("cannot read: {e}")))?;
        let doc: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(&path, format!("corrupt checkpoint: {e}")))?;
        let net_cfg: LayoutConfig = serde_json::from_value(doc["config"]["net"].clone())
            .map_err(|e| bad(&path, format!("no network sizes: {e}")))?;
        if let Some((first, _, _)) = nets.first() {
            let first: &LayoutConfig = first;
            if (net_cfg.width, net_cfg.height) != (first.width, first.height) {
                return Err(bad(&path, "sees another input size than the first member".into()));
            }
        }
        if net_cfg.bins > 0 {
            return Err(bad(&path, "has a likelihood head, which an average does not carry".into()));
        }
        let mut vs = nn::VarStore::new(Device::Cpu);
        let net = LayoutNet::new(&(vs.root() / "layout"), &net_cfg);
        vs.load(dir.join("layout.ot"))?;
        vs.freeze();
        docs.push(serde_json::json!({ "checkpoint": dir, "config": doc["config"], "steps": doc["progress"]["steps"] }));
        nets.push((net_cfg, vs, net));
    }
    let cfg = nets[0].0.clone();
    let x = Tensor::zeros([1, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu));
    let n = nets.len() as f64;
    let mut f = |inputs: &[Tensor]| {
        let sum = nets.iter().map(|(_, _, net)| net.forward(&inputs[0])).reduce(|a, b| a + b);
        vec![sum.map_or_else(|| inputs[0].zeros_like(), |s| s / n)]
    };
    let traced = CModule::create_by_tracing("LayoutAverage", "forward", std::slice::from_ref(&x), &mut f)?;
    if let Some(dir) = model.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| LayoutError::Io { path: dir.to_path_buf(), source })?;
    }
    traced.save(model)?;
    let doc = serde_json::json!({ "config": cfg, "average_of": docs });
    let side = sidecar(model);
    std::fs::write(&side, serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n")
        .map_err(|source| LayoutError::Io { path: side, source })?;
    Ok(cfg)
}

/// The value at the middle of `v` sorted (the upper one of an even count; NaN when empty): the
/// validation's median.
fn upper_median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn to_tensors(samples: &[Sample], cfg: &LayoutConfig) -> (Tensor, Tensor) {
    let n = samples.len() as i64;
    let x: Vec<f32> = samples.iter().flat_map(|s| s.input.iter().copied()).collect();
    let y: Vec<f32> = samples.iter().flat_map(|s| s.label.iter().copied()).collect();
    (
        Tensor::from_slice(&x).view([n, 3, cfg.height, cfg.width]),
        Tensor::from_slice(&y).view([n, 2, COLUMNS as i64]),
    )
}

/// The trainer (see the module docs).
pub struct Trainer {
    cfg: TrainConfig,
    vs: nn::VarStore,
    net: LayoutNet,
    train: Vec<House>,
    val: Vec<Sample>,
    rng: ChaCha8Rng,
    /// Progress (restored on resume).
    pub progress: Progress,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer").field("progress", &self.progress.steps).finish()
    }
}

impl Trainer {
    /// A fresh trainer, or one resumed from `ckpt` when it holds a checkpoint of the same network
    /// sizes (another configuration is refused, never overwritten).
    pub fn resume_or_new(cfg: TrainConfig, ckpt: &Path) -> Result<Self> {
        tch::manual_seed(cfg.seed as i64);
        let vs = nn::VarStore::new(Device::cuda_if_available());
        let net = LayoutNet::new(&(vs.root() / "layout"), &cfg.net);
        let train = houses(TRAIN_SEEDS.start, cfg.houses)?;
        let val = validation_samples(&cfg)?;
        let mut t = Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            vs,
            net,
            train,
            val,
            progress: Progress::default(),
        };
        let path = ckpt.join("progress.json");
        if let Ok(text) = std::fs::read_to_string(&path) {
            let bad = |reason: String| LayoutError::Model { path: path.clone(), reason };
            let doc: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| bad(format!("corrupt checkpoint: {e}")))?;
            let stored: Option<LayoutConfig> = serde_json::from_value(doc["config"]["net"].clone()).ok();
            if stored.as_ref() != Some(&t.cfg.net) {
                return Err(bad("this checkpoint holds a network of other sizes; pass another checkpoint folder or delete this one".into()));
            }
            t.progress = serde_json::from_value(doc["progress"].clone())
                .map_err(|e| bad(format!("corrupt checkpoint: {e}")))?;
            t.vs.load(ckpt.join("layout.ot"))?;
            t.rng =
                ChaCha8Rng::seed_from_u64(t.cfg.seed ^ (t.progress.steps as u64).wrapping_mul(0x9e37_79b9));
        }
        Ok(t)
    }

    /// Starts a fresh run from the weights of another run's checkpoint (`layout.ot`): every
    /// variable of the same name and shape is copied (a network without the context blocks fits
    /// one with them, which start as the identity). Returns the variables left as initialized;
    /// refuses a file that shares none, and a run that has already begun.
    pub fn init_from(&mut self, weights: &Path) -> Result<Vec<String>> {
        let bad = |reason: String| LayoutError::Model { path: weights.to_path_buf(), reason };
        if self.progress.steps > 0 {
            return Err(bad(format!(
                "this run has already trained {} steps; --init-from only starts a new one",
                self.progress.steps
            )));
        }
        let all = self.vs.variables().len();
        let missing = self.vs.load_partial(weights)?;
        if missing.len() == all {
            return Err(bad("holds none of the layout network's variables".into()));
        }
        Ok(missing)
    }

    /// The validation figures now: median absolute floor and ceiling errors, degrees.
    pub fn validate(&self) -> (f64, f64) {
        let (x, y) = to_tensors(&self.val, &self.cfg.net);
        let dev = self.vs.device();
        let p = tch::no_grad(|| self.net.forward(&x.to_device(dev))).to_device(Device::Cpu);
        let err = (p - y).abs().to_kind(Kind::Double) * (180.0 / std::f64::consts::PI);
        let med = |t: Tensor| upper_median(Vec::<f64>::try_from(t.flatten(0, -1)).unwrap_or_default());
        (med(err.select(1, 0)), med(err.select(1, 1)))
    }

    /// Trains to `cfg.steps` (or until `deadline`), checkpointing into `ckpt` every 50 steps;
    /// `on_step(step, loss)`.
    pub fn run(
        &mut self,
        ckpt: &Path,
        deadline: Option<std::time::Instant>,
        on_step: &mut dyn FnMut(usize, f64),
    ) -> Result<()> {
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.lr)?;
        let start = std::time::Instant::now();
        let base = self.progress.seconds;
        let mut window = Vec::new();
        while self.progress.steps < self.cfg.steps && deadline.is_none_or(|d| std::time::Instant::now() < d) {
            // Cosine decay of the rate over the run.
            let frac = self.progress.steps as f64 / self.cfg.steps.max(1) as f64;
            opt.set_lr(self.cfg.lr * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * frac).cos())));
            let mut samples = Vec::with_capacity(self.cfg.batch);
            while samples.len() < self.cfg.batch {
                let h = self.rng.random_range(0..self.train.len());
                render_group(&self.train[h], &self.cfg, &mut self.rng, &mut samples);
            }
            samples.truncate(self.cfg.batch);
            let (x, y) = to_tensors(&samples, &self.cfg.net);
            let dev = self.vs.device();
            let y = y.to_device(dev);
            let (p, logits) = self.net.forward_with_bins(&x.to_device(dev));
            let l1 = (p - &y).abs().mean(Kind::Float);
            let mut loss = l1.shallow_clone();
            if let Some(l) = logits {
                let q = bin_targets(&y, self.cfg.net.bins);
                let ce = -(q * l.log_softmax(2, Kind::Float))
                    .sum_dim_intlist(2, false, Kind::Float)
                    .mean(Kind::Float);
                loss += ce * self.cfg.bin_weight;
            }
            opt.zero_grad();
            loss.backward();
            opt.clip_grad_norm(5.0);
            opt.step();
            // The boundaries' error (the likelihood head's cross-entropy is not in it).
            let l = l1.double_value(&[]);
            window.push(l);
            self.progress.steps += 1;
            on_step(self.progress.steps, l);
            if window.len() >= 50 {
                self.progress
                    .loss
                    .push((self.progress.steps, window.iter().sum::<f64>() / window.len() as f64));
                window.clear();
            }
            if self.progress.steps.is_multiple_of(250) {
                let (f, c) = self.validate();
                self.progress.validation.push((self.progress.steps, f, c));
            }
            if self.progress.steps.is_multiple_of(50) || self.progress.steps == self.cfg.steps {
                self.progress.seconds = base + start.elapsed().as_secs_f64();
                self.save_checkpoint(ckpt)?;
            }
        }
        self.progress.seconds = base + start.elapsed().as_secs_f64();
        self.save_checkpoint(ckpt)
    }

    fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|source| LayoutError::Io { path: dir.to_path_buf(), source })?;
        let tmp = dir.join("layout.ot.tmp");
        self.vs.save(&tmp)?;
        std::fs::rename(&tmp, dir.join("layout.ot"))
            .map_err(|source| LayoutError::Io { path: dir.join("layout.ot"), source })?;
        let doc = serde_json::json!({ "config": self.cfg, "progress": self.progress });
        let path = dir.join("progress.json");
        std::fs::write(&path, doc.to_string()).map_err(|source| LayoutError::Io { path, source })
    }

    /// Traces the network (a frozen copy) into `model` (TorchScript) with its sidecar: the
    /// configuration, the progress and `extra`.
    pub fn export(&mut self, model: &Path, extra: serde_json::Value) -> Result<()> {
        self.vs.freeze();
        let x = Tensor::zeros([1, 3, self.cfg.net.height, self.cfg.net.width], (Kind::Float, Device::Cpu));
        let net = &self.net;
        let mut f = |inputs: &[Tensor]| vec![net.forward_export(&inputs[0])];
        let traced = CModule::create_by_tracing("LayoutNet", "forward", std::slice::from_ref(&x), &mut f)?;
        if let Some(dir) = model.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|source| LayoutError::Io { path: dir.to_path_buf(), source })?;
        }
        traced.save(model)?;
        self.vs.unfreeze();
        let doc = serde_json::json!({
            "config": self.cfg.net,
            "train": self.cfg,
            "steps": self.progress.steps,
            "train_seconds": self.progress.seconds,
            "validation": self.progress.validation,
            "extra": extra,
        });
        let side = sidecar(model);
        std::fs::write(&side, serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n")
            .map_err(|source| LayoutError::Io { path: side, source })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jpeg_round_trip_keeps_the_picture_but_not_to_the_byte() {
        let mut img = Image::new(64, 32);
        for (i, x) in img.data.iter_mut().enumerate() {
            // Smooth bands with a fine checker on top: blocks and ringing change it.
            *x = ((i / 3 % 64) as u8).wrapping_mul(3).wrapping_add(if (i / 3 / 64 + i / 3) % 2 == 0 {
                40
            } else {
                0
            });
        }
        let before = img.clone();
        jpeg_round_trip(&mut img, 30);
        assert_eq!((img.width, img.height, img.data.len()), (64, 32, 64 * 32 * 3));
        assert_ne!(img, before);
        let mean_diff =
            img.data.iter().zip(&before.data).map(|(a, b)| (*a as f64 - *b as f64).abs()).sum::<f64>()
                / img.data.len() as f64;
        assert!(mean_diff < 40.0, "{mean_diff}");
    }

    #[test]
    fn the_likelihood_targets_sum_to_one_and_peak_at_the_labels_bin() {
        let bins = 32;
        let width = std::f64::consts::FRAC_PI_2 / bins as f64;
        // Floor and ceiling elevations of one panorama's 3 columns (radians).
        let floor = [-1.2f32, -0.4, -0.05];
        let ceiling = [0.3f32, 0.9, 1.5];
        let y = Tensor::from_slice(&[floor, ceiling].concat()).view([1, 2, 3]);
        let q = bin_targets(&y, bins);
        assert_eq!(q.size(), [1, 2, bins, 3]);
        let sums =
            Vec::<f32>::try_from(q.sum_dim_intlist(2, false, Kind::Float).flatten(0, -1)).unwrap_or_default();
        assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5), "{sums:?}");
        let peak = Vec::<i64>::try_from(q.argmax(2, false).flatten(0, -1)).unwrap_or_default();
        for (k, e) in floor.iter().chain(&ceiling).enumerate() {
            let lo = if k < 3 { -std::f64::consts::FRAC_PI_2 } else { 0.0 };
            assert_eq!(peak[k], ((*e as f64 - lo) / width) as i64, "{k}: {e}");
        }
    }
}
