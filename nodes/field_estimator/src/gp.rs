//! The Gaussian Process baseline, as scikit-learn's GaussianProcessRegressor does it in the
//! authors' code: kernel C x RBF(l) + White(noise), coordinates normalised to [0, 1], targets
//! normalised to zero mean and unit variance, hyperparameters by L-BFGS on the log marginal
//! likelihood within bounds (kept by a sine map of log-space, see `Objective`), from the initial
//! values and then `restarts` log-uniform random starts; refitted on all samples at every call.
//! The mean map is the posterior mean; epistemic = the latent posterior variance, aleatoric = the
//! fitted white-noise level (their sum is scikit-learn's predictive variance).

use crate::{FieldMaps, FieldModel, ModelError, Sample, linalg, usable};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use asv_core::params::{InvalidParam, positive};
use asv_core::rng::SimRng;
use nalgebra::{DMatrix, DVector};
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
    /// The inputs' grid cells (row, col).
    pub cells: Vec<(usize, usize)>,
    /// Grid spacing in normalised units, 1 / (size - 1).
    pub spacing: f64,
    /// Targets (y - mean) / std.
    pub y: DVector<f64>,
    pub y_mean: f64,
    pub y_std: f64,
    /// Squared distances between the inputs (n x n).
    pub d2: DMatrix<f64>,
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
    let d2 = DMatrix::from_fn(x.len(), x.len(), |i, j| sq_dist(&x[i], &x[j]));
    Training {
        x,
        cells: points.iter().map(|s| s.cell).collect(),
        spacing: scale,
        y,
        y_mean,
        y_std,
        d2,
    }
}

/// `exp(-x)` for `x >= 0`, flushed to zero below 1e-150 (`x > 345`). Far-apart points with a
/// short length-scale otherwise give subnormal covariances, on which the matrix products run tens
/// of times slower; a product of two factors that were not flushed (each >= 1e-150) is still a
/// normal number (>= 1e-300).
fn exp_neg(x: f64) -> f64 {
    if x > 345.0 { 0.0 } else { (-x).exp() }
}

fn sq_dist(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The buffers of one likelihood evaluation (n x n each), reused by the evaluations of a fit so
/// that none of them allocates: the RBF part of the covariance, its factor, the factor's inverse,
/// `K^-1`, and `alpha = K^-1 y`. Filled by `Workspace::factor`.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// Lower triangle and diagonal of the RBF part (without C; zeros above the diagonal).
    rbf: DMatrix<f64>,
    /// `K = L L^T`, zeros above the diagonal.
    l: DMatrix<f64>,
    l_inv: DMatrix<f64>,
    /// The lower triangle of `K^-1` (above the diagonal blocks unspecified).
    k_inv: DMatrix<f64>,
    alpha: DVector<f64>,
}

fn square(m: &mut DMatrix<f64>, n: usize) {
    if m.shape() != (n, n) {
        *m = DMatrix::zeros(n, n);
    }
}

impl Workspace {
    /// Factorises the training covariance at `h`: `rbf`, `l`, `l_inv` and `alpha`.
    fn factor(&mut self, t: &Training, h: &Hyper) -> Result<(), ModelError> {
        let n = t.x.len();
        if n == 0 {
            return Err(ModelError::GpFit("no training points".into()));
        }
        square(&mut self.rbf, n);
        square(&mut self.l, n);
        square(&mut self.l_inv, n);
        rbf_lower(t, h.length_scale, &mut self.rbf);
        let (rbf, l) = (self.rbf.as_slice(), self.l.as_mut_slice());
        for (k, r) in l.iter_mut().zip(rbf) {
            *k = r * h.constant;
        }
        for i in 0..n {
            self.l[(i, i)] += h.noise + JITTER;
        }
        let not_pd = || ModelError::GpFit(format!("covariance not positive definite at {h:?}"));
        linalg::factor_in_place(&mut self.l, &mut self.l_inv).ok_or_else(not_pd)?;
        self.alpha = linalg::cholesky_solve(&self.l, &t.y).ok_or_else(not_pd)?;
        Ok(())
    }
}

/// Writes the lower triangle and diagonal of the RBF part of the training covariance (without
/// C) into `rbf` (n x n; above the diagonal left as it is). The inputs lie on the grid, so the
/// kernel is a product of two factors of the row and column offsets in cells, each from a table:
/// `exp(-(dr^2 + dc^2) s^2 / 2 l^2) = e(dr) e(dc)`, no exponential per pair. Flushed to zero
/// below `exp(-345)` as [`exp_neg`] does.
fn rbf_lower(t: &Training, length_scale: f64, rbf: &mut DMatrix<f64>) {
    let n = t.x.len();
    let scale = t.spacing * t.spacing / (2.0 * length_scale * length_scale);
    let reach = t.cells.iter().map(|&(r, c)| r.max(c)).max().unwrap_or(0) + 1;
    let table: Vec<f64> = (0..reach)
        .map(|k| exp_neg((k * k) as f64 * scale))
        .collect();
    let flush = (-345.0f64).exp();
    for (j, column) in rbf.as_mut_slice().chunks_exact_mut(n).enumerate() {
        column[j] = 1.0;
        let (rj, cj) = t.cells[j];
        for (v, &(ri, ci)) in column[j + 1..].iter_mut().zip(&t.cells[j + 1..]) {
            let k = table[ri.abs_diff(rj)] * table[ci.abs_diff(cj)];
            *v = if k < flush { 0.0 } else { k };
        }
    }
}

/// Log marginal likelihood at `h` and its gradient with respect to log C, log l, log noise.
pub fn log_marginal_likelihood(t: &Training, h: &Hyper) -> Result<(f64, [f64; 3]), ModelError> {
    log_marginal_likelihood_in(t, h, &mut Workspace::default())
}

/// [`log_marginal_likelihood`] with the caller's buffers.
pub fn log_marginal_likelihood_in(
    t: &Training,
    h: &Hyper,
    work: &mut Workspace,
) -> Result<(f64, [f64; 3]), ModelError> {
    let n = t.x.len();
    work.factor(t, h)?;
    let log_det_half: f64 = work.l.diagonal().iter().map(|d| d.ln()).sum();
    let lml = -0.5 * t.y.dot(&work.alpha)
        - log_det_half
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    // d lml / d theta_j = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta_j), K^-1 = L^-T L^-1; every
    // matrix here is symmetric, so the strict lower triangle counts twice (and only the lower
    // triangle of K^-1 is computed).
    square(&mut work.k_inv, n);
    linalg::lower_gram_into(&work.l_inv, &mut work.k_inv);
    let inv_l2 = 1.0 / (h.length_scale * h.length_scale);
    let (k_inv, rbf_s, d2, a) = (
        work.k_inv.as_slice(),
        work.rbf.as_slice(),
        t.d2.as_slice(),
        work.alpha.as_slice(),
    );
    let (mut g_c, mut g_l, mut g_noise) = (0.0, 0.0, 0.0);
    for j in 0..n {
        let col = j * n;
        let w_jj = a[j] * a[j] - k_inv[col + j];
        g_c += w_jj;
        g_noise += w_jj;
        let (mut s_c, mut s_l) = (0.0, 0.0);
        for i in j + 1..n {
            let w = a[i] * a[j] - k_inv[col + i];
            let r = rbf_s[col + i];
            s_c += w * r;
            s_l += w * r * d2[col + i];
        }
        g_c += 2.0 * s_c;
        g_l += 2.0 * s_l;
    }
    let grad = [
        g_c * h.constant,
        g_l * h.constant * inv_l2,
        g_noise * h.noise,
    ];
    Ok((lml, grad.map(|g| 0.5 * g)))
}

/// Posterior mean and latent variance on the `size x size` grid, in the targets' units.
///
/// The inputs lie on the grid and the RBF is a Gaussian, separable along rows and columns, so no
/// product per (cell, input) pair is needed. With `e(k) = exp(-k^2 s^2 / 2 l^2)` for an offset of
/// `k` cells (`s` the grid spacing in normalised coordinates):
/// - mean: `C sum_i alpha_i e(r - r_i) e(c - c_i) = C (E Z E^T)[r, c]`, `E[r, a] = e(r - a)` and
///   `Z` the grid holding `alpha_i` at the cell of input `i`;
/// - explained variance: `k_*^T K^-1 k_* = C^2 sum_ij A_ij e(r - r_i) e(r - r_j) e(c - c_i) e(c - c_j)`
///   with `A = K^-1`, and `e(r - r_i) e(r - r_j) = g(2r - r_i - r_j) g(r_i - r_j)`,
///   `g(k) = exp(-k^2 s^2 / 4 l^2)`: a Gaussian about the pair's midpoint. Summed into a
///   half-cell grid, `W[p, q] = sum over r_i + r_j = p, c_i + c_j = q of A_ij g(r_i - r_j)
///   g(c_i - c_j)`, it is `C^2 (G W G^T)[r, c]` with `G[r, p] = g(2r - p)`.
///
/// `O(n^3 + size^3)` instead of `O(n^2 size^2)`. Terms below [`linalg::TINY`] are dropped between
/// the products (no subnormal operands).
pub fn predict(t: &Training, h: &Hyper, size: usize) -> Result<(Vec<f32>, Vec<f32>), ModelError> {
    let mut f = Workspace::default();
    f.factor(t, h)?;
    let n = t.x.len();
    square(&mut f.k_inv, n);
    linalg::lower_gram_into(&f.l_inv, &mut f.k_inv);
    let s2l2 = (t.spacing / h.length_scale).powi(2);
    let half = 2 * size - 1;
    let e: Vec<f64> = (0..size)
        .map(|k| exp_neg((k * k) as f64 * s2l2 / 2.0))
        .collect();
    let g: Vec<f64> = (0..half)
        .map(|k| exp_neg((k * k) as f64 * s2l2 / 4.0))
        .collect();
    // Pairs of inputs into the half-cell grid (the strict lower triangle of A counts twice).
    let mut w = DMatrix::<f64>::zeros(half, half);
    let a = f.k_inv.as_slice();
    for (j, &(rj, cj)) in t.cells.iter().enumerate() {
        w[(2 * rj, 2 * cj)] += a[j * n + j];
        for (i, &(ri, ci)) in t.cells.iter().enumerate().skip(j + 1) {
            let k = g[ri.abs_diff(rj)] * g[ci.abs_diff(cj)];
            if k >= linalg::TINY {
                w[(ri + rj, ci + cj)] += 2.0 * a[j * n + i] * k;
            }
        }
    }
    linalg::flush_tiny(w.as_mut_slice());
    let gm = DMatrix::from_fn(size, half, |r, p| g[(2 * r).abs_diff(p)]);
    let mut gw = &gm * &w;
    linalg::flush_tiny(gw.as_mut_slice());
    let explained = &gw * gm.transpose();
    let mut z = DMatrix::<f64>::zeros(size, size);
    for (&(r, c), &alpha) in t.cells.iter().zip(f.alpha.iter()) {
        z[(r, c)] = alpha;
    }
    linalg::flush_tiny(z.as_mut_slice());
    let em = DMatrix::from_fn(size, size, |r, a| e[r.abs_diff(a)]);
    let mut ez = &em * &z;
    linalg::flush_tiny(ez.as_mut_slice());
    let mean_norm = &ez * em.transpose();
    let s2 = t.y_std * t.y_std;
    let c2 = h.constant * h.constant;
    let mut mean = vec![0f32; size * size];
    let mut var = vec![0f32; size * size];
    for r in 0..size {
        for c in 0..size {
            let m = h.constant * mean_norm[(r, c)];
            mean[r * size + c] = (m * t.y_std + t.y_mean) as f32;
            let v = h.constant - c2 * explained[(r, c)];
            var[r * size + c] = (v.max(0.0) * s2) as f32;
        }
    }
    Ok((mean, var))
}

/// Negative LML for L-BFGS over unconstrained coordinates `u` ([`theta_of`]): every point L-BFGS
/// tries lies inside the bounds and the surface stays smooth (a clamp with a penalty wall made
/// L-BFGS crawl along the wall for hundreds of evaluations; a logistic map, tens, as the cost
/// flattens exponentially towards a bound). With the sine map an optimum on a bound is a smooth
/// minimum in `u`, reached in a few steps; [`fit`] then snaps it exactly onto the bound. The cost is divided by the
/// gradient norm at the start so that L-BFGS's first step, along the raw gradient, is about one
/// unit long.
struct Objective<'a> {
    t: &'a Training,
    bounds: [[f64; 2]; 3],
    scale: f64,
    /// The last point evaluated (its bits) and its (cost, gradient).
    last: std::sync::Mutex<Option<(Vec<u64>, CostAndGradient)>>,
    /// The buffers every evaluation of the fit reuses.
    work: &'a std::sync::Mutex<Workspace>,
}

type CostAndGradient = (f64, [f64; 3]);

/// Log-hyperparameters of the unconstrained `u`: `lo + (hi - lo) (1 + sin u) / 2` (MINUIT's map
/// for bounded parameters).
fn theta_of(u: &[f64], bounds: &[[f64; 2]; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let [lo, hi] = bounds[k];
        (lo + (hi - lo) * 0.5 * (1.0 + u[k].sin())).clamp(lo, hi)
    })
}

/// d theta / d u.
fn dtheta_du(u: &[f64], bounds: &[[f64; 2]; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let [lo, hi] = bounds[k];
        (hi - lo) * 0.5 * u[k].cos()
    })
}

/// The unconstrained coordinates of `theta`. A start on or next to a bound is moved 1 % of the
/// box inside it, where the map's slope lets the optimiser move it either way.
fn u_of(theta: &[f64; 3], bounds: &[[f64; 2]; 3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let [lo, hi] = bounds[k];
        let s = ((theta[k] - lo) / (hi - lo)).clamp(0.01, 0.99);
        (2.0 * s - 1.0).asin()
    })
}

impl Objective<'_> {
    fn evaluate(&self, u: &[f64]) -> Result<CostAndGradient, ArgminError> {
        // L-BFGS asks for the cost and the gradient at the same point one after the other:
        // one factorisation serves both.
        let key: Vec<u64> = u.iter().map(|v| v.to_bits()).collect();
        if let Ok(cache) = self.last.lock()
            && let Some((k, value)) = cache.as_ref()
            && *k == key
        {
            return Ok(*value);
        }
        let value = self.compute(u)?;
        if let Ok(mut cache) = self.last.lock() {
            *cache = Some((key, value));
        }
        Ok(value)
    }

    fn compute(&self, u: &[f64]) -> Result<CostAndGradient, ArgminError> {
        let theta = theta_of(u, &self.bounds);
        let mut work = self
            .work
            .lock()
            .map_err(|_| ArgminError::msg("GP workspace poisoned"))?;
        let (lml, g) = log_marginal_likelihood_in(self.t, &Hyper::from_theta(&theta), &mut work)
            .map_err(|e| ArgminError::msg(e.to_string()))?;
        let slope = dtheta_du(u, &self.bounds);
        let grad = std::array::from_fn(|k| -g[k] * slope[k] / self.scale);
        Ok((-lml / self.scale, grad))
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.evaluate(u)?.0)
    }
}

impl Gradient for Objective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, u: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.evaluate(u)?.1.to_vec())
    }
}

/// Moves each log-hyperparameter within `1e-3` of the box's width from a bound onto it when that
/// does not lower the likelihood (as L-BFGS-B would leave it there).
fn snap_to_bounds(
    t: &Training,
    theta: [f64; 3],
    lml: f64,
    bounds: &[[f64; 2]; 3],
    work: &mut Workspace,
) -> ([f64; 3], f64) {
    let mut best = (theta, lml);
    for k in 0..3 {
        let [lo, hi] = bounds[k];
        let near = 1e-3 * (hi - lo);
        for edge in [lo, hi] {
            if (best.0[k] - edge).abs() < near && best.0[k] != edge {
                let mut trial = best.0;
                trial[k] = edge;
                if let Ok((l, _)) = log_marginal_likelihood_in(t, &Hyper::from_theta(&trial), work)
                    && l >= best.1
                {
                    best = (trial, l);
                }
            }
        }
    }
    best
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
    let work = std::sync::Mutex::new(Workspace::default());
    for theta0 in starts {
        let u0 = u_of(&theta0, &bounds);
        let mut objective = Objective {
            t,
            bounds,
            scale: 1.0,
            last: Default::default(),
            work: &work,
        };
        let (cost0, g0) = match objective.compute(&u0) {
            Ok(v) => v,
            Err(e) => {
                last_error = Some(e.to_string());
                continue;
            }
        };
        let lml0 = -cost0;
        let scale = g0.iter().map(|g| g * g).sum::<f64>().sqrt().max(1.0);
        objective.scale = scale;
        // The start's value, in the scaled units, is the optimiser's first evaluation.
        objective.last = std::sync::Mutex::new(Some((
            u0.iter().map(|v| v.to_bits()).collect(),
            (cost0 / scale, g0.map(|g| g / scale)),
        )));
        // scipy's L-BFGS-B stopping rules as scikit-learn runs it (factr 1e7: a decrease of the
        // cost below 1e7 eps relative to it; pgtol 1e-5 on the gradient), in our scaled units.
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
            .with_tolerance_cost(1e7 * f64::EPSILON * lml0.abs().max(1.0) / scale)
            .and_then(|s| s.with_tolerance_grad(1e-5 / scale));
        let run = solver.and_then(|solver| {
            Executor::new(objective, solver)
                .configure(|state| state.param(u0.to_vec()).max_iters(p.max_iterations))
                .run()
        });
        // A start whose optimisation fails still counts with its initial point.
        let (u, lml) = match run {
            Ok(result) => match result.state.best_param {
                Some(u) => (u, -result.state.best_cost * scale),
                None => (u0.to_vec(), lml0),
            },
            Err(e) => {
                last_error = Some(e.to_string());
                (u0.to_vec(), lml0)
            }
        };
        let theta = theta_of(&u, &bounds);
        let mut buffers = work
            .lock()
            .map_err(|_| ModelError::GpFit("GP workspace poisoned".into()))?;
        let (theta, lml) = snap_to_bounds(t, theta, lml, &bounds, &mut buffers);
        drop(buffers);
        if best.is_none_or(|(_, b)| lml > b) {
            best = Some((Hyper::from_theta(&theta), lml));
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
    fn predictions_match_the_direct_formulas_at_short_and_long_length_scales() {
        // A vessel-like leg and a few scattered cells on a 40 x 40 grid. At l = 0.01 (0.4 cells)
        // most cells are out of every input's reach and keep the prior; at 0.3 none is. A noise
        // at the lower bound (1e-5) makes K the worst conditioned the fits can choose.
        let size = 40;
        let mut samples: Vec<Sample> = (5..35)
            .map(|c| Sample {
                cell: (12, c),
                value: 0.3 + 0.01 * c as f32,
            })
            .collect();
        for (i, cell) in [(3, 3), (30, 8), (25, 31), (38, 38)]
            .into_iter()
            .enumerate()
        {
            samples.push(Sample {
                cell,
                value: 0.1 * i as f32,
            });
        }
        let t = training(&samples, size);
        let n = t.x.len();
        for (length_scale, noise) in [(0.01, 1e-3), (0.3, 1e-3), (0.05, 1e-5), (0.3, 1e-5)] {
            let h = Hyper {
                constant: 0.8,
                length_scale,
                noise,
            };
            let (mean, var) = predict(&t, &h, size).unwrap();
            let kernel = |a: &[f64; 2], b: &[f64; 2]| {
                h.constant * (-sq_dist(a, b) / (2.0 * length_scale * length_scale)).exp()
            };
            let k = DMatrix::from_fn(n, n, |i, j| {
                kernel(&t.x[i], &t.x[j]) + if i == j { noise + JITTER } else { 0.0 }
            });
            let chol = k.cholesky().unwrap();
            let alpha = chol.solve(&t.y);
            let s = 1.0 / (size - 1) as f64;
            let mut prior_cells = 0;
            for cell in 0..size * size {
                let x = [(cell / size) as f64 * s, (cell % size) as f64 * s];
                let k_star = DVector::from_fn(n, |i, _| kernel(&t.x[i], &x));
                let m = k_star.dot(&alpha) * t.y_std + t.y_mean;
                let v =
                    (h.constant - k_star.dot(&chol.solve(&k_star))).max(0.0) * t.y_std * t.y_std;
                assert!(
                    (f64::from(mean[cell]) - m).abs() < 1e-5,
                    "l {length_scale} cell {cell}: mean {} vs {m}",
                    mean[cell]
                );
                assert!(
                    (f64::from(var[cell]) - v).abs() < 1e-6 * (1.0 + v),
                    "l {length_scale} cell {cell}: var {} vs {v}",
                    var[cell]
                );
                prior_cells += usize::from(mean[cell] == t.y_mean as f32);
            }
            if length_scale < 0.02 {
                assert!(
                    prior_cells > size * size / 2,
                    "{prior_cells} cells at the prior"
                );
            }
        }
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
