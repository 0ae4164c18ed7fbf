//! Our CDR bytes and ros2msg schemas, judged by two independent implementations (Python rosbags
//! and mcap-ros2-support): same bytes, same values, same fields, for every message type.
#![allow(clippy::unwrap_used)]

mod common;

use asv_msgs::RosMessage;
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::geometry_msgs::*;
use asv_msgs::grid_map_msgs::{GridMap, GridMapInfo};
use asv_msgs::msg::{MapInfo, MissionStatus, Observation};
use asv_msgs::nav_msgs::{Odometry, Path};
use asv_msgs::rosgraph_msgs::Clock;
use asv_msgs::std_msgs::*;
use serde_json::{Value, json};

fn sample<M: RosMessage>(label: &str, m: &M) -> Value {
    let bytes = m.to_cdr().unwrap();
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    json!({
        "label": label,
        "type": M::INFO.ros_name(),
        "schema": M::INFO.schema_text(),
        "value": serde_json::to_value(m).unwrap(),
        "cdr_hex": hex,
        "type_hash": asv_msgs::hash::rihs01(M::INFO).unwrap(),
    })
}

fn header(frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: -7,
            nanosec: 999_999_999,
        },
        frame_id: frame.into(),
    }
}

fn pose() -> Pose {
    Pose {
        position: Point {
            x: 1.5,
            y: -2.25,
            z: 1e-300,
        },
        orientation: Quaternion::from_yaw(0.3),
    }
}

fn covariance() -> Covariance {
    let mut c = [0.0; 36];
    c.iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = i as f64 * 0.1 - 1.0);
    Covariance(c)
}

fn layer(n: usize, seed: f32) -> Float32MultiArray {
    Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "column_index".into(),
                    size: 100,
                    stride: 10_000,
                },
                MultiArrayDimension {
                    label: "row_index".into(),
                    size: 100,
                    stride: 100,
                },
            ],
            data_offset: 0,
        },
        data: (0..n)
            .map(|i| ((i as f32) * seed).sin() * 0.5 + 0.5)
            .collect(),
    }
}

#[test]
fn rosbags_and_mcap_ros2_agree_with_our_bytes_for_every_type() {
    let twist = Twist {
        linear: Vector3 {
            x: 2.0,
            y: -0.5,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.125,
        },
    };
    let samples = vec![
        sample(
            "time",
            &Time {
                sec: 1_700_000_000,
                nanosec: 5,
            },
        ),
        sample(
            "clock",
            &Clock {
                clock: Time { sec: 3, nanosec: 7 },
            },
        ),
        sample(
            "header, 1-char frame needs 3 bytes of padding",
            &header("m"),
        ),
        sample("header, empty frame", &header("")),
        sample("header, multibyte frame", &header("mapa_señal_ü")),
        sample(
            "multi-array dimension",
            &MultiArrayDimension {
                label: "row_index".into(),
                size: 100,
                stride: 100,
            },
        ),
        sample("multi-array layout", &layer(0, 1.0).layout),
        sample("float32 multi-array, 7 floats", &layer(7, 0.3)),
        sample(
            "point",
            &Point {
                x: f64::MAX,
                y: f64::MIN_POSITIVE,
                z: -0.0,
            },
        ),
        sample("quaternion", &Quaternion::from_yaw(-2.0)),
        sample("pose", &pose()),
        sample(
            "pose stamped",
            &PoseStamped {
                header: header("map"),
                pose: pose(),
            },
        ),
        sample(
            "pose with covariance",
            &PoseWithCovariance {
                pose: pose(),
                covariance: covariance(),
            },
        ),
        sample(
            "vector3",
            &Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        ),
        sample("twist", &twist),
        sample(
            "transform",
            &Transform {
                translation: Vector3 {
                    x: -1.0,
                    y: 0.5,
                    z: 2.0,
                },
                rotation: Quaternion::from_yaw(-0.7),
            },
        ),
        sample(
            "transform stamped",
            &TransformStamped {
                header: header("odom"),
                child_frame_id: "base_link".into(),
                transform: Transform::default(),
            },
        ),
        sample(
            "tf message of 2 transforms",
            &asv_msgs::tf2_msgs::TFMessage {
                transforms: ["odom", "base_link"]
                    .map(|child| TransformStamped {
                        header: header("map"),
                        child_frame_id: child.into(),
                        transform: Transform {
                            translation: Vector3 {
                                x: 12.5,
                                y: -3.0,
                                z: 0.0,
                            },
                            rotation: Quaternion::from_yaw(1.0),
                        },
                    })
                    .to_vec(),
            },
        ),
        sample(
            "twist with covariance",
            &TwistWithCovariance {
                twist,
                covariance: covariance(),
            },
        ),
        sample(
            "path of 3 poses",
            &Path {
                header: header("map"),
                poses: (0..3)
                    .map(|i| PoseStamped {
                        header: header(&"x".repeat(i)),
                        pose: pose(),
                    })
                    .collect(),
            },
        ),
        sample(
            "odometry",
            &Odometry {
                header: header("map"),
                child_frame_id: "base_link".into(),
                pose: PoseWithCovariance {
                    pose: pose(),
                    covariance: covariance(),
                },
                twist: TwistWithCovariance {
                    twist,
                    covariance: covariance(),
                },
            },
        ),
        sample(
            "grid map info",
            &GridMapInfo {
                resolution: 25.0,
                length_x: 2500.0,
                length_y: 2500.0,
                pose: pose(),
            },
        ),
        sample(
            "grid map, 4 layers of 10,000 floats",
            &GridMap {
                header: header("map"),
                info: GridMapInfo {
                    resolution: 25.0,
                    length_x: 2500.0,
                    length_y: 2500.0,
                    pose: pose(),
                },
                layers: ["mean", "epistemic", "aleatoric", "ground_truth"]
                    .map(String::from)
                    .to_vec(),
                basic_layers: vec!["mean".into()],
                data: (1..=4).map(|k| layer(10_000, k as f32 * 0.01)).collect(),
                outer_start_index: 3,
                inner_start_index: 65_535,
            },
        ),
        sample(
            "vector2",
            &asv_msgs::foxglove_msgs::Vector2 { x: 25.0, y: -0.5 },
        ),
        sample(
            "packed element field",
            &asv_msgs::foxglove_msgs::PackedElementField {
                name: "epistemic".into(),
                offset: 4,
                kind: asv_msgs::foxglove_msgs::PackedElementField::FLOAT32,
            },
        ),
        sample(
            "foxglove grid, 4 float32 fields over 10x10 cells",
            &asv_core::grid::GridFrame {
                size: 10,
                resolution: 25.0,
            }
            .to_foxglove_grid(
                Time { sec: 3, nanosec: 9 },
                &[
                    ("mean", &layer(100, 0.01).data),
                    ("epistemic", &layer(100, 0.02).data),
                    ("aleatoric", &layer(100, 0.03).data),
                    ("observations", &[1.0; 100]),
                ],
            ),
        ),
        sample(
            "nav sat status",
            &asv_msgs::sensor_msgs::NavSatStatus {
                status: -1,
                service: 9,
            },
        ),
        sample(
            "nav sat fix",
            &asv_msgs::sensor_msgs::NavSatFix {
                header: header("base_link"),
                status: asv_msgs::sensor_msgs::NavSatStatus {
                    status: 0,
                    service: 1,
                },
                latitude: 37.05,
                longitude: -6.95,
                altitude: -0.25,
                position_covariance: [0.25, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0],
                position_covariance_type: 3,
            },
        ),
        sample(
            "geo point",
            &asv_msgs::geographic_msgs::GeoPoint {
                latitude: -33.9,
                longitude: 151.2,
                altitude: 1.5,
            },
        ),
        sample(
            "geo pose",
            &asv_msgs::geographic_msgs::GeoPose {
                position: Default::default(),
                orientation: Quaternion::from_yaw(0.5),
            },
        ),
        sample(
            "geo pose stamped",
            &asv_msgs::geographic_msgs::GeoPoseStamped {
                header: header("map"),
                pose: asv_msgs::geographic_msgs::GeoPose {
                    position: asv_msgs::geographic_msgs::GeoPoint {
                        latitude: 37.0612,
                        longitude: -6.9371,
                        altitude: 0.0,
                    },
                    orientation: Quaternion::from_yaw(-1.0),
                },
            },
        ),
        sample(
            "observation",
            &Observation {
                header: header("map"),
                sequence: u64::MAX - 1,
                position: Point {
                    x: 1262.5,
                    y: 12.5,
                    z: 0.0,
                },
                value: 0.731,
                noise_std: 0.1,
            },
        ),
        sample(
            "mission status",
            &MissionStatus {
                header: header("map"),
                step: 42,
                distance_travelled_m: 1234.5,
                budget_left_m: 6265.5,
                active_planner: "mcts".into(),
                active_model: "ensemble".into(),
                observation_count: 57,
                finished: true,
            },
        ),
        sample(
            "parameter value",
            &asv_msgs::rcl_interfaces::ParameterValue {
                type_: 9,
                bool_array_value: vec![true, false, true],
                integer_array_value: vec![-1, i64::MAX],
                string_array_value: vec!["mcts".into()],
                ..Default::default()
            },
        ),
        sample(
            "parameter",
            &asv_msgs::rcl_interfaces::Parameter {
                name: "mcts.simulations".into(),
                value: asv_msgs::rcl_interfaces::ParameterValue {
                    type_: 2,
                    integer_value: 2000,
                    ..Default::default()
                },
            },
        ),
        sample(
            "parameter event",
            &asv_msgs::rcl_interfaces::ParameterEvent {
                stamp: Time {
                    sec: 12,
                    nanosec: 5,
                },
                node: "/asv/planner".into(),
                new_parameters: vec![],
                changed_parameters: vec![asv_msgs::rcl_interfaces::Parameter {
                    name: "algorithm".into(),
                    value: asv_msgs::rcl_interfaces::ParameterValue {
                        type_: 4,
                        string_value: "mcts".into(),
                        byte_array_value: vec![1, 2, 255],
                        double_array_value: vec![0.5, -1e300],
                        string_array_value: vec!["a".into(), "".into()],
                        ..Default::default()
                    },
                }],
                deleted_parameters: vec![],
            },
        ),
        sample(
            "log record",
            &asv_msgs::rcl_interfaces::Log {
                stamp: Time {
                    sec: 1_800_000_000,
                    nanosec: 1,
                },
                level: asv_msgs::rcl_interfaces::Log::WARN,
                name: "asv.planner".into(),
                msg: "step 3: waypoint sent again".into(),
                file: "nodes/planner/src/main.rs".into(),
                function: "planner".into(),
                line: 291,
            },
        ),
        sample(
            "map metrics",
            &asv_msgs::msg::MapMetrics {
                header: header("map"),
                observation_count: 57,
                rmse: 0.0625,
                nrmse: 0.375,
                iou: 0.8125,
            },
        ),
        sample(
            "map info",
            &MapInfo {
                header: header("map"),
                observation_count: 57,
                rejected_count: 2,
                model: "ensemble".into(),
                model_ms: 155.25,
            },
        ),
    ];
    // Every message type of the crate is in the sample set.
    for info in asv_msgs::all_types() {
        assert!(
            samples.iter().any(|s| s["type"] == info.ros_name()),
            "no sample of {}",
            info.ros_name()
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("samples.json");
    std::fs::write(&file, serde_json::to_vec(&samples).unwrap()).unwrap();
    let out = common::run_peer("check_cdr.py", &[file.as_os_str()]);
    assert!(
        out.contains(&format!("{0}/{0} samples agree", samples.len()))
            && out.contains("8/8 of our copies of upstream definitions"),
        "{out}"
    );
}
