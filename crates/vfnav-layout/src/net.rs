//! The layout network: a small CNN over the equirectangular panorama with circular padding along
//! azimuth, squeezed to one feature vector per output column, then 1D convolutions along the
//! columns (the room's context) to the two boundary elevations per column.

use serde::{Deserialize, Serialize};
use tch::{Tensor, nn, nn::Module};

use crate::geometry::COLUMNS;

/// Sizes of the network and its input.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayoutConfig {
    /// Input width, pixels (4 × [`COLUMNS`]).
    pub width: i64,
    /// Input height, pixels (the whole 180° of elevation).
    pub height: i64,
    /// Channels of the 2D stages.
    pub channels: Vec<i64>,
    /// Channels of the 1D stages.
    pub hidden: i64,
}

impl Default for LayoutConfig {
    fn default() -> Self {
        Self { width: 4 * COLUMNS as i64, height: 128, channels: vec![24, 48, 64, 96, 128], hidden: 192 }
    }
}

/// Circular padding along the last axis (azimuth), zeros along the one before.
fn pad_circular(x: &Tensor, w: i64, h: i64) -> Tensor {
    let x = x.pad([w, w, 0, 0], "circular", None);
    if h > 0 { x.constant_pad_nd([0, 0, h, h]) } else { x }
}

/// The network (see the module docs).
#[derive(Debug)]
pub struct LayoutNet {
    convs: Vec<(nn::Conv2D, nn::GroupNorm, i64)>,
    c1: nn::Conv1D,
    c2: nn::Conv1D,
    out: nn::Conv1D,
    cfg: LayoutConfig,
}

impl LayoutNet {
    /// The network's variables under `p`.
    pub fn new(p: &nn::Path<'_>, cfg: &LayoutConfig) -> Self {
        let mut convs = Vec::new();
        let mut cin = 3;
        // Strides: the first two halve both axes, the rest the height only (4 px per column).
        for (k, &cout) in cfg.channels.iter().enumerate() {
            let (kernel, stride) = if k == 0 {
                (5, [2, 2])
            } else if k == 1 {
                (3, [2, 2])
            } else {
                (3, [2, 1])
            };
            let conv = nn::conv(
                p / format!("conv{k}"),
                cin,
                cout,
                [kernel, kernel],
                nn::ConvConfigND {
                    stride,
                    padding: [0, 0],
                    dilation: [1, 1],
                    groups: 1,
                    bias: false,
                    ..Default::default()
                },
            );
            let gn = nn::group_norm(p / format!("gn{k}"), 8, cout, Default::default());
            convs.push((conv, gn, kernel / 2));
            cin = cout;
        }
        let rows = cfg.height >> cfg.channels.len();
        let flat = cin * rows.max(1);
        let c1 = nn::conv1d(p / "c1", flat, cfg.hidden, 3, Default::default());
        let c2 = nn::conv1d(p / "c2", cfg.hidden, cfg.hidden, 3, Default::default());
        let out = nn::conv1d(p / "out", cfg.hidden, 2, 1, Default::default());
        Self { convs, c1, c2, out, cfg: cfg.clone() }
    }

    /// `[B, 3, H, W]` normalized panoramas → `[B, 2, COLUMNS]`: the floor boundary's elevation
    /// (in (−π/2, 0)) and the ceiling's (in (0, π/2)), radians.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut x = x.shallow_clone();
        for (conv, gn, pad) in &self.convs {
            x = pad_circular(&x, *pad, *pad).apply(conv).apply(gn).relu();
        }
        let (b, c, h, w) = x.size4().unwrap_or((0, 0, 0, 0));
        let x = x.reshape([b, c * h, w]);
        let x = x.pad([1, 1], "circular", None).apply(&self.c1).relu();
        let x = x.pad([1, 1], "circular", None).apply(&self.c2).relu();
        let o = x.apply(&self.out);
        let half_pi = std::f64::consts::FRAC_PI_2;
        let floor = o.select(1, 0).sigmoid() * -half_pi;
        let ceiling = o.select(1, 1).sigmoid() * half_pi;
        Tensor::stack(&[floor, ceiling], 1)
    }

    /// Its sizes.
    pub fn config(&self) -> &LayoutConfig {
        &self.cfg
    }
}

impl Module for LayoutNet {
    fn forward(&self, xs: &Tensor) -> Tensor {
        LayoutNet::forward(self, xs)
    }
}
