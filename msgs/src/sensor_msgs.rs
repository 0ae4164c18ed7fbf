//! sensor_msgs: the vessel's satellite fix (`fix`), as a GNSS driver publishes it.

use crate::message::ros_message;
use crate::std_msgs::{HEADER, Header};
use serde::{Deserialize, Serialize};

/// `sensor_msgs/msg/NavSatStatus`: whether there is a fix, and from which systems.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct NavSatStatus {
    /// [`NavSatStatus::STATUS_FIX`], `STATUS_NO_FIX` (-1), ...
    pub status: i8,
    /// A bit set of `SERVICE_GPS` (1), `SERVICE_GLONASS` (2), ...
    pub service: u16,
}

impl NavSatStatus {
    pub const STATUS_NO_FIX: i8 = -1;
    pub const STATUS_FIX: i8 = 0;
    pub const SERVICE_GPS: u16 = 1;
}

/// `sensor_msgs/msg/NavSatFix`: a position on the WGS84 ellipsoid.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct NavSatFix {
    pub header: Header,
    pub status: NavSatStatus,
    /// \[deg\], north positive.
    pub latitude: f64,
    /// \[deg\], east positive.
    pub longitude: f64,
    /// Height above the WGS84 ellipsoid \[m\].
    pub altitude: f64,
    /// Row-major east, north, up covariance [m^2] (a fixed `float64[9]`).
    pub position_covariance: [f64; 9],
    /// `COVARIANCE_TYPE_UNKNOWN` (0) ... [`NavSatFix::COVARIANCE_TYPE_KNOWN`] (3).
    pub position_covariance_type: u8,
}

impl NavSatFix {
    pub const COVARIANCE_TYPE_UNKNOWN: u8 = 0;
    pub const COVARIANCE_TYPE_KNOWN: u8 = 3;
}

ros_message!(
    NavSatStatus,
    NAV_SAT_STATUS,
    "sensor_msgs",
    "../interfaces/sensor_msgs/msg/NavSatStatus.msg",
    []
);
ros_message!(
    NavSatFix,
    NAV_SAT_FIX,
    "sensor_msgs",
    "../interfaces/sensor_msgs/msg/NavSatFix.msg",
    [HEADER, NAV_SAT_STATUS]
);
