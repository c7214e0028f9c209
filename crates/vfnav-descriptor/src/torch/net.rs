//! The two encoders as tch modules: sizes, the circularly padded convolutions, the image and map
//! branches, and the tensor forms of similarity, rotation and the triplet loss.

use serde::{Deserialize, Serialize};
use tch::nn::{self};
use tch::{Kind, Tensor};
use vfnav_core::Image;

use crate::error::{DescriptorError, Result};
use crate::rays::RAY_FEATURES;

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
