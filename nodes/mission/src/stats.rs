//! Summary statistics of an experiment: means, medians, the paper's claims as relative differences
//! between paired episodes with bootstrap standard errors, and curves over distance travelled.
//! Pure and seeded: the same episodes give the same numbers.

use asv_core::rng::SimRng;

/// Mean and (population) standard deviation; NaN for no values.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt(),
    )
}

/// Median (the mean of the two middle values for an even count, as numpy and pandas); NaN for
/// no values.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// How a group of episodes is summarised in a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    Mean,
    Median,
}

impl Statistic {
    pub fn of(self, v: &[f64]) -> f64 {
        match self {
            Statistic::Mean => mean_std(v).0,
            Statistic::Median => median(v),
        }
    }
}

/// A ratio of two statistics over paired samples, with the bootstrap standard error of the ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ratio {
    /// statistic(a) / statistic(b).
    pub value: f64,
    /// Standard deviation of the ratio over bootstrap resamples of the pairs.
    pub se: f64,
}

/// Bootstrap resamples for [`paired_ratio`].
pub const BOOTSTRAP: usize = 2000;

/// `stat(a) / stat(b)` where `a[k]` and `b[k]` belong together (the same scenario, or the same
/// scenario and policy), with its standard error from [`BOOTSTRAP`] resamples of the pairs
/// (seeded: deterministic). The relative difference the paper quotes is `value - 1`.
pub fn paired_ratio(a: &[f64], b: &[f64], stat: Statistic, seed: u64) -> Ratio {
    let n = a.len().min(b.len());
    let value = stat.of(&a[..n]) / stat.of(&b[..n]);
    if n < 2 {
        return Ratio {
            value,
            se: f64::NAN,
        };
    }
    let mut rng = SimRng::new(seed);
    let (mut ra, mut rb) = (vec![0.0; n], vec![0.0; n]);
    let ratios: Vec<f64> = (0..BOOTSTRAP)
        .map(|_| {
            for k in 0..n {
                let i = ((rng.uniform() * n as f64) as usize).min(n - 1);
                ra[k] = a[i];
                rb[k] = b[i];
            }
            stat.of(&ra) / stat.of(&rb)
        })
        .filter(|r| r.is_finite())
        .collect();
    Ratio {
        value,
        se: mean_std(&ratios).1,
    }
}

/// A metric of one episode sampled at whole cells of distance travelled: `points` are (distance
/// \[cells\], value) in order of distance; the value at `d` is that of the last point at or before
/// `d` (the first point's before it), held to the end once the episode is over. Returns the
/// values at 0, 1, ..., `until`.
pub fn over_distance(points: &[(f64, f64)], until: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(until + 1);
    let mut k = 0;
    for d in 0..=until {
        while k + 1 < points.len() && points[k + 1].0 <= d as f64 + 1e-9 {
            k += 1;
        }
        out.push(points.get(k).map_or(f64::NAN, |p| p.1));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aggregation_matches_a_hand_computation() {
        let v = [0.2, 0.5, 0.1, 0.4];
        let (m, s) = mean_std(&v);
        // Mean 1.2 / 4 = 0.3; squared deviations 0.01 + 0.04 + 0.04 + 0.01 = 0.1, / 4 = 0.025.
        assert!((m - 0.3).abs() < 1e-12);
        assert!((s - 0.025f64.sqrt()).abs() < 1e-12);
        assert!((median(&v) - 0.3).abs() < 1e-12);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert!(median(&[]).is_nan() && mean_std(&[]).0.is_nan());
    }

    #[test]
    fn a_paired_ratio_and_its_standard_error() {
        // b is a with a constant factor: the ratio is exact in every resample.
        let a: Vec<f64> = (1..=50).map(f64::from).collect();
        let b: Vec<f64> = a.iter().map(|x| 2.0 * x).collect();
        let r = paired_ratio(&a, &b, Statistic::Mean, 1);
        assert!((r.value - 0.5).abs() < 1e-12 && r.se < 1e-12);
        // Noisy pairs: the standard error is near the delta method's for a ratio of means.
        let mut rng = SimRng::new(3);
        let b: Vec<f64> = (0..400).map(|_| 1.0 + rng.uniform()).collect();
        let a: Vec<f64> = b.iter().map(|x| 0.5 * x + 0.2 * rng.normal()).collect();
        let r = paired_ratio(&a, &b, Statistic::Mean, 2);
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - r.value * y).collect();
        let delta = mean_std(&d).1 / (400f64.sqrt() * mean_std(&b).0);
        assert!((r.se / delta - 1.0).abs() < 0.15, "{} vs {delta}", r.se);
        assert_eq!(r, paired_ratio(&a, &b, Statistic::Mean, 2));
        let m = paired_ratio(&a, &b, Statistic::Median, 2);
        assert!((m.value - median(&a) / median(&b)).abs() < 1e-12 && m.se > 0.0);
    }

    #[test]
    fn a_curve_over_distance_holds_its_last_value() {
        let points = [(0.0, 1.0), (1.5, 0.8), (3.0, 0.5), (7.2, 0.4)];
        assert_eq!(
            over_distance(&points, 9),
            vec![1.0, 1.0, 0.8, 0.5, 0.5, 0.5, 0.5, 0.5, 0.4, 0.4]
        );
        assert!(over_distance(&[], 2).iter().all(|v| v.is_nan()));
    }
}
