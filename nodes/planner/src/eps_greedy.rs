//! Epsilon-greedy: with probability epsilon (decaying linearly 0.10 -> 0.01 over 100 decisions) a
//! random candidate, otherwise the uncertainty-greedy choice. The authors' code inverts the branch
//! (random with probability 1 - epsilon), which explains its poor score in their table; that variant
//! is `eps_greedy.inverted: true`.

use crate::candidates::greedy_candidates;
use crate::uncertainty_greedy::choose;
use crate::{Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource};
use asv_core::rng::SimRng;

pub struct EpsGreedy {
    params: crate::params::EpsGreedyParams,
    radius_cells: f64,
    source: UncertaintySource,
    seed: u64,
    rng: SimRng,
}

impl EpsGreedy {
    pub fn new(params: &PlannerParams) -> Self {
        EpsGreedy {
            params: params.eps_greedy.clone(),
            radius_cells: params.greedy.radius_cells,
            source: params.uncertainty_source,
            seed: params.seed,
            rng: SimRng::new(params.seed),
        }
    }

    /// Epsilon at decision `step`.
    pub fn epsilon(&self, step: u32) -> f64 {
        let p = &self.params;
        let t = if p.decay_steps == 0 {
            1.0
        } else {
            (f64::from(step) / f64::from(p.decay_steps)).min(1.0)
        };
        p.epsilon_start + (p.epsilon_end - p.epsilon_start) * t
    }
}

impl Planner for EpsGreedy {
    fn name(&self) -> &'static str {
        "eps_greedy"
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        req.validate()?;
        let eps = self.epsilon(req.step);
        let explore_probability = if self.params.inverted { 1.0 - eps } else { eps };
        if self.rng.uniform() < explore_probability {
            let candidates = greedy_candidates(req, self.radius_cells);
            if candidates.is_empty() {
                return Ok(Plan::default());
            }
            let i =
                ((self.rng.uniform() * candidates.len() as f64) as usize).min(candidates.len() - 1);
            return Ok(Plan {
                waypoints: vec![candidates[i]],
            });
        }
        Ok(choose(req, self.radius_cells, self.source))
    }

    fn reset(&mut self) {
        self.rng = SimRng::new(self.seed);
    }
}
