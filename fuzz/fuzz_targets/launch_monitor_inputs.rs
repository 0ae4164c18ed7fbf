//! Any run of samples on the topics `asv launch`'s monitor reads (each framed by a byte that picks
//! the topic and two bytes of length), through the CDR decoders into one monitor: a refusal, an
//! error of the launch or a value, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| asv_fuzz::node_inputs::launch_monitor(data));
