//! The paper's map metrics against a ground truth: RMSE over the cells not observed, its
//! normalised form (nRMSE) and the IoU of the spill at the paper's threshold tau. One
//! implementation for the in-process missions, the launch monitor and the field estimator's
//! live metrics.

/// The paper's threshold tau: a cell with more than this normalised concentration is spill.
pub const SPILL_THRESHOLD: f32 = 0.05;

/// Whether a cell of normalised concentration `value` is spill (above [`SPILL_THRESHOLD`]): the
/// IoU's test, and the exported spill outline's.
pub fn is_spill(value: f32) -> bool {
    value > SPILL_THRESHOLD
}

/// RMSE of `mean` against `truth` over the cells not `observed` (0 when every cell is).
pub fn rmse_unobserved(truth: &[f32], mean: &[f32], observed: &[bool]) -> f64 {
    let (mut se, mut n) = (0.0, 0usize);
    for ((t, m), o) in truth.iter().zip(mean).zip(observed) {
        if !o {
            se += f64::from(t - m).powi(2);
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (se / n as f64).sqrt() }
}

/// What an RMSE is divided by for the nRMSE: the RMSE of the model's map before any reading
/// (`prior`) over the whole grid, or 1 where that is 0 (a prior equal to the truth).
pub fn nrmse_normaliser(truth: &[f32], prior: &[f32]) -> f64 {
    let rmse = rmse_unobserved(truth, prior, &vec![false; truth.len()]);
    if rmse > 0.0 { rmse } else { 1.0 }
}

/// IoU of the cells above [`SPILL_THRESHOLD`] in truth and prediction (1 when both are empty).
pub fn iou(truth: &[f32], mean: &[f32]) -> f64 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (t, m) in truth.iter().zip(mean) {
        let (a, b) = (is_spill(*t), is_spill(*m));
        inter += usize::from(a && b);
        union += usize::from(a || b);
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_metrics_on_a_small_map() {
        let truth = [0.0, 0.5, 1.0, 0.0];
        let mean = [0.0, 0.25, 0.0, 0.1];
        // Cell 2 observed: the error of the other three, (0, 0.25, 0.1).
        let rmse = rmse_unobserved(&truth, &mean, &[false, false, true, false]);
        assert!(
            (rmse - ((0.0625 + 0.01) / 3.0f64).sqrt()).abs() < 1e-7,
            "{rmse}"
        );
        assert_eq!(rmse_unobserved(&truth, &mean, &[true; 4]), 0.0);
        // The prior of zeros: RMSE sqrt(1.25 / 4).
        let n = nrmse_normaliser(&truth, &[0.0; 4]);
        assert!((n - (1.25f64 / 4.0).sqrt()).abs() < 1e-7, "{n}");
        assert_eq!(nrmse_normaliser(&truth, &truth), 1.0);
        // Spill in the truth: cells 1, 2; in the mean: 1, 3. One shared of three.
        assert!((iou(&truth, &mean) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(iou(&[0.0; 2], &[0.01; 2]), 1.0);
    }
}
