//! A client of a node's standard rcl_interfaces parameter services (`list_parameters`,
//! `get_parameters`, `set_parameters`): what `ros2 param` talks to, so a real `ros2 param set` on a
//! vessel computer and `asv param set` reach our nodes the same way.

use crate::live::to_parameter;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    Client, Message, Name, Node, Parameter, ParameterValue, QosProfile, ServiceMapping,
    ServiceTypeName, qos,
};
use std::time::Duration;

/// Why a parameter call did not get its answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamClientError {
    #[error("bad node name `{0}` (expected /NAMESPACE/NODE, e.g. /asv/planner)")]
    BadNode(String),
    #[error("cannot create a {service} client for {target}: {reason}")]
    Client {
        service: &'static str,
        target: String,
        reason: String,
    },
    /// A call that the client's [`Access`] did not ask for.
    #[error("this client of {target} was made without access to {service}")]
    NotAsked {
        service: &'static str,
        target: String,
    },
    #[error("cannot start the spinner: {0}")]
    Spinner(String),
    #[error("node {0} offers no parameter services (is it running, on this ROS_DOMAIN_ID?)")]
    NoService(String),
    #[error("cannot send the request to {target}: {reason}")]
    Send { target: String, reason: String },
    #[error("the call to {target} failed: {reason}")]
    Call { target: String, reason: String },
    #[error("node {target} did not answer within {secs} s")]
    NoAnswer { target: String, secs: f64 },
    #[error("node {target} has no parameter `{name}` (asv param list {target} shows them)")]
    NoParameter { target: String, name: String },
    #[error("node {0} answered a set with no result")]
    NoResult(String),
    /// The node refused the value; `reason` is its own.
    #[error("setting {target} {name} failed: {reason}")]
    Refused {
        target: String,
        name: String,
        reason: String,
    },
    #[error("`{text}` is not a parameter value: {reason}")]
    BadValue { text: String, reason: String },
}

/// `/asv/planner` -> ("/asv", "planner"); `planner` -> ("/", "planner").
pub fn split_node(target: &str) -> Result<(String, String), ParamClientError> {
    let full = if target.starts_with('/') {
        target.to_owned()
    } else {
        format!("/{target}")
    };
    match full.rsplit_once('/') {
        Some((ns, base)) if !base.is_empty() => Ok((
            if ns.is_empty() { "/".into() } else { ns.into() },
            base.into(),
        )),
        _ => Err(ParamClientError::BadNode(target.to_owned())),
    }
}

/// The value of `text` (YAML: 3, 3.0, true, text, [1.0, 2.0]) for a parameter whose current value
/// is `current`: an integer given for a floating-point parameter is taken as one, a number for a
/// text parameter as its text.
pub fn parse_value(
    text: &str,
    current: &ParameterValue,
) -> Result<ParameterValue, ParamClientError> {
    let bad = |reason: String| ParamClientError::BadValue {
        text: text.to_owned(),
        reason,
    };
    let yaml: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| bad(e.to_string()))?;
    let v = to_parameter(&yaml).map_err(bad)?;
    Ok(match (current, v) {
        (ParameterValue::Double(_), ParameterValue::Integer(i)) => ParameterValue::Double(i as f64),
        (ParameterValue::DoubleArray(_), ParameterValue::IntegerArray(a)) => {
            ParameterValue::DoubleArray(a.into_iter().map(|i| i as f64).collect())
        }
        (ParameterValue::String(_), ParameterValue::Integer(i)) => {
            ParameterValue::String(i.to_string())
        }
        (_, v) => v,
    })
}

/// A parameter value as `ros2 param get` prints it.
pub fn show(v: &ParameterValue) -> String {
    match v {
        ParameterValue::NotSet => "(not set)".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => format!("{d:?}"),
        ParameterValue::String(s) => s.clone(),
        ParameterValue::ByteArray(a) => format!("{a:?}"),
        ParameterValue::BooleanArray(a) => format!("{a:?}"),
        ParameterValue::IntegerArray(a) => format!("{a:?}"),
        ParameterValue::DoubleArray(a) => format!("{a:?}"),
        ParameterValue::StringArray(a) => format!("{a:?}"),
    }
}

fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(qos::Reliability::Reliable {
            when_full: qos::WhenFull::Wait(Duration::from_secs(1)),
        })
        .history(qos::History::KeepLast { depth: 10 })
}

/// How long one try of a call waits before the request is sent again.
const RETRY: Duration = Duration::from_secs(2);

/// What a [`ParamClient`] will call: only those services get a client (each is a pair of DDS
/// endpoints more to discover).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// `list_parameters`.
    List,
    /// `get_parameters`.
    Get,
    /// `get_parameters` and `set_parameters` (a set reads the current value's type first).
    Set,
}

/// The parameter services of one node, called from a node of our own (which the client spins).
pub struct ParamClient {
    node: Node,
    target: String,
    list: Option<Client<ListParametersRequest, ListParametersResponse>>,
    get: Option<Client<GetParametersRequest, GetParametersResponse>>,
    set: Option<Client<SetParametersRequest, SetParametersResponse>>,
    timeout: Duration,
}

impl ParamClient {
    /// Clients of the services of `target` that `access` needs, on `node`, each call waiting up
    /// to `timeout`. Spins `node` on the current tokio runtime.
    pub fn new(
        mut node: Node,
        target: &str,
        access: Access,
        timeout: Duration,
    ) -> Result<ParamClient, ParamClientError> {
        let (ns, base) = split_node(target)?;
        let path = format!("{ns}/{base}").replace("//", "/");
        let list = (access == Access::List)
            .then(|| {
                client(
                    &mut node,
                    target,
                    &path,
                    "list_parameters",
                    "ListParameters",
                )
            })
            .transpose()?;
        let get = (access != Access::List)
            .then(|| client(&mut node, target, &path, "get_parameters", "GetParameters"))
            .transpose()?;
        let set = (access == Access::Set)
            .then(|| client(&mut node, target, &path, "set_parameters", "SetParameters"))
            .transpose()?;
        let spinner = node
            .spinner()
            .map_err(|e| ParamClientError::Spinner(format!("{e:?}")))?;
        tokio::spawn(spinner.spin());
        Ok(ParamClient {
            node,
            target: target.to_owned(),
            list,
            get,
            set,
            timeout,
        })
    }

    /// The node's parameter names, sorted.
    pub async fn list(&self) -> Result<Vec<String>, ParamClientError> {
        let request = ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        };
        let mut names = self
            .call(self.list.as_ref(), "list_parameters", request)
            .await?
            .result
            .names;
        names.sort();
        Ok(names)
    }

    /// The value of parameter `name`.
    pub async fn get(&self, name: &str) -> Result<ParameterValue, ParamClientError> {
        let request = GetParametersRequest {
            names: vec![name.to_owned()],
        };
        let v = self
            .call(self.get.as_ref(), "get_parameters", request)
            .await?
            .values
            .into_iter()
            .next()
            .map_or(ParameterValue::NotSet, ParameterValue::from);
        if v == ParameterValue::NotSet {
            return Err(ParamClientError::NoParameter {
                target: self.target.clone(),
                name: name.to_owned(),
            });
        }
        Ok(v)
    }

    /// Sets parameter `name` to `value`; the node's refusal is [`ParamClientError::Refused`].
    pub async fn set(&self, name: &str, value: ParameterValue) -> Result<(), ParamClientError> {
        let request = SetParametersRequest {
            parameter: vec![raw::Parameter::from(Parameter {
                name: name.to_owned(),
                value,
            })],
        };
        let response = self
            .call(self.set.as_ref(), "set_parameters", request)
            .await?;
        let result = response
            .results
            .first()
            .ok_or_else(|| ParamClientError::NoResult(self.target.clone()))?;
        if result.successful {
            Ok(())
        } else {
            Err(ParamClientError::Refused {
                target: self.target.clone(),
                name: name.to_owned(),
                reason: result.reason.clone(),
            })
        }
    }

    /// Calls a parameter service, robust to slow discovery on a loaded computer.
    ///
    /// ros2-client's `wait_for_service` waits on match events delivered through a channel of
    /// eight that drops events when full (`try_send` in `Node::send_status_event`): in a
    /// discovery burst (a fresh participant learns every entity of the running nodes at once)
    /// the one event it needs can be lost and it never wakes. So the wait is re-created every
    /// half second (a fresh wait reads the match table the spinner keeps), and a request that got
    /// no answer within [`RETRY`] is sent again (the server's side of the match may lag ours, and
    /// volatile requests sent before it are lost). Parameter requests are idempotent: a set
    /// applied twice is a no-op the second time.
    async fn call<Req, Resp>(
        &self,
        client: Option<&Client<Req, Resp>>,
        service: &'static str,
        request: Req,
    ) -> Result<Resp, ParamClientError>
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        let target = &self.target;
        let client = client.ok_or_else(|| ParamClientError::NotAsked {
            service,
            target: target.clone(),
        })?;
        let deadline = tokio::time::Instant::now() + self.timeout;
        loop {
            // Polled at least once, so that a zero timeout still finds a matched service.
            let wait = deadline.min(tokio::time::Instant::now() + Duration::from_millis(500));
            if tokio::time::timeout_at(wait, client.wait_for_service(&self.node))
                .await
                .is_ok()
            {
                break;
            }
            if tokio::time::Instant::now() >= deadline {
                return Err(ParamClientError::NoService(target.clone()));
            }
        }
        let mut sent = Vec::new();
        loop {
            sent.push(
                client
                    .async_send_request(request.clone())
                    .await
                    .map_err(|e| ParamClientError::Send {
                        target: target.clone(),
                        reason: format!("{e:?}"),
                    })?,
            );
            let retry = deadline.min(tokio::time::Instant::now() + RETRY);
            while tokio::time::Instant::now() < retry {
                while let Some((id, response)) =
                    client
                        .receive_response()
                        .map_err(|e| ParamClientError::Call {
                            target: target.clone(),
                            reason: format!("{e:?}"),
                        })?
                {
                    if sent.contains(&id) {
                        return Ok(response);
                    }
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            if tokio::time::Instant::now() >= deadline {
                return Err(ParamClientError::NoAnswer {
                    target: target.clone(),
                    secs: self.timeout.as_secs_f64(),
                });
            }
        }
    }
}

fn client<Req, Resp>(
    node: &mut Node,
    target: &str,
    path: &str,
    service: &'static str,
    srv_type: &str,
) -> Result<Client<Req, Resp>, ParamClientError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let fail = |reason: String| ParamClientError::Client {
        service,
        target: target.to_owned(),
        reason,
    };
    let name = Name::new(path, service).map_err(|e| fail(format!("{e:?}")))?;
    node.create_client::<Req, Resp>(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", srv_type),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| fail(format!("{e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_take_the_parameter_s_type_and_node_names_split() {
        let d = ParameterValue::Double(1.0);
        assert!(matches!(parse_value("3", &d), Ok(ParameterValue::Double(v)) if v == 3.0));
        assert!(
            matches!(parse_value("mcts", &ParameterValue::String("x".into())), Ok(ParameterValue::String(s)) if s == "mcts")
        );
        assert!(matches!(
            parse_value("true", &d),
            Ok(ParameterValue::Boolean(true))
        ));
        assert!(matches!(
            parse_value("[1, 2]", &ParameterValue::DoubleArray(vec![])),
            Ok(ParameterValue::DoubleArray(v)) if v == vec![1.0, 2.0]
        ));
        assert!(matches!(
            parse_value("[1, x]", &d),
            Err(ParamClientError::BadValue { .. })
        ));
        assert_eq!(
            split_node("/asv/planner").ok(),
            Some(("/asv".into(), "planner".into()))
        );
        assert_eq!(
            split_node("planner").ok(),
            Some(("/".into(), "planner".into()))
        );
        assert!(split_node("/asv/").is_err());
    }
}
