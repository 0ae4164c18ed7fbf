//! Mission semantics shared by every harness (the authors' code): the vessel starts at a cell,
//! moves in straight lines between cells, measures every cell it crosses (the start cell excluded)
//! and stops when its Euclidean path length reaches the budget.

use crate::{Cell, Maps, PlanError, PlanRequest, distance};
use sensor_sim::cells_crossed;

/// The vessel's start: the map centre (the authors' cell (50, 50)).
pub fn start_cell(size: usize) -> Cell {
    (size / 2, size / 2)
}

/// The planner seed of a scenario's mission: the configured seed plus the scenario's index in the
/// held-out test partition, so `asv mission --seed S` replays `asv eval`'s episode of S and
/// `asv launch --seed S` gives the planner node the same seed.
pub fn planner_seed(configured: u64, scenario_seed: u64) -> u64 {
    configured.wrapping_add(scenario_seed.saturating_sub(sensor_sim::Split::Test.base()))
}

/// The state of one mission: where the vessel is, what it has observed, what budget is left.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    size: usize,
    position: Cell,
    observed: Vec<bool>,
    travelled: f64,
    budget: f64,
}

impl Mission {
    /// A mission on a `size x size` grid starting at `start` with `budget_cells` of path. The start
    /// cell is not measured (as in the authors' code): the first reading comes with the first move.
    pub fn new(size: usize, start: Cell, budget_cells: f64) -> Result<Self, PlanError> {
        if start.0 >= size || start.1 >= size {
            return Err(PlanError::OutsideMap { cell: start, size });
        }
        if !budget_cells.is_finite() || budget_cells < 0.0 {
            return Err(PlanError::InvalidBudget(budget_cells));
        }
        Ok(Mission {
            size,
            position: start,
            observed: vec![false; size * size],
            travelled: 0.0,
            budget: budget_cells,
        })
    }

    pub fn size(&self) -> usize {
        self.size
    }

    pub fn position(&self) -> Cell {
        self.position
    }

    /// Observed cells, row-major.
    pub fn observed(&self) -> &[bool] {
        &self.observed
    }

    /// Path length travelled so far [cells].
    pub fn travelled(&self) -> f64 {
        self.travelled
    }

    /// Path length left [cells] (never negative).
    pub fn budget_left(&self) -> f64 {
        (self.budget - self.travelled).max(0.0)
    }

    /// True once no further cell is within reach of the budget (less than one cell left).
    pub fn finished(&self) -> bool {
        self.budget_left() < 1.0
    }

    /// The request of decision `step` on `maps` from where the mission stands.
    pub fn request<'a>(&'a self, maps: Maps<'a>, step: u32) -> PlanRequest<'a> {
        PlanRequest {
            maps,
            position: self.position,
            observed: &self.observed,
            budget_left: self.budget_left(),
            step,
        }
    }

    /// Moves straight to `target` and returns the cells crossed (to be measured), `target`
    /// included. A target outside the map or beyond the budget left is an error and the vessel
    /// stays where it is.
    pub fn move_to(&mut self, target: Cell) -> Result<Vec<Cell>, PlanError> {
        if target.0 >= self.size || target.1 >= self.size {
            return Err(PlanError::OutsideMap {
                cell: target,
                size: self.size,
            });
        }
        let length = distance(self.position, target);
        // A hair of tolerance: budgets and lengths are sums of square roots.
        if length > self.budget_left() + 1e-9 {
            return Err(PlanError::OverBudget {
                length,
                budget_left: self.budget_left(),
            });
        }
        let cells = cells_crossed(self.position, target);
        for &(r, c) in &cells {
            self.observed[r * self.size + c] = true;
        }
        self.travelled += length;
        self.position = target;
        Ok(cells)
    }
}

/// What a mission did, enough to rebuild its state: where it started and every move decided so
/// far, in order (the last one may still be under way). The planner node checkpoints it, so that
/// a restarted planner resumes the mission instead of starting a new one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MissionLog {
    pub size: usize,
    pub budget_cells: f64,
    pub start: Cell,
    pub moves: Vec<Cell>,
}

impl MissionLog {
    pub fn new(mission: &Mission, budget_cells: f64) -> Self {
        MissionLog {
            size: mission.size(),
            budget_cells,
            start: mission.position(),
            moves: Vec::new(),
        }
    }

    /// The mission after every logged move, and the readings those moves produce.
    pub fn replay(&self) -> Result<(Mission, usize), PlanError> {
        let mut m = Mission::new(self.size, self.start, self.budget_cells)?;
        let mut readings = 0;
        for &c in &self.moves {
            readings += m.move_to(c)?.len();
        }
        Ok((m, readings))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replayed_log_is_the_mission() {
        let mut m = Mission::new(100, (50, 50), 30.0).unwrap();
        let mut log = MissionLog::new(&m, 30.0);
        let mut readings = 0;
        for t in [(50, 57), (44, 60), (44, 61)] {
            readings += m.move_to(t).unwrap().len();
            log.moves.push(t);
        }
        let text = serde_json::to_string(&log).unwrap();
        let back: MissionLog = serde_json::from_str(&text).unwrap();
        assert_eq!(back.replay().unwrap(), (m, readings));
        log.moves.push((0, 0));
        assert!(matches!(log.replay(), Err(PlanError::OverBudget { .. })));
    }

    #[test]
    fn moves_measure_crossed_cells_and_spend_the_budget() {
        let mut m = Mission::new(100, (50, 50), 10.0).unwrap();
        let cells = m.move_to((50, 53)).unwrap();
        assert_eq!(cells, vec![(50, 51), (50, 52), (50, 53)]);
        assert!(!m.observed()[50 * 100 + 50] && m.observed()[50 * 100 + 53]);
        assert_eq!(m.travelled(), 3.0);
        assert!(matches!(
            m.move_to((50, 61)),
            Err(PlanError::OverBudget { .. })
        ));
        assert_eq!(m.position(), (50, 53));
        assert!(matches!(
            m.move_to((100, 0)),
            Err(PlanError::OutsideMap { .. })
        ));
        m.move_to((57, 53)).unwrap();
        assert_eq!(m.budget_left(), 0.0);
        assert!(m.finished());
        assert!(Mission::new(100, (0, 100), 1.0).is_err());
        assert!(Mission::new(100, (0, 0), f64::NAN).is_err());
    }
}
