//! Per-channel operations of the training path as candle custom ops with their backward pass:
//! a bias added to every pixel of a channel ([`add_channel_bias`]) and BatchNorm over the batch's
//! statistics ([`batch_norm_train`]). candle's own versions broadcast, transpose and reduce over
//! strided dimensions, and their backward passes were a third of a training step (measured); here
//! each is one or two passes over contiguous channel planes.
//!
//! BatchNorm follows candle_nn 0.11.1's `BatchNorm::forward_train` exactly: the batch's mean and
//! biased variance per channel normalise, the running mean and the running variance (unbiased,
//! `n / (n - 1)`) move by `momentum`.

use super::conv::{Element, by_dtype, storage_values};
use candle_core::backend::BackendStorage;
use candle_core::{
    CpuStorage, CustomOp1, CustomOp2, CustomOp3, DType, Error, Layout, Result, Shape, Tensor, Var,
};

fn values<'a, T: Element>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [T]> {
    storage_values(s, l, "channel op", what)
}

/// (batch, channels, pixels per plane) of a (B, C, H, W) layout.
fn planes(l: &Layout) -> Result<(usize, usize, usize)> {
    let (b, c, h, w) = l.shape().dims4()?;
    Ok((b, c, h * w))
}

/// `per_channel` must hold one value per channel.
fn check_channels(l: &Layout, c: usize, what: &str) -> Result<()> {
    if l.shape().elem_count() != c || l.shape().rank() != 1 {
        return Err(Error::Msg(format!(
            "channel op: the {what} has shape {:?}, not ({c})",
            l.shape().dims()
        )));
    }
    Ok(())
}

/// Per channel, the plane slices of every image: `f(channel, [plane of image 0, ...])`.
fn channel_planes<T: Copy>(
    x: &[T],
    (b, c, p): (usize, usize, usize),
    channel: usize,
) -> impl Iterator<Item = &[T]> {
    (0..b).map(move |i| &x[(i * c + channel) * p..(i * c + channel + 1) * p])
}

/// Mean and biased variance of every channel (two passes, for precision).
fn stats<T: Element>(x: &[T], dims: (usize, usize, usize)) -> Vec<(T, T)> {
    let (b, c, p) = dims;
    let n = T::from_usize((b * p).max(1)).unwrap_or_else(T::one);
    (0..c)
        .map(|ch| {
            let mut sum = T::zero();
            for plane in channel_planes(x, dims, ch) {
                sum += plane.iter().fold(T::zero(), |a, &v| a + v);
            }
            let mean = sum / n;
            let mut sq = T::zero();
            for plane in channel_planes(x, dims, ch) {
                sq += plane
                    .iter()
                    .fold(T::zero(), |a, &v| a + (v - mean) * (v - mean));
            }
            (mean, sq / n)
        })
        .collect()
}

/// x + b[channel].
struct ChannelBias;

fn bias_fwd<T: Element>(
    xs: &CpuStorage,
    xl: &Layout,
    bs: &CpuStorage,
    bl: &Layout,
) -> Result<(CpuStorage, Shape)> {
    let dims = planes(xl)?;
    check_channels(bl, dims.1, "bias")?;
    let (x, bias) = (values::<T>(xs, xl, "input")?, values::<T>(bs, bl, "bias")?);
    let mut y = x.to_vec();
    for (k, plane) in y.chunks_mut(dims.2.max(1)).enumerate() {
        let b = bias[k % dims.1];
        plane.iter_mut().for_each(|v| *v += b);
    }
    Ok((T::storage(y), xl.shape().clone()))
}

impl CustomOp2 for ChannelBias {
    fn name(&self) -> &'static str {
        "channel-bias"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        bs: &CpuStorage,
        bl: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        by_dtype!("channel op", xs, bias_fwd(xs, xl, bs, bl))
    }

    fn bwd(
        &self,
        _x: &Tensor,
        _b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let sums = grad.contiguous()?.apply_op1_no_bwd(&ChannelSums)?;
        Ok((Some(grad.clone()), Some(sums)))
    }
}

/// Σ over the batch and the pixels, per channel: (C).
struct ChannelSums;

fn sums_fwd<T: Element>(s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
    let dims = planes(l)?;
    let x = values::<T>(s, l, "gradient")?;
    let sums: Vec<T> = (0..dims.1)
        .map(|ch| {
            channel_planes(x, dims, ch)
                .map(|plane| plane.iter().fold(T::zero(), |a, &v| a + v))
                .fold(T::zero(), |a, v| a + v)
        })
        .collect();
    Ok((T::storage(sums), Shape::from(dims.1)))
}

impl CustomOp1 for ChannelSums {
    fn name(&self) -> &'static str {
        "channel-sums"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        by_dtype!("channel op", s, sums_fwd(s, l))
    }
}

/// `x` (B, C, H, W) plus `bias` (C) on every pixel of each channel, differentiable in both.
pub fn add_channel_bias(x: &Tensor, bias: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op2(&bias.contiguous()?, ChannelBias)
}

/// Mean and biased variance per channel: (2, C).
struct ChannelStats;

fn stats_fwd<T: Element>(s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
    let dims = planes(l)?;
    let st = stats(values::<T>(s, l, "input")?, dims);
    let mut out: Vec<T> = st.iter().map(|s| s.0).collect();
    out.extend(st.iter().map(|s| s.1));
    Ok((T::storage(out), Shape::from((2, dims.1))))
}

impl CustomOp1 for ChannelStats {
    fn name(&self) -> &'static str {
        "channel-stats"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        by_dtype!("channel op", s, stats_fwd(s, l))
    }
}

/// BatchNorm over the batch's statistics: (x - mean) / sqrt(var + eps) * gamma + beta. The
/// statistics (mean, biased variance per channel) are computed once, before the op, and kept for
/// its backward pass.
struct BatchNormTrain {
    eps: f64,
    stats: Vec<(f64, f64)>,
}

/// The statistics of channel `ch`, as `T`, and 1 / sqrt(var + eps).
fn channel_stats<T: Element>(stats: &[(f64, f64)], ch: usize, eps: f64) -> Result<(T, T)> {
    let (mean, var) = stats.get(ch).copied().ok_or_else(|| {
        Error::Msg(format!(
            "channel op: no statistics for channel {ch} ({} given)",
            stats.len()
        ))
    })?;
    let inv_std = 1.0 / (var + eps).sqrt();
    Ok((
        T::from_f64(mean).unwrap_or_else(T::zero),
        T::from_f64(inv_std).unwrap_or_else(T::one),
    ))
}

fn bn_fwd<T: Element>(
    op: &BatchNormTrain,
    (xs, xl): (&CpuStorage, &Layout),
    (gs, gl): (&CpuStorage, &Layout),
    (bs, bl): (&CpuStorage, &Layout),
) -> Result<(CpuStorage, Shape)> {
    let dims = planes(xl)?;
    check_channels(gl, dims.1, "BatchNorm weight")?;
    check_channels(bl, dims.1, "BatchNorm bias")?;
    let x = values::<T>(xs, xl, "input")?;
    let (gamma, beta) = (
        values::<T>(gs, gl, "BatchNorm weight")?,
        values::<T>(bs, bl, "BatchNorm bias")?,
    );
    let mut y = x.to_vec();
    for (k, plane) in y.chunks_mut(dims.2.max(1)).enumerate() {
        let ch = k % dims.1;
        let (mean, inv_std) = channel_stats::<T>(&op.stats, ch, op.eps)?;
        let scale = gamma[ch] * inv_std;
        let shift = beta[ch] - mean * scale;
        plane.iter_mut().for_each(|v| *v = *v * scale + shift);
    }
    Ok((T::storage(y), xl.shape().clone()))
}

impl CustomOp3 for BatchNormTrain {
    fn name(&self) -> &'static str {
        "batch-norm-train"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
        bs: &CpuStorage,
        bl: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        by_dtype!("channel op", xs, bn_fwd(self, (xs, xl), (gs, gl), (bs, bl)))
    }

    fn bwd(
        &self,
        x: &Tensor,
        gamma: &Tensor,
        _beta: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let packed = x.apply_op3_no_bwd(gamma, &grad.contiguous()?, &BatchNormGrad(self))?;
        let (n, c) = (x.elem_count(), gamma.elem_count());
        let grad_x = packed.narrow(0, 0, n)?.reshape(x.shape())?;
        let grad_gamma = packed.narrow(0, n, c)?;
        let grad_beta = packed.narrow(0, n + c, c)?;
        Ok((Some(grad_x), Some(grad_gamma), Some(grad_beta)))
    }
}

/// The gradients of [`BatchNormTrain`] from (x, gamma, output gradient), packed into one vector:
/// the input's, then gamma's, then beta's.
struct BatchNormGrad<'a>(&'a BatchNormTrain);

fn bn_grad<T: Element>(
    op: &BatchNormTrain,
    (xs, xl): (&CpuStorage, &Layout),
    (gs, gl): (&CpuStorage, &Layout),
    (ds, dl): (&CpuStorage, &Layout),
) -> Result<(CpuStorage, Shape)> {
    let dims = planes(xl)?;
    let (b, c, p) = dims;
    check_channels(gl, c, "BatchNorm weight")?;
    if dl.shape() != xl.shape() {
        return Err(Error::Msg(format!(
            "channel op: output gradient {:?} for an input {:?}",
            dl.shape().dims(),
            xl.shape().dims()
        )));
    }
    let x = values::<T>(xs, xl, "input")?;
    let gamma = values::<T>(gs, gl, "BatchNorm weight")?;
    let g = values::<T>(ds, dl, "output gradient")?;
    let n = T::from_usize((b * p).max(1)).unwrap_or_else(T::one);
    let mut out = vec![T::zero(); x.len() + 2 * c];
    for ch in 0..c {
        let (mean, inv_std) = channel_stats::<T>(&op.stats, ch, op.eps)?;
        let (mut d_beta, mut d_gamma) = (T::zero(), T::zero());
        for i in 0..b {
            let at = (i * c + ch) * p;
            for (&gv, &xv) in g[at..at + p].iter().zip(&x[at..at + p]) {
                d_beta += gv;
                d_gamma += gv * (xv - mean) * inv_std;
            }
        }
        let k = gamma[ch] * inv_std;
        let (mean_g, mean_gx) = (d_beta / n, d_gamma / n);
        for i in 0..b {
            let at = (i * c + ch) * p;
            for q in at..at + p {
                let x_hat = (x[q] - mean) * inv_std;
                out[q] = k * (g[q] - mean_g - x_hat * mean_gx);
            }
        }
        out[x.len() + ch] = d_gamma;
        out[x.len() + c + ch] = d_beta;
    }
    Ok((T::storage(out), Shape::from(x.len() + 2 * c)))
}

impl CustomOp3 for BatchNormGrad<'_> {
    fn name(&self) -> &'static str {
        "batch-norm-train-grad"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
        ds: &CpuStorage,
        dl: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        by_dtype!(
            "channel op",
            xs,
            bn_grad(self.0, (xs, xl), (gs, gl), (ds, dl))
        )
    }
}

/// A BatchNorm layer's state for training: its affine parameters and its running statistics
/// (the same variables as candle_nn's `BatchNorm`, so that saving the weights saves them).
pub struct BatchNormState<'a> {
    pub gamma: &'a Tensor,
    pub beta: &'a Tensor,
    pub running_mean: Var,
    pub running_var: Var,
    pub eps: f64,
    pub momentum: f64,
}

/// BatchNorm of `x` (B, C, H, W) over the batch's statistics, differentiable in `x`, gamma and
/// beta; moves the running statistics as candle_nn's `forward_train` does.
pub fn batch_norm_train(x: &Tensor, bn: &BatchNormState<'_>) -> Result<Tensor> {
    let x = x.contiguous()?;
    let (b, _, h, w) = x.dims4()?;
    let st = x.apply_op1_no_bwd(&ChannelStats)?;
    let (mean, var) = (st.get(0)?, st.get(1)?);
    let n = (b * h * w) as f64;
    let m = bn.momentum;
    let running_mean = ((bn.running_mean.as_tensor() * (1.0 - m))? + (mean * m)?)?;
    bn.running_mean.set(&running_mean)?;
    let unbiased = if n > 1.0 { n / (n - 1.0) } else { 1.0 };
    let running_var = ((bn.running_var.as_tensor() * (1.0 - m))? + (var * (m * unbiased))?)?;
    bn.running_var.set(&running_var)?;
    let stats = st.to_dtype(DType::F64)?.to_vec2::<f64>()?;
    let stats = stats[0]
        .iter()
        .copied()
        .zip(stats[1].iter().copied())
        .collect();
    x.apply_op3(
        &bn.gamma.contiguous()?,
        &bn.beta.contiguous()?,
        BatchNormTrain { eps: bn.eps, stats },
    )
}
