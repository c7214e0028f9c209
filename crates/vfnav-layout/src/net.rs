//! The layout network: a small CNN over the equirectangular panorama with circular padding along
//! azimuth, squeezed to one feature vector per output column, then 1D convolutions along the
//! columns (the room's context) to the two boundary elevations per column.

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor, nn, nn::Module};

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
    /// Dilations of the residual 1D blocks after them (the room's wider context: each block
    /// sees `2 × dilation` columns further); none in models made before they existed.
    #[serde(default)]
    pub context: Vec<i64>,
    /// Elevation bins per boundary of the likelihood head (0: none, as in models made before
    /// it existed): per column, a distribution over `bins` equal slices of the lower (floor)
    /// and upper (ceiling) half of the view, beside the regressed elevations.
    #[serde(default)]
    pub bins: i64,
}

impl Default for LayoutConfig {
    fn default() -> Self {
        Self {
            width: 4 * COLUMNS as i64,
            height: 128,
            channels: vec![24, 48, 64, 96, 128],
            hidden: 192,
            context: vec![],
            bins: 0,
        }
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
    context: Vec<(nn::Conv1D, nn::Conv1D, i64)>,
    out: nn::Conv1D,
    bins_out: Option<nn::Conv1D>,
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
        // Each context block starts as the identity (its second convolution is zero), so a
        // network trained without them can be loaded into one with them and go on from there.
        let context = cfg
            .context
            .iter()
            .enumerate()
            .map(|(k, &d)| {
                let dilated = nn::ConvConfig { dilation: d, ..Default::default() };
                let zero = nn::ConvConfig {
                    ws_init: nn::Init::Const(0.0),
                    bs_init: nn::Init::Const(0.0),
                    ..Default::default()
                };
                (
                    nn::conv1d(p / format!("ctx{k}a"), cfg.hidden, cfg.hidden, 3, dilated),
                    nn::conv1d(p / format!("ctx{k}b"), cfg.hidden, cfg.hidden, 1, zero),
                    d,
                )
            })
            .collect();
        let out = nn::conv1d(p / "out", cfg.hidden, 2, 1, Default::default());
        let bins_out =
            (cfg.bins > 0).then(|| nn::conv1d(p / "bins", cfg.hidden, 2 * cfg.bins, 1, Default::default()));
        Self { convs, c1, c2, context, out, bins_out, cfg: cfg.clone() }
    }

    /// `[B, 3, H, W]` normalized panoramas → `[B, 2, COLUMNS]`: the floor boundary's elevation
    /// (in (−π/2, 0)) and the ceiling's (in (0, π/2)), radians.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        self.elevations(&self.features(x))
    }

    /// [`LayoutNet::forward`] and, with a likelihood head, its logits `[B, 2, bins, COLUMNS]`
    /// (floor bins from −π/2 up to the horizon, ceiling bins from the horizon up to π/2).
    pub fn forward_with_bins(&self, x: &Tensor) -> (Tensor, Option<Tensor>) {
        let f = self.features(x);
        let logits = self.bins_out.as_ref().map(|h| {
            let (b, _, w) = f.size3().unwrap_or((0, 0, 0));
            f.apply(h).view([b, 2, self.cfg.bins, w])
        });
        (self.elevations(&f), logits)
    }

    /// What the traced model returns: the elevations `[B, 2, COLUMNS]`, or with a likelihood
    /// head `[B, 2 + 2·bins, COLUMNS]`: the elevations, then the floor's and the ceiling's
    /// log-probabilities per bin.
    pub fn forward_export(&self, x: &Tensor) -> Tensor {
        match self.forward_with_bins(x) {
            (e, None) => e,
            (e, Some(l)) => {
                let (b, _, _, w) = l.size4().unwrap_or((0, 0, 0, 0));
                Tensor::cat(&[e, l.log_softmax(2, Kind::Float).view([b, 2 * self.cfg.bins, w])], 1)
            }
        }
    }

    fn features(&self, x: &Tensor) -> Tensor {
        let mut x = x.shallow_clone();
        for (conv, gn, pad) in &self.convs {
            x = pad_circular(&x, *pad, *pad).apply(conv).apply(gn).relu();
        }
        let (b, c, h, w) = x.size4().unwrap_or((0, 0, 0, 0));
        let x = x.reshape([b, c * h, w]);
        let x = x.pad([1, 1], "circular", None).apply(&self.c1).relu();
        let mut x = x.pad([1, 1], "circular", None).apply(&self.c2).relu();
        for (a, b, d) in &self.context {
            x = (&x + x.pad([*d, *d], "circular", None).apply(a).relu().apply(b)).relu();
        }
        x
    }

    fn elevations(&self, x: &Tensor) -> Tensor {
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

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, nn};

    #[test]
    fn a_network_without_context_blocks_loads_into_one_with_them_unchanged() {
        let small = |context: Vec<i64>| LayoutConfig {
            width: 4 * COLUMNS as i64,
            height: 32,
            channels: vec![8, 8, 8, 8, 8],
            hidden: 8,
            context,
            bins: 0,
        };
        tch::manual_seed(1);
        let old = nn::VarStore::new(Device::Cpu);
        let old_net = LayoutNet::new(&(old.root() / "layout"), &small(vec![]));
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("old.ot");
        old.save(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut new = nn::VarStore::new(Device::Cpu);
        let new_net = LayoutNet::new(&(new.root() / "layout"), &small(vec![2, 4]));
        let missing = new.load_partial(&path).unwrap_or_else(|e| panic!("{e}"));
        // Two blocks of two convolutions, each a weight and a bias.
        assert_eq!(missing.len(), 8, "{missing:?}");
        let x = Tensor::randn([2, 3, 32, 4 * COLUMNS as i64], (Kind::Float, Device::Cpu));
        let (a, b) = (old_net.forward(&x), new_net.forward(&x));
        assert_eq!(a.size(), [2, 2, COLUMNS as i64]);
        let diff = (a - b).abs().max().double_value(&[]);
        assert!(diff < 1e-6, "{diff}");
    }
}
