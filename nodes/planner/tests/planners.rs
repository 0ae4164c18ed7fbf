//! The five planners as the mission loop sees them: invariants (on the map, within budget, never
//! empty while budget remains, seeded), behaviour on simple maps, and bad input.
#![allow(clippy::unwrap_used)]

mod synthetic;

use planner::{
    ALGORITHMS, Maps, Mission, PlanError, PlanRequest, PlannerParams, build, distance,
    land_on_the_way, path_length,
};
use proptest::prelude::*;
use synthetic::{SyntheticMaps, epistemic_from, hot_spot, mid_mission};

/// Parameters with a light MCTS so that debug-build tests stay fast, and the lookahead planners
/// themselves from the first decision (`search_until_oil`, the default, lets uncertainty greedy
/// decide until a reading shows oil: tested on its own below and in `search_first`).
fn params(algorithm: impl std::fmt::Display, seed: u64) -> PlannerParams {
    let mut p = PlannerParams {
        algorithm: algorithm.to_string().parse().unwrap(),
        seed,
        search_until_oil: false,
        ..PlannerParams::default()
    };
    p.mcts.simulations = 150;
    p
}

fn request<'a>(m: &'a SyntheticMaps, mission: &'a Mission, step: u32) -> PlanRequest<'a> {
    PlanRequest {
        maps: Maps {
            size: m.size,
            mean: &m.mean,
            epistemic: &m.epistemic,
            aleatoric: &m.aleatoric,
        },
        position: mission.position(),
        observed: mission.observed(),
        water: mission.water(),
        budget_left: mission.budget_left(),
        step,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn plans_stay_on_the_map_within_budget_and_are_reproducible(
        map_seed in 0u64..1000,
        legs in 0usize..6,
        budget in 0.0f64..60.0,
        planner_seed in any::<u64>(),
    ) {
        let m = mid_mission(map_seed, legs).unwrap();
        let req = PlanRequest { budget_left: budget, ..m.request(legs as u32) };
        for name in ALGORITHMS {
            let a = build(&params(name, planner_seed)).plan(&req).unwrap();
            let b = build(&params(name, planner_seed)).plan(&req).unwrap();
            prop_assert_eq!(&a, &b, "{} is not reproducible", name);
            prop_assert!(a.waypoints.iter().all(|&(r, c)| r < 100 && c < 100), "{}", name);
            let length = path_length(req.position, &a.waypoints);
            prop_assert!(length <= budget + 1e-6, "{}: {} cells of plan for {} of budget", name, length, budget);
            if budget >= 1.0 {
                prop_assert!(!a.waypoints.is_empty(), "{} gave up with {} cells of budget", name, budget);
                prop_assert!(a.waypoints[0] != req.position, "{} stays put", name);
            } else {
                prop_assert!(a.waypoints.is_empty(), "{}", name);
            }
        }
    }
}

/// Runs a mission with `algorithm` on fixed maps (the model does not learn) and returns it.
fn run_mission(p: &PlannerParams, m: &SyntheticMaps, budget: f64) -> Mission {
    let mut planner = build(p);
    let mut mission = Mission::new(m.size, (50, 50), budget, p.sensor_sampling).unwrap();
    let mut step = 0;
    while !mission.finished() {
        let plan = planner.plan(&request(m, &mission, step)).unwrap();
        let next = *plan.waypoints.first().expect("a plan while budget remains");
        mission.move_to(next).unwrap();
        step += 1;
        assert!(step < 1000);
    }
    mission
}

/// Uncertainty collected by a mission: the utility summed over the cells it observed.
fn collected(m: &SyntheticMaps, mission: &Mission) -> f64 {
    mission
        .observed()
        .iter()
        .zip(&m.epistemic)
        .filter(|(o, _)| **o)
        .map(|(_, &e)| f64::from(e))
        .sum()
}

fn one_hot_spot() -> SyntheticMaps {
    let n = 100;
    SyntheticMaps {
        size: n,
        mean: vec![0.0; n * n],
        epistemic: hot_spot(n, (75, 70), 4.0),
        aleatoric: vec![0.0; n * n],
        mission: Mission::new(n, (50, 50), 300.0, asv_core::Sampling::CellsTouched).unwrap(),
    }
}

#[test]
fn uncertainty_greedy_mcts_and_orienteering_head_to_the_hot_spot() {
    let m = one_hot_spot();
    let start = distance((50, 50), (75, 70));
    // 40 cells of budget: the spot (32 cells away) is within reach of a lookahead.
    for name in ["uncertainty_greedy", "mcts", "orienteering"] {
        let mission = run_mission(&params(name, 1), &m, 40.0);
        let end = distance(mission.position(), (75, 70));
        let seen = (0..100 * 100)
            .filter(|&i| mission.observed()[i] && distance((i / 100, i % 100), (75, 70)) <= 4.0)
            .count();
        assert!(
            end < start - 20.0 && seen > 0,
            "{name}: from {start:.1} to {end:.1} cells, {seen} hot cells seen"
        );
    }
}

/// The water of an `n x n` map with an 8-cell land border and an 8 x 8 island at rows and columns
/// 56..64, between the start (50, 50) and a hot spot at (70, 70).
fn border_and_island(n: usize) -> Vec<bool> {
    let island = |r: usize, c: usize| (56..64).contains(&r) && (56..64).contains(&c);
    (0..n * n)
        .map(|i| {
            let (r, c) = (i / n, i % n);
            (8..n - 8).contains(&r) && (8..n - 8).contains(&c) && !island(r, c)
        })
        .collect()
}

/// Every planner, a whole mission on a map with an 8-cell land border and an island between the
/// start and a hot spot of uncertainty, with more uncertainty on the land itself (a model knows
/// nothing there): no planned segment enters or crosses land, and every planner still collects.
#[test]
fn no_planner_enters_or_crosses_land() {
    let n = 100;
    let water = border_and_island(n);
    let mut epistemic = hot_spot(n, (70, 70), 5.0);
    for (e, w) in epistemic.iter_mut().zip(&water) {
        if !w {
            *e += 0.5;
        }
    }
    let m = SyntheticMaps {
        size: n,
        mean: vec![0.0; n * n],
        epistemic,
        aleatoric: vec![0.0; n * n],
        mission: Mission::new(n, (50, 50), 1.0, asv_core::Sampling::CellsTouched).unwrap(),
    };
    for name in ALGORITHMS {
        let p = params(name, 3);
        let mut planner = build(&p);
        let mut mission = Mission::new(n, (50, 50), 120.0, p.sensor_sampling)
            .unwrap()
            .with_water(water.clone())
            .unwrap();
        let mut step = 0;
        while !mission.finished() {
            let plan = planner.plan(&request(&m, &mission, step)).unwrap();
            let Some(&next) = plan.waypoints.first() else {
                break;
            };
            let mut at = mission.position();
            for &w in &plan.waypoints {
                assert_eq!(
                    land_on_the_way(&water, n, at, w),
                    None,
                    "{name}, step {step}: the plan's segment {at:?} -> {w:?} crosses land"
                );
                at = w;
            }
            mission.move_to(next).unwrap();
            step += 1;
            assert!(step < 1000);
        }
        let seen = (0..n * n)
            .filter(|&i| mission.observed()[i] && distance((i / n, i % n), (70, 70)) <= 5.0)
            .count();
        let seeks_uncertainty =
            ["uncertainty_greedy", "mcts", "orienteering"].contains(&name.name());
        assert!(
            mission.travelled() > 100.0 && (seen > 0 || !seeks_uncertainty),
            "{name}: {:.1} cells travelled, {seen} hot cells seen",
            mission.travelled()
        );
    }
}

#[test]
fn value_greedy_goes_to_the_highest_mean() {
    let mut m = one_hot_spot();
    m.mean = hot_spot(100, (35, 30), 3.0);
    let mut planner = build(&params("value_greedy", 0));
    let plan = planner.plan(&m.request(0)).unwrap();
    assert!(
        distance(plan.waypoints[0], (35, 30)) < 2.0,
        "{:?}",
        plan.waypoints
    );
}

#[test]
fn epsilon_greedy_explores_at_the_rate_it_says() {
    let m = mid_mission(3, 3).unwrap();
    let exploit = build(&params("uncertainty_greedy", 0))
        .plan(&m.request(0))
        .unwrap();
    let count = |inverted: bool| {
        let mut p = params("eps_greedy", 9);
        p.eps_greedy.inverted = inverted;
        let mut planner = build(&p);
        (0..400)
            .filter(|_| planner.plan(&m.request(0)).unwrap() != exploit)
            .count()
    };
    // Paper: random with probability 0.10 at step 0; the authors' inverted branch: 0.90.
    let (paper, inverted) = (count(false), count(true));
    assert!((20..=65).contains(&paper), "{paper} of 400 explored");
    assert!(
        (330..=385).contains(&inverted),
        "{inverted} of 400 explored"
    );
}

#[test]
fn orienteering_improves_on_its_greedy_construction() {
    for seed in 0..6 {
        let m = mid_mission(seed, 4).unwrap();
        let mut p = params("orienteering", seed);
        p.orienteering.starts = 3;
        let mut o = planner::orienteering::Orienteering::new(&p);
        use planner::Planner;
        o.plan(&m.request(4)).unwrap();
        let (greedy, improved) = o.last_rewards();
        assert!(
            greedy > 0.0 && improved >= greedy,
            "seed {seed}: {greedy} -> {improved}"
        );
    }
}

#[test]
fn orienteering_follows_its_plan_for_the_actuation_horizon_then_replans() {
    let m = mid_mission(5, 2).unwrap();
    let p = params("orienteering", 0);
    let mut o = build(&p);
    let mut mission = m.mission.clone();
    let first = o.plan(&request(&m, &mission, 0)).unwrap();
    assert!(distance(mission.position(), first.waypoints[0]) <= 5.0 + 1e-9);
    mission.move_to(first.waypoints[0]).unwrap();
    let second = o.plan(&request(&m, &mission, 1)).unwrap();
    if distance(m.mission.position(), first.waypoints[0]) < 5.0 - 1e-9 {
        // Less than the actuation horizon travelled: the rest of the same plan.
        assert_eq!(
            second.waypoints[..],
            first.waypoints[1..second.waypoints.len() + 1]
        );
    }
}

#[test]
fn mcts_runs_exactly_its_simulations_through_a_new_tree() {
    use planner::Planner;
    for sims in [1, 37, 500] {
        let m = mid_mission(3, 2).unwrap();
        let mut p = params("mcts", 0);
        p.mcts.simulations = sims;
        p.mcts.tree_reuse = false;
        let mut mcts = planner::mcts::Mcts::new(&p);
        mcts.plan(&m.request(2)).unwrap();
        assert!(!mcts.reused_tree());
        assert_eq!(mcts.root_visits(), sims);
    }
}

/// A mid-mission map whose utility is its epistemic variance alone (no aleatoric part), so that a
/// search's objective is the statistic `collected` measures.
fn epistemic_only(seed: u64) -> SyntheticMaps {
    let mut m = mid_mission(seed, 2).unwrap();
    m.aleatoric = vec![0.0; m.size * m.size];
    m.epistemic = epistemic_from(&m.mean, m.mission.observed(), m.size);
    m
}

/// A planner's parameters that maximise the epistemic variance.
fn on_epistemic(algorithm: &str, seed: u64) -> PlannerParams {
    let mut p = params(algorithm, seed);
    p.uncertainty_source = planner::UncertaintySource::EpistemicVariance;
    p
}

#[test]
fn mcts_with_more_simulations_collects_more_on_average() {
    // The paper's compass moves. 24 fixed maps, a 30-cell mission each, 10 vs 3,000 simulations
    // per decision, on the epistemic variance with no aleatoric part (so that the search's objective is the statistic:
    // the variance of the cells read). The statistic is the paired difference; the test fails
    // unless the mean is above 2 standard errors (one-sided, about the 2.5 % level): a planner
    // that ignored its simulation count would differ by exactly 0. (Measured 2026-12-18: +0.0078,
    // se 0.0030; between 30 and 3,000 the gain is within noise, +0.0017 +- 0.0026: the search
    // plateaus early, which RESULTS.md discusses.)
    let mut diffs = Vec::new();
    for seed in 0..24 {
        let m = epistemic_only(seed);
        let mut few = on_epistemic("mcts", seed);
        few.mcts.actions = planner::params::Actions::Compass;
        few.mcts.simulations = 10;
        let mut many = few.clone();
        many.mcts.simulations = 3000;
        let a = collected(&m, &run_mission(&few, &m, 30.0));
        let b = collected(&m, &run_mission(&many, &m, 30.0));
        diffs.push(b - a);
    }
    let n = diffs.len() as f64;
    let mean = diffs.iter().sum::<f64>() / n;
    let sd = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = sd / n.sqrt();
    println!("3000 - 10 simulations: mean {mean:.4}, se {se:.4}");
    assert!(
        mean > 2.0 * se,
        "more simulations did not collect more: mean {mean:.4}, se {se:.4}"
    );
}

#[test]
fn mcts_reuses_its_tree_only_when_the_normalised_map_barely_changed() {
    use planner::Planner;
    use planner::params::RebuildOn;
    let m = mid_mission(7, 1).unwrap();
    let n = m.size;
    // After the move: the same map, every variance halved (the same normalised information
    // map, so the same tree is still right), or a new hot spot (a different target).
    let same = |_: &mut Vec<f32>| {};
    let halved = |e: &mut Vec<f32>| e.iter_mut().for_each(|v| *v *= 0.5);
    let hot = |e: &mut Vec<f32>| {
        // hot_spot peaks at 0.051: a new maximum of about 4x the old one, 10 cells wide.
        let spot = hot_spot(n, (10, 85), 10.0);
        let top = e.iter().copied().fold(0.0f32, f32::max);
        e.iter_mut()
            .zip(&spot)
            .for_each(|(v, s)| *v += 60.0 * top * s);
    };
    // The move itself zeroes the information of the cells it read and of their neighbours
    // (about 1e-3 of the normalised map on average here), so the tests on the information map
    // use a threshold above that: with the default 1e-4 the tree is rebuilt after nearly every
    // move.
    type Change<'a> = &'a dyn Fn(&mut Vec<f32>);
    let cases: [(&str, Change, RebuildOn, f64, bool); 5] = [
        ("same", &same, RebuildOn::InformationMap, 1e-2, true),
        ("halved", &halved, RebuildOn::InformationMap, 1e-2, true),
        ("hot spot", &hot, RebuildOn::InformationMap, 1e-2, false),
        (
            "same, default threshold",
            &same,
            RebuildOn::InformationMap,
            1e-4,
            false,
        ),
        // The raw map's test sees the scale, not the shape.
        (
            "halved, raw map",
            &halved,
            RebuildOn::Uncertainty,
            1e-4,
            false,
        ),
    ];
    for (name, change, rebuild_on, threshold, expect_reuse) in cases {
        let mut p = params("mcts", 0);
        // The epistemic variance itself, so that halving it leaves the normalised map as it is.
        p.uncertainty_source = planner::UncertaintySource::EpistemicVariance;
        p.mcts.rebuild_on = rebuild_on;
        p.mcts.rebuild_threshold = threshold;
        let mut mcts = planner::mcts::Mcts::new(&p);
        let mut mission = m.mission.clone();
        let plan = mcts.plan(&request(&m, &mission, 0)).unwrap();
        mission.move_to(plan.waypoints[0]).unwrap();
        let mut after = m.clone();
        change(&mut after.epistemic);
        mcts.plan(&request(&after, &mission, 1)).unwrap();
        assert_eq!(mcts.reused_tree(), expect_reuse, "{name}");
    }
}

#[test]
fn mcts_follows_its_plan_for_the_actuation_horizon_then_searches_again() {
    use planner::Planner;
    let m = mid_mission(11, 2).unwrap();
    let mut p = params("mcts", 0);
    p.mcts.actuation_cells = 6.0;
    let mut mcts = planner::mcts::Mcts::new(&p);
    let mut mission = m.mission.clone();
    let first = mcts.plan(&request(&m, &mission, 0)).unwrap();
    assert!(!mcts.followed_plan());
    assert!(first.waypoints.len() >= 3, "{:?}", first.waypoints);
    // Along the plan: each call hands the rest of it, without a search, until 6 cells are
    // travelled; then a new search.
    let mut travelled = distance(mission.position(), first.waypoints[0]);
    let mut rest = first.waypoints.clone();
    for step in 1..first.waypoints.len() as u32 {
        mission.move_to(rest[0]).unwrap();
        let plan = mcts.plan(&request(&m, &mission, step)).unwrap();
        if travelled >= 6.0 - 1e-9 {
            assert!(
                !mcts.followed_plan(),
                "step {step}: {travelled} cells followed"
            );
            break;
        }
        assert!(mcts.followed_plan(), "step {step}");
        assert_eq!(plan.waypoints[..], rest[1..], "step {step}");
        travelled += distance(mission.position(), plan.waypoints[0]);
        rest = plan.waypoints;
    }
    assert!(travelled >= 6.0 - 1e-9, "the plan ended first: {travelled}");
    // Off the plan (the vessel went elsewhere): a new search at once.
    let mut mcts = planner::mcts::Mcts::new(&p);
    let mut mission = m.mission.clone();
    let plan = mcts.plan(&request(&m, &mission, 0)).unwrap();
    let (r, c) = plan.waypoints[0];
    let elsewhere = (r.min(98) + 1, c.max(1) - 1);
    assert_ne!(elsewhere, plan.waypoints[0]);
    mission.move_to(elsewhere).unwrap();
    mcts.plan(&request(&m, &mission, 1)).unwrap();
    assert!(!mcts.followed_plan());
    // Without actuation (the default) every call searches.
    let mut mcts = planner::mcts::Mcts::new(&params("mcts", 0));
    let mut mission = m.mission.clone();
    let plan = mcts.plan(&request(&m, &mission, 0)).unwrap();
    mission.move_to(plan.waypoints[0]).unwrap();
    mcts.plan(&request(&m, &mission, 1)).unwrap();
    assert!(!mcts.followed_plan());
}

#[test]
fn mcts_with_legs_heads_to_the_hot_spot_in_legs_on_water_within_the_budget() {
    use planner::params::Actions;
    let legs = |seed| {
        let mut p = params("mcts", seed);
        p.mcts.actions = Actions::Legs;
        p
    };
    // The hot spot 32 cells away, 40 cells of budget.
    let m = one_hot_spot();
    let mission = run_mission(&legs(1), &m, 40.0);
    let end = distance(mission.position(), (75, 70));
    assert!(end < 12.0, "ended {end:.1} cells from the spot");
    // A land border and an island between the start and the spot: every leg is at most
    // `leg_reach_cells` long and crosses no land, and the plan fits the budget.
    let n = 100;
    let water = border_and_island(n);
    let m = SyntheticMaps {
        size: n,
        mean: vec![0.0; n * n],
        epistemic: hot_spot(n, (70, 70), 5.0),
        aleatoric: vec![0.0; n * n],
        mission: Mission::new(n, (50, 50), 1.0, asv_core::Sampling::CellsTouched).unwrap(),
    };
    let p = legs(3);
    let mut planner = build(&p);
    let mut mission = Mission::new(n, (50, 50), 120.0, p.sensor_sampling)
        .unwrap()
        .with_water(water.clone())
        .unwrap();
    let mut step = 0;
    while !mission.finished() {
        let req = request(&m, &mission, step);
        let plan = planner.plan(&req).unwrap();
        let Some(&next) = plan.waypoints.first() else {
            break;
        };
        assert!(path_length(req.position, &plan.waypoints) <= req.budget_left + 1e-9);
        let mut at = mission.position();
        for &w in &plan.waypoints {
            assert_eq!(land_on_the_way(&water, n, at, w), None, "{at:?} -> {w:?}");
            let long = distance(at, w);
            assert!(
                long <= p.mcts.leg_reach_cells + 1e-9,
                "{at:?} -> {w:?}: {long:.1}"
            );
            at = w;
        }
        mission.move_to(next).unwrap();
        step += 1;
        assert!(step < 1000);
    }
    assert!(mission.travelled() > 100.0, "{:.1}", mission.travelled());
    let seen = (0..n * n)
        .filter(|&i| mission.observed()[i] && distance((i / n, i % n), (70, 70)) <= 5.0)
        .count();
    assert!(seen > 0);
}

#[test]
fn mcts_swath_marks_change_the_search_and_plan_validly() {
    // The swath rule credits a simulated path with fewer cells (their neighbours count as
    // visited), so on some maps the plan differs; every plan stays valid.
    let mut differs = 0;
    for seed in 0..6 {
        let m = mid_mission(seed, 2).unwrap();
        let req = m.request(2);
        let track = params("mcts", seed);
        let mut swath = track.clone();
        swath.mcts.visit_marks = planner::params::VisitMarks::Swath;
        let a = build(&track).plan(&req).unwrap();
        let b = build(&swath).plan(&req).unwrap();
        assert!(!b.waypoints.is_empty());
        assert!(path_length(req.position, &b.waypoints) <= req.budget_left + 1e-9);
        differs += usize::from(a != b);
    }
    assert!(differs > 0, "the swath rule never changed a plan");
}

#[test]
fn the_authors_mcts_rules_plan_validly_and_change_the_plan() {
    use planner::params::{FinalChoice, RadiusFrom, Rollout};
    let m = mid_mission(3, 2).unwrap();
    let req = m.request(2);
    let ours = build(&params("mcts", 5)).plan(&req).unwrap();
    let mut authors = params("mcts", 5);
    authors.mcts.actions = planner::params::Actions::Compass;
    authors.mcts.radius_from = RadiusFrom::InformationMap;
    authors.mcts.rollout = Rollout::Random;
    authors.mcts.final_choice = FinalChoice::BestMean;
    let theirs = build(&authors).plan(&req).unwrap();
    assert_ne!(ours, theirs);
    // The vessel's own cell is observed, so its information is zero and the first step is the
    // longest: r_max = 4 cells along an axis or a diagonal.
    let (r, c) = theirs.waypoints[0];
    let (dr, dc) = (r.abs_diff(req.position.0), c.abs_diff(req.position.1));
    assert_eq!(
        dr.max(dc),
        4,
        "{:?} -> {:?}",
        req.position,
        theirs.waypoints[0]
    );
    assert!(path_length(req.position, &theirs.waypoints) <= req.budget_left + 1e-6);
}

#[test]
fn bad_maps_positions_and_budgets_are_errors_or_no_ops() {
    let m = mid_mission(1, 1).unwrap();
    let mut nan = m.epistemic.clone();
    nan[1234] = f32::NAN;
    let mut negative = m.epistemic.clone();
    negative[99] = -0.5;
    let short = vec![0.0f32; 10];
    for name in ALGORITHMS {
        let mut planner = build(&params(name, 0));
        let base = m.request(0);
        let with = |epi| with_epistemic(base, epi);
        let err = planner.plan(&with(&nan)).unwrap_err();
        assert!(
            matches!(
                err,
                PlanError::InvalidValue {
                    layer: "epistemic",
                    cell: (12, 34),
                    ..
                }
            ),
            "{name}: {err}"
        );
        let err = planner.plan(&with(&negative)).unwrap_err();
        assert!(err.to_string().contains("epistemic"), "{name}: {err}");
        assert!(matches!(
            planner.plan(&with(&short)),
            Err(PlanError::LayerSize { .. })
        ));
        let outside = PlanRequest {
            position: (100, 3),
            ..base
        };
        assert!(matches!(
            planner.plan(&outside),
            Err(PlanError::OutsideMap { .. })
        ));
        let broke = PlanRequest {
            budget_left: f64::NAN,
            ..base
        };
        assert!(matches!(
            planner.plan(&broke),
            Err(PlanError::InvalidBudget(_))
        ));
        let zero = PlanRequest {
            budget_left: 0.0,
            ..base
        };
        assert!(planner.plan(&zero).unwrap().waypoints.is_empty(), "{name}");
    }
    assert!(matches!(
        "astar".parse::<planner::Algorithm>(),
        Err(PlanError::UnknownPlanner(_))
    ));
}

fn with_epistemic<'a>(base: PlanRequest<'a>, epistemic: &'a [f32]) -> PlanRequest<'a> {
    let mut r = base;
    r.maps.epistemic = epistemic;
    r
}

#[test]
#[ignore = "a measurement: cargo test -p planner --test planners legs_against_compass -- --ignored --nocapture"]
fn legs_against_compass() {
    use planner::params::Actions;
    let mut diffs = Vec::new();
    for seed in 0..24 {
        let m = epistemic_only(seed);
        let legs = on_epistemic("mcts", seed);
        let mut compass = legs.clone();
        compass.mcts.actions = Actions::Compass;
        let mut few = legs.clone();
        few.mcts.simulations = 10;
        let run = |p: &PlannerParams| collected(&m, &run_mission(p, &m, 30.0));
        let (c, l, f) = (run(&compass), run(&legs), run(&few));
        let g = run(&on_epistemic("uncertainty_greedy", seed));
        let o = run(&on_epistemic("orienteering", seed));
        println!(
            "seed {seed}: compass {c:.4} legs {l:.4} legs with 10 simulations {f:.4} greedy {g:.4} orienteering {o:.4}"
        );
        diffs.push((l - c, l - f));
    }
    let n = diffs.len() as f64;
    let mean = |k: usize| diffs.iter().map(|d| [d.0, d.1][k]).sum::<f64>() / n;
    println!(
        "legs - compass: {:.4}; legs 2000 - 10 simulations: {:.4}",
        mean(0),
        mean(1)
    );
}

/// Cells within `radius` of a cell the mission observed.
fn swept(mission: &Mission, n: usize, radius: f64) -> usize {
    let seen: Vec<(usize, usize)> = (0..n * n)
        .filter(|&i| mission.observed()[i])
        .map(|i| (i / n, i % n))
        .collect();
    (0..n * n)
        .filter(|&i| seen.iter().any(|&o| distance(o, (i / n, i % n)) <= radius))
        .count()
}

#[test]
fn a_reward_swath_makes_the_lookahead_planners_sweep_wider() {
    // A 28 x 28 patch of uncertainty around the start, a model that learns nothing, 100 cells of
    // budget: with the cells a move crosses as its reward a plan runs its passes side by side;
    // with a swath of 3 cells it spaces them, so the track comes within 3 cells of more cells.
    let n = 100;
    let patch = |i: usize| (36..64).contains(&(i / n)) && (36..64).contains(&(i % n));
    let m = SyntheticMaps {
        size: n,
        mean: vec![0.0; n * n],
        epistemic: (0..n * n)
            .map(|i| if patch(i) { 1e-3 } else { 1e-6 })
            .collect(),
        aleatoric: vec![0.0; n * n],
        mission: Mission::new(n, (50, 50), 300.0, asv_core::Sampling::TrackLength).unwrap(),
    };
    for name in ["mcts", "orienteering"] {
        let track = params(name, 3);
        let mut swath = track.clone();
        swath.reward_halfwidth_cells = 3.0;
        let (a, b) = (
            run_mission(&track, &m, 100.0),
            run_mission(&swath, &m, 100.0),
        );
        let (a, b) = (swept(&a, n, 3.0), swept(&b, n, 3.0));
        assert!(
            b as f64 > 1.05 * a as f64,
            "{name}: {b} cells within 3 of the track with a swath of 3, {a} without"
        );
    }
}

#[test]
fn a_reward_swath_must_be_zero_or_at_least_a_cell_and_go_with_track_marks() {
    use asv_core::params::NodeParams;
    for bad in [0.5, -1.0, 21.0, f64::NAN] {
        let p = PlannerParams {
            reward_halfwidth_cells: bad,
            ..PlannerParams::default()
        };
        let err = p.validate().unwrap_err().to_string();
        assert!(err.contains("reward_halfwidth_cells"), "{bad}: {err}");
    }
    let mut p = PlannerParams {
        reward_halfwidth_cells: 2.0,
        ..PlannerParams::default()
    };
    assert!(p.validate().is_ok());
    p.mcts.visit_marks = planner::params::VisitMarks::Swath;
    let err = p.validate().unwrap_err().to_string();
    assert!(err.contains("mcts.visit_marks"), "{err}");
}

#[test]
fn by_default_the_lookahead_planners_search_like_greedy_until_they_read_oil() {
    // A mission on fixed maps whose model mean shows oil in one patch: with the shipped defaults
    // MCTS and orienteering take uncertainty greedy's waypoints until the vessel has read a cell
    // of that patch, and their own from then on.
    let n = 100;
    let oil = |i: usize| (60..66).contains(&(i / n)) && (60..66).contains(&(i % n));
    let m = SyntheticMaps {
        size: n,
        mean: (0..n * n).map(|i| if oil(i) { 0.5 } else { 0.0 }).collect(),
        epistemic: hot_spot(n, (63, 63), 6.0),
        aleatoric: vec![0.0; n * n],
        mission: Mission::new(n, (50, 50), 300.0, asv_core::Sampling::TrackLength).unwrap(),
    };
    for name in ["mcts", "orienteering"] {
        let mut p = params(name, 2);
        p.search_until_oil = PlannerParams::default().search_until_oil;
        assert!(p.search_until_oil);
        let greedy = params("uncertainty_greedy", 2);
        let (mut ours, mut greedy) = (build(&p), build(&greedy));
        let mut mission = Mission::new(n, (50, 50), 120.0, p.sensor_sampling).unwrap();
        let (mut searched, mut planned, mut own) = (0, 0, 0);
        for step in 0..200 {
            if mission.finished() {
                break;
            }
            let req = request(&m, &mission, step);
            let read_oil = (0..n * n).any(|i| mission.observed()[i] && oil(i));
            let plan = ours.plan(&req).unwrap();
            let greedy_plan = greedy.plan(&req).unwrap();
            if read_oil {
                planned += 1;
                own += usize::from(plan != greedy_plan);
            } else {
                assert_eq!(plan, greedy_plan, "{name} at step {step}");
                searched += 1;
            }
            mission.move_to(plan.waypoints[0]).unwrap();
        }
        // Once oil is read, the lookahead planner's own plans (not greedy's single waypoint).
        assert!(
            searched > 0 && own > 0,
            "{name}: {searched} searching, {planned} planning, {own} unlike greedy"
        );
    }
}
