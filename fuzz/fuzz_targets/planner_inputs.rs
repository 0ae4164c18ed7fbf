//! Any bytes on a topic that planner reads (the first byte picks the topic), through the CDR
//! decoder and the node's own checks: a refusal or a value, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| asv_fuzz::node_inputs::planner(data));
