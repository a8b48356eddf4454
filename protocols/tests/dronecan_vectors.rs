//! The DroneCAN test vectors of spec §2.1 ("Test vectors", produced by
//! pydronecan 1.0.27 from source node 10 at priority 20), reproduced byte for
//! byte through the public API in both directions: our encoder must emit these
//! exact frames, and our reassembler and decoder must get the values back.

use core::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::types::{EscStatus, RawCommand};
use backseat_protocols::dronecan::{
    encode_message, DataType, NodeId, Priority, Reassembler, Received, TransferId,
};

fn frames_of<T: DataType>(msg: &T, tid: u8) -> Vec<CanFrame> {
    let mut buf = vec![0u8; T::MAX_BYTES];
    encode_message(
        msg,
        Priority::DEFAULT,
        NodeId::new(10).unwrap(),
        TransferId::new(tid).unwrap(),
        &mut buf,
    )
    .unwrap()
    .collect()
}

fn decode_all<T: DataType>(frames: &[CanFrame]) -> Vec<T> {
    let mut r = Reassembler::default();
    r.accept::<T>();
    let mut out = Vec::new();
    for f in frames {
        match r.push(f, Duration::ZERO) {
            Received::Transfer(t) => out.push(t.decode::<T>().unwrap()),
            Received::Pending => {}
            Received::Dropped(why) => panic!("frame {f} dropped: {why}"),
        }
    }
    out
}

fn check(frames: &[CanFrame], id: u32, data: &[&[u8]]) {
    assert_eq!(frames.len(), data.len(), "frame count");
    for (f, want) in frames.iter().zip(data) {
        assert!(f.is_extended());
        assert_eq!(f.id().as_raw(), id, "id of {f}");
        assert_eq!(f.data(), *want, "data of {f}");
    }
}

#[test]
fn raw_command_single_frame() {
    let cmd = RawCommand::new(&[0, 4096, -2000, 8191]).unwrap();
    let frames = frames_of(&cmd, 0);
    check(
        &frames,
        0x1404_060A,
        &[&[0x00, 0x00, 0x01, 0x03, 0x0e, 0x3f, 0xdf, 0xc0]],
    );
    assert_eq!(decode_all::<RawCommand>(&frames), vec![cmd]);
}

#[test]
fn raw_command_two_frames() {
    let cmd = RawCommand::new(&[100, 200, 300, 400, 500, 600]).unwrap();
    let frames = frames_of(&cmd, 1);
    check(
        &frames,
        0x1404_060A,
        &[
            &[0x22, 0x07, 0x64, 0x03, 0x20, 0x02, 0xc0, 0x81],
            &[0x64, 0x01, 0xf4, 0x05, 0x60, 0x20, 0x61],
        ],
    );
    // The CRC, little-endian in the first two bytes.
    assert_eq!(u16::from_le_bytes([0x22, 0x07]), 0x0722);
    assert_eq!(decode_all::<RawCommand>(&frames), vec![cmd]);
}

#[test]
fn esc_status_three_frames() {
    let status = EscStatus {
        error_count: 1,
        voltage: 16.0,
        current: 2.5,
        temperature: 300.0,
        rpm: 1200,
        power_rating_pct: 50,
        esc_index: 3,
    };
    let frames = frames_of(&status, 0);
    check(
        &frames,
        0x1404_0A0A,
        &[
            &[0xa2, 0x62, 0x01, 0x00, 0x00, 0x00, 0x00, 0x80],
            &[0x4c, 0x00, 0x41, 0xb0, 0x5c, 0xb0, 0x04, 0x20],
            &[0x19, 0x0c, 0x40],
        ],
    );
    assert_eq!(decode_all::<EscStatus>(&frames), vec![status]);
}
