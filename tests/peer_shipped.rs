//! The shipped ensembles (models/ensemble, and models/ensemble_authors_code for ONNX Runtime) on
//! their inference path against two independent
//! implementations reading the same safetensors files: numpy (tests/peers/check_unet.py, one
//! member in float64, every output within 1e-4) and ONNX Runtime (tests/peers/time_onnx.py, the
//! graph the bench times, the ensemble's three maps). A wrong layer, weight or statistic moves the
//! maps far more than these tolerances.
#![allow(clippy::unwrap_used)]

mod common;

use asv_core::{Split, cells_crossed};
use field_estimator::ensemble::{Ensemble, FastUNet, encode_planes};
use field_estimator::{FieldModel, Sample};
use sensor_sim::{ScenarioParams, Sensor, generate};
use serde_json::{Value, json};
use std::path::PathBuf;

fn models() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/ensemble")
}

/// Every shipped ensemble: the paper preset's and the authors' code preset's.
fn shipped() -> [PathBuf; 2] {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    [
        root.join("models/ensemble"),
        root.join("models/ensemble_authors_code"),
    ]
}

/// Readings along a few legs of a held-out scenario.
fn survey() -> Vec<Sample> {
    let field = generate(&ScenarioParams::default(), Split::Test.seed(5).unwrap())
        .unwrap()
        .field;
    let mut sensor = Sensor::new(0.1, 9);
    let (mut samples, mut at) = (Vec::new(), (50, 50));
    for target in [(50, 85), (85, 60), (40, 15), (15, 50), (45, 70)] {
        for cell in cells_crossed(at, target) {
            let value = sensor.read(&field, cell.0, cell.1).unwrap();
            samples.push(Sample { cell, value });
        }
        at = target;
    }
    samples
}

#[test]
fn a_shipped_member_matches_numpy_on_the_inference_path() {
    let ens = Ensemble::load(&models()).unwrap();
    let net = &ens.networks()[0];
    let padded = net.config().padded_size;
    let fast = FastUNet::new(net).unwrap();
    let input = encode_planes(&survey(), 100, padded);
    let (mean, log_var) = fast.forward(&input).unwrap();
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(models().join("ensemble.json")).unwrap())
            .unwrap();
    let data = json!({
        "weights": models().join(manifest["members"][0].as_str().unwrap()),
        "depth": net.config().depth,
        "input": input,
        "input_shape": [1, 2, padded, padded],
        "mean": mean,
        "log_var": log_var,
    });
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("unet.json");
    std::fs::write(&file, data.to_string()).unwrap();
    println!("{}", common::run_peer("check_unet.py", &[file.as_os_str()]));
}

#[test]
fn the_shipped_ensembles_maps_match_onnx_runtime() {
    for models in shipped() {
        maps_match_onnx_runtime(&models);
    }
}

fn maps_match_onnx_runtime(models: &std::path::Path) {
    let mut ens = Ensemble::load(models).unwrap();
    let samples = survey();
    let maps = ens.estimate(&samples, 100).unwrap();
    let padded = ens.networks()[0].config().padded_size;
    let data = json!({
        "input": encode_planes(&samples, 100, padded), "size": 100, "repeats": 1, "threads": 1,
        "mean": maps.mean, "epistemic": maps.epistemic, "aleatoric": maps.aleatoric,
    });
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("onnx.json");
    std::fs::write(&file, data.to_string()).unwrap();
    let out = common::run_peer("time_onnx.py", &[models.as_os_str(), file.as_os_str()]);
    let theirs: Value = serde_json::from_str(&out).unwrap();
    let diff = |k: &str| theirs["max_abs_diff"][k].as_f64().unwrap();
    let top = |v: &[f32]| v.iter().fold(0f32, |a, &b| a.max(b.abs())) as f64;
    println!(
        "{}: largest |ONNX Runtime - ours|: mean {:.2e} (of {:.3}), epistemic {:.2e} (of {:.2e}), aleatoric {:.2e} (of {:.2e})",
        models.display(),
        diff("mean"),
        top(&maps.mean),
        diff("epistemic"),
        top(&maps.epistemic),
        diff("aleatoric"),
        top(&maps.aleatoric)
    );
    // float32 both, other summation orders: about 1e-6 of each map's scale (measured).
    assert!(diff("mean") < 1e-4 * top(&maps.mean), "{theirs}");
    assert!(diff("epistemic") < 1e-4 * top(&maps.epistemic), "{theirs}");
    assert!(diff("aleatoric") < 1e-4 * top(&maps.aleatoric), "{theirs}");
    // Every configuration the bench times computes the same maps.
    let agree = theirs["configs_agree_to"].as_f64().unwrap();
    assert!(agree < 1e-5 * top(&maps.mean), "{theirs}");
}
