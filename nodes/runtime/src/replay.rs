//! A bag's messages back onto DDS with their recorded timing (what `ros2 bag play` does): a
//! publisher per recorded topic that the topic table knows, under the namespace it was recorded
//! in, and a player that keeps the recorded gaps (scaled by a rate).

use crate::bag::BagMessage;
use crate::dds::{DdsError, Pub};
use asv_msgs::RosMessage;
use asv_msgs::topics::{Topic, TopicVisitor, visit_all};
use ros2_client::Node;
use std::collections::BTreeMap;
use std::future::Future;
use std::time::Duration;

/// Why a recorded message could not go out.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("a recorded {type_name} on {topic} does not decode: {reason}")]
    Decode {
        topic: String,
        type_name: String,
        reason: String,
    },
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error("the playback rate must be a positive number, got {0}")]
    Rate(f64),
}

type Publish = Box<dyn Fn(&[u8]) -> Result<(), ReplayError> + Send>;

/// Makes the publisher of one recorded topic, if the topic table knows it.
struct MakePublisher<'a> {
    node: &'a mut Node,
    full_name: &'a str,
    found: Option<Result<Publish, DdsError>>,
}

impl TopicVisitor for MakePublisher<'_> {
    fn visit<M: RosMessage>(&mut self, topic: Topic<M>) {
        if self.found.is_some() {
            return;
        }
        let Some(ns) = crate::dds::namespace_of(self.full_name, topic.name) else {
            return;
        };
        let name = self.full_name.to_owned();
        self.found = Some(Pub::new(self.node, &ns, topic).map(|p| -> Publish {
            Box::new(move |data: &[u8]| {
                let m = M::from_cdr(data).map_err(|e| ReplayError::Decode {
                    topic: name.clone(),
                    type_name: M::INFO.ros_name(),
                    reason: e.to_string(),
                })?;
                Ok(p.publish(m)?)
            })
        }));
    }
}

/// The publishers of a replay, one per recorded topic of the stack, and the live view that also
/// gets each message, if there is one.
pub struct Player {
    publishers: BTreeMap<String, Publish>,
    view: Option<crate::foxglove::LiveView>,
}

/// How a playback ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Played {
    pub sent: u64,
    /// The signal that stopped it early, if one did.
    pub interrupted: Option<&'static str>,
}

impl Player {
    /// Publishers on `node` for the `topics` (full names) that the topic table knows; the names
    /// it does not know come back second, not replayed.
    pub fn new<'a>(
        node: &mut Node,
        topics: impl IntoIterator<Item = &'a str>,
    ) -> Result<(Player, Vec<String>), DdsError> {
        let mut publishers = BTreeMap::new();
        let mut unknown = Vec::new();
        for name in topics {
            let mut v = MakePublisher {
                node,
                full_name: name,
                found: None,
            };
            visit_all(&mut v);
            match v.found {
                Some(p) => {
                    publishers.insert(name.to_owned(), p?);
                }
                None => unknown.push(name.to_owned()),
            }
        }
        Ok((
            Player {
                publishers,
                view: None,
            },
            unknown,
        ))
    }

    /// Also sends every message played to `view` (on the topics it serves).
    pub fn with_view(mut self, view: crate::foxglove::LiveView) -> Player {
        self.view = Some(view);
        self
    }

    /// Publishes `messages` once, in order, each at its recorded time after the first divided by
    /// `rate`; `stop` (a signal, say) ends it early with its name.
    pub async fn play<S: Future<Output = &'static str>>(
        &self,
        messages: &[BagMessage],
        rate: f64,
        stop: &mut std::pin::Pin<&mut S>,
    ) -> Result<Played, ReplayError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(ReplayError::Rate(rate));
        }
        let t0 = messages.first().map_or(0, |m| m.log_ns);
        let start = tokio::time::Instant::now();
        let mut sent = 0u64;
        for m in messages {
            let at =
                start + Duration::from_secs_f64(m.log_ns.saturating_sub(t0) as f64 * 1e-9 / rate);
            tokio::select! {
                () = tokio::time::sleep_until(at) => {}
                s = stop.as_mut() => return Ok(Played { sent, interrupted: Some(s) }),
            }
            if let Some(p) = self.publishers.get(&m.topic) {
                p(&m.data)?;
                sent += 1;
            }
            if let Some(served) = self.view.as_ref().and_then(|v| v.topic(&m.topic)) {
                served.send(&m.data, crate::record::now_ns());
            }
        }
        Ok(Played {
            sent,
            interrupted: None,
        })
    }
}
