//! `asv topic list|echo|hz|pub`: minimal introspection of a running node set (`ros2 topic` is
//! not installed here). `echo`, `hz` and `pub` know the stack's topics from the one topic table.

use anyhow::{Context, Result, anyhow, bail};
use asv_msgs::RosMessage;
use asv_msgs::topics::{self, Topic, TopicVisitor};
use asv_runtime::ros2_client::Node;
use asv_runtime::{Pub, Sub};
use clap::{Args, Subcommand};
use std::time::{Duration, Instant};

#[derive(Args)]
pub struct TopicArgs {
    #[command(subcommand)]
    command: TopicCommand,
}

#[derive(Subcommand)]
enum TopicCommand {
    /// Topics seen on the domain, with their types.
    List {
        /// Seconds to listen for discovery.
        #[arg(long, default_value_t = 2.0)]
        wait_s: f64,
    },
    /// Print a topic's messages as JSON, one per line (long arrays summarised as len/min/max/sum).
    Echo {
        /// Topic name, e.g. /asv/status.
        name: String,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
        /// Stop after this many seconds.
        #[arg(long)]
        timeout_s: Option<f64>,
        /// Print long arrays in full.
        #[arg(long)]
        full: bool,
    },
    /// Message rate of a topic over a window.
    Hz {
        name: String,
        #[arg(long, default_value_t = 5.0)]
        window_s: f64,
    },
    /// Publish a message given as JSON, in the form `echo --full` prints (every field), as
    /// `ros2 topic pub` does.
    Pub {
        /// Topic name, e.g. /asv/waypoint.
        name: String,
        /// The message, e.g. '{"header": {...}, "pose": {...}}'.
        message: String,
        /// How many times to publish it.
        #[arg(long, default_value_t = 1)]
        times: u64,
        /// Messages a second.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Seconds to wait for discovery before the first (and after the last, for a reliable
        /// reader to have it).
        #[arg(long, default_value_t = 2.0)]
        wait_s: f64,
    },
}

/// Subscribes (or, to publish, advertises) the table's topic whose full name is `full` and makes
/// the future that runs the command on it.
struct OnTopic<'a> {
    node: &'a mut Node,
    full: &'a str,
    mode: &'a Mode,
    work: Option<Result<Work>>,
}

type Work = std::pin::Pin<Box<dyn std::future::Future<Output = Result<()>>>>;

enum Mode {
    Echo(Limits),
    Hz(f64),
    Pub(Publishing),
}

/// What `asv topic pub` sends, and how.
#[derive(Clone)]
struct Publishing {
    message: String,
    times: u64,
    rate: f64,
    wait_s: f64,
}

impl Publishing {
    /// The message as the topic's type `M`.
    fn message<M: RosMessage>(&self) -> Result<M> {
        serde_json::from_str(&self.message).map_err(|e| {
            anyhow!(
                "the message is not a {} in JSON (the form `asv topic echo --full` prints): {e}",
                M::INFO.ros_name()
            )
        })
    }

    /// Publishes `message` on `publisher` as asked.
    async fn run<M: RosMessage>(&self, publisher: Pub<M>, message: M) -> Result<()> {
        let wait = Duration::from_secs_f64(self.wait_s);
        tokio::time::sleep(wait).await;
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / self.rate));
        for _ in 0..self.times {
            tick.tick().await;
            publisher.publish(message.clone())?;
        }
        tokio::time::sleep(wait).await;
        println!("published {} on {}", self.times, publisher.name());
        Ok(())
    }
}

impl TopicVisitor for OnTopic<'_> {
    fn visit<M: RosMessage>(&mut self, topic: Topic<M>) {
        if self.work.is_some() {
            return;
        }
        let Some(ns) = asv_runtime::dds::namespace_of(self.full, topic.name) else {
            return;
        };
        let node = &mut *self.node;
        let work = match self.mode {
            Mode::Echo(l) => {
                let limits = Limits { ..*l };
                Sub::new(node, &ns, topic)
                    .map(|sub| -> Work { Box::pin(async move { echo(sub, &limits).await }) })
            }
            Mode::Hz(w) => {
                let (window, name) = (*w, topic.name);
                Sub::new(node, &ns, topic)
                    .map(|sub| -> Work { Box::pin(async move { hz(sub, name, window).await }) })
            }
            Mode::Pub(p) => {
                let p = p.clone();
                match p.message::<M>() {
                    Ok(message) => Pub::new(node, &ns, topic).map(|publisher| -> Work {
                        Box::pin(async move { p.run(publisher, message).await })
                    }),
                    Err(e) => {
                        self.work = Some(Err(e));
                        return;
                    }
                }
            }
        };
        self.work = Some(work.map_err(anyhow::Error::from));
    }
}

/// Runs `mode` on the topic `full`, which must be one of the table's.
async fn on_topic(
    context: &asv_runtime::ros2_client::Context,
    full: &str,
    mode: Mode,
) -> Result<()> {
    let mut node = client_node(context)?;
    let mut v = OnTopic {
        node: &mut node,
        full,
        mode: &mode,
        work: None,
    };
    topics::visit_all(&mut v);
    match v.work {
        Some(w) => w?.await,
        None => {
            let known: Vec<String> = topics::all()
                .iter()
                .map(|t| asv_runtime::dds::topic_name(asv_runtime::dds::DEFAULT_NAMESPACE, t.name))
                .collect();
            bail!(
                "`{full}` is not a topic of the stack (with the default namespace: {})",
                known.join(", ")
            )
        }
    }
}

/// Arrays longer than 32 values become {len, min, max, sum}.
fn summarise(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Array(items) if items.len() > 32 && items.iter().all(Value::is_number) => {
            let xs: Vec<f64> = items.iter().filter_map(Value::as_f64).collect();
            serde_json::json!({
                "len": xs.len(),
                "min": xs.iter().copied().fold(f64::INFINITY, f64::min),
                "max": xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                "sum": xs.iter().sum::<f64>(),
            })
        }
        Value::Array(items) => Value::Array(items.into_iter().map(summarise).collect()),
        Value::Object(m) => Value::Object(m.into_iter().map(|(k, v)| (k, summarise(v))).collect()),
        other => other,
    }
}

pub fn run(args: TopicArgs) -> Result<()> {
    let runtime = asv_runtime::client::runtime().context("cannot start the async runtime")?;
    runtime.block_on(topic(args))
}

fn client_node(context: &asv_runtime::ros2_client::Context) -> Result<Node> {
    let mut node = asv_runtime::client::node(context, "/", "asv_topic_client")?;
    let spinner = node
        .spinner()
        .map_err(|e| anyhow!("cannot start the spinner: {e:?}"))?;
    tokio::spawn(spinner.spin());
    Ok(node)
}

async fn topic(args: TopicArgs) -> Result<()> {
    // A bad option is refused before this process joins DDS.
    if let TopicCommand::Pub { rate, wait_s, .. } = args.command {
        if !(rate.is_finite() && (1e-3..=1e4).contains(&rate)) {
            bail!("--rate {rate}: messages a second must be a number from 0.001 to 10000");
        }
        if !(wait_s.is_finite() && (0.0..=3600.0).contains(&wait_s)) {
            bail!("--wait-s {wait_s}: seconds must be a number from 0 to 3600");
        }
    }
    let context = asv_runtime::client::context()?;
    match args.command {
        TopicCommand::List { wait_s } => {
            let _node = client_node(&context)?;
            tokio::time::sleep(Duration::from_secs_f64(wait_s)).await;
            let mut seen: Vec<(String, String)> = context
                .discovered_topics()
                .into_iter()
                .filter_map(|t| {
                    let name = t.name.strip_prefix("rt")?.to_owned();
                    let ty = t.type_name.replace("::msg::dds_::", "/msg/");
                    Some((name, ty.trim_end_matches('_').to_owned()))
                })
                .collect();
            seen.sort();
            seen.dedup();
            for (name, ty) in seen {
                println!("{name} [{ty}]");
            }
            Ok(())
        }
        TopicCommand::Echo {
            name,
            count,
            timeout_s,
            full,
        } => {
            let limits = Limits {
                count,
                until: timeout_s.map(|s| Instant::now() + Duration::from_secs_f64(s)),
                full,
            };
            on_topic(&context, &name, Mode::Echo(limits)).await
        }
        TopicCommand::Hz { name, window_s } => on_topic(&context, &name, Mode::Hz(window_s)).await,
        TopicCommand::Pub {
            name,
            message,
            times,
            rate,
            wait_s,
        } => {
            let p = Publishing {
                message,
                times,
                rate,
                wait_s,
            };
            on_topic(&context, &name, Mode::Pub(p)).await
        }
    }
}

#[derive(Clone, Copy)]
struct Limits {
    count: Option<u64>,
    until: Option<Instant>,
    full: bool,
}

/// Prints each sample until the count, the time limit, or SIGINT / SIGTERM (handled, so that a
/// stop also ends an echo started with SIGINT ignored, as a shell's background job is).
async fn echo<M: RosMessage>(sub: Sub<M>, limits: &Limits) -> Result<()> {
    let mut seen = 0u64;
    let mut stop = std::pin::pin!(asv_runtime::shutdown_signal());
    while limits.count.is_none_or(|c| seen < c) {
        let wait = limits.until.map_or(Duration::from_secs(3600 * 24), |u| {
            u.saturating_duration_since(Instant::now())
        });
        let m = tokio::select! {
            m = tokio::time::timeout(wait, sub.next()) => m,
            _ = &mut stop => break,
        };
        let Ok(m) = m else {
            break;
        };
        let v = serde_json::to_value(&m)?;
        println!("{}", if limits.full { v } else { summarise(v) });
        seen += 1;
    }
    Ok(())
}

/// Counts samples over the window, or until SIGINT / SIGTERM (then over the time it listened),
/// and prints the rate.
async fn hz<M: RosMessage>(sub: Sub<M>, name: &str, window_s: f64) -> Result<()> {
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(window_s);
    let mut stop = std::pin::pin!(asv_runtime::shutdown_signal());
    let mut n = 0u64;
    let mut first_last: Option<(Instant, Instant)> = None;
    loop {
        tokio::select! {
            m = tokio::time::timeout(end.saturating_duration_since(Instant::now()), sub.next()) => {
                if m.is_err() {
                    break;
                }
            }
            _ = &mut stop => break,
        }
        let now = Instant::now();
        first_last = Some((first_last.map_or(now, |(f, _)| f), now));
        n += 1;
    }
    let window_s = start.elapsed().as_secs_f64().min(window_s);
    match first_last {
        // n - 1 intervals between the first message and the last.
        Some((first, last)) if n > 1 => {
            let span = (last - first).as_secs_f64();
            println!(
                "{}: {:.2} Hz ({n} messages in {span:.2} s)",
                name,
                (n - 1) as f64 / span.max(1e-9)
            );
        }
        _ => println!("{}: {n} messages in {window_s:.2} s", name),
    }
    Ok(())
}
