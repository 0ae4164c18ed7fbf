//! ROS 2 interfaces of the ASV oil-spill mapping stack.
//!
//! One Rust struct per message, fields in .msg order so that serde drives the XCDR1 wire format;
//! the `.msg` texts (ours in `msg/`, the standard ones in `interfaces/`) are the source of truth and
//! are embedded for the `ros2msg` schemas of bags; [`topics`] is the system's one topic table.

pub mod builtin_interfaces;
pub mod cdr;
pub mod foxglove_msgs;
pub mod geographic_msgs;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod hash;
mod message;
pub mod msg;
pub mod nav_msgs;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod topics;

pub use cdr::CdrError;
pub use message::{RosMessage, TypeInfo};

/// Every message type the stack defines or uses, for tools that walk them all.
pub fn all_types() -> [&'static TypeInfo; 37] {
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
        &geometry_msgs::TRANSFORM,
        &geometry_msgs::TRANSFORM_STAMPED,
        &tf2_msgs::TF_MESSAGE,
        &nav_msgs::PATH,
        &nav_msgs::ODOMETRY,
        &sensor_msgs::NAV_SAT_STATUS,
        &sensor_msgs::NAV_SAT_FIX,
        &geographic_msgs::GEO_POINT,
        &geographic_msgs::GEO_POSE,
        &geographic_msgs::GEO_POSE_STAMPED,
        &grid_map_msgs::GRID_MAP_INFO,
        &grid_map_msgs::GRID_MAP,
        &foxglove_msgs::VECTOR2,
        &foxglove_msgs::PACKED_ELEMENT_FIELD,
        &foxglove_msgs::GRID,
        &msg::OBSERVATION,
        &msg::MISSION_STATUS,
        &msg::MAP_INFO,
        &msg::MAP_METRICS,
        &rcl_interfaces::PARAMETER_VALUE,
        &rcl_interfaces::PARAMETER,
        &rcl_interfaces::PARAMETER_EVENT,
        &rcl_interfaces::LOG,
    ]
}

/// Decodes `data[1..]` as the message type that `data[0]` picks (among those that carry data on
/// our topics and their parts) and, if it decodes, checks that it encodes to bytes that decode to
/// the same encoding again. For the fuzzer and the replay of its corpus: `Err` is a codec bug;
/// bytes that do not decode are fine.
pub fn roundtrip_any(data: &[u8]) -> Result<(), String> {
    fn check<M: RosMessage>(bytes: &[u8]) -> Result<(), String> {
        let Ok(m) = M::from_cdr(bytes) else {
            return Ok(());
        };
        let again = m.to_cdr().map_err(|e| {
            format!(
                "{}: a decoded message does not encode: {e}",
                M::INFO.ros_name()
            )
        })?;
        let back = M::from_cdr(&again).map_err(|e| {
            format!(
                "{}: an encoded message does not decode: {e}",
                M::INFO.ros_name()
            )
        })?;
        let third = back.to_cdr().map_err(|e| e.to_string())?;
        if third == again {
            Ok(())
        } else {
            Err(format!("{}: encoding is not stable", M::INFO.ros_name()))
        }
    }
    let Some((&pick, bytes)) = data.split_first() else {
        return Ok(());
    };
    match pick % 18 {
        0 => check::<msg::Observation>(bytes),
        1 => check::<msg::MissionStatus>(bytes),
        2 => check::<msg::MapInfo>(bytes),
        3 => check::<grid_map_msgs::GridMap>(bytes),
        4 => check::<nav_msgs::Odometry>(bytes),
        5 => check::<nav_msgs::Path>(bytes),
        6 => check::<geometry_msgs::PoseStamped>(bytes),
        7 => check::<rosgraph_msgs::Clock>(bytes),
        8 => check::<rcl_interfaces::ParameterEvent>(bytes),
        9 => check::<std_msgs::Float32MultiArray>(bytes),
        10 => check::<geometry_msgs::TwistWithCovariance>(bytes),
        11 => check::<foxglove_msgs::Grid>(bytes),
        12 => check::<tf2_msgs::TFMessage>(bytes),
        13 => check::<rcl_interfaces::Log>(bytes),
        14 => check::<sensor_msgs::NavSatFix>(bytes),
        15 => check::<geographic_msgs::GeoPoseStamped>(bytes),
        16 => check::<msg::MapMetrics>(bytes),
        _ => check::<std_msgs::Header>(bytes),
    }
}
