//! A node's params struct as ROS 2 parameters: every leaf is declared under its dotted name
//! (`mcts.simulations`), served by the six rcl_interfaces services, and a change is checked by
//! the struct's own `validate` before it takes effect. A rejected change leaves the old value.

use asv_core::NodeParams;
use ros2_client::{NodeOptions, ParameterValue};
use serde_yaml::{Mapping, Value};
use std::sync::{Arc, Mutex};
use tokio::sync::watch;

/// Leaves of a serialised params struct as (dotted name, ROS 2 value), in field order.
pub fn flatten<P: NodeParams>(params: &P) -> Result<Vec<(String, ParameterValue)>, String> {
    let value = serde_yaml::to_value(params).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    walk("", &value, &mut out)?;
    Ok(out)
}

fn walk(
    prefix: &str,
    value: &Value,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), String> {
    match value {
        Value::Mapping(m) => {
            for (k, v) in m {
                let key = k
                    .as_str()
                    .ok_or_else(|| format!("non-string key under `{prefix}`"))?;
                let name = if prefix.is_empty() {
                    key.to_owned()
                } else {
                    format!("{prefix}.{key}")
                };
                walk(&name, v, out)?;
            }
            Ok(())
        }
        Value::Null => Ok(()),
        other => {
            out.push((
                prefix.to_owned(),
                to_parameter(other).map_err(|e| format!("`{prefix}`: {e}"))?,
            ));
            Ok(())
        }
    }
}

/// A YAML value as a ROS 2 parameter value (what `ros2 param set` does with its argument).
pub fn to_parameter(v: &Value) -> Result<ParameterValue, String> {
    Ok(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_f64() => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::Number(n) => match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => return Err(format!("integer {n} does not fit a ROS 2 integer")),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items
                .iter()
                .all(|i| matches!(i, Value::Number(n) if n.is_f64()))
            {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(|i| i.as_i64().is_some()) {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(Value::is_bool) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(Value::is_string) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|i| i.as_str().map(str::to_owned))
                        .collect(),
                )
            } else {
                return Err("a list of mixed types is not a ROS 2 parameter".into());
            }
        }
        Value::Null | Value::Mapping(_) | Value::Tagged(_) => {
            return Err("not a ROS 2 parameter value".into());
        }
    })
}

fn to_yaml_value(v: &ParameterValue) -> Result<Value, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::Number((*i).into()),
        ParameterValue::Double(d) => Value::Number((*d).into()),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::BooleanArray(a) => {
            Value::Sequence(a.iter().map(|b| Value::Bool(*b)).collect())
        }
        ParameterValue::IntegerArray(a) => {
            Value::Sequence(a.iter().map(|i| Value::Number((*i).into())).collect())
        }
        ParameterValue::DoubleArray(a) => {
            Value::Sequence(a.iter().map(|d| Value::Number((*d).into())).collect())
        }
        ParameterValue::StringArray(a) => {
            Value::Sequence(a.iter().map(|s| Value::String(s.clone())).collect())
        }
        ParameterValue::NotSet | ParameterValue::ByteArray(_) => {
            return Err("this parameter type is not accepted".into());
        }
    })
}

/// `params` with the dotted parameter `name` set to `value`, checked by serde and `validate`.
pub fn with_parameter<P: NodeParams>(
    params: &P,
    name: &str,
    value: &ParameterValue,
) -> Result<P, String> {
    let mut tree = serde_yaml::to_value(params).map_err(|e| e.to_string())?;
    let mut node = &mut tree;
    let parts: Vec<&str> = name.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let map: &mut Mapping = node
            .as_mapping_mut()
            .ok_or_else(|| format!("`{name}` is not a parameter of {}", P::NODE))?;
        let key = Value::String((*part).to_owned());
        if !map.contains_key(&key) {
            return Err(format!("`{name}` is not a parameter of {}", P::NODE));
        }
        let Some(next) = map.get_mut(&key) else {
            return Err(format!("`{name}` is not a parameter of {}", P::NODE));
        };
        if i + 1 == parts.len() {
            *next = to_yaml_value(value).map_err(|e| format!("`{name}`: {e}"))?;
            break;
        }
        node = next;
    }
    let updated: P = serde_yaml::from_value(tree).map_err(|e| format!("`{name}`: {e}"))?;
    updated.validate().map_err(|e| e.to_string())?;
    Ok(updated)
}

/// A node's parameters as they are now, shared between the parameter services and the node's
/// work; `changed()` wakes on every accepted change.
pub struct LiveParams<P: NodeParams> {
    current: Arc<Mutex<P>>,
    version: watch::Receiver<u64>,
}

impl<P: NodeParams> Clone for LiveParams<P> {
    fn clone(&self) -> Self {
        LiveParams {
            current: self.current.clone(),
            version: self.version.clone(),
        }
    }
}

/// Checked before a change is accepted, with the parameters now, as they would be, and the name
/// set: `Err(reason)` refuses it (in addition to `validate`). The planner uses it to keep the
/// mission budget fixed once a mission runs, the field estimator to refuse a model it cannot build.
pub type ChangeGuard<P> = Arc<dyn Fn(&P, &P, &str) -> Result<(), String> + Send + Sync>;

impl<P: NodeParams + Send + 'static> LiveParams<P> {
    /// Declares every leaf of `initial` on `options` and wires validation and the change action.
    pub fn declare(
        initial: P,
        options: NodeOptions,
        guard: Option<ChangeGuard<P>>,
    ) -> Result<(Self, NodeOptions), String> {
        let mut options = options;
        for (name, value) in flatten(&initial)? {
            options = options.declare_parameter(&name, value);
        }
        let current = Arc::new(Mutex::new(initial));
        let (tx, rx) = watch::channel(0u64);
        let for_validator = current.clone();
        let validator_guard = guard.clone();
        options = options
            .parameter_validator(Box::new(move |name, value| {
                let now = lock(&for_validator).clone();
                let updated = with_parameter(&now, name, value)?;
                // Setting a parameter to the value it has is never a change (the node's start
                // declares every parameter that way).
                match &validator_guard {
                    Some(g) if updated != now => g(&now, &updated, name),
                    _ => Ok(()),
                }
            }))
            .parameter_set_action({
                let current = current.clone();
                Box::new(move |name, value| {
                    let mut now = lock(&current);
                    let updated = with_parameter(&*now, name, value)?;
                    if *now != updated {
                        *now = updated;
                        tx.send_modify(|v| *v += 1);
                        tracing::info!("parameter {name} = {value:?}");
                    }
                    Ok(())
                })
            });
        Ok((
            LiveParams {
                current,
                version: rx,
            },
            options,
        ))
    }

    /// The parameters now.
    pub fn get(&self) -> P {
        lock(&self.current).clone()
    }

    /// Waits for the next accepted change.
    pub async fn changed(&mut self) {
        if self.version.changed().await.is_err() {
            std::future::pending::<()>().await;
        }
    }

    /// True (once) if a change was accepted since the last call.
    pub fn take_change(&mut self) -> bool {
        self.version.has_changed().unwrap_or(false) && {
            self.version.borrow_and_update();
            true
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use asv_core::params::{InvalidParam, positive};
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Demo {
        algorithm: String,
        speed_mps: f64,
        inner: Inner,
    }
    #[derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default)]
    #[serde(default, deny_unknown_fields)]
    struct Inner {
        simulations: u32,
        bounds: Vec<f64>,
        on: bool,
    }
    impl Default for Demo {
        fn default() -> Self {
            Demo {
                algorithm: "mcts".into(),
                speed_mps: 2.0,
                inner: Inner {
                    simulations: 10,
                    bounds: vec![0.5, 2.0],
                    on: true,
                },
            }
        }
    }
    impl NodeParams for Demo {
        const NODE: &'static str = "demo";
        fn validate(&self) -> Result<(), InvalidParam> {
            if !["mcts", "greedy"].contains(&self.algorithm.as_str()) {
                return Err(InvalidParam::new(
                    "algorithm",
                    format!("unknown algorithm `{}`", self.algorithm),
                ));
            }
            positive("speed_mps", self.speed_mps)
        }
    }

    #[test]
    fn leaves_become_typed_dotted_parameters() {
        let flat = flatten(&Demo::default()).unwrap();
        let names: Vec<&str> = flat.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "algorithm",
                "speed_mps",
                "inner.simulations",
                "inner.bounds",
                "inner.on"
            ]
        );
        assert_eq!(flat[1].1, ParameterValue::Double(2.0));
        assert_eq!(flat[2].1, ParameterValue::Integer(10));
        assert_eq!(flat[3].1, ParameterValue::DoubleArray(vec![0.5, 2.0]));
    }

    #[test]
    fn changes_are_checked_by_the_struct() {
        let d = Demo::default();
        let p = with_parameter(&d, "inner.simulations", &ParameterValue::Integer(500)).unwrap();
        assert_eq!(p.inner.simulations, 500);
        let p = with_parameter(&d, "algorithm", &ParameterValue::String("greedy".into())).unwrap();
        assert_eq!(p.algorithm, "greedy");
        let err =
            with_parameter(&d, "algorithm", &ParameterValue::String("astar".into())).unwrap_err();
        assert!(err.contains("astar") && err.contains("algorithm"), "{err}");
        let err = with_parameter(&d, "speed_mps", &ParameterValue::Double(-1.0)).unwrap_err();
        assert!(err.contains("speed_mps") && err.contains("> 0"), "{err}");
        let err = with_parameter(&d, "inner.simulations", &ParameterValue::String("x".into()))
            .unwrap_err();
        assert!(err.contains("inner.simulations"), "{err}");
        let err = with_parameter(&d, "inner.nope", &ParameterValue::Integer(1)).unwrap_err();
        assert!(err.contains("inner.nope"), "{err}");
        let err =
            with_parameter(&d, "inner.simulations", &ParameterValue::Integer(-3)).unwrap_err();
        assert!(err.contains("inner.simulations"), "{err}");
    }
}
