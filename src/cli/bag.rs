//! `asv bag info|recover` (what a bag holds; a truncated bag made whole again) and `asv record`
//! (record a running node set, like `ros2 bag record`).

use anyhow::{Context, Result, bail};
use asv_runtime::bag;
use asv_runtime::replay::Player;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args)]
pub struct BagArgs {
    #[command(subcommand)]
    command: BagCommand,
}

#[derive(Subcommand)]
enum BagCommand {
    /// Duration, topics, types, message counts and size of a bag (a directory or an .mcap file),
    /// like `ros2 bag info`; a truncated file is read as far as it goes and said so.
    Info {
        bag: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Rebuild a bag whose writer died before finishing it (no footer, a cut chunk): every
    /// message that can be read goes into a complete bag in OUT (default: BAG_recovered).
    Recover {
        bag: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

pub fn run(args: BagArgs) -> Result<()> {
    match args.command {
        BagCommand::Info { bag: path, json } => {
            let r = bag::read(&path, |_| {})?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
                return Ok(());
            }
            println!("Files:             {}", r.file);
            println!("Bag size:          {:.1} KiB", r.size_bytes as f64 / 1024.0);
            println!("Storage id:        mcap");
            println!(
                "Duration:          {:.3} s",
                secs(r.end_ns.saturating_sub(r.start_ns))
            );
            println!(
                "Start:             {:.3} s since the epoch",
                secs(r.start_ns)
            );
            println!("End:               {:.3} s since the epoch", secs(r.end_ns));
            println!("Messages:          {}", r.messages());
            println!("Topic information:");
            for t in &r.topics {
                println!(
                    "    Topic: {} | Type: {} | Count: {} | Serialization Format: cdr",
                    t.name, t.type_name, t.count
                );
            }
            if let Some(run) = r.metadata.get("asv_run") {
                for (k, v) in run {
                    println!("Run {k}: {v}");
                }
            }
            if !r.complete {
                println!(
                    "Incomplete:        the file has no footer (its writer was killed); {} messages are readable. `asv bag recover {}` makes it whole.",
                    r.messages(),
                    path.display()
                );
            }
            if let Some(d) = &r.damage {
                println!("Damaged:           reading stopped at: {d}");
            }
            Ok(())
        }
        BagCommand::Recover { bag: path, out } => {
            let out = out.unwrap_or_else(|| {
                let name = path
                    .file_stem()
                    .map_or_else(|| "bag".into(), |n| n.to_string_lossy().into_owned());
                path.with_file_name(format!("{name}_recovered"))
            });
            if out.exists() {
                bail!("{} exists; choose another --out", out.display());
            }
            let r = bag::recover(&path, &out, &asv_msgs::all_types())?;
            println!(
                "recovered {} messages ({:.3} s) of {} into {}{}",
                r.messages(),
                secs(r.end_ns.saturating_sub(r.start_ns)),
                r.file,
                out.display(),
                r.damage
                    .as_ref()
                    .map_or_else(String::new, |d| format!("; reading stopped at: {d}"))
            );
            Ok(())
        }
    }
}

#[derive(Args)]
pub struct RecordArgs {
    /// Bag directory to create.
    #[arg(long)]
    out: PathBuf,
    /// Namespace of the node set to record.
    #[arg(long, default_value = asv_runtime::dds::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Stop after this many seconds (default: at SIGINT/SIGTERM).
    #[arg(long)]
    duration_s: Option<f64>,
}

/// `asv record`: every topic of the table under the namespace until SIGINT (or the duration).
pub fn record(args: RecordArgs) -> Result<()> {
    let runtime = asv_runtime::client::runtime().context("cannot start the async runtime")?;
    runtime.block_on(async {
        let context = asv_runtime::client::context()?;
        let mut node = asv_runtime::client::node(&context, &args.namespace, "asv_recorder")?;
        let recorder = asv_runtime::record::Recorder::start(
            &mut node,
            &args.namespace,
            &args.out,
            Default::default(),
            None,
        )?;
        let spinner = node
            .spinner()
            .map_err(|e| anyhow::anyhow!("cannot start the spinner: {e:?}"))?;
        tokio::spawn(spinner.spin());
        eprintln!(
            "recording {} into {} (Ctrl-C stops)",
            args.namespace,
            args.out.display()
        );
        match args.duration_s {
            Some(s) => tokio::select! {
                () = tokio::time::sleep(Duration::from_secs_f64(s)) => {}
                _ = asv_runtime::shutdown_signal() => {}
            },
            None => {
                asv_runtime::shutdown_signal().await;
            }
        }
        let topics = recorder.finish(Duration::from_millis(200)).await?;
        let total: u64 = topics.iter().map(|t| t.count).sum();
        println!(
            "recorded {total} messages on {} topics into {}",
            topics.len(),
            args.out.display()
        );
        Ok(())
    })
}

#[derive(Args)]
pub struct ReplayArgs {
    /// The bag (directory or .mcap).
    bag: PathBuf,
    /// Playback rate (2: twice as fast as recorded).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Only these topics (full names, comma-separated).
    #[arg(long, value_delimiter = ',')]
    topics: Vec<String>,
    /// Start again from the beginning at the end.
    #[arg(long = "loop")]
    repeat: bool,
    /// Seconds to wait before the first message, for subscribers to discover the publishers.
    #[arg(long, default_value_t = 1.0)]
    delay_s: f64,
    /// Also serve the replay to the Foxglove app over its WebSocket protocol on ADDR:PORT
    /// (default 127.0.0.1:8765; another interface only when named).
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = asv_runtime::foxglove::DEFAULT_ADDR)]
    foxglove: Option<std::net::SocketAddr>,
}

/// `asv replay`: the bag's messages onto DDS with their recorded timing (like `ros2 bag play`).
pub fn replay(args: ReplayArgs) -> Result<()> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        bail!("--rate must be a positive number, got {}", args.rate);
    }
    let mut messages = Vec::new();
    let report = bag::read(&args.bag, |m| {
        if args.topics.is_empty() || args.topics.contains(&m.topic) {
            messages.push(m.clone());
        }
    })?;
    if !report.complete {
        eprintln!(
            "warning: {} is truncated; replaying its {} readable messages",
            report.file,
            report.messages()
        );
    }
    if messages.is_empty() {
        bail!(
            "nothing to replay in {} (topics: {})",
            report.file,
            report
                .topics
                .iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let runtime = asv_runtime::client::runtime().context("cannot start the async runtime")?;
    runtime.block_on(async {
        let context = asv_runtime::client::context()?;
        let mut node = asv_runtime::client::node(&context, "/", "asv_replay")?;
        let recorded = report
            .topics
            .iter()
            .filter(|t| messages.iter().any(|m| m.topic == t.name));
        let (mut player, unknown) =
            Player::new(&mut node, recorded.clone().map(|t| t.name.as_str()))?;
        if let Some(addr) = args.foxglove {
            let mut view = asv_runtime::foxglove::LiveView::start(addr).await?;
            for t in recorded.clone() {
                view.add_table_topic(&t.name)?;
            }
            eprintln!(
                "Foxglove live view on ws://{} (in Foxglove: Open connection, Foxglove WebSocket)",
                view.addr()
            );
            player = player.with_view(view);
        }
        for t in recorded.filter(|t| unknown.contains(&t.name)) {
            eprintln!(
                "warning: topic {} ({}) is not a topic of the stack: not replayed",
                t.name, t.type_name
            );
        }
        let spinner = node
            .spinner()
            .map_err(|e| anyhow::anyhow!("cannot start the spinner: {e:?}"))?;
        tokio::spawn(spinner.spin());
        tokio::time::sleep(Duration::from_secs_f64(args.delay_s.max(0.0))).await;
        let mut interrupted = std::pin::pin!(asv_runtime::shutdown_signal());
        loop {
            let played = player.play(&messages, args.rate, &mut interrupted).await?;
            if let Some(s) = played.interrupted {
                eprintln!("{s}: stopped after {} messages", played.sent);
                return Ok(());
            }
            println!(
                "replayed {} messages of {} at {}x",
                played.sent, report.file, args.rate
            );
            if !args.repeat {
                break;
            }
        }
        // Reliable samples still in flight reach their readers.
        tokio::time::sleep(Duration::from_millis(500)).await;
        Ok(())
    })
}
