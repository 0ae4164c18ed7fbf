//! `planner`: chooses the vessel's next waypoint from the estimated maps.
//!
//! One trait, [`Planner`], for the five algorithms of the paper (one file each); one receding-horizon
//! loop: a planner returns a whole candidate trajectory and the mission executes only its first
//! waypoint. A pure core: no I/O, no clock, randomness from the seed in the parameters.

pub mod candidates;
pub mod eps_greedy;
pub mod gate;
pub mod mcts;
pub mod mission;
pub mod orienteering;
pub mod params;
pub mod search_first;
pub mod travelled;
pub mod uncertainty_greedy;
pub mod value_greedy;
pub mod watchdog;

pub use mission::Mission;
pub use params::{ALGORITHMS, Algorithm, PlannerParams, UncertaintySource, WatchdogParams};

pub use asv_core::Cell;

/// Euclidean distance between two cells \[cells\].
pub fn distance(a: Cell, b: Cell) -> f64 {
    let dr = a.0 as f64 - b.0 as f64;
    let dc = a.1 as f64 - b.1 as f64;
    (dr * dr + dc * dc).sqrt()
}

/// Path length of `start` followed by `waypoints` \[cells\].
pub fn path_length(start: Cell, waypoints: &[Cell]) -> f64 {
    let mut at = start;
    waypoints
        .iter()
        .map(|&w| {
            let d = distance(at, w);
            at = w;
            d
        })
        .sum()
}

/// Why a plan could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("cell {cell:?} is outside the {size}x{size} map")]
    OutsideMap { cell: Cell, size: usize },
    #[error("map layer `{layer}` has {found} cells, expected {expected}")]
    LayerSize {
        layer: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("map layer `{layer}` has the invalid value {value} at cell {cell:?}")]
    InvalidValue {
        layer: &'static str,
        cell: Cell,
        value: f32,
    },
    #[error("invalid budget {0} (must be finite and >= 0)")]
    InvalidBudget(f64),
    #[error("a move of {length:.3} cells exceeds the {budget_left:.3} cells of budget left")]
    OverBudget { length: f64, budget_left: f64 },
    #[error("unknown planner `{0}` (expected one of {list})", list = Algorithm::names())]
    UnknownPlanner(String),
    #[error("the move from {from:?} to {to:?} crosses land at {land:?}")]
    CrossesLand { from: Cell, to: Cell, land: Cell },
    #[error("the vessel's cell {0:?} is on land")]
    OnLand(Cell),
}

/// The first land cell that the straight move from `from` to `to` passes through (`to` included,
/// `from` not), on the row-major `water` mask of an `n x n` map.
pub fn land_on_the_way(water: &[bool], n: usize, from: Cell, to: Cell) -> Option<Cell> {
    let mut land = None;
    asv_core::for_each_cell_crossed(from, to, |(r, c)| {
        if land.is_none() && !water.get(r * n + c).copied().unwrap_or(false) {
            land = Some((r, c));
        }
    });
    land
}

/// The cells a lookahead planner (MCTS, orienteering) credits a straight move with when it scores
/// a plan (`reward_halfwidth_cells`): the cells the move crosses (0, the default), or its swath,
/// the cells within that distance of the segment ([`asv_core::for_each_cell_near`]), since the
/// field model's uncertainty falls around a reading and not only on its cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    halfwidth: f64,
    n: usize,
}

impl Footprint {
    /// The footprint of `halfwidth` cells on an `n` x `n` map.
    pub fn new(halfwidth: f64, n: usize) -> Self {
        Footprint { halfwidth, n }
    }

    /// Calls `visit` on each cell credited to the move from `from` to `to`, each once, in a fixed
    /// order.
    pub fn for_each(&self, from: Cell, to: Cell, visit: impl FnMut(Cell)) {
        if self.halfwidth > 0.0 {
            asv_core::for_each_cell_near(from, to, self.halfwidth, self.n, visit);
        } else {
            asv_core::for_each_cell_crossed(from, to, visit);
        }
    }
}

/// The maps a planner reads: the field model's mean, epistemic and aleatoric variance, row-major.
#[derive(Debug, Clone, Copy)]
pub struct Maps<'a> {
    pub size: usize,
    pub mean: &'a [f32],
    pub epistemic: &'a [f32],
    pub aleatoric: &'a [f32],
}

/// Everything a planner is given at one decision.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest<'a> {
    pub maps: Maps<'a>,
    /// Where the vessel is.
    pub position: Cell,
    /// Cells observed so far, row-major.
    pub observed: &'a [bool],
    /// Navigable cells, row-major: `false` is land, which no move may enter or cross.
    pub water: &'a [bool],
    /// Path length left \[cells\].
    pub budget_left: f64,
    /// Decision steps taken so far in this mission.
    pub step: u32,
}

impl PlanRequest<'_> {
    /// Checks shapes and values: every layer `size^2` long and finite, variances non-negative,
    /// the position on the map, the budget finite and non-negative.
    pub fn validate(&self) -> Result<(), PlanError> {
        let n = self.maps.size;
        if self.position.0 >= n || self.position.1 >= n {
            return Err(PlanError::OutsideMap {
                cell: self.position,
                size: n,
            });
        }
        if !self.budget_left.is_finite() || self.budget_left < 0.0 {
            return Err(PlanError::InvalidBudget(self.budget_left));
        }
        for (layer, len) in [
            ("observed", self.observed.len()),
            ("water", self.water.len()),
        ] {
            if len != n * n {
                return Err(PlanError::LayerSize {
                    layer,
                    found: len,
                    expected: n * n,
                });
            }
        }
        if !self.water[self.position.0 * n + self.position.1] {
            return Err(PlanError::OnLand(self.position));
        }
        for (layer, data, variance) in [
            ("mean", self.maps.mean, false),
            ("epistemic", self.maps.epistemic, true),
            ("aleatoric", self.maps.aleatoric, true),
        ] {
            if data.len() != n * n {
                return Err(PlanError::LayerSize {
                    layer,
                    found: data.len(),
                    expected: n * n,
                });
            }
            if let Some(i) = data
                .iter()
                .position(|v| !v.is_finite() || (variance && *v < 0.0))
            {
                return Err(PlanError::InvalidValue {
                    layer,
                    cell: (i / n, i % n),
                    value: data[i],
                });
            }
        }
        Ok(())
    }

    /// True when some cell is land (an open sea has none, and no move needs checking).
    pub fn has_land(&self) -> bool {
        self.water.iter().any(|w| !w)
    }

    /// True when the straight move from the vessel's cell to `to` stays on water.
    pub fn navigable(&self, to: Cell) -> bool {
        land_on_the_way(self.water, self.maps.size, self.position, to).is_none()
    }

    /// The map the planners maximise ([`UncertaintySource`]).
    pub fn utility(&self, source: UncertaintySource) -> Vec<f32> {
        self.maps
            .epistemic
            .iter()
            .zip(self.maps.aleatoric)
            .map(|(&e, &a)| source.value(e, a))
            .collect()
    }
}

/// A candidate trajectory: the waypoints to visit in order; the loop executes only the first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plan {
    pub waypoints: Vec<Cell>,
}

/// An informative path planner.
pub trait Planner: Send {
    /// The name the `algorithm` parameter selects it by.
    fn name(&self) -> &'static str;

    /// A trajectory from `req.position` within `req.budget_left`. An empty plan means no cell is
    /// within reach (less than one cell of budget left, or land closes every move); otherwise it is
    /// never empty.
    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError>;

    /// Whether the next call, once the vessel has executed this call's first waypoint (it is then
    /// at `position` with `budget_left`) and with the same water mask, reads no map: it hands on
    /// the rest of its current plan. An evaluation may leave that call's maps unestimated (`asv
    /// eval`); its decisions are the same. False unless the planner knows.
    fn follows_next(&self, _position: Cell, _budget_left: f64) -> bool {
        false
    }

    /// Forgets state carried between calls (a new mission, a model or planner swap).
    fn reset(&mut self) {}
}

/// Builds the planner that `params.algorithm` names (a lookahead planner with
/// `search_until_oil` inside [`search_first::SearchFirst`]).
pub fn build(params: &PlannerParams) -> Box<dyn Planner> {
    let lookahead: Box<dyn Planner> = match params.algorithm {
        Algorithm::EpsGreedy => return Box::new(eps_greedy::EpsGreedy::new(params)),
        Algorithm::ValueGreedy => return Box::new(value_greedy::ValueGreedy::new(params)),
        Algorithm::UncertaintyGreedy => {
            return Box::new(uncertainty_greedy::UncertaintyGreedy::new(params));
        }
        Algorithm::Mcts => Box::new(mcts::Mcts::new(params)),
        Algorithm::Orienteering => Box::new(orienteering::Orienteering::new(params)),
    };
    if params.search_until_oil {
        Box::new(search_first::SearchFirst::new(lookahead, params))
    } else {
        lookahead
    }
}
