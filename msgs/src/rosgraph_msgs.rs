//! rosgraph_msgs: the `/clock` message that drives sim time.

use crate::builtin_interfaces::{TIME, Time};
use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `rosgraph_msgs/msg/Clock`: the current sim time, published on `/clock`.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Clock {
    pub clock: Time,
}

ros_message!(
    Clock,
    CLOCK,
    "rosgraph_msgs",
    "../interfaces/rosgraph_msgs/msg/Clock.msg",
    [TIME]
);
