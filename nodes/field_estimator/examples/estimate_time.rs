//! Time of the shipped ensemble's estimate on the peer benches' input (the first held-out test
//! scenario read along five legs, 100 x 100): the best of REPEATS estimates back to back (a slow
//! spell of the machine, these VMs drift by tens of percent within minutes, moves it less than
//! the median printed beside it). Compare two builds by running them in turn, many times, on the
//! same core (run side by side on the two cores they slow each other):
//! `RAYON_NUM_THREADS=1 taskset -c 1 cargo run --release -p field_estimator --example
//! estimate_time [REPEATS]`; the maps' hash tells whether they computed the same values.

#[path = "../../benches/common.rs"]
mod common;
#[path = "../benches/ensemble_input/mod.rs"]
#[allow(dead_code)] // the benches' timing; the example uses the input only
mod ensemble_input;

use field_estimator::FieldModel;
use field_estimator::ensemble::{Ensemble, direct::simd_level};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let repeats: usize = match std::env::args().nth(1) {
        Some(a) => a
            .parse()
            .map_err(|e| anyhow::anyhow!("REPEATS must be a whole number, got {a:?}: {e}"))?,
        None => 40,
    };
    anyhow::ensure!(repeats > 0, "REPEATS must be at least 1");
    let mut ens = Ensemble::load(&common::root().join("models/ensemble"))?;
    let samples = ensemble_input::legs();
    let mut times = Vec::with_capacity(repeats);
    let mut maps = ens.estimate(&samples, 100)?;
    for _ in 0..repeats {
        let t = Instant::now();
        maps = ens.estimate(&samples, 100)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    let median = common::median(times);
    // FNV-1a over every value's bits: equal only if the maps are equal to the bit.
    let bits = [&maps.mean, &maps.epistemic, &maps.aleatoric]
        .iter()
        .flat_map(|m| m.iter())
        .fold(0xcbf2_9ce4_8422_2325_u64, |h, v| {
            (h ^ u64::from(v.to_bits())).wrapping_mul(0x0100_0000_01b3)
        });
    println!(
        "{:.2} ms per 5-member estimate (best of {repeats}; median {:.2} ms), {} rayon thread(s); {}; maps' hash {bits:016x}",
        best * 1e3,
        median * 1e3,
        rayon::current_num_threads(),
        simd_level()
    );
    Ok(())
}
