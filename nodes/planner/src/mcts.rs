//! Monte Carlo Tree Search with uncertainty-adaptive branching (the paper's MCTS).
//!
//! Information map: the uncertainty with the 3x3-dilated observed cells zeroed, min-max
//! normalised. A node is a vessel position reached by a path of moves; its actions are the 8
//! compass moves of length r(x), the adaptive radius of the paper's equation (the previous position
//! excluded, within map and budget). The reward of a move is the information of the cells it newly
//! visits on that path. Selection is UCT (c = 1.414) on the discounted return (gamma = 0.8)
//! normalised among siblings, expansion adds all children of a node at its first visit, the rollout
//! follows the uncertainty-greedy heuristic (the neighbour move of highest reward) until the budget is
//! spent or gamma^depth falls below `rollout_cutoff`; the plan follows the most visited children.
//! The tree lives in one arena reused across calls; after the executed move it is re-rooted on that
//! child unless the information map changed by more than `rebuild_threshold` on average. The
//! authors' code's rules are options: the radius read off the information map (so the vessel's
//! own, observed cell always steps at r_max), random rollouts, the final choice by mean value, their
//! linear radius rule, UCT on raw mean values, and their simulated sensor that reads a disc of one
//! cell around each crossed cell.
//! Visited cells are tracked with per-simulation stamps, so a simulation
//! allocates nothing. With `actuation_cells` > 0 the vessel follows a plan that far before the
//! next search (as orienteering does), instead of searching after every move. With `actions:
//! legs` a node's actions are instead straight legs to the most efficient cells of a sub-grid
//! within reach (information newly crossed per cell of travel), discounted by `leg_discount` per
//! `radius_max_cells` of travel, and rollouts take the most efficient leg (or a random one). With
//! `reward_halfwidth_cells` > 0 a move gains and marks its swath, the cells within that distance
//! of it ([`Footprint`]), instead of the cells it crosses.

use crate::candidates::dilate3;
use crate::params::{
    Actions, FinalChoice, MAX_LEGS, MctsParams, RadiusFrom, RadiusScale, RebuildOn, Rollout,
    UctValues, VisitMarks,
};
use crate::{
    Cell, Footprint, Plan, PlanError, PlanRequest, Planner, PlannerParams, UncertaintySource,
};
use asv_core::for_each_cell_crossed;
use asv_core::rng::SimRng;

const NONE: u32 = u32::MAX;
/// Rollout goals: the uncertainty-greedy radius \[cells\], and the coarse grid they are kept on.
const GOAL_RADIUS: usize = 30;
const GOAL_STRIDE: usize = 4;
/// Weight of one cell of progress towards the goal against one unit of information.
const GOAL_PULL: f64 = 0.05;
const DIRECTIONS: [(i32, i32); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

/// For the cells `(r, c)` of the coarse grid (`r`, `c` multiples of `stride`, row-major), the
/// index of the largest value of the `n x n` map `v` within Euclidean distance `reach` (cells),
/// the first in row-major order among equal values (`v` holds no NaN: the maps are validated and
/// the information map is normalised to [0, 1]). Each row of the disk is one range-maximum
/// query on a sparse table of leftmost maxima per map row, instead of a scan of the disk's
/// 2,800 cells (at reach 30): the same result, tested against that scan.
fn disk_argmax(v: &[f32], n: usize, stride: usize, reach: usize) -> Vec<u32> {
    if n == 0 {
        return Vec::new();
    }
    // table[k][r * n + c]: column of the leftmost maximum of row r over [c, c + 2^k).
    let mut table: Vec<Vec<u32>> = vec![(0..n * n).map(|i| (i % n) as u32).collect()];
    let mut span = 1;
    while 2 * span <= n {
        let prev = &table[table.len() - 1];
        let mut next = prev.clone();
        for r in 0..n {
            let row = &v[r * n..(r + 1) * n];
            for c in 0..=n - 2 * span {
                let (a, b) = (prev[r * n + c], prev[r * n + c + span]);
                next[r * n + c] = if row[b as usize] > row[a as usize] {
                    b
                } else {
                    a
                };
            }
        }
        table.push(next);
        span *= 2;
    }
    // The leftmost maximum of row r over columns [lo, hi].
    let query = |r: usize, lo: usize, hi: usize| -> usize {
        let k = (usize::BITS - 1 - (hi - lo + 1).leading_zeros()) as usize;
        let (a, b) = (
            table[k][r * n + lo] as usize,
            table[k][r * n + hi + 1 - (1 << k)] as usize,
        );
        let row = &v[r * n..(r + 1) * n];
        if row[b] > row[a] { b } else { a }
    };
    let cols = n.div_ceil(stride);
    let mut goals = Vec::with_capacity(cols * cols);
    for gr in 0..cols {
        for gc in 0..cols {
            let (r0, c0) = (gr * stride, gc * stride);
            let mut best = (f32::NEG_INFINITY, (r0 * n + c0) as u32);
            for r in r0.saturating_sub(reach)..(r0 + reach + 1).min(n) {
                let left = reach * reach - r.abs_diff(r0).pow(2);
                // The widest column offset w with w^2 <= left.
                let mut w = (left as f64).sqrt() as usize;
                while (w + 1) * (w + 1) <= left {
                    w += 1;
                }
                while w * w > left {
                    w -= 1;
                }
                let (lo, hi) = (c0.saturating_sub(w), (c0 + w).min(n - 1));
                let c = query(r, lo, hi);
                let i = r * n + c;
                if v[i] > best.0 {
                    best = (v[i], i as u32);
                }
            }
            goals.push(best.1);
        }
    }
    goals
}

/// The most cells one compass move's disc gain can take (`radius_max_cells` <= 50 crossed cells,
/// each with its 4 neighbours).
const DISC_TAKEN_MAX: usize = 5 * 51;

/// The cells within 1 cell of (r, c) on an `n x n` map (itself, then its 4 neighbours: up, left,
/// right, down), as indices.
fn for_each_in_disc(r: usize, c: usize, n: usize, mut visit: impl FnMut(u32)) {
    visit((r * n + c) as u32);
    if r > 0 {
        visit(((r - 1) * n + c) as u32);
    }
    if c > 0 {
        visit((r * n + c - 1) as u32);
    }
    if c + 1 < n {
        visit((r * n + c + 1) as u32);
    }
    if r + 1 < n {
        visit(((r + 1) * n + c) as u32);
    }
}

/// The authors' linear radius rule at `ratio` in [0, 1] (the normalised sigma): `rmin` above
/// 0.8, else `rmax - round((rmax - rmin) * ratio)` with Python's rounding of halves to even.
fn linear_radius(ratio: f64, rmin: f64, rmax: f64) -> f64 {
    if ratio > 0.8 {
        rmin
    } else {
        rmax - ((rmax - rmin) * ratio).round_ties_even()
    }
}

/// The budget left at a node and the most whole steps it allows straight and diagonally (computed
/// once for the node's eight moves).
struct Budget {
    left: f64,
    steps: [i32; 2],
}

impl Budget {
    fn new(left: f64) -> Self {
        // (`as i32` truncates, which is the floor here: a negative quotient, from a budget of
        // -1e-9 at worst, gives 0 or -1, both refused as steps; `floor` is a libm call on the
        // baseline x86-64 target, and with it and a division per move this ran a fifth of all
        // planning time.)
        let steps = |unit: f64| (left / unit + 1e-9) as i32;
        Budget {
            left,
            steps: [steps(1.0), steps(std::f64::consts::SQRT_2)],
        }
    }
}

#[derive(Debug, Clone)]
struct Node {
    /// Cell index (row * n + col).
    cell: u32,
    parent: u32,
    first_child: u32,
    children: u8,
    expanded: bool,
    visits: u32,
    /// Sum over visits of the discounted return after arriving here.
    value_sum: f64,
    /// Information of the cells the move into this node newly visits.
    reward: f32,
    /// Budget left after arriving \[cells\].
    budget_left: f64,
    /// The discount on the value after this node, as its parent sees it: gamma per move, or with
    /// legs `leg_discount` per `radius_max_cells` of the leg into it.
    step_discount: f64,
}

/// A node's legs (`actions: legs`): (information gained, target, length), best first.
type Legs = ([(f32, u32, f64); MAX_LEGS], usize);

/// The most cells the leg tables of one call list (64 MB); past it, a cell's legs are scanned
/// (a reach of 200 cells on a 1-cell sub-grid would list about a million per cell).
const LEG_CELLS_MAX: usize = 1 << 24;

/// One leg from a cell as the call's maps allow it whatever a simulation has visited: its end,
/// its length, the most it can score (the information of every cell of its [`Footprint`], per
/// cell of length: a simulation's visits only take from it), and where those cells are listed
/// in `leg_cells` (in the footprint's order).
#[derive(Debug, Clone, Copy)]
struct LegBound {
    target: u32,
    length: f64,
    bound: f64,
    cells: (u32, u32),
}

/// The MCTS planner and its tree, kept between calls for reuse.
pub struct Mcts {
    p: MctsParams,
    source: UncertaintySource,
    /// `reward_halfwidth_cells`: the cells a move gains and marks (with `visit_marks: track`).
    halfwidth: f64,
    footprint: Footprint,
    seed: u64,
    rng: SimRng,
    n: usize,
    nodes: Vec<Node>,
    root: u32,
    /// The cell the last plan asked the vessel to move to (where the next call's root should be).
    expected_next: Option<Cell>,
    info: Vec<f32>,
    /// The map the rebuild test compares (`rebuild_on`) of this call, and of the call that
    /// built the tree.
    compared: Vec<f32>,
    last_compared: Vec<f32>,
    /// Cell the vessel came from into the root (excluded from the root's moves).
    root_prev: u32,
    /// Rollout goal per coarse cell.
    goals: Vec<u32>,
    radius: Vec<u8>,
    /// Navigable cells of this call, and whether any is land (no move needs checking if not).
    water: Vec<bool>,
    has_land: bool,
    /// The water mask differs from the last call's (a tree built on the old one is not reused).
    water_changed: bool,
    stamps: Vec<u32>,
    stamp: u32,
    path: Vec<u32>,
    /// (row, col) of every cell index (a lookup instead of two divisions in the hot loops).
    row_col: Vec<[u32; 2]>,
    /// With `actions: legs`: each cell's legs of this call, highest bound first, made when the
    /// cell's legs are first asked for (`leg_at[cell]`: their range in `leg_bounds`, or none),
    /// so that a query scores only the legs that can still be among the best ([`Mcts::legs`]).
    leg_at: Vec<(u32, u32)>,
    leg_bounds: Vec<LegBound>,
    leg_cells: Vec<u32>,
    /// The information map is finite everywhere (else the legs are scanned: no bound holds).
    info_finite: bool,
    /// Whether the last call reused the previous tree (for tests and logs).
    reused: bool,
    /// Where the vessel was at the last call (the cell it comes from if it executed that plan).
    last_position: Option<Cell>,
    /// With `actuation_cells` > 0: the rest of the last search's plan, and how far the vessel
    /// has followed it.
    current: Vec<Cell>,
    followed_cells: f64,
    /// Whether the last call followed the last plan instead of searching (for tests and logs).
    followed: bool,
}

impl Mcts {
    pub fn new(params: &PlannerParams) -> Self {
        Mcts {
            p: params.mcts.clone(),
            source: params.uncertainty_source,
            halfwidth: params.reward_halfwidth_cells,
            footprint: Footprint::new(params.reward_halfwidth_cells, 0),
            seed: params.seed,
            rng: SimRng::new(params.seed),
            n: 0,
            nodes: Vec::new(),
            root: NONE,
            expected_next: None,
            info: Vec::new(),
            compared: Vec::new(),
            last_compared: Vec::new(),
            root_prev: NONE,
            goals: Vec::new(),
            radius: Vec::new(),
            water: Vec::new(),
            has_land: false,
            water_changed: true,
            stamps: Vec::new(),
            stamp: 0,
            path: Vec::new(),
            row_col: Vec::new(),
            leg_at: Vec::new(),
            leg_bounds: Vec::new(),
            leg_cells: Vec::new(),
            info_finite: false,
            reused: false,
            last_position: None,
            current: Vec::new(),
            followed_cells: 0.0,
            followed: false,
        }
    }

    /// True when the last call re-rooted the previous tree instead of building a new one.
    pub fn reused_tree(&self) -> bool {
        self.reused
    }

    /// True when the last call followed the previous plan (`actuation_cells`) without searching.
    pub fn followed_plan(&self) -> bool {
        self.followed
    }

    /// The rest of the last plan, if the vessel executed its first waypoint and has followed it
    /// for less than `actuation_cells`, it fits the budget and the water mask is unchanged.
    fn follow(&mut self, req: &PlanRequest) -> Option<Vec<Cell>> {
        if self.p.actuation_cells <= 0.0 {
            return None;
        }
        if self.current.first() == Some(&req.position) && self.expected_next == Some(req.position) {
            self.current.remove(0);
        } else {
            self.current.clear();
        }
        if !self.keeps(&self.current, req.position, req.budget_left)
            || self.water.as_slice() != req.water
        {
            return None;
        }
        self.followed_cells += crate::distance(req.position, self.current[0]);
        Some(self.current.clone())
    }

    /// Whether `rest`, the plan still ahead from `position`, is followed instead of searched
    /// again: actuation on, less than its horizon followed so far, and it fits the budget left.
    fn keeps(&self, rest: &[Cell], position: Cell, budget_left: f64) -> bool {
        self.p.actuation_cells > 0.0
            && !rest.is_empty()
            && self.followed_cells < self.p.actuation_cells - 1e-9
            && crate::path_length(position, rest) <= budget_left + 1e-9
    }

    /// Visits of the last call's root: the simulations run through it, this call's and (a
    /// reused tree) earlier ones' (for tests and logs).
    pub fn root_visits(&self) -> u32 {
        self.nodes.get(self.root as usize).map_or(0, |n| n.visits)
    }

    /// Nodes in the arena (for tests and benchmarks).
    pub fn tree_size(&self) -> usize {
        self.nodes.len()
    }

    fn cell(&self, index: u32) -> Cell {
        let [r, c] = self.row_col[index as usize];
        (r as usize, c as usize)
    }

    /// Information map and adaptive radii for this call.
    fn prepare_maps(&mut self, req: &PlanRequest) {
        let n = req.maps.size;
        let utility = req.utility(self.source);
        let near = dilate3(req.observed, n);
        self.has_land = req.has_land();
        self.water_changed = self.water.as_slice() != req.water;
        if self.water_changed {
            self.water = req.water.to_vec();
        }
        // Land holds no information to collect (a model's uncertainty there is no target).
        let mut info: Vec<f32> = utility
            .iter()
            .zip(&near)
            .zip(req.water)
            .map(|((&u, &o), &w)| if o || !w { 0.0 } else { u })
            .collect();
        let (lo, hi) = info
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        if hi > lo {
            info.iter_mut().for_each(|v| *v = (*v - lo) / (hi - lo));
        } else {
            info.iter_mut().for_each(|v| *v = 0.0);
        }
        // sigma: the std behind the utility (epistemic variance -> its square root), or the
        // information map itself (the authors' code: zero at and next to observed cells). Only
        // compass moves have a radius.
        let sigma: Vec<f64> = match (self.p.actions, self.p.radius_from) {
            (Actions::Legs, _) => Vec::new(),
            (Actions::Compass, RadiusFrom::Uncertainty) => {
                utility.iter().map(|&u| self.source.std_of(u)).collect()
            }
            (Actions::Compass, RadiusFrom::InformationMap) => {
                info.iter().map(|&v| f64::from(v)).collect()
            }
        };
        self.compared = match self.p.rebuild_on {
            RebuildOn::InformationMap => info.clone(),
            RebuildOn::Uncertainty => utility,
        };
        self.info_finite = info.iter().all(|v| v.is_finite());
        self.info = info;
        self.leg_at.clear();
        self.leg_at.resize(n * n, (NONE, 0));
        self.leg_bounds.clear();
        self.leg_cells.clear();
        let (rmin, rmax) = (self.p.radius_min_cells, self.p.radius_max_cells);
        let radius_of = |r: f64| r.clamp(rmin, rmax).round().max(1.0) as u8;
        // The paper's equation, sigma divided by `scale`.
        let paper = |scale: f64| -> Vec<u8> {
            let eps = self.p.radius_epsilon;
            sigma
                .iter()
                .map(|&s| radius_of((rmax - rmin) / (s / scale + eps) + rmin))
                .collect()
        };
        self.radius = match self.p.radius_scale {
            RadiusScale::Absolute => paper(1.0),
            RadiusScale::MapMean => {
                let mean = sigma.iter().sum::<f64>() / sigma.len().max(1) as f64;
                paper(if mean > 0.0 { mean } else { 1.0 })
            }
            RadiusScale::Linear => {
                let (lo, hi) = sigma
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                        (l.min(v), h.max(v))
                    });
                let range = if hi > lo { hi - lo } else { 1.0 };
                sigma
                    .iter()
                    .map(|&s| radius_of(linear_radius((s - lo) / range, rmin, rmax)))
                    .collect()
            }
        };
    }

    /// Mean absolute change of the compared map since the tree was built (the authors' test, by
    /// default on the normalised map their threshold is meant for: on a raw epistemic variance of
    /// about 1e-4 the threshold 1e-4 would hardly ever rebuild).
    fn mean_abs_change(&self) -> f64 {
        if self.last_compared.len() != self.compared.len() {
            return f64::INFINITY;
        }
        let total: f64 = self
            .compared
            .iter()
            .zip(&self.last_compared)
            .map(|(a, b)| f64::from((a - b).abs()))
            .sum();
        total / self.compared.len().max(1) as f64
    }

    fn next_stamp(&mut self) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.stamps.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
    }

    /// The move from `at` in direction `d` with the step radius at `at`: target and length, if it
    /// stays on the map, avoids `prev` and fits the budget. Towards land it stops at the last water
    /// cell before the shore (a compass move crosses exactly the cells `at + k d`).
    fn action(&self, at: u32, prev: u32, d: (i32, i32), budget: &Budget) -> Option<(u32, f64)> {
        let n = self.n as i32;
        let [r, c] = self.row_col[at as usize].map(|v| v as i32);
        // The adaptive radius, shortened where the budget left is less (diagonals cost sqrt 2).
        let diagonal = d.0 != 0 && d.1 != 0;
        let unit = if diagonal {
            std::f64::consts::SQRT_2
        } else {
            1.0
        };
        let mut s = i32::from(self.radius[at as usize]).min(budget.steps[usize::from(diagonal)]);
        if s < 1 {
            return None;
        }
        let (tr, tc) = (r + d.0 * s, c + d.1 * s);
        if tr < 0 || tc < 0 || tr >= n || tc >= n {
            return None;
        }
        if self.has_land {
            // Every cell of the move is on the map (its end is); stop before the first land cell.
            let afloat = |k: i32| self.water[((r + d.0 * k) * n + c + d.1 * k) as usize];
            s = (1..=s).take_while(|&k| afloat(k)).last().unwrap_or(0);
            if s < 1 {
                return None;
            }
        }
        let (tr, tc) = (r + d.0 * s, c + d.1 * s);
        let target = (tr * n + tc) as u32;
        if target == prev {
            return None;
        }
        let length = f64::from(s) * unit;
        (length <= budget.left + 1e-9).then_some((target, length))
    }

    /// The cell a node was entered from (for the root: where the vessel came from, if known).
    fn prev_of(&self, node: &Node) -> u32 {
        if node.parent == NONE || node.parent as usize >= self.nodes.len() {
            self.root_prev
        } else {
            self.nodes[node.parent as usize].cell
        }
    }

    /// Information of the cells of the move from `from` to `to` ([`Footprint`]) not yet visited
    /// in this simulation (with `visit_marks: disc`, of the discs around the crossed cells).
    fn gain(&self, from: u32, to: u32) -> f32 {
        if self.p.visit_marks == VisitMarks::Disc {
            return self.disc_gain(from, to);
        }
        let mut sum = 0.0;
        let n = self.n;
        self.footprint
            .for_each(self.cell(from), self.cell(to), |(r, c)| {
                let i = r * n + c;
                if self.stamps[i] != self.stamp {
                    sum += self.info[i];
                }
            });
        sum
    }

    /// [`Mcts::gain`] of `visit_marks: disc`: each crossed cell not yet visited (in this
    /// simulation or by an earlier cell of this move) gains the unvisited cells of its disc,
    /// each once, in the order [`Mcts::visit`] marks them.
    fn disc_gain(&self, from: u32, to: u32) -> f32 {
        let n = self.n;
        // The cells this move has gained so far: a compass move crosses at most 50 cells
        // (`radius_max_cells`), each adding at most 5.
        let mut taken = [0u32; DISC_TAKEN_MAX];
        let mut count = 0;
        let mut sum = 0.0;
        for_each_cell_crossed(self.cell(from), self.cell(to), |(r, c)| {
            let here = (r * n + c) as u32;
            let seen =
                |i: u32, taken: &[u32]| self.stamps[i as usize] == self.stamp || taken.contains(&i);
            if seen(here, &taken[..count]) {
                return;
            }
            for_each_in_disc(r, c, n, |i| {
                if !seen(i, &taken[..count]) && count < DISC_TAKEN_MAX {
                    sum += self.info[i as usize];
                    taken[count] = i;
                    count += 1;
                }
            });
        });
        sum
    }

    /// `leg_discount` per `radius_max_cells` of a leg's length.
    fn leg_discount(&self, length: f64) -> f64 {
        libm::pow(self.p.leg_discount, length / self.p.radius_max_cells)
    }

    /// The legs from `at` (`actions: legs`): to the cells of the `leg_grid_cells` sub-grid within
    /// `leg_reach_cells` and the budget left that still hold information, over water only, not
    /// back to `prev`; the `leg_candidates` with the most information newly crossed per cell of
    /// length (ties: the first in row-major order), best first. The same legs as
    /// [`Mcts::legs_scan`], which scores every leg: this one takes them from the cell's table,
    /// highest bound first, and stops where no bound left can beat the last leg kept. Only the
    /// first `keep` (at most `leg_candidates`) are made: a greedy rollout needs the best alone.
    fn legs(&mut self, at: u32, prev: u32, budget_left: f64, keep: usize) -> Legs {
        let keep = keep.min(self.p.leg_candidates as usize).min(MAX_LEGS);
        let untabled = self.leg_at[at as usize].0 == NONE;
        if !self.info_finite || (untabled && self.leg_cells.len() >= LEG_CELLS_MAX) {
            let (mut legs, k) = self.legs_scan(at, prev, budget_left);
            legs[keep..].fill((0.0, 0, 0.0));
            return (legs, k.min(keep));
        }
        let mut best: Legs = ([(0.0, 0, 0.0); MAX_LEGS], 0);
        let reach = self.p.leg_reach_cells.min(budget_left + 1e-9);
        if reach < 1.0 || keep == 0 {
            return best;
        }
        let (lo, hi) = self.leg_table(at);
        let mut scores = [f64::NEG_INFINITY; MAX_LEGS];
        for k in lo..hi {
            let LegBound {
                target,
                length,
                bound,
                cells: (from, count),
            } = self.leg_bounds[k];
            if best.1 == keep && bound < scores[keep - 1] {
                break;
            }
            if length > reach || target == prev {
                continue;
            }
            // [`Mcts::gain`] over the listed cells: the same sum in the same order.
            let mut gain = 0.0f32;
            for &i in &self.leg_cells[from as usize..(from + count) as usize] {
                if self.stamps[i as usize] != self.stamp {
                    gain += self.info[i as usize];
                }
            }
            let score = f64::from(gain) / length;
            // Kept in the scan's order: the highest score first, then the first in row-major order.
            let before = |scores: &[f64], best: &Legs, j: usize| {
                score > scores[j] || (score == scores[j] && target < best.0[j].1)
            };
            if gain <= 0.0 || (best.1 == keep && !before(&scores, &best, keep - 1)) {
                continue;
            }
            let mut j = best.1.min(keep - 1);
            while j > 0 && before(&scores, &best, j - 1) {
                scores[j] = scores[j - 1];
                best.0[j] = best.0[j - 1];
                j -= 1;
            }
            scores[j] = score;
            best.0[j] = (gain, target, length);
            best.1 = (best.1 + 1).min(keep);
        }
        best
    }

    /// The range in `leg_bounds` of the legs from `at` of this call (made on first use): every
    /// sub-grid cell within `leg_reach_cells` that holds information, over water, with a
    /// positive bound, highest bound first.
    fn leg_table(&mut self, at: u32) -> (usize, usize) {
        let (start, count) = self.leg_at[at as usize];
        if start != NONE {
            return (start as usize, (start + count) as usize);
        }
        let first = self.leg_bounds.len();
        let (n, from) = (self.n, self.cell(at));
        let ends: Vec<(u32, Cell, f64)> = self.leg_ends(at, self.p.leg_reach_cells).collect();
        for (target, end, length) in ends {
            // A sum of nonnegative terms in the order the gain adds them: the gain, a sum of
            // some of them, can only be smaller (rounding is monotone).
            let (mut all, afloat) = (0.0f32, self.afloat(from, end));
            let listed = self.leg_cells.len();
            self.footprint.for_each(from, end, |(r, c)| {
                let i = r * n + c;
                all += self.info[i].max(0.0);
                self.leg_cells.push(i as u32);
            });
            if afloat && all > 0.0 {
                self.leg_bounds.push(LegBound {
                    target,
                    length,
                    bound: f64::from(all) / length,
                    cells: (listed as u32, (self.leg_cells.len() - listed) as u32),
                });
            } else {
                self.leg_cells.truncate(listed);
            }
        }
        self.leg_bounds[first..].sort_by(|a, b| b.bound.total_cmp(&a.bound));
        let count = self.leg_bounds.len() - first;
        self.leg_at[at as usize] = (first as u32, count as u32);
        (first, first + count)
    }

    /// The cells of the `leg_grid_cells` sub-grid within `reach` (at least 1) of `at` that hold
    /// information, `at` left out, in row-major order: (index, cell, distance).
    fn leg_ends(&self, at: u32, reach: f64) -> impl Iterator<Item = (u32, Cell, f64)> + '_ {
        let (n, step) = (self.n, self.p.leg_grid_cells.max(1) as usize);
        let from = self.cell(at);
        let span = if reach >= 1.0 { reach as usize } else { 0 };
        let (r_lo, r_hi) = (from.0.saturating_sub(span), (from.0 + span).min(n - 1));
        let (c_lo, c_hi) = (from.1.saturating_sub(span), (from.1 + span).min(n - 1));
        let columns = move || (c_lo.div_ceil(step) * step..=c_hi).step_by(step);
        (r_lo.div_ceil(step) * step..=r_hi)
            .step_by(step)
            .filter(move |_| reach >= 1.0)
            .flat_map(move |r| columns().map(move |c| (r, c)))
            .filter_map(move |(r, c)| {
                let t = r * n + c;
                if self.info[t] <= 0.0 || t as u32 == at {
                    return None;
                }
                let length = crate::distance(from, (r, c));
                (length <= reach).then_some((t as u32, (r, c), length))
            })
    }

    /// [`Mcts::legs`] by scoring every leg.
    fn legs_scan(&self, at: u32, prev: u32, budget_left: f64) -> Legs {
        let mut best: Legs = ([(0.0, 0, 0.0); MAX_LEGS], 0);
        let keep = (self.p.leg_candidates as usize).min(MAX_LEGS);
        let mut scores = [f64::NEG_INFINITY; MAX_LEGS];
        let n = self.n;
        let reach = self.p.leg_reach_cells.min(budget_left + 1e-9);
        if reach < 1.0 {
            return best;
        }
        let from = self.cell(at);
        for (t, end, length) in self.leg_ends(at, reach).filter(|e| e.0 != prev) {
            let (mut gain, afloat) = (0.0f32, self.afloat(from, end));
            self.footprint.for_each(from, end, |(r, c)| {
                let i = r * n + c;
                if self.stamps[i] != self.stamp {
                    gain += self.info[i];
                }
            });
            let score = f64::from(gain) / length;
            if !afloat || gain <= 0.0 || score <= scores[keep - 1] {
                continue;
            }
            // Insert in order (best first), dropping the last if full.
            let mut k = best.1.min(keep - 1);
            while k > 0 && scores[k - 1] < score {
                scores[k] = scores[k - 1];
                best.0[k] = best.0[k - 1];
                k -= 1;
            }
            scores[k] = score;
            best.0[k] = (gain, t, length);
            best.1 = (best.1 + 1).min(keep);
        }
        best
    }

    /// Whether the straight move from `from` to `to` stays on water.
    fn afloat(&self, from: Cell, to: Cell) -> bool {
        let mut afloat = true;
        if self.has_land {
            for_each_cell_crossed(from, to, |(r, c)| afloat &= self.water[r * self.n + c]);
        }
        afloat
    }

    fn visit(&mut self, from: u32, to: u32) {
        let n = self.n;
        let (from, to) = (self.cell(from), self.cell(to));
        let (stamps, stamp) = (&mut self.stamps, self.stamp);
        match self.p.visit_marks {
            VisitMarks::Track => self
                .footprint
                .for_each(from, to, |(r, c)| stamps[r * n + c] = stamp),
            VisitMarks::Swath => for_each_cell_crossed(from, to, |(r, c)| {
                for rr in r.saturating_sub(1)..(r + 2).min(n) {
                    for cc in c.saturating_sub(1)..(c + 2).min(n) {
                        stamps[rr * n + cc] = stamp;
                    }
                }
            }),
            VisitMarks::Disc => for_each_cell_crossed(from, to, |(r, c)| {
                if stamps[r * n + c] != stamp {
                    for_each_in_disc(r, c, n, |i| stamps[i as usize] = stamp);
                }
            }),
        }
    }

    fn expand(&mut self, id: u32) {
        let node = self.nodes[id as usize].clone();
        let prev = self.prev_of(&node);
        let first = self.nodes.len() as u32;
        let mut count = 0u8;
        let mut push = |nodes: &mut Vec<Node>, reward: f32, target: u32, length: f64, discount| {
            nodes.push(Node {
                cell: target,
                parent: id,
                first_child: NONE,
                children: 0,
                expanded: false,
                visits: 0,
                value_sum: 0.0,
                reward,
                budget_left: node.budget_left - length,
                step_discount: discount,
            });
            count += 1;
        };
        match self.p.actions {
            Actions::Compass => {
                let budget = Budget::new(node.budget_left);
                for d in DIRECTIONS {
                    if let Some((target, length)) = self.action(node.cell, prev, d, &budget) {
                        let reward = self.gain(node.cell, target);
                        push(&mut self.nodes, reward, target, length, self.p.discount);
                    }
                }
            }
            Actions::Legs => {
                let (legs, k) = self.legs(node.cell, prev, node.budget_left, MAX_LEGS);
                for &(reward, target, length) in &legs[..k] {
                    let discount = self.leg_discount(length);
                    push(&mut self.nodes, reward, target, length, discount);
                }
            }
        }
        let node = &mut self.nodes[id as usize];
        node.expanded = true;
        node.first_child = if count > 0 { first } else { NONE };
        node.children = count;
    }

    /// Q of a child as its parent sees it: its reward plus the discounted value after it.
    fn q(&self, child: &Node) -> f64 {
        let after = if child.visits > 0 {
            child.value_sum / f64::from(child.visits)
        } else {
            0.0
        };
        f64::from(child.reward) + child.step_discount * after
    }

    fn select(&self, id: u32) -> u32 {
        let node = &self.nodes[id as usize];
        let range = node.first_child..node.first_child + u32::from(node.children);
        if let Some(unvisited) = range.clone().find(|&c| self.nodes[c as usize].visits == 0) {
            return unvisited;
        }
        let (lo, hi) = range
            .clone()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), c| {
                let q = self.q(&self.nodes[c as usize]);
                (l.min(q), h.max(q))
            });
        // Normalised: Q min-max scaled among the siblings; raw: Q as it is (the authors' code).
        let (lo, spread) = match self.p.uct_values {
            UctValues::Normalised => (lo, if hi > lo { hi - lo } else { 1.0 }),
            UctValues::Raw => (0.0, 1.0),
        };
        let log_n = libm::log(f64::from(node.visits.max(1)));
        let mut best = (f64::NEG_INFINITY, range.start);
        for c in range {
            let child = &self.nodes[c as usize];
            let score = (self.q(child) - lo) / spread
                + self.p.exploration_c * (log_n / f64::from(child.visits)).sqrt();
            if score > best.0 {
                best = (score, c);
            }
        }
        best.1
    }

    /// Rollout from node `id` (`mcts.rollout`: greedy or random); returns the discounted return
    /// after it.
    fn rollout(&mut self, id: u32) -> f64 {
        let node = &self.nodes[id as usize];
        let mut at = node.cell;
        let mut prev = self.prev_of(node);
        let mut budget = node.budget_left;
        // The uncertainty-greedy goal of this rollout: the most informative cell within the
        // greedy radius of where it starts (looked up on the coarse goal grid).
        let goal = self.goal_of(at);
        // The value after a node counts the next move's reward in full (as the backup does).
        let mut weight = 1.0;
        let mut total = 0.0;
        while weight >= self.p.rollout_cutoff {
            let choice = match (self.p.actions, self.p.rollout) {
                (Actions::Compass, Rollout::Random) => {
                    self.random_move(at, prev, &Budget::new(budget))
                }
                (Actions::Compass, Rollout::Greedy) => {
                    self.greedy_move(at, prev, goal, &Budget::new(budget))
                }
                (Actions::Legs, rollout) => {
                    // A greedy rollout takes the best leg: only that one is scored to the end.
                    let keep = match rollout {
                        Rollout::Greedy => 1,
                        Rollout::Random => MAX_LEGS,
                    };
                    let (legs, k) = self.legs(at, prev, budget, keep);
                    let pick = match rollout {
                        Rollout::Greedy => 0,
                        Rollout::Random => {
                            ((self.rng.uniform() * k as f64) as usize).min(k.saturating_sub(1))
                        }
                    };
                    (pick < k).then(|| legs[pick])
                }
            };
            let Some((g, target, length)) = choice else {
                break;
            };
            self.visit(at, target);
            total += weight * f64::from(g);
            weight *= match self.p.actions {
                Actions::Compass => self.p.discount,
                Actions::Legs => self.leg_discount(length),
            };
            budget -= length;
            prev = at;
            at = target;
        }
        total
    }

    /// A rollout's uniformly random move from `at`: (information gained, target, length).
    fn random_move(&mut self, at: u32, prev: u32, left: &Budget) -> Option<(f32, u32, f64)> {
        let mut moves = [(0u32, 0.0f64); 8];
        let mut count = 0;
        for d in DIRECTIONS {
            if let Some(m) = self.action(at, prev, d, left) {
                moves[count] = m;
                count += 1;
            }
        }
        if count == 0 {
            return None;
        }
        let (target, length) = moves[((self.rng.uniform() * count as f64) as usize).min(count - 1)];
        Some((self.gain(at, target), target, length))
    }

    /// A rollout's uncertainty-greedy move from `at`: the most information now plus a pull
    /// towards `goal` across flat regions, directions tried from a random offset (ties: the first).
    fn greedy_move(
        &mut self,
        at: u32,
        prev: u32,
        goal: u32,
        left: &Budget,
    ) -> Option<(f32, u32, f64)> {
        let offset = (self.rng.uniform() * 8.0) as usize;
        let here = self.cell_distance(at, goal);
        let mut best: Option<(f64, f32, u32, f64)> = None;
        for k in 0..8 {
            let d = DIRECTIONS[(offset + k) % 8];
            if let Some((target, length)) = self.action(at, prev, d, left) {
                let g = self.gain(at, target);
                let score = f64::from(g) + GOAL_PULL * (here - self.cell_distance(target, goal));
                if best.is_none_or(|(bs, _, _, _)| score > bs) {
                    best = Some((score, g, target, length));
                }
            }
        }
        best.map(|(_, g, target, length)| (g, target, length))
    }

    fn cell_distance(&self, a: u32, b: u32) -> f64 {
        crate::distance(self.cell(a), self.cell(b))
    }

    /// The goal cell for a rollout starting at `at`.
    fn goal_of(&self, at: u32) -> u32 {
        let (r, c) = self.cell(at);
        let cols = self.n.div_ceil(GOAL_STRIDE);
        let k = (r / GOAL_STRIDE) * cols + c / GOAL_STRIDE;
        self.goals.get(k).copied().unwrap_or(at)
    }

    /// For every cell of a coarse grid, the most informative cell within `GOAL_RADIUS` (the
    /// first in row-major order among equals): [`disk_argmax`] on the information map.
    fn prepare_goals(&mut self) {
        self.goals = disk_argmax(&self.info, self.n, GOAL_STRIDE, GOAL_RADIUS);
    }

    fn simulate(&mut self) {
        self.next_stamp();
        self.path.clear();
        let mut id = self.root;
        self.path.push(id);
        loop {
            if !self.nodes[id as usize].expanded {
                self.expand(id);
            }
            if self.nodes[id as usize].children == 0 {
                break;
            }
            let child = self.select(id);
            let (from, to) = (
                self.nodes[id as usize].cell,
                self.nodes[child as usize].cell,
            );
            self.visit(from, to);
            self.path.push(child);
            id = child;
            if self.nodes[child as usize].visits == 0 {
                break;
            }
        }
        let mut g = self.rollout(id);
        for k in (0..self.path.len()).rev() {
            let node = &mut self.nodes[self.path[k] as usize];
            node.visits += 1;
            node.value_sum += g;
            g = f64::from(node.reward) + node.step_discount * g;
        }
    }

    fn best_child(&self, id: u32) -> Option<u32> {
        let node = &self.nodes[id as usize];
        (node.first_child..node.first_child + u32::from(node.children))
            .filter(|&c| self.nodes[c as usize].visits > 0)
            .max_by(|&a, &b| {
                let (na, nb) = (&self.nodes[a as usize], &self.nodes[b as usize]);
                let (visits, value) =
                    (na.visits.cmp(&nb.visits), self.q(na).total_cmp(&self.q(nb)));
                match self.p.final_choice {
                    FinalChoice::MostVisited => visits.then(value),
                    FinalChoice::BestMean => value.then(visits),
                }
                .then(b.cmp(&a))
            })
    }
}

impl Planner for Mcts {
    fn name(&self) -> &'static str {
        "mcts"
    }

    fn follows_next(&self, position: Cell, budget_left: f64) -> bool {
        self.current.first() == Some(&position)
            && self.expected_next == Some(position)
            && self.keeps(&self.current[1..], position, budget_left)
    }

    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanError> {
        req.validate()?;
        let n = req.maps.size;
        if n != self.n {
            self.n = n;
            self.footprint = Footprint::new(self.halfwidth, n);
            self.stamps = vec![0; n * n];
            self.row_col = (0..n * n)
                .map(|i| [(i / n) as u32, (i % n) as u32])
                .collect();
            self.root = NONE;
        }
        // The cell the vessel came from, if it executed the last plan's first waypoint.
        let came_from = (self.expected_next == Some(req.position))
            .then_some(self.last_position)
            .flatten()
            .map(|(r, c)| (r * n + c) as u32);
        self.last_position = Some(req.position);
        self.reused = false;
        self.followed = false;
        if let Some(waypoints) = self.follow(req) {
            self.followed = true;
            self.expected_next = waypoints.first().copied();
            return Ok(Plan { waypoints });
        }
        self.prepare_maps(req);
        if self.p.actions == Actions::Compass {
            // The compass rollouts' goals (legs rollouts take the most efficient leg).
            self.prepare_goals();
        }
        let position = (req.position.0 * n + req.position.1) as u32;

        // Re-root on the child the vessel executed, if the map barely moved.
        if self.p.tree_reuse
            && self.root != NONE
            && self.expected_next == Some(req.position)
            && !self.water_changed
            && self.mean_abs_change() <= self.p.rebuild_threshold
            && self.nodes.len() < 64 * self.p.simulations as usize
        {
            let root = &self.nodes[self.root as usize];
            let child = (root.first_child..root.first_child + u32::from(root.children))
                .find(|&c| self.nodes[c as usize].cell == position);
            if let Some(c) = child
                && (self.nodes[c as usize].budget_left - req.budget_left).abs() < 1e-6
            {
                self.root = c;
                self.reused = true;
                // Its parent link stays valid: the old root is still in the arena.
            }
        }
        if !self.reused {
            self.nodes.clear();
            self.nodes.push(Node {
                cell: position,
                parent: NONE,
                first_child: NONE,
                children: 0,
                expanded: false,
                visits: 0,
                value_sum: 0.0,
                reward: 0.0,
                budget_left: req.budget_left,
                step_discount: self.p.discount,
            });
            self.root = 0;
            self.root_prev = came_from.unwrap_or(NONE);
        }
        for _ in 0..self.p.simulations {
            self.simulate();
        }

        let mut waypoints = Vec::new();
        let mut id = self.root;
        while let Some(child) = self.best_child(id) {
            waypoints.push(self.cell(self.nodes[child as usize].cell));
            id = child;
        }
        if waypoints.is_empty() && req.budget_left >= 1.0 {
            // No compass move from here (the head of an inlet, land on every side but the way
            // back): the uncertainty-greedy choice, which may go back.
            waypoints =
                crate::uncertainty_greedy::choose(req, GOAL_RADIUS as f64, self.source).waypoints;
        }
        self.expected_next = waypoints.first().copied();
        self.followed_cells = waypoints
            .first()
            .map_or(0.0, |&w| crate::distance(req.position, w));
        self.current = waypoints.clone();
        if !self.reused {
            self.last_compared = std::mem::take(&mut self.compared);
        }
        Ok(Plan { waypoints })
    }

    fn reset(&mut self) {
        self.nodes.clear();
        self.root = NONE;
        self.expected_next = None;
        self.last_compared.clear();
        self.root_prev = NONE;
        self.last_position = None;
        self.current.clear();
        self.followed_cells = 0.0;
        self.rng = SimRng::new(self.seed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan that [`disk_argmax`] replaces.
    fn disk_argmax_scan(v: &[f32], n: usize, stride: usize, reach: usize) -> Vec<u32> {
        let cols = n.div_ceil(stride);
        let reach = reach as isize;
        let mut goals = Vec::new();
        for gr in 0..cols {
            for gc in 0..cols {
                let (r0, c0) = ((gr * stride) as isize, (gc * stride) as isize);
                let mut best = (f32::NEG_INFINITY, (r0 as usize * n + c0 as usize) as u32);
                for r in (r0 - reach).max(0)..(r0 + reach + 1).min(n as isize) {
                    for c in (c0 - reach).max(0)..(c0 + reach + 1).min(n as isize) {
                        let (dr, dc) = (r - r0, c - c0);
                        if dr * dr + dc * dc > reach * reach {
                            continue;
                        }
                        let i = r as usize * n + c as usize;
                        if v[i] > best.0 {
                            best = (v[i], i as u32);
                        }
                    }
                }
                goals.push(best.1);
            }
        }
        goals
    }

    /// A request on the `n x n` maps given, from cell (20, 20) with 60 cells of budget, for the
    /// authors' rules' tests.
    fn smooth_request<'a>(
        n: usize,
        epistemic: &'a [f32],
        zeros: &'a [f32],
        observed: &'a [bool],
        water: &'a [bool],
    ) -> PlanRequest<'a> {
        use crate::Maps;
        PlanRequest {
            maps: Maps {
                size: n,
                mean: zeros,
                epistemic,
                aleatoric: zeros,
            },
            position: (20, 20),
            observed,
            water,
            budget_left: 60.0,
            step: 0,
        }
    }

    /// `visit_marks: disc` gains and marks what the authors' simulated sensor reads: for each
    /// crossed cell not yet visited (before the move or by its earlier cells), every unvisited
    /// cell within 1 cell of it, each once; checked against a set-based reference over random
    /// moves and visited states.
    #[test]
    fn the_disc_footprint_reads_each_cell_once() {
        use std::collections::HashSet;
        let n = 40;
        let epistemic: Vec<f32> = (0..n * n)
            .map(|i| 1e-4 * (1.0 + ((i / n) as f32 / 5.0).sin() * ((i % n) as f32 / 3.0).cos()))
            .collect();
        let zeros = vec![0.0f32; n * n];
        let observed = vec![false; n * n];
        let water = vec![true; n * n];
        let req = smooth_request(n, &epistemic, &zeros, &observed, &water);
        let mut params = PlannerParams::default();
        params.mcts.actions = Actions::Compass;
        params.mcts.visit_marks = VisitMarks::Disc;
        params.mcts.simulations = 20;
        let mut m = Mcts::new(&params);
        m.plan(&req).unwrap();
        let mut rng = SimRng::new(5);
        let mut disc_sizes = HashSet::new();
        for _ in 0..2000 {
            m.next_stamp();
            let mut visited = HashSet::new();
            for _ in 0..(rng.uniform() * 60.0) as usize {
                let i = ((rng.uniform() * (n * n) as f64) as usize).min(n * n - 1);
                m.stamps[i] = m.stamp;
                visited.insert(i);
            }
            let from = ((rng.uniform() * (n * n) as f64) as u32).min((n * n - 1) as u32);
            let (r, c) = m.cell(from);
            let d = DIRECTIONS[(rng.uniform() * 8.0) as usize % 8];
            let s = 1 + (rng.uniform() * 4.0) as i32;
            let (tr, tc) = (r as i32 + d.0 * s, c as i32 + d.1 * s);
            if tr < 0 || tc < 0 || tr >= n as i32 || tc >= n as i32 {
                continue;
            }
            let to = (tr as usize * n + tc as usize) as u32;
            // The reference: the authors' rule on sets.
            let mut expected = 0.0f32;
            let mut read = 0;
            for k in 1..=s {
                let (pr, pc) = ((r as i32 + d.0 * k) as usize, (c as i32 + d.1 * k) as usize);
                if visited.contains(&(pr * n + pc)) {
                    continue;
                }
                for (dr, dc) in [(0, 0), (-1, 0), (0, -1), (0, 1), (1, 0)] {
                    let (qr, qc) = (pr as i32 + dr, pc as i32 + dc);
                    if qr < 0 || qc < 0 || qr >= n as i32 || qc >= n as i32 {
                        continue;
                    }
                    let q = qr as usize * n + qc as usize;
                    if visited.insert(q) {
                        expected += m.info[q];
                        read += 1;
                    }
                }
            }
            disc_sizes.insert(read);
            assert_eq!(m.gain(from, to), expected, "move {from} -> {to}");
            m.visit(from, to);
            let marked: HashSet<usize> = (0..n * n).filter(|&i| m.stamps[i] == m.stamp).collect();
            assert_eq!(marked, visited, "move {from} -> {to}");
        }
        // The moves read footprints of many sizes (overlaps, visited cells, the map edge).
        assert!(disc_sizes.len() > 10, "{disc_sizes:?}");
    }

    /// The authors' linear radius rule, with Python's rounding of halves to even, and on a map.
    #[test]
    fn the_linear_radius_is_the_authors_rule() {
        assert_eq!(linear_radius(0.0, 1.0, 4.0), 4.0);
        assert_eq!(linear_radius(0.81, 1.0, 4.0), 1.0);
        assert_eq!(linear_radius(0.8, 1.0, 4.0), 2.0); // 4 - round(2.4)
        assert_eq!(linear_radius(0.5, 1.0, 4.0), 2.0); // round(1.5) = 2 (even)
        assert_eq!(linear_radius(1.0 / 6.0, 1.0, 4.0), 4.0); // round(0.5) = 0 (even)
        assert_eq!(linear_radius(0.3, 1.0, 4.0), 3.0); // round(0.9) = 1
        let n = 40;
        // sigma 0 .. 1 along the columns: the radius falls from 4 to 1 across the map.
        let epistemic: Vec<f32> = (0..n * n)
            .map(|i| ((i % n) as f32 / (n - 1) as f32).powi(2))
            .collect();
        let zeros = vec![0.0f32; n * n];
        let observed = vec![false; n * n];
        let water = vec![true; n * n];
        let req = smooth_request(n, &epistemic, &zeros, &observed, &water);
        let mut params = PlannerParams {
            uncertainty_source: UncertaintySource::EpistemicVariance,
            ..PlannerParams::default()
        };
        params.mcts.actions = Actions::Compass;
        params.mcts.radius_scale = RadiusScale::Linear;
        params.mcts.simulations = 10;
        let mut m = Mcts::new(&params);
        m.plan(&req).unwrap();
        for c in 0..n {
            let ratio = c as f64 / (n - 1) as f64;
            assert_eq!(
                f64::from(m.radius[5 * n + c]),
                linear_radius(ratio, 1.0, 4.0),
                "col {c}"
            );
        }
    }

    /// With `uct_values: raw` the exploration term weighs against the values as they are; with
    /// the default, against the values normalised among the siblings.
    #[test]
    fn raw_uct_values_are_not_normalised() {
        let mut params = PlannerParams::default();
        let child = |reward: f32, visits: u32| Node {
            cell: 0,
            parent: 0,
            first_child: NONE,
            children: 0,
            expanded: false,
            visits,
            value_sum: 0.0,
            reward,
            budget_left: 10.0,
            step_discount: 0.9,
        };
        let tree = vec![
            Node {
                first_child: 1,
                children: 2,
                expanded: true,
                visits: 11,
                ..child(0.0, 11)
            },
            child(10.0, 10),
            child(5.0, 1),
        ];
        let mut picks = Vec::new();
        for uct in [UctValues::Normalised, UctValues::Raw] {
            params.mcts.uct_values = uct;
            let mut m = Mcts::new(&params);
            m.nodes = tree.clone();
            picks.push(m.select(0));
        }
        // Normalised: 1 + 0.69 against 0 + 2.19, the rarely visited child; raw: 10.69 against 7.19.
        assert_eq!(picks, vec![2, 1]);
    }

    /// The legs from the table are the legs of the scan, in the same order, whatever the
    /// simulation has visited, the budget and the cell it came from: on smooth and on quantised
    /// maps (ties everywhere), with land, over many random states.
    #[test]
    fn the_leg_table_gives_the_scans_legs() {
        use crate::{Maps, PlanRequest, Planner};
        let n = 60;
        let mut rng = SimRng::new(11);
        let cases = [
            (0, false, 0.0),
            (4, false, 0.0),
            (0, true, 0.0),
            (2, true, 0.0),
            (0, false, 2.0),
            (2, true, 3.0),
        ];
        for (levels, land, halfwidth) in cases {
            let epistemic: Vec<f32> = (0..n * n)
                .map(|i| {
                    let (r, c) = ((i / n) as f32, (i % n) as f32);
                    let smooth = 1e-4 * (1.0 + (r / 7.0).sin() * (c / 5.0).cos()) + 1e-6;
                    if levels > 0 {
                        1e-4 * (rng.uniform() * f64::from(levels)).floor() as f32 + 1e-6
                    } else {
                        smooth
                    }
                })
                .collect();
            let zeros = vec![0.0f32; n * n];
            let observed: Vec<bool> = (0..n * n).map(|i| i % 97 == 0).collect();
            let water: Vec<bool> = (0..n * n)
                .map(|i| !(land && (10..20).contains(&(i / n)) && (30..45).contains(&(i % n))))
                .collect();
            let req = PlanRequest {
                maps: Maps {
                    size: n,
                    mean: &zeros,
                    epistemic: &epistemic,
                    aleatoric: &zeros,
                },
                position: (30, 30),
                observed: &observed,
                water: &water,
                budget_left: 120.0,
                step: 0,
            };
            let params = PlannerParams {
                mcts: MctsParams {
                    simulations: 50,
                    ..MctsParams::default()
                },
                reward_halfwidth_cells: halfwidth,
                ..PlannerParams::default()
            };
            let mut m = Mcts::new(&params);
            m.plan(&req).unwrap();
            assert!(m.info_finite);
            let mut full = 0;
            for _ in 0..3000 {
                m.next_stamp();
                for _ in 0..(rng.uniform() * 200.0) as usize {
                    let i = (rng.uniform() * (n * n) as f64) as usize;
                    m.stamps[i] = m.stamp;
                }
                let cell = |u: f64| ((u * (n * n) as f64) as u32).min((n * n - 1) as u32);
                let at = cell(rng.uniform());
                let prev = if rng.uniform() < 0.5 {
                    NONE
                } else {
                    cell(rng.uniform())
                };
                let budget = rng.uniform() * 25.0;
                let (table, k) = m.legs(at, prev, budget, MAX_LEGS);
                let (scan, ks) = m.legs_scan(at, prev, budget);
                assert_eq!(k, ks, "at {at} prev {prev} budget {budget}");
                assert_eq!(table[..k], scan[..k], "at {at} prev {prev} budget {budget}");
                // A greedy rollout's: the scan's first.
                let (first, k1) = m.legs(at, prev, budget, 1);
                assert_eq!(k1, ks.min(1));
                assert_eq!(
                    first[..k1],
                    scan[..k1],
                    "at {at} prev {prev} budget {budget}"
                );
                full += usize::from(k == params.mcts.leg_candidates as usize);
            }
            // Most queries had a full list to order (budgets below 1 cell and cells in the land
            // or at observations have fewer).
            assert!(
                full > 1500,
                "{full} of 3000 queries with a full list of legs"
            );
        }
    }

    #[test]
    fn disk_argmax_matches_the_scan_with_ties() {
        let mut rng = SimRng::new(7);
        for (n, stride, reach, levels) in [
            (100, 4, 30, 0),
            (100, 4, 30, 5),
            (37, 3, 7, 3),
            (1, 4, 30, 0),
            (10, 4, 0, 2),
        ] {
            // levels > 0: values quantised to that many levels, so that ties are everywhere.
            let v: Vec<f32> = (0..n * n)
                .map(|_| {
                    let u = rng.uniform() as f32;
                    if levels > 0 {
                        (u * levels as f32).floor()
                    } else {
                        u
                    }
                })
                .collect();
            assert_eq!(
                disk_argmax(&v, n, stride, reach),
                disk_argmax_scan(&v, n, stride, reach),
                "n {n} stride {stride} reach {reach} levels {levels}"
            );
        }
        assert!(disk_argmax(&[], 0, 4, 30).is_empty());
    }
}
