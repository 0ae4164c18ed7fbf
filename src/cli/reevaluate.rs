//! `asv reevaluate BAG`: the field estimator and the planner re-run in process on a recorded
//! run's observations, decision by decision along the recorded path. With the recorded
//! parameters it reproduces the recorded maps and waypoints (a determinism check of the node
//! set); with another model or planner it says how the maps and decisions would have differed.

use super::{write_file, write_json};
use crate::plot::{LinePanel, write_lines_png};
use anyhow::{Context, Result, bail};
use asv_core::grid::GridFrame;
use asv_mission::episode;
use asv_msgs::RosMessage;
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::{MissionStatus, Observation};
use asv_runtime::bag;
use clap::Args;
use field_estimator::{FieldEstimatorParams, ModelKind, Sample};
use planner::{Mission, Planner, PlannerParams};
use std::path::{Path, PathBuf};
use waypoint_follower::WaypointFollowerParams;

#[derive(Args)]
pub struct ReevaluateArgs {
    /// The bag of an `asv launch` run (directory or .mcap).
    bag: PathBuf,
    /// Field model to use instead of the recorded one.
    #[arg(long)]
    model: Option<ModelKind>,
    /// Planner to use instead of the recorded one(s).
    #[arg(long)]
    planner: Option<planner::Algorithm>,
    /// Weights directory for the ensemble (default: the recorded one).
    #[arg(long)]
    weights_dir: Option<String>,
    /// Output directory: reevaluation.json, steps.csv, reevaluation.png.
    #[arg(long)]
    out: PathBuf,
}

/// A recorded map: its observation count and layers.
struct RecordedMap {
    count: u64,
    mean: Vec<f32>,
}

#[derive(Default)]
struct Recorded {
    truth: Option<GridMap>,
    navigation: Option<GridMap>,
    observations: Vec<Observation>,
    maps: Vec<GridMap>,
    waypoints: Vec<(f64, f64)>,
    statuses: Vec<MissionStatus>,
    undecodable: usize,
}

impl Recorded {
    fn take(&mut self, m: &bag::BagMessage) {
        let ok = match m.topic.rsplit('/').next().unwrap_or("") {
            "ground_truth" => GridMap::from_cdr(&m.data)
                .map(|g| self.truth = Some(g))
                .is_ok(),
            "navigation_map" => GridMap::from_cdr(&m.data)
                .map(|g| self.navigation = Some(g))
                .is_ok(),
            "observations" => Observation::from_cdr(&m.data)
                .map(|o| self.observations.push(o))
                .is_ok(),
            "map" => GridMap::from_cdr(&m.data)
                .map(|g| self.maps.push(g))
                .is_ok(),
            "waypoint" => asv_msgs::geometry_msgs::PoseStamped::from_cdr(&m.data)
                .map(|p| self.waypoints.push((p.pose.position.x, p.pose.position.y)))
                .is_ok(),
            "status" => MissionStatus::from_cdr(&m.data)
                .map(|s| self.statuses.push(s))
                .is_ok(),
            _ => true,
        };
        self.undecodable += usize::from(!ok);
    }

    /// The readings in sequence order, as samples on `frame` (one off it: a cell past the grid,
    /// which every model rejects); a gap in the sequence is an error naming it.
    fn samples(&mut self, frame: &GridFrame) -> Result<Vec<Sample>> {
        let n = frame.size;
        self.observations.sort_by_key(|o| o.sequence);
        if let Some((i, o)) = self
            .observations
            .iter()
            .enumerate()
            .find(|(i, o)| o.sequence != *i as u64)
        {
            bail!(
                "the bag misses observation {i} (next recorded: {})",
                o.sequence
            );
        }
        Ok(self
            .observations
            .iter()
            .map(|o| Sample {
                cell: frame.cell(o.position.x, o.position.y).unwrap_or((n, n)),
                value: o.value,
            })
            .collect())
    }

    /// The decisions, one per step, each with its waypoint in `waypoints` (resends removed).
    fn decisions(&mut self, report: &bag::BagReport) -> Result<Vec<MissionStatus>> {
        // One decision per step: a planner killed after publishing a decision's status but
        // before checkpointing its move decides that step again when respawned; the last status
        // counts.
        let mut decisions: Vec<MissionStatus> = Vec::new();
        for s in self.statuses.iter().filter(|s| !s.finished) {
            match decisions.last_mut() {
                Some(last) if last.step == s.step => *last = s.clone(),
                _ => decisions.push(s.clone()),
            }
        }
        // The planner sends a waypoint again when the vessel or the map makes no progress (its
        // watchdog) and after a respawn; a decision never picks the cell the vessel is in, so a
        // waypoint equal to the one before it is such a repeat, not a decision.
        self.waypoints.dedup();
        // The recording (or the planner) stopped between a decision's status and its waypoint.
        if decisions.len() == self.waypoints.len() + 1 {
            eprintln!(
                "warning: the last decision has no waypoint in {}{}; reevaluating the {} decisions before it",
                report.file,
                if report.complete {
                    ""
                } else {
                    " (the recording was cut)"
                },
                self.waypoints.len()
            );
            decisions.pop();
        }
        if decisions.len() > self.waypoints.len() {
            bail!(
                "the bag has {} decisions but {} waypoints",
                decisions.len(),
                self.waypoints.len()
            );
        }
        Ok(decisions)
    }
}

pub fn run(args: ReevaluateArgs) -> Result<()> {
    super::fresh_out(&args.out, &["reevaluation.json"])?;
    let (report, mut rec) = read_recording(&args.bag)?;
    let (mut fe, pp, wf, compass_added) = recorded_params(&report)?;
    let recorded_model = fe.model;
    if let Some(m) = args.model {
        fe.model = m;
    }
    if let Some(w) = &args.weights_dir {
        fe.weights_dir.clone_from(w);
    }
    super::locate_weights(&mut fe);
    asv_core::NodeParams::validate(&fe).context("--model")?;

    let truth_map = rec.truth.as_ref().context("the bag has no ground truth")?;
    let frame = GridFrame::of(truth_map)?;
    let n = frame.size;
    let truth = frame.layer(truth_map, "ground_truth")?;
    let samples = rec.samples(&frame)?;
    let mut recorded_maps: Vec<RecordedMap> = Vec::new();
    for m in &rec.maps {
        recorded_maps.push(RecordedMap {
            count: frame.readings(m)?,
            mean: frame.layer(m, "mean")?,
        });
    }
    let start = frame
        .cell(wf.start_x_m, wf.start_y_m)
        .context("the recorded start is off the map")?;
    // Land, as the planner knew it (a bag recorded before 2026-12-18 has no navigation map: its
    // planner knew of none either).
    let water = match &rec.navigation {
        Some(m) => frame.water(m).context("the recorded navigation map")?,
        None => {
            eprintln!(
                "note: {} has no navigation map; every cell is water, as it was for its planner",
                report.file
            );
            vec![true; n * n]
        }
    };
    let decisions = rec.decisions(&report)?;
    let replays_mcts = match args.planner {
        Some(a) => a == planner::Algorithm::Mcts,
        None => decisions.iter().any(|d| d.active_planner == "mcts"),
    };
    if compass_added && replays_mcts {
        eprintln!(
            "note: {} predates `mcts.actions` (2026-12-21): its MCTS is replayed with `actions: compass`, the only MCTS then",
            report.file
        );
    }
    let mut model = super::build_model(&fe)?;
    let mut mission =
        Mission::new(n, start, pp.budget_cells, pp.sensor_sampling)?.with_water(water)?;
    let replay = Replay {
        file: &report.file,
        frame,
        truth,
        samples,
        recorded_maps,
        waypoints: &rec.waypoints,
    };
    let tally = replay.decide(&decisions, model.as_mut(), &mut mission, args.planner, &pp)?;
    let outcome = Outcome {
        file: &report.file,
        recorded_model,
        model: fe.model,
        navigation_map: rec.navigation.is_some(),
        decisions: decisions.len(),
    };
    outcome.write(&args, tally)
}

/// Reads the bag: what a replay needs, a truncated bag's readable part (said), and an error when
/// a message does not decode as its type.
fn read_recording(path: &Path) -> Result<(bag::BagReport, Recorded)> {
    let mut rec = Recorded::default();
    let report = bag::read(path, |m| rec.take(m))?;
    if !report.complete {
        eprintln!(
            "warning: {} is truncated (no footer); using its {} readable messages (`asv bag recover` makes it whole)",
            report.file,
            report.messages()
        );
    }
    if rec.undecodable > 0 {
        bail!(
            "{} messages of {} do not decode as their types",
            rec.undecodable,
            report.file
        );
    }
    Ok((report, rec))
}

/// What a replay found, beside its decisions' tally.
struct Outcome<'a> {
    file: &'a str,
    recorded_model: ModelKind,
    model: ModelKind,
    navigation_map: bool,
    decisions: usize,
}

impl Outcome<'_> {
    /// Writes `reevaluation.json`, `steps.csv` and the picture, and says in a line whether the
    /// recording was reproduced (or, with another model or planner, how often it agreed).
    fn write(&self, args: &ReevaluateArgs, tally: Tally) -> Result<()> {
        let Tally {
            rows,
            agree,
            compared,
            max_diff,
        } = tally;
        let total = self.decisions;
        let planner = args
            .planner
            .map_or_else(|| "as recorded".into(), |a| a.to_string());
        // Decisions whose recorded map (the one with the same reading count) was found: a step
        // without one compares no map, so it cannot count as reproduced.
        let reproduced = agree == total && compared == total && max_diff <= 1e-5;
        let summary = serde_json::json!({
            "bag": self.file,
            "recorded_model": self.recorded_model,
            "model": self.model,
            "navigation_map": self.navigation_map,
            "planner": planner,
            "decisions": total,
            "same_waypoint": agree,
            "max_mean_difference": max_diff,
            "maps_compared": compared,
            "reproduces_the_recording": reproduced,
            "steps": rows,
        });
        write_json(&args.out.join("reevaluation.json"), &summary)?;
        write_steps(args, &rows, self.recorded_model, self.model)?;
        if args.model.is_none() && args.planner.is_none() {
            println!(
                "{}: {agree}/{total} waypoints identical, {compared}/{total} maps compared, largest map difference {max_diff:.2e} -> {}",
                self.file,
                if reproduced {
                    "the recording is reproduced"
                } else {
                    "NOT reproduced"
                }
            );
        } else {
            println!(
                "{}: model {} / planner {planner} would have chosen the recorded waypoint at {agree} of {total} decisions (largest difference of the mean maps {max_diff:.3}); wrote {}",
                self.file,
                self.model,
                args.out.display()
            );
        }
        Ok(())
    }
}

/// What replaying the recorded decisions needs from the bag.
struct Replay<'a> {
    file: &'a str,
    frame: GridFrame,
    truth: Vec<f32>,
    samples: Vec<Sample>,
    recorded_maps: Vec<RecordedMap>,
    waypoints: &'a [(f64, f64)],
}

/// How the replayed decisions compare with the recorded ones.
struct Tally {
    rows: Vec<serde_json::Value>,
    agree: usize,
    compared: usize,
    max_diff: f32,
}

impl Replay<'_> {
    /// Each recorded decision taken again by `model` and the planner (`chosen`, else the one the
    /// status names) on the map of the same readings, along the recorded path.
    fn decide(
        &self,
        decisions: &[MissionStatus],
        model: &mut dyn field_estimator::FieldModel,
        mission: &mut Mission,
        chosen: Option<planner::Algorithm>,
        pp: &PlannerParams,
    ) -> Result<Tally> {
        let mut planner: Option<(planner::Algorithm, Box<dyn Planner>)> = None;
        let n = self.frame.size;
        let prior = model.estimate(&[], n)?;
        let normaliser = asv_core::metrics::nrmse_normaliser(&self.truth, &prior.mean);
        let mut rows = Vec::new();
        let (mut agree, mut max_diff, mut compared) = (0usize, 0.0f32, 0usize);
        for (k, status) in decisions.iter().enumerate() {
            let count = usize::try_from(status.observation_count)
                .unwrap_or(usize::MAX)
                .min(self.samples.len());
            let maps = model.estimate(&self.samples[..count], n)?;
            let algorithm: planner::Algorithm = match &chosen {
                Some(a) => *a,
                None => status
                    .active_planner
                    .parse()
                    .with_context(|| format!("decision {k}'s status in {}", self.file))?,
            };
            // The planner of the last decision, or a new one when the recorded planner changed.
            let p = match &mut planner {
                Some((a, p)) if *a == algorithm => p,
                slot => {
                    let params = PlannerParams {
                        algorithm,
                        ..pp.clone()
                    };
                    &mut slot.insert((algorithm, planner::build(&params))).1
                }
            };
            let req = mission.request(episode::planner_maps(&maps), k as u32);
            let ours = p.plan(&req)?.waypoints.first().copied();
            let (wx, wy) = self.waypoints[k];
            let recorded = self
                .frame
                .cell(wx, wy)
                .context("a recorded waypoint is off the map")?;
            agree += usize::from(ours == Some(recorded));
            let rec_map = self
                .recorded_maps
                .iter()
                .rev()
                .find(|m| m.count == count as u64);
            let diff = rec_map.map(|m| {
                m.mean
                    .iter()
                    .zip(&maps.mean)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, f32::max)
            });
            if let Some(d) = diff {
                max_diff = max_diff.max(d);
                compared += 1;
            }
            let nrmse =
                episode::rmse_unobserved(&self.truth, &maps.mean, mission.observed()) / normaliser;
            let rec_nrmse = rec_map.map(|m| {
                episode::rmse_unobserved(&self.truth, &m.mean, mission.observed()) / normaliser
            });
            rows.push(serde_json::json!({
                "step": k,
                "observations": count,
                "recorded_planner": status.active_planner,
                "planner": algorithm,
                "recorded_waypoint": recorded,
                "waypoint": ours,
                "same_waypoint": ours == Some(recorded),
                "max_mean_difference": diff,
                "nrmse": nrmse,
                "recorded_nrmse": rec_nrmse,
            }));
            // Along the recorded path, so that every later decision is compared on the same state.
            mission.move_to(recorded)?;
        }
        Ok(Tally {
            rows,
            agree,
            compared,
            max_diff,
        })
    }
}

/// The node parameters the bag's `asv_params` metadata record holds (as `asv launch` wrote them), and
/// whether its MCTS section predates `actions` (then `compass`, see [`with_mcts_actions`]).
fn recorded_params(
    report: &bag::BagReport,
) -> Result<(
    FieldEstimatorParams,
    PlannerParams,
    WaypointFollowerParams,
    bool,
)> {
    let params = report.metadata.get("asv_params").with_context(|| {
        format!(
            "{} has no `asv_params` metadata record: it was not recorded by asv launch",
            report.file
        )
    })?;
    let text = |node: &str| {
        params
            .get(node)
            .with_context(|| format!("the bag records no parameters for {node}"))
    };
    let source = format!("{} (asv_params)", report.file);
    let (planner, compass_added) = with_mcts_actions(text("planner")?, &source)?;
    Ok((
        asv_runtime::params::from_yaml_str(text("field_estimator")?, &source)?,
        asv_runtime::params::from_yaml_str(&planner, &source)?,
        asv_runtime::params::from_yaml_str(text("waypoint_follower")?, &source)?,
        compass_added,
    ))
}

/// The planner's recorded parameters as they were meant: a bag recorded before MCTS had legs
/// (2026-12-21) has an `mcts` section without `actions`, and its MCTS moved by compass steps,
/// which the default (`legs`) would not replay. Such a section gets `actions: compass`; the text
/// and whether it was changed.
fn with_mcts_actions(text: &str, source: &str) -> Result<(String, bool)> {
    fn add(v: &mut serde_yaml::Value) -> bool {
        let Some(map) = v.as_mapping_mut() else {
            return false;
        };
        let mut added = false;
        for (key, value) in map.iter_mut() {
            if key.as_str() == Some("mcts")
                && let Some(mcts) = value.as_mapping_mut()
            {
                if !mcts.contains_key("actions") {
                    mcts.insert("actions".into(), "compass".into());
                    added = true;
                }
            } else {
                added |= add(value);
            }
        }
        added
    }
    let mut value: serde_yaml::Value = serde_yaml::from_str(text)
        .with_context(|| format!("{source}: the planner's parameters"))?;
    if !add(&mut value) {
        return Ok((text.to_owned(), false));
    }
    Ok((serde_yaml::to_string(&value)?, true))
}

/// `steps.csv` and `reevaluation.png`: each decision's result, and the nRMSE recorded and
/// re-evaluated over the decisions.
fn write_steps(
    args: &ReevaluateArgs,
    rows: &[serde_json::Value],
    recorded_model: ModelKind,
    model: ModelKind,
) -> Result<()> {
    let mut csv = String::from(
        "step,observations,recorded_planner,planner,same_waypoint,max_mean_difference,nrmse,recorded_nrmse\n",
    );
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r["step"],
            r["observations"],
            r["recorded_planner"].as_str().unwrap_or(""),
            r["planner"].as_str().unwrap_or(""),
            r["same_waypoint"],
            r["max_mean_difference"],
            r["nrmse"],
            r["recorded_nrmse"]
        ));
    }
    write_file(&args.out.join("steps.csv"), csv.as_bytes())?;
    let line = |key: &str| -> Vec<(f64, f64, f64)> {
        rows.iter()
            .filter_map(|r| Some((r["step"].as_f64()?, r[key].as_f64()?, 0.0)))
            .collect()
    };
    write_lines_png(
        &[LinePanel {
            title: format!("Re-evaluation of {}", args.bag.display()),
            x_desc: "decision step".into(),
            y_desc: "nRMSE over unobserved cells".into(),
            y_max: None,
            series: vec![
                (
                    format!("recorded ({recorded_model})"),
                    line("recorded_nrmse"),
                ),
                (format!("re-evaluated ({model})"), line("nrmse")),
            ],
        }],
        &args.out.join("reevaluation.png"),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::with_mcts_actions;

    #[test]
    fn a_bag_from_before_legs_replays_its_mcts_by_compass_and_a_newer_one_as_recorded() {
        let old = "planner:\n  ros__parameters:\n    algorithm: mcts\n    mcts:\n      simulations: 2000\n";
        let (text, added) = with_mcts_actions(old, "old.mcap").unwrap();
        assert!(added);
        let p: planner::PlannerParams =
            asv_runtime::params::from_yaml_str(&text, "old.mcap").unwrap();
        assert_eq!(p.mcts.actions, planner::params::Actions::Compass);
        assert_eq!(p.mcts.simulations, 2000);

        let new =
            "planner:\n  ros__parameters:\n    algorithm: mcts\n    mcts:\n      actions: legs\n";
        let (text, added) = with_mcts_actions(new, "new.mcap").unwrap();
        assert!(!added);
        assert_eq!(text, new);
        let p: planner::PlannerParams =
            asv_runtime::params::from_yaml_str(&text, "new.mcap").unwrap();
        assert_eq!(p.mcts.actions, planner::params::Actions::Legs);

        assert!(with_mcts_actions("planner: [unclosed", "bad.mcap").is_err());
    }
}
