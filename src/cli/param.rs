//! `asv param set|get|list NODE ...`: a client of the standard rcl_interfaces parameter services
//! (our stand-in for `ros2 param`, which is not installed here; a real `ros2 param set` on a
//! vessel computer talks to the nodes the same way).

use anyhow::{Context, Result, anyhow, bail};
use asv_runtime::ros2_client::parameters::raw;
use asv_runtime::ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use asv_runtime::ros2_client::{
    Client, Message, Name, Node, Parameter, ParameterValue, QosProfile, ServiceMapping,
    ServiceTypeName, qos,
};
use clap::{Args, Subcommand};
use std::time::Duration;

#[derive(Args)]
pub struct ParamArgs {
    #[command(subcommand)]
    command: ParamCommand,
    /// Seconds to wait for the node's parameter services.
    #[arg(long, global = true, default_value_t = 10.0)]
    timeout_s: f64,
}

#[derive(Subcommand)]
enum ParamCommand {
    /// Set a parameter: `asv param set /asv/planner algorithm mcts` (the value is YAML: 3, 3.0,
    /// true, text, [1.0, 2.0]; an integer given for a floating-point parameter is taken as one).
    Set {
        node: String,
        name: String,
        value: String,
    },
    /// Print a parameter's value.
    Get { node: String, name: String },
    /// List a node's parameters.
    List { node: String },
}

fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(qos::Reliability::Reliable {
            when_full: qos::WhenFull::Wait(Duration::from_secs(1)),
        })
        .history(qos::History::KeepLast { depth: 10 })
}

fn client<Req, Resp>(
    node: &mut Node,
    target: &str,
    service: &str,
    srv_type: &str,
) -> Result<Client<Req, Resp>>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let (ns, base) = split_node(target)?;
    let name = Name::new(&format!("{ns}/{base}").replace("//", "/"), service)
        .map_err(|e| anyhow!("bad node name `{target}`: {e:?}"))?;
    node.create_client::<Req, Resp>(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", srv_type),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| anyhow!("cannot create a {srv_type} client for {target}: {e:?}"))
}

/// `/asv/planner` -> ("/asv", "planner").
fn split_node(target: &str) -> Result<(String, String)> {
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
        _ => bail!("bad node name `{target}` (expected /NAMESPACE/NODE, e.g. /asv/planner)"),
    }
}

/// How long one try of a call waits before the request is sent again.
const RETRY: Duration = Duration::from_secs(2);

/// Calls a parameter service, robust to slow discovery on a loaded computer.
///
/// ros2-client's `wait_for_service` waits on match events delivered through a channel of eight
/// that drops events when full (`try_send` in `Node::send_status_event`): in a discovery burst
/// (a fresh participant learns every entity of the running nodes at once) the one event it needs
/// can be lost and it never wakes. So the wait is re-created every half second (a fresh wait reads
/// the match table the spinner keeps), and a request that got no answer within [`RETRY`] is sent
/// again (the server's side of the match may lag ours, and volatile requests sent before it are
/// lost). Parameter requests are idempotent: a set applied twice is a no-op the second time.
async fn call<Req, Resp>(
    node: &Node,
    client: &Client<Req, Resp>,
    request: Req,
    target: &str,
    timeout: Duration,
) -> Result<Resp>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        // Polled at least once, so that a zero timeout still finds a matched service.
        let wait = deadline.min(tokio::time::Instant::now() + Duration::from_millis(500));
        if tokio::time::timeout_at(wait, client.wait_for_service(node))
            .await
            .is_ok()
        {
            break;
        }
        if tokio::time::Instant::now() >= deadline {
            bail!(
                "node {target} offers no parameter services (is it running, on this ROS_DOMAIN_ID?)"
            );
        }
    }
    let mut sent = Vec::new();
    loop {
        sent.push(
            client
                .async_send_request(request.clone())
                .await
                .map_err(|e| anyhow!("cannot send the request to {target}: {e:?}"))?,
        );
        let retry = deadline.min(tokio::time::Instant::now() + RETRY);
        while tokio::time::Instant::now() < retry {
            while let Some((id, response)) = client
                .receive_response()
                .map_err(|e| anyhow!("the call to {target} failed: {e:?}"))?
            {
                if sent.contains(&id) {
                    return Ok(response);
                }
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        if tokio::time::Instant::now() >= deadline {
            bail!(
                "node {target} did not answer within {} s",
                timeout.as_secs_f64()
            );
        }
    }
}

fn show(v: &ParameterValue) -> String {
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

/// The value of `text` for a parameter whose current value is `current`.
fn parse_value(text: &str, current: &ParameterValue) -> Result<ParameterValue> {
    let yaml: serde_yaml::Value =
        serde_yaml::from_str(text).with_context(|| format!("`{text}` is not a YAML value"))?;
    let v = asv_runtime::live::to_parameter(&yaml).map_err(|e| anyhow!("`{text}`: {e}"))?;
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

pub fn run(args: ParamArgs) -> Result<()> {
    let runtime = super::launch::dds_runtime()?;
    runtime.block_on(param(args))
}

async fn param(args: ParamArgs) -> Result<()> {
    let context = super::launch::cli_context()?;
    let mut node = super::launch::cli_node(&context, "/", "asv_param_client")?;
    let timeout = Duration::from_secs_f64(args.timeout_s);
    match args.command {
        ParamCommand::List { node: target } => {
            let c = client::<ListParametersRequest, ListParametersResponse>(
                &mut node,
                &target,
                "list_parameters",
                "ListParameters",
            )?;
            spin(&mut node)?;
            let r = call(
                &node,
                &c,
                ListParametersRequest {
                    prefixes: vec![],
                    depth: 0,
                },
                &target,
                timeout,
            )
            .await?;
            let mut names = r.result.names;
            names.sort();
            for n in names {
                println!("  {n}");
            }
        }
        ParamCommand::Get { node: target, name } => {
            let c = client::<GetParametersRequest, GetParametersResponse>(
                &mut node,
                &target,
                "get_parameters",
                "GetParameters",
            )?;
            spin(&mut node)?;
            let v = get(&node, &c, &target, &name, timeout).await?;
            println!("{}", show(&v));
        }
        ParamCommand::Set {
            node: target,
            name,
            value,
        } => {
            let g = client::<GetParametersRequest, GetParametersResponse>(
                &mut node,
                &target,
                "get_parameters",
                "GetParameters",
            )?;
            let s = client::<SetParametersRequest, SetParametersResponse>(
                &mut node,
                &target,
                "set_parameters",
                "SetParameters",
            )?;
            spin(&mut node)?;
            let current = get(&node, &g, &target, &name, timeout).await?;
            let value = parse_value(&value, &current)?;
            let request = SetParametersRequest {
                parameter: vec![raw::Parameter::from(Parameter {
                    name: name.clone(),
                    value: value.clone(),
                })],
            };
            let r = call(&node, &s, request, &target, timeout).await?;
            let result = r
                .results
                .first()
                .context("the node answered with no result")?;
            if result.successful {
                println!(
                    "Set parameter successful: {target} {name} = {}",
                    show(&value)
                );
            } else {
                bail!("setting {target} {name} failed: {}", result.reason);
            }
        }
    }
    Ok(())
}

fn spin(node: &mut Node) -> Result<()> {
    let spinner = node
        .spinner()
        .map_err(|e| anyhow!("cannot start the spinner: {e:?}"))?;
    tokio::spawn(spinner.spin());
    Ok(())
}

async fn get(
    node: &Node,
    c: &Client<GetParametersRequest, GetParametersResponse>,
    target: &str,
    name: &str,
    timeout: Duration,
) -> Result<ParameterValue> {
    let r = call(
        node,
        c,
        GetParametersRequest {
            names: vec![name.to_owned()],
        },
        target,
        timeout,
    )
    .await?;
    let v = r
        .values
        .into_iter()
        .next()
        .map(ParameterValue::from)
        .unwrap_or(ParameterValue::NotSet);
    if v == ParameterValue::NotSet {
        bail!("node {target} has no parameter `{name}` (asv param list {target} shows them)");
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_take_the_parameter_s_type() {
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
