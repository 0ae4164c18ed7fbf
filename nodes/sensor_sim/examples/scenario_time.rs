//! Time to generate each of the first 20 held-out test scenarios, on one thread: each is made 15
//! times and the sum of the per-scenario minima is printed, so that a slow spell of the machine
//! (these VMs drift by tens of percent within minutes) moves the figure less than a mean would.
//! Pin it to one core to compare two builds: `taskset -c 1 cargo run --release -p sensor_sim
//! --example scenario_time [REPEATS]`.

use asv_core::Split;
use sensor_sim::{ScenarioParams, generate, simd_level};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let repeats: usize = match std::env::args().nth(1) {
        Some(a) => a
            .parse()
            .map_err(|e| anyhow::anyhow!("REPEATS must be a whole number, got {a:?}: {e}"))?,
        None => 15,
    };
    let params = ScenarioParams::default();
    let seeds: Vec<u64> = (0..20).filter_map(|i| Split::Test.seed(i)).collect();
    let mut best = vec![f64::INFINITY; seeds.len()];
    for _ in 0..repeats {
        for (b, &seed) in best.iter_mut().zip(&seeds) {
            let t = Instant::now();
            std::hint::black_box(generate(&params, seed)?);
            *b = b.min(t.elapsed().as_secs_f64());
        }
    }
    let per_scenario = best.iter().sum::<f64>() / seeds.len() as f64;
    println!(
        "{:.3} ms per scenario (the sum of per-scenario minima over {repeats} runs / {}); {}",
        per_scenario * 1e3,
        seeds.len(),
        simd_level()
    );
    Ok(())
}
