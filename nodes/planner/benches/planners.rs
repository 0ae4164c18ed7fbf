//! One planning call of each planner on a realistic mid-mission map (a spill field as the mean,
//! uncertainty low near 8 legs of observations and high elsewhere), default parameters.

use criterion::{Criterion, criterion_group, criterion_main};
// The tests' synthetic maps; the benchmark uses one of their helpers.
#[allow(dead_code)]
#[path = "../tests/synthetic/mod.rs"]
mod synthetic;

use planner::{ALGORITHMS, PlannerParams, build};
use std::hint::black_box;
use synthetic::mid_mission;

fn planners(c: &mut Criterion) {
    let maps = mid_mission(2, 8).expect("valid synthetic mission");
    let req = maps.request(8);
    let mut group = c.benchmark_group("plan_call");
    group.sample_size(20);
    for algorithm in ALGORITHMS {
        let params = PlannerParams {
            algorithm,
            ..PlannerParams::default()
        };
        group.bench_function(algorithm.name(), |b| {
            b.iter(|| {
                // A fresh planner per call: no tree reuse, no plan kept from a previous call.
                let mut planner = build(&params);
                black_box(planner.plan(black_box(&req)).expect("valid request"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, planners);
criterion_main!(benches);
