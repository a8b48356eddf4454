//! Fuzz target for the DroneCAN reassembler and DSDL decoders (spec §2.1):
//! arbitrary bytes become a stream of frames (id, length, data, time step)
//! pushed into a small reassembler that accepts the ESC types; every completed
//! transfer is decoded as each type. Nothing may panic, and the session count
//! and buffer capacity must stay within the configured bounds after every frame.
#![no_main]

use core::time::Duration;

use backseat_protocols::can::{CanFrame, ExtendedId, StandardId};
use backseat_protocols::dronecan::types::{
    ArmingStatus, ArrayCommand, EscStatus, GetNodeInfoResponse, NodeStatus, RPMCommand,
    RawCommand,
};
use backseat_protocols::dronecan::{DataType, Reassembler, Received, RxConfig};
use libfuzzer_sys::fuzz_target;

const MAX_SESSIONS: usize = 8;
const MAX_PAYLOAD: usize = 400;

fuzz_target!(|data: &[u8]| {
    let mut r = Reassembler::new(RxConfig {
        max_sessions: MAX_SESSIONS,
        max_payload: MAX_PAYLOAD,
        timeout: Duration::from_millis(50),
        local_node: None,
    });
    r.accept::<RawCommand>();
    r.accept::<RPMCommand>();
    r.accept::<EscStatus>();
    r.accept::<NodeStatus>();
    r.accept::<ArmingStatus>();
    r.accept::<ArrayCommand>();
    r.accept::<GetNodeInfoResponse>();
    r.accept_anonymous::<NodeStatus>();
    let mut now = Duration::ZERO;
    let mut rest = data;
    // Each frame: 4 id bytes (top bit: 11-bit id), 1 byte length/time step, data.
    while rest.len() >= 5 {
        let raw = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]);
        let len = usize::from(rest[4] & 0x0F).min(8);
        now += Duration::from_millis(u64::from(rest[4] >> 4) * 4);
        rest = &rest[5..];
        let len = len.min(rest.len());
        let (body, tail) = rest.split_at(len);
        rest = tail;
        let frame = if raw & 0x8000_0000 != 0 {
            CanFrame::new(StandardId::new((raw & 0x7FF) as u16).unwrap(), body).unwrap()
        } else {
            // Bias ids towards the accepted message types so sessions form.
            let raw = if raw & 0x4000_0000 != 0 {
                let ty = [1030u32, 1031, 1034, 341, 1100, 1010][(raw as usize >> 8) % 6];
                (raw & 0x1F00_007F) | (ty << 8)
            } else {
                raw
            };
            CanFrame::new(ExtendedId::masked(raw), body).unwrap()
        };
        if let Received::Transfer(t) = r.push(&frame, now) {
            let p = t.payload;
            let _ = RawCommand::decode(p);
            let _ = RPMCommand::decode(p);
            let _ = EscStatus::decode(p);
            let _ = NodeStatus::decode(p);
            let _ = ArmingStatus::decode(p);
            let _ = ArrayCommand::decode(p);
            let _ = GetNodeInfoResponse::decode(p);
            assert!(p.len() <= MAX_PAYLOAD);
        }
        assert!(r.session_count() <= MAX_SESSIONS);
        assert!(r.buffered_capacity() <= MAX_SESSIONS * MAX_PAYLOAD);
    }
    r.expire(now + Duration::from_secs(1));
    assert_eq!(r.session_count(), 0);
});
