//! The GP baseline against scikit-learn on the same data: likelihood, gradient and predictions at
//! fixed hyperparameters, and the likelihood our optimiser reaches.
#![allow(clippy::unwrap_used)]

mod common;

use asv_core::{Split, cells_crossed};
use field_estimator::Sample;
use field_estimator::gp::{GpParams, Hyper, fit, log_marginal_likelihood, predict, training};
use sensor_sim::{ScenarioParams, Sensor, generate};
use serde_json::json;

#[test]
fn gp_matches_scikit_learn() {
    let size = 100;
    let scenario = generate(&ScenarioParams::default(), Split::Test.seed(3).unwrap()).unwrap();
    let mut sensor = Sensor::new(0.1, 5);
    let mut samples = Vec::new();
    let mut at = (50, 50);
    for target in [(50, 70), (70, 75), (65, 40), (30, 45), (35, 80)] {
        for cell in cells_crossed(at, target) {
            let value = sensor.read(&scenario.field, cell.0, cell.1).unwrap();
            samples.push(Sample { cell, value });
        }
        at = target;
    }
    let t = training(&samples, size);
    let h = Hyper {
        constant: 0.7,
        length_scale: 0.15,
        noise: 0.05,
    };
    let (lml, grad) = log_marginal_likelihood(&t, &h).unwrap();
    let (mean, latent) = predict(&t, &h, size).unwrap();
    let noise = h.noise * t.y_std * t.y_std;
    let std: Vec<f64> = latent
        .iter()
        .map(|&v| (f64::from(v) + noise).sqrt())
        .collect();
    let (fitted, fitted_lml) = fit(&t, &GpParams::default()).unwrap();
    let raw: Vec<f64> = t.y.iter().map(|v| v * t.y_std + t.y_mean).collect();
    let data = json!({
        "size": size,
        "x": t.x,
        "y": raw,
        "fixed": {"constant": h.constant, "length_scale": h.length_scale, "noise": h.noise},
        "lml": lml,
        "grad": grad,
        "mean": mean,
        "std": std,
        "fitted_lml": fitted_lml,
        "fitted": [fitted.constant, fitted.length_scale, fitted.noise],
    });
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gp.json");
    std::fs::write(&file, serde_json::to_vec(&data).unwrap()).unwrap();
    let out = common::run_peer("check_gp.py", &[file.as_os_str()]);
    println!("{out}");
}
