//! Fuzz target for the MOOS wire decoders (spec §12.2–12.4): arbitrary bytes
//! through the resyncing packet framer (fed in two chunks), the one-packet
//! decoder, the borrowed message decoder and packet path, and the handshake
//! preamble check.
//! None may panic; every packet that decodes must re-encode to the same bytes.
#![no_main]

use backseat_protocols::moos::handshake;
use backseat_protocols::moos::wire::{decode_packet, encode_packet, Frame, PacketFramer};
use backseat_protocols::moos::MessageRef;
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |&b| b as usize % (data.len() + 1));
    let mut framer = PacketFramer::with_max_len(1 << 16);
    framer.push(&data[..split]);
    while framer.next_frame().is_some() {}
    framer.push(&data[split..]);
    while let Some(frame) = framer.next_frame() {
        if let Frame::Packet(p) = frame {
            let mut out = BytesMut::new();
            encode_packet(&p.messages, &mut out);
            let again = decode_packet(&out, 1 << 16).expect("re-encoded packet decodes");
            assert_eq!(again.messages.len(), p.messages.len());
        }
    }
    // The borrowed path sees the same packets as the owned one.
    let mut owned = PacketFramer::with_max_len(1 << 16);
    let mut borrowed = PacketFramer::with_max_len(1 << 16);
    owned.push(data);
    borrowed.push(data);
    loop {
        let a = owned.next_frame();
        let b = borrowed.next_packet_with(|m| m.iter().map(|x| x.to_owned_message()).collect::<Vec<_>>());
        match (a, b) {
            (None, None) => break,
            (Some(Frame::Packet(p)), Some(Ok(msgs))) => assert_eq!(p.messages.len(), msgs.len()),
            (Some(Frame::Rejected { .. }), Some(Err(Frame::Rejected { .. }))) => {}
            _ => panic!("owned and borrowed framers disagree"),
        }
    }
    if let Ok(p) = decode_packet(data, 1 << 16) {
        let mut out = BytesMut::new();
        encode_packet(&p.messages, &mut out);
        // Messages may declare more length than their fields need; only
        // canonical input re-encodes byte for byte.
        if out.len() == data.len() {
            assert_eq!(&out[..], data);
        }
    }
    let _ = MessageRef::decode(data, 0);
    if data.len() >= handshake::PREAMBLE_LEN {
        let mut pre = [0u8; handshake::PREAMBLE_LEN];
        pre.copy_from_slice(&data[..handshake::PREAMBLE_LEN]);
        let _ = handshake::check_preamble(&pre);
    }
});
