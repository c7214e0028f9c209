//! The actor-critic network (habitat-baselines DD-PPO architecture, sized by [`PolicyConfig`]):
//! a GroupNorm residual CNN over the forward RGB image, the goal in polar form through a linear
//! layer, an embedding of the previous action (with a start token), a 2-layer LSTM, and actor and
//! critic heads.

use serde::{Deserialize, Serialize};
use tch::nn::{self, RNN};
use tch::{Kind, Tensor};

/// Number of actions (STOP, FORWARD, LEFT, RIGHT).
pub const NUM_ACTIONS: i64 = 4;
/// The "previous action" at the start of an episode.
pub const START_TOKEN: i64 = 4;
/// Layers of the LSTM (the fused LSTM, the single-step cell and the state's layout).
pub const LSTM_LAYERS: i64 = 2;

/// Sizes of the network. The default trains on a 2-core CPU; [`PolicyConfig::paper`] is the
/// paper's size (ResNet-50-like width, hidden 512).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// Input image side (square RGB).
    pub image_size: i64,
    /// Stride of the stem convolution.
    pub stem_stride: i64,
    /// Channels of the stem and of each residual stage (each stage halves the resolution).
    pub channels: Vec<i64>,
    /// Size of the visual embedding.
    pub visual_dim: i64,
    /// Size of the goal embedding.
    pub goal_dim: i64,
    /// Size of the previous-action embedding.
    pub action_dim: i64,
    /// LSTM hidden size (2 layers).
    pub hidden: i64,
    /// GroupNorm groups.
    pub groups: i64,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            image_size: 64,
            stem_stride: 2,
            channels: vec![16, 32, 32],
            visual_dim: 256,
            goal_dim: 32,
            action_dim: 32,
            hidden: 256,
            groups: 8,
        }
    }
}

impl PolicyConfig {
    /// The paper's size (hidden 512, wide stages); far too slow to train on a CPU.
    pub fn paper() -> Self {
        Self {
            image_size: 256,
            stem_stride: 2,
            channels: vec![64, 128, 256, 512, 1024],
            visual_dim: 512,
            goal_dim: 32,
            action_dim: 32,
            hidden: 512,
            groups: 32,
        }
    }

    /// Floats per row of the packed output: logits, value, then h and c of both layers.
    pub fn packed_width(&self) -> i64 {
        NUM_ACTIONS + 1 + 4 * self.hidden
    }
}

/// A residual block: two 3×3 convolutions with GroupNorm, the first strided; a 1×1 strided
/// projection on the skip path.
#[derive(Debug)]
struct Block {
    c1: nn::Conv2D,
    g1: nn::GroupNorm,
    c2: nn::Conv2D,
    g2: nn::GroupNorm,
    skip: nn::Conv2D,
}

impl Block {
    fn new(p: &nn::Path<'_>, cin: i64, cout: i64, groups: i64) -> Self {
        let strided = nn::ConvConfig { stride: 2, padding: 1, bias: false, ..Default::default() };
        let plain = nn::ConvConfig { stride: 1, padding: 1, bias: false, ..Default::default() };
        let proj = nn::ConvConfig { stride: 2, bias: false, ..Default::default() };
        Self {
            c1: nn::conv2d(p / "c1", cin, cout, 3, strided),
            g1: nn::group_norm(p / "g1", groups.min(cout), cout, Default::default()),
            c2: nn::conv2d(p / "c2", cout, cout, 3, plain),
            g2: nn::group_norm(p / "g2", groups.min(cout), cout, Default::default()),
            skip: nn::conv2d(p / "skip", cin, cout, 1, proj),
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let y = x.apply(&self.c1).apply(&self.g1).relu().apply(&self.c2).apply(&self.g2);
        (y + x.apply(&self.skip)).relu()
    }
}

/// The network. Built on a `VarStore`; see [`crate::export`] for TorchScript.
#[derive(Debug)]
pub struct PolicyNet {
    config: PolicyConfig,
    stem: nn::Conv2D,
    stem_gn: nn::GroupNorm,
    blocks: Vec<Block>,
    visual: nn::Linear,
    visual_norm: nn::LayerNorm,
    goal: nn::Linear,
    action: nn::Embedding,
    lstm: nn::LSTM,
    /// The LSTM's variables per layer (w_ih, w_hh, b_ih, b_hh), shared with `lstm`, for the
    /// single-step cell ([`PolicyNet::step`]).
    cells: Vec<[Tensor; 4]>,
    actor: nn::Linear,
    critic: nn::Linear,
}

/// The recurrent state: h and c, each `[2, batch, hidden]`.
pub type State = (Tensor, Tensor);

impl PolicyNet {
    /// Creates the network's variables under `p`.
    pub fn new(p: &nn::Path<'_>, config: &PolicyConfig) -> Self {
        let c0 = config.channels[0];
        let stem = nn::conv2d(
            p / "stem",
            3,
            c0,
            3,
            nn::ConvConfig { stride: config.stem_stride, padding: 1, bias: false, ..Default::default() },
        );
        let stem_gn = nn::group_norm(p / "stem_gn", config.groups.min(c0), c0, Default::default());
        let mut blocks = Vec::new();
        for (k, w) in config.channels.windows(2).enumerate() {
            blocks.push(Block::new(&(p / format!("block{k}")), w[0], w[1], config.groups));
        }
        let stages = config.channels.len() as i64 - 1;
        let side = (config.image_size / config.stem_stride) >> stages;
        let flat = config.channels[config.channels.len() - 1] * side * side;
        let visual = nn::linear(p / "visual", flat, config.visual_dim, Default::default());
        let visual_norm = nn::layer_norm(p / "visual_norm", vec![config.visual_dim], Default::default());
        let goal = nn::linear(p / "goal", 3, config.goal_dim, Default::default());
        let action = nn::embedding(p / "prev_action", NUM_ACTIONS + 1, config.action_dim, Default::default());
        let input = config.visual_dim + config.goal_dim + config.action_dim;
        let lstm = nn::lstm(
            p / "lstm",
            input,
            config.hidden,
            nn::RNNConfig {
                num_layers: LSTM_LAYERS,
                batch_first: true,
                w_ih_init: nn::Init::Orthogonal { gain: 1.0 },
                w_hh_init: nn::Init::Orthogonal { gain: 1.0 },
                ..Default::default()
            },
        );
        let lp = p / "lstm";
        let cells = (0..LSTM_LAYERS)
            .map(|l| {
                ["weight_ih", "weight_hh", "bias_ih", "bias_hh"].map(|w| {
                    lp.get(&format!("{w}_l{l}")).unwrap_or_else(|| unreachable!("nn::lstm creates {w}_l{l}"))
                })
            })
            .collect();
        let actor = nn::linear(
            p / "actor",
            config.hidden,
            NUM_ACTIONS,
            nn::LinearConfig {
                ws_init: nn::Init::Orthogonal { gain: 0.01 },
                bs_init: Some(nn::Init::Const(0.0)),
                bias: true,
            },
        );
        let critic = nn::linear(
            p / "critic",
            config.hidden,
            1,
            nn::LinearConfig {
                ws_init: nn::Init::Orthogonal { gain: 1.0 },
                bs_init: Some(nn::Init::Const(0.0)),
                bias: true,
            },
        );
        Self {
            config: config.clone(),
            stem,
            stem_gn,
            blocks,
            visual,
            visual_norm,
            goal,
            action,
            lstm,
            cells,
            actor,
            critic,
        }
    }

    /// The sizes.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// A zero recurrent state for `batch` environments.
    pub fn zero_state(&self, batch: i64) -> State {
        let z =
            Tensor::zeros([LSTM_LAYERS, batch, self.config.hidden], (Kind::Float, self.critic.ws.device()));
        (z.shallow_clone(), z)
    }

    /// Per-step features before the LSTM: images `[B, 3, S, S]` (floats 0–255), goals `[B, 3]`,
    /// previous actions `[B]` (int64, 0–4).
    pub fn features(&self, images: &Tensor, goals: &Tensor, prev_actions: &Tensor) -> Tensor {
        let mut x = (images / 255.0).apply(&self.stem).apply(&self.stem_gn).relu();
        for b in &self.blocks {
            x = b.forward(&x);
        }
        // LayerNorm keeps the visual embedding from swamping the goal early in training.
        let v = x.flatten(1, -1).apply(&self.visual).apply(&self.visual_norm).relu();
        let g = goals.apply(&self.goal);
        let a = prev_actions.apply(&self.action);
        Tensor::cat(&[v, g, a], 1)
    }

    /// One step for a batch: masks `[B]` (0 where a new episode starts: the state is reset first).
    /// Returns logits `[B, 4]`, values `[B]` and the new state.
    pub fn step(
        &self,
        images: &Tensor,
        goals: &Tensor,
        prev_actions: &Tensor,
        masks: &Tensor,
        state: &State,
    ) -> (Tensor, Tensor, State) {
        let f = self.features(images, goals, prev_actions);
        let (out, state) = self.cell_step(&f, masks, state);
        (out.apply(&self.actor), out.apply(&self.critic).squeeze_dim(1), state)
    }

    /// One time step of the 2-layer LSTM written out as its cell equations (gates i, f, g, o, as
    /// torch's LSTM), on features `[B, F]`; the state is zeroed first where `masks` is 0. The
    /// same function as [`PolicyNet::core`] over one step (to rounding), but libtorch's fused
    /// LSTM costs about 0.4 ms per layer for a single step on the CPU and this a small fraction
    /// of it (docs/BENCHMARKS.md).
    fn cell_step(&self, x: &Tensor, masks: &Tensor, state: &State) -> (Tensor, State) {
        let m = masks.view([-1, 1]);
        let mut input = x.shallow_clone();
        let (mut hs, mut cs) = (Vec::with_capacity(self.cells.len()), Vec::with_capacity(self.cells.len()));
        for (l, [w_ih, w_hh, b_ih, b_hh]) in (0..).zip(&self.cells) {
            let h = state.0.get(l) * &m;
            let c = state.1.get(l) * &m;
            let gates = input.linear(w_ih, Some(b_ih)) + h.linear(w_hh, Some(b_hh));
            let g = gates.chunk(4, 1);
            let c = g[1].sigmoid() * c + g[0].sigmoid() * g[2].tanh();
            let h = g[3].sigmoid() * c.tanh();
            input = h.shallow_clone();
            hs.push(h);
            cs.push(c);
        }
        (input, (Tensor::stack(&hs, 0), Tensor::stack(&cs, 0)))
    }

    /// The LSTM over a chunk of features `[B, L, F]` in one call, outputs `[B, L, hidden]`; the
    /// state is zeroed first where `masks` (`[B]`) is 0.
    fn core(&self, chunk: &Tensor, masks: &Tensor, state: &State) -> (Tensor, State) {
        let m = masks.view([1, -1, 1]);
        let s = nn::LSTMState((&state.0 * &m, &state.1 * &m));
        let (out, nn::LSTMState((h, c))) = self.lstm.seq_init(chunk, &s);
        (out, (h, c))
    }

    /// A whole sequence for a batch of environments: tensors `[T, B, ...]`, masks `[T, B]`, from
    /// the state at t = 0. Returns logits `[T, B, 4]` and values `[T, B]`.
    pub fn sequence(
        &self,
        images: &Tensor,
        goals: &Tensor,
        prev_actions: &Tensor,
        masks: &Tensor,
        state: &State,
    ) -> (Tensor, Tensor) {
        let (logits, values, _) = self.sequence_with_core(images, goals, prev_actions, masks, state);
        (logits, values)
    }

    /// As [`PolicyNet::sequence`], with the LSTM's outputs `[T, B, hidden]` as well (for
    /// auxiliary heads).
    pub fn sequence_with_core(
        &self,
        images: &Tensor,
        goals: &Tensor,
        prev_actions: &Tensor,
        masks: &Tensor,
        state: &State,
    ) -> (Tensor, Tensor, Tensor) {
        let t = images.size()[0];
        let b = images.size()[1];
        let flat = |x: &Tensor| {
            let mut s = x.size();
            let tail = s.split_off(2);
            let mut shape = vec![t * b];
            shape.extend(tail);
            x.reshape(shape)
        };
        let f = self.features(&flat(images), &flat(goals), &prev_actions.reshape([t * b])).view([t, b, -1]);
        // The LSTM runs over whole chunks of time in which no environment starts an episode (one
        // fused call each, as habitat-baselines packs sequences) instead of step by step: the
        // state is reset where the mask is 0, which only happens at a chunk's first step.
        // (Should the masks not convert, every step starts a chunk: the step-by-step result.)
        let cpu: Vec<f32> = Vec::<f32>::try_from(masks.to_device(tch::Device::Cpu).flatten(0, -1))
            .unwrap_or_else(|_| vec![0.0; (t * b) as usize]);
        let starts: Vec<i64> = (0..t)
            .filter(|&k| k == 0 || cpu[(k * b) as usize..((k + 1) * b) as usize].contains(&0.0))
            .collect();
        let mut s = (state.0.shallow_clone(), state.1.shallow_clone());
        let mut outs = Vec::with_capacity(starts.len());
        for (i, &k0) in starts.iter().enumerate() {
            let k1 = starts.get(i + 1).copied().unwrap_or(t);
            let (out, next) = self.core(&f.narrow(0, k0, k1 - k0).transpose(0, 1), &masks.get(k0), &s);
            s = next;
            outs.push(out.transpose(0, 1));
        }
        let out = Tensor::cat(&outs, 0);
        (out.apply(&self.actor), out.apply(&self.critic).squeeze_dim(2), out)
    }

    /// The packed single-tensor step used for TorchScript: `[B, 4 + 1 + 4·hidden]` = logits,
    /// value, h (layer 0, layer 1), c (layer 0, layer 1). `h`, `c` inputs are `[B, 2·hidden]`.
    pub fn packed_step(
        &self,
        images: &Tensor,
        goals: &Tensor,
        prev_actions: &Tensor,
        masks: &Tensor,
        h: &Tensor,
        c: &Tensor,
    ) -> Tensor {
        let hid = self.config.hidden;
        // -1, not the batch size: a traced export then takes any batch.
        let unpack = |x: &Tensor| x.view([-1, LSTM_LAYERS, hid]).transpose(0, 1).contiguous();
        let (logits, value, (nh, nc)) =
            self.step(images, goals, prev_actions, masks, &(unpack(h), unpack(c)));
        let pack = |x: &Tensor| x.transpose(0, 1).reshape([-1, LSTM_LAYERS * hid]);
        Tensor::cat(&[logits, value.unsqueeze(1), pack(&nh), pack(&nc)], 1)
    }
}

/// Categorical log-probabilities of `actions` under `logits` (last dimension).
pub fn log_prob(logits: &Tensor, actions: &Tensor) -> Tensor {
    logits.log_softmax(-1, Kind::Float).gather(-1, &actions.unsqueeze(-1), false).squeeze_dim(-1)
}

/// Entropy of the categorical distributions of `logits`.
pub fn entropy(logits: &Tensor) -> Tensor {
    let lp = logits.log_softmax(-1, Kind::Float);
    -(lp.exp() * lp).sum_dim_intlist(-1, false, Kind::Float)
}
