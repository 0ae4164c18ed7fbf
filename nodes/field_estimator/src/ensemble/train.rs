//! Training one ensemble member on (field, observation mask) pairs with the heteroscedastic
//! Gaussian NLL: AdamW, linear warm-up then cosine decay, a member-seeded shuffle and sensor noise,
//! validation on held-back fields. Pure: data in, weights and curves out; files and progress bars
//! belong to the caller.

use super::step::Trainer;
use super::unet::{UNet, UNetConfig};
use super::{EnsembleError, crop, init_member};
use asv_core::rng::SimRng;
use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use serde::{Deserialize, Serialize};

/// Training hyperparameters (the stable recipe measured on this class of machine).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Steps of linear warm-up before the cosine decay.
    pub warmup_steps: usize,
    pub weight_decay: f64,
    /// Sensor noise added to the observed values of each training input.
    pub noise_std: f64,
    /// Fraction of the fields held back for validation.
    pub val_fraction: f64,
    /// Initial bias of the log-variance head.
    pub log_var_bias: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 5,
            batch_size: 8,
            learning_rate: 1e-3,
            warmup_steps: 30,
            weight_decay: 1e-4,
            noise_std: 0.1,
            val_fraction: 0.1,
            log_var_bias: -6.0,
        }
    }
}

/// Fields and masks as `asv dataset` writes them.
#[derive(Debug, Clone, Copy)]
pub struct TrainData<'a> {
    pub size: usize,
    pub count: usize,
    pub masks_per_field: usize,
    /// (count, size, size)
    pub fields: &'a [f32],
    /// (count, masks_per_field, size, size), 1 = observed
    pub masks: &'a [u8],
}

/// One optimiser step, for progress reporting.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    pub epoch: usize,
    pub step: usize,
    pub steps_per_epoch: usize,
    pub loss: f64,
    pub learning_rate: f64,
}

/// The curves of one epoch.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct EpochReport {
    pub epoch: usize,
    pub train_nll: f64,
    pub val_rmse: f64,
    pub val_nll: f64,
}

/// Learning rate at `step` of `total`: linear warm-up, then cosine decay to 5 % of the peak.
pub fn learning_rate(tc: &TrainConfig, step: usize, total: usize) -> f64 {
    if step < tc.warmup_steps {
        return tc.learning_rate * (step + 1) as f64 / tc.warmup_steps as f64;
    }
    let span = total.saturating_sub(tc.warmup_steps).max(1) as f64;
    let t = ((step - tc.warmup_steps) as f64 / span).min(1.0);
    let floor = 0.05 * tc.learning_rate;
    floor + (tc.learning_rate - floor) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
}

/// Heteroscedastic Gaussian NLL (without the constant), averaged over every cell.
pub fn nll(mean: &Tensor, log_var: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    let sq = (mean - target)?.sqr()?;
    let term = (log_var + (sq * log_var.neg()?.exp()?)?)?;
    term.mean_all()? * 0.5
}

/// Builds a batch: inputs (B, 2, P, P) with noisy readings at the masked cells, targets (B, 1, n, n).
fn batch(
    data: &TrainData,
    examples: &[(usize, usize)],
    padded: usize,
    noise_std: f64,
    rng: &mut SimRng,
) -> candle_core::Result<(Tensor, Tensor)> {
    let (n, b) = (data.size, examples.len());
    let (x, y) = batch_values(data, examples, padded, noise_std, rng);
    Ok((
        Tensor::from_vec(x, (b, 2, padded, padded), &Device::Cpu)?,
        Tensor::from_vec(y, (b, 1, n, n), &Device::Cpu)?,
    ))
}

/// The values of [`batch`]'s two tensors.
fn batch_values(
    data: &TrainData,
    examples: &[(usize, usize)],
    padded: usize,
    noise_std: f64,
    rng: &mut SimRng,
) -> (Vec<f32>, Vec<f32>) {
    let n = data.size;
    let offset = (padded - n) / 2;
    let b = examples.len();
    let mut x = vec![0f32; b * 2 * padded * padded];
    let mut y = vec![0f32; b * n * n];
    for (k, &(field, mask)) in examples.iter().enumerate() {
        let f = &data.fields[field * n * n..(field + 1) * n * n];
        let m = &data.masks[(field * data.masks_per_field + mask) * n * n..][..n * n];
        y[k * n * n..(k + 1) * n * n].copy_from_slice(f);
        let base = k * 2 * padded * padded;
        for i in 0..n * n {
            if m[i] == 1 {
                let p = (i / n + offset) * padded + i % n + offset;
                x[base + p] = 1.0;
                let v = f64::from(f[i]) + noise_std * rng.normal();
                x[base + padded * padded + p] = v.clamp(0.0, 1.0) as f32;
            }
        }
    }
    (x, y)
}

/// Draws the random numbers `batch` would draw for `examples`, without building tensors: a resumed
/// run replays its finished epochs this way, so later epochs see the same noise and order.
fn replay_batch(data: &TrainData, examples: &[(usize, usize)], rng: &mut SimRng) {
    let n = data.size;
    for &(field, mask) in examples {
        let m = &data.masks[(field * data.masks_per_field + mask) * n * n..][..n * n];
        for _ in m.iter().filter(|&&v| v == 1) {
            rng.normal();
        }
    }
}

/// Where an interrupted member picks up: its finished epochs and the weights saved after them.
/// (The optimiser's moments are not saved: they restart, with the learning-rate schedule in place.)
pub struct Resume<'a> {
    pub epochs_done: usize,
    pub weights: &'a std::collections::HashMap<String, Tensor>,
}

/// Validation RMSE and NLL of `net` over the held-back fields (first mask of each).
pub fn validate(
    net: &UNet,
    data: &TrainData,
    fields: &[usize],
    noise_std: f64,
    seed: u64,
) -> candle_core::Result<(f64, f64)> {
    let padded = net.config().padded_size;
    let mut rng = SimRng::new(seed);
    let (mut se, mut nll_sum, mut cells) = (0.0, 0.0, 0usize);
    for chunk in fields.chunks(8) {
        let examples: Vec<(usize, usize)> = chunk.iter().map(|&f| (f, 0)).collect();
        let (x, y) = batch(data, &examples, padded, noise_std, &mut rng)?;
        let (mu, lv) = net.forward_t(&x, false)?;
        let (mu, lv) = (crop(&mu, data.size)?, crop(&lv, data.size)?);
        let count = y.elem_count();
        se += (&mu - &y)?.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
        nll_sum += nll(&mu, &lv, &y)?.to_scalar::<f32>()? as f64 * count as f64;
        cells += count;
    }
    if cells == 0 {
        // No validation field: say so rather than report a perfect score.
        return Ok((f64::NAN, f64::NAN));
    }
    let cells = cells as f64;
    Ok(((se / cells).sqrt(), nll_sum / cells))
}

/// The training / validation split by field: the last `val_fraction` of the fields validate.
pub fn split(count: usize, val_fraction: f64) -> (Vec<usize>, Vec<usize>) {
    let val = ((count as f64 * val_fraction).round() as usize).min(count.saturating_sub(1));
    ((0..count - val).collect(), (count - val..count).collect())
}

/// How a member's steps are computed.
enum Path {
    /// [`Trainer`]: forward, gradients and AdamW written out over plain buffers.
    Written(Box<Trainer>),
    /// candle's graph and candle_nn's AdamW.
    Graph(AdamW),
}

/// Trains one member from `seed` (its weights, shuffle and noise); `on_step` sees every step and
/// `on_epoch` every epoch's report (return false to stop early, e.g. on a signal). With `resume`,
/// the finished epochs are replayed without training and their reports are not repeated.
pub fn train_member(
    cfg: &UNetConfig,
    tc: &TrainConfig,
    data: &TrainData,
    seed: u64,
    resume: Option<Resume>,
    on_step: &mut dyn FnMut(Step),
    on_epoch: &mut dyn FnMut(&EpochReport, &VarMap) -> bool,
) -> Result<(VarMap, UNet, Vec<EpochReport>), EnsembleError> {
    let (train_fields, val_fields) = split(data.count, tc.val_fraction);
    // The mean head starts at the training fields' mean (summed in f64: 10^7 cells).
    let cells = data.size * data.size;
    let mean_bias = train_fields
        .iter()
        .flat_map(|&f| data.fields[f * cells..(f + 1) * cells].iter())
        .map(|&v| f64::from(v))
        .sum::<f64>()
        / (train_fields.len() * cells).max(1) as f64;
    let (varmap, net) = init_member(cfg, seed, mean_bias, tc.log_var_bias, DType::F32)?;
    let epochs_done = match &resume {
        Some(r) => {
            super::set_weights(&varmap, r.weights, std::path::Path::new("resumed weights"))?;
            r.epochs_done
        }
        None => 0,
    };
    // The hand-written step where it covers the network, candle's graph otherwise (the first
    // format's transposed-convolution upsampling); the same computation (tests).
    let mut path = if Trainer::supports(cfg) {
        Path::Written(Box::new(Trainer::new(cfg, &varmap, tc.weight_decay)?))
    } else {
        Path::Graph(AdamW::new(
            varmap.all_vars(),
            ParamsAdamW {
                lr: tc.learning_rate,
                weight_decay: tc.weight_decay,
                ..ParamsAdamW::default()
            },
        )?)
    };
    let mut examples: Vec<(usize, usize)> = train_fields
        .iter()
        .flat_map(|&f| (0..data.masks_per_field).map(move |m| (f, m)))
        .collect();
    let batch_size = tc.batch_size.max(1);
    let steps_per_epoch = examples.len().div_ceil(batch_size);
    let total = steps_per_epoch * tc.epochs;
    let mut rng = SimRng::new(seed ^ 0x7472_6169_6e00_0000);
    let mut reports = Vec::new();
    let mut step_index = 0;
    for epoch in 0..tc.epochs {
        // Fisher-Yates with the member's own stream: each member sees its own order.
        for i in (1..examples.len()).rev() {
            let j = ((rng.uniform() * (i + 1) as f64) as usize).min(i);
            examples.swap(i, j);
        }
        if epoch < epochs_done {
            for chunk in examples.chunks(batch_size) {
                replay_batch(data, chunk, &mut rng);
                step_index += 1;
            }
            continue;
        }
        let mut loss_sum = 0.0;
        for (step, chunk) in examples.chunks(batch_size).enumerate() {
            let lr = learning_rate(tc, step_index, total);
            let loss = match &mut path {
                Path::Written(trainer) => {
                    let (x, y) = batch_values(data, chunk, cfg.padded_size, tc.noise_std, &mut rng);
                    trainer.step(&x, &y, data.size, lr)?
                }
                Path::Graph(opt) => {
                    opt.set_learning_rate(lr);
                    let (x, y) = batch(data, chunk, cfg.padded_size, tc.noise_std, &mut rng)?;
                    let (mu, lv) = net.forward_t(&x, true)?;
                    let loss = nll(&crop(&mu, data.size)?, &crop(&lv, data.size)?, &y)?;
                    opt.backward_step(&loss)?;
                    f64::from(loss.to_scalar::<f32>()?)
                }
            };
            loss_sum += loss;
            step_index += 1;
            on_step(Step {
                epoch,
                step,
                steps_per_epoch,
                loss,
                learning_rate: lr,
            });
        }
        if let Path::Written(trainer) = &path {
            trainer.store(&varmap)?;
        }
        let (val_rmse, val_nll) = validate(&net, data, &val_fields, tc.noise_std, seed)?;
        let report = EpochReport {
            epoch,
            train_nll: loss_sum / steps_per_epoch.max(1) as f64,
            val_rmse,
            val_nll,
        };
        reports.push(report);
        if !on_epoch(&report, &varmap) {
            break;
        }
    }
    Ok((varmap, net, reports))
}
