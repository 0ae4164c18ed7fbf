//! How far one reading lowers the shipped ensemble's uncertainty: on validation scenarios read
//! along three vessel legs from the centre, one more reading at a cell at least 15 cells from every
//! other; the total std sqrt(epistemic + aleatoric) (the planners' default signal) before and
//! after, its relative drop averaged over the cells at each distance from the new reading. The
//! distance where the drop falls to half its value at the reading is the width of the swath a
//! planner's reward could credit a reading with (`reward_halfwidth_cells`, RESULTS.md).
//! `cargo run --release -p field_estimator --example reading_footprint [SCENARIOS]` (default 20).

#[path = "../../benches/common.rs"]
mod common;
mod validation_legs;

use asv_core::rng::SimRng;
use field_estimator::ensemble::Ensemble;
use field_estimator::{FieldModel, Sample};

/// Distances reported \[cells\]: 0 .. MAX_D.
const MAX_D: usize = 20;

fn main() -> anyhow::Result<()> {
    let scenarios = validation_legs::scenarios_arg(20)?;
    let mut ens = Ensemble::load(&common::root().join("models/ensemble"))?;
    let n = 100;
    let mut rng = SimRng::new(29);
    // Per distance: the sum of relative drops and the cells counted, over all scenarios.
    let (mut drop, mut count) = ([0.0f64; MAX_D + 1], [0usize; MAX_D + 1]);
    for k in 0..scenarios {
        let (field, mut sensor, mut samples) = validation_legs::read_along_legs(k, &mut rng)?;
        // The new reading: a random cell at least 15 cells from every reading (else skipped).
        let far = |p: (usize, usize)| {
            samples.iter().all(|s| {
                let (dr, dc) = (s.cell.0 as f64 - p.0 as f64, s.cell.1 as f64 - p.1 as f64);
                dr * dr + dc * dc >= 15.0 * 15.0
            })
        };
        let Some(p) = (0..1000)
            .map(|_| {
                (
                    rng.uniform_in(5.0, 94.0) as usize,
                    rng.uniform_in(5.0, 94.0) as usize,
                )
            })
            .find(|&p| far(p))
        else {
            continue;
        };
        let before = ens.estimate(&samples, n)?;
        samples.push(Sample {
            cell: p,
            value: sensor.read(&field, p.0, p.1)?,
        });
        let after = ens.estimate(&samples, n)?;
        let std = |m: &field_estimator::FieldMaps, i: usize| {
            f64::from(m.epistemic[i] + m.aleatoric[i]).sqrt()
        };
        for i in 0..n * n {
            let (dr, dc) = ((i / n) as f64 - p.0 as f64, (i % n) as f64 - p.1 as f64);
            let d = (dr * dr + dc * dc).sqrt().round() as usize;
            if d <= MAX_D && std(&before, i) > 0.0 {
                drop[d] += 1.0 - std(&after, i) / std(&before, i);
                count[d] += 1;
            }
        }
    }
    println!(
        "relative drop of the total std around one new reading, {scenarios} validation scenarios:"
    );
    println!("distance [cells] | mean drop | of the drop at the reading");
    let at_reading = drop[0] / count[0].max(1) as f64;
    let mut half = None;
    for d in 0..=MAX_D {
        let mean = drop[d] / count[d].max(1) as f64;
        if half.is_none() && mean < at_reading / 2.0 {
            half = Some(d);
        }
        println!("{d:>16} | {mean:>9.4} | {:>6.3}", mean / at_reading);
    }
    match half {
        Some(d) => println!("the drop falls below half its value at the reading at {d} cells"),
        None => println!("the drop stays above half its value at the reading to {MAX_D} cells"),
    }
    Ok(())
}
