//! grid_map_msgs (ROS 2 layout): the multi-layer float map of the spill estimate and ground truth.

use crate::geometry_msgs::{POSE, Pose};
use crate::message::ros_message;
use crate::std_msgs::{FLOAT32_MULTI_ARRAY, Float32MultiArray, HEADER, Header};
use serde::{Deserialize, Serialize};

/// `grid_map_msgs/msg/GridMapInfo`: resolution, size and centre of a grid map.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct GridMapInfo {
    /// Cell size [m/cell].
    pub resolution: f64,
    /// Extent along x \[m\].
    pub length_x: f64,
    /// Extent along y \[m\].
    pub length_y: f64,
    /// Pose of the map centre in `header.frame_id`.
    pub pose: Pose,
}

/// `grid_map_msgs/msg/GridMap`: named float layers over one grid (mean, epistemic, aleatoric, ...).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct GridMap {
    pub header: Header,
    pub info: GridMapInfo,
    pub layers: Vec<String>,
    pub basic_layers: Vec<String>,
    pub data: Vec<Float32MultiArray>,
    pub outer_start_index: u16,
    pub inner_start_index: u16,
}

ros_message!(
    GridMapInfo,
    GRID_MAP_INFO,
    "grid_map_msgs",
    "../interfaces/grid_map_msgs/msg/GridMapInfo.msg",
    [POSE]
);
ros_message!(
    GridMap,
    GRID_MAP,
    "grid_map_msgs",
    "../interfaces/grid_map_msgs/msg/GridMap.msg",
    [HEADER, GRID_MAP_INFO, FLOAT32_MULTI_ARRAY]
);
