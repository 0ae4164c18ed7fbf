//! Cost of generating one scenario with the default parameters (the dataset's unit of work).

use criterion::{Criterion, criterion_group, criterion_main};
use sensor_sim::{ScenarioParams, Simulation, generate};
use std::hint::black_box;

fn scenario(c: &mut Criterion) {
    let params = ScenarioParams::default();
    let mut seed = 0u64;
    c.bench_function("generate_scenario_default", |b| {
        b.iter(|| {
            seed += 1;
            black_box(generate(&params, black_box(seed)).expect("default parameters are valid"))
        })
    });
    // Fixed work for a like-for-like reference: the 200-step scenario (the longest).
    let mut fixed = params.clone();
    fixed.steps_min = 200;
    c.bench_function("generate_scenario_200_steps", |b| {
        b.iter(|| black_box(generate(&fixed, black_box(7)).expect("valid")))
    });
    c.bench_function("rasterise_100x100", |b| {
        let sim = Simulation::new(&params, 3).expect("valid");
        b.iter(|| black_box(sim.field()))
    });
}

criterion_group!(benches, scenario);
criterion_main!(benches);
