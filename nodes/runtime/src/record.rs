//! The recorder: subscribes every topic of the table under a namespace, like `ros2 bag record`,
//! and writes what arrives to a bag. A chunk is closed every second, so a recorder killed without
//! warning loses at most the last second; [`Recorder::finish`] completes the file. A live view
//! ([`crate::foxglove::LiveView`]) given to it is served the same samples as they arrive.

use crate::bag::{BagError, BagWriter, TopicCount};
use crate::dds::{DdsError, Sub, topic_name};
use asv_msgs::RosMessage;
use asv_msgs::topics::{self, Durability, Qos, Topic, TopicVisitor};
use ros2_client::Node;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;
use tokio::sync::{mpsc, oneshot};

/// Longest time a message waits in memory before its chunk is written out.
pub const CHUNK_PERIOD: Duration = Duration::from_secs(1);

/// Samples each recording subscription keeps: for a stream (readings, odometry and clock at
/// 50 Hz, logs), 20 s of the fastest; for a latched state topic (maps, grids, the track: each
/// sample supersedes the last, and they are the large ones, 160 kB a map), a few seconds' worth.
/// The recorder takes each sample as it comes; the depth matters only if it falls behind. But
/// the participant's topic cache keeps this many samples of a topic even after they are taken
/// (rustdds 0.15; at least 64), so the depth is also the recorder's memory: with 100,000 for every
/// topic, a 3,000-cell mission's launcher grew past 1.2 GB (`tests/soak.sh`, BENCHMARKS.md).
const STREAM_DEPTH: u32 = 1000;
const STATE_DEPTH: u32 = 64;

/// The recording depth of a topic of QoS `qos`.
fn recording_depth(qos: Qos) -> u32 {
    match qos.durability {
        Durability::TransientLocal => STATE_DEPTH,
        Durability::Volatile => STREAM_DEPTH,
    }
}

struct Sample {
    channel: u16,
    log_ns: u64,
    publish_ns: u64,
    data: Vec<u8>,
}

/// Wall time [ns since the epoch].
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// A recording in progress.
pub struct Recorder {
    stop: Option<oneshot::Sender<()>>,
    done: tokio::task::JoinHandle<Result<Vec<TopicCount>, BagError>>,
    pub path: std::path::PathBuf,
}

/// Why recording could not start.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error(transparent)]
    View(#[from] crate::foxglove::ViewError),
}

struct Subscribe<'a> {
    node: &'a mut Node,
    namespace: &'a str,
    bag: &'a mut BagWriter,
    view: Option<&'a mut crate::foxglove::LiveView>,
    tx: mpsc::UnboundedSender<Sample>,
    error: Option<RecordError>,
}

impl TopicVisitor for Subscribe<'_> {
    fn visit<M: RosMessage>(&mut self, topic: Topic<M>) {
        if self.error.is_some() {
            return;
        }
        let name = topic_name(self.namespace, topic.name);
        let channel = match self.bag.add_topic(&name, M::INFO, topic.qos) {
            Ok(c) => c,
            Err(e) => {
                self.error = Some(e.into());
                return;
            }
        };
        let served = match self.view.as_mut().map(|v| v.add(&name, M::INFO, topic.qos)) {
            None => None,
            Some(Ok(s)) => Some(s),
            Some(Err(e)) => {
                self.error = Some(e.into());
                return;
            }
        };
        let sub = match Sub::keeping(
            self.node,
            self.namespace,
            topic,
            Some(recording_depth(topic.qos)),
        ) {
            Ok(s) => s,
            Err(e) => {
                self.error = Some(e.into());
                return;
            }
        };
        let tx = self.tx.clone();
        tokio::spawn(async move {
            loop {
                let (message, publish_ns) = sub.next_stamped().await;
                let log_ns = now_ns();
                match message.to_cdr() {
                    Ok(data) => {
                        if let Some(s) = &served {
                            s.send(&data, log_ns);
                        }
                        let sample = Sample {
                            channel,
                            log_ns,
                            publish_ns: if publish_ns == 0 { log_ns } else { publish_ns },
                            data,
                        };
                        if tx.send(sample).is_err() {
                            return;
                        }
                    }
                    Err(e) => tracing::error!("cannot encode a sample of {}: {e}", sub.name()),
                }
            }
        });
    }
}

/// Writes samples until the subscriptions end or `stop` comes, closing a chunk every
/// [`CHUNK_PERIOD`], then completes the bag.
async fn record_loop(
    mut bag: BagWriter,
    mut rx: mpsc::UnboundedReceiver<Sample>,
    mut stop_rx: oneshot::Receiver<()>,
) -> Result<Vec<TopicCount>, BagError> {
    let mut tick = tokio::time::interval(CHUNK_PERIOD);
    let mut dirty = false;
    loop {
        tokio::select! {
            s = rx.recv() => match s {
                Some(s) => {
                    bag.write(s.channel, s.log_ns, s.publish_ns, &s.data)?;
                    dirty = true;
                }
                None => break,
            },
            _ = tick.tick() => {
                if std::mem::take(&mut dirty) {
                    bag.close_chunk()?;
                }
            }
            _ = &mut stop_rx => break,
        }
    }
    // What has arrived until now goes in too.
    while let Ok(s) = rx.try_recv() {
        bag.write(s.channel, s.log_ns, s.publish_ns, &s.data)?;
    }
    bag.finish()
}

impl Recorder {
    /// Starts recording every topic under `namespace` into the bag directory `dir`, with
    /// `metadata` (name -> entries) written as metadata records first; and serving each sample
    /// to `view`, if given.
    pub fn start(
        node: &mut Node,
        namespace: &str,
        dir: &Path,
        metadata: BTreeMap<String, BTreeMap<String, String>>,
        view: Option<&mut crate::foxglove::LiveView>,
    ) -> Result<Recorder, RecordError> {
        let mut bag = BagWriter::create(dir)?;
        for (name, entries) in metadata {
            bag.metadata(&name, entries)?;
        }
        let (tx, rx) = mpsc::unbounded_channel::<Sample>();
        let mut visitor = Subscribe {
            node,
            namespace,
            bag: &mut bag,
            view,
            tx,
            error: None,
        };
        topics::visit_all(&mut visitor);
        if let Some(e) = visitor.error {
            return Err(e);
        }
        let path = bag.path().to_path_buf();
        let (stop_tx, stop_rx) = oneshot::channel::<()>();
        let failed_path = path.clone();
        let done = tokio::spawn(async move {
            let r = record_loop(bag, rx, stop_rx).await;
            if let Err(e) = &r {
                // Said at once: the mission goes on, the recording does not.
                tracing::error!("the recording into {} stopped: {e}", failed_path.display());
            }
            r
        });
        Ok(Recorder {
            stop: Some(stop_tx),
            done,
            path,
        })
    }

    /// Stops after `grace` (for samples still in flight) and completes the bag; returns the
    /// message count per topic.
    pub async fn finish(mut self, grace: Duration) -> Result<Vec<TopicCount>, BagError> {
        tokio::time::sleep(grace).await;
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        match self.done.await {
            Ok(r) => r,
            Err(e) => Err(BagError::Mcap {
                path: self.path.display().to_string(),
                reason: format!("the recorder task failed: {e}"),
            }),
        }
    }
}
