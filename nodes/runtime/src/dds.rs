//! The DDS side of a node: one participant per process on the ROS 2 domain and discovery range of
//! the environment, and typed publishers and subscriptions made from the one topic table.

use asv_msgs::RosMessage;
use asv_msgs::topics::{Durability, Qos, Reliability, Topic};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription, qos,
};
use std::net::{IpAddr, Ipv4Addr};

/// The namespace of the node set unless `--ros-args -r __ns:=...` says otherwise.
pub const DEFAULT_NAMESPACE: &str = "/asv";

/// Why DDS could not be set up or used.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    #[error(
        "ROS_DOMAIN_ID `{0}` is not a domain id (an integer 0-232; 0-101 and 215-232 are safe on Linux)"
    )]
    DomainId(String),
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE `{0}` is not supported (expected LOCALHOST, SUBNET or SYSTEM_DEFAULT)"
    )]
    DiscoveryRange(String),
    #[error("cannot create the DDS participant on domain {domain}: {reason}")]
    Participant { domain: u16, reason: String },
    #[error("cannot create node `{node}`: {reason}")]
    Node { node: String, reason: String },
    #[error("bad ROS name `{name}`: {reason}")]
    Name { name: String, reason: String },
    #[error("cannot create {what} on `{topic}`: {reason}")]
    Entity {
        what: &'static str,
        topic: String,
        reason: String,
    },
    #[error("cannot publish on `{topic}`: {reason}")]
    Publish { topic: String, reason: String },
}

/// How far a participant looks for peers (ROS 2's `ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Only processes on this computer: every locator is 127.0.0.1.
    Localhost,
    /// The computer's networks (the ROS 2 default; a vessel network).
    Subnet,
}

impl DiscoveryRange {
    /// Parses the variable's value; unset or empty is ROS 2's default, SUBNET.
    pub fn parse(value: Option<&str>) -> Result<Self, DdsError> {
        match value.map(str::trim) {
            None | Some("") | Some("SUBNET") | Some("SYSTEM_DEFAULT") => Ok(DiscoveryRange::Subnet),
            Some("LOCALHOST") => Ok(DiscoveryRange::Localhost),
            Some(other) => Err(DdsError::DiscoveryRange(other.to_owned())),
        }
    }

    /// The variable's value for this range.
    pub fn name(self) -> &'static str {
        match self {
            DiscoveryRange::Localhost => "LOCALHOST",
            DiscoveryRange::Subnet => "SUBNET",
        }
    }

    /// From `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    pub fn from_env() -> Result<Self, DdsError> {
        Self::parse(
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
        )
    }
}

/// Parses a `ROS_DOMAIN_ID` value; unset or empty is domain 0.
pub fn parse_domain_id(value: Option<&str>) -> Result<u16, DdsError> {
    match value.map(str::trim) {
        None | Some("") => Ok(0),
        Some(text) => match text.parse::<u16>() {
            Ok(id) if id <= 232 => Ok(id),
            _ => Err(DdsError::DomainId(text.to_owned())),
        },
    }
}

/// From `ROS_DOMAIN_ID`.
pub fn domain_id_from_env() -> Result<u16, DdsError> {
    parse_domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

/// A ROS 2 context on the environment's domain, discovery range and security (`ROS_SECURITY_*`,
/// with `enclave` the participant's own enclave). ros2-client's default context would ignore
/// the first two (it always joins domain 0 on every interface), so the participant is built here.
pub fn context_from_env(enclave: &str) -> Result<Context, DdsError> {
    let domain = domain_id_from_env()?;
    let range = DiscoveryRange::from_env()?;
    context(domain, range, enclave)
}

/// A ROS 2 context on `domain` with discovery limited to `range`, secured as the environment
/// says for `enclave` ([`crate::security`]).
pub fn context(domain: u16, range: DiscoveryRange, enclave: &str) -> Result<Context, DdsError> {
    let security =
        crate::security::Settings::from_env(enclave).map_err(|e| DdsError::Participant {
            domain,
            reason: format!("security: {e}"),
        })?;
    secured_context(domain, range, security.as_ref())
}

/// A ROS 2 context on `domain` with discovery limited to `range`, with `security` (None: off).
pub fn secured_context(
    domain: u16,
    range: DiscoveryRange,
    security: Option<&crate::security::Settings>,
) -> Result<Context, DdsError> {
    let mut builder = rustdds::DomainParticipantBuilder::new(domain);
    if range == DiscoveryRange::Localhost {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let secured = security
        .map(crate::security::Settings::resolve)
        .transpose()
        .map_err(|e| DdsError::Participant {
            domain,
            reason: format!("security: {e}"),
        })?
        .flatten();
    if let (Some(dir), Some(s)) = (&secured, security) {
        tracing::info!("security: enclave {} from {}", s.enclave, dir.display());
        builder = builder.builtin_security(
            rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                dir,
                String::new(),
            ),
        );
    }
    let participant = builder.build().map_err(|e| DdsError::Participant {
        domain,
        reason: e.to_string(),
    })?;
    Context::from_domain_participant(participant).map_err(|e| DdsError::Participant {
        domain,
        reason: e.to_string(),
    })
}

/// The ROS 2 QoS profile of a row of the topic table.
pub fn qos_profile(q: Qos) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(match q.reliability {
            Reliability::Reliable => qos::Reliability::Reliable {
                when_full: qos::WhenFull::Wait(std::time::Duration::from_secs(1)),
            },
            Reliability::BestEffort => qos::Reliability::BestEffort,
        })
        .durability(match q.durability {
            Durability::Volatile => qos::Durability::Volatile,
            Durability::TransientLocal => qos::Durability::TransientLocal,
        })
        .history(qos::History::KeepLast {
            depth: q.depth as usize,
        })
}

/// The full name of `topic` under `namespace` (absolute names such as `/clock` stay as they are).
pub fn topic_name(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_owned()
    } else {
        format!("{}/{}", namespace.trim_end_matches('/'), topic)
    }
}

/// The namespace under which the table's relative `topic` has the full name `full` (`/asv` for
/// `/asv/map` and `map`); an absolute topic (`/clock`) matches only itself (namespace: the default).
pub fn namespace_of(full: &str, topic: &str) -> Option<String> {
    if topic.starts_with('/') {
        return (full == topic).then(|| DEFAULT_NAMESPACE.to_owned());
    }
    full.strip_suffix(topic)
        .and_then(|ns| ns.strip_suffix('/'))
        .filter(|ns| ns.starts_with('/') && !ns.ends_with('/'))
        .map(str::to_owned)
}

/// Creates a node `name` under `namespace` with `options`.
pub fn new_node(
    context: &Context,
    namespace: &str,
    name: &str,
    options: NodeOptions,
) -> Result<Node, DdsError> {
    let node_name = NodeName::new(namespace, name).map_err(|e| DdsError::Name {
        name: format!("{namespace}/{name}"),
        reason: format!("{e:?}"),
    })?;
    context
        .new_node(node_name, options)
        .map_err(|e| DdsError::Node {
            node: format!("{namespace}/{name}"),
            reason: format!("{e:?}"),
        })
}

fn ros_topic<M: RosMessage>(
    node: &Node,
    namespace: &str,
    topic: &Topic<M>,
) -> Result<(rustdds::Topic, String), DdsError> {
    let full = topic_name(namespace, topic.name);
    let name = Name::parse(&full).map_err(|e| DdsError::Name {
        name: full.clone(),
        reason: format!("{e:?}"),
    })?;
    let info = M::INFO;
    let t = node
        .create_topic(
            &name,
            MessageTypeName::new(info.package, info.name),
            &qos_profile(topic.qos),
        )
        .map_err(|e| DdsError::Entity {
            what: "a topic",
            topic: full.clone(),
            reason: e.to_string(),
        })?;
    Ok((t, full))
}

/// A publisher of `topic` with the table's QoS.
pub struct Pub<M: RosMessage> {
    inner: Publisher<M>,
    name: String,
}

impl<M: RosMessage> Pub<M> {
    pub fn new(node: &mut Node, namespace: &str, topic: Topic<M>) -> Result<Self, DdsError> {
        Self::offering(node, namespace, topic, None)
    }

    /// Like [`Pub::new`], offering `qos` instead of the table's (more than readers ask: a
    /// stream kept for late joiners).
    pub fn offering(
        node: &mut Node,
        namespace: &str,
        topic: Topic<M>,
        qos: Option<Qos>,
    ) -> Result<Self, DdsError> {
        let (t, name) = ros_topic(node, namespace, &topic)?;
        let inner = node
            .create_publisher(&t, qos.map(qos_profile))
            .map_err(|e| DdsError::Entity {
                what: "a publisher",
                topic: name.clone(),
                reason: e.to_string(),
            })?;
        Ok(Pub { inner, name })
    }

    /// Publishes `message`; a reliable topic waits up to 1 s for room in the send window.
    pub fn publish(&self, message: M) -> Result<(), DdsError> {
        self.inner.publish(message).map_err(|e| DdsError::Publish {
            topic: self.name.clone(),
            reason: e.to_string(),
        })
    }

    /// Matched subscriptions right now.
    pub fn subscription_count(&self, node: &Node) -> usize {
        self.inner.get_subscription_count(node)
    }

    pub fn name(&self) -> &str {
        &self.name
    }
}

/// A subscription of `topic` with the table's QoS.
pub struct Sub<M: RosMessage> {
    inner: Subscription<M>,
    name: String,
    /// What this reader refused ([`crate::refused`]).
    refused: std::sync::Arc<crate::refused::Counts>,
}

impl<M: RosMessage> Sub<M> {
    pub fn new(node: &mut Node, namespace: &str, topic: Topic<M>) -> Result<Self, DdsError> {
        Self::asking(node, namespace, topic, None)
    }

    /// Like [`Sub::new`], keeping up to `depth` unread samples instead of the table's depth (a
    /// monitor that must see every map, not only the latest).
    pub fn keeping(
        node: &mut Node,
        namespace: &str,
        topic: Topic<M>,
        depth: Option<u32>,
    ) -> Result<Self, DdsError> {
        let qos = depth.map(|d| Qos {
            depth: d,
            ..topic.qos
        });
        Self::asking(node, namespace, topic, qos)
    }

    /// Like [`Sub::new`], asking `qos` instead of the table's.
    pub fn asking(
        node: &mut Node,
        namespace: &str,
        topic: Topic<M>,
        qos: Option<Qos>,
    ) -> Result<Self, DdsError> {
        let (t, name) = ros_topic(node, namespace, &topic)?;
        let inner = node
            .create_subscription(&t, qos.map(qos_profile))
            .map_err(|e| DdsError::Entity {
                what: "a subscription",
                topic: name.clone(),
                reason: e.to_string(),
            })?;
        let refused = crate::refused::Counts::register(&name);
        Ok(Sub {
            inner,
            name,
            refused,
        })
    }

    /// Matched publishers right now.
    pub fn publisher_count(&self, node: &Node) -> usize {
        self.inner.get_publisher_count(node)
    }

    /// Waits until a publisher has matched (true), or `limit` has passed (false).
    pub async fn wait_for_publisher(&self, node: &Node, limit: std::time::Duration) -> bool {
        tokio::time::timeout(limit, self.inner.wait_for_publisher(node))
            .await
            .is_ok()
    }

    /// The next sample with what DDS says of it; a sample that cannot be decoded is counted,
    /// logged (naming the topic, with the count so far) and skipped.
    async fn next_with_info(&self) -> (M, ros2_client::MessageInfo) {
        loop {
            match self.inner.async_take().await {
                Ok(taken) => return taken,
                Err(e) => self.undecodable(&e),
            }
        }
    }

    fn undecodable(&self, e: &impl std::fmt::Debug) {
        let count = self.refused.undecodable();
        tracing::warn!(topic = %self.name, count, "dropped an undecodable sample: {e:?}");
    }

    /// Counts a message of this topic that decoded but cannot be used (a map that does not fit
    /// the run's grid) and logs `why` ("ignored a map: ..."), naming the topic and the count so
    /// far.
    pub fn refuse(&self, why: impl std::fmt::Display) {
        let count = self.refused.unusable();
        tracing::warn!(topic = %self.name, count, "{why}");
    }

    /// The next sample (see `Sub::next_with_info` for one that cannot be decoded).
    pub async fn next(&self) -> M {
        self.next_with_info().await.0
    }

    /// The next sample with its writer's GUID, for readers that tell writers apart.
    pub async fn next_with_writer(&self) -> (M, [u8; 16]) {
        let (message, info) = self.next_with_info().await;
        (message, info.publisher_gid().to_bytes16())
    }

    /// The next sample with its publisher's source timestamp [ns since the epoch] (0 if the
    /// publisher sent none), for recorders.
    pub async fn next_stamped(&self) -> (M, u64) {
        let (message, info) = self.next_with_info().await;
        let sent = info
            .source_timestamp()
            .map_or(0, |t| u64::try_from(t.to_nanos()).unwrap_or(0));
        (message, sent)
    }

    /// A sample if one is waiting.
    pub fn try_next(&self) -> Option<M> {
        loop {
            match self.inner.take() {
                Ok(Some((message, _))) => return Some(message),
                Ok(None) => return None,
                Err(e) => self.undecodable(&e),
            }
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn environment_values_follow_ros2() {
        assert_eq!(parse_domain_id(None).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("42")).unwrap(), 42);
        for bad in ["-1", "233", "seven", "4.5"] {
            let err = parse_domain_id(Some(bad)).unwrap_err().to_string();
            assert!(err.contains(bad) && err.contains("ROS_DOMAIN_ID"), "{err}");
        }
        assert_eq!(DiscoveryRange::parse(None).unwrap(), DiscoveryRange::Subnet);
        assert_eq!(
            DiscoveryRange::parse(Some("LOCALHOST")).unwrap(),
            DiscoveryRange::Localhost
        );
        let err = DiscoveryRange::parse(Some("localhostt"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("localhostt"), "{err}");
    }

    #[test]
    fn full_names_give_their_namespace() {
        assert_eq!(namespace_of("/asv/map", "map").as_deref(), Some("/asv"));
        assert_eq!(
            namespace_of("/boat/2/map", "map").as_deref(),
            Some("/boat/2")
        );
        assert_eq!(namespace_of("/asv/map_info", "map"), None);
        assert_eq!(namespace_of("/asv/xmap", "map"), None);
        assert_eq!(namespace_of("map", "map"), None);
        assert_eq!(namespace_of("/clock", "/clock").as_deref(), Some("/asv"));
        assert_eq!(namespace_of("/asv/clock", "/clock"), None);
    }

    #[test]
    fn names_go_under_the_namespace() {
        assert_eq!(topic_name("/asv", "map"), "/asv/map");
        assert_eq!(topic_name("/asv/", "map"), "/asv/map");
        assert_eq!(topic_name("/asv", "/clock"), "/clock");
    }
}
