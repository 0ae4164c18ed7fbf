//! Search first (`search_until_oil`): a lookahead planner (MCTS, orienteering) flies uncertainty
//! greedy's legs until a reading shows oil, then plans ahead for the rest of the mission.
//!
//! Before any reading of oil the field model's map stays near its no-data prior, the same in every
//! scenario, so a plan over it is a fixed search pattern; uncertainty greedy's straight 30-cell
//! legs find a distant spill sooner than the lookahead planners' shorter moves (RESULTS.md, "Where
//! lookahead wins"). Oil is seen when the model's mean at an observed cell exceeds the spill
//! threshold tau ([`asv_core::metrics::SPILL_THRESHOLD`]); once seen, the mission stays with the
//! lookahead planner (a checkpointed mission resumed after a restart sees the same readings).

use crate::{Cell, Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource};
use asv_core::metrics::is_spill;

pub struct SearchFirst {
    inner: Box<dyn Planner>,
    radius_cells: f64,
    source: UncertaintySource,
    /// A reading has shown oil in this mission: the lookahead planner decides.
    oil_seen: bool,
}

impl SearchFirst {
    pub fn new(inner: Box<dyn Planner>, params: &PlannerParams) -> Self {
        SearchFirst {
            inner,
            radius_cells: params.greedy.radius_cells,
            source: params.uncertainty_source,
            oil_seen: false,
        }
    }
}

/// Whether the model's mean shows oil at a cell the vessel has read.
pub fn oil_read(req: &PlanRequest) -> bool {
    req.observed
        .iter()
        .zip(req.maps.mean)
        .any(|(&o, &m)| o && is_spill(m))
}

impl Planner for SearchFirst {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn follows_next(&self, position: Cell, budget_left: f64) -> bool {
        self.oil_seen && self.inner.follows_next(position, budget_left)
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        // A NaN mean is no oil here; the request is validated by whichever planner decides.
        self.oil_seen |= oil_read(req);
        if self.oil_seen {
            self.inner.plan(req)
        } else {
            req.validate()?;
            Ok(crate::uncertainty_greedy::choose(
                req,
                self.radius_cells,
                self.source,
            ))
        }
    }

    fn reset(&mut self) {
        self.oil_seen = false;
        self.inner.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Algorithm, Maps, build};

    const N: usize = 40;

    struct World {
        epistemic: Vec<f32>,
        zeros: Vec<f32>,
        observed: Vec<bool>,
        water: Vec<bool>,
    }

    impl World {
        fn request<'a>(&'a self, mean: &'a [f32]) -> PlanRequest<'a> {
            PlanRequest {
                maps: Maps {
                    size: N,
                    mean,
                    epistemic: &self.epistemic,
                    aleatoric: &self.zeros,
                },
                position: (20, 20),
                observed: &self.observed,
                water: &self.water,
                budget_left: 60.0,
                step: 0,
            }
        }
    }

    #[test]
    fn greedy_until_a_reading_shows_oil_then_the_lookahead_planner_for_good() {
        let mut observed = vec![false; N * N];
        observed[20 * N + 20] = true;
        let world = World {
            epistemic: (0..N * N)
                .map(|i| {
                    let (r, c) = ((i / N) as f32, (i % N) as f32);
                    1e-4 * (1.5 + (r / 5.0).sin() * (c / 3.0).cos())
                })
                .collect(),
            zeros: vec![0.0; N * N],
            observed,
            water: vec![true; N * N],
        };
        // Oil in the model's mean, but not at a cell read: still searching.
        let mut mean = vec![0.0f32; N * N];
        mean[5 * N + 5] = 0.5;
        // The vessel's own cell reads oil (the model's mean above tau there).
        let mut oily = mean.clone();
        oily[20 * N + 20] = 0.06;
        for algorithm in [Algorithm::Mcts, Algorithm::Orienteering] {
            let mut params = PlannerParams {
                algorithm,
                search_until_oil: false,
                ..PlannerParams::default()
            };
            params.mcts.simulations = 100;
            let greedy = crate::uncertainty_greedy::choose(
                &world.request(&mean),
                params.greedy.radius_cells,
                params.uncertainty_source,
            );
            let lookahead = build(&params).plan(&world.request(&mean)).unwrap();
            assert_ne!(
                greedy, lookahead,
                "{algorithm}: the test cannot tell them apart"
            );
            let searching = PlannerParams {
                search_until_oil: true,
                ..params.clone()
            };
            let mut p = build(&searching);
            assert_eq!(p.name(), algorithm.name());
            assert_eq!(
                p.plan(&world.request(&mean)).unwrap(),
                greedy,
                "{algorithm}: before oil"
            );
            assert!(!p.follows_next((0, 0), 10.0));
            assert_eq!(
                p.plan(&world.request(&oily)).unwrap(),
                build(&params).plan(&world.request(&oily)).unwrap(),
                "{algorithm}: after oil"
            );
            // Once seen, for the rest of the mission (the same plans as the lookahead planner
            // with the same history); a new mission searches again.
            let mut same = build(&params);
            same.plan(&world.request(&oily)).unwrap();
            assert_eq!(
                p.plan(&world.request(&mean)).unwrap(),
                same.plan(&world.request(&mean)).unwrap(),
                "{algorithm}: after oil, on a map without it"
            );
            p.reset();
            assert_eq!(
                p.plan(&world.request(&mean)).unwrap(),
                greedy,
                "{algorithm}: after reset"
            );
            // A bad map is refused by name, while searching and while planning ahead.
            for good in [&mean, &oily] {
                let mut bad = good.clone();
                bad[3] = f32::NAN;
                let err = build(&searching).plan(&world.request(&bad)).unwrap_err();
                assert!(err.to_string().contains("mean"), "{algorithm}: {err}");
            }
        }
    }
}
