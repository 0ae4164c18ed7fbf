//! One Deep Ensemble member: a U-Net from [mask, values] to a mean and a log-variance map.
//!
//! Encoder: `depth` levels of (conv3x3 - BatchNorm - ReLU) x 2 then a 2x2 max-pool, channels
//! base, 2 base, ..., 2^(depth-1) base; a bottleneck block of 2^depth base channels; decoder:
//! 2x2 stride-2 transposed convolutions halving the channels, concatenated with the encoder's skip,
//! then a block; two 1x1 heads. The paper's network is base 32, depth 5 (bottleneck 1024); the
//! default here is base 8, depth 5 (about 1.95 M parameters), which trains on a 2-core CPU.
//!
//! The max-pool is a reshape and two `max` reductions, not candle's `max_pool2d`: candle 0.11.1's
//! max_pool2d backward scales a unique maximum's gradient by 1/4 (see the finite-difference test).

use candle_core::{D, Module, ModuleT, Result, Tensor};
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
}

impl Default for UNetConfig {
    fn default() -> Self {
        UNetConfig {
            base_channels: 8,
            depth: 5,
            padded_size: 128,
        }
    }
}

impl UNetConfig {
    /// The paper's network: base 32, depth 5, bottleneck 1024 (about 31 M parameters).
    pub fn paper() -> Self {
        UNetConfig {
            base_channels: 32,
            depth: 5,
            padded_size: 128,
        }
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
    pub up: Vec<(&'a ConvTranspose2d, BlockParts<'a>)>,
    pub head_mean: &'a Conv2d,
    pub head_log_var: &'a Conv2d,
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
        let bn = BatchNormConfig::default();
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
        let x = self
            .bn1
            .forward_t(&conv3x3(x, &self.conv1)?, train)?
            .relu()?;
        self.bn2
            .forward_t(&conv3x3(&x, &self.conv2)?, train)?
            .relu()
    }
}

/// 3x3 convolution (padding 1, stride 1) with candle's `Conv2d` weights, as one matrix product:
/// the nine shifted copies of the padded input stacked along the channels (im2col by `narrow` +
/// `cat`), times the weights as an (out, 9 in) matrix. Its backward pass is two matrix products
/// and the scatter of the shifts, which avoids candle 0.11.1's direct-loop transposed convolution
/// for the input gradient (a quarter of the training time, measured).
pub fn conv3x3(x: &Tensor, conv: &Conv2d) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    let weight = conv.weight();
    let out = weight.dim(0)?;
    let padded = x.pad_with_zeros(2, 1, 1)?.pad_with_zeros(3, 1, 1)?;
    let mut shifts = Vec::with_capacity(9);
    for dr in 0..3 {
        for dc in 0..3 {
            shifts.push(padded.narrow(2, dr, h)?.narrow(3, dc, w)?);
        }
    }
    let cols = Tensor::cat(&shifts, 1)?.reshape((b, 9 * c, h * w))?;
    // (out, in, 3, 3) -> (out, 3, 3, in) -> (out, 9 in), matching the (shift, channel) order.
    let wm = weight.permute((0, 2, 3, 1))?.reshape((out, 9 * c))?;
    let y = wm.broadcast_matmul(&cols)?.reshape((b, out, h, w))?;
    match conv.bias() {
        Some(bias) => y.broadcast_add(&bias.reshape((1, out, 1, 1))?),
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
        Some(bias) => y.broadcast_add(&bias.reshape((1, out, 1, 1))?),
        None => Ok(y),
    }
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
    up: Vec<(ConvTranspose2d, Block)>,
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
            let tconv = candle_nn::conv_transpose2d(
                cout * 2,
                cout,
                2,
                ConvTranspose2dConfig {
                    stride: 2,
                    ..Default::default()
                },
                vb.pp(format!("up.{level}.tconv")),
            )?;
            let block = Block::new(vb.pp(format!("up.{level}.block")), cout * 2, cout)?;
            up.push((tconv, block));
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
            up: self.up.iter().map(|(t, b)| (t, b.parts())).collect(),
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
        for ((tconv, block), skip) in self.up.iter().zip(skips.iter().rev()) {
            let upsampled = tconv2x2(&h, tconv)?;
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
