//! `/rosout`: every node's log records at info and above, as ROS 2 nodes publish them
//! (rcl_interfaces/msg/Log), beside the lines on stderr. A tracing layer hands each record to a
//! thread of its own that publishes it, so a slow reader never holds up the node's work; records
//! logged before the node joins DDS go to stderr only.

use crate::dds::Pub;
use asv_msgs::rcl_interfaces::Log;
use std::fmt::Write as _;
use std::sync::OnceLock;
use std::sync::mpsc::{Sender, channel};
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_log::NormalizeEvent as _;
use tracing_subscriber::Layer;
use tracing_subscriber::layer::Context;

/// Where records go once [`connect`] has been called: the logger's name and the sending end.
static SINK: OnceLock<(String, std::sync::Mutex<Sender<Log>>)> = OnceLock::new();

/// The tracing layer that feeds `/rosout` (installed by [`crate::init_logging`]; silent until a
/// node calls [`connect`]). DDS libraries' own records never go out on DDS.
pub struct RosoutLayer;

/// The ROS 2 logger name of the node `name` in `namespace` (`/asv`, `planner` -> `asv.planner`).
pub fn logger_name(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_matches('/').replace('/', ".");
    if ns.is_empty() {
        name.to_owned()
    } else {
        format!("{ns}.{name}")
    }
}

/// Starts publishing this process's log records on `publisher` under `logger`. A second call
/// is an error: one process is one node.
pub fn connect(logger: String, publisher: Pub<Log>) -> Result<(), String> {
    let (tx, rx) = channel::<Log>();
    SINK.set((logger, std::sync::Mutex::new(tx)))
        .map_err(|_| "/rosout is already connected in this process".to_owned())?;
    std::thread::Builder::new()
        .name("rosout".into())
        .spawn(move || {
            for record in rx {
                // Not logged through tracing: that would feed this loop.
                if let Err(e) = publisher.publish(record) {
                    eprintln!("rosout: {e}");
                }
            }
        })
        .map_err(|e| format!("cannot start the /rosout thread: {e}"))?;
    Ok(())
}

/// The ROS 2 level of a tracing level.
fn level(l: &Level) -> u8 {
    match *l {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        _ => Log::DEBUG,
    }
}

/// The event's message, then its other fields as ` key=value` (less the `log.*` fields of a
/// `log` crate record, which the normalised metadata carries).
#[derive(Default)]
struct Text(String, String);

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name().starts_with("log.") {
            return;
        }
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        } else {
            let _ = write!(self.1, " {}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name().starts_with("log.") {
            return;
        }
        if field.name() == "message" {
            self.0.push_str(value);
        } else {
            let _ = write!(self.1, " {}={value}", field.name());
        }
    }
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        // A record of the `log` crate (the DDS libraries log through it) carries its own target,
        // file and line in fields; the normalised metadata has them.
        let normalized = event.normalized_metadata();
        let meta = normalized.as_ref().unwrap_or_else(|| event.metadata());
        if *meta.level() > Level::INFO
            || meta.target().starts_with("rustdds")
            || meta.target().starts_with("ros2_client")
        {
            return;
        }
        let Some((logger, tx)) = SINK.get() else {
            return;
        };
        let mut text = Text::default();
        event.record(&mut text);
        let record = Log {
            stamp: crate::system_now(),
            level: level(meta.level()),
            name: logger.clone(),
            msg: text.0 + &text.1,
            file: meta.file().unwrap_or_default().to_owned(),
            function: meta.module_path().unwrap_or_default().to_owned(),
            line: meta.line().unwrap_or(0),
        };
        if let Ok(tx) = tx.lock() {
            let _ = tx.send(record);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_are_dotted_as_in_ros_2() {
        assert_eq!(logger_name("/asv", "planner"), "asv.planner");
        assert_eq!(
            logger_name("/fleet/asv1/", "sensor_sim"),
            "fleet.asv1.sensor_sim"
        );
        assert_eq!(logger_name("/", "planner"), "planner");
    }
}
