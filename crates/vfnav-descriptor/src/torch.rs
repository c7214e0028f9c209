//! The encoders (tch): the image branch over panoramas and the map branch over ray features, both
//! rotation-equivariant by construction (circular padding along azimuth, total stride of one
//! segment); triplet training (Eq. 4) on panoramas rendered in furnished training houses; and the
//! TorchScript models used at run time, with the map-descriptor cache.

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig};
use tch::{CModule, Device, Kind, Tensor};
use vfnav_floorplan::{Building, Point, RayCaster};
use vfnav_sim::{HouseParams, Image, Photometric, Pose, TRAIN_SEEDS, World, generate_house};

use crate::cache;
use crate::descriptor::{Descriptor, MapDescriptors, sample_cells};
use crate::error::{DescriptorError, Result};
use crate::rays::{RAY_FEATURES, RAYS, ray_features};

/// Sizes of both encoders.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncoderConfig {
    /// Segments V.
    pub v: i64,
    /// Descriptor width D.
    pub d: i64,
    /// Panorama width: V times the image branch's total stride (see
    /// [`EncoderConfig::image_stride`]).
    pub width: i64,
    /// Panorama height.
    pub height: i64,
    /// Channels of the image branch's strided convolutions (the plain branch; unused when
    /// `image_resnet` is set).
    pub image_channels: Vec<i64>,
    /// Channels of the map branch's circular 1D convolutions (after the first, each stride 2).
    pub map_channels: Vec<i64>,
    /// A ResNet image branch instead of the plain one (the paper's ResNet-50:
    /// [`EncoderConfig::resnet50`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_resnet: Option<ResNetConfig>,
}

/// A ResNet image branch (He et al. 2016) with circular padding along azimuth and GroupNorm in
/// place of BatchNorm (small batches; habitat's DD-PPO ResNets do the same).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResNetConfig {
    /// Stem channels: a 7×7 stride-2 convolution, then a 3×3 stride-2 max-pool.
    pub stem: i64,
    /// Residual blocks per stage; the first block of every stage after the first has stride 2.
    pub blocks: Vec<i64>,
    /// Base width per stage (a bottleneck block outputs 4× its base width).
    pub widths: Vec<i64>,
    /// Bottleneck blocks (1×1, 3×3, 1×1: ResNet-50) or basic blocks (3×3, 3×3: ResNet-18).
    pub bottleneck: bool,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            v: 16,
            d: 128,
            width: 256,
            height: 64,
            image_channels: vec![32, 64, 96, 128],
            map_channels: vec![64, 128, 128],
            image_resnet: Some(ResNetConfig::slim()),
        }
    }
}

impl ResNetConfig {
    /// The CPU-sized default: a 16-channel stem, then one basic block per stage at widths 32,
    /// 64, 128 (half of ResNet-18's first three widths; 304,784 parameters in the trunk). Total
    /// stride 16, so 256-pixel panoramas give one column per segment.
    pub fn small() -> Self {
        Self { stem: 16, blocks: vec![1, 1, 1], widths: vec![32, 64, 128], bottleneck: false }
    }

    /// The committed default: [`ResNetConfig::small`] at half its
    /// stage widths (16, 32, 64; the same 16-channel stem; 79,312 parameters in the trunk, the
    /// first stage without a skip projection). About half the small ResNet's time per panorama.
    pub fn slim() -> Self {
        Self { widths: vec![16, 32, 64], ..Self::small() }
    }
}

impl EncoderConfig {
    /// A tiny configuration for tests.
    pub fn tiny() -> Self {
        Self {
            v: 16,
            d: 8,
            width: 64,
            height: 16,
            image_channels: vec![4, 8],
            map_channels: vec![8, 8, 8],
            image_resnet: None,
        }
    }

    /// The first committed models' image branch: four strided 3×3 convolutions with GroupNorm
    /// (channels 32, 64, 96, 128), no residual connections.
    pub fn plain() -> Self {
        Self { image_resnet: None, ..Self::default() }
    }

    /// A cheap image branch: three strided 3×3 convolutions with GroupNorm (channels 32, 64,
    /// 128) over 128 × 32 panoramas (total stride 8: 16 columns, one per segment); about a
    /// quarter of the small ResNet's cost per panorama, with worse single-panorama matching
    /// (docs/DESCRIPTORS.md).
    pub fn compact() -> Self {
        Self { width: 128, height: 32, image_channels: vec![32, 64, 128], ..Self::plain() }
    }

    /// [`ResNetConfig::slim`] at twice its stage widths over the same 256 × 64 panoramas: better
    /// single-panorama matching, about twice the time per panorama (docs/BENCHMARKS.md).
    pub fn small() -> Self {
        Self { image_resnet: Some(ResNetConfig::small()), ..Self::default() }
    }

    /// The paper's image branch: ResNet-50 (bottleneck blocks 3, 4, 6, 3; widths 64 … 512;
    /// 2,048 channels out) over 512 × 128 panoramas (total stride 32: 16 columns, one per
    /// segment), D 128. About 23.8 M parameters in the image branch; it does not train on a
    /// 2-core CPU in any useful time, so it is here for users with a GPU.
    pub fn resnet50() -> Self {
        Self {
            width: 512,
            height: 128,
            image_resnet: Some(ResNetConfig {
                stem: 64,
                blocks: vec![3, 4, 6, 3],
                widths: vec![64, 128, 256, 512],
                bottleneck: true,
            }),
            ..Self::default()
        }
    }

    /// The image branch's total stride along azimuth: 2 per plain convolution; for a ResNet 4
    /// (stem and pool) times 2 per stage after the first.
    pub fn image_stride(&self) -> i64 {
        match &self.image_resnet {
            None => 1 << self.image_channels.len(),
            Some(r) => 4 << r.blocks.len().saturating_sub(1),
        }
    }

    /// Checks that the sizes fit together: V segments, a panorama width of V times the image
    /// stride, stages and widths of equal length.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| Err(DescriptorError::Config { reason });
        if self.v < 1 || self.d < 1 || self.height < 1 {
            return bad(format!("v {}, d {}, height {} must be ≥ 1", self.v, self.d, self.height));
        }
        if self.width != self.v * self.image_stride() {
            return bad(format!(
                "panorama width {} must be V ({}) times the image branch's stride ({})",
                self.width,
                self.v,
                self.image_stride()
            ));
        }
        if let Some(r) = &self.image_resnet
            && (r.blocks.is_empty() || r.blocks.len() != r.widths.len() || r.blocks.iter().any(|&b| b < 1))
        {
            return bad(format!(
                "ResNet blocks {:?} and widths {:?} must pair up, ≥ 1 each",
                r.blocks, r.widths
            ));
        }
        Ok(())
    }
}

/// Circular padding along the last axis (azimuth), zeros along the one before.
fn pad_circular_w(x: &Tensor, w: i64, h: i64) -> Tensor {
    let x = x.pad([w, w, 0, 0], "circular", None);
    if h > 0 { x.constant_pad_nd([0, 0, h, h]) } else { x }
}

/// A convolution with its GroupNorm and the circular padding it needs.
#[derive(Debug)]
struct ConvGn {
    conv: nn::Conv2D,
    gn: nn::GroupNorm,
    pad: i64,
}

impl ConvGn {
    fn new(p: &nn::Path<'_>, cin: i64, cout: i64, kernel: i64, stride: i64) -> Self {
        let conv = nn::conv2d(
            p / "conv",
            cin,
            cout,
            kernel,
            nn::ConvConfig { stride, bias: false, ..Default::default() },
        );
        // GroupNorm with groups of 4 channels at most 32 groups (as habitat's ResNets).
        let gn = nn::group_norm(p / "gn", (cout / 4).clamp(1, 32), cout, Default::default());
        Self { conv, gn, pad: kernel / 2 }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let x = if self.pad > 0 { pad_circular_w(x, self.pad, self.pad) } else { x.shallow_clone() };
        x.apply(&self.conv).apply(&self.gn)
    }
}

/// A residual block: basic (3×3, 3×3) or bottleneck (1×1, 3×3, 1×1), the stride on the 3×3,
/// a 1×1 projection on the skip path where the shape changes.
#[derive(Debug)]
struct Block {
    convs: Vec<ConvGn>,
    skip: Option<ConvGn>,
}

impl Block {
    fn new(p: &nn::Path<'_>, cin: i64, width: i64, stride: i64, bottleneck: bool) -> (Self, i64) {
        let (convs, cout) = if bottleneck {
            let cout = 4 * width;
            (
                vec![
                    ConvGn::new(&(p / "a"), cin, width, 1, 1),
                    ConvGn::new(&(p / "b"), width, width, 3, stride),
                    ConvGn::new(&(p / "c"), width, cout, 1, 1),
                ],
                cout,
            )
        } else {
            (
                vec![
                    ConvGn::new(&(p / "a"), cin, width, 3, stride),
                    ConvGn::new(&(p / "b"), width, width, 3, 1),
                ],
                width,
            )
        };
        let skip = (stride != 1 || cin != cout).then(|| ConvGn::new(&(p / "skip"), cin, cout, 1, stride));
        (Self { convs, skip }, cout)
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let mut y = x.shallow_clone();
        let last = self.convs.len() - 1;
        for (k, c) in self.convs.iter().enumerate() {
            y = c.forward(&y);
            if k < last {
                y = y.relu();
            }
        }
        let s = self.skip.as_ref().map_or_else(|| x.shallow_clone(), |c| c.forward(x));
        (y + s).relu()
    }
}

/// The image branch's body.
#[derive(Debug)]
enum ImageBody {
    /// Strided 3×3 convolutions with GroupNorm.
    Plain(Vec<(nn::Conv2D, nn::GroupNorm)>),
    /// Stem, max-pool, residual stages.
    ResNet { stem: Box<ConvGn>, blocks: Vec<Block> },
}

/// The image branch: a CNN with circular padding along azimuth (plain strided convolutions, or
/// a ResNet: [`ResNetConfig`]), squeezed vertically by a mean, a 1×1 projection to D:
/// `[B, 3, H, W]` (0–255) → `[B, V, D]`.
#[derive(Debug)]
pub struct ImageEncoder {
    body: ImageBody,
    proj: nn::Conv1D,
    cfg: EncoderConfig,
}

impl ImageEncoder {
    /// Creates the variables under `p`.
    pub fn new(p: &nn::Path<'_>, cfg: &EncoderConfig) -> Self {
        let (body, cin) = match &cfg.image_resnet {
            None => {
                let mut convs = Vec::new();
                let mut cin = 3;
                for (k, &c) in cfg.image_channels.iter().enumerate() {
                    let conv = nn::conv2d(
                        p / format!("conv{k}"),
                        cin,
                        c,
                        3,
                        nn::ConvConfig { stride: 2, bias: false, ..Default::default() },
                    );
                    let gn = nn::group_norm(p / format!("gn{k}"), (c / 4).max(1), c, Default::default());
                    convs.push((conv, gn));
                    cin = c;
                }
                (ImageBody::Plain(convs), cin)
            }
            Some(r) => {
                let stem = ConvGn::new(&(p / "stem"), 3, r.stem, 7, 2);
                let mut cin = r.stem;
                let mut blocks = Vec::new();
                for (stage, (&n, &w)) in r.blocks.iter().zip(&r.widths).enumerate() {
                    for b in 0..n {
                        let stride = if stage > 0 && b == 0 { 2 } else { 1 };
                        let (block, cout) = Block::new(
                            &(p / format!("layer{stage}") / format!("{b}")),
                            cin,
                            w,
                            stride,
                            r.bottleneck,
                        );
                        blocks.push(block);
                        cin = cout;
                    }
                }
                (ImageBody::ResNet { stem: Box::new(stem), blocks }, cin)
            }
        };
        let proj = nn::conv1d(p / "proj", cin, cfg.d, 1, Default::default());
        Self { body, proj, cfg: cfg.clone() }
    }

    /// Descriptors `[B, V, D]` of panoramas `[B, 3, H, W]`.
    pub fn forward(&self, images: &Tensor) -> Tensor {
        let mut x = images / 255.0 - 0.5;
        match &self.body {
            ImageBody::Plain(convs) => {
                for (conv, gn) in convs {
                    x = pad_circular_w(&x, 1, 1).apply(conv).apply(gn).relu();
                }
            }
            ImageBody::ResNet { stem, blocks } => {
                // After the ReLU every value is ≥ 0, so zero padding along the height cannot win
                // the max.
                x = stem.forward(&x).relu();
                // In channels-last memory (the same values): libtorch's CPU max-pool is about 8×
                // faster there at batch 1 (0.06 against 0.52 ms on 16 × 34 × 130), the copies
                // cost less than the difference (docs/BENCHMARKS.md).
                let padded =
                    pad_circular_w(&x, 1, 1).permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2]);
                x = padded.max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], false).contiguous();
                for b in blocks {
                    x = b.forward(&x);
                }
            }
        }
        let x = x.mean_dim(2, false, Kind::Float);
        let x = x.apply(&self.proj);
        // [B, D, W'] → average to V segments → [B, V, D].
        let w = x.size()[2];
        let x = if w != self.cfg.v { x.adaptive_avg_pool1d(self.cfg.v) } else { x };
        x.permute([0, 2, 1]).contiguous()
    }
}

/// The map branch: circular 1D convolutions over the rays, stride 2 after the first, a 1×1
/// projection: `[B, RAYS, F]` → `[B, V, D]`.
#[derive(Debug)]
pub struct MapEncoder {
    convs: Vec<nn::Conv1D>,
    proj: nn::Conv1D,
    cfg: EncoderConfig,
}

impl MapEncoder {
    /// Creates the variables under `p`.
    pub fn new(p: &nn::Path<'_>, cfg: &EncoderConfig) -> Self {
        let mut convs = Vec::new();
        let mut cin = RAY_FEATURES as i64;
        for (k, &c) in cfg.map_channels.iter().enumerate() {
            let (kernel, stride) = if k == 0 { (5, 1) } else { (3, 2) };
            convs.push(nn::conv1d(
                p / format!("conv{k}"),
                cin,
                c,
                kernel,
                nn::ConvConfig { stride, ..Default::default() },
            ));
            cin = c;
        }
        let proj = nn::conv1d(p / "proj", cin, cfg.d, 1, Default::default());
        Self { convs, proj, cfg: cfg.clone() }
    }

    /// Descriptors `[B, V, D]` of ray features `[B, RAYS, F]`.
    pub fn forward(&self, rays: &Tensor) -> Tensor {
        let mut x = rays.permute([0, 2, 1]);
        for (k, conv) in self.convs.iter().enumerate() {
            let pad = if k == 0 { 2 } else { 1 };
            x = x.pad([pad, pad], "circular", None).apply(conv).relu();
        }
        let x = x.apply(&self.proj);
        let w = x.size()[2];
        let x = if w != self.cfg.v { x.adaptive_avg_pool1d(self.cfg.v) } else { x };
        x.permute([0, 2, 1]).contiguous()
    }
}

/// Eq. 2 on batches `[B, V, D]` → `[B]`.
pub fn similarity_t(a: &Tensor, b: &Tensor) -> Tensor {
    let na = a / (a.norm_scalaropt_dim(2.0, [2], true) + 1e-8);
    let nb = b / (b.norm_scalaropt_dim(2.0, [2], true) + 1e-8);
    (na * nb).sum_dim_intlist(2, false, Kind::Float).mean_dim(1, false, Kind::Float) * 0.5 + 0.5
}

/// Eq. 3 on a batch `[B, V, D]`: segment k of the result is segment (k + s) mod V.
pub fn rotate_t(f: &Tensor, s: i64) -> Tensor {
    f.roll([-s], [1])
}

/// Eq. 4: `2 · max(S(F_I, F⁻) − S(F_I, F⁺) + margin, 0)`, mean over the batch.
pub fn triplet_loss(image: &Tensor, positive: &Tensor, negative: &Tensor, margin: f64) -> Tensor {
    ((similarity_t(image, negative) - similarity_t(image, positive) + margin).clamp_min(0.0) * 2.0)
        .mean(Kind::Float)
}

/// Converts panoramas to `[B, 3, H, W]` floats 0–255.
pub fn panoramas_to_tensor(images: &[&Image]) -> Tensor {
    let (w, h) = (images[0].width as i64, images[0].height as i64);
    let mut data = Vec::with_capacity(images.len() * images[0].data.len());
    for img in images {
        data.extend_from_slice(&img.data);
    }
    Tensor::from_slice(&data).view([images.len() as i64, h, w, 3]).permute([0, 3, 1, 2]).to_kind(Kind::Float)
}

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

fn free_points(world: &World) -> Vec<Point> {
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
    vs: nn::VarStore,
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
    fn batch(&mut self) -> (Tensor, Vec<i64>, Tensor, Vec<i64>) {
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

/// Traces both encoders of `vs` into `dir`.
pub fn export_encoders(
    vs: &nn::VarStore,
    cfg: &EncoderConfig,
    dir: &Path,
    extra: serde_json::Value,
) -> Result<()> {
    cfg.validate()?;
    std::fs::create_dir_all(dir).map_err(|source| DescriptorError::Io { path: dir.to_path_buf(), source })?;
    let mut frozen = nn::VarStore::new(Device::Cpu);
    let image = ImageEncoder::new(&(frozen.root() / "image"), cfg);
    let map = MapEncoder::new(&(frozen.root() / "map"), cfg);
    frozen.copy(vs)?;
    frozen.freeze();
    let x = Tensor::rand([1, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
    let mut f = |t: &[Tensor]| vec![image.forward(&t[0])];
    CModule::create_by_tracing("VfnavImageEncoder", "forward", &[x], &mut f)?
        .save(dir.join("image_encoder.pt"))?;
    let r = Tensor::rand([2, RAYS as i64, RAY_FEATURES as i64], (Kind::Float, Device::Cpu));
    let mut g = |t: &[Tensor]| vec![map.forward(&t[0])];
    CModule::create_by_tracing("VfnavMapEncoder", "forward", &[r], &mut g)?
        .save(dir.join("map_encoder.pt"))?;
    let doc =
        serde_json::json!({ "encoder": cfg, "rays": RAYS, "ray_features": RAY_FEATURES, "training": extra });
    let path = dir.join("descriptor.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap_or_default())
        .map_err(|source| DescriptorError::Io { path, source })
}

/// The TorchScript encoders at run time.
#[derive(Debug)]
pub struct Encoders {
    image: CModule,
    map: CModule,
    cfg: EncoderConfig,
    model_hash: u64,
}

fn load_module(path: &Path) -> Result<CModule> {
    if !path.is_file() {
        return Err(DescriptorError::Model {
            path: path.to_path_buf(),
            reason: "not found (run `cargo xtask fixtures`)".into(),
        });
    }
    CModule::load_on_device(path, Device::Cpu).map_err(|e| DescriptorError::Model {
        path: path.to_path_buf(),
        reason: format!("not a TorchScript module: {e}"),
    })
}

impl Encoders {
    /// Loads `image_encoder.pt`, `map_encoder.pt` and `descriptor.json` from `dir`, and checks
    /// that both run and give `[V, D]` outputs. Errors name the file.
    pub fn load(dir: &Path) -> Result<Self> {
        let side = dir.join("descriptor.json");
        let text = std::fs::read_to_string(&side).map_err(|e| DescriptorError::Model {
            path: side.clone(),
            reason: format!("cannot read: {e}"),
        })?;
        let doc: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| DescriptorError::Model { path: side.clone(), reason: e.to_string() })?;
        let cfg: EncoderConfig = serde_json::from_value(doc["encoder"].clone()).map_err(|e| {
            DescriptorError::Model { path: side.clone(), reason: format!("no encoder config: {e}") }
        })?;
        let (ip, mp) = (dir.join("image_encoder.pt"), dir.join("map_encoder.pt"));
        let image = load_module(&ip)?;
        let map = load_module(&mp)?;
        // Map descriptors depend on the map encoder alone: a re-exported image encoder keeps the
        // cache.
        let bytes = std::fs::read(&mp).map_err(|source| DescriptorError::Io { path: mp.clone(), source })?;
        let enc = Self { image, map, cfg, model_hash: cache::hash_bytes(&bytes) };
        let probe = Image::new(enc.cfg.width as usize, enc.cfg.height as usize);
        enc.describe(&probe)
            .map_err(|e| DescriptorError::Model { path: ip.clone(), reason: format!("does not run: {e}") })?;
        Ok(enc)
    }

    /// The sizes.
    pub fn config(&self) -> &EncoderConfig {
        &self.cfg
    }

    /// The image descriptor of a panorama (its size must match the model).
    pub fn describe(&self, pano: &Image) -> Result<Descriptor> {
        let x = self.panorama_input(pano)?;
        let out = self.describe_batch(&x)?;
        self.descriptor_of_row(&out)
    }

    /// The image encoder's input for one panorama (`[1, 3, H, W]`), its size checked: one row of
    /// a batch for [`Encoders::describe_batch`].
    pub fn panorama_input(&self, pano: &Image) -> Result<Tensor> {
        if pano.width as i64 != self.cfg.width || pano.height as i64 != self.cfg.height {
            return Err(DescriptorError::Shape {
                what: "panorama",
                expected: format!("{} x {}", self.cfg.width, self.cfg.height),
                got: pano.width * pano.height,
            });
        }
        Ok(panoramas_to_tensor(&[pano]))
    }

    /// The image encoder on a batch of inputs (`[B, 3, H, W]`) → `[B, V, D]`. A row's output
    /// depends on the batch's size, not on the other rows (measured: the same bits in any
    /// position among any others, 1e-6 apart between sizes).
    pub fn describe_batch(&self, x: &Tensor) -> Result<Tensor> {
        Ok(tch::no_grad(|| self.image.forward_ts(&[x]))?)
    }

    /// The descriptor of one output row (`[1, V, D]` or `[V, D]`) of [`Encoders::describe_batch`].
    pub fn descriptor_of_row(&self, row: &Tensor) -> Result<Descriptor> {
        let data = Vec::<f32>::try_from(row.flatten(0, -1))?;
        Descriptor::new(self.cfg.v as usize, self.cfg.d as usize, data)
    }

    /// Map descriptors of every sample point of `building` (cached in `cache_dir` when given,
    /// keyed by the plan's JSON and the map encoder's file).
    pub fn map_descriptors(&self, building: &Building, cache_dir: Option<&Path>) -> Result<MapDescriptors> {
        let plan_hash = cache::hash_bytes(building.plan().to_json().as_bytes());
        if let Some(dir) = cache_dir
            && let Some(m) = cache::load(dir, plan_hash, self.model_hash)
        {
            return Ok(m);
        }
        let cells = sample_cells(building);
        let caster = RayCaster::new(building.plan());
        let s = building.spec();
        let (v, d) = (self.cfg.v as usize, self.cfg.d as usize);
        let mut data = Vec::with_capacity(cells.len() * v * d);
        let mut feats = vec![0.0f32; 1024 * RAYS * RAY_FEATURES];
        let mut hits = Vec::new();
        for chunk in cells.chunks(1024) {
            for (k, &c) in chunk.iter().enumerate() {
                let (i, j) = s.cell(c as usize);
                ray_features(
                    &caster,
                    s.center(i, j),
                    &mut feats[k * RAYS * RAY_FEATURES..(k + 1) * RAYS * RAY_FEATURES],
                    &mut hits,
                );
            }
            let x = Tensor::from_slice(&feats[..chunk.len() * RAYS * RAY_FEATURES]).view([
                chunk.len() as i64,
                RAYS as i64,
                RAY_FEATURES as i64,
            ]);
            let out = tch::no_grad(|| self.map.forward_ts(&[x]))?;
            data.extend(Vec::<f32>::try_from(out.flatten(0, -1))?);
        }
        let map = MapDescriptors::new(s, v, d, cells, data)?;
        if let Some(dir) = cache_dir {
            // A cache that cannot be written is only slower next time.
            let _ = cache::store(dir, plan_hash, self.model_hash, &map);
        }
        Ok(map)
    }
}

/// Single-panorama localization figures (the paper's "Matching").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MatchingEval {
    /// Panoramas.
    pub queries: usize,
    /// Mean position error, metres.
    pub t_error_m: f64,
    /// Mean heading error, degrees.
    pub r_error_deg: f64,
    /// Fraction within 1 m.
    pub recall_1m: f64,
    /// Fraction within 0.5 m.
    pub recall_0_5m: f64,
    /// Fraction within 0.25 m.
    pub recall_0_25m: f64,
}

/// Localizes `per_world` random panoramas in each world by the score map's maximum.
pub fn evaluate_matching(
    enc: &Encoders,
    worlds: &[Arc<World>],
    per_world: usize,
    seed: u64,
    cache_dir: Option<&Path>,
) -> Result<MatchingEval> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut n, mut te, mut re, mut r1, mut r05, mut r025) = (0usize, 0.0, 0.0, 0usize, 0usize, 0usize);
    let v = enc.cfg.v as usize;
    for w in worlds {
        let map = enc.map_descriptors(w.building(), cache_dir)?;
        let free = free_points(w);
        if free.is_empty() {
            continue;
        }
        let spec = map.spec();
        let mut img = Image::new(enc.cfg.width as usize, enc.cfg.height as usize);
        for _ in 0..per_world {
            let p = free[rng.random_range(0..free.len())];
            let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            w.renderer().panorama(Pose { x: p[0], y: p[1], yaw }, img.width, img.height, &mut img);
            let desc = enc.describe(&img)?;
            let s = map.score_map(&desc)?;
            let best = (0..s.values.len()).max_by(|&a, &b| s.values[a].total_cmp(&s.values[b])).unwrap_or(0);
            let (i, j) = spec.cell(best / v);
            let q = spec.center(i, j);
            let est_yaw = std::f64::consts::TAU * (best % v) as f64 / v as f64;
            let e = vfnav_floorplan::dist(p, q);
            te += e;
            re += vfnav_sim::wrap_angle(est_yaw - yaw).abs().to_degrees();
            r1 += usize::from(e <= 1.0);
            r05 += usize::from(e <= 0.5);
            r025 += usize::from(e <= 0.25);
            n += 1;
        }
    }
    let k = n.max(1) as f64;
    Ok(MatchingEval {
        queries: n,
        t_error_m: te / k,
        r_error_deg: re / k,
        recall_1m: r1 as f64 / k,
        recall_0_5m: r05 as f64 / k,
        recall_0_25m: r025 as f64 / k,
    })
}

pub use crate::cache::default_cache_dir;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoders_are_rotation_equivariant() {
        tch::manual_seed(0);
        let cfg = EncoderConfig::tiny();
        let vs = nn::VarStore::new(Device::Cpu);
        let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
        let map = MapEncoder::new(&(vs.root() / "map"), &cfg);
        let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
        let cols = cfg.width / cfg.v;
        // Rolling the panorama left by W/V columns (looking one segment further
        // counter-clockwise) shifts the descriptor by one segment.
        let a = image.forward(&x);
        let b = image.forward(&x.roll([-cols], [3]));
        let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
        assert!(d < 1e-4, "image branch: {d}");
        let r = Tensor::rand([2, RAYS as i64, RAY_FEATURES as i64], (Kind::Float, Device::Cpu));
        let per = RAYS as i64 / cfg.v;
        let a = map.forward(&r);
        let b = map.forward(&r.roll([-per], [1]));
        let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
        assert!(d < 1e-4, "map branch: {d}");
    }

    #[test]
    fn the_resnet_image_branch_is_rotation_equivariant() {
        tch::manual_seed(1);
        for bottleneck in [true, false] {
            let cfg = EncoderConfig {
                width: 16 * 8,
                image_resnet: Some(ResNetConfig {
                    stem: 8,
                    blocks: vec![1, 2],
                    widths: vec![4, 8],
                    bottleneck,
                }),
                ..EncoderConfig::tiny()
            };
            cfg.validate().unwrap();
            let vs = nn::VarStore::new(Device::Cpu);
            let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
            let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
            let a = image.forward(&x);
            assert_eq!(a.size(), [2, cfg.v, cfg.d]);
            let b = image.forward(&x.roll([-(cfg.width / cfg.v)], [3]));
            let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
            assert!(d < 1e-4, "ResNet image branch (bottleneck {bottleneck}): {d}");
        }
    }

    #[test]
    fn the_compact_preset_gives_one_column_per_segment_of_its_small_panoramas() {
        tch::manual_seed(2);
        let cfg = EncoderConfig::compact();
        cfg.validate().unwrap();
        assert_eq!((cfg.width, cfg.height, cfg.image_stride()), (128, 32, 8));
        let vs = nn::VarStore::new(Device::Cpu);
        let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
        let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
        let a = image.forward(&x);
        assert_eq!(a.size(), [2, 16, 128]);
        // A turn of one segment (8 columns) rolls the descriptor by one segment, with no
        // pooling in between: the last convolution's columns are the segments.
        let b = image.forward(&x.roll([-8], [3]));
        let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
        assert!(d < 1e-4, "compact image branch: {d}");
        assert!(EncoderConfig { width: 256, ..EncoderConfig::compact() }.validate().is_err());
    }

    #[test]
    fn the_default_is_the_small_resnet_at_half_its_widths() {
        let (slim, small) = (EncoderConfig::default(), EncoderConfig::small());
        slim.validate().unwrap();
        assert_eq!((slim.width, slim.height, slim.d, slim.image_stride()), (256, 64, 128, 16));
        let (r, s) = (slim.image_resnet.clone().unwrap(), small.image_resnet.clone().unwrap());
        assert_eq!(r.widths.iter().map(|w| w * 2).collect::<Vec<_>>(), s.widths);
        assert_eq!((r.stem, &r.blocks), (s.stem, &s.blocks));
        let vs = nn::VarStore::new(Device::Cpu);
        let image = ImageEncoder::new(&(vs.root() / "image"), &slim);
        let x = Tensor::rand([1, 3, slim.height, slim.width], (Kind::Float, Device::Cpu)) * 255.0;
        assert_eq!(image.forward(&x).size(), [1, slim.v, slim.d]);
        // The committed encoders are the default's sizes (so `cargo xtask fixtures` remakes them).
        let committed =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/descriptor.json");
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(committed).unwrap()).unwrap();
        let cfg: EncoderConfig = serde_json::from_value(doc["encoder"].clone()).unwrap();
        assert_eq!(cfg, slim);
    }

    #[test]
    fn the_resnet50_preset_is_resnet50() {
        let cfg = EncoderConfig::resnet50();
        cfg.validate().unwrap();
        let vs = nn::VarStore::new(Device::Cpu);
        let _image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
        let count = |prefix: &str| -> i64 {
            vs.variables().iter().filter(|(k, _)| k.starts_with(prefix)).map(|(_, t)| t.numel() as i64).sum()
        };
        // torchvision's resnet50 without its classifier has 23,508,032 parameters (convolutions
        // without bias; a norm layer's weight and bias per channel, here GroupNorm's), then the
        // 1×1 projection 2048 → D with bias.
        assert_eq!(count("image.proj"), 2048 * 128 + 128);
        assert_eq!(count("image") - count("image.proj"), 23_508_032);
        // Sizes that do not fit are refused.
        assert!(EncoderConfig { width: 256, ..EncoderConfig::resnet50() }.validate().is_err());
        assert!(EncoderConfig { width: 255, ..EncoderConfig::default() }.validate().is_err());
        EncoderConfig::default().validate().unwrap();
        EncoderConfig::tiny().validate().unwrap();
        // The small ResNet: stem 3·16·49, blocks 16→32, 32→64, 64→128 (two 3×3 and a 1×1 skip
        // each), GroupNorm's two parameters per channel after every convolution; the default
        // at half those widths: blocks 16→16 (no skip projection), 16→32, 32→64.
        let trunk = |cfg: &EncoderConfig| -> i64 {
            let vs = nn::VarStore::new(Device::Cpu);
            let _image = ImageEncoder::new(&(vs.root() / "image"), cfg);
            vs.variables()
                .iter()
                .filter(|(k, _)| !k.starts_with("image.proj"))
                .map(|(_, t)| t.numel() as i64)
                .sum()
        };
        assert_eq!(trunk(&EncoderConfig::small()), 304_784);
        assert_eq!(trunk(&EncoderConfig::default()), 79_312);
    }

    #[test]
    fn a_few_training_steps_lower_the_loss_on_a_fixed_batch() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = TrainConfig {
            encoder: EncoderConfig::tiny(),
            batch: 4,
            houses: 2,
            steps: 0,
            ..TrainConfig::default()
        };
        let mut t = Trainer::resume_or_new(cfg, dir.path()).unwrap();
        let (images, rot, rays, rand_rot) = t.batch();
        let mut opt = nn::Adam::default().build(&t.vs, 3e-3).unwrap();
        let before = t.loss_of_batch(&images, &rot, &rays, &rand_rot).double_value(&[]);
        for _ in 0..30 {
            let loss = t.loss_of_batch(&images, &rot, &rays, &rand_rot);
            opt.zero_grad();
            loss.backward();
            opt.step();
        }
        let after = t.loss_of_batch(&images, &rot, &rays, &rand_rot).double_value(&[]);
        assert!(after < before * 0.7, "loss {before} -> {after}");
        // Export and load back; a missing file is named.
        t.export(dir.path(), serde_json::json!({})).unwrap();
        let enc = Encoders::load(dir.path()).unwrap();
        let d = enc.describe(&Image::new(64, 16)).unwrap();
        assert_eq!((d.v, d.d), (16, 8));
        std::fs::remove_file(dir.path().join("map_encoder.pt")).unwrap();
        let e = Encoders::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("map_encoder.pt"), "{e}");
    }

    #[test]
    fn a_run_resumes_from_its_checkpoint_and_refuses_another_configuration() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = cfg_tiny_steps(2);
        let mut t = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
        t.run(dir.path(), &mut |_, _| {}).unwrap();
        let resumed = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
        assert_eq!(resumed.progress.steps, 2);
        assert_eq!(resumed.progress.loss, t.progress.loss);
        let other = TrainConfig { encoder: EncoderConfig { d: 4, ..EncoderConfig::tiny() }, ..cfg };
        let e = Trainer::resume_or_new(other, dir.path()).unwrap_err().to_string();
        assert!(e.contains("another configuration") && e.contains("progress.json"), "{e}");
        // The checkpoint is untouched.
        assert_eq!(Trainer::resume_or_new(cfg_tiny_steps(2), dir.path()).unwrap().progress.steps, 2);
    }

    fn cfg_tiny_steps(steps: usize) -> TrainConfig {
        TrainConfig { encoder: EncoderConfig::tiny(), batch: 2, houses: 1, steps, ..TrainConfig::default() }
    }

    #[test]
    fn similarity_and_rotation_match_the_rust_math() {
        let a = Tensor::randn([1, 16, 8], (Kind::Float, Device::Cpu));
        let b = Tensor::randn([1, 16, 8], (Kind::Float, Device::Cpu));
        let to_desc =
            |t: &Tensor| Descriptor::new(16, 8, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()).unwrap();
        let want = crate::similarity(&to_desc(&a), &to_desc(&b)).unwrap();
        let got = similarity_t(&a, &b).double_value(&[0]) as f32;
        assert!((want - got).abs() < 1e-5);
        assert_eq!(to_desc(&rotate_t(&a, 3)), to_desc(&a).rotate(3));
    }
}
