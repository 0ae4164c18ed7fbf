//! asv_msgs: the custom messages of the stack (no standard type fits them).

use crate::geometry_msgs::{POINT, Point};
use crate::message::ros_message;
use crate::std_msgs::{HEADER, Header};
use serde::{Deserialize, Serialize};

/// `asv_msgs/msg/Observation`: one point-sensor reading (see `msg/Observation.msg`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Observation {
    pub header: Header,
    pub sequence: u64,
    pub position: Point,
    pub value: f32,
    pub noise_std: f32,
}

/// `asv_msgs/msg/MissionStatus`: progress of a mission (see `msg/MissionStatus.msg`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct MissionStatus {
    pub header: Header,
    pub step: u32,
    pub distance_travelled_m: f64,
    pub budget_left_m: f64,
    pub active_planner: String,
    pub active_model: String,
    pub observation_count: u64,
    pub finished: bool,
}

/// `asv_msgs/msg/MapInfo`: what went into a field estimate (see `msg/MapInfo.msg`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct MapInfo {
    pub header: Header,
    pub observation_count: u64,
    pub rejected_count: u64,
    pub model: String,
    pub model_ms: f64,
}

/// `asv_msgs/msg/MapMetrics`: how a field estimate scores against the ground truth (see
/// `msg/MapMetrics.msg`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct MapMetrics {
    pub header: Header,
    pub observation_count: u64,
    pub rmse: f64,
    pub nrmse: f64,
    pub iou: f64,
}

ros_message!(
    MapMetrics,
    MAP_METRICS,
    "asv_msgs",
    "../msg/MapMetrics.msg",
    [HEADER]
);
ros_message!(
    MapInfo,
    MAP_INFO,
    "asv_msgs",
    "../msg/MapInfo.msg",
    [HEADER]
);
ros_message!(
    Observation,
    OBSERVATION,
    "asv_msgs",
    "../msg/Observation.msg",
    [HEADER, POINT]
);
ros_message!(
    MissionStatus,
    MISSION_STATUS,
    "asv_msgs",
    "../msg/MissionStatus.msg",
    [HEADER]
);
