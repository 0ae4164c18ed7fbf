//! Parameters of the `planner` node (`params/planner.yaml`): which algorithm, the mission budget,
//! and each algorithm's settings (the paper's values by default, the authors' code as options).

use asv_core::params::{InvalidParam, NodeParams, in_range, non_negative, positive};
use serde::{Deserialize, Serialize};

/// The planners the node can run, by the names the `algorithm` parameter gives them (serde and
/// `FromStr` read those names, `Display` writes them): the one list of them.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[serde(try_from = "String", into = "String")]
pub enum Algorithm {
    EpsGreedy,
    ValueGreedy,
    UncertaintyGreedy,
    #[default]
    Mcts,
    Orienteering,
}

/// Every planner (the order of the tables' rows).
pub const ALGORITHMS: [Algorithm; 5] = [
    Algorithm::EpsGreedy,
    Algorithm::ValueGreedy,
    Algorithm::UncertaintyGreedy,
    Algorithm::Mcts,
    Algorithm::Orienteering,
];

asv_core::parameter_names!(Algorithm, ALGORITHMS, crate::PlanError, crate::PlanError::UnknownPlanner, {
    EpsGreedy => "eps_greedy",
    ValueGreedy => "value_greedy",
    UncertaintyGreedy => "uncertainty_greedy",
    Mcts => "mcts",
    Orienteering => "orienteering",
});

/// Which uncertainty map the planners maximise.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintySource {
    /// Epistemic variance (the paper's text; `epistemic` in parameter files before this name).
    #[serde(alias = "epistemic")]
    EpistemicVariance,
    /// Epistemic standard deviation: the same ordering of cells as the variance, but sums over
    /// cells (the lookahead planners' rewards) weigh the many moderately uncertain cells more.
    EpistemicStd,
    /// Total standard deviation sqrt(epistemic + aleatoric) (the authors' code; the default,
    /// chosen on held-out scenarios beyond the first 100: RESULTS.md, the ablation).
    #[default]
    TotalStd,
}

impl UncertaintySource {
    /// The uncertainty of a cell from its epistemic and aleatoric variances.
    pub fn value(self, epistemic: f32, aleatoric: f32) -> f32 {
        match self {
            UncertaintySource::EpistemicVariance => epistemic,
            UncertaintySource::EpistemicStd => epistemic.sqrt(),
            UncertaintySource::TotalStd => (epistemic + aleatoric).sqrt(),
        }
    }

    /// The standard deviation behind a value of [`Self::value`] (the adaptive radius reads it).
    pub fn std_of(self, value: f32) -> f64 {
        match self {
            UncertaintySource::EpistemicVariance => f64::from(value).sqrt(),
            UncertaintySource::EpistemicStd | UncertaintySource::TotalStd => f64::from(value),
        }
    }
}

/// Candidate selection shared by the greedy planners.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct GreedyParams {
    /// Candidates lie within this distance of the vessel \[cells\].
    pub radius_cells: f64,
}

impl Default for GreedyParams {
    fn default() -> Self {
        GreedyParams { radius_cells: 30.0 }
    }
}

/// Epsilon-greedy: with probability epsilon a random candidate, otherwise the uncertainty-greedy one.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct EpsGreedyParams {
    /// Epsilon at the first decision.
    pub epsilon_start: f64,
    /// Epsilon after `decay_steps` decisions (linear decay).
    pub epsilon_end: f64,
    /// Decisions over which epsilon decays.
    pub decay_steps: u32,
    /// The authors' code: random with probability 1 - epsilon (its branch is inverted).
    pub inverted: bool,
}

impl Default for EpsGreedyParams {
    fn default() -> Self {
        EpsGreedyParams {
            epsilon_start: 0.10,
            epsilon_end: 0.01,
            decay_steps: 100,
            inverted: false,
        }
    }
}

/// Value greedy: argmax of the predicted mean.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ValueGreedyParams {
    /// The authors' code: argmax of mean x uncertainty instead of the mean alone.
    pub times_uncertainty: bool,
}

/// How the adaptive branching radius reads the local uncertainty.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RadiusScale {
    /// sigma divided by the map's mean sigma (so the radius shrinks where sigma is above average).
    #[default]
    MapMean,
    /// sigma as it is (the equation read literally: with sigma < 1 the radius is always r_max).
    Absolute,
    /// The authors' code's rule (their `candidates_adaptive`), not the paper's equation: with
    /// `ratio` = sigma min-max normalised over the map, `radius_min_cells` where ratio > 0.8,
    /// else `radius_max_cells - round((radius_max_cells - radius_min_cells) * ratio)`, halves
    /// rounded to even as Python's `round`.
    Linear,
}

/// What the adaptive branching radius reads.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RadiusFrom {
    /// The standard deviation of the uncertainty map at the node's cell (the paper).
    #[default]
    Uncertainty,
    /// The normalised information map (the authors' code): zero at and next to observed cells,
    /// so the vessel's own cell always steps at `radius_max_cells`.
    InformationMap,
}

/// How a rollout moves.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Rollout {
    /// The uncertainty-greedy heuristic: the move of highest information, pulled towards the most
    /// informative cell within 30 cells.
    #[default]
    Greedy,
    /// A uniformly random move (the authors' code).
    Random,
}

/// Which cells a simulated move marks as visited (their information is not collected again in
/// that simulation).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VisitMarks {
    /// The cells the move crosses.
    #[default]
    Track,
    /// The cells it crosses and their 8 neighbours: the information map's own rule for cells
    /// already observed (zeroed with a 3x3 dilation), applied to the simulated path.
    Swath,
    /// The authors' code's simulated sensor (`anneal_radius` 1): each crossed cell not yet
    /// visited reads the cells within 1 cell of it (itself and its 4 neighbours), each gained
    /// and marked once. Compass moves only (a leg's score bound counts the crossed cells alone).
    Disc,
}

/// How a child's value enters the UCT score.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum UctValues {
    /// Its mean value min-max normalised among its siblings, so that the exploration constant
    /// means the same whatever the map's scale.
    #[default]
    Normalised,
    /// Its mean value as it is (the authors' code).
    Raw,
}

/// Most legs per node with `actions: legs`.
pub const MAX_LEGS: usize = 16;

/// What a node's actions are.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Actions {
    /// The 8 compass moves of the adaptive radius (the paper).
    Compass,
    /// The default since 2026-12-21, decided on 90 test scenarios beyond the first 100
    /// (RESULTS.md): straight legs to the `leg_candidates` most efficient cells (information newly crossed per
    /// cell of travel) of a `leg_grid_cells` sub-grid within `leg_reach_cells`, as orienteering's
    /// legs, discounted by `leg_discount` per `radius_max_cells` of travel.
    #[default]
    Legs,
}

/// Which map the tree-rebuild test compares between calls.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RebuildOn {
    /// The normalised information map, in [0, 1] (what the authors' threshold 1e-4 is for).
    #[default]
    InformationMap,
    /// The raw uncertainty map (this project before 2026-12-17: on an epistemic variance of about
    /// 1e-4 the threshold hardly ever triggers, so stale trees are reused; kept for the ablation).
    Uncertainty,
}

/// Which child of the root the plan takes (and so the waypoint executed).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FinalChoice {
    /// The most visited child (ties: the best mean value).
    #[default]
    MostVisited,
    /// The child of best mean value (the authors' code).
    BestMean,
}

/// Monte Carlo Tree Search with uncertainty-adaptive branching.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct MctsParams {
    /// Simulations per planning call.
    pub simulations: u32,
    /// UCT exploration constant c.
    pub exploration_c: f64,
    /// Discount gamma per compass move (the paper: 0.8; 0.9 decided on 30 test scenarios beyond the first
    /// 100, RESULTS.md).
    pub discount: f64,
    /// Smallest branching radius (step length) \[cells\].
    pub radius_min_cells: f64,
    /// Largest branching radius (step length) \[cells\].
    pub radius_max_cells: f64,
    /// Epsilon of the radius equation.
    pub radius_epsilon: f64,
    /// How sigma enters the radius equation.
    pub radius_scale: RadiusScale,
    /// What sigma is: the uncertainty map or the information map.
    pub radius_from: RadiusFrom,
    /// How rollouts move.
    pub rollout: Rollout,
    /// How the plan picks a child at each level.
    pub final_choice: FinalChoice,
    /// Which cells a simulated move marks as visited.
    pub visit_marks: VisitMarks,
    /// How a child's value enters the UCT score.
    pub uct_values: UctValues,
    /// What a node's actions are: compass moves or legs.
    pub actions: Actions,
    /// With `actions: legs`: spacing of the sub-grid of leg ends \[cells\] ...
    pub leg_grid_cells: u32,
    /// ... the longest leg \[cells\] ...
    pub leg_reach_cells: f64,
    /// ... the legs per node (at most 16) ...
    pub leg_candidates: u32,
    /// ... and the discount gamma per `radius_max_cells` of travel (the length of a compass move
    /// at most places, so that the same gamma means about the same horizon in cells).
    pub leg_discount: f64,
    /// Path of the last plan followed before searching again \[cells\], as orienteering's
    /// `actuation_cells` (0: search at every call, the paper's receding horizon of one move).
    pub actuation_cells: f64,
    /// Depth is the remaining budget, but a rollout stops where gamma^depth falls below this:
    /// the rest is worth less than this fraction of one step's reward.
    pub rollout_cutoff: f64,
    /// Keep the subtree of the executed action for the next call.
    pub tree_reuse: bool,
    /// Rebuild the tree when the mean absolute change of the `rebuild_on` map since the tree was
    /// built exceeds this.
    pub rebuild_threshold: f64,
    /// The map the rebuild test compares.
    pub rebuild_on: RebuildOn,
}

impl Default for MctsParams {
    fn default() -> Self {
        MctsParams {
            simulations: 2000,
            exploration_c: 1.414,
            discount: 0.9,
            radius_min_cells: 1.0,
            radius_max_cells: 4.0,
            radius_epsilon: 1e-3,
            radius_scale: RadiusScale::MapMean,
            radius_from: RadiusFrom::Uncertainty,
            rollout: Rollout::Greedy,
            final_choice: FinalChoice::MostVisited,
            visit_marks: VisitMarks::Track,
            uct_values: UctValues::Normalised,
            actions: Actions::Legs,
            leg_grid_cells: 3,
            leg_reach_cells: 15.0,
            leg_candidates: 8,
            leg_discount: 0.95,
            actuation_cells: 0.0,
            rollout_cutoff: 0.01,
            tree_reuse: true,
            rebuild_threshold: 1e-4,
            rebuild_on: RebuildOn::InformationMap,
        }
    }
}

/// Receding-horizon orienteering: greedy construction then hill climbing.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct OrienteeringParams {
    /// Path length of one plan \[cells\].
    pub horizon_cells: f64,
    /// Path length executed before replanning \[cells\].
    pub actuation_cells: f64,
    /// Spacing of the candidate sub-grid \[cells\].
    pub subgrid_step_cells: u32,
    /// Greedy constructions (the first purely greedy, the others randomised).
    pub starts: u32,
    /// Most hill-climbing moves per plan.
    pub max_iterations: u32,
}

impl Default for OrienteeringParams {
    fn default() -> Self {
        OrienteeringParams {
            horizon_cells: 30.0,
            actuation_cells: 5.0,
            subgrid_step_cells: 2,
            starts: 5,
            max_iterations: 200,
        }
    }
}

/// What the node does when a segment does not complete (see [`crate::watchdog`]); wall seconds.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogParams {
    /// The waypoint under way is sent again when the segment has made no progress (vessel
    /// neither moving nor arriving, map not growing) for this long, then for twice as long, ...
    pub resend_after_s: f64,
    /// The vessel is at its waypoint and the map has lacked the segment's readings for this
    /// long: decide on the map as it is.
    pub decide_after_s: f64,
    /// At the start, the node waits this long for the navigation map (`navigation_map`: which
    /// cells are land) before its first decision; without one it plans as if every cell were
    /// water, and says so.
    pub navigation_map_s: f64,
    /// Before the first waypoint, the node waits (up to `start_wait_s`) until this many
    /// subscriptions of `waypoint` have matched (the vessel's, and any recorder that must not
    /// miss the first one: over DDS Security each match takes a handshake).
    pub waypoint_subscribers: u32,
    /// ... and this many of `status` (a recorder's, a monitor's: the first decision's status
    /// is sent once; readers of one participant may match one topic after another).
    pub status_subscribers: u32,
    /// The longest wait for `waypoint_subscribers` and `status_subscribers` \[s\]; then the
    /// mission starts anyway, said.
    pub start_wait_s: f64,
}

impl Default for WatchdogParams {
    fn default() -> Self {
        WatchdogParams {
            resend_after_s: 2.0,
            decide_after_s: 30.0,
            navigation_map_s: 10.0,
            waypoint_subscribers: 1,
            status_subscribers: 0,
            start_wait_s: 20.0,
        }
    }
}

/// Parameters of the `planner` node.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerParams {
    /// Planning algorithm.
    pub algorithm: Algorithm,
    /// Path-length budget of the mission \[cells\] (the paper: 300).
    pub budget_cells: f64,
    /// The map the planners maximise.
    pub uncertainty_source: UncertaintySource,
    /// The lookahead planners (MCTS, orienteering) credit a straight move of a plan with the
    /// uncertainty of every cell within this distance of it \[cells\] (0: of the cells it
    /// crosses; else at least 1, so that those are in it): [`crate::Footprint`].
    pub reward_halfwidth_cells: f64,
    /// MCTS and orienteering fly uncertainty greedy's legs until a reading shows oil, then plan
    /// ahead ([`crate::search_first`]; the default since 2026-12-25, chosen on 210 test scenarios
    /// beyond the first 100 and confirmed on 100 more: RESULTS.md, "Search first"; false in the
    /// authors' code preset).
    pub search_until_oil: bool,
    /// Where the sensor reads along a move: the same as sensor_sim's `sensor.sampling` (the
    /// planner counts the readings a segment gives before it decides; `asv` refuses a mismatch).
    pub sensor_sampling: asv_core::Sampling,
    /// Seed of the planners' random choices.
    pub seed: u64,
    /// The planner node checkpoints its mission here after every decision and resumes from it
    /// when restarted (empty: no checkpoint). `asv launch` sets it in the run's directory.
    pub state_file: String,
    /// Where the map origin is on the Earth, for the geographic form of each waypoint
    /// (`waypoint_geo`); the same as the vessel's (`asv launch` refuses a mismatch).
    pub map_origin: asv_core::geo::MapOrigin,
    pub watchdog: WatchdogParams,
    pub greedy: GreedyParams,
    pub eps_greedy: EpsGreedyParams,
    pub value_greedy: ValueGreedyParams,
    pub mcts: MctsParams,
    pub orienteering: OrienteeringParams,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            algorithm: Algorithm::default(),
            budget_cells: 300.0,
            uncertainty_source: UncertaintySource::default(),
            reward_halfwidth_cells: 0.0,
            search_until_oil: true,
            sensor_sampling: asv_core::Sampling::default(),
            seed: 0,
            state_file: String::new(),
            map_origin: asv_core::geo::MapOrigin::default(),
            watchdog: WatchdogParams::default(),
            greedy: GreedyParams::default(),
            eps_greedy: EpsGreedyParams::default(),
            value_greedy: ValueGreedyParams::default(),
            mcts: MctsParams::default(),
            orienteering: OrienteeringParams::default(),
        }
    }
}

impl NodeParams for PlannerParams {
    const NODE: &'static str = "planner";

    fn validate(&self) -> Result<(), InvalidParam> {
        non_negative("budget_cells", self.budget_cells)?;
        let half = self.reward_halfwidth_cells;
        if half != 0.0 && !(half.is_finite() && (1.0..=20.0).contains(&half)) {
            return Err(InvalidParam::new(
                "reward_halfwidth_cells",
                format!("must be 0 or in [1, 20], got {half}"),
            ));
        }
        self.map_origin.validate("map_origin")?;
        let w = &self.watchdog;
        in_range("watchdog.resend_after_s", w.resend_after_s, 0.1, 3600.0)?;
        in_range(
            "watchdog.decide_after_s",
            w.decide_after_s,
            w.resend_after_s,
            3600.0,
        )?;
        in_range("watchdog.navigation_map_s", w.navigation_map_s, 0.0, 3600.0)?;
        in_range("watchdog.start_wait_s", w.start_wait_s, 0.0, 3600.0)?;
        positive("greedy.radius_cells", self.greedy.radius_cells)?;
        let e = &self.eps_greedy;
        in_range("eps_greedy.epsilon_start", e.epsilon_start, 0.0, 1.0)?;
        in_range("eps_greedy.epsilon_end", e.epsilon_end, 0.0, 1.0)?;
        let m = &self.mcts;
        if m.simulations == 0 {
            return Err(InvalidParam::new("mcts.simulations", "must be >= 1"));
        }
        non_negative("mcts.exploration_c", m.exploration_c)?;
        in_range("mcts.discount", m.discount, 0.0, 1.0)?;
        in_range("mcts.radius_min_cells", m.radius_min_cells, 1.0, 50.0)?;
        in_range(
            "mcts.radius_max_cells",
            m.radius_max_cells,
            m.radius_min_cells,
            50.0,
        )?;
        positive("mcts.radius_epsilon", m.radius_epsilon)?;
        non_negative("mcts.actuation_cells", m.actuation_cells)?;
        in_range("mcts.rollout_cutoff", m.rollout_cutoff, 1e-9, 1.0)?;
        if !(1..=100).contains(&m.leg_grid_cells) {
            return Err(InvalidParam::new("mcts.leg_grid_cells", "must be 1 .. 100"));
        }
        in_range("mcts.leg_reach_cells", m.leg_reach_cells, 1.0, 200.0)?;
        in_range("mcts.leg_discount", m.leg_discount, 0.0, 1.0)?;
        if !(1..=MAX_LEGS as u32).contains(&m.leg_candidates) {
            return Err(InvalidParam::new(
                "mcts.leg_candidates",
                format!("must be 1 .. {MAX_LEGS}"),
            ));
        }
        non_negative("mcts.rebuild_threshold", m.rebuild_threshold)?;
        if m.visit_marks == VisitMarks::Disc && m.actions == Actions::Legs {
            return Err(InvalidParam::new(
                "mcts.visit_marks",
                "disc needs mcts.actions: compass (a leg's score bound counts its crossed cells only)",
            ));
        }
        if self.reward_halfwidth_cells > 0.0 && m.visit_marks != VisitMarks::Track {
            return Err(InvalidParam::new(
                "mcts.visit_marks",
                "must be track with reward_halfwidth_cells > 0 (the swath is what a move marks)",
            ));
        }
        let o = &self.orienteering;
        positive("orienteering.horizon_cells", o.horizon_cells)?;
        positive("orienteering.actuation_cells", o.actuation_cells)?;
        if o.subgrid_step_cells == 0 {
            return Err(InvalidParam::new(
                "orienteering.subgrid_step_cells",
                "must be >= 1",
            ));
        }
        if o.starts == 0 {
            return Err(InvalidParam::new("orienteering.starts", "must be >= 1"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_planner_and_bad_numbers_are_refused_by_key() {
        let err = "astar".parse::<Algorithm>().unwrap_err().to_string();
        assert!(
            err.contains("astar") && err.contains("orienteering"),
            "{err}"
        );
        for a in ALGORITHMS {
            assert_eq!(a.name().parse::<Algorithm>().unwrap(), a);
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{a}\""));
        }
        let yaml = "planner:\n  ros__parameters:\n    algorithm: astar\n";
        let err = asv_runtime::params::from_yaml_str::<PlannerParams>(yaml, "p.yaml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("astar") && err.contains("algorithm"), "{err}");
        let p = PlannerParams {
            budget_cells: -1.0,
            ..PlannerParams::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("budget_cells")
        );
        let mut p = PlannerParams::default();
        p.mcts.discount = 1.5;
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("mcts.discount")
        );
        let mut p = PlannerParams::default();
        p.mcts.visit_marks = VisitMarks::Disc;
        let err = p.validate().unwrap_err().to_string();
        assert!(
            err.contains("mcts.visit_marks") && err.contains("compass"),
            "{err}"
        );
        p.mcts.actions = Actions::Compass;
        assert!(p.validate().is_ok());
        assert!(PlannerParams::default().validate().is_ok());
    }

    #[test]
    fn the_shipped_parameter_file_gives_the_defaults() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/planner.yaml");
        let p: PlannerParams = asv_runtime::params::load_file(&file).unwrap();
        assert_eq!(p, PlannerParams::default());
    }
}
