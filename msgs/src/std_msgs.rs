//! std_msgs: the header and the multi-array that carries a grid map's layers.

use crate::builtin_interfaces::{TIME, Time};
use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `std_msgs/msg/Header`: stamp and coordinate frame of a message.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `std_msgs/msg/MultiArrayDimension`: one dimension of a multi-array's layout.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Eq, Default)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`: how a flat array maps onto its dimensions.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Eq, Default)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

/// `std_msgs/msg/Float32MultiArray`: a flat float array with its layout.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Float32MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f32>,
}

ros_message!(
    Header,
    HEADER,
    "std_msgs",
    "../interfaces/std_msgs/msg/Header.msg",
    [TIME]
);
ros_message!(
    MultiArrayDimension,
    MULTI_ARRAY_DIMENSION,
    "std_msgs",
    "../interfaces/std_msgs/msg/MultiArrayDimension.msg",
    []
);
ros_message!(
    MultiArrayLayout,
    MULTI_ARRAY_LAYOUT,
    "std_msgs",
    "../interfaces/std_msgs/msg/MultiArrayLayout.msg",
    [MULTI_ARRAY_DIMENSION]
);
ros_message!(
    Float32MultiArray,
    FLOAT32_MULTI_ARRAY,
    "std_msgs",
    "../interfaces/std_msgs/msg/Float32MultiArray.msg",
    [MULTI_ARRAY_LAYOUT]
);
