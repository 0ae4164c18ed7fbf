//! A node's parameters as one struct ([`NodeParams`]) and the range checks its `validate` uses;
//! an out-of-range value is an [`InvalidParam`] naming its dotted ROS 2 key. Reading them from a
//! parameter file is the runtime's (`asv_runtime::params`).

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A node's parameters: one `#[serde(default, deny_unknown_fields)]` struct per node.
pub trait NodeParams: Serialize + DeserializeOwned + Default + Clone + PartialEq {
    /// The node name its section is looked up under (`sensor_sim`, `/asv/sensor_sim` or `/**`).
    const NODE: &'static str;

    /// Checks ranges and relations that types alone cannot express.
    fn validate(&self) -> Result<(), InvalidParam>;
}

/// A parameter whose value is out of range; `key` is the dotted ROS 2 parameter name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}`: {reason}")]
pub struct InvalidParam {
    pub key: String,
    pub reason: String,
}

impl InvalidParam {
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        InvalidParam {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// `Err` naming `key` unless `value` is finite and `> 0`.
pub fn positive(key: &str, value: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidParam::new(key, format!("must be > 0, got {value}")))
    }
}

/// `Err` naming `key` unless `value` is finite and `>= 0`.
pub fn non_negative(key: &str, value: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidParam::new(key, format!("must be >= 0, got {value}")))
    }
}

/// `Err` naming `key` unless `lo <= value <= hi`.
pub fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<(), InvalidParam> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(InvalidParam::new(
            key,
            format!("must be in [{lo}, {hi}], got {value}"),
        ))
    }
}

/// The names of a parameter enum's values (a planner, a field model), written once: `name()`,
/// `names()` (every name, comma-separated, for error messages), `Display`, `FromStr` (an unknown
/// name is `$unknown(name)`), and serde as the name (put
/// `#[serde(try_from = "String", into = "String")]` on the enum). `$all` is the one list of the
/// values; a name is parsed only from it.
#[macro_export]
macro_rules! parameter_names {
    ($ty:ident, $all:expr, $error:ty, $unknown:path, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Its parameter value.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }

            /// Every name, comma-separated (for error messages).
            pub fn names() -> String {
                $all.map($ty::name).join(", ")
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = $error;

            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $all.into_iter()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| $unknown(s.to_owned()))
            }
        }

        impl TryFrom<String> for $ty {
            type Error = $error;

            fn try_from(s: String) -> Result<Self, Self::Error> {
                s.parse()
            }
        }

        impl From<$ty> for String {
            fn from(v: $ty) -> String {
                v.name().to_owned()
            }
        }
    };
}
