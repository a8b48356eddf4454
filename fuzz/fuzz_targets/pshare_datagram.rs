//! Fuzz target for pShare datagrams and host records (spec §12.9.6, §12.10.1), and the
//! pShare directives and routes a remote community's text can reach (spec §12.9.1–§12.9.4:
//! a `PSHARE_CMD` the node broker writes carries a route from a `TRY_SHORE_HOST`):
//! arbitrary bytes through the datagram decoder and, as text, the host-record parser, the
//! directive and route parsers and the wildcard renaming.
//! Neither may panic; a datagram that decodes re-encodes to a canonical form that decodes
//! and re-encodes to the same bytes (the decoder, like libMOOS, accepts slack bytes inside
//! a message's declared length, which the encoder does not write), and a record that
//! parses re-parses from its written form.
#![no_main]

use backseat::fleet::share::{
    is_wildcard, parse_input, parse_output_long, parse_output_short, wildcard_dest,
    wildcard_patterns, Route,
};
use backseat_protocols::pshare::{decode_datagram, encode_datagram, HostRecord};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = decode_datagram(data) {
        if let Ok(canonical) = encode_datagram(&m) {
            let m2 = decode_datagram(&canonical).expect("a re-encoded datagram decodes");
            let again = encode_datagram(&m2).expect("and encodes again");
            assert_eq!(again, canonical);
        }
    }
    if let Ok(s) = std::str::from_utf8(data) {
        if let Some(r) = HostRecord::parse(s) {
            assert!(HostRecord::parse(&r.to_spec()).is_some());
        }
        // A route that parses is written back as the same route.
        if let Ok(r) = Route::parse(s) {
            assert_eq!(Route::parse(&r.to_string()).ok(), Some(r));
        }
        let _ = parse_input(s);
        let _ = parse_output_short(s);
        if let Ok(o) = parse_output_long(s) {
            if is_wildcard(&o.src) {
                let (var_pat, _) = wildcard_patterns(&o.src);
                let _ = wildcard_dest(var_pat, &o.dest, s);
            }
        }
    }
});
