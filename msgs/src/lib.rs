//! ROS 2 interfaces of the ASV oil-spill mapping stack.
//!
//! One Rust struct per message, fields in .msg order so that serde drives the XCDR1 wire format;
//! the `.msg` texts (ours in `msg/`, the standard ones in `interfaces/`) are the source of truth and
//! are embedded for the `ros2msg` schemas of bags; [`topics`] is the system's one topic table.

pub mod builtin_interfaces;
pub mod cdr;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod hash;
mod message;
pub mod msg;
pub mod nav_msgs;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod std_msgs;
pub mod topics;

pub use cdr::CdrError;
pub use message::{RosMessage, TypeInfo};

/// Every message type the stack defines or uses, for tools that walk them all.
pub fn all_types() -> [&'static TypeInfo; 24] {
    [
        &builtin_interfaces::TIME,
        &rosgraph_msgs::CLOCK,
        &std_msgs::HEADER,
        &std_msgs::MULTI_ARRAY_DIMENSION,
        &std_msgs::MULTI_ARRAY_LAYOUT,
        &std_msgs::FLOAT32_MULTI_ARRAY,
        &geometry_msgs::POINT,
        &geometry_msgs::QUATERNION,
        &geometry_msgs::POSE,
        &geometry_msgs::POSE_STAMPED,
        &geometry_msgs::POSE_WITH_COVARIANCE,
        &geometry_msgs::VECTOR3,
        &geometry_msgs::TWIST,
        &geometry_msgs::TWIST_WITH_COVARIANCE,
        &nav_msgs::PATH,
        &nav_msgs::ODOMETRY,
        &grid_map_msgs::GRID_MAP_INFO,
        &grid_map_msgs::GRID_MAP,
        &msg::OBSERVATION,
        &msg::MISSION_STATUS,
        &msg::MAP_INFO,
        &rcl_interfaces::PARAMETER_VALUE,
        &rcl_interfaces::PARAMETER,
        &rcl_interfaces::PARAMETER_EVENT,
    ]
}
