//! A mission's set-up: the three parameter structs it is made of, and what they make for one
//! scenario seed. Every command that runs or configures a mission goes through here, so the same
//! parameters and seed give the same scenario, noise, planner seed and start in process, through
//! the nodes and in a replay.

use crate::episode::{self, Episode, EpisodeError, Estimate, StepRecord};
use asv_core::{Cell, InvalidParam, NodeParams};
use field_estimator::{FieldEstimatorParams, FieldModel};
use planner::{Planner, PlannerParams};
use sensor_sim::{Scenario, ScenarioError, Sensor, SensorSimParams};

/// Why a set-up cannot make a mission.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    #[error("{node} parameters: {source}")]
    Invalid {
        node: &'static str,
        source: InvalidParam,
    },
    /// The planner counts a segment's readings before deciding: it must expect them where the
    /// sensor takes them.
    #[error(
        "sensor_sim's sensor.sampling is {sensor:?} but the planner's sensor_sampling is {planner:?}: set both to the same value"
    )]
    Sampling {
        sensor: asv_core::Sampling,
        planner: asv_core::Sampling,
    },
}

/// The parameters of a mission: the simulator's (scenario family and sensor), the field
/// estimator's and the planner's, as the nodes read them from their parameter files.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MissionSetup {
    pub sim: SensorSimParams,
    pub field_estimator: FieldEstimatorParams,
    pub planner: PlannerParams,
}

impl MissionSetup {
    /// Each node's parameters valid, and the sensor read where the planner expects it.
    pub fn validate(&self) -> Result<(), SetupError> {
        let invalid = |node| move |source| SetupError::Invalid { node, source };
        self.sim.validate().map_err(invalid("sensor_sim"))?;
        self.field_estimator
            .validate()
            .map_err(invalid("field_estimator"))?;
        self.planner.validate().map_err(invalid("planner"))?;
        self.same_sampling()
    }

    /// The sensor reads a move where the planner expects it to: sensor_sim's `sensor.sampling`
    /// and the planner's `sensor_sampling` agree.
    pub fn same_sampling(&self) -> Result<(), SetupError> {
        if self.sim.sensor.sampling == self.planner.sensor_sampling {
            Ok(())
        } else {
            Err(SetupError::Sampling {
                sensor: self.sim.sensor.sampling,
                planner: self.planner.sensor_sampling,
            })
        }
    }

    /// The scenario of `seed` (its field the ground truth, its land closed to the vessel).
    pub fn scenario(&self, seed: u64) -> Result<Scenario, ScenarioError> {
        sensor_sim::generate(&self.sim.scenario, seed)
    }

    /// The sensor of the scenario `seed`'s mission: its noise stream comes from the scenario
    /// seed, so every (model, policy) pair, in process or through the nodes, reads the same noise
    /// in the same cells.
    pub fn sensor(&self, seed: u64) -> Sensor {
        sensor_sim::sensor::sensor_for(seed, self.sim.sensor.noise_std)
    }

    /// The planner's parameters for the scenario `seed`: the configured seed plus the scenario's
    /// index in the held-out test partition (a seed below it: the configured one), so `asv mission
    /// --seed S` replays `asv eval`'s episode of S and `asv launch --seed S` gives the planner node
    /// the same seed.
    pub fn planner_params(&self, seed: u64) -> PlannerParams {
        PlannerParams {
            seed: self
                .planner
                .seed
                .wrapping_add(seed.saturating_sub(asv_core::Split::Test.base())),
            ..self.planner.clone()
        }
    }

    /// The planner of the scenario `seed`'s mission.
    pub fn planner(&self, seed: u64) -> Box<dyn Planner> {
        planner::build(&self.planner_params(seed))
    }

    /// The vessel's start on a `size`-cell grid: the map centre (the authors' cell (50, 50)).
    pub fn start(size: usize) -> Cell {
        (size / 2, size / 2)
    }

    /// The mission of `scenario` with `model`: its sensor, planner and start as above, the
    /// planner's budget, the maps estimated as `estimate` says; `on_step` sees every decision's
    /// record and the fraction of the budget spent.
    pub fn run(
        &self,
        scenario: &Scenario,
        model: &mut dyn FieldModel,
        estimate: Estimate,
        on_step: &mut dyn FnMut(&StepRecord, f64),
    ) -> Result<Episode, EpisodeError> {
        let mut sensor = self.sensor(scenario.seed);
        let mut planner = self.planner(scenario.seed);
        episode::run(
            scenario,
            &mut sensor,
            model,
            planner.as_mut(),
            episode::Terms {
                start: Self::start(scenario.field.size),
                budget_cells: self.planner.budget_cells,
                sampling: self.sim.sensor.sampling,
                estimate,
            },
            on_step,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mismatched_sampling_or_a_bad_value_is_named() {
        let mut s = MissionSetup::default();
        assert_eq!(s.validate(), Ok(()));
        s.planner.sensor_sampling = asv_core::Sampling::LongerAxis;
        let err = s.validate().unwrap_err().to_string();
        assert!(
            err.contains("sensor.sampling") && err.contains("LongerAxis"),
            "{err}"
        );
        let mut s = MissionSetup::default();
        s.planner.budget_cells = -1.0;
        let err = s.validate().unwrap_err().to_string();
        assert!(
            err.starts_with("planner parameters: parameter `budget_cells`"),
            "{err}"
        );
    }

    #[test]
    fn estimating_only_the_maps_a_planner_reads_changes_no_decision() {
        // Orienteering follows its plan for 5 cells, the compass MCTS (1-4 cell moves, with
        // actuation) for 8: the steps in between read no map. Estimated only where read, a mission takes the same path and ends
        // on the same maps, with fewer estimates; a step not estimated carries the metrics before it.
        let mut setup = MissionSetup::default();
        setup.field_estimator.model = field_estimator::ModelKind::Myopic;
        setup.planner.budget_cells = 60.0;
        setup.planner.mcts.simulations = 200;
        setup.planner.mcts.actuation_cells = 8.0;
        setup.planner.mcts.actions = planner::params::Actions::Compass;
        for algorithm in [planner::Algorithm::Orienteering, planner::Algorithm::Mcts] {
            setup.planner.algorithm = algorithm;
            let scenario = setup.scenario(asv_core::Split::Test.base() + 3).unwrap();
            let run = |estimate| {
                let mut model = field_estimator::build(&setup.field_estimator).unwrap();
                setup
                    .run(&scenario, model.as_mut(), estimate, &mut |_, _| {})
                    .unwrap()
            };
            let every = run(Estimate::EveryStep);
            let when_read = run(Estimate::WhenRead);
            assert_eq!(every.path, when_read.path, "{algorithm}");
            assert!(every.steps.iter().all(|s| s.estimated), "{algorithm}");
            let (a, b) = (every.steps.last().unwrap(), when_read.steps.last().unwrap());
            assert!(
                b.estimated,
                "{algorithm}: the final record is of fresh maps"
            );
            assert_eq!(
                (a.nrmse, a.iou, a.nll),
                (b.nrmse, b.iou, b.nll),
                "{algorithm}"
            );
            assert_eq!(every.maps.mean, when_read.maps.mean, "{algorithm}");
            let skipped = when_read.steps.iter().filter(|s| !s.estimated).count();
            assert!(skipped > 0, "{algorithm}: every step estimated");
            for (k, pair) in when_read.steps.windows(2).enumerate() {
                let (before, s) = (&pair[0], &pair[1]);
                assert_eq!(s.step, before.step + 1);
                if !s.estimated {
                    assert_eq!(
                        (s.nrmse, s.iou, s.model_ms),
                        (before.nrmse, before.iou, 0.0)
                    );
                } else {
                    assert_eq!(s.nrmse, every.steps[k + 1].nrmse, "{algorithm} step {k}");
                }
            }
        }
    }

    #[test]
    fn the_planner_seed_counts_from_the_test_partition() {
        let mut s = MissionSetup::default();
        s.planner.seed = 7;
        let first = asv_core::Split::Test.base();
        assert_eq!(s.planner_params(first).seed, 7);
        assert_eq!(s.planner_params(first + 5).seed, 12);
        assert_eq!(MissionSetup::start(100), (50, 50));
    }
}
