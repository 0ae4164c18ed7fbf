//! Shared runtime of the ASV nodes: parameter files and their validation ([`params`]), the params
//! struct as live ROS 2 parameters ([`live`]), the DDS participant on the environment's domain
//! and discovery range with typed publishers and subscriptions ([`dds`]), and [`node_main`], the one entry point of every node process
//! (arguments, logging, the spinner, sim time, SIGINT/SIGTERM).

pub mod bag;
pub mod checkpoint;
pub mod client;
pub mod dds;
pub mod foxglove;
pub mod live;
pub mod param_client;
pub mod params;
pub mod record;
pub mod refused;
pub mod replay;
pub mod rosout;
pub mod security;
pub mod supervise;

pub use ros2_client;

pub use dds::{DdsError, DiscoveryRange, Pub, Sub};
pub use live::{ChangeGuard, LiveParams};
pub use params::ParamsError;

use asv_core::NodeParams;
use asv_msgs::builtin_interfaces::Time;
use asv_msgs::topics;
use std::future::Future;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

/// What a node's work gets from the runtime.
pub struct NodeContext<P: NodeParams> {
    /// The ROS 2 node (publishers and subscriptions are made on it with [`Pub::new`], [`Sub::new`]).
    pub node: ros2_client::Node,
    /// The namespace of the node set (default `/asv`).
    pub namespace: String,
    /// The node's parameters, changed live through the parameter services.
    pub params: LiveParams<P>,
    /// ROS 2's `use_sim_time` as the node started with it (see [`NodeContext::clock`]).
    pub use_sim_time: bool,
}

impl<P: NodeParams> NodeContext<P> {
    /// A publisher of `topic` under this node's namespace.
    pub fn publisher<M: asv_msgs::RosMessage>(
        &mut self,
        topic: topics::Topic<M>,
    ) -> Result<Pub<M>, DdsError> {
        Pub::new(&mut self.node, &self.namespace, topic)
    }

    /// A publisher of `topic` offering `qos` instead of the table's ([`Pub::offering`]).
    pub fn publisher_offering<M: asv_msgs::RosMessage>(
        &mut self,
        topic: topics::Topic<M>,
        qos: topics::Qos,
    ) -> Result<Pub<M>, DdsError> {
        Pub::offering(&mut self.node, &self.namespace, topic, Some(qos))
    }

    /// A subscription of `topic` under this node's namespace.
    pub fn subscription<M: asv_msgs::RosMessage>(
        &mut self,
        topic: topics::Topic<M>,
    ) -> Result<Sub<M>, DdsError> {
        Sub::new(&mut self.node, &self.namespace, topic)
    }

    /// A subscription of `topic` asking `qos` instead of the table's ([`Sub::asking`]).
    pub fn subscription_asking<M: asv_msgs::RosMessage>(
        &mut self,
        topic: topics::Topic<M>,
        qos: topics::Qos,
    ) -> Result<Sub<M>, DdsError> {
        Sub::asking(&mut self.node, &self.namespace, topic, Some(qos))
    }

    /// The clock this node stamps with: `/clock` when its `use_sim_time` parameter is true
    /// (zero until the first tick; kept up to date by a task), the system clock otherwise. Read
    /// once, at the start: a later change of `use_sim_time` takes effect at the next start.
    pub fn clock(&mut self) -> Result<Clock, DdsError> {
        if !self.use_sim_time {
            return Ok(Clock::System);
        }
        let sub = self.subscription(topics::CLOCK)?;
        let now = Arc::new(Mutex::new(Time::default()));
        let writer = now.clone();
        tokio::spawn(async move {
            loop {
                let tick = sub.next().await;
                *writer
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner) = tick.clock;
            }
        });
        Ok(Clock::Sim(now))
    }
}

/// Where a node's time comes from (ROS 2's `use_sim_time`).
#[derive(Clone)]
pub enum Clock {
    /// The latest `/clock` reading.
    Sim(Arc<Mutex<Time>>),
    /// The system clock: time since the Unix epoch.
    System,
}

impl Clock {
    pub fn now(&self) -> Time {
        match self {
            Clock::Sim(now) => *now
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner),
            Clock::System => system_now(),
        }
    }
}

/// A moment of the system clock as a UTC calendar date and time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Utc {
    pub year: i64,
    pub month: i64,
    pub day: i64,
    pub hour: u64,
    pub minute: u64,
    pub second: u64,
}

impl Utc {
    /// `secs` seconds since the Unix epoch (Howard Hinnant's civil date from days).
    pub fn of(secs: u64) -> Utc {
        let (days, rest) = (secs / 86_400, secs % 86_400);
        let z = days as i64 + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z.rem_euclid(146_097);
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = doy - (153 * mp + 2) / 5 + 1;
        let month = if mp < 10 { mp + 3 } else { mp - 9 };
        Utc {
            year: yoe + era * 400 + i64::from(month <= 2),
            month,
            day,
            hour: rest / 3600,
            minute: rest / 60 % 60,
            second: rest % 60,
        }
    }

    /// Now.
    pub fn now() -> Utc {
        Utc::of(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        )
    }
}

/// The system clock as a stamp: time since the Unix epoch.
pub fn system_now() -> Time {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    Time {
        sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
        nanosec: d.subsec_nanos(),
    }
}

/// The command line every node understands.
#[derive(Debug, Default)]
struct NodeArgs {
    params_file: Option<PathBuf>,
    namespace: Option<String>,
    /// The security enclave (`--enclave /E`; default `<namespace>/<node>`).
    enclave: Option<String>,
    print: bool,
}

fn parse_args(node: &str, args: impl Iterator<Item = String>) -> Result<NodeArgs, String> {
    let mut out = NodeArgs::default();
    let mut args = args.peekable();
    let usage = format!(
        "usage: {node} [--params-file FILE] [--print-params] [--ros-args -r __ns:=/NS] [--enclave /ENCLAVE]"
    );
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--ros-args" | "--" => {}
            "--params-file" => {
                out.params_file = Some(args.next().ok_or("--params-file needs a file")?.into());
            }
            "--print-params" => out.print = true,
            "-e" | "--enclave" => {
                out.enclave = Some(
                    args.next()
                        .ok_or("--enclave needs an enclave (/asv/planner)")?,
                );
            }
            "-r" | "--remap" => {
                let remap = args.next().ok_or("-r needs a remapping")?;
                match remap.strip_prefix("__ns:=") {
                    Some(ns) if ns.starts_with('/') => out.namespace = Some(ns.to_owned()),
                    _ => {
                        return Err(format!(
                            "unsupported remapping `{remap}` (only __ns:=/NS); {usage}"
                        ));
                    }
                }
            }
            other => return Err(format!("unknown argument `{other}`; {usage}")),
        }
    }
    Ok(out)
}

/// Entry point of a node executable: `NODE [--params-file FILE] [--print-params] [--ros-args -r
/// __ns:=/NS]`. Loads and validates the node's parameters (defaults without a file); with
/// `--print-params` prints them as a ROS 2 parameter file and exits. Otherwise joins DDS on
/// `ROS_DOMAIN_ID` / `ROS_AUTOMATIC_DISCOVERY_RANGE`, declares the parameters (checked by
/// `guard` and the struct's `validate` on every change), spins the node and runs `work` until it
/// returns or SIGINT/SIGTERM arrives. Errors are printed naming the node; exit status 1.
pub fn node_main<P, F, Fut>(guard: Option<ChangeGuard<P>>, work: F) -> ExitCode
where
    P: NodeParams + Send + 'static,
    F: FnOnce(NodeContext<P>) -> Fut,
    Fut: Future<Output = anyhow::Result<()>>,
{
    let args = match parse_args(P::NODE, std::env::args().skip(1)) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{}: {e}", P::NODE);
            return ExitCode::from(2);
        }
    };
    let (params, use_sim_time) = match load_params::<P>(&args) {
        Ok(f) => f,
        Err(err) => {
            eprintln!("{}: {err}", P::NODE);
            return ExitCode::FAILURE;
        }
    };
    if args.print {
        return match params::to_yaml(&params, use_sim_time) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(err) => {
                eprintln!("{}: cannot render parameters: {err}", P::NODE);
                ExitCode::FAILURE
            }
        };
    }
    init_logging();
    let runtime = match client::runtime() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{}: cannot start the async runtime: {e}", P::NODE);
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(async move {
        let ctx = join(args, params, use_sim_time, guard)?;
        tokio::select! {
            r = work(ctx) => r,
            s = shutdown_signal() => {
                tracing::info!("{s}: shutting down");
                Ok(())
            }
            () = launcher_gone() => {
                tracing::warn!("the launching process is gone: shutting down");
                Ok(())
            }
        }
    });
    runtime.shutdown_timeout(std::time::Duration::from_millis(500));
    // What it refused of its input, whichever way it stops (its readers' tasks stopped).
    refused::log_so_far();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The whole chain: "what failed: why".
            eprintln!("{}: {e:#}", P::NODE);
            ExitCode::FAILURE
        }
    }
}

/// The node's parameters and `use_sim_time`: from `--params-file`, or the checked defaults.
fn load_params<P: NodeParams>(args: &NodeArgs) -> Result<(P, bool), ParamsError> {
    let file = match &args.params_file {
        Some(path) => params::load_node_file::<P>(path)?,
        None => {
            P::default()
                .validate()
                .map_err(|source| ParamsError::Invalid {
                    source_name: "defaults".into(),
                    source,
                })?;
            params::NodeFile {
                params: P::default(),
                use_sim_time: None,
            }
        }
    };
    Ok((file.params, file.use_sim_time.unwrap_or(false)))
}

/// Joins DDS as the node (on `ROS_DOMAIN_ID`, in its enclave), declares its parameters, sends
/// its log to `/rosout` and spins it: what the node's work runs on. Needs the async runtime.
fn join<P: NodeParams + Send + 'static>(
    args: NodeArgs,
    params: P,
    use_sim_time: bool,
    guard: Option<ChangeGuard<P>>,
) -> anyhow::Result<NodeContext<P>> {
    let namespace = args
        .namespace
        .unwrap_or_else(|| dds::DEFAULT_NAMESPACE.to_owned());
    let enclave = args
        .enclave
        .unwrap_or_else(|| format!("{}/{}", namespace.trim_end_matches('/'), P::NODE));
    let context = dds::context_from_env(&enclave)?;
    let (live, options) = LiveParams::declare(
        params,
        ros2_client::NodeOptions::new()
            .enable_rosout(false)
            .declare_parameter(
                params::USE_SIM_TIME,
                ros2_client::ParameterValue::Boolean(use_sim_time),
            ),
        guard,
    )
    .map_err(anyhow::Error::msg)?;
    let mut node = dds::new_node(&context, &namespace, P::NODE, options)?;
    let rosout = dds::Pub::new(&mut node, &namespace, topics::ROSOUT)?;
    rosout::connect(rosout::logger_name(&namespace, P::NODE), rosout)
        .map_err(anyhow::Error::msg)?;
    let spinner = node
        .spinner()
        .map_err(|e| anyhow::anyhow!("cannot start the spinner: {e:?}"))?;
    tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::error!("the spinner stopped: {e:?}");
        }
    });
    tracing::info!(
        "{}/{} on ROS domain {} ({:?}), {} time",
        namespace,
        P::NODE,
        context.domain_id(),
        DiscoveryRange::from_env().unwrap_or(DiscoveryRange::Subnet),
        if use_sim_time {
            "sim (/clock)"
        } else {
            "system"
        }
    );
    Ok(NodeContext {
        node,
        namespace,
        params: live,
        use_sim_time,
    })
}

/// The log filter unless `RUST_LOG` says otherwise: our `info`, the DDS libraries' errors only
/// (`RUST_LOG=info,rustdds=info` shows discovery).
pub const DEFAULT_LOG_FILTER: &str = "info,rustdds=off,ros2_client=error";

/// Logs to stderr, filtered by `RUST_LOG` (default [`DEFAULT_LOG_FILTER`]), and, once a node
/// has joined DDS, at info and above to `/rosout` ([`rosout`]).
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_LOG_FILTER));
    use tracing_subscriber::Layer as _;
    use tracing_subscriber::layer::SubscriberExt as _;
    use tracing_subscriber::util::SubscriberInitExt as _;
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_filter(filter);
    let _ = tracing_subscriber::registry()
        .with(stderr)
        .with(rosout::RosoutLayer.with_filter(tracing_subscriber::filter::LevelFilter::INFO))
        .try_init();
}

/// The environment variable through which `asv launch` gives its nodes its process id.
pub const LAUNCHER_PID_ENV: &str = "ASV_LAUNCHER_PID";

/// Resolves once the process named by `ASV_LAUNCHER_PID` has exited (never without it), so that
/// nodes do not outlive a launcher that was killed before it could stop them. Exited means: no
/// such process, a zombie (killed, not yet reaped by its parent), or another process that got
/// the number since (its start time differs).
async fn launcher_gone() {
    let Ok(text) = std::env::var(LAUNCHER_PID_ENV) else {
        return std::future::pending().await;
    };
    let Ok(pid) = text.parse::<u32>() else {
        tracing::error!("{LAUNCHER_PID_ENV}={text:?} is not a process id: not watching a launcher");
        return std::future::pending().await;
    };
    let started = process_start(pid);
    loop {
        if started.is_none() || process_start(pid) != started {
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(250)).await;
    }
}

/// The start time (clock ticks after boot) of a live process `pid`; `None` when there is none or
/// it is a zombie.
fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat_start(&stat)
}

/// Field 22 (start time) of a /proc/PID/stat line, unless field 3 says zombie or dead.
fn stat_start(stat: &str) -> Option<u64> {
    // The command name (field 2) is in parentheses and may hold spaces: count from its end.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    if matches!(fields.first(), Some(&("Z" | "X" | "x"))) {
        return None;
    }
    fields.get(19)?.parse().ok()
}

/// Resolves on SIGINT or SIGTERM with the signal's name.
pub async fn shutdown_signal() -> &'static str {
    use tokio::signal::unix::{SignalKind, signal};
    match (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) {
        (Ok(mut int), Ok(mut term)) => tokio::select! {
            _ = int.recv() => "SIGINT",
            _ = term.recv() => "SIGTERM",
        },
        _ => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_zombie_or_missing_launcher_counts_as_gone() {
        let live =
            "4242 (asv launch) S 1 4242 4242 0 -1 4194560 1 0 0 0 3 1 0 0 20 0 9 0 98765 1 2";
        assert_eq!(stat_start(live), Some(98765));
        assert_eq!(stat_start(&live.replace(") S", ") Z")), None);
        assert_eq!(stat_start("garbage"), None);
        assert!(process_start(std::process::id()).is_some());
        assert_eq!(process_start(u32::MAX), None);
    }

    #[test]
    fn node_arguments_follow_ros2() {
        let a = parse_args(
            "planner",
            [
                "--params-file",
                "p.yaml",
                "--ros-args",
                "-r",
                "__ns:=/boat1",
            ]
            .into_iter()
            .map(String::from),
        )
        .unwrap();
        assert_eq!(a.params_file.unwrap(), PathBuf::from("p.yaml"));
        assert_eq!(a.namespace.unwrap(), "/boat1");
        let err = parse_args("planner", ["--speed"].into_iter().map(String::from)).unwrap_err();
        assert!(err.contains("--speed"), "{err}");
        let err = parse_args("planner", ["-r", "a:=b"].into_iter().map(String::from)).unwrap_err();
        assert!(err.contains("a:=b"), "{err}");
    }
}
