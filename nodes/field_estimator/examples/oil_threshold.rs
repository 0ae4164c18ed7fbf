//! Whether the spill threshold tau tells a reading of oil from one of clean water in the shipped
//! ensemble's mean (the test of `search_until_oil`, RESULTS.md "Search first"): on validation
//! scenarios read along three random vessel legs from the centre, the ensemble's mean at the read
//! cells of clean water (true concentration below 0.01) and of oil (above tau), and the largest
//! mean at a read cell in each mission that read no oil at all.
//! `cargo run --release -p field_estimator --example oil_threshold [SCENARIOS]` (default 40).

#[path = "../../benches/common.rs"]
mod common;
mod validation_legs;

use asv_core::metrics::SPILL_THRESHOLD;
use asv_core::rng::SimRng;
use field_estimator::FieldModel;
use field_estimator::ensemble::Ensemble;

/// The `p` quantile (0..=1) of `v`, by rank.
fn quantile(v: &mut [f32], p: f64) -> f32 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(((v.len().max(1) - 1) as f64 * p) as usize)
        .copied()
        .unwrap_or(f32::NAN)
}

fn main() -> anyhow::Result<()> {
    let scenarios = validation_legs::scenarios_arg(40)?;
    let mut ens = Ensemble::load(&common::root().join("models/ensemble"))?;
    let n = 100;
    let mut rng = SimRng::new(5);
    let (mut clean, mut oil, mut no_oil_max) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..scenarios {
        let (field, _, samples) = validation_legs::read_along_legs(k, &mut rng)?;
        let maps = ens.estimate(&samples, n)?;
        let (mut largest, mut read_oil) = (0.0f32, false);
        for s in &samples {
            let i = s.cell.0 * n + s.cell.1;
            let (truth, mean) = (field.data[i], maps.mean[i]);
            largest = largest.max(mean);
            if truth < 0.01 {
                clean.push(mean);
            } else if truth > SPILL_THRESHOLD {
                oil.push(mean);
                read_oil = true;
            }
        }
        if !read_oil {
            no_oil_max.push(largest);
        }
    }
    println!(
        "the ensemble's mean at read cells, {scenarios} validation scenarios (tau = {SPILL_THRESHOLD}):"
    );
    println!(
        "clean water ({} cells): median {:.4}, 99th percentile {:.4}, largest {:.4}",
        clean.len(),
        quantile(&mut clean, 0.5),
        quantile(&mut clean, 0.99),
        quantile(&mut clean, 1.0)
    );
    let above = oil.iter().filter(|&&m| m > SPILL_THRESHOLD).count();
    println!(
        "oil ({} cells): 10th percentile {:.4}, median {:.4}; above tau {:.1} %",
        oil.len(),
        quantile(&mut oil, 0.1),
        quantile(&mut oil, 0.5),
        100.0 * above as f64 / oil.len().max(1) as f64
    );
    println!(
        "{} missions read no oil: the largest mean at a read cell {:.4}",
        no_oil_max.len(),
        quantile(&mut no_oil_max, 1.0)
    );
    Ok(())
}
