//! builtin_interfaces: the time stamp every header carries.

use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the clock's epoch.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default, PartialOrd, Ord)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The stamp nearest to `seconds` (floored to the nanosecond; saturates outside i32 seconds).
    pub fn from_secs_f64(seconds: f64) -> Self {
        let sec = seconds.floor();
        let nanosec = ((seconds - sec) * 1e9).floor().clamp(0.0, 999_999_999.0) as u32;
        Time {
            sec: sec.clamp(i32::MIN as f64, i32::MAX as f64) as i32,
            nanosec,
        }
    }

    /// The stamp in seconds.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

ros_message!(
    Time,
    TIME,
    "builtin_interfaces",
    "../interfaces/builtin_interfaces/msg/Time.msg",
    []
);
