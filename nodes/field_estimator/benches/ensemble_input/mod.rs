//! The input and our timing that the ensemble's peer benches (ONNX Runtime, PyTorch) share: the
//! first held-out test scenario read along five vessel legs from the centre, and the shipped
//! ensemble's estimate on it, back to back and after 125 ms idle (as in the node).

use super::common::median;
use asv_core::{Split, cells_crossed};
use field_estimator::ensemble::Ensemble;
use field_estimator::{FieldMaps, FieldModel, Sample};
use sensor_sim::{ScenarioParams, Sensor, generate};
use std::time::{Duration, Instant};

/// The readings of the bench's input (235 cells of a 100 x 100 map).
pub fn legs() -> Vec<Sample> {
    let field = generate(&ScenarioParams::default(), Split::Test.seed(0).unwrap_or(0))
        .map(|s| s.field)
        .expect("scenario");
    let mut sensor = Sensor::new(0.1, 1);
    let mut samples = Vec::new();
    let mut at = (50, 50);
    for target in [(50, 80), (80, 70), (60, 20), (20, 30), (30, 75)] {
        for cell in cells_crossed(at, target) {
            let value = sensor.read(&field, cell.0, cell.1).unwrap_or(0.0);
            samples.push(Sample { cell, value });
        }
        at = target;
    }
    samples
}

/// Our estimate's maps and its median seconds, back to back and each after 125 ms idle.
pub struct Ours {
    pub maps: FieldMaps,
    pub back_to_back: f64,
    pub rested: f64,
}

pub fn time_ours(ens: &mut Ensemble, samples: &[Sample], size: usize, repeats: usize) -> Ours {
    let mut maps = ens.estimate(samples, size).expect("estimate");
    let mut timed = |pause: Option<Duration>| {
        let mut times = Vec::new();
        for _ in 0..repeats {
            if let Some(p) = pause {
                std::thread::sleep(p);
            }
            let t0 = Instant::now();
            maps = ens.estimate(samples, size).expect("estimate");
            times.push(t0.elapsed().as_secs_f64());
        }
        median(times)
    };
    let back_to_back = timed(None);
    // As in the node, where an estimate follows about 125 ms without work (the vessel crossing a
    // cell at the default time scale): caches and idle cores make it slower than back to back.
    let rested = timed(Some(Duration::from_millis(125)));
    Ours {
        maps,
        back_to_back,
        rested,
    }
}
