//! Fuzz target for the MAVLink glue (platforms spec §4, `protocols::mavlink`): arbitrary
//! bytes as a datagram through the crate's framing and our decoding, and (because random
//! bytes rarely carry a valid CRC) the same bytes as the payload of each message id the
//! back seat reads, parsed by the dialect as the reader would after a good CRC. Every
//! message goes through [`NavMapper`]; nothing may panic, no reading may carry a
//! non-finite value where the type has no "unknown", and every decoded frame re-encodes
//! to a frame that decodes to the same bytes again.
#![no_main]

use backseat_protocols::mavlink::{
    decode_datagram, decode_raw, encode, ids, raw_bytes, read_velocity_target, Frame, MavMessage,
    MavlinkVersion, NavMapper,
};
use backseat_protocols::msg::Reading;
use libfuzzer_sys::fuzz_target;

fn check(m: &mut NavMapper, msg: &MavMessage) {
    for r in m.readings(msg) {
        match r {
            Reading::Fix(f) if f.quality.is_fix() => {
                assert!(f.lat_deg.is_finite() && f.lon_deg.is_finite(), "{f:?}")
            }
            Reading::CourseSpeed(c) => assert!(c.sog_mps.is_finite(), "{c:?}"),
            Reading::Heading(h) => assert!((0.0..360.0).contains(&h.heading_deg), "{h:?}"),
            Reading::Attitude(a) => assert!(a.roll_deg.is_finite() && a.pitch_deg.is_finite()),
            Reading::Battery(b) => assert!(b.voltage_v.is_finite()),
            _ => {}
        }
    }
    if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) = msg {
        if let Some((h, s)) = read_velocity_target(t) {
            assert!((0.0..360.0).contains(&h) && s.is_finite() && s >= 0.0);
        }
    }
}

fn reencode(f: &Frame) {
    let Ok(raw) = encode(f.version, f.header, &f.msg) else {
        return;
    };
    let again = decode_raw(&raw).expect("a frame we encoded decodes");
    let raw2 = encode(again.version, again.header, &again.msg).expect("encodes again");
    assert_eq!(raw_bytes(&raw), raw_bytes(&raw2), "encoding is not stable");
}

const READ: [u32; 13] = [
    ids::HEARTBEAT,
    ids::SYS_STATUS,
    ids::SYSTEM_TIME,
    ids::GPS_RAW_INT,
    ids::ATTITUDE,
    ids::GLOBAL_POSITION_INT,
    ids::VFR_HUD,
    ids::COMMAND_LONG,
    ids::COMMAND_ACK,
    ids::SET_POSITION_TARGET_LOCAL_NED,
    ids::BATTERY_STATUS,
    ids::EKF_STATUS_REPORT,
    ids::STATUSTEXT,
];

fuzz_target!(|data: &[u8]| {
    let mut m = NavMapper::new();
    let d = decode_datagram(data);
    for f in &d.frames {
        check(&mut m, &f.msg);
        reencode(f);
    }
    for id in READ {
        for v in [MavlinkVersion::V1, MavlinkVersion::V2] {
            if let Ok(msg) = <MavMessage as mavlink::Message>::parse(v, id, data) {
                check(&mut m, &msg);
            }
        }
    }
});
