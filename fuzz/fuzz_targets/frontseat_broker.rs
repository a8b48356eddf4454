//! Fuzz target for the BlueBoat broker v2 frame (platforms spec §1d): arbitrary datagrams
//! must decode or fail without panicking; a frame that decodes re-encodes to bytes that
//! decode to a frame whose encoding is the same (stable).
#![no_main]

use backseat_protocols::frontseat::broker::Frame;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(f) = Frame::decode(data) {
        let once = f.to_bytes();
        let again = Frame::decode(&once).expect("an encoded frame decodes");
        assert_eq!(again.to_bytes(), once, "encoding is not stable");
    }
});
