//! One mission in process: simulator -> sensor -> field model -> planner -> vessel, in the
//! receding-horizon loop of the paper, with the paper's metrics at every decision. Pure: the
//! caller passes the models and the seeds; timings are the only wall-clock readings and are
//! reported, never used to decide anything.

use crate::calibration::MIN_VARIANCE;
use asv_core::Sampling;
use field_estimator::{FieldMaps, FieldModel, ModelError, Sample};
use planner::{Cell, Maps, Mission, PlanError, Planner};
use sensor_sim::{Field, Scenario, Sensor, SensorError};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Why a mission could not be run to its end.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("the field model failed: {0}")]
    Model(ModelError),
    #[error("the planner failed: {0}")]
    Planner(PlanError),
    /// The mission itself refused (a start or a move off the map, onto or across land).
    #[error(transparent)]
    Mission(PlanError),
    #[error(transparent)]
    Sensor(#[from] SensorError),
    /// A planner that stays put would spend no budget and never end the mission.
    #[error(
        "the planner chose the vessel's own cell {cell:?} at step {step} with {budget_left:.2} cells of budget left"
    )]
    StaysPut {
        cell: Cell,
        step: u32,
        budget_left: f64,
    },
}

/// IoU threshold of the paper (tau) on both the truth and the prediction.
pub const IOU_THRESHOLD: f32 = asv_core::metrics::SPILL_THRESHOLD;

/// What happened at one decision.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepRecord {
    pub step: u32,
    pub position: Cell,
    pub waypoint: Cell,
    pub distance_cells: f64,
    pub observations: usize,
    pub rmse: f64,
    /// RMSE over the unobserved cells divided by its value at the first decision.
    pub nrmse: f64,
    pub iou: f64,
    /// Gaussian NLL of the truth under N(mean, epistemic + aleatoric), mean over unobserved cells.
    pub nll: f64,
    /// Fraction of unobserved cells whose error is within 2 predicted standard deviations.
    pub within_2_sigma: f64,
    pub plan_ms: f64,
    /// Time of the estimate this step's metrics are of (0 when not estimated).
    pub model_ms: f64,
    /// Whether the maps were estimated for this step. Under [`Estimate::WhenRead`] a step whose
    /// planner reads no map (it follows its plan) is not: its metrics are the last estimate's.
    #[serde(default = "estimated_by_default")]
    pub estimated: bool,
}

fn estimated_by_default() -> bool {
    true
}

/// When the episode loop estimates the maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimate {
    /// After every move (a mission as the node set flies it: a map per batch of readings).
    EveryStep,
    /// After a move only if the planner's next call reads the maps
    /// ([`Planner::follows_next`]), and always after the last move: the same decisions and final
    /// maps for less model time (`asv eval`).
    WhenRead,
}

/// A finished mission.
#[derive(Debug, Clone, Serialize)]
pub struct Episode {
    pub steps: Vec<StepRecord>,
    /// Every position the vessel stopped at, the start first.
    pub path: Vec<Cell>,
    #[serde(skip)]
    pub maps: FieldMaps,
    #[serde(skip)]
    pub observed: Vec<bool>,
}

/// A model's maps as a planner reads them.
pub fn planner_maps(maps: &FieldMaps) -> Maps<'_> {
    Maps {
        size: maps.size,
        mean: &maps.mean,
        epistemic: &maps.epistemic,
        aleatoric: &maps.aleatoric,
    }
}

pub use asv_core::metrics::{iou, rmse_unobserved};

/// (NLL, fraction within 2 sigma) of the truth under the model's predictive Gaussian, over the
/// unobserved cells.
pub fn calibration(truth: &[f32], maps: &FieldMaps, observed: &[bool]) -> (f64, f64) {
    let (mut nll, mut inside, mut n) = (0.0, 0usize, 0usize);
    for i in 0..truth.len() {
        if observed[i] {
            continue;
        }
        let var = (f64::from(maps.epistemic[i]) + f64::from(maps.aleatoric[i])).max(MIN_VARIANCE);
        let err = f64::from(truth[i] - maps.mean[i]);
        nll += 0.5 * ((2.0 * std::f64::consts::PI * var).ln() + err * err / var);
        inside += usize::from(err.abs() <= 2.0 * var.sqrt());
        n += 1;
    }
    if n == 0 {
        (0.0, 1.0)
    } else {
        (nll / n as f64, inside as f64 / n as f64)
    }
}

/// How one mission is flown: from `start` with `budget_cells` of path, the moves read as
/// `sampling` says, the maps estimated as `estimate` says.
#[derive(Debug, Clone, Copy)]
pub struct Terms {
    pub start: Cell,
    pub budget_cells: f64,
    pub sampling: Sampling,
    pub estimate: Estimate,
}

/// A decision as the step records see it: its index, the waypoint chosen, the readings so far
/// and the planner's time.
#[derive(Debug, Clone, Copy)]
struct Decision {
    step: u32,
    waypoint: Cell,
    observations: usize,
    plan_ms: f64,
}

/// The metrics of the current maps against the truth, at the vessel's state.
fn record(
    truth: &Field,
    maps: &FieldMaps,
    mission: &Mission,
    at: Decision,
    normaliser: f64,
    model_ms: f64,
) -> StepRecord {
    let rmse = rmse_unobserved(&truth.data, &maps.mean, mission.observed());
    let (nll, within_2_sigma) = calibration(&truth.data, maps, mission.observed());
    StepRecord {
        step: at.step,
        position: mission.position(),
        waypoint: at.waypoint,
        distance_cells: mission.travelled(),
        observations: at.observations,
        rmse,
        nrmse: rmse / normaliser,
        iou: iou(&truth.data, &maps.mean),
        nll,
        within_2_sigma,
        plan_ms: at.plan_ms,
        model_ms,
        estimated: true,
    }
}

/// A step whose maps were not estimated: where the vessel is, with the metrics of `last`.
fn carried(last: &StepRecord, mission: &Mission, at: Decision) -> StepRecord {
    StepRecord {
        step: at.step,
        position: mission.position(),
        waypoint: at.waypoint,
        distance_cells: mission.travelled(),
        observations: at.observations,
        plan_ms: at.plan_ms,
        model_ms: 0.0,
        estimated: false,
        ..last.clone()
    }
}

/// Runs one mission on `scenario` (its field the truth, its land closed to the vessel) as
/// `terms` say; `on_step` sees every decision's record and the fraction of the budget spent.
pub fn run(
    scenario: &Scenario,
    sensor: &mut Sensor,
    model: &mut dyn FieldModel,
    planner: &mut dyn Planner,
    terms: Terms,
    on_step: &mut dyn FnMut(&StepRecord, f64),
) -> Result<Episode, EpisodeError> {
    let Terms {
        start,
        budget_cells,
        sampling,
        estimate,
    } = terms;
    let truth = &scenario.field;
    let n = truth.size;
    let mut mission = Mission::new(n, start, budget_cells, sampling)
        .and_then(|m| m.with_water(scenario.land.water.clone()))
        .map_err(EpisodeError::Mission)?;
    let mut samples: Vec<Sample> = Vec::new();
    let t0 = Instant::now();
    let mut maps = model.estimate(&samples, n).map_err(EpisodeError::Model)?;
    let mut model_ms = t0.elapsed().as_secs_f64() * 1e3;
    let normaliser = asv_core::metrics::nrmse_normaliser(&truth.data, &maps.mean);
    let mut steps = Vec::new();
    let mut path = vec![start];
    let mut step = 0u32;
    // Whether `maps` hold every reading so far.
    let mut fresh = true;
    while !mission.finished() {
        let req = mission.request(planner_maps(&maps), step);
        let t0 = Instant::now();
        let plan = planner.plan(&req).map_err(EpisodeError::Planner)?;
        let plan_ms = t0.elapsed().as_secs_f64() * 1e3;
        let Some(&waypoint) = plan.waypoints.first() else {
            break;
        };
        if waypoint == mission.position() {
            return Err(EpisodeError::StaysPut {
                cell: waypoint,
                step,
                budget_left: mission.budget_left(),
            });
        }
        let at = Decision {
            step,
            waypoint,
            observations: samples.len(),
            plan_ms,
        };
        let record = match steps.last() {
            Some(last) if !fresh => carried(last, &mission, at),
            _ => record(truth, &maps, &mission, at, normaliser, model_ms),
        };
        on_step(&record, mission.travelled() / budget_cells.max(1e-9));
        steps.push(record);
        for (r, c) in mission.move_to(waypoint).map_err(EpisodeError::Mission)? {
            let value = sensor.read(truth, r, c)?;
            samples.push(Sample {
                cell: (r, c),
                value,
            });
        }
        path.push(waypoint);
        fresh = estimate == Estimate::EveryStep
            || mission.finished()
            || !planner.follows_next(mission.position(), mission.budget_left());
        if fresh {
            let t0 = Instant::now();
            maps = model.estimate(&samples, n).map_err(EpisodeError::Model)?;
            model_ms = t0.elapsed().as_secs_f64() * 1e3;
        }
        step += 1;
    }
    // The state after the last move, as a final record (of maps that hold every reading).
    if !fresh {
        let t0 = Instant::now();
        maps = model.estimate(&samples, n).map_err(EpisodeError::Model)?;
        model_ms = t0.elapsed().as_secs_f64() * 1e3;
    }
    let last = Decision {
        step,
        waypoint: mission.position(),
        observations: samples.len(),
        plan_ms: 0.0,
    };
    let record = record(truth, &maps, &mission, last, normaliser, model_ms);
    on_step(&record, 1.0);
    steps.push(record);
    Ok(Episode {
        steps,
        path,
        maps,
        observed: mission.observed().to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_follow_the_paper() {
        let truth = [0.0, 0.5, 0.2, 0.01];
        let mean = [0.1, 0.5, 0.0, 0.0];
        let observed = [false, true, false, false];
        let expected = ((0.01f64 + 0.04 + 0.0001) / 3.0).sqrt();
        assert!((rmse_unobserved(&truth, &mean, &observed) - expected).abs() < 1e-6);
        // Above 0.05: truth {1, 2}, prediction {0, 1}: intersection 1, union 3.
        assert!((iou(&truth, &mean) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(iou(&[0.0; 4], &[0.01; 4]), 1.0);
    }
}
