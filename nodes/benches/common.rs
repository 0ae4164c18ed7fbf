//! What the benches that compare us with a Python peer share (each node crate's bench includes
//! this file by path: `#[path = "../../benches/common.rs"] mod common;`); each uses a part of it.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The Python with the peers' packages: $ASV_PYTHON, else the test venv (`tests/run.sh`).
pub fn python() -> PathBuf {
    std::env::var_os("ASV_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"))
}

/// The Python with torch for the PyTorch peer: $ASV_TORCH_PYTHON, else the bench-only venv that
/// `tests/peers/bench_torch.sh` makes (never the test venv: torch brings about 5 GB).
pub fn torch_python() -> PathBuf {
    std::env::var_os("ASV_TORCH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/peer-venv-torch/bin/python"))
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The CPU's model name (/proc/cpuinfo), for the line printed beside every figure.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}
