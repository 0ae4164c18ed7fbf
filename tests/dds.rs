//! The node set over real DDS: the four node processes started by `asv launch`, parameters set
//! through the rcl_interfaces services by `asv param`, and an independent DDS implementation
//! (Eclipse Cyclone DDS, Python) on both ends of our topics.
//!
//! Every test stays on this computer (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: every locator is
//! 127.0.0.1) on a ROS domain of its own, and has hard timeouts.
#![allow(clippy::unwrap_used)]

mod common;

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `asv` with the environment of a private domain.
/// The suite's tests run two at a time; the heaviest (a flood beside the mission, 10,000
/// readings a second from two peer processes) runs alone, so that it does not starve the
/// others' missions of their timing (a live swap must land mid-mission).
static SUITE: std::sync::RwLock<()> = std::sync::RwLock::new(());

fn sharing() -> std::sync::RwLockReadGuard<'static, ()> {
    SUITE
        .read()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn alone() -> std::sync::RwLockWriteGuard<'static, ()> {
    SUITE
        .write()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn asv(domain: u16) -> Command {
    let mut c = common::asv();
    on_domain(&mut c, domain);
    c
}

/// `c` on `domain`, its discovery kept to this host, rustdds's own logging off.
fn on_domain(c: &mut Command, domain: u16) -> &mut Command {
    c.env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RUST_LOG", "warn,rustdds=off,ros2_client=error")
}

/// The node executables next to `asv` (tests/run.sh builds them with `cargo build --workspace --bins`).
fn bin_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_BIN_EXE_asv"))
        .parent()
        .unwrap()
        .to_path_buf();
    for node in [
        "sensor_sim",
        "waypoint_follower",
        "field_estimator",
        "planner",
    ] {
        assert!(
            dir.join(node).is_file(),
            "node executable {node} missing in {}: build with `cargo build --workspace --bins` (tests/run.sh does)",
            dir.display()
        );
    }
    dir
}

/// Waits for `child` at most `limit`; kills it and fails the test past that.
fn wait_with_timeout(mut child: Child, limit: Duration, what: &str) -> Output {
    let until = Instant::now() + limit;
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{what} ran past {limit:?}:\n{}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn launch(domain: u16, out: &Path, extra: &[&str]) -> Child {
    launch_model(domain, out, "myopic", extra)
}

fn launch_model(domain: u16, out: &Path, model: &str, extra: &[&str]) -> Child {
    launch_command(domain, out, model, extra).spawn().unwrap()
}

fn launch_command(domain: u16, out: &Path, model: &str, extra: &[&str]) -> Command {
    let mut c = asv(domain);
    c.args(["launch", "--model", model, "--timeout-s", "150", "--out"])
        .arg(out)
        .arg("--bin-dir")
        .arg(bin_dir())
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// SIGKILLs the node `node` of the launch in `out` (found by its parameter file): no chance to
/// clean up.
fn kill_node(out: &Path, node: &str) {
    let file = out.join("params").join(format!("{node}.yaml"));
    let killed = Command::new("pkill")
        .args(["-KILL", "-f"])
        .arg(file.to_str().unwrap())
        .status()
        .unwrap();
    assert!(killed.success(), "no {node} process to kill");
}

/// `asv bag info --json` of a bag.
fn bag_info(bag: &Path) -> Value {
    let info = common::asv()
        .args(["bag", "info", "--json"])
        .arg(bag)
        .output()
        .unwrap();
    ok(&info, "asv bag info");
    serde_json::from_slice(&info.stdout).unwrap()
}

/// The node processes of the launch in `out` (found by their parameter files) still running
/// after waiting up to `limit` for them to go: their `pgrep` lines, empty when none.
fn nodes_left_after(out: &Path, limit: Duration) -> String {
    let until = Instant::now() + limit;
    loop {
        let left = Command::new("pgrep")
            .args(["-f"])
            .arg(out.join("params").to_str().unwrap())
            .output()
            .unwrap();
        let left = String::from_utf8_lossy(&left.stdout).into_owned();
        if left.is_empty() || Instant::now() > until {
            return left;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn summary(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

/// The summary of `asv mission --model myopic ARGS --out DIR`: what a launch is compared with.
fn myopic_mission(dir: &Path, args: &[&str]) -> Value {
    let out = common::asv()
        .args(["mission", "--model", "myopic"])
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    ok(&out, "asv mission");
    summary(dir)
}

/// The same mission in `l` (`what`: a launch of some kind) and `m` (in process): the same
/// decisions and readings, and `keys` equal to float round-off.
fn assert_same_mission(what: &str, l: &Value, m: &Value, keys: &[&str]) {
    assert_eq!(l["decisions"], m["decisions"], "{what}: decisions");
    assert_eq!(l["observations"], m["observations"], "{what}: readings");
    for key in keys {
        let (a, b) = (l[key].as_f64().unwrap(), m[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{key}: {what} {a} vs in process {b}"
        );
    }
}

/// Every line above INFO in the node logs under `logs` (terminal colours removed), for a failure's
/// message.
fn warnings(logs: &Path) -> String {
    let mut out = String::new();
    for entry in std::fs::read_dir(logs).unwrap().flatten() {
        let text = std::fs::read_to_string(entry.path()).unwrap_or_default();
        for line in text.lines().filter(|l| !l.contains(" INFO ")) {
            let plain = without_colours(line);
            out.push_str(&format!(
                "{}: {plain}\n",
                entry.file_name().to_string_lossy()
            ));
        }
    }
    out
}

/// `text` without the terminal colours (ESC [ ... m) that tracing writes.
fn without_colours(text: &str) -> String {
    let mut plain = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            chars.by_ref().find(|&c| c == 'm');
        } else {
            plain.push(c);
        }
    }
    plain
}

/// The summary.json of an `asv launch` run, which must read back whole as the typed summary.
fn launch_summary(dir: &Path) -> Value {
    let bytes = std::fs::read(dir.join("summary.json")).unwrap();
    let typed: asv_mission::summary::LaunchSummary = serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{} is not a launch summary: {e}", dir.display()));
    assert!(typed.bag.is_some(), "a launch summary without its bag");
    serde_json::from_slice(&bytes).unwrap()
}

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_mission_through_the_nodes_is_the_in_process_mission() {
    let _suite = sharing();
    let tmp = tempfile::tempdir().unwrap();
    let seed = (1u64 << 33) + 3;
    let args = [
        "--planner",
        "value_greedy",
        "--budget",
        "40",
        "--seed",
        &seed.to_string(),
    ];
    let child = launch(121, &tmp.path().join("launch"), &args);
    let out = wait_with_timeout(child, Duration::from_secs(180), "asv launch");
    ok(&out, "asv launch");
    let m = myopic_mission(&tmp.path().join("mission"), &args);
    let l = launch_summary(&tmp.path().join("launch"));
    // Same decisions, same readings, same maps: the metrics agree to float round-off.
    assert_same_mission(
        "launch",
        &l,
        &m,
        &["final_nrmse", "final_iou", "final_rmse", "distance_cells"],
    );
    // Every decision reported once, in order, the last one finishing the mission.
    let steps: Vec<u64> = l["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["step"].as_u64().unwrap())
        .collect();
    assert_eq!(
        steps,
        (0..=l["decisions"].as_u64().unwrap()).collect::<Vec<_>>()
    );
    assert_eq!(
        l["statuses"].as_array().unwrap().last().unwrap()["finished"],
        true
    );
    assert!(
        l["latency_ms"]["observation_to_waypoint"]["n"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert!(tmp.path().join("launch/mission.png").is_file());
    assert!(tmp.path().join("launch/params/planner.yaml").is_file());
    check_bag(&tmp.path().join("launch"), &l);
    // The layout check fails a layout whose grid field the bag does not have.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut broken: Value = serde_json::from_slice(
        &std::fs::read(root.join("deploy/foxglove/asv_layout.json")).unwrap(),
    )
    .unwrap();
    broken["configById"]["3D!mean"]["topics"]["/asv/map_grid"]["colorField"] = json!("meen");
    let file = tmp.path().join("broken_layout.json");
    std::fs::write(&file, serde_json::to_vec(&broken).unwrap()).unwrap();
    let checked = Command::new(common::python())
        .arg(root.join("tests/peers/check_layout.py"))
        .arg(&file)
        .arg(tmp.path().join("launch"))
        .output()
        .unwrap();
    assert!(
        !checked.status.success()
            && String::from_utf8_lossy(&checked.stdout).contains("has no field meen"),
        "{}",
        String::from_utf8_lossy(&checked.stdout)
    );
}

/// A harbour (the `port` land mask: a coast, two piers, an island) through the nodes: the
/// planner node takes the land from sensor_sim's navigation map, so it flies the in-process
/// mission's path, none of whose segments enters or crosses land. (The planner that ignored land
/// took this scenario onto the coast at its third decision.)
#[test]
fn land_from_the_navigation_map_is_closed_to_the_vessel_as_in_process() {
    let _suite = sharing();
    let tmp = tempfile::tempdir().unwrap();
    let params = tmp.path().join("params");
    std::fs::create_dir(&params).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("params");
    for file in [
        "scenario.yaml",
        "field_estimator.yaml",
        "planner.yaml",
        "waypoint_follower.yaml",
    ] {
        let text = std::fs::read_to_string(shipped.join(file)).unwrap();
        let text = text.replace("land_mask: open ", "land_mask: port ");
        std::fs::write(params.join(file), text).unwrap();
    }
    let seed = ((1u64 << 33) + 5).to_string();
    let args = [
        "--planner",
        "uncertainty_greedy",
        "--budget",
        "150",
        "--seed",
        &seed,
    ];
    let out = tmp.path().join("launch");
    let child = launch(
        141,
        &out,
        &[&[params.to_str().unwrap()][..], &args[..]].concat(),
    );
    ok(
        &wait_with_timeout(child, Duration::from_secs(240), "asv launch"),
        "asv launch",
    );
    let inproc = common::asv()
        .args(["mission", "--model", "myopic"])
        .arg("--params")
        .arg(&params)
        .args(args)
        .arg("--out")
        .arg(tmp.path().join("mission"))
        .output()
        .unwrap();
    ok(&inproc, "asv mission");
    let (l, m) = (launch_summary(&out), summary(&tmp.path().join("mission")));
    assert_eq!(l["path"], m["path"], "every waypoint");
    let land = sensor_sim::land::land_mask(&sensor_sim::ScenarioParams {
        land_mask: sensor_sim::LandMaskKind::Port,
        ..Default::default()
    });
    let path: Vec<(usize, usize)> = serde_json::from_value(l["path"].clone()).unwrap();
    assert!(path.len() >= 4, "{path:?}");
    for leg in path.windows(2) {
        assert_eq!(
            planner::land_on_the_way(&land.water, land.size, leg[0], leg[1]),
            None,
            "the leg {:?} -> {:?} crosses land",
            leg[0],
            leg[1]
        );
    }
    check_bag(&out, &l);
}

/// The default path (the shipped ensemble and MCTS, tree reuse across decisions, the estimator
/// giving up superseded maps) and the GP through the four node processes: the same path, readings
/// and maps as the in-process mission, and `asv reevaluate` of the bag reproduces every decision.
#[test]
fn the_default_path_and_the_gp_through_the_nodes_are_the_in_process_missions() {
    let _suite = sharing();
    let tmp = tempfile::tempdir().unwrap();
    let seed = ((1u64 << 33) + 11).to_string();
    // Budgets for a few decisions each (MCTS legs up to 15 cells, uncertainty greedy up to 30).
    let runs = [
        ("ensemble", "mcts", "45"),
        ("gp", "uncertainty_greedy", "45"),
    ];
    for (k, (model, planner, budget)) in runs.into_iter().enumerate() {
        let args = ["--planner", planner, "--budget", budget, "--seed", &seed];
        let dir = tmp.path().join(model);
        let child = launch_model(131 + k as u16, &dir.join("launch"), model, &args);
        ok(
            &wait_with_timeout(child, Duration::from_secs(240), "asv launch"),
            "asv launch",
        );
        let inproc = common::asv()
            .args(["mission", "--model", model])
            .args(args)
            .arg("--out")
            .arg(dir.join("mission"))
            .output()
            .unwrap();
        ok(&inproc, "asv mission");
        let (l, m) = (
            launch_summary(&dir.join("launch")),
            summary(&dir.join("mission")),
        );
        assert!(l["decisions"].as_u64().unwrap() >= 3, "{model}: {l}");
        assert_eq!(l["path"], m["path"], "{model}: every waypoint");
        assert_eq!(l["observations"], m["observations"], "{model}");
        for key in ["final_nrmse", "final_iou", "final_rmse"] {
            let (a, b) = (l[key].as_f64().unwrap(), m[key].as_f64().unwrap());
            assert!(
                (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                "{model} {key}: launch {a} vs in process {b}"
            );
        }
        for layer in ["mean", "epistemic", "aleatoric"] {
            let ours = l["final_map_layer_sums"][layer].as_f64().unwrap();
            let theirs = m["final_map_layer_sums"][layer].as_f64().unwrap();
            assert!(
                (ours - theirs).abs() <= 1e-5 * theirs.abs().max(1.0),
                "{model} {layer}: launch {ours} vs in process {theirs}"
            );
        }
        let re = common::asv()
            .arg("reevaluate")
            .arg(dir.join("launch"))
            .arg("--out")
            .arg(dir.join("re"))
            .output()
            .unwrap();
        ok(&re, "asv reevaluate");
        let r: Value =
            serde_json::from_slice(&std::fs::read(dir.join("re/reevaluation.json")).unwrap())
                .unwrap();
        assert_eq!(r["decisions"], l["decisions"], "{model}");
        assert_eq!(r["reproduces_the_recording"], true, "{model}: {r}");
    }
}

/// The estimator's live metrics in a bag (`map_metrics`, for Foxglove's plot): one per map from
/// the first one after the ground truth came, the last the monitor's final figures.
fn check_metrics(bag: &Value, summary: &Value) {
    let metrics = bag["metrics"].as_array().unwrap();
    let maps = bag["counts"]["/asv/map"].as_u64().unwrap();
    assert!(
        !metrics.is_empty() && metrics.len() as u64 <= maps,
        "{} map_metrics for {maps} maps",
        metrics.len()
    );
    let last = metrics.last().unwrap();
    assert_eq!(last[0], summary["observations"], "{last}");
    for (i, key) in [(1, "final_rmse"), (2, "final_nrmse"), (3, "final_iou")] {
        let (a, b) = (last[i].as_f64().unwrap(), summary[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{key}: map_metrics {a}, the monitor {b}"
        );
    }
}

/// The bag of a launch, read by the independent readers: every message decodes, the three
/// readers agree, and nothing the mission published is missing (observation sequence numbers
/// without gaps, every decision's status and waypoint, a map_info per map).
fn check_bag(dir: &Path, summary: &Value) {
    let o = asv_core::geo::MapOrigin::default();
    let origin = [o.latitude_deg, o.longitude_deg, o.altitude_m].map(|v| v.to_string());
    let mut args = vec![dir.as_os_str()];
    args.extend(origin.iter().map(std::ffi::OsStr::new));
    let out = common::run_peer("check_bag.py", &args);
    let peers: Value = serde_json::from_str(&out).unwrap();
    let m = &peers["mcap_ros2"];
    let n = summary["observations"].as_u64().unwrap();
    let seqs: Vec<u64> = m["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o[0].as_u64().unwrap())
        .collect();
    assert_eq!(
        seqs,
        (0..n).collect::<Vec<_>>(),
        "observation sequence numbers in the bag"
    );
    let steps: Vec<u64> = m["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    assert_eq!(
        steps,
        (0..=summary["decisions"].as_u64().unwrap()).collect::<Vec<_>>()
    );
    // One waypoint per decision; the planner's watchdog may send one again (the same pose).
    let mut waypoints = m["waypoints"].as_array().unwrap().clone();
    waypoints.dedup();
    assert_eq!(
        waypoints.len() as u64,
        summary["decisions"].as_u64().unwrap()
    );
    let counts = &m["counts"];
    assert_eq!(counts["/asv/map"], counts["/asv/map_info"]);
    check_metrics(m, summary);
    // The shipped Foxglove layout shows this bag: every panel finds its topics and fields in it
    // (check_layout.py fails on any that does not).
    let layout = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("deploy/foxglove/asv_layout.json");
    let shown: Value = serde_json::from_str(&common::run_peer(
        "check_layout.py",
        &[layout.as_os_str(), dir.as_os_str()],
    ))
    .unwrap();
    for (panel, what) in shown["panels"].as_object().unwrap() {
        assert!(
            panel.starts_with("Tab!") || !what.as_array().unwrap().is_empty(),
            "{panel} shows nothing: {shown}"
        );
    }
    assert_eq!(counts["/asv/ground_truth"], 1);
    assert_eq!(counts["/asv/navigation_map"], 1);
    // Each map also as the Grid Foxglove draws, the same values in the same place.
    assert_eq!(counts["/asv/map_grid"], counts["/asv/map"]);
    assert_eq!(counts["/asv/ground_truth_grid"], 1);
    let grids = &m["grids"];
    assert_eq!(
        grids["map_grid"]["fields"],
        json!(["mean", "epistemic", "aleatoric", "observations"]),
        "{grids}"
    );
    assert_eq!(
        grids["ground_truth_grid"]["fields"],
        json!(["ground_truth"])
    );
    for g in ["map_grid", "ground_truth_grid"] {
        assert_eq!(grids[g]["max_abs_difference"], 0.0, "{grids}");
        assert_eq!(grids[g]["same_place"], true, "{grids}");
    }
    // The transform tree: map -> odom fixed, odom -> base_link at each odometry, where it is.
    let tf = &m["tf"];
    assert_eq!(tf["static"], json!([["map", "odom", 0.0, 0.0]]), "{tf}");
    assert_eq!(tf["odometry_frames"], json!(["odom->base_link"]), "{tf}");
    assert!(tf["odometry"].as_u64().unwrap() > 0, "{tf}");
    // All but the last odometry: the recording may stop between its two messages. It does not
    // start between them: the follower's first odometry waits for the recorder's /tf reader
    // (`tf_subscribers`, which launch set; before, its /odom reader matched first once in eight
    // runs, 2026-12-25).
    let follower: waypoint_follower::WaypointFollowerParams =
        asv_runtime::params::load_file(&dir.join("params/waypoint_follower.yaml")).unwrap();
    assert_eq!(follower.tf_subscribers, 1, "{follower:?}");
    for stamp in tf["unchained_stamps"].as_array().unwrap() {
        assert_eq!(stamp, &tf["last_odometry_stamp"], "{tf}");
    }
    // The fix and the geographic waypoints where the odometry and the waypoints are, through
    // PROJ's conversion (the bag check's), to 0.1 m.
    let geo = &m["geo"];
    let fixes = geo["fixes"].as_u64().unwrap();
    assert!(
        fixes > 0 && geo["fixes_paired"].as_u64().unwrap() + 1 >= fixes,
        "{geo}"
    );
    assert!(geo["fix_max_error_m"].as_f64().unwrap() < 0.1, "{geo}");
    assert_eq!(geo["fix_status"], json!([0]), "{geo}");
    assert_eq!(geo["geo_waypoints"], geo["waypoints"], "{geo}");
    assert!(geo["waypoint_max_error_m"].as_f64().unwrap() < 0.1, "{geo}");
    // Every node's log on /rosout, at info (20) at least.
    for node in [
        "sensor_sim",
        "field_estimator",
        "planner",
        "waypoint_follower",
    ] {
        let info = &m["rosout"][format!("asv.{node} 20")];
        assert!(info.as_u64().unwrap_or(0) > 0, "{node}: {}", m["rosout"]);
    }
    assert!(counts["/clock"].as_u64().unwrap() > 0 && counts["/asv/odom"].as_u64().unwrap() > 0);
    assert_eq!(counts, &peers["rosbags_dir_counts"]);
    // Topics that carried nothing have no channel in the readers' eyes.
    let recorded: serde_json::Map<String, Value> = summary["bag"]["messages"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(_, c)| c.as_u64() != Some(0))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    assert_eq!(
        counts,
        &Value::Object(recorded),
        "the readers' counts against the recorder's"
    );
    let run = &peers["metadata"]["asv_run"];
    assert_eq!(run["seed"], summary["seed"].to_string());
    assert!(
        peers["metadata"]["asv_params"]["planner"]
            .as_str()
            .unwrap()
            .contains("algorithm")
    );
    assert!(
        peers["metadata"]["rosbag2"]["serialized_metadata"]
            .as_str()
            .unwrap()
            .contains("storage_identifier: mcap")
    );
}

#[test]
fn a_recorder_killed_with_sigkill_loses_at_most_a_second() {
    let _suite = sharing();
    let domain = 127;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("run");
    let mut child = launch(
        domain,
        &out_dir,
        &[
            "--planner",
            "value_greedy",
            "--budget",
            "200",
            "--time-scale",
            "50",
        ],
    );
    wait_for_step(domain, &mut child, &out_dir, 3);
    std::thread::sleep(Duration::from_millis(1700));
    let killed_at = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    child.kill().unwrap(); // SIGKILL: no footer, no metadata.yaml
    child.wait().unwrap();
    // The nodes see their launcher gone and stop by themselves (they poll every 250 ms).
    assert_eq!(
        nodes_left_after(&out_dir, Duration::from_secs(10)),
        "",
        "nodes outlived their SIGKILLed launcher"
    );
    let info = bag_info(&out_dir);
    assert_eq!(info["complete"], false);
    let lost_s = (killed_at as f64 - info["end_ns"].as_f64().unwrap()) * 1e-9;
    assert!(
        lost_s <= 1.25,
        "the last {lost_s:.2} s before the kill are lost"
    );
    let fixed = tmp.path().join("fixed");
    let rec = common::asv()
        .args(["bag", "recover"])
        .arg(&out_dir)
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    ok(&rec, "asv bag recover");
    // Recovering again onto the recovered bag is refused and leaves it as it is.
    let before = std::fs::read(fixed.join("fixed.mcap")).unwrap();
    let again = common::asv()
        .args(["bag", "recover"])
        .arg(&out_dir)
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && err.contains("fixed exists"),
        "{err}"
    );
    assert_eq!(std::fs::read(fixed.join("fixed.mcap")).unwrap(), before);
    // The recovered bag opens in rosbags and the mcap readers; every message decodes.
    let out = common::run_peer("check_bag.py", &[fixed.as_os_str()]);
    let peers: Value = serde_json::from_str(&out).unwrap();
    let seqs: Vec<u64> = peers["mcap_ros2"]["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o[0].as_u64().unwrap())
        .collect();
    assert!(!seqs.is_empty());
    assert_eq!(
        seqs,
        (0..seqs.len() as u64).collect::<Vec<_>>(),
        "a gap in the recovered observations"
    );
}

/// `asv param` with a deadline; returns (success, stdout, stderr).
fn param(domain: u16, args: &[&str]) -> (bool, String, String) {
    let child = asv(domain)
        .arg("param")
        .args(args)
        .args(["--timeout-s", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait_with_timeout(child, Duration::from_secs(40), "asv param");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Reads /asv/status with `asv topic echo` until a status satisfies `done` (60 s at most); past
/// that, stops `launch` and fails with what it printed.
fn wait_for_status_where(
    domain: u16,
    launch: &mut Child,
    out: &Path,
    what: &str,
    done: impl Fn(&Value) -> bool,
) {
    use std::io::BufRead;
    let mut echo = asv(domain)
        .args(["topic", "echo", "/asv/status", "--timeout-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lines = std::io::BufReader::new(echo.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    let mut found = false;
    for line in lines.map_while(Result::ok) {
        let v: Value = serde_json::from_str(&line).unwrap();
        found = done(&v);
        seen.push(format!("{}:{}", v["step"], v["active_planner"]));
        if found {
            break;
        }
    }
    let _ = echo.kill();
    let _ = echo.wait();
    if !found {
        let _ = Command::new("kill")
            .args(["-INT", &launch.id().to_string()])
            .status();
        std::thread::sleep(Duration::from_secs(3));
        let _ = launch.kill();
        let mut err = String::new();
        if let Some(mut e) = launch.stderr.take() {
            use std::io::Read;
            let _ = e.read_to_string(&mut err);
        }
        for node in [
            "sensor_sim",
            "field_estimator",
            "planner",
            "waypoint_follower",
        ] {
            let log = std::fs::read_to_string(out.join("logs").join(format!("{node}.log")));
            err += &format!("\n--- {node}.log:\n{}", log.unwrap_or_default());
        }
        panic!("no status with {what}; seen: {seen:?}; the launch printed:\n{err}");
    }
}

/// Waits for a decision taken by `planner`.
fn wait_for_status(domain: u16, launch: &mut Child, out: &Path, planner: &str) {
    wait_for_status_where(domain, launch, out, planner, |v| {
        v["active_planner"] == planner
    });
}

/// Waits for a decision of step `step` or later.
fn wait_for_step(domain: u16, launch: &mut Child, out: &Path, step: u64) {
    wait_for_status_where(domain, launch, out, &format!("step >= {step}"), |v| {
        v["step"].as_u64().is_some_and(|s| s >= step)
    });
}

#[test]
fn the_planner_is_swapped_live_and_bad_values_are_refused() {
    let _suite = sharing();
    let domain = 122;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("launch");
    let mut child = launch(
        domain,
        &out_dir,
        // Slow sim time: the mission must outlast a dozen `asv param` calls on a loaded machine.
        &[
            "--planner",
            "uncertainty_greedy",
            "--budget",
            "150",
            "--time-scale",
            "30",
        ],
    );
    // Once the planner has decided with its first algorithm, it is mid-mission (its parameter
    // services answer before that: a change sent then would count from the first decision).
    wait_for_status(domain, &mut child, &out_dir, "uncertainty_greedy");
    let (good, value, err) = param(domain, &["get", "/asv/planner", "algorithm"]);
    assert!(
        good && value.trim() == "uncertainty_greedy",
        "{value:?} {err}"
    );

    let (good, text, err) = param(domain, &["set", "/asv/planner", "algorithm", "mcts"]);
    assert!(good, "{text} {err}");
    for (name, value, reason) in [
        ("algorithm", "astar", "unknown planner `astar`"),
        ("mcts.discount", "2.0", "mcts.discount"),
        ("mcts.simulations", "many", "mcts.simulations"),
        ("budget_cells", "10", "fixed once the mission runs"),
    ] {
        let (good, text, err) = param(domain, &["set", "/asv/planner", name, value]);
        assert!(
            !good && err.contains(reason),
            "{name} = {value}: {text} {err}"
        );
    }
    // The node kept its value and keeps running.
    let (good, value, err) = param(domain, &["get", "/asv/planner", "algorithm"]);
    assert!(good && value.trim() == "mcts", "{value:?} {err}");
    // Swap again once a decision has been taken with mcts.
    wait_for_status(domain, &mut child, &out_dir, "mcts");
    let (good, text, err) = param(
        domain,
        &["set", "/asv/planner", "algorithm", "orienteering"],
    );
    assert!(good, "{text} {err}");

    let out = wait_with_timeout(child, Duration::from_secs(180), "asv launch");
    ok(&out, "asv launch");
    let s = launch_summary(&out_dir);
    let history: Vec<&str> = s["planner_history"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["planner"].as_str().unwrap())
        .collect();
    assert_eq!(
        history,
        ["uncertainty_greedy", "mcts", "orienteering"],
        "{}",
        s["planner_history"]
    );
    // No decision lost: every step once, in order, to the end of the budget.
    let steps: Vec<u64> = s["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["step"].as_u64().unwrap())
        .collect();
    assert_eq!(
        steps,
        (0..=s["decisions"].as_u64().unwrap()).collect::<Vec<_>>()
    );
    assert!(
        s["distance_cells"].as_f64().unwrap() > 149.0,
        "{}",
        s["distance_cells"]
    );
    // The bag holds the two accepted changes as parameter events.
    assert!(
        s["bag"]["messages"]["/parameter_events"].as_u64().unwrap() >= 2,
        "{}",
        s["bag"]
    );
}

#[test]
fn cyclone_dds_reads_our_topics_and_writes_observations_we_use() {
    let _suite = sharing();
    let domain = 123;
    let tmp = tempfile::tempdir().unwrap();
    let peer = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers/cyclone_peer.py");

    // 1. A Cyclone subscriber beside a running mission gets its observations, maps and waypoints.
    let listener = Command::new(common::python())
        .arg(&peer)
        .args(["listen", "--namespace", "/asv", "--seconds", "90"])
        .args(["--min-observations", "1000000"]) // listen to the end
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let out_dir = tmp.path().join("launch");
    let child = launch(
        domain,
        &out_dir,
        &["--planner", "value_greedy", "--budget", "40"],
    );
    ok(
        &wait_with_timeout(child, Duration::from_secs(180), "asv launch"),
        "asv launch",
    );
    let _ = Command::new("kill")
        .args(["-INT", &listener.id().to_string()])
        .status();
    let heard = wait_with_timeout(listener, Duration::from_secs(30), "cyclone listener");
    ok(&heard, "cyclone listener");
    let heard: Value = serde_json::from_slice(&heard.stdout).unwrap();
    let s = launch_summary(&out_dir);

    let obs = heard["observations"].as_array().unwrap();
    assert_eq!(obs.len() as u64, s["observations"].as_u64().unwrap());
    for (i, o) in obs.iter().enumerate() {
        assert_eq!(o[0].as_u64().unwrap(), i as u64, "sequence");
        let (x, y, v) = (
            o[1].as_f64().unwrap(),
            o[2].as_f64().unwrap(),
            o[3].as_f64().unwrap(),
        );
        // Cell centres of a 25 m grid, values clipped to [0, 1].
        assert!(
            ((x / 25.0).fract() - 0.5).abs() < 1e-9 && ((y / 25.0).fract() - 0.5).abs() < 1e-9,
            "{o}"
        );
        assert!((0.0..=1.0).contains(&v), "{o}");
    }
    let waypoints: Vec<(f64, f64)> = heard["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w[0].as_f64().unwrap(), w[1].as_f64().unwrap()))
        .collect();
    let path: Vec<(f64, f64)> = s["path"].as_array().unwrap()[1..]
        .iter()
        .map(|c| {
            (
                (c[1].as_f64().unwrap() + 0.5) * 25.0,
                (c[0].as_f64().unwrap() + 0.5) * 25.0,
            )
        })
        .collect();
    assert_eq!(waypoints, path);
    let last = heard["maps"].as_array().unwrap().last().unwrap();
    assert_eq!(
        last["layers"],
        serde_json::json!(["mean", "epistemic", "aleatoric", "observations", "rejected"])
    );
    assert_eq!(last["len"]["mean"], 10_000);
    for (layer, sum) in s["final_map_layer_sums"].as_object().unwrap() {
        let theirs = last["sums"][layer].as_f64().unwrap();
        assert!(
            (theirs - sum.as_f64().unwrap()).abs() < 1e-6 * theirs.abs().max(1.0),
            "{layer}: {theirs} vs {sum}"
        );
    }

    // 2. Observations written by Cyclone reach our field_estimator, which maps them; a NaN
    // reading is counted as rejected, not as an observation, and a repeated sequence number
    // keeps the first reading.
    let nodes = tmp.path().join("nodes");
    std::fs::create_dir_all(&nodes).unwrap();
    // The launch's files, but the estimator reading live observations: a volatile writer (the
    // Cyclone peer's, as a ROS 2 publisher's default) matches no transient-local reader.
    for node in ["sensor_sim", "field_estimator"] {
        let text = std::fs::read_to_string(out_dir.join(format!("params/{node}.yaml"))).unwrap();
        // No checkpoint of the launch's (a new estimator that took the launch's readings back
        // would map them too).
        let text = text
            .replace(
                "observations_durability: transient_local",
                "observations_durability: volatile",
            )
            .lines()
            .filter(|l| !l.trim_start().starts_with("state_file:"))
            .collect::<Vec<_>>()
            .join("\n");
        if node == "field_estimator" {
            assert!(text.contains("observations_durability: volatile"), "{text}");
        }
        std::fs::write(nodes.join(format!("{node}.yaml")), text).unwrap();
    }
    let spawn = |node: &str| {
        Command::new(bin_dir().join(node))
            .env("ROS_DOMAIN_ID", (domain + 1).to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .args(["--params-file"])
            .arg(nodes.join(format!("{node}.yaml")))
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(nodes.join(format!("{node}.log"))).unwrap())
            .spawn()
            .unwrap()
    };
    let mut sim = spawn("sensor_sim");
    let mut fe = spawn("field_estimator");
    let echo = asv(domain + 1)
        .args(["topic", "echo", "/asv/map_info", "--timeout-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let maps = Command::new(common::python())
        .arg(&peer)
        .args(["listen", "--namespace", "/asv", "--seconds", "60"])
        .args(["--min-observations", "1000000"])
        .env("ROS_DOMAIN_ID", (domain + 1).to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let published = Command::new(common::python())
        .arg(&peer)
        .args([
            "publish",
            "--namespace",
            "/asv",
            "--count",
            "7",
            "--seconds",
            "30",
            "--bad",
            "--hostile",
        ])
        .env("ROS_DOMAIN_ID", (domain + 1).to_string())
        .output()
        .unwrap();
    ok(&published, "cyclone publisher");
    let p: Value = serde_json::from_slice(&published.stdout).unwrap();
    assert_eq!(p["matched"], true, "{p}");
    std::thread::sleep(Duration::from_secs(3));
    for child in [&echo, &maps] {
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
    }
    let infos = wait_with_timeout(echo, Duration::from_secs(70), "asv topic echo");
    let maps = wait_with_timeout(maps, Duration::from_secs(70), "cyclone map listener");
    // Hostile bytes under the Observation type's name: dropped, said, and the node runs on.
    assert!(
        fe.try_wait().unwrap().is_none(),
        "the field estimator died of hostile samples"
    );
    let _ = sim.kill();
    let _ = fe.kill();
    let _ = (sim.wait(), fe.wait());
    let infos: Vec<Value> = String::from_utf8_lossy(&infos.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .collect();
    let last = infos.last().unwrap_or_else(|| panic!("no map_info"));
    // 7 good readings and the NaN one; the repeat is no new reading.
    assert_eq!(last["observation_count"], 8, "{infos:?}");
    assert_eq!(
        last["rejected_count"], 2,
        "the NaN reading and the repeat: {last}"
    );
    ok(&maps, "cyclone map listener");
    let heard: Value = serde_json::from_slice(&maps.stdout).unwrap();
    let map = heard["maps"].as_array().unwrap().last().unwrap();
    assert_eq!(map["sums"]["observations"], 7.0, "{map}");
    assert_eq!(map["sums"]["rejected"], 1.0, "{map}");
    // Every kept reading is 0.5 (the repeat's 0.9 was not taken), and the baseline model of this
    // launch interpolates between readings: nothing above 0.5.
    let top = map["max"]["mean"].as_f64().unwrap();
    assert!((top - 0.5).abs() < 1e-6, "largest mean {top}");
    let log = std::fs::read_to_string(nodes.join("field_estimator.log")).unwrap();
    let dropped = log
        .lines()
        .filter(|l| l.contains("dropped an undecodable sample") && l.contains("/asv/observations"))
        .count();
    assert_eq!(dropped, 3, "{log}");
}

/// Strangers on the network flood the observations topic with 10,000 valid readings a second
/// for 10 s under our sensor's own sequence numbers, then one sends unusable, off-grid, repeated
/// and far-future readings, GridMaps that do not fit their grid, and undecodable bytes on every topic
/// a node of ours reads: each is counted and logged, no node dies, the mission completes, and no
/// reading is lost (every one of the sensor's and of the stranger's valid readings is in the
/// final map, and every sample on the topic is in the bag).
#[test]
fn a_flood_and_hostile_input_are_counted_and_the_mission_keeps_every_reading() {
    let _suite = alone();
    let domain = 150;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("launch");
    let peer = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers/cyclone_peer.py");
    // The default path: the ensemble and MCTS.
    let mut child = launch_model(domain, &out_dir, "ensemble", &[]);
    wait_for_step(domain, &mut child, &out_dir, 2);
    let echo = asv(domain)
        .args(["topic", "echo", "/asv/map_info", "--timeout-s", "240"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Two strangers at 5,000 readings a second each (one Python process could not write 10,000
    // a second beside the mission on two cores), the first with the hostile rest.
    let stranger = |extra: &[&str]| {
        Command::new(common::python())
            .arg(&peer)
            .args(["flood", "--namespace", "/asv", "--rate", "5000"])
            .args(["--seconds", "10", "--wait", "30"])
            .args(extra)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (first, second) = (stranger(&[]), stranger(&["--only-valid"]));
    let [f, g]: [Value; 2] = [(first, "flood"), (second, "second flood")].map(|(c, what)| {
        let out = wait_with_timeout(c, Duration::from_secs(120), what);
        ok(&out, what);
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["matched"], true, "{what}: {v}");
        v
    });
    assert!(
        child.try_wait().unwrap().is_none(),
        "the mission ended before the flood did: {f}"
    );
    let seconds = f["seconds"]
        .as_f64()
        .unwrap()
        .max(g["seconds"].as_f64().unwrap());
    let rate = (f["valid"].as_f64().unwrap() + g["valid"].as_f64().unwrap()) / seconds;
    eprintln!(
        "two strangers wrote {} + {} readings in {seconds:.1} s: {rate:.0} a second",
        f["valid"], g["valid"]
    );
    // The flood asked for (10,000 a second for 10 s), with 15 % slack for a loaded machine: the
    // peers pace their writes, so a slower one floods for longer, at a lower rate (9,117 a
    // second beside two training processes, 9,994 alone; 2-vCPU AMD EPYC VMs).
    assert!(
        f["valid"].as_u64().unwrap() + g["valid"].as_u64().unwrap() >= 100_000 && rate >= 8_500.0,
        "the flood was not 10,000 readings a second for 10 s: {f} {g}"
    );
    let out = wait_with_timeout(child, Duration::from_secs(240), "asv launch");
    ok(&out, "asv launch");
    let _ = Command::new("kill")
        .args(["-INT", &echo.id().to_string()])
        .status();
    let infos = wait_with_timeout(echo, Duration::from_secs(30), "asv topic echo");
    let s = launch_summary(&out_dir);
    assert_eq!(s["respawned"], json!([]), "no node died");
    let n = |v: &Value| v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"));
    let sensor: Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("sensor_state.json")).unwrap()).unwrap();
    let ours = n(&sensor["sequence"]);
    assert!(ours >= 200, "the sensor's readings: {ours}");
    // Every reading in the last map: the sensor's, the stranger's valid ones and its two
    // far-future ones, and its unusable ones (counted as rejected, with the off-grid one and
    // the repeat, which are not kept). The map of the mission's end may lack the last leg's
    // readings: a stranger's valid readings count as readings, so the planner's wait for its
    // own may end early (said in README.md).
    let valid = n(&f["valid"]) + n(&g["valid"]) + n(&f["far_future"]);
    let unusable = n(&f["unusable"]);
    let last = String::from_utf8_lossy(&infos.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .max_by_key(|i| i["observation_count"].as_u64())
        .unwrap_or_else(|| panic!("no map_info"));
    assert_eq!(
        n(&last["observation_count"]),
        ours + valid + unusable,
        "{f} {last}"
    );
    assert_eq!(
        n(&last["rejected_count"]),
        unusable + n(&f["off_grid"]) + n(&f["repeats"]),
        "{last}"
    );
    let layers = &s["final_map_layer_sums"];
    assert_eq!(
        layers["rejected"].as_f64(),
        Some(unusable as f64),
        "{layers}"
    );
    let status = s["statuses"].as_array().unwrap().last().unwrap();
    assert_eq!(status["finished"], true, "{status}");
    // The recorder kept every sample of the topic.
    let sent = valid + unusable + n(&f["off_grid"]) + n(&f["repeats"]);
    assert_eq!(
        n(&s["bag"]["messages"]["/asv/observations"]),
        ours + sent,
        "{}",
        s["bag"]["messages"]
    );
    // Each hostile input said by the node that read it.
    let log = |node: &str| {
        let text =
            std::fs::read_to_string(out_dir.join("logs").join(format!("{node}.log"))).unwrap();
        without_colours(&text)
    };
    let count = |text: &str, says: &[&str]| {
        text.lines()
            .filter(|l| says.iter().all(|s| l.contains(s)))
            .count()
    };
    let fe = log("field_estimator");
    assert_eq!(count(&fe, &["(not in [0, 1])"]), 5, "unusable values");
    assert_eq!(count(&fe, &["is off the grid"]), 1);
    assert_eq!(count(&fe, &["arrived again"]), 1);
    assert!(
        count(&fe, &["sequence numbers of its writer"]) >= 1,
        "far future"
    );
    // Undecodable samples (three on each topic, one truncated clock) and maps that do not fit
    // their grid (three on each map topic), counted by every process that read them: each node
    // says its counts as it stops, the launch's monitor and recorder theirs in the summary.
    // Exact where the reader takes every sample the stranger sent as it comes (a stream, and the
    // clock's task); between one and all of them where the node may not take each (the
    // planner reads its inputs only between decisions, and a sample that comes after its last
    // read is never taken; the latest-state topics keep the latest, KEEP_LAST 1).
    let junk = 3;
    let refused = |text: &str, topic: &str| -> (u64, u64) {
        let name = format!("topic={topic}");
        let line = text
            .lines()
            .filter(|l| l.contains("inputs refused over this run"))
            .find(|l| l.split_whitespace().any(|w| w == name));
        let Some(line) = line else {
            return (0, 0);
        };
        let field = |key: &str| {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(key))
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or_else(|| panic!("no {key} in {line}"))
        };
        (field("undecodable="), field("unusable="))
    };
    enum Seen {
        All(u64),
        Some(u64),
    }
    let check = |who: &str, topic: &str, what: &str, got: u64, want: &Seen| match *want {
        Seen::All(n) => assert_eq!(got, n, "{who}: {what} on {topic}"),
        Seen::Some(n) => assert!(
            (1..=n).contains(&got),
            "{who}: {got} {what} on {topic}, not 1 to {n}"
        ),
    };
    use Seen::{All, Some as Part};
    let ns = |t: &str| {
        if t == "clock" {
            "/clock".to_owned()
        } else {
            format!("/asv/{t}")
        }
    };
    // (topic, undecodable, unusable) per node.
    type Expected = Vec<(&'static str, Seen, Seen)>;
    let nodes: [(&str, Expected); 4] = [
        (
            "field_estimator",
            vec![
                ("observations", All(junk), All(0)),
                ("ground_truth", Part(junk), Part(3)),
                ("clock", All(1), All(0)),
            ],
        ),
        (
            "planner",
            vec![
                ("map", Part(junk), Part(3)),
                ("map_info", Part(junk), All(0)),
                ("odom", Part(junk), All(0)),
                ("arrival", Part(junk), All(0)),
                ("navigation_map", Part(junk), Part(3)),
                ("clock", All(1), All(0)),
            ],
        ),
        (
            "sensor_sim",
            vec![("odom", All(junk), All(0)), ("waypoint", All(junk), All(0))],
        ),
        (
            "waypoint_follower",
            vec![("waypoint", All(junk), All(0)), ("clock", All(1), All(0))],
        ),
    ];
    for (node, topics) in &nodes {
        let text = log(node);
        for (topic, undecodable, unusable) in topics {
            let (u, m) = refused(&text, &ns(topic));
            check(node, topic, "undecodable", u, undecodable);
            check(node, topic, "unusable", m, unusable);
            // Each one said as it came, with its count.
            let said = text
                .lines()
                .filter(|l| l.contains("dropped an undecodable sample"))
                .filter(|l| {
                    l.split_whitespace()
                        .any(|w| w == format!("topic={}", ns(topic)))
                })
                .count() as u64;
            assert_eq!(said, u, "{node}: undecodable samples said on {topic}");
        }
    }
    // The launch reads every topic (its recorder, deep enough for all); its monitor checks the
    // maps and the ground truth against the run's grid.
    let launch_refused = &s["refused"];
    for topic in [
        "observations",
        "ground_truth",
        "map",
        "map_info",
        "odom",
        "arrival",
        "navigation_map",
        "waypoint",
        "status",
    ] {
        let r = &launch_refused[ns(topic)];
        assert_eq!(r["undecodable"], junk, "{topic}: {launch_refused}");
        let unusable = r["unusable"].as_u64().unwrap();
        // The monitor keeps every map; of the ground truth, the latest.
        let misfit = match topic {
            "map" => All(3),
            "ground_truth" => Part(3),
            _ => All(0),
        };
        check("asv launch", topic, "unusable", unusable, &misfit);
    }
    assert_eq!(
        launch_refused["/clock"]["undecodable"], 1,
        "{launch_refused}"
    );
}

/// Two network namespaces joined by a veth pair, both made (and removed) by the test, so nothing
/// touches this computer's own interfaces: a vessel computer and a shore station.
struct TwoHosts {
    a: String,
    b: String,
    /// The veth ends, in `a` and in `b`.
    dev_a: String,
    dev_b: String,
}

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "ip {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

impl TwoHosts {
    fn new(tag: &str) -> Self {
        let id = std::process::id() % 100_000;
        let (va, vb) = (format!("v{tag}a{id}"), format!("v{tag}b{id}"));
        let hosts = TwoHosts {
            a: format!("asv{tag}a{id}"),
            b: format!("asv{tag}b{id}"),
            dev_a: va.clone(),
            dev_b: vb.clone(),
        };
        ip(&["netns", "add", &hosts.a]);
        ip(&["netns", "add", &hosts.b]);
        ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
        ip(&["link", "set", &va, "netns", &hosts.a]);
        ip(&["link", "set", &vb, "netns", &hosts.b]);
        for (ns, dev, addr) in [
            (&hosts.a, &va, "10.231.7.1/24"),
            (&hosts.b, &vb, "10.231.7.2/24"),
        ] {
            ip(&["-n", ns, "addr", "add", addr, "dev", dev]);
            ip(&["-n", ns, "link", "set", dev, "up", "multicast", "on"]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
            ip(&["-n", ns, "route", "add", "224.0.0.0/4", "dev", dev]);
        }
        hosts
    }

    /// `program args` inside namespace `ns`, on domain 124 with discovery range SUBNET.
    fn command(ns: &str, program: &Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns])
            .arg(program)
            .env("ROS_DOMAIN_ID", "124")
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            .env("RUST_LOG", "warn,rustdds=off,ros2_client=error");
        c
    }

    /// Both ends: `program args` run in each host's namespace (iptables, tc), `DEV` in `args`
    /// standing for that host's end of the link.
    fn on_both(&self, program: &str, args: &str) {
        for (ns, dev) in [(&self.a, &self.dev_a), (&self.b, &self.dev_b)] {
            let args: Vec<String> = args.split(' ').map(|a| a.replace("DEV", dev)).collect();
            let out = Command::new("ip")
                .args(["netns", "exec", ns, program])
                .args(&args)
                .output()
                .unwrap_or_else(|e| panic!("{program}: {e}"));
            assert!(
                out.status.success(),
                "{program} {args:?} in {ns} (tests/run.sh installs Debian's iptables): {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        // Deleting a namespace removes its end of the veth pair and with it the pair.
        for ns in [&self.a, &self.b] {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// What the link between the two hosts does during the mission.
#[derive(Clone, Copy, PartialEq)]
enum Link {
    Sound,
    /// Down for 5 s once the mission is under way, then up again.
    CutFor5s,
    /// 20 % of the packets dropped at random each way, and a radio-like 2 Mbit/s rate.
    LossySlowRadio,
}

/// The shore station's planner on host b, the rest of the node set on host a (`asv launch`); the
/// mission's decisions, readings and final metrics must be the in-process mission's, whatever
/// `link` does.
fn planner_on_a_second_host(tag: &str, link: Link, budget: u32) {
    let budget_arg = budget.to_string();
    let tmp = tempfile::tempdir().unwrap();
    let hosts = TwoHosts::new(tag);
    if link == Link::LossySlowRadio {
        hosts.on_both(
            "iptables-legacy",
            "-A INPUT -i DEV -m statistic --mode random --probability 0.2 -j DROP",
        );
        hosts.on_both(
            "tc",
            "qdisc add dev DEV root tbf rate 2mbit burst 64kb latency 500ms",
        );
    }
    // The shore station's planner: the parameters `asv launch` would give it (first test
    // scenario: planner seed 0).
    let planner_params = tmp.path().join("planner.yaml");
    std::fs::write(
        &planner_params,
        format!("planner:\n  ros__parameters:\n    algorithm: value_greedy\n    budget_cells: {budget}.0\n    seed: 0\n"),
    )
    .unwrap();
    let mut planner = TwoHosts::command(&hosts.b, &bin_dir().join("planner"))
        .arg("--params-file")
        .arg(&planner_params)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out_dir = tmp.path().join("launch");
    let mut child = TwoHosts::command(&hosts.a, Path::new(env!("CARGO_BIN_EXE_asv")))
        .args([
            "launch",
            "--model",
            "myopic",
            "--planner",
            "value_greedy",
            "--budget",
            &budget_arg,
        ])
        .args([
            "--nodes",
            "sensor_sim,waypoint_follower,field_estimator",
            "--timeout-s",
            "240",
        ])
        .arg("--bin-dir")
        .arg(bin_dir())
        .arg("--out")
        .arg(&out_dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    if link == Link::CutFor5s {
        // Under way: the bag on host a holds waypoints from the planner on host b.
        let until = Instant::now() + Duration::from_secs(120);
        loop {
            let info = common::asv()
                .args(["bag", "info", "--json"])
                .arg(&out_dir)
                .output()
                .unwrap();
            let waypoints = serde_json::from_slice::<Value>(&info.stdout)
                .ok()
                .and_then(|i| {
                    i["topics"]
                        .as_array()?
                        .iter()
                        .find(|t| t["name"] == "/asv/waypoint")
                        .and_then(|t| t["count"].as_u64())
                })
                .unwrap_or(0);
            if waypoints >= 3 {
                break;
            }
            assert!(Instant::now() < until, "no waypoint recorded in 120 s");
            assert!(child.try_wait().unwrap().is_none(), "the launch ended");
            std::thread::sleep(Duration::from_millis(250));
        }
        ip(&["-n", &hosts.a, "link", "set", &hosts.dev_a, "down"]);
        std::thread::sleep(Duration::from_secs(5));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the mission ended while the link was down: the cut was not mid-mission"
        );
        ip(&["-n", &hosts.a, "link", "set", &hosts.dev_a, "up"]);
        // Taking the link down took its routes; the address's own comes back, the multicast one not.
        let _ = Command::new("ip")
            .args([
                "-n",
                &hosts.a,
                "route",
                "replace",
                "224.0.0.0/4",
                "dev",
                &hosts.dev_a,
            ])
            .status();
    }
    let out = wait_with_timeout(child, Duration::from_secs(270), "asv launch on host a");
    let _ = planner.kill();
    let planner_log = planner.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}\n{}\nplanner on host b:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&planner_log.stderr)
    );
    let inproc = common::asv()
        .args([
            "mission",
            "--model",
            "myopic",
            "--planner",
            "value_greedy",
            "--budget",
            &budget_arg,
            "--out",
        ])
        .arg(tmp.path().join("mission"))
        .output()
        .unwrap();
    ok(&inproc, "asv mission");
    let (l, m) = (
        launch_summary(&out_dir),
        summary(&tmp.path().join("mission")),
    );
    assert_eq!(l["decisions"], m["decisions"]);
    assert_eq!(l["observations"], m["observations"]);
    for key in ["final_nrmse", "final_iou"] {
        let (a, b) = (l[key].as_f64().unwrap(), m[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9,
            "{key}: two hosts {a} vs in process {b}"
        );
    }
}

#[test]
fn the_planner_on_a_second_host_reaches_the_same_result() {
    let _suite = sharing();
    planner_on_a_second_host("p", Link::Sound, 40);
}

#[test]
fn a_link_to_the_second_host_cut_for_5_s_delays_the_mission_not_its_result() {
    let _suite = sharing();
    planner_on_a_second_host("c", Link::CutFor5s, 40);
}

#[test]
fn a_lossy_slow_radio_link_to_the_second_host_delays_the_mission_not_its_result() {
    let _suite = sharing();
    // A short mission: with 20 % of the datagrams lost, each map (160 kB, about 115 datagrams)
    // needs several repair rounds of the reliable protocol, about 10 s (measured here).
    planner_on_a_second_host("l", Link::LossySlowRadio, 10);
}

#[test]
fn a_killed_planner_is_respawned_and_the_mission_completes_unchanged() {
    let _suite = sharing();
    // The resumed planner (same map from the estimator's latched topic, the same mission from its
    // checkpoint) makes the mission of an uninterrupted run: uncertainty greedy is deterministic.
    killed_and_respawned(126, "planner");
}

/// A respawned sensor_sim goes on from its checkpoint: the next sequence number (no reading is
/// taken for a repeat and rejected), the noise it would have drawn, the segment under way; the
/// vessel waits meanwhile (no /clock), so the mission is the uninterrupted one.
#[test]
fn a_killed_sensor_sim_is_respawned_and_the_mission_completes_unchanged() {
    let _suite = sharing();
    killed_and_respawned(148, "sensor_sim");
}

/// A respawned follower goes on from its checkpoint (the pose at most 0.2 s old, the waypoint):
/// the vessel drives on to the same waypoint, so the mission is the uninterrupted one, and the
/// vessel does not jump (one restarted at its start cell would; the mission alone would not
/// show it: the same waypoints, read along the same segments).
#[test]
fn a_killed_follower_is_respawned_and_the_mission_completes_unchanged() {
    let _suite = sharing();
    killed_and_respawned(149, "waypoint_follower");
}

/// SIGKILLs `node` mid-mission (a decision or two taken) under `asv launch --respawn`: no chance
/// to clean up. The mission then completes as in process.
fn killed_and_respawned(domain: u16, node: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("launch");
    let args = ["--planner", "uncertainty_greedy", "--budget", "120"];
    let mut extra = args.to_vec();
    // Slow sim time, so that the kill lands mid-mission even on a loaded machine.
    extra.extend(["--respawn", "--time-scale", "40"]);
    // The nodes' info lines too (a respawned estimator says what it took back).
    let mut child = launch_command(domain, &out_dir, "myopic", &extra)
        .env("RUST_LOG", "info,rustdds=off,ros2_client=error")
        .spawn()
        .unwrap();
    wait_for_step(domain, &mut child, &out_dir, 2);
    kill_node(&out_dir, node);
    let out = wait_with_timeout(child, Duration::from_secs(180), "asv launch");
    ok(&out, "asv launch");
    let s = launch_summary(&out_dir);
    assert_eq!(
        s["respawned"].as_array().unwrap().len(),
        1,
        "{}",
        s["respawned"]
    );
    assert_eq!(s["respawned"][0]["node"], node);
    let m = myopic_mission(&tmp.path().join("mission"), &args);
    assert_same_mission("respawned", &s, &m, &["final_nrmse"]);
    assert_eq!(s["path"], m["path"]);
    // No reading lost: the last decision's map holds every reading the bag recorded.
    let last = s["statuses"].as_array().unwrap().last().unwrap().clone();
    let recorded = s["bag"]["messages"]["/asv/observations"].as_u64().unwrap();
    assert_eq!(last["observations"].as_u64(), Some(recorded), "{last}");
    if node == "field_estimator" {
        // Its readings came back from its own file (sensor_sim keeps only the last 500), which
        // holds each reading once.
        let log = std::fs::read_to_string(out_dir.join("logs/field_estimator.log")).unwrap();
        assert!(log.contains("took back"), "{log}");
        let kept = std::fs::read_to_string(out_dir.join("estimator_readings.jsonl")).unwrap();
        assert_eq!(kept.lines().count() as u64, recorded, "{kept}");
    }
    // The vessel moves at most 1.6 m a tick (2 m/s, time scale 40, 50 ticks a second); a
    // respawned follower resumes at most 0.2 s of wall time behind (16 m).
    let bag: Value =
        serde_json::from_str(&common::run_peer("check_bag.py", &[out_dir.as_os_str()])).unwrap();
    let jump = bag["mcap_ros2"]["tf"]["largest_jump_m"].as_f64().unwrap();
    assert!(jump <= 25.0, "the vessel jumped {jump:.1} m");
}

#[test]
fn a_replayed_bag_reaches_a_live_subscriber_with_its_recorded_values() {
    let _suite = sharing();
    let domain = 128;
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/fixture_short");
    let summary = launch_summary(&fixture);
    let n = summary["observations"].as_u64().unwrap();
    let echo = asv(domain)
        .args(["topic", "echo", "/asv/observations", "--timeout-s", "40"])
        .args(["--count", &n.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(1));
    let play = asv(domain)
        .args(["replay", "--rate", "4", "--delay-s", "2"])
        .arg(&fixture)
        .output()
        .unwrap();
    ok(&play, "asv replay");
    let heard = wait_with_timeout(echo, Duration::from_secs(60), "asv topic echo");
    let got: Vec<Value> = String::from_utf8_lossy(&heard.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // The recorded values, read by an independent reader.
    let peers: Value =
        serde_json::from_str(&common::run_peer("check_bag.py", &[fixture.as_os_str()])).unwrap();
    let recorded = peers["mcap_ros2"]["observations"].as_array().unwrap();
    assert_eq!(got.len(), recorded.len(), "replayed observations received");
    for (g, r) in got.iter().zip(recorded) {
        assert_eq!(g["sequence"], r[0]);
        assert_eq!(g["position"]["x"].as_f64(), r[1].as_f64());
        assert!(
            (g["value"].as_f64().unwrap() - r[3].as_f64().unwrap()).abs() < 1e-6,
            "{g} vs {r}"
        );
    }
}

#[test]
fn an_interrupted_launch_stops_its_nodes_and_finishes_its_bag() {
    let _suite = sharing();
    let domain = 129;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("run");
    let mut child = launch(
        domain,
        &out_dir,
        &[
            "--planner",
            "value_greedy",
            "--budget",
            "200",
            "--time-scale",
            "50",
        ],
    );
    wait_for_step(domain, &mut child, &out_dir, 2);
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out = wait_with_timeout(child, Duration::from_secs(30), "interrupted asv launch");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("interrupted"),
        "{err}"
    );
    assert!(out_dir.join("metadata.yaml").is_file());
    let info = bag_info(&out_dir);
    assert_eq!(info["complete"], true, "{info}");
    // No node outlives the launcher.
    assert_eq!(
        nodes_left_after(&out_dir, Duration::from_secs(5)),
        "",
        "nodes still running"
    );
}

/// A respawned estimator has every reading again: sensor_sim keeps them for readers that join
/// later (transient local) and `asv launch` has the estimator ask for them, so the mission is
/// the uninterrupted one. (Before, a restarted estimator lost every reading it had, and the
/// planner decided on a map short of them once its watchdog gave them up; that path stays for a
/// vessel whose sensor keeps nothing, and the gate's unit tests hold it.)
#[test]
fn a_killed_estimator_is_respawned_with_every_reading_and_the_mission_completes_unchanged() {
    let _suite = sharing();
    killed_and_respawned(130, "field_estimator");
}

#[test]
fn a_running_node_set_is_listed_measured_recorded_and_its_model_swapped() {
    let _suite = sharing();
    let domain = 140;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("launch");
    let mut child = launch(
        domain,
        &out_dir,
        // Slow sim time: the mission must outlast the calls below on a loaded machine.
        &[
            "--planner",
            "value_greedy",
            "--budget",
            "150",
            "--time-scale",
            "30",
        ],
    );
    wait_for_step(domain, &mut child, &out_dir, 1);

    // `asv topic list`: our topics with their ROS 2 types.
    let list = asv(domain).args(["topic", "list"]).output().unwrap();
    ok(&list, "asv topic list");
    let list = String::from_utf8_lossy(&list.stdout);
    for line in [
        "/asv/map [grid_map_msgs/msg/GridMap]",
        "/asv/observations [asv_msgs/msg/Observation]",
        "/asv/waypoint [geometry_msgs/msg/PoseStamped]",
        "/clock [rosgraph_msgs/msg/Clock]",
    ] {
        assert!(list.lines().any(|l| l == line), "no `{line}` in:\n{list}");
    }
    // `asv topic hz`: the simulator's clock ticks at its clock_rate_hz (50). Started as a
    // shell's background job is (SIGINT ignored), over a long window that SIGINT ends after 3 s.
    let mut hz = Command::new("sh");
    hz.args([
        "-c",
        "trap '' INT; exec \"$@\"",
        "sh",
        env!("CARGO_BIN_EXE_asv"),
    ])
    .args(["topic", "hz", "/clock", "--window-s", "120"]);
    let hz = on_domain(&mut hz, domain)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let _ = Command::new("kill")
        .args(["-INT", &hz.id().to_string()])
        .status();
    let hz = wait_with_timeout(hz, Duration::from_secs(15), "asv topic hz after SIGINT");
    ok(&hz, "asv topic hz");
    let hz_text = String::from_utf8_lossy(&hz.stdout);
    let rate: f64 = hz_text
        .split_whitespace()
        .nth(1)
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {hz_text:?}"));
    assert!((35.0..=55.0).contains(&rate), "{hz_text}");
    // `asv param list`: every parameter of the estimator, nested ones by their dotted names.
    let (good, names, err) = param(domain, &["list", "/asv/field_estimator"]);
    assert!(good, "{err}");
    let names: Vec<&str> = names.lines().map(str::trim).collect();
    for n in ["model", "weights_dir", "gp.restarts", "myopic.neighbours"] {
        assert!(names.contains(&n), "no {n} in {names:?}");
    }
    // `asv record` beside the launch's own recorder: a complete bag of the live topics.
    let rec_dir = tmp.path().join("second");
    let rec = asv(domain)
        .args(["record", "--duration-s", "4", "--out"])
        .arg(&rec_dir)
        .output()
        .unwrap();
    ok(&rec, "asv record");
    let info = bag_info(&rec_dir);
    assert_eq!(info["complete"], true, "{info}");
    let count = |topic: &str| {
        info["topics"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == topic)
            .map_or(0, |t| t["count"].as_u64().unwrap())
    };
    assert!(count("/clock") > 100, "{info}");
    assert!(count("/asv/odom") > 0, "{info}");

    // A model that cannot be built is refused by name, and the node keeps the one it has.
    let corrupt = tmp.path().join("corrupt");
    std::fs::create_dir(&corrupt).unwrap();
    std::fs::write(corrupt.join("ensemble.json"), "{ not json").unwrap();
    let (good, text, err) = param(
        domain,
        &[
            "set",
            "/asv/field_estimator",
            "weights_dir",
            corrupt.to_str().unwrap(),
        ],
    );
    assert!(
        good,
        "an unused weights_dir is a value like any: {text} {err}"
    );
    let (good, text, err) = param(
        domain,
        &["set", "/asv/field_estimator", "model", "ensemble"],
    );
    assert!(
        !good && err.contains("ensemble.json"),
        "a corrupt ensemble was not refused: {text} {err}"
    );
    let (good, value, err) = param(domain, &["get", "/asv/field_estimator", "model"]);
    assert!(good && value.trim() == "myopic", "{value:?} {err}");
    // A model that can be built replaces the old one mid-mission.
    let (good, text, err) = param(domain, &["set", "/asv/field_estimator", "model", "gp"]);
    assert!(good, "{text} {err}");
    wait_for_status_where(domain, &mut child, &out_dir, "model gp", |v| {
        v["active_model"] == "gp"
    });
    let out = wait_with_timeout(child, Duration::from_secs(240), "asv launch");
    ok(&out, "asv launch");
    let s = launch_summary(&out_dir);
    let mut models: Vec<&str> = s["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["model"].as_str().unwrap())
        .collect();
    models.dedup();
    assert_eq!(models, ["myopic", "gp"], "{}", s["statuses"]);
}

/// `asv launch --foxglove`: a client of the Foxglove WebSocket protocol (independent, Python)
/// connects to the running mission, finds every topic advertised with its ROS 2 schema, and
/// decodes the map and the ground truth as foxglove_msgs/Grid. The ground truth went out once,
/// before the client connected: the live view latches it as DDS does.
#[test]
fn foxglove_connects_to_a_running_mission_and_draws_its_grids() {
    let _suite = sharing();
    let domain = 142;
    let port = 38_142;
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("launch");
    let addr = format!("127.0.0.1:{port}");
    let mut child = launch(
        domain,
        &out_dir,
        &[
            "--planner",
            "value_greedy",
            "--budget",
            "60",
            "--time-scale",
            "30",
            "--foxglove",
            &addr,
        ],
    );
    wait_for_step(domain, &mut child, &out_dir, 1);
    let url = format!("ws://{addr}");
    let client = |topic: &str| -> Value {
        let out = common::run_peer(
            "foxglove_client.py",
            &[url.as_ref(), topic.as_ref(), "60".as_ref()],
        );
        serde_json::from_str(&out).unwrap()
    };
    let truth = client("/asv/ground_truth_grid");
    assert_eq!(truth["server"], "asv", "{truth}");
    assert_eq!(truth["subprotocol"], "foxglove.sdk.v1", "{truth}");
    let channels = truth["channels"].as_array().unwrap();
    for (topic, schema) in [
        ("/asv/map_grid", "foxglove_msgs/msg/Grid"),
        ("/asv/map", "grid_map_msgs/msg/GridMap"),
        ("/asv/odom", "nav_msgs/msg/Odometry"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/rosout", "rcl_interfaces/msg/Log"),
    ] {
        assert!(
            channels.contains(&json!([topic, "cdr", schema, "ros2msg"])),
            "{topic} not advertised: {channels:?}"
        );
    }
    let g = &truth["message"];
    assert_eq!(g["fields"], json!(["ground_truth"]), "{g}");
    assert_eq!(
        (g["column_count"].as_u64(), g["rows"].as_u64()),
        (Some(100), Some(100))
    );
    assert_eq!(g["cell_size"], json!([25.0, 25.0]));
    assert_eq!(
        (g["frame_id"].as_str(), &g["pose"]),
        (Some("map"), &json!([0.0, 0.0]))
    );
    let spill = &g["ranges"]["ground_truth"];
    assert!(
        spill["min"].as_f64().unwrap() >= 0.0 && spill["max"].as_f64().unwrap() > 0.5,
        "{g}"
    );
    let map = client("/asv/map_grid");
    assert_eq!(
        map["message"]["fields"],
        json!(["mean", "epistemic", "aleatoric", "observations"]),
        "{map}"
    );
    let out = wait_with_timeout(child, Duration::from_secs(240), "asv launch");
    ok(&out, "asv launch");
    // The live view is not served past the mission.
    assert!(
        std::net::TcpStream::connect(&addr).is_err(),
        "{addr} still open"
    );
}

/// `asv replay --foxglove`: a recorded run served to a Foxglove client, whose latched topics (the
/// ground truth, recorded once at the start) reach a client that connects after they were played.
#[test]
fn a_replayed_bag_is_served_to_foxglove() {
    let _suite = sharing();
    let domain = 143;
    let addr = "127.0.0.1:38143";
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/fixture_short");
    let mut replay = asv(domain)
        .arg("replay")
        .arg(&fixture)
        .args(["--loop", "--delay-s", "0", "--foxglove", addr])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let out = common::run_peer(
        "foxglove_client.py",
        &[
            format!("ws://{addr}").as_ref(),
            "/asv/ground_truth".as_ref(),
            "60".as_ref(),
        ],
    );
    let _ = replay.kill();
    let _ = replay.wait();
    let got: Value = serde_json::from_str(&out).unwrap();
    let channels = got["channels"].as_array().unwrap();
    assert!(
        channels.contains(&json!([
            "/asv/ground_truth",
            "cdr",
            "grid_map_msgs/msg/GridMap",
            "ros2msg"
        ])),
        "{got}"
    );
    assert!(
        got["message"]["repr"]
            .as_str()
            .unwrap()
            .contains("ground_truth"),
        "{got}"
    );
}

/// A foreign vessel in the loop: an Eclipse Cyclone DDS peer (Python) takes the place of
/// sensor_sim and waypoint_follower as the README's vessel contract says (odometry, arrival,
/// one reading per cell of each segment, a navigation map), with its own kinematics, and our
/// field_estimator and planner, started by `asv launch --nodes field_estimator,planner`, fly the
/// default path (ensemble + MCTS) to the end of the budget. The vessel reads the field that
/// `asv scenario` writes without noise, on both sides: a peer's noise cannot be our sensor's
/// draw, and one noisy pair (the paper's 0.1) took different MCTS decisions from the second one
/// on (nRMSE 0.94 against 0.63), so only equal readings make the in-process comparison measure
/// the integration. Without /clock the nodes stamp with the system clock. A second, short run
/// without any ground truth (a real vessel's case) completes with no metrics.
#[test]
fn a_foreign_vessel_on_cyclone_dds_flies_the_in_process_mission() {
    let _suite = sharing();
    let domain = 144;
    let tmp = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // The shipped parameters with a sensor without noise.
    let params = tmp.path().join("params");
    std::fs::create_dir(&params).unwrap();
    for entry in std::fs::read_dir(root.join("params")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            std::fs::copy(&path, params.join(path.file_name().unwrap())).unwrap();
        }
    }
    let scenario = std::fs::read_to_string(params.join("scenario.yaml")).unwrap();
    let noiseless = scenario.replace("noise_std: 0.1 ", "noise_std: 0.0 ");
    assert_ne!(
        noiseless, scenario,
        "the shipped sensor noise is no longer 0.1"
    );
    std::fs::write(params.join("scenario.yaml"), noiseless).unwrap();

    let inproc = common::asv()
        .arg("mission")
        .arg("--params")
        .arg(&params)
        .args(["--budget", "40", "--out"])
        .arg(tmp.path().join("mission"))
        .output()
        .unwrap();
    ok(&inproc, "asv mission");
    let m = summary(&tmp.path().join("mission"));
    let field = tmp.path().join("field.npy");
    let scenario = common::asv()
        .args(["scenario", "--seed", &m["seed"].to_string(), "--out"])
        .arg(&field)
        .output()
        .unwrap();
    ok(&scenario, "asv scenario");

    let peer = root.join("tests/peers/cyclone_peer.py");
    let fly = |out: &Path, budget: &str, truth: bool| {
        let mut vessel = Command::new(common::python());
        vessel
            .arg(&peer)
            .args(["vessel", "--noise-std", "0", "--seconds", "170", "--field"])
            .arg(&field)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if truth {
            vessel.arg("--truth");
        }
        let vessel = vessel.spawn().unwrap();
        let launch = asv(domain)
            .arg("launch")
            .arg(&params)
            .args(["--budget", budget, "--nodes", "field_estimator,planner"])
            .args(["--timeout-s", "150", "--out"])
            .arg(out)
            .arg("--bin-dir")
            .arg(bin_dir())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let launched = wait_with_timeout(launch, Duration::from_secs(180), "asv launch");
        let flown = wait_with_timeout(vessel, Duration::from_secs(30), "the Cyclone vessel");
        ok(&launched, "asv launch");
        ok(&flown, "the Cyclone vessel");
        serde_json::from_slice::<Value>(&flown.stdout).unwrap()
    };

    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let out = tmp.path().join("launch");
    let v = fly(&out, "40", true);
    let ended = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let l = launch_summary(&out);
    assert_eq!(v["finished"], true, "{v}");
    assert_eq!(
        (&l["model"], &l["planner"]),
        (&json!("ensemble"), &json!("mcts"))
    );
    assert_eq!(v["observations"], l["observations"], "{v}");
    // The same readings: the same decisions, path and map.
    assert_eq!(l["decisions"], m["decisions"]);
    assert_eq!(l["path"], m["path"]);
    let (a, b) = (
        l["final_nrmse"].as_f64().unwrap(),
        m["final_nrmse"].as_f64().unwrap(),
    );
    assert!(
        (a - b).abs() <= 0.05,
        "nRMSE: foreign vessel {a}, in process {b}"
    );
    // Every waypoint on the grid, stamped with the system clock (no /clock in this run).
    let waypoints = v["waypoints"].as_array().unwrap();
    assert!(!waypoints.is_empty());
    for w in waypoints {
        let (x, y) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
        assert!(
            (0.0..2500.0).contains(&x) && (0.0..2500.0).contains(&y),
            "{w}"
        );
        let stamp = w[2].as_f64().unwrap() + w[3].as_f64().unwrap() * 1e-9;
        assert!(
            (started - 1.0..ended + 1.0).contains(&stamp),
            "waypoint stamp {stamp} outside the run ({started}..{ended})"
        );
    }
    for node in ["field_estimator", "planner"] {
        let text = std::fs::read_to_string(out.join(format!("params/{node}.yaml"))).unwrap();
        assert!(text.contains("use_sim_time: false"), "{node}: {text}");
    }
    // The bag decodes in the independent readers (run_peer fails on any problem), holds every
    // reading and decision, and nothing of the simulated nodes.
    let bag: Value =
        serde_json::from_str(&common::run_peer("check_bag.py", &[out.as_os_str()])).unwrap();
    let mb = &bag["mcap_ros2"];
    let n = l["observations"].as_u64().unwrap();
    let seqs: Vec<u64> = mb["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o[0].as_u64().unwrap())
        .collect();
    assert_eq!(seqs, (0..n).collect::<Vec<_>>());
    let counts = &mb["counts"];
    assert_eq!(counts["/asv/map"], counts["/asv/map_info"], "{counts}");
    // The vessel's simulator published the truth: the estimator scored its maps live.
    check_metrics(mb, &l);
    assert_eq!(
        counts["/asv/status"].as_u64().unwrap(),
        l["decisions"].as_u64().unwrap() + 1
    );
    for absent in ["/clock", "/tf", "/asv/fix"] {
        assert!(counts.get(absent).is_none(), "{absent} in {counts}");
    }

    // A vessel with no ground truth: the mission completes, the summary has no metrics.
    let out = tmp.path().join("no_truth");
    let v = fly(&out, "8", false);
    assert_eq!(v["finished"], true, "{v}");
    let l = launch_summary(&out);
    assert!(l["decisions"].as_u64().unwrap() > 0, "{l}");
    assert_eq!(
        (&l["final_nrmse"], &l["final_iou"]),
        (&Value::Null, &Value::Null)
    );
    // No truth, no live metrics.
    assert_eq!(
        l["bag"]["messages"]["/asv/map_metrics"]
            .as_u64()
            .unwrap_or(0),
        0,
        "{}",
        l["bag"]
    );
    assert!(out.join("mission.png").is_file());
}

/// ROS 2 security (SROS2) through the node set: with a keystore made by `asv security`, Enforce
/// and every message encrypted, the mission is the in-process one; a participant without
/// credentials (a plain rustdds one: `asv topic list`; and the Cyclone DDS peer) discovers none
/// of our topics, hears nothing, and its waypoints never reach a reader; the packets on the
/// loopback carry no frame id, layer name or type name in clear (a plain run's do).
#[test]
fn a_secured_mission_is_the_plain_one_and_strangers_get_nothing() {
    let _suite = sharing();
    let domain = 146;
    let tmp = tempfile::tempdir().unwrap();
    let ks = tmp.path().join("keystore");
    ok(
        &common::asv()
            .args(["security", "create-keystore"])
            .arg(&ks)
            .output()
            .unwrap(),
        "asv security create-keystore",
    );
    let mut enclaves = common::asv();
    enclaves.args(["security", "create-enclave"]).arg(&ks);
    for node in [
        "sensor_sim",
        "waypoint_follower",
        "field_estimator",
        "planner",
        "operator",
    ] {
        enclaves.arg(format!("/asv/{node}"));
    }
    ok(&enclaves.output().unwrap(), "asv security create-enclave");
    let secured = |mut c: Command| {
        c.env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", &ks)
            .env(
                "RUST_LOG",
                "warn,asv_runtime::dds=info,rustdds=off,ros2_client=error",
            );
        c
    };
    let peer = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers/cyclone_peer.py");
    let cyclone = |args: &[&str]| {
        Command::new(common::python())
            .arg(&peer)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    // What crosses the loopback on this domain: the frame id `map` and the layer name `epistemic`
    // as CDR strings, the map's DDS type name (in discovery), and a map's known values: its
    // GridMapInfo's resolution, length_x and length_y (25 m, 2,500 m, 2,500 m as three
    // little-endian float64s).
    let needles = [
        "040000006d617000",
        "0a0000006570697374656d696300",
        "677269645f6d61705f6d7367733a3a6d73673a3a6464735f3a3a477269644d61705f",
        "0000000000003940000000000088a340000000000088a340",
    ];
    let capture = || {
        let child = Command::new(common::python())
            .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/peers/capture_rtps.py"))
            .args(["--domain", &domain.to_string(), "--seconds", "170"])
            // rustdds's messages only: the Cyclone peers beside the mission are in clear.
            .args(["--vendor", "0112"])
            .args(needles)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(500));
        child
    };
    let captured = |child: Child| -> Value {
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let out = wait_with_timeout(child, Duration::from_secs(10), "the capture");
        ok(&out, "capture_rtps.py");
        serde_json::from_slice(&out.stdout).unwrap()
    };
    // The control: a short plain mission shows them in clear (so the capture sees our traffic).
    let plain = capture();
    let control = launch(
        domain,
        &tmp.path().join("plain"),
        &["--planner", "value_greedy", "--budget", "5"],
    );
    ok(
        &wait_with_timeout(control, Duration::from_secs(180), "plain asv launch"),
        "plain asv launch",
    );
    let clear = captured(plain);
    for n in needles {
        assert!(
            clear["found"][n].as_u64().unwrap() > 0,
            "{n} not seen in clear: {clear}"
        );
    }

    let wire = capture();
    let listener = cyclone(&["listen", "--seconds", "20"]);
    // Waypoints into the mission (after 3 s, matched or not): (10 + k, 20 + k), k = 0, 1, 2.
    let injector = cyclone(&[
        "publish",
        "--count",
        "0",
        "--waypoints",
        "3",
        "--seconds",
        "3",
    ]);
    let args = ["--planner", "value_greedy", "--budget", "20"];
    let out_dir = tmp.path().join("launch");
    let mut launch = secured(asv(domain));
    launch
        .args(["launch", "--model", "myopic", "--timeout-s", "150", "--out"])
        .arg(&out_dir)
        .arg("--bin-dir")
        .arg(bin_dir())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = launch.spawn().unwrap();
    // A plain participant looking while the mission runs.
    std::thread::sleep(Duration::from_secs(2));
    let list = asv(domain)
        .args(["topic", "list", "--wait-s", "3"])
        .output()
        .unwrap();
    // Its parameter requests while the mission runs: swapping the planner to MCTS would change
    // the path.
    let stranger = |args: &[&str]| {
        asv(domain)
            .arg("param")
            .args(args)
            .args(["--timeout-s", "8"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let set = stranger(&["set", "/asv/planner", "algorithm", "mcts"]);
    let listed = stranger(&["list", "/asv/planner"]);
    // And its waypoints: ten to the south-west corner, which the mission never goes to.
    let pub_waypoints = |domain: u16| {
        asv(domain)
            .args(["topic", "pub", "/asv/waypoint", STRANGE_WAYPOINT])
            .args(["--times", "10", "--rate", "5", "--wait-s", "3"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let waypoints = pub_waypoints(domain);
    let out = wait_with_timeout(child, Duration::from_secs(180), "asv launch");
    ok(&out, "secured asv launch");
    let wire = captured(wire);
    assert!(wire["datagrams"].as_u64().unwrap() > 100, "{wire}");
    for n in needles {
        assert_eq!(
            wire["found"][n], 0,
            "{n} crossed the loopback in clear: {wire}"
        );
    }
    ok(&list, "asv topic list");
    // (The Cyclone peers' own observations, map and waypoint endpoints are unsecured and seen;
    // none of the topics only our nodes have.)
    let list = String::from_utf8_lossy(&list.stdout);
    for ours in [
        "/asv/status ",
        "/asv/odom ",
        "/asv/plan ",
        "/asv/map_info ",
        "/asv/ground_truth ",
        "/tf ",
        "/rosout ",
        "[rosgraph_msgs/msg/Clock]",
    ] {
        assert!(
            !list.contains(ours),
            "a participant without credentials discovered {ours}in:\n{list}"
        );
    }
    let heard = wait_with_timeout(listener, Duration::from_secs(60), "cyclone listener");
    ok(&heard, "cyclone listener");
    let heard: Value = serde_json::from_slice(&heard.stdout).unwrap();
    for what in ["observations", "maps"] {
        assert_eq!(heard[what], json!([]), "Cyclone heard {what}: {heard}");
    }
    // Waypoints it heard are the other strangers' only (the Cyclone participant's and the
    // plain rustdds one's: unsecured, they match each other), never one of our planner's.
    let mut strangers = 0;
    for w in heard["waypoints"].as_array().unwrap() {
        let (x, y) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
        let k = (y / 25.0 - 10.5).round();
        if x == 12.5 && y == 12.5 {
            strangers += 1;
            continue;
        }
        assert!(
            (0.0..3.0).contains(&k) && x == (20.5 + k) * 25.0 && y == (10.5 + k) * 25.0,
            "Cyclone heard one of our waypoints: {w}"
        );
    }
    assert!(
        strangers > 0,
        "Cyclone heard none of the plain stranger's waypoints: {heard}"
    );
    let injected = wait_with_timeout(injector, Duration::from_secs(60), "cyclone publisher");
    ok(&injected, "cyclone publisher");
    let published = wait_with_timeout(waypoints, Duration::from_secs(60), "asv topic pub");
    ok(&published, "a stranger's asv topic pub");
    assert_eq!(
        String::from_utf8_lossy(&published.stdout).trim(),
        "published 10 on /asv/waypoint"
    );
    for (what, child) in [("set", set), ("list", listed)] {
        let o = wait_with_timeout(child, Duration::from_secs(30), "a stranger's asv param");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("offers no parameter services"),
            "a stranger's `asv param {what}` on the planner: {err}"
        );
    }

    // The same mission as in process (and so as without security): the injected waypoints
    // moved nothing.
    let m = myopic_mission(&tmp.path().join("mission"), &args);
    let l = launch_summary(&out_dir);
    assert_eq!(
        l["path"],
        m["path"],
        "the secured mission's path; what its nodes said:\n{}",
        warnings(&out_dir.join("logs"))
    );
    assert_same_mission("secured", &l, &m, &["final_nrmse", "final_iou"]);
    let logs = std::fs::read_to_string(out_dir.join("logs/planner.log")).unwrap();
    assert!(
        logs.contains("security: enclave /asv/planner"),
        "the planner ran without its enclave:\n{logs}"
    );
    assert!(
        !l["path"].as_array().unwrap().contains(&json!([0, 0])),
        "the vessel went to the stranger's waypoint"
    );
    // The control: the same stranger's waypoints reach a reader without security.
    let echo = asv(domain + 10)
        .args([
            "topic",
            "echo",
            "/asv/waypoint",
            "--count",
            "3",
            "--timeout-s",
            "40",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let control = pub_waypoints(domain + 10);
    ok(
        &wait_with_timeout(control, Duration::from_secs(60), "asv topic pub"),
        "asv topic pub (control)",
    );
    let heard = wait_with_timeout(echo, Duration::from_secs(60), "asv topic echo");
    ok(&heard, "asv topic echo (control)");
    let heard: Vec<Value> = String::from_utf8_lossy(&heard.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(heard.len(), 3, "{heard:?}");
    for w in heard {
        assert_eq!(w["pose"]["position"]["x"], 12.5, "{w}");
    }
    // A message that is not the topic's type, and a topic that is not ours: refused, named.
    for (topic, message, says) in [
        (
            "/asv/waypoint",
            r#"{"pose": {"position": {"x": 1}}}"#,
            "not a geometry_msgs/msg/PoseStamped in JSON",
        ),
        (
            "/asv/waypoints",
            STRANGE_WAYPOINT,
            "`/asv/waypoints` is not a topic",
        ),
    ] {
        let o = asv(domain + 10)
            .args(["topic", "pub", topic, message, "--wait-s", "0"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{topic}: {err}");
    }
    let o = asv(domain + 10)
        .args([
            "topic",
            "pub",
            "/asv/waypoint",
            STRANGE_WAYPOINT,
            "--rate",
            "2e9",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--rate 2000000000"),
        "{err}"
    );
}

/// A waypoint to the centre of cell (0, 0), in the JSON of `asv topic pub` (its frame id not
/// `map`, which the secured test looks for on the wire).
const STRANGE_WAYPOINT: &str = r#"{"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "shore"},
    "pose": {"position": {"x": 12.5, "y": 12.5, "z": 0.0},
             "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}"#;

/// A full disk stops the recording, not the mission: the bag directory on a 400 kB tmpfs (a
/// mount namespace of the test's own) fills within seconds; the mission still runs to its end
/// (the planner logs that it goes on without its checkpoint), `asv launch` then fails naming
/// the cause (no space left on device) and what the bag holds and lost, and `asv bag recover`
/// makes a bag of what was written.
#[test]
fn a_full_disk_stops_the_recording_not_the_mission() {
    let _suite = sharing();
    let domain = 147;
    let tmp = tempfile::tempdir().unwrap();
    let small = tmp.path().join("small");
    let kept = tmp.path().join("kept");
    std::fs::create_dir_all(&small).unwrap();
    std::fs::create_dir_all(&kept).unwrap();
    let script = format!(
        "mount -t tmpfs -o size=400k tmpfs {small} || exit 99; \
         \"$0\" \"$@\"; rc=$?; cp -r {small}/run/logs {small}/run/run.mcap {kept}/; exit $rc",
        small = small.display(),
        kept = kept.display()
    );
    let out = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .arg(env!("CARGO_BIN_EXE_asv"))
        .args(["launch", "--model", "myopic", "--planner", "value_greedy"])
        .args(["--budget", "20", "--timeout-s", "120", "--bin-dir"])
        .arg(bin_dir())
        .arg("--out")
        .arg(small.join("run"))
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RUST_LOG", "info,rustdds=off,ros2_client=error")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(99), "no tmpfs: {err}");
    assert!(
        !out.status.success()
            && err.contains("the recording stopped")
            && err.contains("No space left on device")
            && err.contains("the mission itself completed"),
        "{}: {err}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout)
    );
    let planner = std::fs::read_to_string(kept.join("logs/planner.log")).unwrap();
    assert!(
        planner.contains("mission finished") && planner.contains("without a checkpoint"),
        "{planner}"
    );
    let fixed = tmp.path().join("fixed");
    let rec = common::asv()
        .args(["bag", "recover"])
        .arg(kept.join("run.mcap"))
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    ok(&rec, "asv bag recover");
    let info = bag_info(&fixed);
    assert!(
        info["topics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["name"] == "/asv/ground_truth" && t["count"] == 1),
        "{info}"
    );
    // The launch said what the bag holds and what it lost: the recovered bag spans the seconds
    // it said were kept; readings were among the samples lost after them.
    let said = |before: &str, after: &str| -> f64 {
        let rest = &err[err
            .find(before)
            .unwrap_or_else(|| panic!("no `{before}` in {err}"))
            + before.len()..];
        rest[..rest.find(after).unwrap()].parse().unwrap()
    };
    let kept_s = said("the bag holds the first ", " s of the recording");
    let lost = said("lost after that: ", " samples (");
    let span_s = (info["end_ns"].as_f64().unwrap() - info["start_ns"].as_f64().unwrap()) * 1e-9;
    assert!(
        (span_s - kept_s).abs() <= 0.1,
        "{span_s} s recovered: {err}"
    );
    assert!(lost > 0.0 && err.contains("/asv/observations "), "{err}");
}
