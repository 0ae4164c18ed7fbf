//! The shipped ensemble against PyTorch (CPU; the authors' framework): the same U-Net with the same
//! weights (tests/peers/time_torch.py), in the same run. Inference: the 5-member forward on the
//! input of the ONNX Runtime bench, PyTorch in each reasonable configuration, the ratio against its
//! best, its maps against ours. Training: one member's step (batch 8, Gaussian NLL, AdamW) on the
//! same fields and masks, samples per second per core, ours and PyTorch's on 1 and 2 threads.
//!
//! `tests/peers/bench_torch.sh` makes the bench-only venv with torch (kept out of the test venv:
//! PyPI's wheel brings about 5 GB of CUDA libraries) and runs this bench; or set $ASV_TORCH_PYTHON.

#[path = "../../benches/common.rs"]
mod common;
mod ensemble_input;
mod roofline;

use asv_core::{Split, cells_crossed, rng::SimRng};
use field_estimator::ensemble::train::{TrainConfig, TrainData, train_member};
use field_estimator::ensemble::{Ensemble, EnsembleManifest};
use sensor_sim::{ScenarioParams, generate};
use std::process::Command;
use std::time::Instant;

const FIELDS: usize = 89; // 80 train (10 full batches of 8) + 9 validation (val_fraction 0.1)
const BATCH: usize = 8;
const CHILD: &str = "ASV_BENCH_TRAIN_THREADS";

/// Fields of training scenarios and one mask each: a vessel's random legs (about 300 cells).
fn train_data() -> (Vec<f32>, Vec<u8>) {
    let params = ScenarioParams::default();
    let (mut fields, mut masks) = (Vec::new(), Vec::new());
    let mut rng = SimRng::new(11);
    for i in 0..FIELDS as u64 {
        let seed = Split::Train.seed(i).expect("train seed");
        fields.extend(generate(&params, seed).expect("scenario").field.data);
        let mut mask = vec![0u8; 100 * 100];
        let mut at = (50, 50);
        let mut cells = 0;
        while cells < 300 {
            let to = (
                (rng.uniform() * 100.0) as usize % 100,
                (rng.uniform() * 100.0) as usize % 100,
            );
            for (r, c) in cells_crossed(at, to) {
                cells += usize::from(mask[r * 100 + c] == 0);
                mask[r * 100 + c] = 1;
            }
            at = to;
        }
        masks.extend(mask);
    }
    (fields, masks)
}

/// Our training throughput on this process's threads (RAYON_NUM_THREADS, set by the parent):
/// samples per second over the steps after the first, printed as one number.
fn train_child(manifest: &EnsembleManifest) {
    let (fields, masks) = train_data();
    let data = TrainData {
        size: 100,
        count: FIELDS,
        masks_per_field: 1,
        fields: &fields,
        masks: &masks,
    };
    let tc = TrainConfig {
        epochs: 1,
        batch_size: BATCH,
        ..TrainConfig::default()
    };
    let mut stamps = Vec::new();
    train_member(
        &manifest.unet,
        &tc,
        &data,
        1,
        None,
        &mut |_| stamps.push(Instant::now()),
        &mut |_, _| true,
    )
    .expect("train");
    let secs = (stamps[stamps.len() - 1] - stamps[0]).as_secs_f64();
    println!("{}", ((stamps.len() - 1) * BATCH) as f64 / secs);
}

fn main() {
    let root = common::root();
    let models = root.join("models/ensemble");
    let manifest: EnsembleManifest = serde_json::from_slice(
        &std::fs::read(models.join("ensemble.json")).expect("the shipped manifest"),
    )
    .expect("manifest");
    if std::env::var_os(CHILD).is_some() {
        return train_child(&manifest);
    }
    let mut ens = Ensemble::load(&models).expect("the shipped ensemble");
    let (size, repeats) = (100, 20);
    let samples = ensemble_input::legs();
    let ours = ensemble_input::time_ours(&mut ens, &samples, size, repeats);
    let ours_train: Vec<(usize, f64)> = [1usize, 2]
        .into_iter()
        .map(|threads| {
            let out = Command::new(std::env::current_exe().expect("this bench"))
                .env(CHILD, "1")
                .env("RAYON_NUM_THREADS", threads.to_string())
                .output()
                .expect("our training child");
            let text = String::from_utf8_lossy(&out.stdout);
            let sps = text.lines().last().and_then(|l| l.trim().parse().ok());
            (
                threads,
                sps.unwrap_or_else(|| {
                    panic!("training child: {}", String::from_utf8_lossy(&out.stderr))
                }),
            )
        })
        .collect();

    let (fields, masks) = train_data();
    let dir = tempfile::tempdir().expect("temp dir");
    let fields_file = dir.path().join("fields.f32");
    let masks_file = dir.path().join("masks.u8");
    let bytes: Vec<u8> = fields.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&fields_file, bytes).expect("write fields");
    std::fs::write(&masks_file, &masks).expect("write masks");
    let input = field_estimator::ensemble::encode(&samples, size, manifest.unet.padded_size)
        .and_then(|x| x.flatten_all())
        .and_then(|t| t.to_vec1::<f32>())
        .expect("input");
    let data = serde_json::json!({
        "input": input, "size": size, "repeats": repeats, "threads": 2,
        "mean": ours.maps.mean, "epistemic": ours.maps.epistemic, "aleatoric": ours.maps.aleatoric,
        "train": {
            "size": 100, "batch_size": BATCH, "steps": (FIELDS - 9) / BATCH, "noise_std": 0.1,
            "fields": fields_file, "masks": masks_file,
        },
    });
    let file = dir.path().join("ensemble_vs_torch.json");
    std::fs::write(&file, data.to_string()).expect("write bench data");
    let python = common::torch_python();
    let out = Command::new(&python)
        .arg(root.join("tests/peers/time_torch.py"))
        .arg(&models)
        .arg(&file)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (make it with tests/peers/bench_torch.sh)",
                python.display()
            )
        });
    let theirs: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));

    let version = theirs["torch"].as_str().unwrap_or("?");
    println!(
        "CPU: {}; our direct convolution dispatches to {}",
        common::cpu_model(),
        field_estimator::ensemble::direct::simd_level()
    );
    println!(
        "PyTorch {version}, {} parameters per member",
        theirs["parameters_per_member"]
    );
    let inf = &theirs["inference"];
    let best = inf["best"]["median_s"].as_f64().unwrap_or(f64::NAN);
    println!(
        "\n5-member forward, one 100x100 input ({} readings), median of {repeats}",
        samples.len()
    );
    // The roofline: every inference configuration keeps both cores busy; a training rate is
    // per core, three passes (forward, input and weight gradients) per sample.
    let cfg = manifest.unet.clone();
    let members = manifest.members.len();
    let roof = roofline::Roofline::measure(&cfg);
    let rate = |t: f64| roof.cells(members as f64, t, 2);
    let train_rate = |per_core: f64| roof.cells(3.0 * per_core, 1.0, 1);
    println!("| path | time | / PyTorch at its best | rate | of 2 cores' peak |");
    println!("|---|---|---|---|---|");
    for c in inf["configs"].as_array().into_iter().flatten() {
        let t = c["median_s"].as_f64().unwrap_or(f64::NAN);
        let name = c["config"].as_str().unwrap_or("?");
        println!(
            "| PyTorch: {name} | {:.1} ms | {:.2}x | {} |",
            t * 1e3,
            t / best,
            rate(t)
        );
    }
    // Ours again after PyTorch's run: the two sides run one after the other, not in turn, so the
    // spread of ours shows how much the machine drifted meanwhile.
    let again = ensemble_input::time_ours(&mut ens, &samples, size, repeats);
    for (name, t) in [
        (
            "ours: inference path (2 threads), before PyTorch's run",
            ours.back_to_back,
        ),
        (
            "ours: inference path (2 threads), after it",
            again.back_to_back,
        ),
        (
            "ours, each after 125 ms idle (2 threads), before",
            ours.rested,
        ),
        (
            "ours, each after 125 ms idle (2 threads), after",
            again.rested,
        ),
    ] {
        println!(
            "| {name} | {:.1} ms | **{:.2}x** | {} |",
            t * 1e3,
            t / best,
            rate(t)
        );
    }
    let work = format!(
        "{members} x {:.3} G multiply-adds per estimate at {p} x {p}",
        cfg.multiply_adds() as f64 / 1e9,
        p = cfg.padded_size
    );
    let goal = format!("0.3x PyTorch's best = {:.1} ms", best * 0.3e3);
    println!("{}", roof.line(&work, &goal, &rate(best * 0.3)));
    println!(
        "PyTorch at its best: {}; its configurations agree to {:.1e}; largest |PyTorch - ours| in the maps: {}",
        inf["best"]["config"],
        inf["configs_agree_to"].as_f64().unwrap_or(f64::NAN),
        inf["max_abs_diff"]
    );

    let tr = &theirs["training"];
    let best = tr["best_per_core"]["per_core"].as_f64().unwrap_or(f64::NAN);
    println!(
        "\nTraining one member: batch {BATCH}, Gaussian NLL, AdamW; samples/s over steps 2-{} of the same fields and masks",
        (FIELDS - 9) / BATCH
    );
    println!(
        "| path | samples/s | per core | per core / PyTorch's best | rate per core | of one core's peak |"
    );
    println!("|---|---|---|---|---|---|");
    for c in tr["configs"].as_array().into_iter().flatten() {
        let sps = c["samples_per_s"].as_f64().unwrap_or(f64::NAN);
        let per = c["per_core"].as_f64().unwrap_or(f64::NAN);
        let name = c["config"].as_str().unwrap_or("?");
        println!(
            "| PyTorch: {name} | {sps:.1} | {per:.1} | {:.2}x | {} |",
            per / best,
            train_rate(per)
        );
    }
    for (threads, sps) in ours_train {
        let per = sps / threads as f64;
        println!(
            "| ours: {threads} thread{} | {sps:.1} | {per:.1} | **{:.2}x** | {} |",
            if threads > 1 { "s" } else { "" },
            per / best,
            train_rate(per)
        );
    }
    let work = format!(
        "3 x {:.3} G multiply-adds per sample",
        cfg.multiply_adds() as f64 / 1e9
    );
    let goal = format!(
        "1.5x PyTorch's best per core = {:.1} samples/s per core",
        1.5 * best
    );
    println!("{}", roof.line(&work, &goal, &train_rate(1.5 * best)));
}
