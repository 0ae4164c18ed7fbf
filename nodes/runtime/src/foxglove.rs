//! The live view: a Foxglove WebSocket server (the Foxglove SDK's) that serves the topics of a
//! run, so the Foxglove app connects to a mission without a ROS install. Each topic is a channel
//! of CDR messages with its `ros2msg` schema (the text a bag holds), so Foxglove decodes them as
//! it decodes a ROS 2 bag; a launch's recorder feeds it what it records. A latched topic (transient local: the ground truth, the latest map)
//! is latched here too: a client that subscribes late gets its last messages at once. Bound to
//! 127.0.0.1 unless asked otherwise.

use asv_msgs::topics::{self, Durability, Qos, Topic, TopicVisitor};
use asv_msgs::{RosMessage, TypeInfo};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, ChannelId, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

/// The address the live view listens on unless told otherwise (Foxglove's default port).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Why the live view could not start or serve a topic.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("cannot serve the Foxglove live view on {addr}: {reason}")]
    Bind { addr: SocketAddr, reason: String },
    #[error("cannot add {topic} to the Foxglove live view: {reason}")]
    Channel { topic: String, reason: String },
}

/// One served topic: its channel and, for a latched topic, its last messages.
pub struct Served {
    channel: Arc<RawChannel>,
    keep: usize,
    latest: Mutex<VecDeque<(u64, Vec<u8>)>>,
}

impl Served {
    /// Sends `cdr` (a whole CDR message, encapsulation header included) to every subscribed
    /// client, stamped `log_ns` (wall time, ns since the epoch), and keeps it if latched.
    pub fn send(&self, cdr: &[u8], log_ns: u64) {
        if self.keep > 0
            && let Ok(mut latest) = self.latest.lock()
        {
            if latest.len() == self.keep {
                latest.pop_front();
            }
            latest.push_back((log_ns, cdr.to_vec()));
        }
        self.channel
            .log_with_meta(cdr, PartialMetadata::with_log_time(log_ns));
    }
}

type ByChannel = Arc<Mutex<HashMap<ChannelId, Arc<Served>>>>;

/// Hands a client that subscribes a latched topic what it missed.
struct Latch(ByChannel);

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let served = self
            .0
            .lock()
            .ok()
            .and_then(|m| m.get(&channel.id()).cloned());
        let Some(served) = served else { return };
        let Ok(latest) = served.latest.lock() else {
            return;
        };
        for (log_ns, cdr) in latest.iter() {
            served.channel.log_with_meta_to_sink(
                cdr,
                PartialMetadata::with_log_time(*log_ns),
                client.sink_id(),
            );
        }
    }
}

/// A running live view and its topics, by full name.
pub struct LiveView {
    /// The SDK's own context of channels and sinks (not a DDS context).
    context: Arc<foxglove::Context>,
    topics: BTreeMap<String, Arc<Served>>,
    by_channel: ByChannel,
    addr: SocketAddr,
    _server: foxglove::WebSocketServerHandle,
}

impl LiveView {
    /// Starts the server on `addr` (on the current tokio runtime).
    pub async fn start(addr: SocketAddr) -> Result<LiveView, ViewError> {
        let context = foxglove::Context::new();
        let by_channel = ByChannel::default();
        let server = WebSocketServer::new()
            .name("asv")
            .bind(addr.ip().to_string(), addr.port())
            .context(&context)
            .listener(Arc::new(Latch(by_channel.clone())))
            .start()
            .await
            .map_err(|e| ViewError::Bind {
                addr,
                reason: e.to_string(),
            })?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(LiveView {
            context,
            topics: BTreeMap::new(),
            by_channel,
            addr,
            _server: server,
        })
    }

    /// Where it listens (the port the system chose, when asked for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves `topic` (a full name) carrying `info`'s messages with the table's `qos` (which says
    /// whether it is latched), once.
    pub fn add(
        &mut self,
        topic: &str,
        info: &TypeInfo,
        qos: Qos,
    ) -> Result<Arc<Served>, ViewError> {
        if let Some(s) = self.topics.get(topic) {
            return Ok(s.clone());
        }
        let channel = ChannelBuilder::new(topic)
            .context(&self.context)
            .message_encoding("cdr")
            .schema(Schema::new(
                info.ros_name(),
                "ros2msg",
                info.schema_text().into_bytes(),
            ))
            .build_raw()
            .map_err(|e| ViewError::Channel {
                topic: topic.to_owned(),
                reason: e.to_string(),
            })?;
        let keep = match qos.durability {
            Durability::TransientLocal => qos.depth as usize,
            Durability::Volatile => 0,
        };
        let served = Arc::new(Served {
            channel: channel.clone(),
            keep,
            latest: Mutex::new(VecDeque::new()),
        });
        if let Ok(mut m) = self.by_channel.lock() {
            m.insert(channel.id(), served.clone());
        }
        self.topics.insert(topic.to_owned(), served.clone());
        Ok(served)
    }

    /// The served topic `topic` (a full name), if it is served.
    pub fn topic(&self, topic: &str) -> Option<&Arc<Served>> {
        self.topics.get(topic)
    }

    /// Serves the topic of the table whose full name is `full_name` (under whatever namespace):
    /// `false` when the table has no such topic.
    pub fn add_table_topic(&mut self, full_name: &str) -> Result<bool, ViewError> {
        struct Find<'a> {
            full_name: &'a str,
            found: Option<(&'static TypeInfo, Qos)>,
        }
        impl TopicVisitor for Find<'_> {
            fn visit<M: RosMessage>(&mut self, topic: Topic<M>) {
                if self.found.is_none()
                    && crate::dds::namespace_of(self.full_name, topic.name).is_some()
                {
                    self.found = Some((M::INFO, topic.qos));
                }
            }
        }
        let mut f = Find {
            full_name,
            found: None,
        };
        topics::visit_all(&mut f);
        match f.found {
            Some((info, qos)) => self.add(full_name, info, qos).map(|_| true),
            None => Ok(false),
        }
    }
}
