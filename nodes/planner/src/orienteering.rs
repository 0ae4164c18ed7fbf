//! Receding-horizon orienteering (the paper's second lookahead planner).
//!
//! Candidates: cells of a 2-cell sub-grid outside the 3x3-dilated observed mask, within the
//! horizon (30 cells, or the budget left if less). A plan is an ordered subset of them from the
//! vessel's cell whose Euclidean length fits the horizon; its reward is the uncertainty summed over
//! the cells its segments cross (or with `reward_halfwidth_cells` > 0 their swaths: [`Footprint`]),
//! observed cells zeroed and each cell counted once. Construction:
//! `starts` greedy builds on reward/cost (the first purely greedy, the others choosing at random
//! among the three best ratios), the best kept; then hill climbing with remove, insert and
//! replace (remove + insert at once) moves, taking the first move that improves the reward,
//! restarting after each, until none improves or `max_iterations`. The vessel executes the plan for `actuation_cells` (5) of travel, then the
//! planner plans again; with no candidate left it falls back to the global argmax of uncertainty.

use crate::candidates::{argmax, dilate3, greedy_candidates};
use crate::params::OrienteeringParams;
use crate::{
    Cell, Footprint, Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource,
    distance, land_on_the_way, path_length,
};
use asv_core::rng::SimRng;
use asv_core::{cells_crossed, for_each_cell_crossed};

pub struct Orienteering {
    p: OrienteeringParams,
    source: UncertaintySource,
    /// `reward_halfwidth_cells`: the cells a segment is credited with ([`Footprint`]).
    halfwidth: f64,
    seed: u64,
    rng: SimRng,
    /// The rest of the current plan, and how far the vessel has followed it.
    current: Vec<Cell>,
    followed_cells: f64,
    /// Reward of the last greedy construction and of the plan after hill climbing (for tests).
    last_rewards: (f64, f64),
}

/// Reward bookkeeping over one utility map: the cells of each segment's [`Footprint`], counted
/// once per evaluation via stamps. A segment that enters or crosses land (`water`, where the map
/// has any) is worth minus infinity, so that no construction, insertion or replacement keeps it.
struct Scorer<'a> {
    n: usize,
    footprint: Footprint,
    utility: &'a [f32],
    water: Option<&'a [bool]>,
    stamps: Vec<u32>,
    stamp: u32,
}

impl Scorer<'_> {
    fn begin(&mut self) {
        self.stamp += 1;
    }

    /// Whether the segment from `a` to `b` stays on water.
    fn afloat(&self, a: Cell, b: Cell) -> bool {
        let Some(water) = self.water else {
            return true;
        };
        let mut afloat = true;
        for_each_cell_crossed(a, b, |(r, c)| afloat &= water[r * self.n + c]);
        afloat
    }

    /// Utility of the cells of the segment from `a` to `b` not yet counted since `begin` (without
    /// counting them).
    fn peek(&self, a: Cell, b: Cell) -> f64 {
        if !self.afloat(a, b) {
            return f64::NEG_INFINITY;
        }
        let mut sum = 0.0;
        self.footprint.for_each(a, b, |(r, c)| {
            let i = r * self.n + c;
            if self.stamps[i] != self.stamp {
                sum += f64::from(self.utility[i]);
            }
        });
        sum
    }

    /// Counts the cells of the segment from `a` to `b`; returns the utility they added.
    fn take(&mut self, a: Cell, b: Cell) -> f64 {
        if !self.afloat(a, b) {
            return f64::NEG_INFINITY;
        }
        let mut sum = 0.0;
        let (n, stamp) = (self.n, self.stamp);
        let (stamps, utility) = (&mut self.stamps, self.utility);
        self.footprint.for_each(a, b, |(r, c)| {
            let i = r * n + c;
            if stamps[i] != stamp {
                stamps[i] = stamp;
                sum += f64::from(utility[i]);
            }
        });
        sum
    }

    fn path_reward(&mut self, start: Cell, path: &[Cell]) -> f64 {
        self.begin();
        let mut at = start;
        let mut total = 0.0;
        for &w in path {
            total += self.take(at, w);
            at = w;
        }
        total
    }
}

impl Orienteering {
    pub fn new(params: &PlannerParams) -> Self {
        Orienteering {
            p: params.orienteering.clone(),
            source: params.uncertainty_source,
            halfwidth: params.reward_halfwidth_cells,
            seed: params.seed,
            rng: SimRng::new(params.seed),
            current: Vec::new(),
            followed_cells: 0.0,
            last_rewards: (0.0, 0.0),
        }
    }

    /// (reward of the best greedy construction, reward after hill climbing) of the last new plan.
    pub fn last_rewards(&self) -> (f64, f64) {
        self.last_rewards
    }

    fn construct(
        &mut self,
        scorer: &mut Scorer,
        start: Cell,
        candidates: &[Cell],
        horizon: f64,
        randomised: bool,
    ) -> Vec<Cell> {
        scorer.begin();
        let mut path = Vec::new();
        let mut used = vec![false; candidates.len()];
        let (mut at, mut cost) = (start, 0.0);
        loop {
            // The three best reward/cost ratios of the feasible candidates.
            let mut top: [(f64, usize); 3] = [(f64::NEG_INFINITY, usize::MAX); 3];
            for (k, &cand) in candidates.iter().enumerate() {
                let d = distance(at, cand);
                if used[k] || d <= 0.0 || cost + d > horizon + 1e-9 {
                    continue;
                }
                let ratio = scorer.peek(at, cand) / d;
                if ratio > top[2].0 {
                    top[2] = (ratio, k);
                    top.sort_by(|a, b| b.0.total_cmp(&a.0));
                }
            }
            let feasible = top.iter().filter(|t| t.1 != usize::MAX).count();
            if feasible == 0 || (top[0].0 <= 0.0 && !path.is_empty()) {
                break;
            }
            let pick = if randomised {
                let positive = top[..feasible].iter().filter(|t| t.0 > 0.0).count().max(1);
                top[((self.rng.uniform() * positive as f64) as usize).min(positive - 1)].1
            } else {
                top[0].1
            };
            let cand = candidates[pick];
            used[pick] = true;
            scorer.take(at, cand);
            cost += distance(at, cand);
            path.push(cand);
            at = cand;
        }
        path
    }

    fn improve(
        &self,
        scorer: &mut Scorer,
        start: Cell,
        candidates: &[Cell],
        horizon: f64,
        mut path: Vec<Cell>,
    ) -> Vec<Cell> {
        let mut reward = scorer.path_reward(start, &path);
        let mut in_path: Vec<bool> = candidates.iter().map(|c| path.contains(c)).collect();
        let mut iterations = 0;
        'search: while iterations < self.p.max_iterations {
            iterations += 1;
            // Remove an interior waypoint if that raises the reward.
            for i in 0..path.len().saturating_sub(1) {
                let mut trial = path.clone();
                trial.remove(i);
                let r = scorer.path_reward(start, &trial);
                if r > reward + 1e-12 {
                    if let Some(k) = candidates.iter().position(|&c| c == path[i]) {
                        in_path[k] = false;
                    }
                    path = trial;
                    reward = r;
                    continue 'search;
                }
            }
            // Insert a candidate where it raises the reward within the horizon.
            let cost = path_length(start, &path);
            for (k, &cand) in candidates.iter().enumerate() {
                if in_path[k] {
                    continue;
                }
                for i in 0..=path.len() {
                    let before = if i == 0 { start } else { path[i - 1] };
                    let extra = match path.get(i) {
                        Some(&after) => {
                            distance(before, cand) + distance(cand, after) - distance(before, after)
                        }
                        None => distance(before, cand),
                    };
                    if cand == before || cost + extra > horizon + 1e-9 {
                        continue;
                    }
                    let mut trial = path.clone();
                    trial.insert(i, cand);
                    let r = scorer.path_reward(start, &trial);
                    if r > reward + 1e-12 {
                        in_path[k] = true;
                        path = trial;
                        reward = r;
                        continue 'search;
                    }
                }
            }
            // Replace a waypoint by a candidate (a remove and an insert in one move): once the
            // construction has filled the horizon, a removal alone rarely raises the reward and an
            // insertion rarely fits, so this is the move that still finds improvements.
            for i in 0..path.len() {
                let before = if i == 0 { start } else { path[i - 1] };
                let after = path.get(i + 1).copied();
                let old = distance(before, path[i]) + after.map_or(0.0, |a| distance(path[i], a));
                for (k, &cand) in candidates.iter().enumerate() {
                    if in_path[k] || cand == before || Some(cand) == after {
                        continue;
                    }
                    let new = distance(before, cand) + after.map_or(0.0, |a| distance(cand, a));
                    if cost - old + new > horizon + 1e-9 {
                        continue;
                    }
                    let mut trial = path.clone();
                    trial[i] = cand;
                    let r = scorer.path_reward(start, &trial);
                    if r > reward + 1e-12 {
                        if let Some(j) = candidates.iter().position(|&c| c == path[i]) {
                            in_path[j] = false;
                        }
                        in_path[k] = true;
                        path = trial;
                        reward = r;
                        continue 'search;
                    }
                }
            }
            break;
        }
        path
    }

    fn new_plan(&mut self, req: &PlanRequest) -> Vec<Cell> {
        let n = req.maps.size;
        let mut utility = req.utility(self.source);
        for (u, &o) in utility.iter_mut().zip(req.observed) {
            if o {
                *u = 0.0;
            }
        }
        let horizon = self.p.horizon_cells.min(req.budget_left);
        let near = dilate3(req.observed, n);
        let step = self.p.subgrid_step_cells as usize;
        let candidates: Vec<Cell> = (0..n)
            .step_by(step)
            .flat_map(|r| (0..n).step_by(step).map(move |c| (r, c)))
            .filter(|&(r, c)| {
                let d = distance(req.position, (r, c));
                !near[r * n + c] && req.water[r * n + c] && d > 0.0 && d <= horizon + 1e-9
            })
            .collect();
        let mut scorer = Scorer {
            n,
            footprint: Footprint::new(self.halfwidth, n),
            utility: &utility,
            water: req.has_land().then_some(req.water),
            stamps: vec![0; n * n],
            stamp: 0,
        };
        let mut best: Option<(f64, Vec<Cell>)> = None;
        for start in 0..self.p.starts {
            let path = self.construct(&mut scorer, req.position, &candidates, horizon, start > 0);
            let reward = scorer.path_reward(req.position, &path);
            if best.as_ref().is_none_or(|(br, _)| reward > *br) {
                best = Some((reward, path));
            }
        }
        let (greedy_reward, path) = best.unwrap_or_default();
        let path = self.improve(&mut scorer, req.position, &candidates, horizon, path);
        let final_reward = scorer.path_reward(req.position, &path);
        self.last_rewards = (greedy_reward, final_reward);
        if path.is_empty() || final_reward <= 0.0 {
            // Nothing worth collecting within the horizon: the global argmax of uncertainty.
            let fallback = greedy_candidates(req, req.budget_left);
            return argmax(&fallback, req.position, |(r, c)| utility[r * n + c])
                .into_iter()
                .collect();
        }
        path
    }

    /// The plan with a waypoint inserted where the vessel has travelled `actuation_cells` along it
    /// (on a cell the segment crosses), so that executing the first waypoint follows the plan for
    /// the actuation horizon at most.
    fn split_at_actuation(&self, req: &PlanRequest, mut path: Vec<Cell>, left: f64) -> Vec<Cell> {
        let (start, budget) = (req.position, req.budget_left);
        let Some(&first) = path.first() else {
            return path;
        };
        if distance(start, first) <= left + 1e-9 {
            return path;
        }
        let crossed = cells_crossed(start, first);
        // The last crossed cell within the allowance; if even the first is beyond it (less than
        // a diagonal step left), the first one, so the overshoot stays under sqrt 2.
        let cut = crossed
            .iter()
            .copied()
            .take_while(|&c| distance(start, c) <= left + 1e-9)
            .last()
            .or(crossed.first().copied());
        if let Some(cut) = cut.filter(|&c| c != first) {
            // The detour through a cell centre must still fit the budget and stay on water.
            let longer = distance(start, cut) + distance(cut, first) - distance(start, first);
            let afloat = req.navigable(cut)
                && land_on_the_way(req.water, req.maps.size, cut, first).is_none();
            if path_length(start, &path) + longer <= budget + 1e-9 && afloat {
                path.insert(0, cut);
            }
        }
        path
    }
}

impl Orienteering {
    /// Whether `rest`, the plan still ahead from `position`, is followed instead of replanned:
    /// less than the actuation horizon followed so far, and it fits the budget left.
    fn keeps(&self, rest: &[Cell], position: Cell, budget_left: f64) -> bool {
        !rest.is_empty()
            && self.followed_cells < self.p.actuation_cells - 1e-9
            && path_length(position, rest) <= budget_left + 1e-9
    }
}

impl Planner for Orienteering {
    fn name(&self) -> &'static str {
        "orienteering"
    }

    fn follows_next(&self, position: Cell, budget_left: f64) -> bool {
        budget_left >= 1.0
            && self.current.first() == Some(&position)
            && self.keeps(&self.current[1..], position, budget_left)
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        req.validate()?;
        if req.budget_left < 1.0 {
            self.current.clear();
            return Ok(Plan::default());
        }
        // The vessel executed the first waypoint returned last time (its length is already in
        // `followed_cells`): drop it. Anywhere else, the old plan no longer applies.
        if self.current.first() == Some(&req.position) {
            self.current.remove(0);
        } else {
            self.current.clear();
        }
        if !self.keeps(&self.current, req.position, req.budget_left) {
            self.current = self.new_plan(req);
            self.followed_cells = 0.0;
        }
        let left = (self.p.actuation_cells - self.followed_cells).max(1.0);
        let current = std::mem::take(&mut self.current);
        self.current = self.split_at_actuation(req, current, left);
        if let Some(&first) = self.current.first() {
            self.followed_cells += distance(req.position, first);
        }
        Ok(Plan {
            waypoints: self.current.clone(),
        })
    }

    fn reset(&mut self) {
        self.current.clear();
        self.followed_cells = 0.0;
        self.rng = SimRng::new(self.seed);
    }
}
