//! One planning call of each planner on a realistic mid-mission map (a spill field as the mean,
//! uncertainty low near 8 legs of observations and high elsewhere), default parameters.

use criterion::{Criterion, criterion_group, criterion_main};
use planner::synthetic::mid_mission;
use planner::{ALGORITHMS, PlannerParams, build};
use std::hint::black_box;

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
