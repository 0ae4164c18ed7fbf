//! tf2_msgs: the transform tree (`/tf`, `/tf_static`) that RViz and Foxglove place frames by.

use crate::geometry_msgs::{TRANSFORM_STAMPED, TransformStamped};
use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `tf2_msgs/msg/TFMessage`: a batch of transforms.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}

ros_message!(
    TFMessage,
    TF_MESSAGE,
    "tf2_msgs",
    "../interfaces/tf2_msgs/msg/TFMessage.msg",
    [TRANSFORM_STAMPED]
);
