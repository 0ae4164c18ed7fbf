//! How well a model's uncertainty matches its errors, over errors pooled from many maps: RMSE,
//! Gaussian NLL, coverage of central intervals and their ECE, UCE over variance bins, the Spearman
//! correlation of the epistemic std with the absolute error, and the one factor on the variance
//! with the lowest ECE (`asv calibrate`). Pure.

use serde::{Deserialize, Serialize};

/// Factors tried by --fit-scale: 10^-3 .. 10^1, 40 per decade.
pub const SCALE_STEPS: (i32, i32, f64) = (-120, 40, 40.0);

/// Central-interval confidence levels of the ECE and the reliability diagram.
pub const LEVELS: [f64; 9] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
/// Variance bins of the UCE.
pub const UCE_BINS: usize = 10;
/// Smallest predictive variance the metrics use (a model may claim certainty).
pub const MIN_VARIANCE: f64 = 1e-6;

/// Inverse of the standard normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
#[allow(clippy::excessive_precision)]
pub fn probit(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let lo = 0.02425;
    if p < lo {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p > 1.0 - lo {
        -probit(1.0 - p)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Ranks with ties averaged.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0;
        for k in i..=j {
            r[idx[k]] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation (0 when either side is constant).
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa == 0.0 || sbb == 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Errors and predicted variances pooled over the unobserved cells of every map.
#[derive(Debug, Clone, Default)]
pub struct ErrorPool {
    /// Truth minus predicted mean.
    pub err: Vec<f64>,
    /// Predicted variance (epistemic + aleatoric).
    pub var: Vec<f64>,
    /// Epistemic standard deviation.
    pub epi_std: Vec<f64>,
    /// The model's mean time per map [ms].
    pub ms: f64,
}

impl ErrorPool {
    /// The fraction of errors inside the central interval of each of [`LEVELS`], with the
    /// variances multiplied by `scale`.
    pub fn coverage(&self, scale: f64) -> Vec<f64> {
        let n = self.err.len().max(1) as f64;
        LEVELS
            .iter()
            .map(|&p| {
                let z = probit(0.5 + p / 2.0);
                self.err
                    .iter()
                    .zip(&self.var)
                    .filter(|(e, v)| e.abs() <= z * (*v * scale).sqrt())
                    .count() as f64
                    / n
            })
            .collect()
    }

    /// ECE: the mean |coverage - level| over [`LEVELS`], the variances multiplied by `scale`.
    pub fn ece(&self, scale: f64) -> f64 {
        let coverage = self.coverage(scale);
        LEVELS
            .iter()
            .zip(&coverage)
            .map(|(p, c)| (p - c).abs())
            .sum::<f64>()
            / LEVELS.len() as f64
    }

    /// The factor on the variances with the lowest ECE (the smallest such, on a log grid).
    pub fn fit_scale(&self) -> f64 {
        let (lo, hi, per_decade) = SCALE_STEPS;
        (lo..=hi)
            .map(|k| 10f64.powf(f64::from(k) / per_decade))
            .map(|s| (s, self.ece(s)))
            .fold(
                (1.0, f64::INFINITY),
                |best, (s, e)| if e < best.1 { (s, e) } else { best },
            )
            .0
    }

    /// The pool with every variance multiplied by `scale`.
    pub fn scaled(&self, scale: f64) -> ErrorPool {
        ErrorPool {
            err: self.err.clone(),
            var: self
                .var
                .iter()
                .map(|v| (v * scale).max(MIN_VARIANCE))
                .collect(),
            epi_std: self.epi_std.clone(),
            ms: self.ms,
        }
    }

    /// The pool's metrics with the variances as they are.
    pub fn metrics(&self) -> Metrics {
        let n = self.err.len().max(1) as f64;
        let rmse = (self.err.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let nll = self
            .err
            .iter()
            .zip(&self.var)
            .map(|(e, v)| 0.5 * ((2.0 * std::f64::consts::PI * v).ln() + e * e / v))
            .sum::<f64>()
            / n;
        let coverage = self.coverage(1.0);
        let ece = self.ece(1.0);
        // UCE: equal-count bins of predicted variance, |mean variance - mean squared error|.
        let mut order: Vec<usize> = (0..self.err.len()).collect();
        order.sort_by(|&a, &b| self.var[a].total_cmp(&self.var[b]));
        let mut uce = 0.0;
        for chunk in order.chunks(order.len().div_ceil(UCE_BINS).max(1)) {
            let k = chunk.len() as f64;
            let mv = chunk.iter().map(|&i| self.var[i]).sum::<f64>() / k;
            let mse = chunk.iter().map(|&i| self.err[i].powi(2)).sum::<f64>() / k;
            uce += k / n * (mv - mse).abs();
        }
        let abs: Vec<f64> = self.err.iter().map(|e| e.abs()).collect();
        Metrics {
            cells: self.err.len(),
            rmse,
            nll,
            ece,
            uce,
            spearman_epistemic_std_vs_abs_error: spearman(&self.epi_std, &abs),
            coverage: LEVELS
                .iter()
                .zip(&coverage)
                .map(|(&level, &observed)| Coverage { level, observed })
                .collect(),
            model_ms_per_map: self.ms,
        }
    }
}

/// Observed coverage of one central-interval confidence level.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    pub level: f64,
    pub observed: f64,
}

/// How well one model's uncertainty matches its errors.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Metrics {
    pub cells: usize,
    pub rmse: f64,
    /// Gaussian negative log-likelihood of the errors, mean over cells.
    pub nll: f64,
    /// Mean |observed - expected| coverage over [`LEVELS`].
    pub ece: f64,
    /// Over [`UCE_BINS`] equal-count variance bins, the count-weighted |mean variance - MSE|.
    pub uce: f64,
    pub spearman_epistemic_std_vs_abs_error: f64,
    pub coverage: Vec<Coverage>,
    pub model_ms_per_map: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `k` errors drawn exactly at the quantiles of N(0, 1), in a scrambled order (7919 is prime
    /// to 2000), so every variance bin gets a mix.
    fn normal_errors(k: usize) -> Vec<f64> {
        (0..k)
            .map(|i| probit(((i * 7919) % k) as f64 / k as f64 + 0.5 / k as f64))
            .collect()
    }

    #[test]
    fn the_statistics_are_right() {
        assert!((probit(0.975) - 1.959_963_985).abs() < 1e-6);
        assert!((probit(0.5)).abs() < 1e-12);
        assert!((probit(0.01) + 2.326_347_874).abs() < 1e-6);
        assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 35.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&[1.0, 1.0], &[1.0, 2.0]), 0.0);
        // Perfect coverage: ECE 0.
        let k = 2000;
        let pool = ErrorPool {
            var: vec![1.0; k],
            epi_std: vec![1.0; k],
            err: normal_errors(k),
            ms: 0.0,
        };
        let m = pool.metrics();
        assert!(m.ece < 2e-3, "{m:?}");
        assert!(m.uce < 0.05, "{m:?}");
        assert_eq!(m.coverage.len(), LEVELS.len());
    }

    #[test]
    fn the_fitted_factor_undoes_a_variance_four_times_too_wide() {
        let k = 2000;
        let wide = ErrorPool {
            var: vec![4.0; k],
            epi_std: vec![2.0; k],
            err: normal_errors(k),
            ms: 0.0,
        };
        assert!(wide.metrics().ece > 0.1);
        let s = wide.fit_scale();
        assert!((s - 0.25).abs() < 0.25 * 0.03, "fitted {s}");
        assert!(wide.scaled(s).metrics().ece < 5e-3);
    }
}
