//! Fuzz target for pShare datagrams and host records (spec §12.9.6, §12.10.1):
//! arbitrary bytes through the datagram decoder and, as text, the host-record parser.
//! Neither may panic; a datagram that decodes re-encodes to the same bytes, and a
//! record that parses re-parses from its written form.
#![no_main]

use backseat_protocols::pshare::{decode_datagram, encode_datagram, HostRecord};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = decode_datagram(data) {
        if let Ok(again) = encode_datagram(&m) {
            assert_eq!(&again[..], data);
        }
    }
    if let Ok(s) = std::str::from_utf8(data) {
        if let Some(r) = HostRecord::parse(s) {
            assert!(HostRecord::parse(&r.to_spec()).is_some());
        }
    }
});
