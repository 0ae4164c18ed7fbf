//! Any bytes given to the bag reader: an error or a report, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(init: {
    // The reader turns the MCAP decoder's panics into damage reports; only a panic that escapes
    // it is a finding (libfuzzer-sys aborts on any panic through its hook otherwise).
    std::panic::set_hook(Box::new(|_| {}));
}, |data: &[u8]| {
    let mut n = 0usize;
    let _ = asv_runtime::bag::read_bytes(data, std::path::Path::new("fuzz.mcap"), |m| {
        n += m.data.len();
    });
});
