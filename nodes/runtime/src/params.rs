//! Node parameters from ROS 2 parameter files (`<node>: ros__parameters: {...}`), checked by the
//! node's one params struct: unknown keys, wrong types and out-of-range values are errors that name
//! the file and the key.

use asv_core::params::{InvalidParam, NodeParams};
use serde_yaml::{Mapping, Value};
use std::path::Path;

/// Why a parameter file could not be turned into a node's parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("cannot read parameter file {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("parameter file {source_name} is not valid YAML: {source}")]
    Yaml {
        source_name: String,
        source: serde_yaml::Error,
    },
    #[error(
        "parameter file {source_name} is not in ROS 2 form: {reason} (expected `{node}:` or `/**:` \
         with a `ros__parameters:` mapping)"
    )]
    Layout {
        source_name: String,
        node: &'static str,
        reason: String,
    },
    /// The file has no section for the node (`<node>:` or `/**:`): a file of several nodes may
    /// leave one at its defaults.
    #[error(
        "parameter file {source_name} is not in ROS 2 form: no section for node `{node}` (expected \
         `{node}:` or `/**:` with a `ros__parameters:` mapping)"
    )]
    NoSection {
        source_name: String,
        node: &'static str,
    },
    #[error("parameter file {source_name}: parameter `{key}`: {message}")]
    Key {
        source_name: String,
        key: String,
        message: String,
    },
    #[error("parameter file {source_name}: {source}")]
    Invalid {
        source_name: String,
        source: InvalidParam,
    },
}

/// The parameter every ROS 2 node has beside its own: true to take time from `/clock` (a
/// simulation), false for the system clock (a vessel). ROS 2's default is false.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// A node's section of a parameter file: its params struct and ROS 2's `use_sim_time` (None
/// where the file does not say).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeFile<P> {
    pub params: P,
    pub use_sim_time: Option<bool>,
}

/// Loads and validates `P` from a ROS 2 parameter file.
pub fn load_file<P: NodeParams>(path: &Path) -> Result<P, ParamsError> {
    load_node_file(path).map(|f| f.params)
}

/// Loads and validates `P` and `use_sim_time` from a ROS 2 parameter file.
pub fn load_node_file<P: NodeParams>(path: &Path) -> Result<NodeFile<P>, ParamsError> {
    let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Read {
        path: path.display().to_string(),
        source,
    })?;
    node_file_from_yaml_str(&text, &path.display().to_string())
}

/// Parses and validates `P` from the text of a ROS 2 parameter file; `source_name` names it in
/// errors. Sections for `/**` apply first, then the ones for the node (by bare or namespaced
/// name); keys a file leaves out keep their defaults.
pub fn from_yaml_str<P: NodeParams>(text: &str, source_name: &str) -> Result<P, ParamsError> {
    node_file_from_yaml_str(text, source_name).map(|f| f.params)
}

/// [`from_yaml_str`] with the file's `use_sim_time` (a boolean or an error naming it).
pub fn node_file_from_yaml_str<P: NodeParams>(
    text: &str,
    source_name: &str,
) -> Result<NodeFile<P>, ParamsError> {
    let doc: Value = serde_yaml::from_str(text).map_err(|source| ParamsError::Yaml {
        source_name: source_name.to_owned(),
        source,
    })?;
    let layout = |reason: String| ParamsError::Layout {
        source_name: source_name.to_owned(),
        node: P::NODE,
        reason,
    };
    let top = doc
        .as_mapping()
        .ok_or_else(|| layout("the top level is not a mapping".into()))?;

    let mut merged = Mapping::new();
    let mut found = false;
    for wildcard_pass in [true, false] {
        for (key, section) in top {
            let Some(name) = key.as_str() else { continue };
            let applies = if wildcard_pass {
                name == "/**"
            } else {
                name == P::NODE || name.rsplit_once('/').is_some_and(|(_, n)| n == P::NODE)
            };
            if !applies {
                continue;
            }
            let params = section
                .as_mapping()
                .and_then(|m| m.get("ros__parameters"))
                .ok_or_else(|| layout(format!("section `{name}` has no `ros__parameters`")))?;
            let params = params
                .as_mapping()
                .ok_or_else(|| layout(format!("`{name}.ros__parameters` is not a mapping")))?;
            merge(&mut merged, params);
            found = true;
        }
    }
    if !found {
        return Err(ParamsError::NoSection {
            source_name: source_name.to_owned(),
            node: P::NODE,
        });
    }

    let use_sim_time = match merged.remove(USE_SIM_TIME) {
        None => None,
        Some(Value::Bool(b)) => Some(b),
        Some(other) => {
            return Err(ParamsError::Key {
                source_name: source_name.to_owned(),
                key: USE_SIM_TIME.to_owned(),
                message: format!("must be true or false, not {}", yaml_inline(&other)),
            });
        }
    };
    let params: P = serde_path_to_error::deserialize(Value::Mapping(merged)).map_err(|err| {
        ParamsError::Key {
            source_name: source_name.to_owned(),
            key: err.path().to_string(),
            message: err.into_inner().to_string(),
        }
    })?;
    params.validate().map_err(|source| ParamsError::Invalid {
        source_name: source_name.to_owned(),
        source,
    })?;
    Ok(NodeFile {
        params,
        use_sim_time,
    })
}

/// A YAML value on one line, for an error message.
fn yaml_inline(v: &Value) -> String {
    serde_yaml::to_string(v).map_or_else(|_| format!("{v:?}"), |s| s.trim().replace('\n', " "))
}

/// Deep-merges `from` into `into`: nested mappings merge key by key, other values replace.
fn merge(into: &mut Mapping, from: &Mapping) {
    for (key, value) in from {
        match (into.get_mut(key), value) {
            (Some(Value::Mapping(dst)), Value::Mapping(src)) => merge(dst, src),
            _ => {
                into.insert(key.clone(), value.clone());
            }
        }
    }
}

/// Renders parameters as a ROS 2 parameter file for `P::NODE` (what `ros2 param dump` prints),
/// `use_sim_time` included.
pub fn to_yaml<P: NodeParams>(params: &P, use_sim_time: bool) -> Result<String, serde_yaml::Error> {
    let mut values = Mapping::new();
    values.insert(USE_SIM_TIME.into(), Value::Bool(use_sim_time));
    if let Value::Mapping(own) = serde_yaml::to_value(params)? {
        values.extend(own);
    }
    let mut section = Mapping::new();
    section.insert("ros__parameters".into(), Value::Mapping(values));
    let mut top = Mapping::new();
    top.insert(P::NODE.into(), Value::Mapping(section));
    serde_yaml::to_string(&top)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use asv_core::params::positive;
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Demo {
        speed_mps: f64,
        inner: Inner,
    }
    #[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Inner {
        depth_steps: u32,
        name: String,
    }
    impl Default for Demo {
        fn default() -> Self {
            Demo {
                speed_mps: 1.0,
                inner: Inner::default(),
            }
        }
    }
    impl Default for Inner {
        fn default() -> Self {
            Inner {
                depth_steps: 3,
                name: "x".into(),
            }
        }
    }
    impl NodeParams for Demo {
        const NODE: &'static str = "demo";
        fn validate(&self) -> Result<(), InvalidParam> {
            positive("speed_mps", self.speed_mps)
        }
    }

    #[test]
    fn node_section_overrides_wildcard_and_keeps_defaults() {
        let text = "/**:\n  ros__parameters:\n    speed_mps: 2.0\n    inner: {depth_steps: 7}\n\
                    /asv/demo:\n  ros__parameters:\n    inner: {name: y}\n";
        let p: Demo = from_yaml_str(text, "t.yaml").unwrap();
        assert_eq!(p.speed_mps, 2.0);
        assert_eq!(p.inner.depth_steps, 7);
        assert_eq!(p.inner.name, "y");
        let back: NodeFile<Demo> =
            node_file_from_yaml_str(&to_yaml(&p, true).unwrap(), "dump").unwrap();
        assert_eq!(back.params, p);
        assert_eq!(back.use_sim_time, Some(true));
    }

    #[test]
    fn use_sim_time_is_ros_2_s_own_parameter_beside_the_node_s() {
        let text = "/**:\n  ros__parameters:\n    use_sim_time: true\ndemo:\n  ros__parameters:\n    speed_mps: 2.0\n";
        let f: NodeFile<Demo> = node_file_from_yaml_str(text, "t.yaml").unwrap();
        assert_eq!((f.params.speed_mps, f.use_sim_time), (2.0, Some(true)));
        let f: NodeFile<Demo> =
            node_file_from_yaml_str("demo:\n  ros__parameters: {}\n", "t.yaml").unwrap();
        assert_eq!(f.use_sim_time, None);
        let err = node_file_from_yaml_str::<Demo>(
            "demo:\n  ros__parameters:\n    use_sim_time: 1\n",
            "t.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("t.yaml") && err.contains("`use_sim_time`: must be true or false, not 1"),
            "{err}"
        );
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let text = "demo:\n  ros__parameters:\n    inner: {depht_steps: 7}\n";
        let err = from_yaml_str::<Demo>(text, "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("t.yaml") && err.contains("`inner.depht_steps`:"),
            "{err}"
        );
        let text = "demo:\n  ros__parameters:\n    sped_mps: 7\n";
        let err = from_yaml_str::<Demo>(text, "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`sped_mps`:") && err.contains("unknown field"),
            "{err}"
        );
    }

    #[test]
    fn ill_typed_and_out_of_range_values_are_named() {
        let text = "demo:\n  ros__parameters:\n    inner: {depth_steps: many}\n";
        let err = from_yaml_str::<Demo>(text, "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`inner.depth_steps`") && err.contains("invalid type"),
            "{err}"
        );
        let text = "demo:\n  ros__parameters:\n    speed_mps: -1\n";
        let err = from_yaml_str::<Demo>(text, "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("`speed_mps`") && err.contains("> 0"), "{err}");
    }

    #[test]
    fn wrong_layouts_and_missing_files_are_clear() {
        for text in ["[1, 2]", "demo: {speed_mps: 1}\n"] {
            let err = from_yaml_str::<Demo>(text, "t.yaml").unwrap_err();
            assert!(matches!(err, ParamsError::Layout { .. }), "{err}");
        }
        // A file for other nodes only: its own error, which a launch file of several nodes
        // takes as "defaults for this one".
        let err = from_yaml_str::<Demo>("other:\n  ros__parameters: {}\n", "t.yaml").unwrap_err();
        assert!(
            matches!(err, ParamsError::NoSection { node: "demo", .. })
                && err.to_string().contains("no section for node `demo`"),
            "{err}"
        );
        let err = load_file::<Demo>(Path::new("/nonexistent/p.yaml")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/p.yaml"), "{err}");
    }
}
