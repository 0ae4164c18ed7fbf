//! What every ROS 2 message type of the stack declares: its names, its .msg text and its dependencies.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Static description of one ROS 2 message type.
#[derive(Debug)]
pub struct TypeInfo {
    /// Package name, e.g. `geometry_msgs`.
    pub package: &'static str,
    /// Type name inside the package, e.g. `PoseStamped`.
    pub name: &'static str,
    /// The .msg text, exactly as the interface file holds it.
    pub definition: &'static str,
    /// Message types the definition names directly.
    pub dependencies: &'static [&'static TypeInfo],
}

/// Separator between definitions in a `ros2msg` schema (rosbag2's layout).
const SCHEMA_SEPARATOR: &str =
    "================================================================================";

impl TypeInfo {
    /// `pkg/msg/Type`: the ROS 2 type name, as bags' schema names and `ros2 topic info` show it.
    pub fn ros_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }

    /// `pkg::msg::dds_::Type_`: the type name announced on DDS discovery.
    pub fn dds_name(&self) -> String {
        format!("{}::msg::dds_::{}_", self.package, self.name)
    }

    /// The `ros2msg` schema text: this definition, then every transitive dependency once, each after
    /// a line of 80 `=` and `MSG: pkg/Type`, in depth-first order of first use (as rosbag2 writes it).
    pub fn schema_text(&self) -> String {
        let mut out = self.definition.to_owned();
        let mut seen: Vec<*const TypeInfo> = vec![self];
        let mut stack: Vec<&TypeInfo> = self.dependencies.iter().rev().copied().collect();
        while let Some(dep) = stack.pop() {
            if seen.contains(&(dep as *const TypeInfo)) {
                continue;
            }
            seen.push(dep);
            if !out.ends_with('\n') {
                out.push('\n');
            }
            out.push_str(SCHEMA_SEPARATOR);
            out.push('\n');
            out.push_str(&format!("MSG: {}/{}\n", dep.package, dep.name));
            out.push_str(dep.definition);
            stack.extend(dep.dependencies.iter().rev().copied());
        }
        out
    }
}

/// A Rust type that is a ROS 2 message: serde in .msg field order, so its CDR is the wire format.
pub trait RosMessage: Serialize + DeserializeOwned + Clone + Send + Sync + 'static {
    /// The type's static description.
    const INFO: &'static TypeInfo;

    /// Encodes the message as CDR, encapsulation header included.
    fn to_cdr(&self) -> Result<Vec<u8>, crate::CdrError> {
        crate::cdr::to_vec(self)
    }

    /// Decodes a CDR message (header included).
    fn from_cdr(bytes: &[u8]) -> Result<Self, crate::CdrError> {
        crate::cdr::from_slice(bytes)
    }
}

/// Declares the `TypeInfo` of a message struct and implements [`RosMessage`] for it.
macro_rules! ros_message {
    ($ty:ident, $info:ident, $package:literal, $file:literal, [$($dep:path),* $(,)?]) => {
        #[doc = concat!("Type description of `", $package, "/msg/", stringify!($ty), "`.")]
        pub static $info: $crate::TypeInfo = $crate::TypeInfo {
            package: $package,
            name: stringify!($ty),
            definition: include_str!($file),
            dependencies: &[$(&$dep),*],
        };
        impl $crate::RosMessage for $ty {
            const INFO: &'static $crate::TypeInfo = &$info;
        }
    };
}
pub(crate) use ros_message;
