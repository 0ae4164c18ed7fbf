//! A member's training step written out: the forward pass of [`super::unet::UNet::forward_t`] in
//! training, the loss [`super::train::nll`] on the cropped grid, every gradient by hand, and
//! candle_nn's AdamW, over plain buffers. It is the same computation as candle's graph (the tests
//! hold the two to each other, step by step), without a tensor, a copy and a zeroed buffer per
//! operation: under candle's graph the convolutions' share of a step was about a third, the
//! rest its copies, elementwise kernels and allocations (BENCHMARKS.md).
//!
//! Activations are (batch, channels, rows, columns), one contiguous plane per channel. A 3x3
//! convolution's forward pass, its input gradient (the convolution of the output gradient with
//! the weights turned by 180 degrees, channels swapped) and its weight gradient run on direct
//! kernels ([`super::direct`]) wherever the output channels are a multiple of 8, else on im2col
//! products ([`super::conv`]). BatchNorm uses the
//! batch's statistics and moves the running ones as candle_nn does; the conv bias before it is
//! trained as candle trains it (its gradient is zero up to rounding). Nets with the first
//! format's transposed-convolution upsampling train on candle's graph instead
//! ([`Trainer::supports`]).

use super::EnsembleError;
use super::conv::{conv_batch as im2col_batch, weight_grad_batch, weight_matrix};
use super::direct::{DirectWeights, conv_direct_batch, weight_grad_direct};
use super::unet::{BN_EPS, BN_MOMENTUM, LOG_VAR_MAX, LOG_VAR_MIN, UNetConfig, Upsample};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarMap;
use nalgebra::DMatrix;

/// AdamW's constants (candle_nn's `ParamsAdamW::default()`; the weight decay is the caller's).
const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const ADAM_EPS: f64 = 1e-8;

/// One trained variable with its gradient and AdamW's moments.
struct Param {
    name: String,
    value: Vec<f32>,
    grad: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
}

/// A 3x3 convolution with bias, BatchNorm over the batch and ReLU: indices into the parameters
/// and the running statistics.
#[derive(Clone, Copy)]
struct Unit {
    cin: usize,
    cout: usize,
    weight: usize,
    bias: usize,
    gamma: usize,
    beta: usize,
    running_mean: usize,
    running_var: usize,
}

/// What a unit's backward pass needs of its forward pass (its input is kept by the caller).
struct Cache {
    /// The normalised convolution (y - mean) / sqrt(var + eps).
    x_hat: Vec<f32>,
    /// The output, after ReLU.
    out: Vec<f32>,
    inv_std: Vec<f32>,
}

/// Activations of a batch at one level: `(batch, channels, side, side)`.
#[derive(Clone, Copy)]
struct Dims {
    batch: usize,
    side: usize,
}

impl Dims {
    fn plane(self) -> usize {
        self.side * self.side
    }

    fn half(self) -> Dims {
        Dims {
            side: self.side / 2,
            ..self
        }
    }

    fn double(self) -> Dims {
        Dims {
            side: self.side * 2,
            ..self
        }
    }
}

/// The hand-written training step of one member.
pub struct Trainer {
    cfg: UNetConfig,
    params: Vec<Param>,
    /// (name, values) of the running statistics, which AdamW does not touch.
    stats: Vec<(String, Vec<f32>)>,
    down: Vec<[Unit; 2]>,
    bottleneck: [Unit; 2],
    /// From the deepest level up: the upsampling step's unit, then the block's two.
    up: Vec<[Unit; 3]>,
    /// (weight, bias) of the mean head and of the log-variance head.
    heads: [(usize, usize); 2],
    steps: usize,
    weight_decay: f64,
}

/// A decoder level's activations: the upsampled input, the upsampling unit, the concatenation
/// with the skip, the block's two units.
struct UpLevel {
    upsampled: Vec<f32>,
    step: Cache,
    cat: Vec<f32>,
    block: [Cache; 2],
}

/// The forward pass's activations that the backward pass reads.
struct Tape {
    input: Vec<f32>,
    down: Vec<[Cache; 2]>,
    pooled: Vec<Vec<f32>>,
    bottleneck: [Cache; 2],
    up: Vec<UpLevel>,
    mean: Vec<f32>,
    /// Before the clamp.
    log_var: Vec<f32>,
}

impl Trainer {
    /// Whether the hand-written step covers this network (nearest-conv upsampling).
    pub fn supports(cfg: &UNetConfig) -> bool {
        cfg.upsample == Upsample::NearestConv && cfg.depth > 0
    }

    /// The step for a member whose variables are `varmap`'s (as [`super::init_member`] builds
    /// them), with AdamW's moments at zero.
    pub fn new(
        cfg: &UNetConfig,
        varmap: &VarMap,
        weight_decay: f64,
    ) -> Result<Self, EnsembleError> {
        if !Self::supports(cfg) {
            return Err(EnsembleError::Training(format!(
                "the hand-written training step needs nearest-conv upsampling and depth >= 1, not {cfg:?}"
            )));
        }
        let vars = varmap
            .data()
            .lock()
            .map_err(|_| EnsembleError::Training("the member's variables are poisoned".into()))?;
        let mut params = Vec::new();
        let mut stats = Vec::new();
        let values = |name: &str| -> Result<Vec<f32>, EnsembleError> {
            let var = vars.get(name).ok_or_else(|| {
                EnsembleError::Training(format!("the member has no variable {name}"))
            })?;
            Ok(var
                .as_tensor()
                .to_dtype(DType::F32)?
                .flatten_all()?
                .to_vec1::<f32>()?)
        };
        let param = |name: String, params: &mut Vec<Param>| -> Result<usize, EnsembleError> {
            let value = values(&name)?;
            let n = value.len();
            params.push(Param {
                name,
                value,
                grad: vec![0.0; n],
                m: vec![0.0; n],
                v: vec![0.0; n],
            });
            Ok(params.len() - 1)
        };
        let mut unit = |conv: String, bn: String, cin: usize, cout: usize| {
            let weight = param(format!("{conv}.weight"), &mut params)?;
            let bias = param(format!("{conv}.bias"), &mut params)?;
            let gamma = param(format!("{bn}.weight"), &mut params)?;
            let beta = param(format!("{bn}.bias"), &mut params)?;
            if params[weight].value.len() != 9 * cin * cout {
                return Err(EnsembleError::Training(format!(
                    "{conv}.weight has {} values, not 9 x {cin} x {cout}",
                    params[weight].value.len()
                )));
            }
            let mut stat = |suffix: &str| -> Result<usize, EnsembleError> {
                let name = format!("{bn}.{suffix}");
                let v = vars
                    .get(&name)
                    .ok_or_else(|| {
                        EnsembleError::Training(format!("the member has no variable {name}"))
                    })?
                    .as_tensor()
                    .to_dtype(DType::F32)?
                    .flatten_all()?
                    .to_vec1::<f32>()?;
                stats.push((name, v));
                Ok(stats.len() - 1)
            };
            let running_mean = stat("running_mean")?;
            let running_var = stat("running_var")?;
            Ok::<Unit, EnsembleError>(Unit {
                cin,
                cout,
                weight,
                bias,
                gamma,
                beta,
                running_mean,
                running_var,
            })
        };
        let b = cfg.base_channels;
        let block =
            |unit: &mut dyn FnMut(String, String, usize, usize) -> Result<Unit, EnsembleError>,
             at: &str,
             cin: usize,
             cout: usize|
             -> Result<[Unit; 2], EnsembleError> {
                Ok([
                    unit(format!("{at}.conv1"), format!("{at}.bn1"), cin, cout)?,
                    unit(format!("{at}.conv2"), format!("{at}.bn2"), cout, cout)?,
                ])
            };
        let mut down = Vec::new();
        let mut cin = 2;
        for level in 0..cfg.depth {
            down.push(block(&mut unit, &format!("down.{level}"), cin, b << level)?);
            cin = b << level;
        }
        let bottleneck = block(&mut unit, "bottleneck", cin, b << cfg.depth)?;
        let mut up = Vec::new();
        for level in (0..cfg.depth).rev() {
            let c = b << level;
            let step = unit(
                format!("up.{level}.conv"),
                format!("up.{level}.bn"),
                2 * c,
                c,
            )?;
            let [c1, c2] = block(&mut unit, &format!("up.{level}.block"), 2 * c, c)?;
            up.push([step, c1, c2]);
        }
        let mut head = |name: &str| -> Result<(usize, usize), EnsembleError> {
            let w = param(format!("{name}.weight"), &mut params)?;
            let bias = param(format!("{name}.bias"), &mut params)?;
            if params[w].value.len() != b || params[bias].value.len() != 1 {
                return Err(EnsembleError::Training(format!(
                    "the {name} head does not fit {b} channels"
                )));
            }
            Ok((w, bias))
        };
        let heads = [head("head_mean")?, head("head_log_var")?];
        drop(vars);
        Ok(Trainer {
            cfg: cfg.clone(),
            params,
            stats,
            down,
            bottleneck,
            up,
            heads,
            steps: 0,
            weight_decay,
        })
    }

    /// The gradient of the variable `name` from the last [`Trainer::loss_and_grads`].
    pub fn grad(&self, name: &str) -> Option<&[f32]> {
        self.params
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.grad.as_slice())
    }

    /// Reads the variables and running statistics back from `varmap` (set there from outside),
    /// keeping AdamW's moments and step count.
    pub fn load(&mut self, varmap: &VarMap) -> Result<(), EnsembleError> {
        let vars = varmap
            .data()
            .lock()
            .map_err(|_| EnsembleError::Training("the member's variables are poisoned".into()))?;
        let named = self
            .params
            .iter_mut()
            .map(|p| (&p.name, &mut p.value))
            .chain(self.stats.iter_mut().map(|(n, v)| (&*n, v)));
        for (name, value) in named {
            let var = vars.get(name.as_str()).ok_or_else(|| {
                EnsembleError::Training(format!("the member has no variable {name}"))
            })?;
            let read = var
                .as_tensor()
                .to_dtype(DType::F32)?
                .flatten_all()?
                .to_vec1::<f32>()?;
            if read.len() != value.len() {
                return Err(EnsembleError::Training(format!(
                    "{name} has {} values, the step {}",
                    read.len(),
                    value.len()
                )));
            }
            *value = read;
        }
        Ok(())
    }

    /// Writes the variables and running statistics into `varmap` (for validation and saving).
    pub fn store(&self, varmap: &VarMap) -> Result<(), EnsembleError> {
        let vars = varmap
            .data()
            .lock()
            .map_err(|_| EnsembleError::Training("the member's variables are poisoned".into()))?;
        let named = self
            .params
            .iter()
            .map(|p| (&p.name, &p.value))
            .chain(self.stats.iter().map(|(n, v)| (n, v)));
        for (name, value) in named {
            let var = vars.get(name.as_str()).ok_or_else(|| {
                EnsembleError::Training(format!("the member has no variable {name}"))
            })?;
            let t = Tensor::from_slice(value, var.shape(), &Device::Cpu)?.to_dtype(var.dtype())?;
            var.set(&t)?;
        }
        Ok(())
    }

    /// One optimiser step on a batch: inputs (batch, 2, P, P), targets (batch, n, n) on the
    /// grid cropped from the middle of the padded side; the loss before the step.
    pub fn step(&mut self, x: &[f32], y: &[f32], n: usize, lr: f64) -> Result<f64, EnsembleError> {
        let loss = self.loss_and_grads(x, y, n)?;
        self.update(lr);
        Ok(loss)
    }

    /// The loss of a batch and every variable's gradient (kept for [`Trainer::grad`] and the
    /// next AdamW step); moves the running statistics, as a training forward pass does.
    pub fn loss_and_grads(&mut self, x: &[f32], y: &[f32], n: usize) -> Result<f64, EnsembleError> {
        let p = self.cfg.padded_size;
        let batch = x.len() / (2 * p * p).max(1);
        if batch == 0 || x.len() != batch * 2 * p * p || y.len() != batch * n * n || n > p {
            return Err(EnsembleError::Training(format!(
                "a training batch of {} inputs and {} targets does not fit {p} x {p} inputs and {n} x {n} targets",
                x.len(),
                y.len()
            )));
        }
        for param in &mut self.params {
            param.grad.iter_mut().for_each(|g| *g = 0.0);
        }
        let dims = Dims { batch, side: p };
        let tape = self.forward(x.to_vec(), dims);
        let (loss, d_mean, d_log_var) = loss_grads(&tape, y, n, dims);
        self.backward(&tape, &d_mean, &d_log_var, dims);
        Ok(loss)
    }

    fn forward(&mut self, input: Vec<f32>, dims: Dims) -> Tape {
        let mut down = Vec::new();
        let mut pooled: Vec<Vec<f32>> = Vec::new();
        let mut d = dims;
        for level in 0..self.cfg.depth {
            let units = self.down[level];
            let x = if level == 0 {
                &input
            } else {
                &pooled[level - 1]
            };
            let a = self.unit_forward(units[0], x, d);
            let b = self.unit_forward(units[1], &a.out, d);
            pooled.push(max_pool(&b.out, units[1].cout, d));
            down.push([a, b]);
            d = d.half();
        }
        let units = self.bottleneck;
        let last = pooled.last().map_or(&input, |v| v);
        let a = self.unit_forward(units[0], last, d);
        let b = self.unit_forward(units[1], &a.out, d);
        let bottleneck = [a, b];
        let mut up: Vec<UpLevel> = Vec::new();
        for (k, units) in self.up.clone().into_iter().enumerate() {
            let level = self.cfg.depth - 1 - k;
            let below = match up.last() {
                Some(prev) => &prev.block[1].out,
                None => &bottleneck[1].out,
            };
            let upsampled = nearest_2x(below, units[0].cin, d);
            d = d.double();
            let step = self.unit_forward(units[0], &upsampled, d);
            let cat = concat(&step.out, &down[level][1].out, units[0].cout, d);
            let c1 = self.unit_forward(units[1], &cat, d);
            let c2 = self.unit_forward(units[2], &c1.out, d);
            up.push(UpLevel {
                upsampled,
                step,
                cat,
                block: [c1, c2],
            });
        }
        let h = up.last().map_or(&bottleneck[1].out, |l| &l.block[1].out);
        let mean = self.head(self.heads[0], h, d);
        let log_var = self.head(self.heads[1], h, d);
        Tape {
            input,
            down,
            pooled,
            bottleneck,
            up,
            mean,
            log_var,
        }
    }

    /// conv3x3 + bias, BatchNorm over the batch (moving the running statistics), ReLU.
    fn unit_forward(&mut self, u: Unit, x: &[f32], d: Dims) -> Cache {
        let plane = d.plane();
        let wm = weight_matrix(&self.params[u.weight].value, u.cout, u.cin);
        let mut y = conv_batch(x, u.cin, d, &wm, &self.params[u.bias].value);
        let count = (d.batch * plane) as f64;
        let gamma = &self.params[u.gamma].value;
        let beta = &self.params[u.beta].value;
        let mut inv_std = vec![0.0; u.cout];
        let mut out = vec![0.0; y.len()];
        for ch in 0..u.cout {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for b in 0..d.batch {
                let p = &y[(b * u.cout + ch) * plane..][..plane];
                s += lane_sum_f64(p, |i| f64::from(p[i]));
                s2 += lane_sum_f64(p, |i| f64::from(p[i]) * f64::from(p[i]));
            }
            let mean = s / count;
            let var = (s2 / count - mean * mean).max(0.0);
            let unbiased = if count > 1.0 {
                count / (count - 1.0)
            } else {
                1.0
            };
            let (rm, rv) = (u.running_mean, u.running_var);
            let m = BN_MOMENTUM as f32;
            let old_mean = self.stats[rm].1[ch];
            self.stats[rm].1[ch] = old_mean * (1.0 - m) + mean as f32 * m;
            let old_var = self.stats[rv].1[ch];
            self.stats[rv].1[ch] =
                old_var * (1.0 - m) + var as f32 * (BN_MOMENTUM * unbiased) as f32;
            let is = (1.0 / (var + BN_EPS).sqrt()) as f32;
            inv_std[ch] = is;
            let (mean, g, bt) = (mean as f32, gamma[ch], beta[ch]);
            for b in 0..d.batch {
                let at = (b * u.cout + ch) * plane;
                for (yv, ov) in y[at..at + plane].iter_mut().zip(&mut out[at..at + plane]) {
                    let xh = (*yv - mean) * is;
                    *yv = xh;
                    *ov = (g * xh + bt).max(0.0);
                }
            }
        }
        Cache {
            x_hat: y,
            out,
            inv_std,
        }
    }

    /// The unit's backward pass from the gradient of its output; accumulates its variables'
    /// gradients and returns its input's gradient (unless `input_grad` is false).
    fn unit_backward(
        &mut self,
        u: Unit,
        x: &[f32],
        c: &Cache,
        d_out: &[f32],
        d: Dims,
        input_grad: bool,
    ) -> Option<Vec<f32>> {
        let plane = d.plane();
        let count = (d.batch * plane) as f32;
        // ReLU passes the gradient where its input is >= 0, as candle's does; then BatchNorm's
        // gradient, in place: dy = gamma inv_std (da - mean(da) - x_hat mean(da x_hat)).
        let mut dy = vec![0.0f32; d_out.len()];
        for ch in 0..u.cout {
            let (g, bt) = (
                self.params[u.gamma].value[ch],
                self.params[u.beta].value[ch],
            );
            let (mut d_beta, mut d_gamma) = (0.0f32, 0.0f32);
            for b in 0..d.batch {
                let at = (b * u.cout + ch) * plane;
                let (da, xh) = (&mut dy[at..at + plane], &c.x_hat[at..at + plane]);
                for ((da, &dv), &xv) in da.iter_mut().zip(&d_out[at..at + plane]).zip(xh) {
                    *da = if g * xv + bt >= 0.0 { dv } else { 0.0 };
                }
                d_beta += lane_sum(da, |i| da[i]);
                d_gamma += lane_sum(da, |i| da[i] * xh[i]);
            }
            self.params[u.gamma].grad[ch] += d_gamma;
            self.params[u.beta].grad[ch] += d_beta;
            let k = g * c.inv_std[ch];
            let (mean_g, mean_gx) = (d_beta / count, d_gamma / count);
            let mut d_bias = 0.0f32;
            for b in 0..d.batch {
                let at = (b * u.cout + ch) * plane;
                let (dyc, xh) = (&mut dy[at..at + plane], &c.x_hat[at..at + plane]);
                for (v, &xv) in dyc.iter_mut().zip(xh) {
                    *v = k * (*v - mean_g - xv * mean_gx);
                }
                d_bias += lane_sum(dyc, |i| dyc[i]);
            }
            self.params[u.bias].grad[ch] += d_bias;
        }
        // The weight gradient: the direct kernel over the whole batch, or (output channels not
        // a multiple of 8) Σ over the images of im2colᵀ x the output gradient.
        let hw = (d.side, d.side);
        let grad = &mut self.params[u.weight].grad;
        if weight_grad_direct(x, d.batch, u.cin, hw, &dy, u.cout, grad).is_none() {
            let im2col = weight_grad_batch(x, d.batch, u.cin, hw, &dy, u.cout);
            grad.iter_mut().zip(im2col).for_each(|(g, v)| *g += v);
        }
        if !input_grad {
            return None;
        }
        // The input gradient: dy convolved with the weights turned by 180 degrees, channels
        // swapped: (9 cout x cin), row shift * cout + o, from w[o][ch][8 - shift].
        let w = &self.params[u.weight].value;
        let turned = DMatrix::from_fn(9 * u.cout, u.cin, |row, ch| {
            let (shift, o) = (row / u.cout, row % u.cout);
            w[(o * u.cin + ch) * 9 + 8 - shift]
        });
        Some(conv_batch(&dy, u.cout, d, &turned, &vec![0.0; u.cin]))
    }

    /// A 1x1 head: `Σ_c w[c] h[c] + bias`, (batch, side, side).
    fn head(&self, (w, bias): (usize, usize), h: &[f32], d: Dims) -> Vec<f32> {
        let (w, bias) = (&self.params[w].value, self.params[bias].value[0]);
        let (plane, c) = (d.plane(), self.cfg.base_channels);
        let mut out = vec![bias; d.batch * plane];
        for b in 0..d.batch {
            let dst = &mut out[b * plane..(b + 1) * plane];
            for (ch, &wc) in w.iter().enumerate() {
                let src = &h[(b * c + ch) * plane..][..plane];
                dst.iter_mut().zip(src).for_each(|(o, &v)| *o += wc * v);
            }
        }
        out
    }

    /// The head's gradients from `d_out` (batch, side, side), adding its share of `d_h`.
    fn head_backward(
        &mut self,
        (w, bias): (usize, usize),
        h: &[f32],
        d_out: &[f32],
        d_h: &mut [f32],
        d: Dims,
    ) {
        let (plane, c) = (d.plane(), self.cfg.base_channels);
        self.params[bias].grad[0] += d_out.iter().sum::<f32>();
        for b in 0..d.batch {
            let g = &d_out[b * plane..(b + 1) * plane];
            for ch in 0..c {
                let at = (b * c + ch) * plane;
                let src = &h[at..at + plane];
                self.params[w].grad[ch] += src.iter().zip(g).map(|(&v, &gv)| v * gv).sum::<f32>();
                let wc = self.params[w].value[ch];
                d_h[at..at + plane]
                    .iter_mut()
                    .zip(g)
                    .for_each(|(dh, &gv)| *dh += wc * gv);
            }
        }
    }

    fn backward(&mut self, tape: &Tape, d_mean: &[f32], d_log_var: &[f32], dims: Dims) {
        let depth = self.cfg.depth;
        let mut d = dims;
        let h = tape
            .up
            .last()
            .map_or(&tape.bottleneck[1].out, |l| &l.block[1].out);
        let mut d_h = vec![0.0; h.len()];
        self.head_backward(self.heads[0], h, d_mean, &mut d_h, d);
        self.head_backward(self.heads[1], h, d_log_var, &mut d_h, d);
        let mut d_skips: Vec<Vec<f32>> = vec![Vec::new(); depth];
        for (k, units) in self.up.clone().into_iter().enumerate().rev() {
            let level = depth - 1 - k;
            let UpLevel {
                upsampled,
                step,
                cat,
                block: [c1, c2],
            } = &tape.up[k];
            let d_c1 = self
                .unit_backward(units[2], &c1.out, c2, &d_h, d, true)
                .unwrap_or_default();
            let d_cat = self
                .unit_backward(units[1], cat, c1, &d_c1, d, true)
                .unwrap_or_default();
            let c = units[0].cout;
            let (d_step, d_skip) = split(&d_cat, c, d);
            d_skips[level] = d_skip;
            let d_up = self
                .unit_backward(units[0], upsampled, step, &d_step, d, true)
                .unwrap_or_default();
            d = d.half();
            d_h = nearest_2x_backward(&d_up, units[0].cin, d);
        }
        let [a, b] = &tape.bottleneck;
        let units = self.bottleneck;
        let below = tape.pooled.last().map_or(&tape.input, |v| v);
        let d_a = self
            .unit_backward(units[1], &a.out, b, &d_h, d, true)
            .unwrap_or_default();
        let mut d_in = self
            .unit_backward(units[0], below, a, &d_a, d, depth > 0)
            .unwrap_or_default();
        for level in (0..depth).rev() {
            let units = self.down[level];
            let [a, b] = &tape.down[level];
            let up_d = d.double();
            let mut d_b =
                max_pool_backward(&b.out, &tape.pooled[level], &d_in, units[1].cout, up_d);
            d_b.iter_mut()
                .zip(&d_skips[level])
                .for_each(|(g, &s)| *g += s);
            d = up_d;
            let d_a = self
                .unit_backward(units[1], &a.out, b, &d_b, d, true)
                .unwrap_or_default();
            let x = if level == 0 {
                &tape.input
            } else {
                &tape.pooled[level - 1]
            };
            d_in = self
                .unit_backward(units[0], x, a, &d_a, d, level > 0)
                .unwrap_or_default();
        }
    }

    /// One AdamW step with the gradients of the last [`Trainer::loss_and_grads`], as candle_nn's
    /// AdamW: decoupled weight decay, bias-corrected moments, every variable with a gradient (the
    /// running statistics have none).
    pub fn update(&mut self, lr: f64) {
        self.steps += 1;
        let t = self.steps as i32;
        let scale_m = (1.0 / (1.0 - BETA1.powi(t))) as f32;
        let scale_v = (1.0 / (1.0 - BETA2.powi(t))) as f32;
        let decay = (1.0 - lr * self.weight_decay) as f32;
        let (b1, b2, eps, lr) = (BETA1 as f32, BETA2 as f32, ADAM_EPS as f32, lr as f32);
        // The scalars as candle's affine ops take them: computed in f64, then rounded.
        let (c1, c2) = ((1.0 - BETA1) as f32, (1.0 - BETA2) as f32);
        for p in &mut self.params {
            for i in 0..p.value.len() {
                let g = p.grad[i];
                let m = p.m[i] * b1 + g * c1;
                let v = p.v[i] * b2 + g * g * c2;
                p.m[i] = m;
                p.v[i] = v;
                let adjusted = (m * scale_m) / ((v * scale_v).sqrt() + eps);
                p.value[i] = p.value[i] * decay - adjusted * lr;
            }
        }
    }
}

/// Σ of `f(i)` for the indices of `over`, in 16 running sums (so that the compiler vectorises
/// the loop).
#[inline(always)]
fn lane_sum<T>(over: &[T], f: impl Fn(usize) -> f32) -> f32 {
    let mut acc = [0.0f32; 16];
    let whole = over.len() / 16 * 16;
    for base in (0..whole).step_by(16) {
        for (k, a) in acc.iter_mut().enumerate() {
            *a += f(base + k);
        }
    }
    acc.iter().sum::<f32>() + (whole..over.len()).map(f).sum::<f32>()
}

/// [`lane_sum`] in f64 (8 running sums).
#[inline(always)]
fn lane_sum_f64<T>(over: &[T], f: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let whole = over.len() / 8 * 8;
    for base in (0..whole).step_by(8) {
        for (k, a) in acc.iter_mut().enumerate() {
            *a += f(base + k);
        }
    }
    acc.iter().sum::<f64>() + (whole..over.len()).map(f).sum::<f64>()
}

/// The loss (0.5 mean of log_var + (mean - y)^2 exp(-log_var) over the cropped cells, log_var
/// clamped) and its gradients with respect to the heads' outputs (zero outside the crop and where
/// the clamp holds the log-variance).
fn loss_grads(tape: &Tape, y: &[f32], n: usize, d: Dims) -> (f64, Vec<f32>, Vec<f32>) {
    let (p, plane) = (d.side, d.plane());
    let o = (p - n) / 2;
    let count = (d.batch * n * n) as f64;
    let scale = (0.5 / count) as f32;
    let mut d_mean = vec![0.0; d.batch * plane];
    let mut d_log_var = vec![0.0; d.batch * plane];
    let mut total = 0.0f64;
    let (lo, hi) = (LOG_VAR_MIN as f32, LOG_VAR_MAX as f32);
    for b in 0..d.batch {
        for r in 0..n {
            for c in 0..n {
                let q = b * plane + (r + o) * p + c + o;
                let raw = tape.log_var[q];
                let lv = raw.clamp(lo, hi);
                let diff = tape.mean[q] - y[(b * n + r) * n + c];
                let inv = (-lv).exp();
                let sq = diff * diff;
                total += f64::from(lv + sq * inv);
                d_mean[q] = scale * 2.0 * diff * inv;
                // candle's clamp (maximum, then minimum) halves the gradient at a tie.
                let pass = if raw > lo && raw < hi {
                    1.0
                } else if raw == lo || raw == hi {
                    0.5
                } else {
                    0.0
                };
                d_log_var[q] = pass * scale * (1.0 - sq * inv);
            }
        }
    }
    (0.5 * total / count, d_mean, d_log_var)
}

/// Every image's convolution: through the direct kernel when the output channels allow it, else
/// im2col products; `y + bias` (no ReLU).
fn conv_batch(x: &[f32], cin: usize, d: Dims, wm: &DMatrix<f32>, bias: &[f32]) -> Vec<f32> {
    let hw = (d.side, d.side);
    if let Some(y) =
        DirectWeights::linear(wm, bias).and_then(|dw| conv_direct_batch(x, d.batch, hw, &dw))
    {
        return y;
    }
    let mut y = im2col_batch(x, d.batch, cin, hw, wm);
    for (plane, &bo) in y.chunks_exact_mut(d.plane()).zip(bias.iter().cycle()) {
        plane.iter_mut().for_each(|v| *v += bo);
    }
    y
}

/// 2x2 max-pool, stride 2: (batch, c, side, side) -> (batch, c, side / 2, side / 2).
fn max_pool(x: &[f32], c: usize, d: Dims) -> Vec<f32> {
    let (s, h) = (d.side, d.side / 2);
    let mut out = vec![0.0; d.batch * c * h * h];
    // Row pairs of the input against rows of the output, column pairs against columns.
    for (src, dst) in x.chunks_exact(2 * s).zip(out.chunks_exact_mut(h)) {
        let (top, bottom) = src.split_at(s);
        for ((o, t), b) in dst
            .iter_mut()
            .zip(top.chunks_exact(2))
            .zip(bottom.chunks_exact(2))
        {
            *o = t[0].max(t[1]).max(b[0]).max(b[1]);
        }
    }
    out
}

/// The max-pool's gradient: each window's gradient to every value equal to its maximum (as the
/// reshape-and-max pool of [`super::unet::max_pool_2x2`] does).
fn max_pool_backward(x: &[f32], pooled: &[f32], d_pooled: &[f32], c: usize, d: Dims) -> Vec<f32> {
    let (s, h) = (d.side, d.side / 2);
    let mut out = vec![0.0; d.batch * c * s * s];
    let rows = x.chunks_exact(2 * s).zip(out.chunks_exact_mut(2 * s));
    for ((src, dst), (m, g)) in rows.zip(pooled.chunks_exact(h).zip(d_pooled.chunks_exact(h))) {
        for (k, (&m, &g)) in m.iter().zip(g).enumerate() {
            for q in [2 * k, 2 * k + 1, s + 2 * k, s + 2 * k + 1] {
                if src[q] == m {
                    dst[q] = g;
                }
            }
        }
    }
    out
}

/// Nearest-neighbour 2x: (batch, c, side, side) -> (batch, c, 2 side, 2 side).
fn nearest_2x(x: &[f32], c: usize, d: Dims) -> Vec<f32> {
    let (s, t) = (d.side, 2 * d.side);
    let mut out = vec![0.0; d.batch * c * t * t];
    // Each input row makes two output rows, each value two neighbours in them.
    for (src, dst) in x.chunks_exact(s).zip(out.chunks_exact_mut(2 * t)) {
        let (first, second) = dst.split_at_mut(t);
        for (pair, &v) in first.chunks_exact_mut(2).zip(src) {
            pair[0] = v;
            pair[1] = v;
        }
        second.copy_from_slice(first);
    }
    out
}

/// The gradient of [`nearest_2x`]: each 2x2 block summed; `d` is the smaller side's.
fn nearest_2x_backward(g: &[f32], c: usize, d: Dims) -> Vec<f32> {
    let (s, t) = (d.side, 2 * d.side);
    let mut out = vec![0.0; d.batch * c * s * s];
    for (src, dst) in g.chunks_exact(2 * t).zip(out.chunks_exact_mut(s)) {
        let (first, second) = src.split_at(t);
        for ((o, a), b) in dst
            .iter_mut()
            .zip(first.chunks_exact(2))
            .zip(second.chunks_exact(2))
        {
            *o = (a[0] + a[1]) + (b[0] + b[1]);
        }
    }
    out
}

/// Channels of `a` then of `b` (both `c` channels), image by image.
fn concat(a: &[f32], b: &[f32], c: usize, d: Dims) -> Vec<f32> {
    let image = c * d.plane();
    let mut out = Vec::with_capacity(2 * a.len());
    for k in 0..d.batch {
        out.extend_from_slice(&a[k * image..(k + 1) * image]);
        out.extend_from_slice(&b[k * image..(k + 1) * image]);
    }
    out
}

/// The inverse of [`concat`] for gradients.
fn split(g: &[f32], c: usize, d: Dims) -> (Vec<f32>, Vec<f32>) {
    let image = c * d.plane();
    let (mut a, mut b) = (
        Vec::with_capacity(g.len() / 2),
        Vec::with_capacity(g.len() / 2),
    );
    for k in 0..d.batch {
        a.extend_from_slice(&g[2 * k * image..(2 * k + 1) * image]);
        b.extend_from_slice(&g[(2 * k + 1) * image..(2 * k + 2) * image]);
    }
    (a, b)
}
