//! What a process refused of its input on one topic: counted by each reader (`asv_runtime`'s
//! `refused`), said by every node as it stops and written in a launch's summary.

use serde::{Deserialize, Serialize};

/// What a process refused on one topic.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RefusedInputs {
    /// Samples that did not decode as the topic's type.
    pub undecodable: u64,
    /// Messages that decoded but could not be used (a map that does not fit the run's grid).
    pub unusable: u64,
}
