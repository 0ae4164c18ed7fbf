//! `asv launch`: the four nodes as separate OS processes over DDS, one mission to the end of its
//! budget, watched by a monitor node that measures it against the ground truth (as `asv mission`
//! does in process) and times every stage.

use super::{write_file, write_json};
use crate::plot::{MapPicture, write_map_png};
use anyhow::{Context, Result, bail};
use asv_core::NodeParams;
use asv_core::grid::GridFrame;
use asv_mission::MissionSetup;
use asv_mission::summary::{BagSummary, LaunchSummary, Respawn};
use asv_msgs::topics;
use asv_runtime::Sub;
use asv_runtime::supervise::{Processes, node_binary};
use clap::Args;
use field_estimator::{FieldEstimatorParams, ModelKind, ObservationsDurability};
use indicatif::{ProgressBar, ProgressStyle};
use planner::PlannerParams;
use sensor_sim::SensorSimParams;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use waypoint_follower::WaypointFollowerParams;

mod memory;
mod monitor;
use memory::MemoryLog;
use monitor::Watch;

/// How long the nodes stay up after the mission's end, for the recorder to receive what is
/// still in flight.
const RECORDER_CATCH_UP: Duration = Duration::from_millis(1500);

/// The node executables, started in this order.
pub const NODES: [&str; 4] = [
    "sensor_sim",
    "waypoint_follower",
    "field_estimator",
    "planner",
];

#[derive(Args)]
pub struct LaunchArgs {
    /// Parameters: a directory of parameter files (scenario.yaml, field_estimator.yaml,
    /// planner.yaml, waypoint_follower.yaml; a missing file means defaults) or one ROS 2
    /// parameter file with a section per node.
    #[arg(default_value = "params")]
    params: PathBuf,
    /// Run directory, which is also the rosbag2 bag directory (default `bags/<run-id>`): the
    /// MCAP recording and metadata.yaml, summary.json, mission.png, params/ and logs/.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    choice: super::MissionChoice,
    /// Sim seconds per wall second.
    #[arg(long)]
    time_scale: Option<f64>,
    /// ROS namespace of the node set.
    #[arg(long, default_value = asv_runtime::dds::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Give up (and stop the nodes) after this many wall seconds.
    #[arg(long, default_value_t = 600.0)]
    timeout_s: f64,
    /// Where the node executables are (default: next to this `asv`).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// The nodes to start here, comma-separated (default: all four). Leave one out to run it on
    /// another computer of the network (with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and the
    /// parameter file this command writes to DIR/params/).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sensor_sim,waypoint_follower,field_estimator,planner"
    )]
    nodes: Vec<String>,
    /// Start a node again when it exits before the mission ends (as ros2 launch's respawn): the
    /// planner resumes its mission from its checkpoint, the others rejoin through DDS.
    #[arg(long)]
    respawn: bool,
    /// Serve the run live to the Foxglove app over its WebSocket protocol on ADDR:PORT (default
    /// 127.0.0.1:8765; another interface only when named).
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = asv_runtime::foxglove::DEFAULT_ADDR)]
    foxglove: Option<std::net::SocketAddr>,
}

/// Every node's resolved parameters for one mission.
pub struct NodeSet {
    pub sim: SensorSimParams,
    pub field_estimator: FieldEstimatorParams,
    pub planner: PlannerParams,
    pub follower: WaypointFollowerParams,
}

impl NodeSet {
    /// Loads the parameters and applies the command line, so that the node set runs the same
    /// mission as `asv mission` with the same options (seeds, start, budget).
    pub fn resolve(args: &LaunchArgs) -> Result<NodeSet> {
        let source = super::shipped(&args.params, "params");
        super::check_params_source(&source)?;
        let sim: Option<SensorSimParams> = super::node_params(&source, "scenario.yaml")?;
        let fe: Option<FieldEstimatorParams> = super::node_params(&source, "field_estimator.yaml")?;
        let pp: Option<PlannerParams> = super::node_params(&source, "planner.yaml")?;
        let wf: Option<WaypointFollowerParams> =
            super::node_params(&source, "waypoint_follower.yaml")?;
        if sim.is_none() && fe.is_none() && pp.is_none() && wf.is_none() {
            return Err(super::no_section(
                &source,
                "sensor_sim, field_estimator, planner or waypoint_follower",
            ));
        }
        let (mut sim, mut fe, mut pp, mut wf) = (
            sim.unwrap_or_default(),
            fe.unwrap_or_default(),
            pp.unwrap_or_default(),
            wf.unwrap_or_default(),
        );
        let seed = args.choice.apply(&mut fe, &mut pp);
        // The node is given the weights where they are (an absolute path when found elsewhere).
        super::locate_weights(&mut fe);
        // An estimator started elsewhere (`--nodes` without it) has weights of its own.
        let here = args.nodes.is_empty() || args.nodes.iter().any(|n| n == "field_estimator");
        if here
            && fe.model == ModelKind::Ensemble
            && let Some(why) = super::weights_missing(&fe.weights_dir)
        {
            anyhow::bail!(why);
        }
        sim.seed = seed;
        if let Some(t) = args.time_scale {
            sim.time_scale = t;
        }
        // The nodes get what the in-process mission of this seed would use.
        let mut setup = MissionSetup {
            sim,
            field_estimator: fe,
            planner: pp,
        };
        setup.planner = setup.planner_params(seed);
        let frame = GridFrame {
            size: setup.sim.scenario.grid_cells as usize,
            resolution: setup.sim.scenario.cell_size_m,
        };
        // The estimator's maps on the simulator's grid (a grid of its own set in its parameter
        // file is refused: the readings would fall elsewhere).
        let fe_frame = setup.field_estimator.frame();
        if fe_frame != frame && fe_frame != FieldEstimatorParams::default().frame() {
            anyhow::bail!(
                "field_estimator's grid ({} cells of {} m) is not the scenario's ({} cells of {} m): leave grid_cells and cell_size_m out of field_estimator.yaml or give the scenario's",
                fe_frame.size,
                fe_frame.resolution,
                frame.size,
                frame.resolution
            );
        }
        setup.field_estimator.grid_cells = setup.sim.scenario.grid_cells;
        setup.field_estimator.cell_size_m = frame.resolution;
        let (x, y) = frame.centre(MissionSetup::start(frame.size));
        wf.start_x_m = x;
        wf.start_y_m = y;
        setup.validate()?;
        wf.validate().context("waypoint_follower parameters")?;
        // One map frame on the Earth: the vessel's fix and the planner's geographic waypoints.
        if wf.map_origin != setup.planner.map_origin {
            anyhow::bail!(
                "map_origin differs between waypoint_follower ({:?}) and planner ({:?}): the vessel's fix and the geographic waypoints would not agree; give both the same",
                wf.map_origin,
                setup.planner.map_origin
            );
        }
        Ok(NodeSet {
            sim: setup.sim,
            field_estimator: setup.field_estimator,
            planner: setup.planner,
            follower: wf,
        })
    }

    /// Writes one ROS 2 parameter file per node into `dir`, each with `use_sim_time` (true
    /// where the run's time is the simulation's `/clock`).
    pub fn write(&self, dir: &Path, use_sim_time: bool) -> Result<()> {
        use asv_runtime::params::to_yaml;
        let files = [
            ("sensor_sim", to_yaml(&self.sim, use_sim_time)?),
            (
                "field_estimator",
                to_yaml(&self.field_estimator, use_sim_time)?,
            ),
            ("planner", to_yaml(&self.planner, use_sim_time)?),
            ("waypoint_follower", to_yaml(&self.follower, use_sim_time)?),
        ];
        for (node, text) in files {
            write_file(&dir.join(format!("{node}.yaml")), text.as_bytes())?;
        }
        Ok(())
    }
}

/// The directory of this executable (where cargo puts the node executables too).
fn own_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot locate the asv executable")?;
    Ok(exe
        .parent()
        .context("the asv executable has no directory")?
        .to_path_buf())
}

/// `bags/<UTC date>_<time>_<seed>`: where a run goes by default.
fn default_run_dir(seed: u64) -> PathBuf {
    let t = asv_runtime::Utc::now();
    PathBuf::from("bags").join(format!(
        "{:04}{:02}{:02}_{:02}{:02}{:02}_{seed}",
        t.year, t.month, t.day, t.hour, t.minute, t.second
    ))
}

/// The git revision of the working tree, if it is a git checkout.
fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(
            || "unknown".into(),
            |o| String::from_utf8_lossy(&o.stdout).trim().to_owned(),
        )
}

/// FNV-1a (64 bit) over the files of `dir` in name order: which weights a run used.
fn weights_hash(dir: &Path) -> String {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return "none".into();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in files {
        for b in f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
            .bytes()
            .chain(std::fs::read(&f).unwrap_or_default())
        {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("fnv1a64:{h:016x}")
}

pub fn run(args: LaunchArgs) -> Result<()> {
    let mut set = NodeSet::resolve(&args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(set.sim.seed));
    super::fresh_out(&out, super::MISSION_MARKERS)?;
    // Each node's checkpoint, new for every run: the planner's mission; the simulator's (a
    // respawned sensor_sim goes on with the next reading and its noise); the vessel's (a
    // respawned follower goes on from where the vessel was).
    set.planner.state_file = fresh_state_file(&out, "planner_state.json")?;
    set.sim.state_file = fresh_state_file(&out, "sensor_state.json")?;
    set.follower.state_file = fresh_state_file(&out, "follower_state.json")?;
    // The estimator's readings (a respawned estimator takes them back; sensor_sim keeps only the
    // last 500 for it, the ones the file may lack).
    set.field_estimator.state_file = fresh_state_file(&out, "estimator_readings.jsonl")?;
    let nodes = nodes_named(&args.nodes)?;
    // With the simulator here, the run's time is its /clock (as a ROS 2 launch file of a
    // simulation sets use_sim_time); without it, a vessel's nodes stamp with the system clock.
    let simulated = nodes.contains(&"sensor_sim");
    // The first waypoint waits for its readers: the vessel's (the simulated nodes here, or a
    // vessel of its own) and the monitor's two (its own and the recorder's).
    let vessel_readers = nodes
        .iter()
        .filter(|n| ["sensor_sim", "waypoint_follower"].contains(n))
        .count()
        .max(1);
    set.planner.watchdog.waypoint_subscribers = 2 + vessel_readers as u32;
    // ... and its first status for the monitor's two readers.
    set.planner.watchdog.status_subscribers = 2;
    // The vessel's first odometry waits for the recorder's /tf reader (its /odom reader may match
    // first: the bag would hold an odometry without its transform).
    if nodes.contains(&"waypoint_follower") {
        set.follower.tf_subscribers = 1;
        set.follower.start_wait_s = set.planner.watchdog.start_wait_s;
    }
    // Our simulator keeps every reading for late joiners: an estimator respawned mid-mission
    // takes them all again (a vessel's own sensor may not keep them: volatile then).
    if simulated {
        set.field_estimator.observations_durability = ObservationsDurability::TransientLocal;
        // ... and publishes the navigation map: the planner waits for it as long as for its
        // first waypoint's readers (over DDS Security the handshake with sensor_sim can take
        // longer than the default's 10 s; a planner that gave up would plan its first
        // decisions as if there were no land).
        let w = &mut set.planner.watchdog;
        w.navigation_map_s = w.navigation_map_s.max(w.start_wait_s);
    }
    let params_dir = out.join("params");
    set.write(&params_dir, simulated)?;
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => own_dir()?,
    };
    for node in &nodes {
        node_binary(&bin_dir, node)?;
    }
    let runtime = asv_runtime::client::runtime().context("cannot start the async runtime")?;
    let run = Run {
        args: &args,
        out: &out,
        set: &set,
        bin_dir: &bin_dir,
        params_dir: &params_dir,
        nodes: &nodes,
    };
    let summary = runtime.block_on(mission(&run))?;
    let written = write_json(&out.join("summary.json"), &summary);
    say(&summary, &out);
    let recording = summary.bag.as_ref().and_then(|b| b.error.clone());
    match (recording, written) {
        (None, Ok(())) => {}
        (None, Err(e)) => return Err(e),
        (Some(r), written) => bail!(
            "the recording stopped: {r}{} (the mission itself completed; `asv bag recover {}` rebuilds what was written)",
            written
                .err()
                .map_or(String::new(), |e| format!("; and {e:#}")),
            out.display()
        ),
    }
    Ok(())
}

/// `out/NAME` as a node's checkpoint file, with none left from an earlier run.
fn fresh_state_file(out: &Path, name: &str) -> Result<String> {
    let state = out.join(name);
    if state.exists() {
        std::fs::remove_file(&state)
            .with_context(|| format!("cannot remove {}", state.display()))?;
    }
    Ok(state.display().to_string())
}

/// The nodes `--nodes` names, each one of [`NODES`].
fn nodes_named(names: &[String]) -> Result<Vec<&'static str>> {
    names
        .iter()
        .map(|n| {
            NODES.iter().copied().find(|k| k == n).with_context(|| {
                format!("unknown node `{n}` (expected some of {})", NODES.join(", "))
            })
        })
        .collect()
}

/// The launch's result in one line.
fn say(summary: &LaunchSummary, out: &Path) {
    let p50 = summary.latency_ms.observation_to_waypoint.p50;
    println!(
        "launch {} + {} on scenario {}: {} decisions, final nRMSE {}, IoU {}, obs->waypoint p50 {} ms; wrote {}",
        summary.model,
        summary
            .planner_history
            .first()
            .map_or("?", |h| h.planner.as_str()),
        summary.seed,
        summary.decisions,
        metric(summary.final_nrmse),
        metric(summary.final_iou),
        p50.map_or("-".into(), |v| v.to_string()),
        out.display()
    );
}

/// A metric to four places, or "-" where there is none (no ground truth).
fn metric(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".into()
    }
}

/// The recorder started, the mission watched, the bag finished whatever happened to it.
async fn mission(run: &Run<'_>) -> Result<LaunchSummary> {
    let Run {
        args,
        out,
        set,
        params_dir,
        ..
    } = *run;
    let ns = args.namespace.as_str();
    let context = asv_runtime::client::context()?;
    let mut node = asv_runtime::client::node(&context, ns, "asv_launch")?;
    let truth_sub = Sub::new(&mut node, ns, topics::GROUND_TRUTH)?;
    // As deep as the recorder's streams (1,000: the participant's cache keeps the deepest
    // reader's depth of samples, taken or not, so a deeper one grows with the mission).
    let obs_sub = Sub::keeping(&mut node, ns, topics::OBSERVATIONS, Some(1000))?;
    // Every map, not only the latest: the first one (no observations) is the nRMSE normaliser.
    // A few seconds' worth, as the recorder keeps (this participant's topic cache holds the
    // deepest of its readers' depths of 160 kB maps, taken or not).
    let map_sub = Sub::keeping(&mut node, ns, topics::MAP, Some(64))?;
    let info_sub = Sub::keeping(&mut node, ns, topics::MAP_INFO, Some(1000))?;
    let wp_sub = Sub::keeping(&mut node, ns, topics::WAYPOINT, Some(10_000))?;
    let status_sub = Sub::keeping(&mut node, ns, topics::STATUS, Some(10_000))?;
    // The recording: every topic, from before the first node starts.
    let metadata = run_metadata(set, ns, params_dir)?;
    // The live view (held until the mission ends) is served what the recorder receives.
    let mut view = match args.foxglove {
        Some(addr) => {
            let view = asv_runtime::foxglove::LiveView::start(addr).await?;
            eprintln!(
                "Foxglove live view on ws://{} (in Foxglove: Open connection, Foxglove WebSocket)",
                view.addr()
            );
            Some(view)
        }
        None => None,
    };
    let recorder =
        asv_runtime::record::Recorder::start(&mut node, ns, out, metadata, view.as_mut())?;
    let spinner = node
        .spinner()
        .map_err(|e| anyhow::anyhow!("cannot start the spinner: {e:?}"))?;
    tokio::spawn(spinner.spin());
    // Whatever happens to the mission, the bag is completed.
    let result = watch(
        run,
        &context,
        Subs {
            truth_sub,
            obs_sub,
            map_sub,
            info_sub,
            wp_sub,
            status_sub,
        },
    )
    .await;
    // A recording that failed (a full disk) did not stop the mission: the summary says so.
    let recorded = recorder.finish(Duration::from_millis(500)).await;
    let mut summary = result?;
    summary.refused = asv_runtime::refused::so_far();
    summary.bag = Some(match recorded {
        Ok(topics) => BagSummary {
            dir: out.display().to_string(),
            messages: topics.iter().map(|t| (t.name.clone(), t.count)).collect(),
            error: None,
        },
        Err(e) => BagSummary {
            dir: out.display().to_string(),
            messages: BTreeMap::new(),
            error: Some(e.to_string()),
        },
    });
    Ok(summary)
}

/// The monitor's subscriptions.
struct Subs {
    truth_sub: Sub<asv_msgs::grid_map_msgs::GridMap>,
    obs_sub: Sub<asv_msgs::msg::Observation>,
    map_sub: Sub<asv_msgs::grid_map_msgs::GridMap>,
    info_sub: Sub<asv_msgs::msg::MapInfo>,
    wp_sub: Sub<asv_msgs::geometry_msgs::PoseStamped>,
    status_sub: Sub<asv_msgs::msg::MissionStatus>,
}

/// One launch: its command line, output, node set and where its nodes' files are.
struct Run<'a> {
    args: &'a LaunchArgs,
    out: &'a Path,
    set: &'a NodeSet,
    bin_dir: &'a Path,
    params_dir: &'a Path,
    nodes: &'a [&'static str],
}

/// Starts the nodes and follows the mission to its final status: what the summary says.
async fn watch(
    run: &Run<'_>,
    context: &asv_runtime::ros2_client::Context,
    subs: Subs,
) -> Result<LaunchSummary> {
    let Run {
        args,
        out,
        set,
        bin_dir,
        params_dir,
        nodes,
    } = *run;
    let Subs {
        truth_sub,
        obs_sub,
        map_sub,
        info_sub,
        wp_sub,
        status_sub,
    } = subs;
    let ns = args.namespace.as_str();
    let started = Instant::now();
    let mut procs = Processes::start(bin_dir, nodes, params_dir, &out.join("logs"), ns)?;
    let mut memory = MemoryLog::new(started);
    let bar = ProgressBar::new(1000).with_style(
        ProgressStyle::with_template(
            "launch [{bar:40}] {percent}% of the budget {msg} [{elapsed_precise}]",
        )
        .context("progress bar template")?,
    );
    bar.set_message("starting the nodes");
    let budget_m = set.planner.budget_cells * set.sim.scenario.cell_size_m;

    // The grid every node of this run shares (the estimator's maps and any ground truth are on it).
    let frame = GridFrame {
        size: set.sim.scenario.grid_cells as usize,
        resolution: set.sim.scenario.cell_size_m,
    };
    let n = frame.size;
    let mut w = Watch::new(frame, MissionSetup::start(n));
    // A simulated run is measured against its ground truth, which sensor_sim publishes first; a
    // vessel's run has one only where the vessel's own simulator publishes it (then measured
    // too), else its summary has no nRMSE or IoU.
    if nodes.contains(&"sensor_sim") {
        first_truth(
            &truth_sub,
            &mut w,
            &mut procs,
            args.respawn,
            &out.join("logs"),
        )
        .await?;
    }
    let deadline = started + Duration::from_secs_f64(args.timeout_s);
    let mut poll = tokio::time::interval(Duration::from_millis(200));
    let mut interrupted = std::pin::pin!(asv_runtime::shutdown_signal());
    while !w.done() {
        tokio::select! {
            t = truth_sub.next() => if let Err(e) = w.take_truth(&t) {
                bar.suspend(|| truth_sub.refuse(format_args!("the monitor ignored a ground truth: {e:#}")));
            },
            o = obs_sub.next() => w.observation(&o, Instant::now()),
            m = map_sub.next() => match w.map(&m, Instant::now())? {
                Ok(()) => bar.set_message(w.progress()),
                Err(e) => bar.suspend(|| map_sub.refuse(format_args!("the monitor ignored a map: {e}"))),
            },
            i = info_sub.next() => w.model_ms(i.model_ms),
            p = wp_sub.next() => w.waypoint(&p, Instant::now()),
            s = status_sub.next() => {
                bar.set_position(((1.0 - s.budget_left_m / budget_m.max(1e-9)) * 1000.0).clamp(0.0, 1000.0) as u64);
                w.status(s);
            }
            s = &mut interrupted => bail!("{s}: the mission was interrupted (the bag keeps what was recorded)"),
            _ = poll.tick() => {
                procs.check(args.respawn)?;
                memory.sample(&procs, Instant::now());
                if Instant::now() > deadline {
                    bail!("the mission did not finish within {} s (logs in {})", args.timeout_s, out.join("logs").display());
                }
            }
        }
    }
    bar.finish();
    // The last samples (the final status, the last map) may still be on their way to the
    // recorder, or waiting for a reliable resend: their writers must be alive for that, so the
    // nodes stop only after a moment (a bag missed the final status once without it).
    tokio::time::sleep(RECORDER_CATCH_UP).await;
    procs.stop(Duration::from_secs(3));
    let wall_s = started.elapsed().as_secs_f64();
    let Some(done) = w.finished.clone() else {
        bail!("the mission ended without a final status");
    };
    let (_, final_nrmse) = w.nrmse().unwrap_or((f64::NAN, f64::NAN));
    write_picture(set, &w, final_nrmse, w.iou(), &out.join("mission.png"))?;
    memory.write(out);
    Ok(summary(
        run,
        context.domain_id(),
        w,
        done,
        &procs,
        &memory,
        wall_s,
    ))
}

/// Gives `w` the ground truth sensor_sim publishes first (one that does not fit the run's grid
/// is said and passed over); an error when none comes within 60 s or a node fails meanwhile.
async fn first_truth(
    truth_sub: &Sub<asv_msgs::grid_map_msgs::GridMap>,
    w: &mut Watch,
    procs: &mut Processes,
    respawn: bool,
    logs: &Path,
) -> Result<()> {
    let started = Instant::now();
    loop {
        tokio::select! {
            m = truth_sub.next() => match w.take_truth(&m) {
                Ok(()) => return Ok(()),
                Err(e) => truth_sub.refuse(format_args!("the monitor ignored a ground truth: {e:#}")),
            },
            () = tokio::time::sleep(Duration::from_millis(200)) => {
                procs.check(respawn)?;
                if started.elapsed() > Duration::from_secs(60) {
                    bail!("no ground truth from sensor_sim within 60 s (logs in {})", logs.display());
                }
            }
        }
    }
}

/// The launch's summary: the run's set-up, the monitor's account of the mission that ended with
/// `done`, the respawns and the memory use.
fn summary(
    run: &Run<'_>,
    ros_domain_id: u16,
    w: Watch,
    done: asv_msgs::msg::MissionStatus,
    procs: &Processes,
    memory: &MemoryLog,
    wall_s: f64,
) -> LaunchSummary {
    let set = run.set;
    // Without a ground truth: NaN, which the summary writes as null.
    let (final_rmse, final_nrmse) = w.nrmse().unwrap_or((f64::NAN, f64::NAN));
    LaunchSummary {
        seed: set.sim.seed,
        model: set.field_estimator.model,
        planner: set.planner.algorithm,
        budget_cells: set.planner.budget_cells,
        time_scale: set.sim.time_scale,
        namespace: run.args.namespace.clone(),
        ros_domain_id,
        decisions: done.step,
        observations: w.map_count,
        distance_cells: done.distance_travelled_m / w.frame.resolution,
        final_rmse,
        final_nrmse,
        final_iou: w.iou(),
        wall_s,
        latency_ms: w.latencies(),
        final_map_layer_sums: w.map_sums,
        planner_history: w.history,
        respawned: procs
            .respawned
            .iter()
            .map(|(n, s)| Respawn {
                node: (*n).to_owned(),
                exit: s.clone(),
            })
            .collect(),
        statuses: w.decisions,
        path: w.path,
        bag: None,
        memory: memory.summary(),
        refused: BTreeMap::new(),
    }
}

/// `mission.png`: the path over the ground truth (the simulated scenario's land), or over the
/// final map when there is no truth. A picture that cannot be written (a full disk) is said, and
/// the summary still made.
fn write_picture(
    set: &NodeSet,
    w: &Watch,
    final_nrmse: f64,
    final_iou: f64,
    file: &Path,
) -> Result<()> {
    let n = w.frame.size;
    let observed = w.observed_cells();
    let scenario = sensor_sim::generate(&set.sim.scenario, set.sim.seed)?;
    let (values, water, what) = match &w.truth {
        Some(t) => (
            t,
            Some(&scenario.land.water),
            format!(
                "scenario {} (nRMSE {final_nrmse:.3}, IoU {final_iou:.3})",
                set.sim.seed
            ),
        ),
        None => (&w.mean, None, "final map, no ground truth".to_owned()),
    };
    if let Err(e) = write_map_png(
        &MapPicture {
            title: format!(
                "Launch: {} + {}, {what}",
                set.field_estimator.model, set.planner.algorithm
            ),
            size: n,
            values,
            water: water.map(Vec::as_slice),
            marker: Some((MissionSetup::start(n), "start".into())),
            arrow: None,
            observed: &observed,
            path: &w.path,
            colour_bar_label: "normalised oil concentration".into(),
        },
        file,
    ) {
        tracing::error!("{e:#}");
    }
    Ok(())
}

/// The bag's metadata records: `asv_run` (git revision, seed, namespace, command line, weights
/// hash) and `asv_params` (every node's parameter file as written), which `asv reevaluate` reads.
fn run_metadata(
    set: &NodeSet,
    ns: &str,
    params_dir: &Path,
) -> Result<BTreeMap<String, BTreeMap<String, String>>> {
    let run_meta = BTreeMap::from([
        ("git_revision".to_owned(), git_revision()),
        ("seed".to_owned(), set.sim.seed.to_string()),
        ("namespace".to_owned(), ns.to_owned()),
        (
            "command".to_owned(),
            std::env::args().collect::<Vec<_>>().join(" "),
        ),
        (
            "weights_hash".to_owned(),
            weights_hash(Path::new(&set.field_estimator.weights_dir)),
        ),
    ]);
    let mut node_params = BTreeMap::new();
    for node_name in NODES {
        let file = params_dir.join(format!("{node_name}.yaml"));
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        node_params.insert(node_name.to_owned(), text);
    }
    Ok(BTreeMap::from([
        ("asv_run".to_owned(), run_meta),
        ("asv_params".to_owned(), node_params),
    ]))
}
