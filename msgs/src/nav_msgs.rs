//! nav_msgs: the vessel's odometry and the planner's candidate path.

use crate::geometry_msgs::{
    POSE_STAMPED, POSE_WITH_COVARIANCE, PoseStamped, PoseWithCovariance, TWIST_WITH_COVARIANCE,
    TwistWithCovariance,
};
use crate::message::ros_message;
use crate::std_msgs::{HEADER, Header};
use serde::{Deserialize, Serialize};

/// `nav_msgs/msg/Path`: a sequence of poses to follow.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Path {
    pub header: Header,
    pub poses: Vec<PoseStamped>,
}

/// `nav_msgs/msg/Odometry`: pose (in `header.frame_id`) and twist (in `child_frame_id`).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

ros_message!(
    Path,
    PATH,
    "nav_msgs",
    "../interfaces/nav_msgs/msg/Path.msg",
    [HEADER, POSE_STAMPED]
);
ros_message!(
    Odometry,
    ODOMETRY,
    "nav_msgs",
    "../interfaces/nav_msgs/msg/Odometry.msg",
    [HEADER, POSE_WITH_COVARIANCE, TWIST_WITH_COVARIANCE]
);
