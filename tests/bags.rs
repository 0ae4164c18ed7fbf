//! Recorded bags offline: `asv reevaluate` reproduces the committed fixture's run exactly and
//! answers what-if questions; `asv bag info` and `asv reevaluate` meet truncated, corrupt and
//! foreign files with a clear error or what can be read, never a panic.
#![allow(clippy::unwrap_used)]

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/fixture_short")
}

/// Messages a `bag info --json` report counts over all topics.
fn messages(report: &Value) -> u64 {
    report["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["count"].as_u64().unwrap())
        .sum()
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// `asv reevaluate [options] FIXTURE --out OUT`, which must succeed.
fn reevaluate(options: &[&str], out: &Path) {
    reevaluate_bag(&fixture(), options, out);
}

/// `asv reevaluate [options] BAG --out OUT`, which must succeed; returns its stderr.
fn reevaluate_bag(bag: &Path, options: &[&str], out: &Path) -> String {
    let o = common::asv()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("reevaluate")
        .args(options)
        .arg(bag)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

/// The fixture rewritten with its first waypoint sent twice, a second apart, as the planner's
/// watchdog does when the vessel makes no progress.
fn with_a_resent_waypoint(out: &Path) {
    use asv_runtime::bag;
    let mut messages = Vec::new();
    let report = bag::read(&fixture(), |m| messages.push(m.clone())).unwrap();
    let mut w = bag::BagWriter::create(out).unwrap();
    for (name, entries) in &report.metadata {
        if name != "rosbag2" {
            w.metadata(name, entries.clone()).unwrap();
        }
    }
    let types = asv_msgs::all_types();
    let mut ids = std::collections::BTreeMap::new();
    for t in &report.topics {
        let info = types.iter().find(|i| i.ros_name() == t.type_name).unwrap();
        let qos = bag::qos_from_yaml(&t.qos_yaml);
        ids.insert(t.name.clone(), w.add_topic(&t.name, info, qos).unwrap());
    }
    let mut resent = false;
    for m in &messages {
        w.write(ids[&m.topic], m.log_ns, m.publish_ns, &m.data)
            .unwrap();
        if m.topic.ends_with("/waypoint") && !resent {
            let later = m.log_ns + 1_000_000_000;
            w.write(ids[&m.topic], later, later, &m.data).unwrap();
            resent = true;
        }
    }
    assert!(resent);
    w.finish().unwrap();
}

#[test]
fn the_fixture_is_reproduced_and_what_ifs_are_answered() {
    let tmp = tempfile::tempdir().unwrap();
    reevaluate(&[], &tmp.path().join("same"));
    let r = json(&tmp.path().join("same/reevaluation.json"));
    let summary = json(&fixture().join("summary.json"));
    assert_eq!(r["decisions"], summary["decisions"]);
    assert_eq!(r["same_waypoint"], summary["decisions"], "{r}");
    assert_eq!(r["max_mean_difference"], 0.0);
    assert_eq!(
        r["maps_compared"], summary["decisions"],
        "every decision's map compared"
    );
    assert_eq!(r["reproduces_the_recording"], true);
    assert!(tmp.path().join("same/reevaluation.png").is_file());
    // Not again onto the same output.
    let o = common::asv()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("reevaluate")
        .arg(fixture())
        .arg("--out")
        .arg(tmp.path().join("same"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("already holds a run"),
        "{err}"
    );

    // A waypoint the planner sent again is one decision, not two: still reproduced.
    let resent = tmp.path().join("resent");
    with_a_resent_waypoint(&resent);
    reevaluate_bag(&resent, &[], &tmp.path().join("resent_re"));
    let r = json(&tmp.path().join("resent_re/reevaluation.json"));
    assert_eq!(r["decisions"], summary["decisions"], "{r}");
    assert_eq!(r["reproduces_the_recording"], true, "{r}");

    // Naming the recorded model and planner changes nothing: still reproduced.
    let (model, planner) = (
        summary["model"].as_str().unwrap(),
        summary["planner"].as_str().unwrap(),
    );
    reevaluate(
        &["--model", model, "--planner", planner],
        &tmp.path().join("named"),
    );
    let named = json(&tmp.path().join("named/reevaluation.json"));
    assert_eq!(named["reproduces_the_recording"], true, "{named}");
    assert!(tmp.path().join("same/reevaluation.png").is_file());

    reevaluate(
        &["--model", "gp", "--planner", "uncertainty_greedy"],
        &tmp.path().join("whatif"),
    );
    let w = json(&tmp.path().join("whatif/reevaluation.json"));
    assert_eq!(w["model"], "gp");
    // Another model gives other maps (and so, here, other decisions): seen, not assumed.
    assert!(w["max_mean_difference"].as_f64().unwrap() > 0.01, "{w}");
    assert_eq!(w["reproduces_the_recording"], false);
    let steps = w["steps"].as_array().unwrap();
    assert_eq!(steps.len() as u64, summary["decisions"].as_u64().unwrap());
    assert!(
        steps
            .iter()
            .all(|s| s["planner"] == "uncertainty_greedy" && s["nrmse"].is_number())
    );

    let out = common::asv()
        .args(["reevaluate", "--model", "kriging"])
        .arg(fixture())
        .arg("--out")
        .arg(tmp.path().join("bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("kriging"), "{err}");
}

#[test]
fn damaged_and_foreign_files_get_clear_answers() {
    let tmp = tempfile::tempdir().unwrap();
    let mcap = std::fs::read_dir(fixture())
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let info = |path: &Path| {
        let out = common::asv()
            .args(["bag", "info", "--json"])
            .arg(path)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (good, text, _) = info(&fixture());
    assert!(good);
    let full: Value = serde_json::from_str(&text).unwrap();
    let total = messages(&full);
    assert!(full["complete"].as_bool().unwrap() && total > 0);

    // Cut in half: what is readable, and said so.
    let cut = tmp.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let (good, text, err) = info(&cut);
    assert!(good, "{err}");
    let half: Value = serde_json::from_str(&text).unwrap();
    let got = messages(&half);
    assert!(
        !half["complete"].as_bool().unwrap() && got < total,
        "{half}"
    );
    let fixed = tmp.path().join("fixed");
    let out = common::asv()
        .args(["bag", "recover"])
        .arg(&cut)
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The recovered half keeps the run's parameters: its decisions replay, each reproduced.
    let err = reevaluate_bag(&fixed, &[], &tmp.path().join("fixed_re"));
    let r = json(&tmp.path().join("fixed_re/reevaluation.json"));
    let decisions = r["decisions"].as_u64().unwrap();
    let all = json(&fixture().join("summary.json"))["decisions"]
        .as_u64()
        .unwrap();
    assert!(
        decisions > 0 && decisions < all,
        "{decisions} of {all}: {err}"
    );
    assert_eq!(r["same_waypoint"], decisions, "{r}");

    // A corrupt chunk: bytes flipped in the middle.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let corrupt = tmp.path().join("corrupt.mcap");
    std::fs::write(&corrupt, &bad).unwrap();
    let (good, text, err) = info(&corrupt);
    // Read up to the damaged chunk, and said so: its checksum no longer matches.
    assert!(good, "{err}");
    let v: Value = serde_json::from_str(&text).unwrap();
    let got = messages(&v);
    let damage = v["damage"].as_str().unwrap_or("");
    assert!(
        got < total && damage.to_lowercase().contains("crc"),
        "{got} of {total} messages, damage {damage:?}"
    );

    // Not a bag at all, and a missing one.
    let junk = tmp.path().join("notes.mcap");
    std::fs::write(&junk, b"these are not the bytes you are looking for").unwrap();
    let (good, _, err) = info(&junk);
    assert!(
        !good && err.contains("not an MCAP file") && err.contains("notes.mcap"),
        "{err}"
    );
    let (good, _, err) = info(&tmp.path().join("nothing"));
    assert!(!good && err.contains("nothing"), "{err}");
    let out = common::asv()
        .arg("reevaluate")
        .arg(&junk)
        .arg("--out")
        .arg(tmp.path().join("r"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("notes.mcap"), "{err}");
}

/// Each node's (and the launch's monitor's) decode of its DDS inputs, as the fuzz targets run it.
#[path = "../fuzz/src/node_inputs.rs"]
mod node_inputs;

/// Every input the fuzzers kept (fuzz/corpus/, grown by fuzz/run.sh) and every input that once
/// crashed the reader (fuzz/regressions/) goes through the bag reader, the CDR decoders and each
/// node's decode of its inputs again: an error or a value, never a panic.
#[test]
fn the_fuzz_corpora_replay_without_a_panic() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let files = |target: &str| -> Vec<Vec<u8>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root.join(target))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v.iter().map(|p| std::fs::read(p).unwrap()).collect()
    };
    let mut bags = files("bag_reader");
    assert!(!bags.is_empty(), "no bag corpus: run fuzz/run.sh");
    // Inputs that once crashed the reader (kept apart: `cargo fuzz cmin` may drop them).
    for e in std::fs::read_dir(root.join("../regressions/bag_reader")).unwrap() {
        bags.push(std::fs::read(e.unwrap().path()).unwrap());
    }
    for b in &bags {
        let _ = asv_runtime::bag::read_bytes(b, Path::new("corpus.mcap"), |_| {});
    }
    let cdr = files("cdr_decoders");
    assert!(!cdr.is_empty(), "no CDR corpus: run fuzz/run.sh");
    for d in &cdr {
        asv_msgs::roundtrip_any(d).unwrap();
    }
    type Decode = fn(&[u8]);
    let nodes: [(&str, Decode); 5] = [
        ("sensor_sim_inputs", node_inputs::sensor_sim),
        ("field_estimator_inputs", node_inputs::field_estimator),
        ("planner_inputs", node_inputs::planner),
        ("waypoint_follower_inputs", node_inputs::waypoint_follower),
        ("launch_monitor_inputs", node_inputs::launch_monitor),
    ];
    for (target, decode) in nodes {
        let inputs = files(target);
        assert!(inputs.len() >= 5, "{target}: no corpus: run fuzz/run.sh");
        for d in &inputs {
            decode(d);
        }
    }
}

/// `asv export` of the fixture: rasterio finds every cell's three values at the cell centre's
/// latitude and longitude (PROJ's conversion), shapely finds the spill extent valid with the
/// area of the map's cells at or above 0.05, and every reading is where it was taken. An
/// existing output is refused; a bag without a map is named.
#[test]
fn an_exported_run_is_read_by_gis_tools_where_it_was() {
    let export = |bag: &Path, out: &Path| {
        common::asv()
            .arg("export")
            .arg(bag)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("export");
    let o = export(&fixture(), &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let origin = asv_core::geo::MapOrigin::default();
    let args = [
        out.to_str().unwrap().to_owned(),
        fixture().to_str().unwrap().to_owned(),
        origin.latitude_deg.to_string(),
        origin.longitude_deg.to_string(),
        origin.altitude_m.to_string(),
    ];
    let args: Vec<&std::ffi::OsStr> = args.iter().map(std::ffi::OsStr::new).collect();
    let r: Value = serde_json::from_str(&common::run_peer("check_export.py", &args)).unwrap();
    assert_eq!(r["crs"], "EPSG:4326", "{r}");
    assert_eq!(r["bands"], 3);
    assert_eq!(r["shape"], serde_json::json!([100, 100]));
    assert_eq!(
        r["descriptions"],
        serde_json::json!(["mean", "epistemic", "aleatoric"])
    );
    assert_eq!(r["cells_mismatched"], 0, "{r}");
    assert_eq!(r["extent_valid"], true, "{r}");
    let cells = r["map_cells_above"].as_f64().unwrap();
    assert!(cells > 0.0, "{r}");
    let area = r["extent_area_m2"].as_f64().unwrap();
    let expected = cells * r["cell_area_m2"].as_f64().unwrap();
    assert!(
        (area - expected).abs() < 0.01 * expected,
        "{area} vs {expected}: {r}"
    );
    assert!(r["track_points"].as_u64().unwrap() >= 2, "{r}");
    assert_eq!(r["readings"], r["observations"], "{r}");
    assert!(r["reading_max_error_m"].as_f64().unwrap() < 0.1, "{r}");
    assert!(r.get("sequence_mismatch").is_none(), "{r}");
    // Never over an earlier export; a file that is no bag is named.
    let again = export(&fixture(), &out);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds"));
    let not_a_bag = tmp.path().join("x.mcap");
    std::fs::write(&not_a_bag, b"nothing").unwrap();
    let bad = export(&not_a_bag, &tmp.path().join("e2"));
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("x.mcap"));
}
