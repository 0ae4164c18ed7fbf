//! foxglove_msgs (the ROS 2 package of Foxglove's schemas, 3.x): the grid that Foxglove's 3D and
//! map panels draw. Neither Foxglove nor Lichtblick renders grid_map_msgs/GridMap, so the maps
//! are published in this form too.

use crate::builtin_interfaces::{TIME, Time};
use crate::geometry_msgs::{POSE, Pose};
use crate::message::ros_message;
use serde::{Deserialize, Serialize};

/// `foxglove_msgs/msg/Vector2`: a 2D vector.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector2 {
    pub x: f64,
    pub y: f64,
}

/// `foxglove_msgs/msg/PackedElementField`: one field of each cell of a [`Grid`].
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct PackedElementField {
    pub name: String,
    /// Byte offset of the field inside a cell.
    pub offset: u32,
    /// One of the `PackedElementField::*` type constants, e.g. [`PackedElementField::FLOAT32`].
    #[serde(rename = "type")]
    pub kind: u8,
}

impl PackedElementField {
    /// The field type of a little-endian `float32` (the .msg's `FLOAT32=7`).
    pub const FLOAT32: u8 = 7;
}

/// `foxglove_msgs/msg/Grid`: cells of packed fields over a rectangle in the x-y plane of
/// `frame_id`, row-major (rows along y), the first cell at the corner `pose`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct Grid {
    pub timestamp: Time,
    pub frame_id: String,
    /// The grid's corner (the outer corner of its first cell) in `frame_id`.
    pub pose: Pose,
    pub column_count: u32,
    /// Cell size along x and y \[m\].
    pub cell_size: Vector2,
    /// Bytes from one row to the next.
    pub row_stride: u32,
    /// Bytes from one cell to the next within a row.
    pub cell_stride: u32,
    pub fields: Vec<PackedElementField>,
    pub data: Vec<u8>,
}

ros_message!(
    Vector2,
    VECTOR2,
    "foxglove_msgs",
    "../interfaces/foxglove_msgs/msg/Vector2.msg",
    []
);
ros_message!(
    PackedElementField,
    PACKED_ELEMENT_FIELD,
    "foxglove_msgs",
    "../interfaces/foxglove_msgs/msg/PackedElementField.msg",
    []
);
ros_message!(
    Grid,
    GRID,
    "foxglove_msgs",
    "../interfaces/foxglove_msgs/msg/Grid.msg",
    [TIME, POSE, VECTOR2, PACKED_ELEMENT_FIELD]
);
