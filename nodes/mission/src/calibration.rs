//! How well a model's uncertainty matches its errors, over errors pooled from many maps: RMSE,
//! Gaussian NLL, coverage of central intervals and their ECE, UCE over variance bins, the Spearman
//! correlation of the epistemic std with the absolute error; and two post-hoc recalibrations
//! (`asv calibrate`): the one factor on the variance with the lowest ECE (Gaussian intervals), or
//! the factor with the lowest UCE together with intervals read off the errors themselves (the
//! quantiles of |error| / std at each level, as in Kuleshov, Fenner and Ermon, "Accurate
//! Uncertainties for Deep Learning Using Calibrated Regression", 2018). Pure.

use field_estimator::IntervalLevel;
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
    /// The model's mean time per map \[ms\].
    pub ms: f64,
}

/// The Gaussian central intervals of [`LEVELS`]: z = probit((1 + level) / 2).
pub fn gaussian_intervals() -> Vec<IntervalLevel> {
    LEVELS
        .iter()
        .map(|&level| IntervalLevel {
            level,
            z: probit(0.5 + level / 2.0),
        })
        .collect()
}

/// Why a model's interval table cannot be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the interval table has levels {found:?}; the calibration report needs exactly {LEVELS:?}")]
pub struct LevelsMismatch {
    pub found: Vec<f64>,
}

impl ErrorPool {
    /// The fraction of errors inside the central interval of each of [`LEVELS`], with the
    /// variances multiplied by `scale` (Gaussian intervals).
    pub fn coverage(&self, scale: f64) -> Vec<f64> {
        self.coverage_scaled(&gaussian_intervals(), scale)
    }

    /// The fraction of errors inside each interval of `table`: |error| <= z x std.
    pub fn coverage_of(&self, table: &[IntervalLevel]) -> Vec<f64> {
        self.coverage_scaled(table, 1.0)
    }

    fn coverage_scaled(&self, table: &[IntervalLevel], scale: f64) -> Vec<f64> {
        let n = self.err.len().max(1) as f64;
        table
            .iter()
            .map(|l| {
                self.err
                    .iter()
                    .zip(&self.var)
                    .filter(|(e, v)| e.abs() <= l.z * (*v * scale).sqrt())
                    .count() as f64
                    / n
            })
            .collect()
    }

    /// ECE: the mean |coverage - level| over [`LEVELS`], the variances multiplied by `scale`
    /// (Gaussian intervals).
    pub fn ece(&self, scale: f64) -> f64 {
        ece_of(&gaussian_intervals(), &self.coverage(scale))
    }

    /// The intervals that hold each of [`LEVELS`] of this pool's errors: z at each level is that
    /// quantile of |error| / std (so they are exact on this pool; fit on one pool, score on
    /// another). The variances as they are.
    pub fn fit_intervals(&self) -> Vec<IntervalLevel> {
        let mut ratio: Vec<f64> = self
            .err
            .iter()
            .zip(&self.var)
            .map(|(e, v)| e.abs() / v.sqrt())
            .filter(|r| r.is_finite())
            .collect();
        ratio.sort_by(f64::total_cmp);
        let mut prev = f64::MIN_POSITIVE;
        LEVELS
            .iter()
            .map(|&level| {
                let z = if ratio.is_empty() {
                    probit(0.5 + level / 2.0)
                } else {
                    let k = ((level * ratio.len() as f64).ceil() as usize).clamp(1, ratio.len());
                    ratio[k - 1]
                };
                prev = z.max(prev);
                IntervalLevel { level, z: prev }
            })
            .collect()
    }

    /// UCE: over [`UCE_BINS`] equal-count bins of predicted variance, the count-weighted |mean
    /// variance - MSE|.
    pub fn uce(&self) -> f64 {
        let n = self.err.len().max(1) as f64;
        let mut order: Vec<usize> = (0..self.err.len()).collect();
        order.sort_by(|&a, &b| self.var[a].total_cmp(&self.var[b]));
        let mut uce = 0.0;
        for chunk in order.chunks(order.len().div_ceil(UCE_BINS).max(1)) {
            let k = chunk.len() as f64;
            let mv = chunk.iter().map(|&i| self.var[i]).sum::<f64>() / k;
            let mse = chunk.iter().map(|&i| self.err[i].powi(2)).sum::<f64>() / k;
            uce += k / n * (mv - mse).abs();
        }
        uce
    }

    /// The factor on the variances with the lowest UCE (the smallest such, on the log grid of
    /// [`SCALE_STEPS`]): the variance that matches the squared errors bin by bin.
    pub fn fit_uce_scale(&self) -> f64 {
        best_on_grid(|s| self.scaled(s).uce())
    }

    /// The factor on the variances with the lowest ECE (the smallest such, on a log grid).
    pub fn fit_scale(&self) -> f64 {
        best_on_grid(|s| self.ece(s))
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

    /// The pool's metrics with the variances as they are, the intervals Gaussian or, given a
    /// table, the model's recalibrated ones (which must be at [`LEVELS`]).
    pub fn metrics(&self, intervals: Option<&[IntervalLevel]>) -> Result<Metrics, LevelsMismatch> {
        let gaussian = gaussian_intervals();
        let table = match intervals {
            Some(t)
                if t.len() == LEVELS.len()
                    && t.iter()
                        .zip(LEVELS)
                        .all(|(l, p)| (l.level - p).abs() < 1e-9) =>
            {
                t
            }
            Some(t) => {
                return Err(LevelsMismatch {
                    found: t.iter().map(|l| l.level).collect(),
                });
            }
            None => &gaussian[..],
        };
        let n = self.err.len().max(1) as f64;
        let rmse = (self.err.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let nll = self
            .err
            .iter()
            .zip(&self.var)
            .map(|(e, v)| 0.5 * ((2.0 * std::f64::consts::PI * v).ln() + e * e / v))
            .sum::<f64>()
            / n;
        let coverage = self.coverage_of(table);
        let abs: Vec<f64> = self.err.iter().map(|e| e.abs()).collect();
        Ok(Metrics {
            cells: self.err.len(),
            rmse,
            nll,
            ece: ece_of(table, &coverage),
            ece_gaussian: self.ece(1.0),
            uce: self.uce(),
            spearman_epistemic_std_vs_abs_error: spearman(&self.epi_std, &abs),
            coverage: LEVELS
                .iter()
                .zip(&coverage)
                .map(|(&level, &observed)| Coverage { level, observed })
                .collect(),
            model_ms_per_map: self.ms,
            intervals: intervals.map(<[IntervalLevel]>::to_vec),
        })
    }
}

/// The mean |coverage - level| over a table's levels.
fn ece_of(table: &[IntervalLevel], coverage: &[f64]) -> f64 {
    table
        .iter()
        .zip(coverage)
        .map(|(l, c)| (l.level - c).abs())
        .sum::<f64>()
        / table.len().max(1) as f64
}

/// The factor on the log grid of [`SCALE_STEPS`] with the lowest `cost` (the smallest such).
fn best_on_grid(cost: impl Fn(f64) -> f64) -> f64 {
    let (lo, hi, per_decade) = SCALE_STEPS;
    (lo..=hi)
        .map(|k| 10f64.powf(f64::from(k) / per_decade))
        .map(|s| (s, cost(s)))
        .fold(
            (1.0, f64::INFINITY),
            |best, (s, e)| if e < best.1 { (s, e) } else { best },
        )
        .0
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
    /// Mean |observed - expected| coverage over [`LEVELS`], of the model's intervals (Gaussian
    /// unless it has recalibrated ones: `intervals`).
    pub ece: f64,
    /// The same for Gaussian intervals of the same variance.
    pub ece_gaussian: f64,
    /// Over [`UCE_BINS`] equal-count variance bins, the count-weighted |mean variance - MSE|.
    pub uce: f64,
    pub spearman_epistemic_std_vs_abs_error: f64,
    pub coverage: Vec<Coverage>,
    pub model_ms_per_map: f64,
    /// The recalibrated intervals `ece` and `coverage` were scored with; absent: Gaussian.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<Vec<IntervalLevel>>,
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
        let m = pool.metrics(None).unwrap();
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
        assert!(wide.metrics(None).unwrap().ece > 0.1);
        let s = wide.fit_scale();
        assert!((s - 0.25).abs() < 0.25 * 0.03, "fitted {s}");
        assert!(wide.scaled(s).metrics(None).unwrap().ece < 5e-3);
    }

    /// Errors from a heavy-tailed law (90 % from N(0, 0.5^2), 10 % from N(0, 3.25^2): variance
    /// 1.28) against a predicted variance of 1.28: the variance is right, the Gaussian intervals
    /// are not.
    fn heavy_tailed(k: usize, offset: usize) -> ErrorPool {
        let base = normal_errors(k);
        let err: Vec<f64> = (0..k)
            .map(|i| {
                let e = base[(i + offset) % k];
                if (i * 31 + offset).is_multiple_of(10) {
                    3.25 * e
                } else {
                    0.5 * e
                }
            })
            .collect();
        ErrorPool {
            var: vec![1.28; k],
            epi_std: vec![1.0; k],
            err,
            ms: 0.0,
        }
    }

    #[test]
    fn fitted_intervals_fix_the_ece_that_one_factor_cannot_without_spoiling_the_uce() {
        let (fit, score) = (heavy_tailed(40_000, 0), heavy_tailed(40_000, 17_771));
        let raw = score.metrics(None).unwrap();
        assert!(raw.ece > 0.08 && raw.uce < 0.05, "{raw:?}");
        // One factor with the lowest ECE narrows the variance far below the errors' (UCE up).
        let s = fit.fit_scale();
        let by_factor = score.scaled(s).metrics(None).unwrap();
        assert!(s < 0.6 && by_factor.uce > 0.4, "factor {s}: {by_factor:?}");
        // The UCE factor keeps the variance; intervals read off the fit pool's errors are right on
        // the other pool.
        let u = fit.fit_uce_scale();
        assert!((u - 1.0).abs() < 0.1, "{u}");
        let table = fit.scaled(u).fit_intervals();
        assert!(table.windows(2).all(|w| w[0].z <= w[1].z));
        assert!(field_estimator::check_intervals(&table).is_ok());
        let by_table = score.scaled(u).metrics(Some(&table)).unwrap();
        assert!(by_table.ece < 0.02, "{by_table:?}");
        assert!(by_table.uce < 0.05, "{by_table:?}");
        assert!(
            (by_table.ece_gaussian - raw.ece).abs() < 0.03,
            "{by_table:?}"
        );
        assert_eq!(by_table.intervals.as_deref(), Some(&table[..]));
        // A table at other levels cannot be scored against these levels.
        let odd = [IntervalLevel {
            level: 0.95,
            z: 2.0,
        }];
        assert_eq!(score.metrics(Some(&odd)).unwrap_err().found, vec![0.95]);
    }
}
