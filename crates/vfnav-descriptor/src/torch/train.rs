//! Triplet training (Eq. 4) on panoramas rendered in furnished training houses, with
//! checkpoints that resume.

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig};
use tch::{Device, Tensor};
use vfnav_floorplan::{Point, RayCaster};
use vfnav_sim::{HouseParams, Image, Photometric, Pose, TRAIN_SEEDS, World, generate_house};

use super::encoders::export_encoders;
use super::net::{EncoderConfig, ImageEncoder, MapEncoder, panoramas_to_tensor, rotate_t, triplet_loss};
use crate::error::{DescriptorError, Result};
use crate::rays::{RAY_FEATURES, RAYS, ray_features};

/// Training knobs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Encoder sizes.
    pub encoder: EncoderConfig,
    /// Panoramas per step.
    pub batch: usize,
    /// Optimizer steps.
    pub steps: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Triplet margin (Eq. 4: 0.5).
    pub margin: f64,
    /// Training houses (from the training seed range).
    pub houses: usize,
    /// First house seed.
    pub first_house: u64,
    /// Seed.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            encoder: EncoderConfig::default(),
            batch: 32,
            steps: 16_000,
            lr: 1e-3,
            margin: 0.5,
            houses: 64,
            first_house: TRAIN_SEEDS.start + 500_000,
            seed: 0,
        }
    }
}

/// A training world and its ray caster and free poses.
struct TrainWorld {
    world: Arc<World>,
    caster: RayCaster,
    free: Vec<Point>,
}

pub(super) fn free_points(world: &World) -> Vec<Point> {
    let b = world.building();
    let s = b.spec();
    (0..s.len())
        .filter(|&k| b.interior()[k])
        .map(|k| {
            let (i, j) = s.cell(k);
            s.center(i, j)
        })
        .filter(|p| world.nav().is_free(*p))
        .collect()
}

/// The learning curve and where a run is.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Steps done.
    pub steps: usize,
    /// (step, mean loss over the last 50 steps).
    pub loss: Vec<(usize, f64)>,
    /// Seconds spent.
    pub seconds: f64,
}

/// Triplet training of both encoders.
pub struct Trainer {
    cfg: TrainConfig,
    pub(super) vs: nn::VarStore,
    image: ImageEncoder,
    map: MapEncoder,
    worlds: Vec<TrainWorld>,
    rng: ChaCha8Rng,
    /// Progress (restored on resume).
    pub progress: Progress,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer").field("cfg", &self.cfg).field("progress", &self.progress).finish()
    }
}

impl Trainer {
    /// A fresh trainer, or one resumed from `ckpt` when it holds a checkpoint. A checkpoint of
    /// other encoder sizes is an error (continuing would overwrite it).
    pub fn resume_or_new(cfg: TrainConfig, ckpt: &Path) -> Result<Self> {
        cfg.encoder.validate()?;
        tch::manual_seed(cfg.seed as i64);
        let vs = nn::VarStore::new(Device::cuda_if_available());
        let image = ImageEncoder::new(&(vs.root() / "image"), &cfg.encoder);
        let map = MapEncoder::new(&(vs.root() / "map"), &cfg.encoder);
        let mut worlds = Vec::new();
        for s in cfg.first_house..cfg.first_house + cfg.houses as u64 {
            let plan = generate_house(&HouseParams::default(), s)?;
            let world = Arc::new(World::furnished(&plan, s)?);
            let caster = RayCaster::new(&plan);
            let free = free_points(&world);
            if !free.is_empty() {
                worlds.push(TrainWorld { world, caster, free });
            }
        }
        let mut t = Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            vs,
            image,
            map,
            worlds,
            progress: Progress::default(),
        };
        let path = ckpt.join("progress.json");
        if let Ok(text) = std::fs::read_to_string(&path) {
            let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| DescriptorError::Model {
                path: path.clone(),
                reason: format!("corrupt checkpoint: {e}"),
            })?;
            let stored = serde_json::from_value::<EncoderConfig>(doc["encoder"].clone()).ok();
            if stored.as_ref() != Some(&t.cfg.encoder) {
                // Going on would overwrite another run's weights with a fresh one.
                return Err(DescriptorError::Model {
                    path: path.clone(),
                    reason: format!(
                        "this checkpoint holds encoders of another configuration ({}); \
                         pass another checkpoint folder or delete this one",
                        stored.map_or_else(|| "unreadable".to_string(), |e| format!("{e:?}"))
                    ),
                });
            }
            t.progress = serde_json::from_value(doc["progress"].clone()).map_err(|e| {
                DescriptorError::Model { path: path.clone(), reason: format!("corrupt checkpoint: {e}") }
            })?;
            t.vs.load(ckpt.join("encoders.ot"))?;
            t.rng =
                ChaCha8Rng::seed_from_u64(t.cfg.seed ^ (t.progress.steps as u64).wrapping_mul(0x9e37_79b9));
        }
        Ok(t)
    }

    /// The variables.
    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    fn random_point(&mut self, w: usize) -> Point {
        let f = &self.worlds[w].free;
        f[self.rng.random_range(0..f.len())]
    }

    /// One training batch: panoramas, positive rotation index, ray features of
    /// [positive, random place, random place, hard place 0.3–2 m away] per sample.
    pub(super) fn batch(&mut self) -> (Tensor, Vec<i64>, Tensor, Vec<i64>) {
        let cfg = self.cfg.encoder.clone();
        let v = cfg.v as usize;
        let mut panos = Vec::with_capacity(self.cfg.batch);
        let mut rot = Vec::with_capacity(self.cfg.batch);
        let mut rand_rot = Vec::with_capacity(self.cfg.batch);
        let mut feats = vec![0.0f32; self.cfg.batch * 4 * RAYS * RAY_FEATURES];
        let mut hits = Vec::new();
        for b in 0..self.cfg.batch {
            let w = self.rng.random_range(0..self.worlds.len());
            let p = self.random_point(w);
            let s = self.rng.random_range(0..v);
            let jitter = self.rng.random_range(-0.3..0.3);
            let yaw = std::f64::consts::TAU * (s as f64 + jitter) / v as f64;
            let mut img = Image::new(cfg.width as usize, cfg.height as usize);
            self.worlds[w].world.renderer().panorama(
                Pose { x: p[0], y: p[1], yaw },
                img.width,
                img.height,
                &mut img,
            );
            Photometric::random(&mut self.rng).apply(&mut img);
            panos.push(img);
            rot.push(s as i64);
            rand_rot.push(((s + self.rng.random_range(1..v)) % v) as i64);
            let w2 = self.rng.random_range(0..self.worlds.len());
            let far = self.random_point(w2);
            let near_far = self.random_point(w);
            // Hard negative: a free point 0.3–2 m away in the same world.
            let mut hard = near_far;
            for _ in 0..40 {
                let q = self.random_point(w);
                let d = vfnav_floorplan::dist(p, q);
                if (0.3..=2.0).contains(&d) {
                    hard = q;
                    break;
                }
            }
            let places = [(w, p), (w2, far), (w, near_far), (w, hard)];
            for (k, (wi, q)) in places.into_iter().enumerate() {
                let off = (b * 4 + k) * RAYS * RAY_FEATURES;
                ray_features(
                    &self.worlds[wi].caster,
                    q,
                    &mut feats[off..off + RAYS * RAY_FEATURES],
                    &mut hits,
                );
            }
        }
        let refs: Vec<&Image> = panos.iter().collect();
        let images = panoramas_to_tensor(&refs);
        let rays =
            Tensor::from_slice(&feats).view([(self.cfg.batch * 4) as i64, RAYS as i64, RAY_FEATURES as i64]);
        (images, rot, rays, rand_rot)
    }

    /// The loss of one batch (for tests and training).
    pub fn loss_of_batch(&self, images: &Tensor, rot: &[i64], rays: &Tensor, rand_rot: &[i64]) -> Tensor {
        let dev = self.vs.device();
        let fi = self.image.forward(&images.to_device(dev));
        let b = rot.len() as i64;
        let m = self.map.forward(&rays.to_device(dev)).view([b, 4, self.cfg.encoder.v, self.cfg.encoder.d]);
        let rotate_each = |x: &Tensor, r: &[i64]| {
            Tensor::stack(
                &(0..b)
                    .map(|k| rotate_t(&x.get(k).unsqueeze(0), r[k as usize]).squeeze_dim(0))
                    .collect::<Vec<_>>(),
                0,
            )
        };
        let pos = rotate_each(&m.select(1, 0), rot);
        let wrong_rot = rotate_each(&m.select(1, 0), rand_rot);
        let wrong_place = rotate_each(&m.select(1, 3), rot);
        let both = rotate_each(&m.select(1, 1), rand_rot);
        let near = rotate_each(&m.select(1, 2), rot);
        let mg = self.cfg.margin;
        (triplet_loss(&fi, &pos, &wrong_rot, mg)
            + triplet_loss(&fi, &pos, &wrong_place, mg)
            + triplet_loss(&fi, &pos, &both, mg)
            + triplet_loss(&fi, &pos, &near, mg))
            / 4.0
    }

    /// Trains to `cfg.steps`, checkpointing into `ckpt` every 100 steps; `on_step(step, loss)`.
    pub fn run(&mut self, ckpt: &Path, on_step: &mut dyn FnMut(usize, f64)) -> Result<()> {
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.lr)?;
        let start = std::time::Instant::now();
        let base = self.progress.seconds;
        let mut window = Vec::new();
        while self.progress.steps < self.cfg.steps {
            let (images, rot, rays, rand_rot) = self.batch();
            let loss = self.loss_of_batch(&images, &rot, &rays, &rand_rot);
            opt.zero_grad();
            loss.backward();
            opt.clip_grad_norm(5.0);
            opt.step();
            let l = loss.double_value(&[]);
            window.push(l);
            self.progress.steps += 1;
            on_step(self.progress.steps, l);
            if window.len() >= 50 {
                let mean = window.iter().sum::<f64>() / window.len() as f64;
                self.progress.loss.push((self.progress.steps, mean));
                window.clear();
            }
            if self.progress.steps.is_multiple_of(100) || self.progress.steps == self.cfg.steps {
                self.progress.seconds = base + start.elapsed().as_secs_f64();
                self.save_checkpoint(ckpt)?;
            }
        }
        Ok(())
    }

    fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir)
            .map_err(|source| DescriptorError::Io { path: dir.to_path_buf(), source })?;
        let tmp = dir.join("encoders.ot.tmp");
        self.vs.save(&tmp)?;
        std::fs::rename(&tmp, dir.join("encoders.ot"))
            .map_err(|source| DescriptorError::Io { path: dir.join("encoders.ot"), source })?;
        let doc =
            serde_json::json!({ "encoder": self.cfg.encoder, "config": self.cfg, "progress": self.progress });
        let path = dir.join("progress.json");
        std::fs::write(&path, doc.to_string()).map_err(|source| DescriptorError::Io { path, source })
    }

    /// Traces both encoders (frozen copies) and writes `image_encoder.pt`, `map_encoder.pt` and
    /// `descriptor.json` (config and `extra`) into `dir`.
    pub fn export(&self, dir: &Path, extra: serde_json::Value) -> Result<()> {
        export_encoders(&self.vs, &self.cfg.encoder, dir, extra)
    }
}
