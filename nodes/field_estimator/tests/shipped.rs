//! The ensemble shipped in models/ensemble loads and reconstructs a held-out spill far better
//! than knowing nothing.
#![allow(clippy::unwrap_used)]

use asv_core::{Split, cells_crossed};
use field_estimator::ensemble::Ensemble;
use field_estimator::{FieldModel, Sample};
use sensor_sim::{ScenarioParams, Sensor, generate};
use std::path::Path;

#[test]
fn shipped_ensemble_reconstructs_a_held_out_scenario() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/ensemble");
    let mut ens = Ensemble::load(&dir).unwrap();
    assert_eq!(ens.members(), 5);
    let scenario = generate(&ScenarioParams::default(), Split::Test.seed(7).unwrap()).unwrap();
    let truth = &scenario.field;
    // A lawnmower survey: every 10th row, as a vessel would sample it (about 10 % coverage).
    let mut sensor = Sensor::new(0.1, 3);
    let mut samples = Vec::new();
    for r in (5..100).step_by(10) {
        for (rr, cc) in cells_crossed((r, 0), (r, 99)) {
            samples.push(Sample {
                cell: (rr, cc),
                value: sensor.read(truth, rr, cc).unwrap(),
            });
        }
    }
    let maps = ens.estimate(&samples, 100).unwrap();
    assert!(
        maps.mean
            .iter()
            .chain(&maps.epistemic)
            .chain(&maps.aleatoric)
            .all(|v| v.is_finite())
    );
    let rmse = |pred: &dyn Fn(usize) -> f32| {
        ((0..10_000)
            .map(|i| f64::from(truth.data[i] - pred(i)).powi(2))
            .sum::<f64>()
            / 1e4)
            .sqrt()
    };
    let ours = rmse(&|i| maps.mean[i]);
    let zero = rmse(&|_| 0.0);
    assert!(
        ours < 0.5 * zero,
        "ensemble RMSE {ours:.4} vs {zero:.4} for an empty map"
    );
    // Uncertainty is lower on the surveyed rows than between them.
    let on: f32 = (0..100).map(|c| maps.epistemic[45 * 100 + c]).sum();
    let off: f32 = (0..100).map(|c| maps.epistemic[50 * 100 + c]).sum();
    assert!(
        on < off,
        "epistemic on the survey line {on} vs between lines {off}"
    );
    println!("ensemble RMSE {ours:.4}, empty-map RMSE {zero:.4}");
}
