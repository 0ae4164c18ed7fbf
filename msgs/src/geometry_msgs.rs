//! geometry_msgs: points, poses, twists and their covariances.

use crate::message::ros_message;
use crate::std_msgs::{HEADER, Header};
use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `geometry_msgs/msg/Point`: a position \[m\].
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`: an orientation; the default is the identity.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// Rotation by `yaw_rad` about +z (heading in the map frame, counter-clockwise from +x).
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let half = 0.5 * yaw_rad;
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }
}

/// `geometry_msgs/msg/Pose`: position and orientation.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`: a pose in a frame at a time.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// The row-major 6x6 covariance (`float64[36]`) of a pose or twist, about x, y, z, roll, pitch, yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Covariance([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        // A fixed-size array: 36 doubles with no length prefix.
        let mut tuple = serializer.serialize_tuple(36)?;
        for v in &self.0 {
            tuple.serialize_element(v)?;
        }
        tuple.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct CovarianceVisitor;
        impl<'de> Visitor<'de> for CovarianceVisitor {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 doubles")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance, A::Error> {
                let mut out = [0.0; 36];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(out))
            }
        }
        deserializer.deserialize_tuple(36, CovarianceVisitor)
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`: a pose estimate with its uncertainty.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/Transform`: a translation, then a rotation.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: where frame `child_frame_id` is in `header.frame_id`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// `geometry_msgs/msg/Vector3`: a free vector.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Twist`: linear [m/s] and angular [rad/s] velocity.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`: a velocity estimate with its uncertainty.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Default)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

ros_message!(
    Point,
    POINT,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Point.msg",
    []
);
ros_message!(
    Quaternion,
    QUATERNION,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Quaternion.msg",
    []
);
ros_message!(
    Pose,
    POSE,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Pose.msg",
    [POINT, QUATERNION]
);
ros_message!(
    PoseStamped,
    POSE_STAMPED,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/PoseStamped.msg",
    [HEADER, POSE]
);
ros_message!(
    PoseWithCovariance,
    POSE_WITH_COVARIANCE,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/PoseWithCovariance.msg",
    [POSE]
);
ros_message!(
    Vector3,
    VECTOR3,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Vector3.msg",
    []
);
ros_message!(
    Transform,
    TRANSFORM,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Transform.msg",
    [VECTOR3, QUATERNION]
);
ros_message!(
    TransformStamped,
    TRANSFORM_STAMPED,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/TransformStamped.msg",
    [HEADER, TRANSFORM]
);
ros_message!(
    Twist,
    TWIST,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/Twist.msg",
    [VECTOR3]
);
ros_message!(
    TwistWithCovariance,
    TWIST_WITH_COVARIANCE,
    "geometry_msgs",
    "../interfaces/geometry_msgs/msg/TwistWithCovariance.msg",
    [TWIST]
);
