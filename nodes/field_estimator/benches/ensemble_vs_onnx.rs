//! The shipped ensemble's 5-member forward on one 100x100 input: our inference path, candle's
//! graph (the path before it) and ONNX Runtime (Python `onnxruntime`, the same architecture with
//! the same weights read from our safetensors, tests/peers/time_onnx.py) in the same run, with the
//! ratios; the ONNX Runtime maps are also compared with ours. Two threads each (this VM's cores);
//! ONNX Runtime in every reasonable configuration (pools spinning or not, one or two threads,
//! members in sequence, two at a time or in one graph), each printed, the ratios against its best.
//! Needs the test venv (`tests/run.sh` creates it) or $ASV_PYTHON.

#[path = "../../benches/common.rs"]
mod common;
mod ensemble_input;
mod roofline;
use common::median;

use field_estimator::ensemble::{Ensemble, combine, crop, encode};
use std::process::Command;
use std::time::Instant;

fn main() {
    let (root, python) = (common::root(), common::python());
    let models = root.join("models/ensemble");
    let mut ens = Ensemble::load(&models).expect("the shipped ensemble");
    let size = 100;
    let samples = ensemble_input::legs();
    let repeats = 20;
    let ensemble_input::Ours {
        maps,
        back_to_back: ours,
        rested,
    } = ensemble_input::time_ours(&mut ens, &samples, size, repeats);
    let x = encode(&samples, size, 128).expect("encode");
    let mut candle = Vec::new();
    for _ in 0..3 {
        let t0 = Instant::now();
        let (mut means, mut log_vars) = (Vec::new(), Vec::new());
        for m in ens.networks() {
            let (mu, lv) = m.forward_t(&x, false).expect("forward");
            means.push(crop(&mu, size).expect("crop"));
            log_vars.push(crop(&lv, size).expect("crop"));
        }
        std::hint::black_box(combine(&means, &log_vars).expect("combine"));
        candle.push(t0.elapsed().as_secs_f64());
    }
    let candle = median(candle);
    let input = x
        .flatten_all()
        .and_then(|t| t.to_vec1::<f32>())
        .expect("input");
    let data = serde_json::json!({
        "input": input, "size": size, "repeats": repeats, "threads": 2,
        "mean": maps.mean, "epistemic": maps.epistemic, "aleatoric": maps.aleatoric,
    });
    let file = std::env::temp_dir().join("ensemble_vs_onnx.json");
    std::fs::write(&file, data.to_string()).expect("write bench data");
    let out = Command::new(&python)
        .arg(root.join("tests/peers/time_onnx.py"))
        .arg(&models)
        .arg(&file)
        .output()
        .expect("run the ONNX Runtime timing (create the venv with tests/run.sh)");
    let theirs: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
    let ort = theirs["best"]["median_s"].as_f64().unwrap_or(f64::NAN);
    println!(
        "5-member forward, one 100x100 input ({} readings), median of {repeats} (candle: of 3)",
        samples.len()
    );
    println!(
        "CPU: {}; our direct convolution dispatches to {}",
        common::cpu_model(),
        field_estimator::ensemble::direct::simd_level()
    );
    let version = theirs["onnxruntime"].as_str().unwrap_or("?");
    // Every configuration keeps both cores busy: the rate is set against two cores' peak.
    let cfg = ens.networks()[0].config().clone();
    let members = ens.networks().len();
    let roof = roofline::Roofline::measure(&cfg);
    let rate = |t: f64| roof.cells(members as f64, t, 2);
    println!("| path | time | / ONNX Runtime at its best | rate | of 2 cores' peak |");
    println!("|---|---|---|---|---|");
    for c in theirs["configs"].as_array().into_iter().flatten() {
        let t = c["median_s"].as_f64().unwrap_or(f64::NAN);
        let name = c["config"].as_str().unwrap_or("?");
        println!(
            "| ONNX Runtime {version}: {name} | {:.1} ms | {:.2}x | {} |",
            t * 1e3,
            t / ort,
            rate(t)
        );
    }
    for (name, t) in [
        ("ours: inference path (2 threads)", ours),
        ("ours, each after 125 ms idle (2 threads)", rested),
        ("candle 0.11.1 graph (2 threads)", candle),
    ] {
        println!(
            "| {name} | {:.1} ms | {:.2}x | {} |",
            t * 1e3,
            t / ort,
            rate(t)
        );
    }
    let work = format!(
        "{members} x {:.3} G multiply-adds per estimate at {p} x {p} (the rate: those flops over the time; ours computes the last level on the grid's window only, a little less)",
        cfg.multiply_adds() as f64 / 1e9,
        p = cfg.padded_size
    );
    let goal = format!("0.5x ONNX Runtime's best = {:.1} ms", ort * 0.5e3);
    println!("{}", roof.line(&work, &goal, &rate(ort * 0.5)));
    println!(
        "ONNX Runtime at its best: {}; its configurations agree to {:.1e}; largest |ONNX Runtime - ours| in the maps: {}",
        theirs["best"]["config"],
        theirs["configs_agree_to"].as_f64().unwrap_or(f64::NAN),
        theirs["max_abs_diff"]
    );
}
