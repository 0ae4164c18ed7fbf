//! Each node's decode of its DDS inputs, as the node does it: the sample's bytes decoded as a
//! subscription decodes them (rustdds's reader: the encapsulation header, then rustdds's CDR
//! deserializer) and as a bag's are (our own CDR decoder: `asv replay`, `asv reevaluate`), then
//! the pure checks its main applies before anything is used (the grid of a map, the cell of a
//! position, the readings' rules, the planner's decision gate). Any bytes: a refusal or a
//! value, never a panic. The first byte picks the topic. Shared by the fuzz targets
//! (fuzz/fuzz_targets/*_inputs.rs) and the test suite's replay of their corpora
//! (tests/bags.rs, which includes this file by path).

use asv_core::grid::GridFrame;
use asv_msgs::RosMessage;
use asv_msgs::geometry_msgs::PoseStamped;
use asv_msgs::grid_map_msgs::GridMap;
use asv_msgs::msg::{MapInfo, MissionStatus, Observation};
use asv_msgs::nav_msgs::Odometry;
use asv_msgs::rosgraph_msgs::Clock;
use field_estimator::readings::Readings;
use planner::gate::DecisionGate;
use rustdds::no_key::DeserializerAdapter;
use rustdds::{CDRDeserializerAdapter, SerializedPayload};
use std::time::{Duration, Instant};

/// What `asv launch`'s monitor makes of the mission's messages (the binary's own module).
#[path = "../../src/cli/launch/monitor.rs"]
#[allow(dead_code)]
mod monitor;

/// The grid of the shipped parameters: 100 x 100 cells of 25 m.
const FRAME: GridFrame = GridFrame {
    size: 100,
    resolution: 25.0,
};

/// A sample's bytes (encapsulation header first) as rustdds's reader hands them to a
/// subscription: a payload of a representation it reads, decoded by its CDR deserializer.
fn on_the_wire<M: serde::de::DeserializeOwned>(bytes: &[u8]) -> Option<M> {
    let payload =
        SerializedPayload::from_bytes(&rustdds::bytes::Bytes::copy_from_slice(bytes)).ok()?;
    let rep = *CDRDeserializerAdapter::<M>::supported_encodings()
        .iter()
        .find(|r| **r == payload.representation_identifier)?;
    CDRDeserializerAdapter::<M>::from_bytes(&payload.value, rep).ok()
}

/// `bytes` decoded both ways a node meets a message, off the wire and out of a bag: each
/// value that a decoder accepts.
fn decoded<M: RosMessage + serde::de::DeserializeOwned>(bytes: &[u8]) -> Vec<M> {
    let mut out: Vec<M> = on_the_wire(bytes).into_iter().collect();
    out.extend(M::from_cdr(bytes).ok());
    out
}

/// Splits off the byte that picks the topic.
fn pick(data: &[u8], topics: u8) -> Option<(u8, &[u8])> {
    data.split_first().map(|(&p, rest)| (p % topics, rest))
}

/// A grid map as its readers take it: on the run's grid, with the layers they use.
fn grid_map(bytes: &[u8], layers: &[&str]) {
    for m in decoded::<GridMap>(bytes) {
        let Ok(frame) = GridFrame::of(&m) else {
            continue;
        };
        for layer in layers {
            if let Ok(values) = frame.layer(&m, layer) {
                assert_eq!(values.len(), frame.size * frame.size, "{layer}");
            }
        }
        let _ = frame.readings(&m);
        if let Ok(water) = frame.water(&m) {
            assert_eq!(water.len(), frame.size * frame.size);
        }
    }
}

/// A position as the nodes take one: a cell of the grid or none, never a cell off it.
fn cell(x: f64, y: f64) -> Option<(usize, usize)> {
    let cell = FRAME.cell(x, y);
    if let Some((r, c)) = cell {
        assert!(r < FRAME.size && c < FRAME.size, "({x}, {y}) -> {cell:?}");
    }
    cell
}

/// sensor_sim reads `odom` (where the vessel is) and `waypoint` (where it goes).
pub fn sensor_sim(data: &[u8]) {
    let Some((topic, bytes)) = pick(data, 2) else {
        return;
    };
    match topic {
        0 => {
            for o in decoded::<Odometry>(bytes) {
                cell(o.pose.pose.position.x, o.pose.pose.position.y);
            }
        }
        _ => {
            for w in decoded::<PoseStamped>(bytes) {
                cell(w.pose.position.x, w.pose.position.y);
            }
        }
    }
}

/// field_estimator reads `observations` (each a reading by its writer and sequence number),
/// `ground_truth` and `/clock`.
pub fn field_estimator(data: &[u8]) {
    let Some((topic, bytes)) = pick(data, 3) else {
        return;
    };
    match topic {
        0 => {
            // Several readings in a row from two writers, as a stream brings them.
            let mut readings = Readings::default();
            let mut rest = bytes;
            let mut kept = 0usize;
            while let Some((&len, tail)) = rest.split_first() {
                let (one, next) = tail.split_at((len as usize).min(tail.len()));
                rest = next;
                for o in decoded::<Observation>(one) {
                    let writer = [len & 1; 16];
                    let taken = readings.take(
                        writer,
                        o.sequence,
                        cell(o.position.x, o.position.y),
                        o.value,
                    );
                    if !matches!(
                        taken,
                        field_estimator::readings::Taken::OffGrid
                            | field_estimator::readings::Taken::Repeat { .. }
                            | field_estimator::readings::Taken::Again
                            | field_estimator::readings::Taken::Resent
                    ) {
                        kept += 1;
                    }
                }
            }
            let samples = readings.samples();
            assert_eq!(samples.len(), kept);
            let (usable, rejected) = field_estimator::usable(&samples, FRAME.size);
            assert!(usable.iter().all(|s| s.usable()));
            assert!(rejected <= samples.len());
        }
        1 => grid_map(bytes, &["ground_truth"]),
        _ => {
            for c in decoded::<Clock>(bytes) {
                let _ = c.clock.as_secs_f64();
            }
        }
    }
}

/// The planner reads `map`, `map_info`, `odom`, `arrival` and `navigation_map`; the maps' reading
/// counts, the odometry and the arrivals go through its decision gate.
pub fn planner(data: &[u8]) {
    let Some((topic, bytes)) = pick(data, 5) else {
        return;
    };
    let mut gate = DecisionGate::new(FRAME, Some((50, 51)), 1, 0.0);
    match topic {
        0 => {
            grid_map(bytes, &["mean", "epistemic", "aleatoric"]);
            for m in decoded::<GridMap>(bytes) {
                if let Ok(frame) = GridFrame::of(&m)
                    && let Ok(n) = frame.readings(&m)
                {
                    gate.map(n, 1.0);
                }
            }
        }
        1 => {
            for i in decoded::<MapInfo>(bytes) {
                gate.map(i.observation_count, 1.0);
                let _ = i.model_ms.is_finite();
            }
        }
        2 => {
            for o in decoded::<Odometry>(bytes) {
                let p = o.pose.pose.position;
                gate.odometry(p.x, p.y, o.twist.twist.linear.x, 1.0);
            }
        }
        3 => {
            for a in decoded::<PoseStamped>(bytes) {
                gate.arrival(a.pose.position.x, a.pose.position.y, 1.0);
            }
        }
        _ => grid_map(bytes, &["water"]),
    }
    let _ = gate.ready();
}

/// waypoint_follower reads `waypoint` (a non-finite one is ignored) and `/clock`.
pub fn waypoint_follower(data: &[u8]) {
    let Some((topic, bytes)) = pick(data, 2) else {
        return;
    };
    match topic {
        0 => {
            for w in decoded::<PoseStamped>(bytes) {
                let (x, y) = (w.pose.position.x, w.pose.position.y);
                if x.is_finite() && y.is_finite() {
                    cell(x, y);
                }
            }
        }
        _ => {
            for c in decoded::<Clock>(bytes) {
                let _ = c.clock.as_secs_f64();
            }
        }
    }
}

/// `asv launch`'s monitor reads `ground_truth`, `observations`, `map`, `map_info`, `waypoint`
/// and `status`: a run of samples (each a byte that picks the topic, two bytes of its length,
/// little-endian, and the sample) fed to one monitor as they come, then everything the launch
/// asks of it at the end. A map the monitor cannot take is an error of the launch, not a panic.
pub fn launch_monitor(data: &[u8]) {
    let mut w = monitor::Watch::new(FRAME, (50, 50));
    let mut now = Instant::now();
    let mut rest = data;
    while let [pick, lo, hi, tail @ ..] = rest {
        let (one, next) =
            tail.split_at(usize::from(u16::from_le_bytes([*lo, *hi])).min(tail.len()));
        rest = next;
        now += Duration::from_millis(u64::from(*lo));
        match pick % 6 {
            0 => {
                for m in decoded::<GridMap>(one) {
                    let _ = w.take_truth(&m);
                }
            }
            1 => {
                for o in decoded::<Observation>(one) {
                    w.observation(&o, now);
                }
            }
            2 => {
                for m in decoded::<GridMap>(one) {
                    let _ = w.map(&m, now);
                }
            }
            3 => {
                for i in decoded::<MapInfo>(one) {
                    w.model_ms(i.model_ms);
                }
            }
            4 => {
                for p in decoded::<PoseStamped>(one) {
                    w.waypoint(&p, now);
                }
            }
            _ => {
                for s in decoded::<MissionStatus>(one) {
                    w.status(s);
                }
            }
        }
    }
    let _ = (w.done(), w.nrmse(), w.iou(), w.progress(), w.latencies());
    let n = FRAME.size;
    assert!(w.path.iter().all(|&(r, c)| r < n && c < n), "{:?}", w.path);
    assert!(w.observed_cells().iter().all(|&(r, c)| r < n && c < n));
    assert_eq!(w.mean.len(), n * n);
}
