//! The DDS side of an operator's command (`asv launch`, `record`, `replay`, `topic`, `param`): a
//! participant that stays on this computer unless told otherwise, and client nodes without
//! rosout or parameter services of their own.

use crate::dds::{self, DdsError, DiscoveryRange};
use ros2_client::{Context, Node, NodeOptions};

/// The discovery range of a command and of the nodes it starts: the environment's
/// `ROS_AUTOMATIC_DISCOVERY_RANGE` if set, else LOCALHOST (this computer only; ROS 2's own
/// default, SUBNET, would reach the networks around, which a single-computer run must not).
pub fn discovery_range() -> Result<DiscoveryRange, DdsError> {
    match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE") {
        Ok(v) if !v.trim().is_empty() => DiscoveryRange::parse(Some(&v)),
        _ => Ok(DiscoveryRange::Localhost),
    }
}

/// The ROS 2 context of a command: `ROS_DOMAIN_ID`, [`discovery_range`], and with
/// `ROS_SECURITY_ENABLE` the operator's enclave (`/asv/operator`, or
/// `ROS_SECURITY_ENCLAVE_OVERRIDE`).
pub fn context() -> Result<Context, DdsError> {
    dds::context(
        dds::domain_id_from_env()?,
        discovery_range()?,
        &crate::security::operator_enclave(dds::DEFAULT_NAMESPACE),
    )
}

/// A node of a command: no rosout, no parameter services of its own.
pub fn node(context: &Context, namespace: &str, name: &str) -> Result<Node, DdsError> {
    dds::new_node(
        context,
        namespace,
        name,
        NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false),
    )
}

/// The async runtime of a command that speaks DDS (two workers, as the nodes have).
pub fn runtime() -> std::io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
}
