//! One Deep Ensemble member: a U-Net from [mask, values] to a mean and a log-variance map.
//!
//! Encoder: `depth` levels of (conv3x3 - BatchNorm - ReLU) x 2 then a 2x2 max-pool, channels
//! base, 2 base, ..., 2^(depth-1) base; a bottleneck block of 2^depth base channels; decoder: an
//! upsampling step halving the channels, concatenated with the encoder's skip, then a block; two
//! 1x1 heads. The upsampling step is [`Upsample::NearestConv`] (nearest-neighbour 2x, then
//! conv3x3 - BatchNorm - ReLU) for new networks, or the original U-Net's 2x2 stride-2 transposed
//! convolution ([`Upsample::Transposed`], the first shipped weights): each of its four output
//! phases has weights of its own, which printed a regular grid into the ensemble's epistemic map
//! (Odena, Dumoulin and Olah, "Deconvolution and Checkerboard Artifacts", 2016). The paper's network is base 32, depth 5 (bottleneck 1024); the
//! default here is base 8, depth 5 with nearest-conv upsampling (about 2.17 M parameters), which
//! trains on a 2-core CPU.
//!
//! The max-pool is a reshape and two `max` reductions, not candle's `max_pool2d`: candle 0.11.1's
//! max_pool2d backward scales a unique maximum's gradient by 1/4 (see the finite-difference test).

use super::channel::{BatchNormState, add_channel_bias, batch_norm_train};
use candle_core::{D, Module, ModuleT, Result, Tensor, Var};
use candle_nn::{
    BatchNorm, BatchNormConfig, Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig,
    VarBuilder,
};
use serde::{Deserialize, Serialize};

/// Shape of a member network.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Eq)]
#[serde(default, deny_unknown_fields)]
pub struct UNetConfig {
    /// Channels of the first level.
    pub base_channels: usize,
    /// Encoder levels (each halves the resolution).
    pub depth: usize,
    /// Input side after zero padding (a multiple of 2^depth; 100 -> 128 for depth 5).
    pub padded_size: usize,
    /// The decoder's upsampling step. A manifest without it is the first shipped format
    /// (`transposed`).
    #[serde(default = "Upsample::first_format")]
    pub upsample: Upsample,
}

/// How the decoder doubles the resolution.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Upsample {
    /// 2x2 stride-2 transposed convolution (weights `up.L.tconv`).
    Transposed,
    /// Nearest-neighbour 2x, then conv3x3 - BatchNorm - ReLU (weights `up.L.conv`, `up.L.bn`):
    /// every output pixel is made by the same weights, so no grid of period 2^L.
    NearestConv,
}

impl Upsample {
    fn first_format() -> Self {
        Upsample::Transposed
    }
}

impl Default for UNetConfig {
    fn default() -> Self {
        UNetConfig {
            base_channels: 8,
            depth: 5,
            padded_size: 128,
            upsample: Upsample::NearestConv,
        }
    }
}

impl UNetConfig {
    /// The paper's network: base 32, depth 5, bottleneck 1024, transposed-convolution
    /// upsampling (about 31 M parameters).
    pub fn paper() -> Self {
        UNetConfig {
            base_channels: 32,
            depth: 5,
            padded_size: 128,
            upsample: Upsample::Transposed,
        }
    }

    /// Multiply-adds of the convolutions (3x3, the upsampling step's, the 1x1 heads) in one
    /// forward pass of one input at the padded size: each layer's weights times its output
    /// pixels. BatchNorm, ReLU, pooling and copies are not counted. A training step costs about
    /// three times this per sample (forward, input gradient, weight gradient), for the
    /// benchmarks' rates against the CPU's peak.
    pub fn multiply_adds(&self) -> u64 {
        let (b, p) = (self.base_channels as u64, self.padded_size as u64);
        let pixels = |level: usize| (p >> level) * (p >> level);
        let conv3 = |cin: u64, cout: u64| 9 * cin * cout;
        let block = |cin: u64, cout: u64| conv3(cin, cout) + conv3(cout, cout);
        let mut total = 0;
        let mut cin = 2;
        for level in 0..self.depth {
            total += block(cin, b << level) * pixels(level);
            cin = b << level;
        }
        total += block(cin, b << self.depth) * pixels(self.depth);
        for level in 0..self.depth {
            let cout = b << level;
            let step = match self.upsample {
                // 4 weights per (in, out) pair, one per output phase: in x out per output pixel.
                Upsample::Transposed => 2 * cout * cout,
                Upsample::NearestConv => conv3(2 * cout, cout),
            };
            total += (step + block(2 * cout, cout)) * pixels(level);
        }
        total + 2 * b * pixels(0)
    }
}

/// BatchNorm's epsilon and running-statistics momentum (candle_nn's defaults), which the
/// hand-written training step ([`super::step`]) uses as well.
pub const BN_EPS: f64 = 1e-5;
pub const BN_MOMENTUM: f64 = 0.1;

fn bn_config() -> BatchNormConfig {
    BatchNormConfig {
        eps: BN_EPS,
        momentum: BN_MOMENTUM,
        ..BatchNormConfig::default()
    }
}

/// Log-variance clamp of the heteroscedastic head.
pub const LOG_VAR_MIN: f64 = -9.0;
pub const LOG_VAR_MAX: f64 = 3.0;

/// The layers of a block.
pub struct BlockParts<'a> {
    pub conv1: &'a Conv2d,
    pub bn1: &'a BatchNorm,
    pub conv2: &'a Conv2d,
    pub bn2: &'a BatchNorm,
}

/// The layers of a member, encoder first, decoder from the deepest level up.
pub struct UNetParts<'a> {
    pub down: Vec<BlockParts<'a>>,
    pub bottleneck: BlockParts<'a>,
    pub up: Vec<(UpParts<'a>, BlockParts<'a>)>,
    pub head_mean: &'a Conv2d,
    pub head_log_var: &'a Conv2d,
}

/// The layers of a decoder's upsampling step.
pub enum UpParts<'a> {
    Transposed(&'a ConvTranspose2d),
    NearestConv(&'a Conv2d, &'a BatchNorm),
}

/// A decoder's upsampling step.
#[derive(Debug, Clone)]
enum Up {
    Transposed(ConvTranspose2d),
    NearestConv(Conv2d, BatchNorm),
}

impl Up {
    fn new(vb: VarBuilder, kind: Upsample, cin: usize, cout: usize) -> Result<Self> {
        Ok(match kind {
            Upsample::Transposed => Up::Transposed(candle_nn::conv_transpose2d(
                cin,
                cout,
                2,
                ConvTranspose2dConfig {
                    stride: 2,
                    ..Default::default()
                },
                vb.pp("tconv"),
            )?),
            Upsample::NearestConv => {
                let cfg = Conv2dConfig {
                    padding: 1,
                    ..Default::default()
                };
                Up::NearestConv(
                    candle_nn::conv2d(cin, cout, 3, cfg, vb.pp("conv"))?,
                    candle_nn::batch_norm(cout, bn_config(), vb.pp("bn"))?,
                )
            }
        })
    }

    fn parts(&self) -> UpParts<'_> {
        match self {
            Up::Transposed(t) => UpParts::Transposed(t),
            Up::NearestConv(c, bn) => UpParts::NearestConv(c, bn),
        }
    }

    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        match self {
            Up::Transposed(t) => tconv2x2(x, t),
            Up::NearestConv(conv, bn) => {
                normalise(bn, &conv3x3(&nearest_2x(x)?, conv)?, train)?.relu()
            }
        }
    }
}

/// (conv3x3 - BN - ReLU) x 2.
#[derive(Debug, Clone)]
struct Block {
    conv1: Conv2d,
    bn1: BatchNorm,
    conv2: Conv2d,
    bn2: BatchNorm,
}

impl Block {
    fn new(vb: VarBuilder, cin: usize, cout: usize) -> Result<Self> {
        let cfg = Conv2dConfig {
            padding: 1,
            ..Default::default()
        };
        let bn = bn_config();
        Ok(Block {
            conv1: candle_nn::conv2d(cin, cout, 3, cfg, vb.pp("conv1"))?,
            bn1: candle_nn::batch_norm(cout, bn, vb.pp("bn1"))?,
            conv2: candle_nn::conv2d(cout, cout, 3, cfg, vb.pp("conv2"))?,
            bn2: candle_nn::batch_norm(cout, bn, vb.pp("bn2"))?,
        })
    }

    fn parts(&self) -> BlockParts<'_> {
        BlockParts {
            conv1: &self.conv1,
            bn1: &self.bn1,
            conv2: &self.conv2,
            bn2: &self.bn2,
        }
    }

    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let x = normalise(&self.bn1, &conv3x3(x, &self.conv1)?, train)?.relu()?;
        normalise(&self.bn2, &conv3x3(&x, &self.conv2)?, train)?.relu()
    }
}

/// BatchNorm: in training, our custom op over the batch's statistics (the same computation as
/// candle_nn's, with a faster backward pass); otherwise candle_nn's, on the running statistics.
fn normalise(bn: &BatchNorm, x: &Tensor, train: bool) -> Result<Tensor> {
    match (train, bn.weight_and_bias()) {
        (true, Some((gamma, beta))) => batch_norm_train(
            x,
            &BatchNormState {
                gamma,
                beta,
                running_mean: Var::from_tensor(bn.running_mean())?,
                running_var: Var::from_tensor(bn.running_var())?,
                eps: bn.eps(),
                momentum: bn.momentum(),
            },
        ),
        _ => bn.forward_t(x, train),
    }
}

/// 3x3 convolution (padding 1, stride 1) with candle's `Conv2d` weights: our custom op
/// ([`super::conv::conv3x3_op`]: im2col in cache-sized chunks and matrix products, forward and
/// backward), then the bias. It replaces candle's conv2d, whose backward pass runs a direct-loop
/// transposed convolution for the input gradient, and an earlier narrow/cat im2col on candle's
/// graph, whose copies and their backward dominated training.
pub fn conv3x3(x: &Tensor, conv: &Conv2d) -> Result<Tensor> {
    let y = super::conv::conv3x3_op(x, conv.weight())?;
    match conv.bias() {
        Some(bias) => add_channel_bias(&y, bias),
        None => Ok(y),
    }
}

/// 2x2 transposed convolution with stride 2 (candle's `ConvTranspose2d` weights, (in, out, 2, 2))
/// as a matrix product and a pixel shuffle: every input pixel becomes a 2x2 block of outputs.
pub fn tconv2x2(x: &Tensor, tconv: &ConvTranspose2d) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    let weight = tconv.weight();
    let out = weight.dim(1)?;
    let wm = weight.reshape((c, out * 4))?.t()?;
    let y = wm.broadcast_matmul(&x.reshape((b, c, h * w))?)?;
    let y = y
        .reshape((b, out, 2, 2, h, w))?
        .permute((0, 1, 4, 2, 5, 3))?
        .reshape((b, out, 2 * h, 2 * w))?;
    match tconv.bias() {
        Some(bias) => add_channel_bias(&y, bias),
        None => Ok(y),
    }
}

/// Nearest-neighbour upsampling by 2 (every pixel becomes a 2x2 block) as a broadcast: its
/// gradient sums each block.
pub fn nearest_2x(x: &Tensor) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    x.reshape((b, c, h, 1, w, 1))?
        .broadcast_as((b, c, h, 2, w, 2))?
        .reshape((b, c, 2 * h, 2 * w))
}

/// 2x2 max-pool with stride 2 as reshape + max: its gradient goes to the maximum of each window
/// (to every tied maximum), unlike candle 0.11.1's max_pool2d backward.
pub fn max_pool_2x2(x: &Tensor) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    x.reshape((b, c, h / 2, 2, w / 2, 2))?
        .max(D::Minus1)?
        .max(3)
}

/// A U-Net member.
#[derive(Debug, Clone)]
pub struct UNet {
    cfg: UNetConfig,
    down: Vec<Block>,
    bottleneck: Block,
    up: Vec<(Up, Block)>,
    head_mean: Conv2d,
    head_log_var: Conv2d,
}

impl UNet {
    pub fn new(vb: VarBuilder, cfg: &UNetConfig) -> Result<Self> {
        let b = cfg.base_channels;
        let mut down = Vec::new();
        let mut cin = 2;
        for level in 0..cfg.depth {
            let cout = b << level;
            down.push(Block::new(vb.pp(format!("down.{level}")), cin, cout)?);
            cin = cout;
        }
        let bottleneck = Block::new(vb.pp("bottleneck"), cin, b << cfg.depth)?;
        let mut up = Vec::new();
        for level in (0..cfg.depth).rev() {
            let cout = b << level;
            let step = Up::new(vb.pp(format!("up.{level}")), cfg.upsample, cout * 2, cout)?;
            let block = Block::new(vb.pp(format!("up.{level}.block")), cout * 2, cout)?;
            up.push((step, block));
        }
        let one = Conv2dConfig::default();
        Ok(UNet {
            cfg: cfg.clone(),
            down,
            bottleneck,
            up,
            head_mean: candle_nn::conv2d(b, 1, 1, one, vb.pp("head_mean"))?,
            head_log_var: candle_nn::conv2d(b, 1, 1, one, vb.pp("head_log_var"))?,
        })
    }

    pub fn config(&self) -> &UNetConfig {
        &self.cfg
    }

    /// The layers, for the inference path ([`super::fast::FastUNet`]).
    pub fn parts(&self) -> UNetParts<'_> {
        UNetParts {
            down: self.down.iter().map(Block::parts).collect(),
            bottleneck: self.bottleneck.parts(),
            up: self
                .up
                .iter()
                .map(|(u, b)| (u.parts(), b.parts()))
                .collect(),
            head_mean: &self.head_mean,
            head_log_var: &self.head_log_var,
        }
    }

    /// (mean, log-variance), each (batch, 1, H, W), from input (batch, 2, H, W) at the padded size.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Result<(Tensor, Tensor)> {
        let mut skips = Vec::with_capacity(self.down.len());
        let mut h = x.clone();
        for block in &self.down {
            h = block.forward_t(&h, train)?;
            skips.push(h.clone());
            h = max_pool_2x2(&h)?;
        }
        h = self.bottleneck.forward_t(&h, train)?;
        for ((step, block), skip) in self.up.iter().zip(skips.iter().rev()) {
            let upsampled = step.forward_t(&h, train)?;
            h = block.forward_t(&Tensor::cat(&[&upsampled, skip], 1)?, train)?;
        }
        let mean = self.head_mean.forward(&h)?;
        let log_var = self
            .head_log_var
            .forward(&h)?
            .clamp(LOG_VAR_MIN, LOG_VAR_MAX)?;
        Ok((mean, log_var))
    }
}
