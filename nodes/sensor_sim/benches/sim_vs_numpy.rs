//! The simulator against an independent numpy implementation of the same particle rule
//! (tests/peers/time_sim.py) on the same scenarios (the same draws: origin, wind, tide, steps),
//! single-threaded both, in one run; prints each numpy configuration, the ratio against the
//! fastest, and how alike the two simulations' results are (particles afloat, field correlation:
//! the random streams differ). Needs the test venv (`tests/run.sh` creates it) or $ASV_PYTHON.
//!
//! `cargo bench -p sensor_sim --bench sim_vs_numpy` (20 held-out test scenarios, 5 passes).

#[path = "../../benches/common.rs"]
mod common;
use common::median;

use asv_core::Split;
use sensor_sim::{ScenarioParams, generate};
use std::process::Command;
use std::time::Instant;

const SCENARIOS: u64 = 20;
const PASSES: usize = 5;

fn main() {
    let (root, python) = (common::root(), common::python());
    let params = ScenarioParams::default();
    let seeds: Vec<u64> = (0..SCENARIOS).filter_map(|i| Split::Test.seed(i)).collect();
    let scenarios: Vec<_> = seeds
        .iter()
        .map(|&s| generate(&params, s).expect("default parameters are valid"))
        .collect();
    let steps: u32 = scenarios.iter().map(|s| s.draw.steps).sum();
    let entries: Vec<_> = scenarios
        .iter()
        .map(|s| {
            let d = &s.draw;
            serde_json::json!({
                "seed": s.seed,
                "draw": {
                    "origin_cell": [d.origin_cell.0, d.origin_cell.1],
                    "wind_mps": [d.wind_mps.0, d.wind_mps.1],
                    "tide_speed_mps": d.tide_speed_mps,
                    "tide_phase_rad": d.tide_phase_rad,
                    "tide_orientation": d.tide_orientation,
                    "steps": d.steps,
                },
                "ours_particles": s.particles,
                "ours_field": s.field.data,
            })
        })
        .collect();
    // Passes alternate between ours and numpy's (each of its configurations once per pass), so
    // that a slow spell of the machine hits both alike.
    let (mut ours, mut numpy) = (
        Vec::new(),
        std::collections::BTreeMap::<String, Vec<f64>>::new(),
    );
    let mut theirs = serde_json::Value::Null;
    for pass in 0..PASSES {
        let t0 = Instant::now();
        for &s in &seeds {
            std::hint::black_box(generate(&params, s).expect("valid"));
        }
        ours.push(t0.elapsed().as_secs_f64() / seeds.len() as f64);
        let data = serde_json::json!({
            "params": params, "scenarios": entries, "repeats": 1, "seed": pass,
        });
        let file = std::env::temp_dir().join("sim_vs_numpy.json");
        std::fs::write(&file, data.to_string()).expect("write bench data");
        let out = Command::new(&python)
            .arg(root.join("tests/peers/time_sim.py"))
            .arg(&file)
            .env("OMP_NUM_THREADS", "1")
            .env("OPENBLAS_NUM_THREADS", "1")
            .env("MKL_NUM_THREADS", "1")
            .output()
            .expect("run the numpy simulator (create the venv with tests/run.sh)");
        theirs = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
        for c in theirs["configs"].as_array().into_iter().flatten() {
            let name = c["config"].as_str().unwrap_or("?").to_owned();
            let t = c["per_scenario_s"].as_f64().unwrap_or(f64::NAN);
            numpy.entry(name).or_default().push(t);
        }
    }
    let ours = median(ours);
    let numpy: Vec<(String, f64)> = numpy.into_iter().map(|(k, v)| (k, median(v))).collect();
    let best = numpy.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    println!(
        "{} held-out test scenarios (seeds {}..), default parameters, {steps} steps in all, median of {PASSES} passes; one thread each",
        seeds.len(),
        seeds[0]
    );
    println!(
        "CPU: {}; ours dispatched to {}",
        common::cpu_model(),
        sensor_sim::simd_level()
    );
    let version = theirs["numpy"].as_str().unwrap_or("?");
    println!("| simulator | per scenario | numpy's best / this |");
    println!("|---|---|---|");
    for (name, t) in &numpy {
        println!(
            "| numpy {version}: {name} | {:.1} ms | {:.2}x |",
            t * 1e3,
            best / t
        );
    }
    println!(
        "| ours (sensor_sim::generate) | {:.1} ms | **{:.1}x** |",
        ours * 1e3,
        best / ours
    );
    let compared = theirs["scenarios"].as_array().cloned().unwrap_or_default();
    let ratio: Vec<f64> = compared
        .iter()
        .filter_map(|c| Some(c["numpy_particles"].as_f64()? / c["ours_particles"].as_f64()?))
        .collect();
    let corr: Vec<f64> = compared
        .iter()
        .filter_map(|c| c["field_correlation"].as_f64())
        .collect();
    let (lo, hi) = ratio
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(r), b.max(r))
        });
    println!(
        "alike: particles afloat numpy / ours {lo:.3} .. {hi:.3} (median {:.3}); field correlation median {:.3}, lowest {:.3}",
        median(ratio.clone()),
        median(corr.clone()),
        corr.iter().cloned().fold(f64::INFINITY, f64::min)
    );
}
