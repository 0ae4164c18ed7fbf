//! geographic_msgs: each waypoint also as a latitude and longitude (`waypoint_geo`), the form an
//! autopilot bridge such as MAVROS's `setpoint_position/global` takes.

use crate::geometry_msgs::{QUATERNION, Quaternion};
use crate::message::ros_message;
use crate::std_msgs::{HEADER, Header};
use serde::{Deserialize, Serialize};

/// `geographic_msgs/msg/GeoPoint`: a point on the WGS84 ellipsoid.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct GeoPoint {
    /// \[deg\], north positive.
    pub latitude: f64,
    /// \[deg\], east positive.
    pub longitude: f64,
    /// Height above the WGS84 ellipsoid \[m\].
    pub altitude: f64,
}

/// `geographic_msgs/msg/GeoPose`: a geographic point and an orientation (ENU).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct GeoPose {
    pub position: GeoPoint,
    pub orientation: Quaternion,
}

/// `geographic_msgs/msg/GeoPoseStamped`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct GeoPoseStamped {
    pub header: Header,
    pub pose: GeoPose,
}

ros_message!(
    GeoPoint,
    GEO_POINT,
    "geographic_msgs",
    "../interfaces/geographic_msgs/msg/GeoPoint.msg",
    []
);
ros_message!(
    GeoPose,
    GEO_POSE,
    "geographic_msgs",
    "../interfaces/geographic_msgs/msg/GeoPose.msg",
    [GEO_POINT, QUATERNION]
);
ros_message!(
    GeoPoseStamped,
    GEO_POSE_STAMPED,
    "geographic_msgs",
    "../interfaces/geographic_msgs/msg/GeoPoseStamped.msg",
    [HEADER, GEO_POSE]
);
