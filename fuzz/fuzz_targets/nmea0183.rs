//! Fuzz target for the NMEA 0183 codec (platforms spec §3): arbitrary bytes
//! through the stream decoder under every checksum policy and field-count
//! switch (fed in two chunks, with a line limit taken from the input), and
//! through the one-line parser. Nothing may panic; every sentence that
//! decodes must re-encode to a sentence that decodes under the strictest
//! settings and re-encodes to the same bytes (encoding is stable).
#![no_main]

use backseat_protocols::nmea0183::{
    parse_line, ChecksumPolicy, Config, Decoder, FieldCount, Item, Sentence,
};
use libfuzzer_sys::fuzz_target;

fn check_reencode(s: &Sentence<'_>) {
    let once = s.to_line();
    let line = once.trim_end_matches("\r\n");
    let again = parse_line(line.as_bytes(), &Config::default())
        .unwrap_or_else(|e| panic!("{s:?} encoded as {once:?}, which does not decode: {e}"));
    assert_eq!(again.to_line(), once, "encoding is not stable");
}

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(2));
    let split = head.first().map_or(0, |&b| b as usize % (rest.len() + 1));
    let max_line = 8 + head.get(1).map_or(248, |&b| b as usize);
    for checksum in [ChecksumPolicy::Require, ChecksumPolicy::ValidateIfPresent, ChecksumPolicy::Ignore] {
        for field_count in [FieldCount::Strict, FieldCount::Lenient] {
            let config = Config { checksum, field_count, max_line };
            let mut d = Decoder::new(config);
            for part in [&rest[..split], &rest[split..]] {
                d.push(part);
                while let Some(item) = d.next_item() {
                    match item {
                        Item::Sentence(s) => check_reencode(&s),
                        Item::Rejected { raw, .. } => assert!(raw.len() <= max_line + 1),
                    }
                }
            }
            d.finish();
            while let Some(item) = d.next_item() {
                if let Item::Sentence(s) = item {
                    check_reencode(&s);
                }
            }
            let st = d.stats();
            assert_eq!(st.rejected, st.checksum_errors + st.malformed + st.overlong + st.interrupted);
            if let Ok(s) = parse_line(rest, &config) {
                check_reencode(&s);
            }
        }
    }
});
