//! One GP step (fit with 2 restarts + mean and std on all 10,000 cells) for n = 50, 150, 300
//! observations along vessel legs, ours (one thread) against scikit-learn's on the same data in
//! the same run, its BLAS on one thread and on two; prints a table with the ratios against its
//! single-threaded step and against its best. Needs the test venv (`tests/run.sh` creates it) or $ASV_PYTHON.

#[path = "../../benches/common.rs"]
mod common;
use common::median;

use asv_core::{Split, cells_crossed};
use field_estimator::gp::{
    GpParams, Workspace, fit, log_marginal_likelihood_in, predict, training,
};
use field_estimator::{FieldModel, Sample, gp::GaussianProcess};
use sensor_sim::{ScenarioParams, Sensor, generate};
use std::process::Command;
use std::time::Instant;

fn samples(n: usize) -> Vec<Sample> {
    let field = generate(&ScenarioParams::default(), Split::Test.seed(0).unwrap_or(0))
        .map(|s| s.field)
        .unwrap_or_else(|_| sensor_sim::Field::zeros(100));
    let mut sensor = Sensor::new(0.1, 1);
    let mut out = Vec::new();
    let mut at = (50, 50);
    let mut rng = asv_core::rng::SimRng::new(2);
    while out.len() < n {
        let target = (
            (rng.uniform() * 100.0) as usize % 100,
            (rng.uniform() * 100.0) as usize % 100,
        );
        for cell in cells_crossed(at, target) {
            if out.len() < n {
                let value = sensor.read(&field, cell.0, cell.1).unwrap_or(0.0);
                out.push(Sample { cell, value });
            }
        }
        at = target;
    }
    out
}

/// Where one of our steps at `n` readings goes: the fit, the prediction, and one likelihood
/// evaluation at the fitted optimum (a factorisation, triangular inverse and `K^-1`: about `n^3`
/// flops), so the fit's evaluations are about fit / evaluation. Against `budget` (the step time
/// a goal asks for), what the evaluations alone would need.
fn profile(s: &[Sample], repeats: usize, budget: f64) {
    let n = s.len();
    let t = training(s, 100);
    let p = GpParams::default();
    let time = |times: usize, f: &mut dyn FnMut()| {
        median(
            (0..times)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let Ok((h, _)) = fit(&t, &p) else {
        println!("profile at n = {n}: the fit failed");
        return;
    };
    let fit_s = time(repeats, &mut || {
        std::hint::black_box(fit(&t, &p).ok());
    });
    let predict_s = time(repeats, &mut || {
        std::hint::black_box(predict(&t, &h, 100).ok());
    });
    let mut work = Workspace::default();
    let eval_s = time(4 * repeats, &mut || {
        std::hint::black_box(log_marginal_likelihood_in(&t, &h, &mut work).ok());
    });
    let evaluations = fit_s / eval_s;
    let flops = (t.x.len() as f64).powi(3);
    println!(
        "profile at n = {n} ({} distinct cells): fit {:.1} ms + prediction {:.1} ms; one likelihood evaluation {:.2} ms ({:.1} GFLOP/s at n^3 flops), so about {evaluations:.0} evaluations per fit (3 starts); a step of {:.1} ms (the goal's) leaves {:.2} ms per evaluation after the prediction, {:.1} GFLOP/s",
        t.x.len(),
        fit_s * 1e3,
        predict_s * 1e3,
        eval_s * 1e3,
        flops / eval_s * 1e-9,
        budget * 1e3,
        (budget - predict_s) / evaluations * 1e3,
        flops * evaluations / (budget - predict_s) * 1e-9,
    );
}

fn main() {
    let (root, python) = (common::root(), common::python());
    let repeats = 5;
    println!("CPU: {}", common::cpu_model());
    println!(
        "| n | ours, 1 thread (median of {repeats}) | scikit-learn, BLAS 1 thread | scikit-learn, BLAS 2 threads | speed-up on 1 thread | against scikit-learn's best | LML ours / sklearn |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut profiles = Vec::new();
    for n in [50, 150, 300] {
        let s = samples(n);
        let mut times = Vec::new();
        for _ in 0..repeats {
            let t0 = Instant::now();
            let mut gp = GaussianProcess::new(GpParams::default());
            let maps = gp.estimate(&s, 100).expect("GP step");
            std::hint::black_box(maps);
            times.push(t0.elapsed().as_secs_f64());
        }
        let ours = median(times);
        let t = training(&s, 100);
        let lml = fit(&t, &GpParams::default()).map_or(f64::NAN, |(_, l)| l);
        let raw: Vec<f64> = t.y.iter().map(|v| v * t.y_std + t.y_mean).collect();
        let data = serde_json::json!({"x": t.x, "y": raw, "size": 100, "repeats": repeats});
        let file = std::env::temp_dir().join(format!("gp_bench_{n}.json"));
        std::fs::write(&file, data.to_string()).expect("write bench data");
        let out = Command::new(&python)
            .arg(root.join("tests/peers/time_gp.py"))
            .arg(&file)
            .output()
            .expect("run the scikit-learn timing (create the venv with tests/run.sh)");
        let theirs: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
        let config = |threads: u64| {
            theirs["configs"]
                .as_array()
                .into_iter()
                .flatten()
                .find(|c| c["threads"].as_u64() == Some(threads))
                .and_then(|c| c["median_s"].as_f64())
                .unwrap_or(f64::NAN)
        };
        let (one, two) = (config(1), config(2));
        let best = theirs["best"]["median_s"].as_f64().unwrap_or(f64::NAN);
        println!(
            "| {n} | {:.1} ms | {:.1} ms | {:.1} ms | {:.1}x | {:.1}x | {lml:.3} / {:.3} |",
            ours * 1e3,
            one * 1e3,
            two * 1e3,
            one / ours,
            best / ours,
            theirs["lml"].as_f64().unwrap_or(f64::NAN)
        );
        if n == 300 {
            profiles.push((s, one / 20.0));
        }
    }
    // The goal: >= 20x scikit-learn single-threaded at n = 300.
    for (s, budget) in profiles {
        profile(&s, repeats, budget);
    }
}
