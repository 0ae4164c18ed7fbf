//! Uncertainty greedy: go to the candidate cell of highest uncertainty (the paper's eq. greedy
//! with a(x) = epistemic variance).

use crate::candidates::{argmax, greedy_candidates};
use crate::{Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource};

pub struct UncertaintyGreedy {
    radius_cells: f64,
    source: UncertaintySource,
}

impl UncertaintyGreedy {
    pub fn new(params: &PlannerParams) -> Self {
        UncertaintyGreedy {
            radius_cells: params.greedy.radius_cells,
            source: params.uncertainty_source,
        }
    }
}

/// The uncertainty-greedy choice, shared with epsilon-greedy's exploit branch.
pub(crate) fn choose(req: &PlanRequest, radius_cells: f64, source: UncertaintySource) -> Plan {
    let n = req.maps.size;
    let utility = req.utility(source);
    let candidates = greedy_candidates(req, radius_cells);
    let waypoints = argmax(&candidates, req.position, |(r, c)| utility[r * n + c])
        .into_iter()
        .collect();
    Plan { waypoints }
}

impl Planner for UncertaintyGreedy {
    fn name(&self) -> &'static str {
        "uncertainty_greedy"
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        req.validate()?;
        Ok(choose(req, self.radius_cells, self.source))
    }
}
