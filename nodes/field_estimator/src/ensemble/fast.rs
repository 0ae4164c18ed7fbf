//! The inference path of a trained member: the same U-Net as [`UNet::forward_t`] with
//! `train = false`, without candle's per-operation tensors.
//!
//! BatchNorm is folded into the preceding convolution (`w' = w g / sqrt(v + eps)`,
//! `b' = (b - m) g / sqrt(v + eps) + beta`), so each block is two (conv3x3 + bias + ReLU). An
//! activation is a [`Frame`]: one plane per channel with a zero border, laid out as the direct
//! convolution reads its input, so that each convolution writes straight into the next one's
//! input and each encoder level straight into its half of the decoder's concatenation (the
//! max-pool reads it there): no activation is copied between layers. A 3x3 convolution is
//! [`super::direct::conv_frame`] (vectors of output pixels, bias and ReLU applied as they are
//! stored, rows in parallel), or [`super::conv::conv_window`] (im2col times the folded weights)
//! when the output channels are not a multiple of 8; the decoder's upsampling is a
//! nearest-neighbour copy then such a convolution, or (the first format) a 2x2 stride-2
//! transposed convolution as a (pixels x in) x (in x 4 out) product and a pixel shuffle. The
//! products go through nalgebra to `matrixmultiply`'s packed f32 kernels (AVX-512 where the CPU
//! has it). At full resolution only the grid's window is computed past the last upsampling, not
//! the zero padding around it ([`FastUNet::forward_window_until`]). A forward pass can be
//! stopped between two blocks. Measured against candle and ONNX Runtime in BENCHMARKS.md;
//! checked against candle's forward in the tests.

use super::conv::{conv_window, weight_matrix};
use super::direct::{Dest, DirectWeights, Frame, conv_frame};
use super::unet::{LOG_VAR_MAX, LOG_VAR_MIN, UNet, UpParts};
use crate::Stop;
use candle_core::{DType, Result, Tensor};
use candle_nn::{BatchNorm, Conv2d, ConvTranspose2d};
use nalgebra::DMatrix;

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

    fn cout(&self) -> usize {
        self.w.ncols()
    }

    /// The convolution of channels `[first, first + cin)` of `x`, output pixels in rows and
    /// columns `[a, b)` of its image, into `dest`; `None` if the shapes do not fit.
    fn run(&self, x: &Frame, first: usize, (a, b): (usize, usize), dest: Dest<'_>) -> Option<()> {
        if let Some(direct) = &self.direct {
            return conv_frame(x, first, (a, b), direct, dest);
        }
        let side = x.side();
        let planes = x.window_planes((first, self.cin), (0, side));
        let window = ((a, b), (a, b));
        let y = conv_window(
            &planes,
            self.cin,
            (side, side),
            window,
            &self.w,
            Some(&self.b),
        );
        match dest {
            Dest::Planes(m) => {
                if m.shape() != y.shape() {
                    return None;
                }
                *m = y;
            }
            Dest::Frame(f, at) => {
                let s = b - a;
                if f.side() != s || at + y.ncols() > f.channels() {
                    return None;
                }
                for (o, plane) in y.column_iter().enumerate() {
                    for r in 0..s {
                        f.row_mut(at + o, r)
                            .copy_from_slice(&plane.as_slice()[r * s..(r + 1) * s]);
                    }
                }
            }
        }
        Some(())
    }
}

#[derive(Debug, Clone)]
struct FastBlock(ConvBnRelu, ConvBnRelu);

impl FastBlock {
    fn cout(&self) -> usize {
        self.1.cout()
    }

    /// The block on the whole of `x`, into `dest`'s channels from `at` on.
    fn run(&self, x: &Frame, dest: &mut Frame, at: usize) -> Option<()> {
        let side = x.side();
        let mut h = Frame::zeros(self.0.cout(), side);
        self.0.run(x, 0, (0, side), Dest::Frame(&mut h, 0))?;
        self.1.run(&h, 0, (0, side), Dest::Frame(dest, at))
    }

    /// The block's output in rows and columns `[o, o + s)` only: the first convolution on that
    /// window grown by the second's one-pixel reach (within the image; the frame of that window
    /// is zero outside it, as the image is), the second on the window.
    /// (`s^2` pixels x channels, column-major: one row-major plane per channel).
    fn run_window(&self, x: &Frame, (o, s): (usize, usize)) -> Option<DMatrix<f32>> {
        let (a, b) = (o.saturating_sub(1), (o + s + 1).min(x.side()));
        let mut h = Frame::zeros(self.0.cout(), b - a);
        self.0.run(x, 0, (a, b), Dest::Frame(&mut h, 0))?;
        let mut data = DMatrix::zeros(s * s, self.cout());
        self.1
            .run(&h, 0, (o - a, o - a + s), Dest::Planes(&mut data))?;
        Some(data)
    }
}

/// 2x2 max-pool, stride 2, of `x`'s channels from `first` on, into every channel of `dest`.
fn max_pool(x: &Frame, first: usize, dest: &mut Frame) {
    for ch in 0..dest.channels() {
        for r in 0..dest.side() {
            let (top, bottom) = (x.row(first + ch, 2 * r), x.row(first + ch, 2 * r + 1));
            let out = dest.row_mut(ch, r);
            for (c, v) in out.iter_mut().enumerate() {
                *v = top[2 * c]
                    .max(top[2 * c + 1])
                    .max(bottom[2 * c])
                    .max(bottom[2 * c + 1]);
            }
        }
    }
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

    /// The upsampled `x` into `dest`'s channels from `at` on.
    fn run(&self, x: &Frame, dest: &mut Frame, at: usize) -> Option<()> {
        let (side, cin) = (x.side(), x.channels());
        if cin != self.w.nrows() || dest.side() != 2 * side || at + self.cout > dest.channels() {
            return None;
        }
        let planes = DMatrix::from_vec(side * side, cin, x.window_planes((0, cin), (0, side)));
        let y = &planes * &self.w;
        for o in 0..self.cout {
            for k in 0..4 {
                let (ki, kj) = (k / 2, k % 2);
                let src = y.column(4 * o + k);
                for r in 0..side {
                    let dst = dest.row_mut(at + o, 2 * r + ki);
                    for c in 0..side {
                        dst[2 * c + kj] = src[r * side + c] + self.b[o];
                    }
                }
            }
        }
        Some(())
    }
}

/// Nearest-neighbour upsampling by 2.
fn nearest_2x(x: &Frame) -> Frame {
    let mut out = Frame::zeros(x.channels(), 2 * x.side());
    for ch in 0..x.channels() {
        for r in 0..x.side() {
            for half in 0..2 {
                let dst = out.row_mut(ch, 2 * r + half);
                for (pair, &v) in dst.chunks_exact_mut(2).zip(x.row(ch, r)) {
                    pair.fill(v);
                }
            }
        }
    }
    out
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

    fn cout(&self) -> usize {
        match self {
            FastUp::Transposed(t) => t.cout,
            FastUp::NearestConv(conv) => conv.cout(),
        }
    }

    /// The upsampled `x` into `dest`'s channels from `at` on.
    fn run(&self, x: &Frame, dest: &mut Frame, at: usize) -> Option<()> {
        match self {
            FastUp::Transposed(t) => t.run(x, dest, at),
            FastUp::NearestConv(conv) => {
                let up = nearest_2x(x);
                conv.run(&up, 0, (0, up.side()), Dest::Frame(dest, at))
            }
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

    fn forward(&self, x: &DMatrix<f32>) -> Vec<f32> {
        (x * &self.w).iter().map(|v| v + self.b).collect()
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
    #[error("the {0} layer's shapes do not fit together")]
    Shape(String),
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
        if parts.down.len() != parts.up.len() {
            return Err(candle_core::Error::Msg(format!(
                "{} encoder levels and {} decoder levels",
                parts.down.len(),
                parts.up.len()
            )));
        }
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
        let shape = |layer: &str| ForwardError::Shape(layer.to_string());
        let mut h = Frame::from_planes(input, 2, p).ok_or_else(|| shape("input"))?;
        let levels = self.up.len();
        // Each encoder level writes its output straight into the channels of the decoder's
        // concatenation (after the upsampled ones), and the max-pool reads it from there.
        let mut skips = Vec::with_capacity(levels);
        for (i, block) in self.down.iter().enumerate() {
            check()?;
            let (up, _) = &self.up[levels - 1 - i];
            let (cu, side) = (up.cout(), h.side());
            let mut cat = Frame::zeros(cu + block.cout(), side);
            block
                .run(&h, &mut cat, cu)
                .ok_or_else(|| shape("encoder"))?;
            let mut pooled = Frame::zeros(block.cout(), side / 2);
            max_pool(&cat, cu, &mut pooled);
            skips.push(cat);
            h = pooled;
        }
        check()?;
        let mut bottom = Frame::zeros(self.bottleneck.cout(), h.side());
        self.bottleneck
            .run(&h, &mut bottom, 0)
            .ok_or_else(|| shape("bottleneck"))?;
        let mut h = bottom;
        let mut last = None;
        for (level, ((step, block), mut cat)) in
            self.up.iter().zip(skips.into_iter().rev()).enumerate()
        {
            check()?;
            step.run(&h, &mut cat, 0)
                .ok_or_else(|| shape("upsampling"))?;
            if level + 1 == levels {
                last = Some(
                    block
                        .run_window(&cat, (o, s))
                        .ok_or_else(|| shape("decoder"))?,
                );
            } else {
                let mut next = Frame::zeros(block.cout(), cat.side());
                block
                    .run(&cat, &mut next, 0)
                    .ok_or_else(|| shape("decoder"))?;
                h = next;
            }
        }
        let h = match last {
            Some(planes) => planes,
            None => {
                let c = h.channels();
                DMatrix::from_vec(s * s, c, h.window_planes((0, c), (o, s)))
            }
        };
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
