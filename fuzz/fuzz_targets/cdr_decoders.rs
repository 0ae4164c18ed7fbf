//! Any bytes given to the CDR decoder of any message type (the first byte picks the type): an
//! error or a message, never a panic; a decoded message encodes again, stably.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = asv_msgs::roundtrip_any(data) {
        panic!("{e}");
    }
});
