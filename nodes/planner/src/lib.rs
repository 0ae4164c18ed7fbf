//! `planner`: chooses the vessel's next waypoint from the estimated maps.
//!
//! Today this crate holds the node's parameters; the `Planner` trait and the five planners land
//! with the planners issue.

use asv_runtime::params::{InvalidParam, NodeParams};
use serde::{Deserialize, Serialize};

/// Names of the planners the node can run.
pub const ALGORITHMS: [&str; 5] = [
    "eps_greedy",
    "value_greedy",
    "uncertainty_greedy",
    "mcts",
    "orienteering",
];

/// Parameters of the `planner` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerParams {
    /// Planning algorithm, one of [`ALGORITHMS`].
    pub algorithm: String,
    /// Path-length budget of the mission [cells] (the paper: 300).
    pub budget_cells: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            algorithm: "mcts".into(),
            budget_cells: 300.0,
        }
    }
}

impl NodeParams for PlannerParams {
    const NODE: &'static str = "planner";

    fn validate(&self) -> Result<(), InvalidParam> {
        if !ALGORITHMS.contains(&self.algorithm.as_str()) {
            return Err(InvalidParam::new(
                "algorithm",
                format!(
                    "unknown planner `{}` (expected one of {})",
                    self.algorithm,
                    ALGORITHMS.join(", ")
                ),
            ));
        }
        asv_runtime::params::non_negative("budget_cells", self.budget_cells)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_planner_and_negative_budget_are_refused() {
        let mut p = PlannerParams {
            algorithm: "astar".into(),
            ..PlannerParams::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("astar"));
        p.algorithm = "mcts".into();
        p.budget_cells = -1.0;
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("budget_cells")
        );
        assert!(PlannerParams::default().validate().is_ok());
    }
}
