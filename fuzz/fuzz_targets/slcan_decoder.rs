//! Fuzz target for the SLCAN line decoders (spec §2.5): arbitrary bytes,
//! split at a point the first byte chooses, through both the host-side
//! (response) and the adapter-side (command) decoder. Nothing may panic, the
//! buffers stay within `MAX_LINE` after draining, and every item that decodes
//! re-encodes to bytes that decode to the same item.
#![no_main]

use backseat_protocols::slcan::{CommandDecoder, Item, ResponseDecoder, MAX_LINE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| usize::from(b) % (data.len() + 1));
    let mut responses = ResponseDecoder::new();
    let mut commands = CommandDecoder::new();
    for piece in [&data[..split], &data[split..]] {
        responses.push(piece);
        commands.push(piece);
        while let Some(item) = responses.next_item() {
            if let Item::Ok(r) = item {
                let mut bytes = Vec::new();
                r.encode(&mut bytes);
                let mut again = ResponseDecoder::new();
                again.push(&bytes);
                assert_eq!(again.next_item(), Some(Item::Ok(r)));
            }
        }
        while let Some(item) = commands.next_item() {
            if let Item::Ok(c) = item {
                let mut bytes = Vec::new();
                c.encode(&mut bytes);
                let mut again = CommandDecoder::new();
                again.push(&bytes);
                assert_eq!(again.next_item(), Some(Item::Ok(c)));
            }
        }
        assert!(responses.buffered() <= MAX_LINE);
        assert!(commands.buffered() <= MAX_LINE);
    }
});
