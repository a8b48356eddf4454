//! Fuzz target for the SPI-style front-seat codec (Heron `CP`/`PY`, Bluefin `BF`/`BP`;
//! platforms spec §1a, §1b): arbitrary bytes through the stream decoder under both talker
//! pairs, every checksum policy and both field-count switches, fed in two chunks. Nothing
//! may panic; every SPI sentence that decodes must re-encode to a line that decodes
//! strictly, and re-encoding that gives the same bytes.
#![no_main]

use backseat_protocols::frontseat::spi::{parse_line, Config, Decoder, Item, Parsed, Style};
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount};
use libfuzzer_sys::fuzz_target;

fn reencode(p: &Parsed<'_>, c: &Config) {
    let mut once = Vec::new();
    match p {
        Parsed::Vehicle(v) => v.encode(&c.talkers, Style::default(), &mut once),
        Parsed::Payload(v) => v.encode(&c.talkers, &mut once),
        Parsed::Nmea(_) => return,
    }
    let strict = Config { checksum: ChecksumPolicy::Require, field_count: FieldCount::Strict, ..*c };
    let line = once.strip_suffix(b"\r\n").unwrap_or(&once);
    let again = parse_line(line, &strict)
        .unwrap_or_else(|e| panic!("{p:?} encoded as {:?}, which does not decode: {e}", String::from_utf8_lossy(&once)));
    let mut twice = Vec::new();
    match &again {
        Parsed::Vehicle(v) => v.encode(&c.talkers, Style::default(), &mut twice),
        Parsed::Payload(v) => v.encode(&c.talkers, &mut twice),
        Parsed::Nmea(_) => panic!("an SPI sentence re-read as plain NMEA"),
    }
    assert_eq!(once, twice, "encoding is not stable");
}

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| b as usize % (data.len() + 1));
    for base in [Config::heron(), Config::bluefin()] {
        for checksum in [ChecksumPolicy::Require, ChecksumPolicy::ValidateIfPresent, ChecksumPolicy::Ignore] {
            for field_count in [FieldCount::Strict, FieldCount::Lenient] {
                let c = Config { checksum, field_count, ..base };
                let mut d = Decoder::new(c);
                for part in [&data[..split], &data[split..]] {
                    d.push(part);
                    while let Some(item) = d.next_item() {
                        if let Item::Parsed(p) = item {
                            reencode(&p, &c);
                        }
                    }
                }
                d.finish();
                while let Some(item) = d.next_item() {
                    if let Item::Parsed(p) = item {
                        reencode(&p, &c);
                    }
                }
            }
        }
    }
});
