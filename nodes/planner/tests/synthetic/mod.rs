//! Synthetic mid-mission maps for tests and benchmarks, standing in for a field model's output:
//! the mean is a spill field, the epistemic variance grows with the distance to the nearest
//! observation and with the field's magnitude, the aleatoric variance is the sensor's. Test and
//! benchmark code only (the shipped library has no simulator in it): `mod synthetic;` there.

use asv_core::rng::SimRng;
use planner::{Cell, Maps, Mission, PlanError, PlanRequest};
use sensor_sim::{ScenarioParams, generate};

/// Maps and the mission state that produced the observations.
#[derive(Debug, Clone)]
pub struct SyntheticMaps {
    pub size: usize,
    pub mean: Vec<f32>,
    pub epistemic: Vec<f32>,
    pub aleatoric: Vec<f32>,
    pub mission: Mission,
}

/// Epistemic variance of a model that is sure near observations and unsure far from them.
pub fn epistemic_from(field: &[f32], observed: &[bool], n: usize) -> Vec<f32> {
    let obs: Vec<Cell> = (0..n * n)
        .filter(|&i| observed[i])
        .map(|i| (i / n, i % n))
        .collect();
    (0..n * n)
        .map(|i| {
            let (r, c) = (i / n, i % n);
            let d2 = obs
                .iter()
                .map(|&(orow, ocol)| {
                    let (dr, dc) = (r as f64 - orow as f64, c as f64 - ocol as f64);
                    dr * dr + dc * dc
                })
                .fold(f64::INFINITY, f64::min);
            let far = if d2.is_finite() {
                1.0 - (-d2 / (2.0 * 6.0 * 6.0)).exp()
            } else {
                1.0
            };
            (0.02 * far * (0.3 + f64::from(field[i]))) as f32
        })
        .collect()
}

/// Scenario `seed`'s field as the mean, after `legs` random straight legs from (50, 50).
pub fn mid_mission(seed: u64, legs: usize) -> Result<SyntheticMaps, PlanError> {
    let n = 100;
    let params = ScenarioParams::default();
    let field = generate(&params, seed).map_or_else(|_| vec![0.0; n * n], |s| s.field.data);
    let mut mission = Mission::new(n, (50, 50), 300.0, asv_core::Sampling::CellsTouched)?;
    let mut rng = SimRng::new(seed ^ 0x9e37_79b9);
    for _ in 0..legs {
        let (r, c) = mission.position();
        let tr = (r as f64 + rng.uniform_in(-15.0, 15.0)).clamp(0.0, 99.0) as usize;
        let tc = (c as f64 + rng.uniform_in(-15.0, 15.0)).clamp(0.0, 99.0) as usize;
        if (tr, tc) != (r, c) {
            let _ = mission.move_to((tr, tc));
        }
    }
    let epistemic = epistemic_from(&field, mission.observed(), n);
    Ok(SyntheticMaps {
        size: n,
        aleatoric: vec![0.01; n * n],
        epistemic,
        mean: field,
        mission,
    })
}

/// A map with one hot spot of uncertainty (Gaussian, sigma `width` cells) at `at`.
pub fn hot_spot(n: usize, at: Cell, width: f64) -> Vec<f32> {
    (0..n * n)
        .map(|i| {
            let (dr, dc) = ((i / n) as f64 - at.0 as f64, (i % n) as f64 - at.1 as f64);
            (0.001 + 0.05 * (-(dr * dr + dc * dc) / (2.0 * width * width)).exp()) as f32
        })
        .collect()
}

impl SyntheticMaps {
    /// The planning request of this state.
    pub fn request(&self, step: u32) -> PlanRequest<'_> {
        PlanRequest {
            maps: Maps {
                size: self.size,
                mean: &self.mean,
                epistemic: &self.epistemic,
                aleatoric: &self.aleatoric,
            },
            position: self.mission.position(),
            observed: self.mission.observed(),
            water: self.mission.water(),
            budget_left: self.mission.budget_left(),
            step,
        }
    }
}
