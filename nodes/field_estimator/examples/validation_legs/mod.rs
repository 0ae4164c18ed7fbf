//! The input the field model's examples share: validation scenario `k`, read by the paper's
//! sensor (noise 0.1) along three vessel legs from the centre to random cells.

use asv_core::rng::SimRng;
use asv_core::{Split, cells_crossed};
use field_estimator::Sample;
use sensor_sim::{Field, ScenarioParams, Sensor, generate};

/// Validation scenario `k`'s true field, its sensor (for more readings) and the readings of three
/// legs from (50, 50) to cells drawn from `rng` in 10 ..= 88 on each axis.
pub fn read_along_legs(k: u64, rng: &mut SimRng) -> anyhow::Result<(Field, Sensor, Vec<Sample>)> {
    let seed = Split::Val
        .seed(k)
        .ok_or_else(|| anyhow::anyhow!("no validation seed {k}"))?;
    let field = generate(&ScenarioParams::default(), seed)?.field;
    let mut sensor = Sensor::new(0.1, seed);
    let mut samples = Vec::new();
    let mut at = (50, 50);
    for _ in 0..3 {
        let target = (
            rng.uniform_in(10.0, 89.0) as usize,
            rng.uniform_in(10.0, 89.0) as usize,
        );
        for cell in cells_crossed(at, target) {
            samples.push(Sample {
                cell,
                value: sensor.read(&field, cell.0, cell.1)?,
            });
        }
        at = target;
    }
    Ok((field, sensor, samples))
}

/// The examples' one argument, SCENARIOS: how many validation scenarios (`default` without it).
pub fn scenarios_arg(default: u64) -> anyhow::Result<u64> {
    let scenarios: u64 = match std::env::args().nth(1) {
        Some(a) => a
            .parse()
            .map_err(|e| anyhow::anyhow!("SCENARIOS must be a whole number, got {a:?}: {e}"))?,
        None => default,
    };
    anyhow::ensure!(scenarios > 0, "SCENARIOS must be at least 1");
    Ok(scenarios)
}
