//! The Gaussian Process baseline, as scikit-learn's GaussianProcessRegressor does it in the
//! authors' code: kernel C x RBF(l) + White(noise), coordinates normalised to [0, 1], targets
//! normalised to zero mean and unit variance, hyperparameters by L-BFGS on the log marginal
//! likelihood within bounds (the bounds enforced by a logistic map of log-space), from the initial
//! values and then `restarts` log-uniform random starts; refitted on all samples at every call.
//! The mean map is the posterior mean; epistemic = the latent posterior variance, aleatoric = the
//! fitted white-noise level (their sum is scikit-learn's predictive variance).

use crate::{FieldMaps, FieldModel, ModelError, Sample, usable};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use asv_runtime::params::{InvalidParam, positive};
use nalgebra::{DMatrix, DVector};
use sensor_sim::rng::SimRng;
use serde::{Deserialize, Serialize};

/// scikit-learn's default `alpha`: jitter on the training covariance's diagonal.
const JITTER: f64 = 1e-10;

/// Parameters of the GP baseline (defaults and bounds from the authors' code).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct GpParams {
    /// Initial signal variance C.
    pub constant_init: f64,
    /// Initial RBF length-scale [normalised coordinates].
    pub length_scale_init: f64,
    /// Initial white-noise variance [normalised targets].
    pub noise_init: f64,
    /// Bounds [lo, hi] of C.
    pub constant_bounds: [f64; 2],
    /// Bounds of the length-scale.
    pub length_scale_bounds: [f64; 2],
    /// Bounds of the noise variance.
    pub noise_bounds: [f64; 2],
    /// Random restarts of the optimiser after the start from the initial values.
    pub restarts: u32,
    /// Seed of the restarts.
    pub seed: u64,
    /// Most L-BFGS iterations per start.
    pub max_iterations: u64,
}

impl Default for GpParams {
    fn default() -> Self {
        GpParams {
            constant_init: 1.0,
            length_scale_init: 10.0,
            noise_init: 0.1,
            constant_bounds: [1e-3, 1e3],
            length_scale_bounds: [1e-3, 1e4],
            noise_bounds: [1e-5, 0.1],
            restarts: 2,
            seed: 0,
            max_iterations: 100,
        }
    }
}

impl GpParams {
    pub fn validate(&self) -> Result<(), InvalidParam> {
        for (key, init, [lo, hi]) in [
            ("gp.constant", self.constant_init, self.constant_bounds),
            (
                "gp.length_scale",
                self.length_scale_init,
                self.length_scale_bounds,
            ),
            ("gp.noise", self.noise_init, self.noise_bounds),
        ] {
            positive(&format!("{key}_bounds"), lo)?;
            if !(hi > lo && hi.is_finite()) {
                return Err(InvalidParam::new(
                    format!("{key}_bounds"),
                    format!("need 0 < lo < hi, got [{lo}, {hi}]"),
                ));
            }
            if !(lo..=hi).contains(&init) {
                return Err(InvalidParam::new(
                    format!("{key}_init"),
                    format!("must lie within [{lo}, {hi}], got {init}"),
                ));
            }
        }
        Ok(())
    }

    fn log_bounds(&self) -> [[f64; 2]; 3] {
        [
            self.constant_bounds,
            self.length_scale_bounds,
            self.noise_bounds,
        ]
        .map(|[lo, hi]| [lo.ln(), hi.ln()])
    }
}

/// Kernel hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyper {
    pub constant: f64,
    pub length_scale: f64,
    pub noise: f64,
}

impl Hyper {
    /// log C, log l, log noise: scikit-learn's `theta` order for C * RBF + White.
    pub fn theta(&self) -> [f64; 3] {
        [self.constant.ln(), self.length_scale.ln(), self.noise.ln()]
    }

    pub fn from_theta(t: &[f64]) -> Self {
        Hyper {
            constant: t[0].exp(),
            length_scale: t[1].exp(),
            noise: t[2].exp(),
        }
    }
}

/// Training data in the GP's normalised units.
#[derive(Debug, Clone)]
pub struct Training {
    /// Inputs (row, col) / (size - 1).
    pub x: Vec<[f64; 2]>,
    /// Targets (y - mean) / std.
    pub y: DVector<f64>,
    pub y_mean: f64,
    pub y_std: f64,
}

/// Normalises one reading per cell (several readings of a cell averaged) for the GP.
pub fn training(samples: &[Sample], size: usize) -> Training {
    let points = crate::average_per_cell(samples, size);
    let scale = if size > 1 {
        1.0 / (size - 1) as f64
    } else {
        1.0
    };
    let x: Vec<[f64; 2]> = points
        .iter()
        .map(|s| [s.cell.0 as f64 * scale, s.cell.1 as f64 * scale])
        .collect();
    let raw: Vec<f64> = points.iter().map(|s| f64::from(s.value)).collect();
    let n = raw.len().max(1) as f64;
    let y_mean = raw.iter().sum::<f64>() / n;
    let var = raw.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / n;
    // scikit-learn's _handle_zeros_in_scale: a constant target keeps scale 1.
    let y_std = if var.sqrt() > 10.0 * f64::EPSILON {
        var.sqrt()
    } else {
        1.0
    };
    let y = DVector::from_iterator(raw.len(), raw.iter().map(|v| (v - y_mean) / y_std));
    Training {
        x,
        y,
        y_mean,
        y_std,
    }
}

fn sq_dist(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The factorised training covariance at `h`.
struct Factor {
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    alpha: DVector<f64>,
}

fn factor(t: &Training, h: &Hyper) -> Result<(Factor, DMatrix<f64>), ModelError> {
    let n = t.x.len();
    let two_l2 = 2.0 * h.length_scale * h.length_scale;
    // The RBF part (without C) is kept for the gradient.
    let rbf = DMatrix::from_fn(n, n, |i, j| (-sq_dist(&t.x[i], &t.x[j]) / two_l2).exp());
    let mut k = &rbf * h.constant;
    for i in 0..n {
        k[(i, i)] += h.noise + JITTER;
    }
    let chol = k
        .cholesky()
        .ok_or_else(|| ModelError::GpFit(format!("covariance not positive definite at {h:?}")))?;
    let alpha = chol.solve(&t.y);
    Ok((Factor { chol, alpha }, rbf))
}

/// Log marginal likelihood at `h` and its gradient with respect to log C, log l, log noise.
pub fn log_marginal_likelihood(t: &Training, h: &Hyper) -> Result<(f64, [f64; 3]), ModelError> {
    let n = t.x.len();
    let (f, rbf) = factor(t, h)?;
    let log_det_half: f64 = f.chol.l_dirty().diagonal().iter().map(|d| d.ln()).sum();
    let lml = -0.5 * t.y.dot(&f.alpha)
        - log_det_half
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    // d lml / d theta_j = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta_j).
    let k_inv = f.chol.inverse();
    let inv_l2 = 1.0 / (h.length_scale * h.length_scale);
    let mut grad = [0.0; 3];
    for i in 0..n {
        for j in 0..n {
            let w = f.alpha[i] * f.alpha[j] - k_inv[(i, j)];
            let d_c = h.constant * rbf[(i, j)];
            grad[0] += w * d_c;
            grad[1] += w * d_c * sq_dist(&t.x[i], &t.x[j]) * inv_l2;
        }
        grad[2] += (f.alpha[i] * f.alpha[i] - k_inv[(i, i)]) * h.noise;
    }
    Ok((lml, grad.map(|g| 0.5 * g)))
}

/// Posterior mean and latent variance on the `size x size` grid, in the targets' units.
pub fn predict(t: &Training, h: &Hyper, size: usize) -> Result<(Vec<f32>, Vec<f32>), ModelError> {
    let (f, _) = factor(t, h)?;
    let n = t.x.len();
    let cells = size * size;
    let scale = if size > 1 {
        1.0 / (size - 1) as f64
    } else {
        1.0
    };
    let two_l2 = 2.0 * h.length_scale * h.length_scale;
    // K_* as an n x cells matrix, then V = L^-1 K_* in one triangular solve.
    let k_star = DMatrix::from_fn(n, cells, |i, c| {
        let q = [(c / size) as f64 * scale, (c % size) as f64 * scale];
        h.constant * (-sq_dist(&t.x[i], &q) / two_l2).exp()
    });
    let mean_norm = k_star.transpose() * &f.alpha;
    let v = f
        .chol
        .l_dirty()
        .solve_lower_triangular(&k_star)
        .ok_or_else(|| ModelError::GpFit("triangular solve failed".into()))?;
    let s2 = t.y_std * t.y_std;
    let mean = mean_norm
        .iter()
        .map(|m| (m * t.y_std + t.y_mean) as f32)
        .collect();
    let var = (0..cells)
        .map(|c| {
            let explained: f64 = v.column(c).norm_squared();
            ((h.constant - explained).max(0.0) * s2) as f32
        })
        .collect();
    Ok((mean, var))
}

/// Negative LML over log-hyperparameters, for L-BFGS. The bounds are kept by evaluating the
/// likelihood at the point clamped into the box plus a stiff quadratic penalty on the distance
/// outside it (a parameter at its bound, as the noise often is, ends there after clamping). The
/// cost is divided by the gradient norm at the start so that L-BFGS's first step, taken along the
/// raw gradient, is about one unit of log-space long instead of jumping across the box.
struct Objective<'a> {
    t: &'a Training,
    bounds: [[f64; 2]; 3],
    scale: f64,
    /// The last point evaluated (its bits) and its (cost, gradient).
    last: std::sync::Mutex<Option<(Vec<u64>, CostAndGradient)>>,
}

type CostAndGradient = (f64, [f64; 3]);

/// `theta` clamped into the log-space box.
fn clamp_theta(theta: &[f64], bounds: &[[f64; 2]; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for k in 0..3 {
        let [lo, hi] = bounds[k];
        out[k] = theta[k].clamp(lo, hi);
    }
    out
}

/// Stiffness of the out-of-bounds penalty, per unit of scaled cost.
const PENALTY: f64 = 1e3;

impl Objective<'_> {
    fn clamped(&self, theta: &[f64]) -> [f64; 3] {
        clamp_theta(theta, &self.bounds)
    }

    fn evaluate(&self, theta: &[f64]) -> Result<(f64, [f64; 3]), ArgminError> {
        // L-BFGS asks for the cost and the gradient at the same point one after the other:
        // one factorisation serves both.
        let key: Vec<u64> = theta.iter().map(|v| v.to_bits()).collect();
        if let Ok(cache) = self.last.lock()
            && let Some((k, value)) = cache.as_ref()
            && *k == key
        {
            return Ok(*value);
        }
        let value = self.compute(theta)?;
        if let Ok(mut cache) = self.last.lock() {
            *cache = Some((key, value));
        }
        Ok(value)
    }

    fn compute(&self, theta: &[f64]) -> Result<(f64, [f64; 3]), ArgminError> {
        let inside = self.clamped(theta);
        let (lml, g) = log_marginal_likelihood(self.t, &Hyper::from_theta(&inside))
            .map_err(|e| ArgminError::msg(e.to_string()))?;
        let mut cost = -lml / self.scale;
        let mut grad = [0.0; 3];
        for k in 0..3 {
            let out = theta[k] - inside[k];
            cost += 0.5 * PENALTY * out * out;
            grad[k] = if out == 0.0 {
                -g[k] / self.scale
            } else {
                PENALTY * out
            };
        }
        Ok((cost, grad))
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, theta: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.evaluate(theta)?.0)
    }
}

impl Gradient for Objective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, theta: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.evaluate(theta)?.1.to_vec())
    }
}

/// Fits the hyperparameters: L-BFGS from the initial values and from `restarts` random starts;
/// the best log marginal likelihood wins. Returns the hyperparameters and their LML.
pub fn fit(t: &Training, p: &GpParams) -> Result<(Hyper, f64), ModelError> {
    let bounds = p.log_bounds();
    let init = Hyper {
        constant: p.constant_init,
        length_scale: p.length_scale_init,
        noise: p.noise_init,
    };
    let mut rng = SimRng::new(p.seed);
    let mut starts = vec![init.theta()];
    for _ in 0..p.restarts {
        starts.push(bounds.map(|[lo, hi]| rng.uniform_in(lo, hi)));
    }
    let mut best: Option<(Hyper, f64)> = None;
    let mut last_error = None;
    for theta0 in starts {
        let (lml0, g0) = match log_marginal_likelihood(t, &Hyper::from_theta(&theta0)) {
            Ok(v) => v,
            Err(e) => {
                last_error = Some(e.to_string());
                continue;
            }
        };
        let norm = g0.iter().map(|g| g * g).sum::<f64>().sqrt();
        let objective = Objective {
            t,
            bounds,
            scale: norm.max(1.0),
            last: Default::default(),
        };
        let run = Executor::new(objective, LBFGS::new(MoreThuenteLineSearch::new(), 7))
            .configure(|state| state.param(theta0.to_vec()).max_iters(p.max_iterations))
            .run();
        // A start whose optimisation fails still counts with its initial point.
        let theta = match run {
            Ok(result) => result.state.best_param.unwrap_or_else(|| theta0.to_vec()),
            Err(e) => {
                last_error = Some(e.to_string());
                theta0.to_vec()
            }
        };
        let inside = clamp_theta(&theta, &bounds);
        let h = Hyper::from_theta(&inside);
        let lml = log_marginal_likelihood(t, &h).map_or(lml0, |(l, _)| l);
        if best.is_none_or(|(_, b)| lml > b) {
            best = Some((h, lml));
        }
    }
    best.ok_or_else(|| ModelError::GpFit(last_error.unwrap_or_else(|| "no start converged".into())))
}

/// The GP model of the field estimator.
pub struct GaussianProcess {
    p: GpParams,
    /// Hyperparameters of the last fit (for logs and tests).
    last: Option<Hyper>,
}

impl GaussianProcess {
    pub fn new(p: GpParams) -> Self {
        GaussianProcess { p, last: None }
    }

    pub fn last_hyper(&self) -> Option<Hyper> {
        self.last
    }
}

impl FieldModel for GaussianProcess {
    fn name(&self) -> &'static str {
        "gp"
    }

    fn estimate(&mut self, samples: &[Sample], size: usize) -> Result<FieldMaps, ModelError> {
        if size == 0 {
            return Err(ModelError::EmptyGrid(size));
        }
        let (good, rejected) = usable(samples, size);
        let cells = size * size;
        if good.is_empty() {
            // The prior: mean 0, variance C at the initial values, no noise seen yet.
            return Ok(FieldMaps {
                size,
                mean: vec![0.0; cells],
                epistemic: vec![self.p.constant_init as f32; cells],
                aleatoric: vec![0.0; cells],
                rejected,
            });
        }
        let t = training(&good, size);
        let (h, _) = fit(&t, &self.p)?;
        self.last = Some(h);
        let (mean, epistemic) = predict(&t, &h, size)?;
        let noise = (h.noise * t.y_std * t.y_std) as f32;
        Ok(FieldMaps {
            size,
            mean,
            epistemic,
            aleatoric: vec![noise; cells],
            rejected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_recovers_a_smooth_field_and_handles_bad_samples() {
        let size = 30;
        let truth = |r: usize, c: usize| {
            let (dr, dc) = (r as f64 - 15.0, c as f64 - 12.0);
            (0.9 * (-(dr * dr + dc * dc) / 40.0).exp()) as f32
        };
        let mut samples: Vec<Sample> = (0..size)
            .step_by(3)
            .flat_map(|r| (0..size).step_by(3).map(move |c| (r, c)))
            .map(|cell| Sample {
                cell,
                value: truth(cell.0, cell.1),
            })
            .collect();
        // A duplicate reading, a NaN and a cell off the grid.
        samples.push(samples[5]);
        samples.push(Sample {
            cell: (2, 2),
            value: f32::NAN,
        });
        samples.push(Sample {
            cell: (0, 31),
            value: 0.5,
        });
        let mut gp = GaussianProcess::new(GpParams::default());
        let maps = gp.estimate(&samples, size).unwrap();
        assert_eq!(maps.rejected, 2);
        assert!(
            maps.mean
                .iter()
                .chain(&maps.epistemic)
                .chain(&maps.aleatoric)
                .all(|v| v.is_finite())
        );
        let rmse = ((0..size * size)
            .map(|i| f64::from(maps.mean[i] - truth(i / size, i % size)).powi(2))
            .sum::<f64>()
            / (size * size) as f64)
            .sqrt();
        assert!(rmse < 0.03, "rmse {rmse}, fitted {:?}", gp.last_hyper());
        // Less uncertain on the samples than between them, on average.
        let (mut on, mut off) = ((0.0, 0), (0.0, 0));
        for i in 0..size * size {
            let slot = if (i / size) % 3 == 0 && (i % size) % 3 == 0 {
                &mut on
            } else {
                &mut off
            };
            slot.0 += f64::from(maps.epistemic[i]);
            slot.1 += 1;
        }
        assert!(
            on.0 / f64::from(on.1) < off.0 / f64::from(off.1),
            "{on:?} {off:?}"
        );
        let prior = gp.estimate(&[], size).unwrap();
        assert!(prior.mean.iter().all(|&v| v == 0.0) && prior.epistemic.iter().all(|&v| v == 1.0));
    }

    #[test]
    fn a_constant_field_and_a_single_sample_stay_finite() {
        let mut gp = GaussianProcess::new(GpParams::default());
        let one = [Sample {
            cell: (3, 3),
            value: 0.4,
        }];
        let m = gp.estimate(&one, 10).unwrap();
        assert!(
            m.mean.iter().all(|v| (v - 0.4).abs() < 1e-3),
            "{:?}",
            &m.mean[..5]
        );
        let flat: Vec<Sample> = (0..10)
            .map(|c| Sample {
                cell: (5, c),
                value: 0.2,
            })
            .collect();
        let m = gp.estimate(&flat, 10).unwrap();
        assert!(m.mean.iter().chain(&m.epistemic).all(|v| v.is_finite()));
    }

    #[test]
    fn bounds_outside_their_init_are_refused() {
        let p = GpParams {
            noise_init: 1.0,
            ..GpParams::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("gp.noise_init")
        );
    }
}
