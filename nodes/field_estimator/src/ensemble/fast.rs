//! The inference path of a trained member: the same U-Net as [`UNet::forward_t`] with
//! `train = false`, without candle's per-operation tensors.
//!
//! BatchNorm is folded into the preceding convolution (`w' = w g / sqrt(v + eps)`,
//! `b' = (b - m) g / sqrt(v + eps) + beta`), so each block is two (conv3x3 + bias + ReLU). An
//! activation is a (pixels x channels) column-major matrix: one contiguous plane per channel. A
//! 3x3 convolution is [`super::direct::conv_direct`] (vectors of output pixels, bias and ReLU
//! applied as they are stored, rows in parallel), or [`super::conv::conv_window`] (im2col times
//! the folded weights) when the output channels are not a multiple of 8; the decoder's
//! upsampling is a nearest-neighbour copy then such a convolution, or (the first format) a 2x2
//! stride-2 transposed convolution as a (pixels x in) x (in x 4 out) product and a pixel shuffle. The
//! products go through nalgebra to `matrixmultiply`'s packed f32 kernels (AVX-512 where the CPU
//! has it). At full resolution only the grid's window is computed past the last
//! upsampling, not the zero padding around it ([`FastUNet::forward_window_until`]). A forward
//! pass can be stopped between two blocks. Measured against
//! candle and ONNX Runtime in BENCHMARKS.md; checked against candle's forward in the tests.

use super::conv::{conv_window, weight_matrix};
use super::direct::{DirectWeights, conv_direct};
use super::unet::{LOG_VAR_MAX, LOG_VAR_MIN, UNet, UpParts};
use crate::Stop;
use candle_core::{DType, Result, Tensor};
use candle_nn::{BatchNorm, Conv2d, ConvTranspose2d};
use nalgebra::DMatrix;

/// Channel planes of a square `side x side` image: column `c` is channel `c`, row-major pixels.
#[derive(Debug, Clone)]
struct Planes {
    side: usize,
    data: DMatrix<f32>,
}

fn values(t: &Tensor) -> Result<Vec<f32>> {
    t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()
}

/// A 3x3 convolution with its BatchNorm folded in, followed by ReLU.
#[derive(Debug, Clone)]
struct ConvBnRelu {
    cin: usize,
    /// (9 cin x cout): row `shift * cin + channel`, shift = 3 dr + dc.
    w: DMatrix<f32>,
    b: Vec<f32>,
    /// The same weights for [`conv_direct`] (`None` if the output channels are not a multiple
    /// of its group).
    direct: Option<DirectWeights>,
}

impl ConvBnRelu {
    fn new(conv: &Conv2d, bn: &BatchNorm) -> Result<Self> {
        let dims = conv.weight().dims4()?;
        let (cout, cin) = (dims.0, dims.1);
        let w = values(conv.weight())?;
        let bias = match conv.bias() {
            Some(b) => values(b)?,
            None => vec![0.0; cout],
        };
        let (mean, var) = (values(bn.running_mean())?, values(bn.running_var())?);
        let (gamma, beta) = match bn.weight_and_bias() {
            Some((g, b)) => (values(g)?, values(b)?),
            None => (vec![1.0; cout], vec![0.0; cout]),
        };
        let eps = bn.eps() as f32;
        let scale: Vec<f32> = (0..cout)
            .map(|o| gamma[o] / (var[o] + eps).sqrt())
            .collect();
        let mut folded = weight_matrix(&w, cout, cin);
        for (o, mut column) in folded.column_iter_mut().enumerate() {
            column *= scale[o];
        }
        let b: Vec<f32> = (0..cout)
            .map(|o| (bias[o] - mean[o]) * scale[o] + beta[o])
            .collect();
        let direct = DirectWeights::new(&folded, &b);
        Ok(ConvBnRelu {
            cin,
            w: folded,
            b,
            direct,
        })
    }

    fn forward(&self, x: &Planes) -> Planes {
        self.forward_window(x, (0, x.side))
    }

    /// The output pixels in rows and columns `[a, b)` only.
    fn forward_window(&self, x: &Planes, (a, b): (usize, usize)) -> Planes {
        let window = ((a, b), (a, b));
        if let Some(direct) = &self.direct
            && let Some(data) = conv_direct(x.data.as_slice(), (x.side, x.side), window, direct)
        {
            return Planes { side: b - a, data };
        }
        let data = conv_window(
            x.data.as_slice(),
            self.cin,
            (x.side, x.side),
            window,
            &self.w,
            Some(&self.b),
        );
        Planes { side: b - a, data }
    }
}

#[derive(Debug, Clone)]
struct FastBlock(ConvBnRelu, ConvBnRelu);

impl FastBlock {
    fn forward(&self, x: &Planes) -> Planes {
        let h = self.0.forward(x);
        self.1.forward(&h)
    }

    /// The block's output in rows and columns `[o, o + s)` only: the first convolution on that
    /// window grown by the second's one-pixel reach (within the image), the second on the window.
    fn forward_window(&self, x: &Planes, (o, s): (usize, usize)) -> Planes {
        let (a, b) = (o.saturating_sub(1), (o + s + 1).min(x.side));
        let h = self.0.forward_window(x, (a, b));
        self.1.forward_window(&h, (o - a, o - a + s))
    }
}

/// The square window `[o, o + s)` of every plane.
fn crop(x: &Planes, (o, s): (usize, usize)) -> Planes {
    let mut data = DMatrix::zeros(s * s, x.data.ncols());
    for (src, mut dst) in x.data.column_iter().zip(data.column_iter_mut()) {
        for r in 0..s {
            for c in 0..s {
                dst[r * s + c] = src[(o + r) * x.side + o + c];
            }
        }
    }
    Planes { side: s, data }
}

/// 2x2 max-pool, stride 2.
fn max_pool(x: &Planes) -> Planes {
    let (side, half) = (x.side, x.side / 2);
    let mut data = DMatrix::zeros(half * half, x.data.ncols());
    for (src, mut dst) in x.data.column_iter().zip(data.column_iter_mut()) {
        for r in 0..half {
            for c in 0..half {
                let i = 2 * r * side + 2 * c;
                dst[r * half + c] = src[i]
                    .max(src[i + 1])
                    .max(src[i + side])
                    .max(src[i + side + 1]);
            }
        }
    }
    Planes { side: half, data }
}

/// 2x2 stride-2 transposed convolution.
#[derive(Debug, Clone)]
struct FastTConv {
    cout: usize,
    /// (cin x 4 cout): column `4 o + 2 ki + kj`.
    w: DMatrix<f32>,
    b: Vec<f32>,
}

impl FastTConv {
    fn new(t: &ConvTranspose2d) -> Result<Self> {
        let (cin, cout, _, _) = t.weight().dims4()?;
        let w = values(t.weight())?;
        let b = match t.bias() {
            Some(b) => values(b)?,
            None => vec![0.0; cout],
        };
        // Weight (cin, cout, 2, 2): entry [ci][o][ki][kj] is at ((ci cout + o) 2 + ki) 2 + kj.
        let w = DMatrix::from_fn(cin, 4 * cout, |ci, k| w[ci * cout * 4 + k]);
        Ok(FastTConv { cout, w, b })
    }

    fn forward(&self, x: &Planes) -> Planes {
        let (side, out_side) = (x.side, 2 * x.side);
        let y = &x.data * &self.w;
        let mut data = DMatrix::zeros(out_side * out_side, self.cout);
        for (o, mut dst) in data.column_iter_mut().enumerate() {
            for k in 0..4 {
                let (ki, kj) = (k / 2, k % 2);
                let src = y.column(4 * o + k);
                for r in 0..side {
                    for c in 0..side {
                        dst[(2 * r + ki) * out_side + 2 * c + kj] = src[r * side + c] + self.b[o];
                    }
                }
            }
        }
        Planes {
            side: out_side,
            data,
        }
    }
}

/// Nearest-neighbour upsampling by 2.
fn nearest_2x(x: &Planes) -> Planes {
    let (side, out_side) = (x.side, 2 * x.side);
    let mut data = DMatrix::zeros(out_side * out_side, x.data.ncols());
    for (src, mut dst) in x.data.column_iter().zip(data.column_iter_mut()) {
        for r in 0..out_side {
            for c in 0..out_side {
                dst[r * out_side + c] = src[(r / 2) * side + c / 2];
            }
        }
    }
    Planes {
        side: out_side,
        data,
    }
}

/// A decoder's upsampling step.
#[derive(Debug, Clone)]
enum FastUp {
    Transposed(FastTConv),
    NearestConv(ConvBnRelu),
}

impl FastUp {
    fn new(parts: &UpParts) -> Result<Self> {
        Ok(match parts {
            UpParts::Transposed(t) => FastUp::Transposed(FastTConv::new(t)?),
            UpParts::NearestConv(conv, bn) => FastUp::NearestConv(ConvBnRelu::new(conv, bn)?),
        })
    }

    fn forward(&self, x: &Planes) -> Planes {
        match self {
            FastUp::Transposed(t) => t.forward(x),
            FastUp::NearestConv(conv) => conv.forward(&nearest_2x(x)),
        }
    }
}

/// A 1x1 convolution to one channel.
#[derive(Debug, Clone)]
struct Head {
    w: DMatrix<f32>,
    b: f32,
}

impl Head {
    fn new(conv: &Conv2d) -> Result<Self> {
        let w = values(conv.weight())?;
        let b = match conv.bias() {
            Some(b) => values(b)?.first().copied().unwrap_or(0.0),
            None => 0.0,
        };
        Ok(Head {
            w: DMatrix::from_vec(w.len(), 1, w),
            b,
        })
    }

    fn forward(&self, x: &Planes) -> Vec<f32> {
        (&x.data * &self.w).iter().map(|v| v + self.b).collect()
    }
}

/// Why a forward pass gave no maps.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForwardError {
    #[error("the input has {found} values, the network takes {expected}")]
    InputSize { expected: usize, found: usize },
    #[error("a window of {size} pixels at {offset} does not fit the {padded}-pixel input")]
    Window {
        offset: usize,
        size: usize,
        padded: usize,
    },
    #[error("stopped")]
    Stopped,
}

/// A member ready for fast inference (weights copied out of the candle network).
#[derive(Debug, Clone)]
pub struct FastUNet {
    padded: usize,
    down: Vec<FastBlock>,
    bottleneck: FastBlock,
    up: Vec<(FastUp, FastBlock)>,
    head_mean: Head,
    head_log_var: Head,
}

impl FastUNet {
    pub fn new(net: &UNet) -> Result<Self> {
        let cfg = net.config();
        let levels = 1usize << cfg.depth;
        if cfg.padded_size < levels || !cfg.padded_size.is_multiple_of(levels) {
            return Err(candle_core::Error::Msg(format!(
                "padded_size {} is not a positive multiple of 2^depth = {levels} (depth {})",
                cfg.padded_size, cfg.depth
            )));
        }
        let parts = net.parts();
        let block = |b: &super::unet::BlockParts| -> Result<FastBlock> {
            Ok(FastBlock(
                ConvBnRelu::new(b.conv1, b.bn1)?,
                ConvBnRelu::new(b.conv2, b.bn2)?,
            ))
        };
        Ok(FastUNet {
            padded: net.config().padded_size,
            down: parts.down.iter().map(block).collect::<Result<_>>()?,
            bottleneck: block(&parts.bottleneck)?,
            up: parts
                .up
                .iter()
                .map(|(u, b)| Ok((FastUp::new(u)?, block(b)?)))
                .collect::<Result<_>>()?,
            head_mean: Head::new(parts.head_mean)?,
            head_log_var: Head::new(parts.head_log_var)?,
        })
    }

    /// Padded side of the input.
    pub fn padded_size(&self) -> usize {
        self.padded
    }

    /// (mean, log-variance) maps, each `P x P` row-major, of the input planes `[mask, values]`
    /// (`2 P^2` values: the mask plane then the values plane, as [`super::encode`] lays them out).
    pub fn forward(
        &self,
        input: &[f32],
    ) -> std::result::Result<(Vec<f32>, Vec<f32>), ForwardError> {
        self.forward_window_until(input, (0, self.padded), &|| false)
    }

    /// The (mean, log-variance) maps in rows and columns `[o, o + s)` of the padded frame only
    /// (`s x s` row-major each: the grid inside its padding), giving up between two blocks once
    /// `stop` returns true. The same values as the window of [`FastUNet::forward`]; the last
    /// level's two convolutions and the heads run on the window (grown by one pixel for the
    /// first), not on the whole frame.
    pub fn forward_window_until(
        &self,
        input: &[f32],
        (o, s): (usize, usize),
        stop: Stop<'_>,
    ) -> std::result::Result<(Vec<f32>, Vec<f32>), ForwardError> {
        let p = self.padded;
        if input.len() != 2 * p * p {
            return Err(ForwardError::InputSize {
                expected: 2 * p * p,
                found: input.len(),
            });
        }
        if s == 0 || o + s > p {
            return Err(ForwardError::Window {
                offset: o,
                size: s,
                padded: p,
            });
        }
        let check = || {
            if stop() {
                Err(ForwardError::Stopped)
            } else {
                Ok(())
            }
        };
        let mut h = Planes {
            side: p,
            data: DMatrix::from_column_slice(p * p, 2, input),
        };
        let mut skips = Vec::with_capacity(self.down.len());
        for block in &self.down {
            check()?;
            h = block.forward(&h);
            let pooled = max_pool(&h);
            skips.push(h);
            h = pooled;
        }
        check()?;
        h = self.bottleneck.forward(&h);
        if self.up.is_empty() {
            h = crop(&h, (o, s));
        }
        let levels = self.up.len();
        for (level, ((step, block), skip)) in self.up.iter().zip(skips.iter().rev()).enumerate() {
            check()?;
            let up = step.forward(&h);
            let pixels = up.data.nrows();
            let (cu, cs) = (up.data.ncols(), skip.data.ncols());
            let mut cat = Vec::with_capacity(pixels * (cu + cs));
            cat.extend_from_slice(up.data.as_slice());
            cat.extend_from_slice(skip.data.as_slice());
            let joined = Planes {
                side: up.side,
                data: DMatrix::from_vec(pixels, cu + cs, cat),
            };
            h = if level + 1 == levels {
                block.forward_window(&joined, (o, s))
            } else {
                block.forward(&joined)
            };
        }
        let mean = self.head_mean.forward(&h);
        let log_var = self
            .head_log_var
            .forward(&h)
            .into_iter()
            .map(|v| v.clamp(LOG_VAR_MIN as f32, LOG_VAR_MAX as f32))
            .collect();
        Ok((mean, log_var))
    }
}
