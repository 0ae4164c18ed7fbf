//! rcl_interfaces: the parameter events every node publishes on `/parameter_events` (recorded
//! with the run, so a bag shows each live parameter change) and the log records on `/rosout`.

use crate::builtin_interfaces::{TIME, Time};
use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `rcl_interfaces/msg/ParameterValue`: a variant; `type` says which field holds the value.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct ParameterValue {
    #[serde(rename = "type")]
    pub type_: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}

/// `rcl_interfaces/msg/Parameter`: a name and its value.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}

/// `rcl_interfaces/msg/ParameterEvent`: parameters a node declared, changed or deleted at once.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct ParameterEvent {
    pub stamp: Time,
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}

ros_message!(
    ParameterValue,
    PARAMETER_VALUE,
    "rcl_interfaces",
    "../interfaces/rcl_interfaces/msg/ParameterValue.msg",
    []
);
ros_message!(
    Parameter,
    PARAMETER,
    "rcl_interfaces",
    "../interfaces/rcl_interfaces/msg/Parameter.msg",
    [PARAMETER_VALUE]
);
ros_message!(
    ParameterEvent,
    PARAMETER_EVENT,
    "rcl_interfaces",
    "../interfaces/rcl_interfaces/msg/ParameterEvent.msg",
    [TIME, PARAMETER]
);

/// `rcl_interfaces/msg/Log`: one log record of a node, as `/rosout` carries it.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Log {
    pub stamp: Time,
    /// One of [`Log::DEBUG`] ... [`Log::FATAL`].
    pub level: u8,
    /// The logger: the node's namespace and name with dots (`asv.planner`).
    pub name: String,
    pub msg: String,
    pub file: String,
    pub function: String,
    pub line: u32,
}

impl Log {
    pub const DEBUG: u8 = 10;
    pub const INFO: u8 = 20;
    pub const WARN: u8 = 30;
    pub const ERROR: u8 = 40;
    pub const FATAL: u8 = 50;
}

ros_message!(
    Log,
    LOG,
    "rcl_interfaces",
    "../interfaces/rcl_interfaces/msg/Log.msg",
    [TIME]
);
