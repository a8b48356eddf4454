//! Fuzz target for the gpsd JSON client codec (platforms spec §3, gpsd): arbitrary bytes
//! through `GpsdDecoder` in two chunks with a line limit taken from the input. Nothing may
//! panic; the counters add up; every report that decodes re-encodes to a line that
//! decodes to the same report.
#![no_main]

use backseat_protocols::gpsd::{GpsdDecoder, GpsdItem};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(2));
    let split = head.first().map_or(0, |&b| b as usize % (rest.len() + 1));
    let max_line = 64 + head.get(1).map_or(4096, |&b| usize::from(b) * 16);
    let mut d = GpsdDecoder::new(max_line);
    for part in [&rest[..split], &rest[split..]] {
        d.push(part);
        while let Some(item) = d.next_item() {
            if let GpsdItem::Report(r) = item {
                let line = r.to_line();
                let mut again = GpsdDecoder::new(line.len() + 64);
                again.push(line.as_bytes());
                match again.next_item() {
                    Some(GpsdItem::Report(back)) => assert_eq!(back, r, "{line}"),
                    other => panic!("{r:?} encoded as {line:?} decodes as {other:?}"),
                }
            }
        }
    }
    let st = d.stats();
    assert_eq!(st.rejected, st.malformed + st.overlong);
});
