//! Fuzz target for the VESC CAN decoder (spec §2.2): arbitrary id and data
//! (mostly under the STATUS 1–6 command ids) must decode or fail without a
//! panic, and whatever decodes must re-encode to a frame that decodes the same.
#![no_main]

use backseat_protocols::can::{CanFrame, ExtendedId, StandardId};
use backseat_protocols::vesc_can::{decode, VescFrame};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((head, body)) = data.split_first_chunk::<4>() else {
        return;
    };
    let raw = u32::from_le_bytes(*head);
    let body = &body[..body.len().min(8)];
    let frame = if raw & 0x8000_0000 != 0 {
        CanFrame::new(StandardId::new((raw & 0x7FF) as u16).unwrap(), body).unwrap()
    } else if raw & 0x4000_0000 != 0 {
        // A status command id, with the sender's id from the low byte.
        let cmd = [9u32, 14, 15, 16, 27, 28][(raw as usize >> 8) % 6];
        CanFrame::new(ExtendedId::new((cmd << 8) | (raw & 0xFF)).unwrap(), body).unwrap()
    } else {
        CanFrame::new(ExtendedId::masked(raw), body).unwrap()
    };
    if let Ok(v) = decode(&frame) {
        let again = match v {
            VescFrame::Command { target, command } => command.to_frame(target),
            VescFrame::Status { sender, status } => status.to_frame(sender),
        };
        assert_eq!(decode(&again), Ok(v));
    }
});
