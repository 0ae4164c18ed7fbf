//! Value greedy: go to the candidate cell of highest predicted mean (the paper), or of highest
//! mean x uncertainty (the authors' code, `value_greedy.times_uncertainty`).

use crate::candidates::{argmax, greedy_candidates};
use crate::{Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource};

pub struct ValueGreedy {
    radius_cells: f64,
    times_uncertainty: bool,
    source: UncertaintySource,
}

impl ValueGreedy {
    pub fn new(params: &PlannerParams) -> Self {
        ValueGreedy {
            radius_cells: params.greedy.radius_cells,
            times_uncertainty: params.value_greedy.times_uncertainty,
            source: params.uncertainty_source,
        }
    }
}

impl Planner for ValueGreedy {
    fn name(&self) -> &'static str {
        "value_greedy"
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        req.validate()?;
        let n = req.maps.size;
        let mean = req.maps.mean;
        let utility = self.times_uncertainty.then(|| req.utility(self.source));
        let candidates = greedy_candidates(req, self.radius_cells);
        let best = argmax(&candidates, req.position, |(r, c)| {
            let i = r * n + c;
            match &utility {
                Some(u) => mean[i] * u[i],
                None => mean[i],
            }
        });
        Ok(Plan {
            waypoints: best.into_iter().collect(),
        })
    }
}
