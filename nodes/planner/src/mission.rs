//! Mission semantics shared by every harness (the authors' code): the vessel starts at a cell,
//! moves in straight lines between cells, is read along each move as the sensor's [`Sampling`]
//! says (the start cell excluded) and stops when its Euclidean path length reaches the budget.

use crate::{Cell, Maps, PlanError, PlanRequest, distance, land_on_the_way};
use asv_core::Sampling;

/// The state of one mission: where the vessel is, what it has observed, what budget is left.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    size: usize,
    position: Cell,
    observed: Vec<bool>,
    /// Navigable cells (all of them unless [`Mission::with_water`] says otherwise).
    water: Vec<bool>,
    travelled: f64,
    budget: f64,
    sampling: Sampling,
}

impl Mission {
    /// A mission on a `size x size` grid starting at `start` with `budget_cells` of path, read
    /// along each move as `sampling` says. The start cell is not measured (as in the authors'
    /// code): the first reading comes with the first move.
    pub fn new(
        size: usize,
        start: Cell,
        budget_cells: f64,
        sampling: Sampling,
    ) -> Result<Self, PlanError> {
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
            water: vec![true; size * size],
            travelled: 0.0,
            budget: budget_cells,
            sampling,
        })
    }

    /// The mission with land: `water` (row-major, `false` for land) marks the cells a move may
    /// enter or cross. The vessel's cell must be water.
    pub fn with_water(mut self, water: Vec<bool>) -> Result<Self, PlanError> {
        if water.len() != self.size * self.size {
            return Err(PlanError::LayerSize {
                layer: "water",
                found: water.len(),
                expected: self.size * self.size,
            });
        }
        if !water[self.position.0 * self.size + self.position.1] {
            return Err(PlanError::OnLand(self.position));
        }
        self.water = water;
        Ok(self)
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Navigable cells, row-major.
    pub fn water(&self) -> &[bool] {
        &self.water
    }

    pub fn position(&self) -> Cell {
        self.position
    }

    /// Observed cells, row-major.
    pub fn observed(&self) -> &[bool] {
        &self.observed
    }

    /// Path length travelled so far \[cells\].
    pub fn travelled(&self) -> f64 {
        self.travelled
    }

    /// Path length left \[cells\] (never negative).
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
            water: &self.water,
            budget_left: self.budget_left(),
            step,
        }
    }

    /// How the moves are read.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }

    /// Moves straight to `target` and returns the cells read on the way, in order (`target`
    /// included; with [`Sampling::TrackLength`] a cell may come twice). A target outside the map,
    /// beyond the budget left or across land is an error and the vessel stays where it is.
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
        if let Some(land) = land_on_the_way(&self.water, self.size, self.position, target) {
            return Err(PlanError::CrossesLand {
                from: self.position,
                to: target,
                land,
            });
        }
        let cells = self.sampling.cells(self.position, target);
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
    /// How the moves were read (a log of before this field: every cell touched).
    #[serde(default = "touched")]
    pub sampling: Sampling,
    pub moves: Vec<Cell>,
}

fn touched() -> Sampling {
    Sampling::CellsTouched
}

impl MissionLog {
    pub fn new(mission: &Mission, budget_cells: f64) -> Self {
        MissionLog {
            size: mission.size(),
            budget_cells,
            start: mission.position(),
            sampling: mission.sampling(),
            moves: Vec::new(),
        }
    }

    /// The mission after every logged move, and the readings those moves produce.
    pub fn replay(&self) -> Result<(Mission, usize), PlanError> {
        let mut m = Mission::new(self.size, self.start, self.budget_cells, self.sampling)?;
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
        let mut m = Mission::new(100, (50, 50), 30.0, Sampling::TrackLength).unwrap();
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
    fn no_move_enters_or_crosses_land() {
        let n = 10;
        let mut water = vec![true; n * n];
        water[5 * n + 7] = false;
        let m = Mission::new(n, (5, 5), 20.0, Sampling::CellsTouched).unwrap();
        let mut m = m.with_water(water.clone()).unwrap();
        for target in [(5, 7), (5, 9)] {
            assert!(matches!(
                m.move_to(target),
                Err(PlanError::CrossesLand { land: (5, 7), .. })
            ));
        }
        assert_eq!(m.position(), (5, 5));
        assert_eq!(m.travelled(), 0.0);
        m.move_to((7, 9)).unwrap();
        water[7 * n + 9] = false;
        let on_land = Mission::new(n, (7, 9), 5.0, Sampling::CellsTouched).unwrap();
        assert!(matches!(
            on_land.clone().with_water(water),
            Err(PlanError::OnLand((7, 9)))
        ));
        assert!(matches!(
            on_land.with_water(vec![true; 3]),
            Err(PlanError::LayerSize { layer: "water", .. })
        ));
    }

    #[test]
    fn the_sampling_decides_the_readings_and_an_old_log_reads_every_cell_touched() {
        for (sampling, count) in [
            (Sampling::TrackLength, 4),
            (Sampling::CellsTouched, 3),
            (Sampling::LongerAxis, 3),
        ] {
            let mut m = Mission::new(100, (50, 50), 10.0, sampling).unwrap();
            assert_eq!(m.move_to((53, 53)).unwrap().len(), count, "{sampling:?}");
        }
        let old = r#"{"size": 100, "budget_cells": 30.0, "start": [50, 50], "moves": [[53, 53]]}"#;
        let log: MissionLog = serde_json::from_str(old).unwrap();
        assert_eq!(log.sampling, Sampling::CellsTouched);
        assert_eq!(log.replay().unwrap().1, 3);
    }

    #[test]
    fn moves_measure_crossed_cells_and_spend_the_budget() {
        let mut m = Mission::new(100, (50, 50), 10.0, Sampling::CellsTouched).unwrap();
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
        assert!(Mission::new(100, (0, 100), 1.0, Sampling::TrackLength).is_err());
        assert!(Mission::new(100, (0, 0), f64::NAN, Sampling::TrackLength).is_err());
    }
}
