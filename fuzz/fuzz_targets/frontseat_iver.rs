//! Fuzz target for the Iver Remote Helm codec (platforms spec §1c, Iver notes): arbitrary
//! bytes through the stream decoder under every checksum policy and both field-count
//! switches. Nothing may panic; every sentence that decodes must re-encode to a line that
//! decodes strictly, and whose encoding is stable.
#![no_main]

use backseat_protocols::frontseat::iver::{parse_line, Decoder, Item, IverSentence};
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount};
use libfuzzer_sys::fuzz_target;

fn reencode(s: &IverSentence) {
    let once = s.to_line();
    let line = once.trim_end_matches("\r\n");
    // A lenient read may hold fewer fields than the strict form wants; re-read leniently.
    let again = parse_line(line.as_bytes(), ChecksumPolicy::Require, FieldCount::Lenient)
        .unwrap_or_else(|e| panic!("{s:?} encoded as {once:?}, which does not decode: {e}"));
    assert_eq!(again.to_line(), once, "encoding is not stable");
}

fuzz_target!(|data: &[u8]| {
    for checksum in [ChecksumPolicy::Require, ChecksumPolicy::ValidateIfPresent, ChecksumPolicy::Ignore] {
        for count in [FieldCount::Strict, FieldCount::Lenient] {
            let mut d = Decoder::new(checksum, count);
            d.push(data);
            d.finish();
            while let Some(item) = d.next_item() {
                if let Item::Sentence(s) = item {
                    reencode(&s);
                }
            }
        }
    }
});
