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
    done: tokio::task::JoinHandle<Result<Vec<TopicCount>, Stopped>>,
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

/// A recording that stopped before its end (a full disk): why, and what the bag lacks.
#[derive(Debug, thiserror::Error)]
#[error("{cause}{}", self.lost_text())]
pub struct Stopped {
    pub cause: BagError,
    /// Seconds of the recording, from its first sample, that the bag holds (in chunks that
    /// were completed before the failure; `asv bag recover` reads them back).
    pub kept_s: f64,
    /// Samples that are not in the bag, per topic: those of the chunk that could not be written
    /// and every one that arrived after it.
    pub lost: BTreeMap<String, u64>,
}

impl Stopped {
    /// What the bag lacks, said after the cause (nothing when nothing is known to be lost).
    fn lost_text(&self) -> String {
        if self.lost.is_empty() {
            return String::new();
        }
        let total: u64 = self.lost.values().sum();
        let per_topic: Vec<String> = self.lost.iter().map(|(t, n)| format!("{t} {n}")).collect();
        format!(
            "; the bag holds the first {:.1} s of the recording; lost after that: {total} samples ({})",
            self.kept_s,
            per_topic.join(", ")
        )
    }
}

/// The recorder's count of what its bag holds for sure and what it would lose now.
#[derive(Default)]
struct Tally {
    first_ns: Option<u64>,
    /// Log time of the last sample in a completed chunk.
    kept_ns: Option<u64>,
    /// The samples of the chunk in progress, per channel, and the last one's log time.
    open: BTreeMap<u16, u64>,
    open_last_ns: Option<u64>,
}

impl Tally {
    fn written(&mut self, s: &Sample) {
        self.first_ns.get_or_insert(s.log_ns);
        *self.open.entry(s.channel).or_default() += 1;
        self.open_last_ns = self.open_last_ns.max(Some(s.log_ns));
    }

    fn closed(&mut self) {
        self.open.clear();
        self.kept_ns = self.kept_ns.max(self.open_last_ns.take());
    }

    /// The recording stopped by `cause`, and `after` (per channel) arrived after it: the
    /// chunk in progress is lost with them. `topics` names the channels.
    fn stopped(
        self,
        cause: BagError,
        after: BTreeMap<u16, u64>,
        topics: &BTreeMap<u16, String>,
    ) -> Stopped {
        let mut lost = BTreeMap::new();
        for (c, n) in self.open.into_iter().chain(after) {
            let topic = topics.get(&c).map_or("?", String::as_str);
            *lost.entry(topic.to_owned()).or_default() += n;
        }
        let kept_s = match (self.first_ns, self.kept_ns) {
            (Some(first), Some(kept)) => kept.saturating_sub(first) as f64 * 1e-9,
            _ => 0.0,
        };
        Stopped {
            cause,
            kept_s,
            lost,
        }
    }
}

/// Takes every sample that arrives until the recorder is stopped, counting them per channel.
async fn drain(
    rx: &mut mpsc::UnboundedReceiver<Sample>,
    stop_rx: &mut oneshot::Receiver<()>,
) -> BTreeMap<u16, u64> {
    let mut taken = BTreeMap::new();
    loop {
        tokio::select! {
            s = rx.recv() => match s {
                Some(s) => *taken.entry(s.channel).or_default() += 1,
                None => break,
            },
            _ = &mut *stop_rx => break,
        }
    }
    while let Ok(s) = rx.try_recv() {
        *taken.entry(s.channel).or_default() += 1;
    }
    taken
}

/// Writes samples until the subscriptions end or `stop` comes, closing a chunk every
/// [`CHUNK_PERIOD`], then completes the bag; after a failure, counts what it could not keep.
async fn record_loop(
    mut bag: BagWriter,
    mut rx: mpsc::UnboundedReceiver<Sample>,
    mut stop_rx: oneshot::Receiver<()>,
) -> Result<Vec<TopicCount>, Stopped> {
    // Every channel is there before the first sample (the recorder subscribes them first).
    let topics = bag.channel_topics();
    let mut tick = tokio::time::interval(CHUNK_PERIOD);
    let mut tally = Tally::default();
    let mut stopped = false;
    let mut failed = None;
    while !stopped && failed.is_none() {
        let step = tokio::select! {
            s = rx.recv() => match s {
                Some(s) => {
                    tally.written(&s);
                    bag.write(s.channel, s.log_ns, s.publish_ns, &s.data)
                }
                None => break,
            },
            _ = tick.tick() => {
                if tally.open.is_empty() {
                    Ok(())
                } else {
                    bag.close_chunk().map(|()| tally.closed())
                }
            }
            _ = &mut stop_rx => {
                stopped = true;
                // What has arrived until now goes in too.
                let mut r = Ok(());
                while r.is_ok() {
                    let Ok(s) = rx.try_recv() else { break };
                    tally.written(&s);
                    r = bag.write(s.channel, s.log_ns, s.publish_ns, &s.data);
                }
                r
            }
        };
        failed = step.err();
    }
    if let Some(cause) = failed {
        let after = if stopped {
            BTreeMap::new()
        } else {
            drain(&mut rx, &mut stop_rx).await
        };
        return Err(tally.stopped(cause, after, &topics));
    }
    bag.finish()
        .map_err(|cause| tally.stopped(cause, BTreeMap::new(), &topics))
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
    pub async fn finish(mut self, grace: Duration) -> Result<Vec<TopicCount>, Stopped> {
        tokio::time::sleep(grace).await;
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        match self.done.await {
            Ok(r) => r,
            Err(e) => Err(Stopped {
                cause: BagError::Mcap {
                    path: self.path.display().to_string(),
                    reason: format!("the recorder task failed: {e}"),
                },
                kept_s: 0.0,
                lost: BTreeMap::new(),
            }),
        }
    }
}
