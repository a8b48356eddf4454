//! `uavcan.equipment.esc`: the ESC commands and status (spec §2.1 table).
//!
//! ```text
//!  RawCommand   msg 1030  int14[<=20] cmd          -8192..8191, index = ESC index
//!  RPMCommand   msg 1031  int18[<=20] rpm
//!  Status       msg 1034  uint32  error_count
//!                         float16 voltage          V
//!                         float16 current          A (negative when regenerating)
//!                         float16 temperature      K
//!                         int18   rpm
//!                         uint7   power_rating_pct 0..127 %
//!                         uint5   esc_index
//!                         = 110 bits, 14 bytes: always a multi-frame transfer
//! ```
//! Both command arrays are the payload's only field, so they go without a
//! length prefix (tail array optimisation): RawCommand with 4 ESCs is 56 bits,
//! exactly 7 bytes, one frame.

use arrayvec::ArrayVec;

use crate::dronecan::dsdl::{read_array, write_array, BitReader, BitWriter, DataType, DsdlError};
use crate::dronecan::id::TransferKind;

/// The most ESCs a command addresses.
pub const MAX_ESCS: usize = 20;

/// `uavcan.equipment.esc.RawCommand`: one raw setpoint per ESC index.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RawCommand {
    /// Setpoints in `-8192..=8191` (saturated on encoding); negative means
    /// reverse if the ESC allows it.
    pub cmd: ArrayVec<i16, MAX_ESCS>,
}

impl RawCommand {
    /// Lowest setpoint.
    pub const MIN: i16 = -8192;
    /// Highest setpoint (full throttle).
    pub const MAX: i16 = 8191;

    /// A command from a slice; `None` if it has more than 20 values.
    pub fn new(cmd: &[i16]) -> Option<RawCommand> {
        Some(RawCommand {
            cmd: ArrayVec::try_from(cmd).ok()?,
        })
    }
}

impl DataType for RawCommand {
    const NAME: &'static str = "uavcan.equipment.esc.RawCommand";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 1030;
    const SIGNATURE: u64 = 0x217F_5C87_D7EC_951D;
    const MAX_BYTES: usize = (MAX_ESCS * 14).div_ceil(8);

    fn encode_bits(&self, w: &mut BitWriter<'_>, tao: bool) -> Result<(), DsdlError> {
        write_array(w, &self.cmd, MAX_ESCS, 14, tao, |w, &v, _| {
            w.write_signed(i64::from(v), 14)
        })
    }

    fn decode_bits(r: &mut BitReader<'_>, tao: bool) -> Result<Self, DsdlError> {
        let mut cmd = ArrayVec::new();
        read_array(r, MAX_ESCS, 14, tao, "cmd", |r, _| {
            // int14 always fits in i16; read_array stops at MAX_ESCS items.
            cmd.push(r.read_signed(14, "cmd")? as i16);
            Ok(())
        })?;
        Ok(RawCommand { cmd })
    }
}

/// `uavcan.equipment.esc.RPMCommand`: one RPM setpoint per ESC index.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RPMCommand {
    /// Setpoints in `-131072..=131071` (saturated on encoding).
    pub rpm: ArrayVec<i32, MAX_ESCS>,
}

impl RPMCommand {
    /// A command from a slice; `None` if it has more than 20 values.
    pub fn new(rpm: &[i32]) -> Option<RPMCommand> {
        Some(RPMCommand {
            rpm: ArrayVec::try_from(rpm).ok()?,
        })
    }
}

impl DataType for RPMCommand {
    const NAME: &'static str = "uavcan.equipment.esc.RPMCommand";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 1031;
    const SIGNATURE: u64 = 0xCE0F_9F62_1CF7_E70B;
    const MAX_BYTES: usize = (MAX_ESCS * 18).div_ceil(8);

    fn encode_bits(&self, w: &mut BitWriter<'_>, tao: bool) -> Result<(), DsdlError> {
        write_array(w, &self.rpm, MAX_ESCS, 18, tao, |w, &v, _| {
            w.write_signed(i64::from(v), 18)
        })
    }

    fn decode_bits(r: &mut BitReader<'_>, tao: bool) -> Result<Self, DsdlError> {
        let mut rpm = ArrayVec::new();
        read_array(r, MAX_ESCS, 18, tao, "rpm", |r, _| {
            rpm.push(r.read_signed(18, "rpm")? as i32);
            Ok(())
        })?;
        Ok(RPMCommand { rpm })
    }
}

/// `uavcan.equipment.esc.Status`: what one ESC reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status {
    /// Errors since the motor started.
    pub error_count: u32,
    /// Supply voltage, V (float16 on the wire).
    pub voltage: f32,
    /// Current, A (float16; negative when regenerating).
    pub current: f32,
    /// Temperature, K (float16).
    pub temperature: f32,
    /// Speed, RPM, `-131072..=131071`.
    pub rpm: i32,
    /// Instant demand, % of maximum power, `0..=127`.
    pub power_rating_pct: u8,
    /// Which ESC (index into RawCommand's array), `0..=31`.
    pub esc_index: u8,
}

impl DataType for Status {
    const NAME: &'static str = "uavcan.equipment.esc.Status";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 1034;
    const SIGNATURE: u64 = 0xA9AF_28AE_A2FB_B254;
    const MAX_BYTES: usize = 14;

    fn encode_bits(&self, w: &mut BitWriter<'_>, _tao: bool) -> Result<(), DsdlError> {
        w.write_unsigned(u64::from(self.error_count), 32)?;
        w.write_f16(self.voltage)?;
        w.write_f16(self.current)?;
        w.write_f16(self.temperature)?;
        w.write_signed(i64::from(self.rpm), 18)?;
        w.write_unsigned(u64::from(self.power_rating_pct), 7)?;
        w.write_unsigned(u64::from(self.esc_index), 5)
    }

    fn decode_bits(r: &mut BitReader<'_>, _tao: bool) -> Result<Self, DsdlError> {
        Ok(Status {
            error_count: r.read_unsigned(32, "error_count")? as u32,
            voltage: r.read_f16("voltage")?,
            current: r.read_f16("current")?,
            temperature: r.read_f16("temperature")?,
            rpm: r.read_signed(18, "rpm")? as i32,
            power_rating_pct: r.read_unsigned(7, "power_rating_pct")? as u8,
            esc_index: r.read_unsigned(5, "esc_index")? as u8,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dronecan::dsdl::f32_from_f16_bits;
    use proptest::prelude::*;

    #[test]
    fn raw_command_four_escs_is_seven_bytes() {
        let c = RawCommand::new(&[0, 4096, -2000, 8191]).unwrap();
        let mut buf = [0u8; RawCommand::MAX_BYTES];
        let n = c.encode(&mut buf).unwrap();
        assert_eq!(&buf[..n], &[0x00, 0x00, 0x01, 0x03, 0x0E, 0x3F, 0xDF]);
        assert_eq!(RawCommand::decode(&buf[..n]).unwrap(), c);
    }

    #[test]
    fn raw_command_limits() {
        assert!(RawCommand::new(&[0; 21]).is_none());
        let c = RawCommand::new(&[i16::MAX, i16::MIN]).unwrap();
        let mut buf = [0u8; RawCommand::MAX_BYTES];
        let n = c.encode(&mut buf).unwrap();
        assert_eq!(
            RawCommand::decode(&buf[..n]).unwrap().cmd.as_slice(),
            &[8191, -8192]
        );
        // 8..13 bits left over is not padding and not a whole int14.
        assert!(matches!(
            RawCommand::decode(&[0, 0, 0]),
            Err(DsdlError::Truncated { .. })
        ));
        assert_eq!(RawCommand::decode(&[]).unwrap().cmd.len(), 0);
        // 21 values' worth of bytes overflows the bound.
        assert!(matches!(
            RawCommand::decode(&[0; 37]),
            Err(DsdlError::ArrayTooLong { .. })
        ));
    }

    #[test]
    fn status_layout() {
        let s = Status {
            error_count: 1,
            voltage: 16.0,
            current: 2.5,
            temperature: 300.0,
            rpm: 1200,
            power_rating_pct: 50,
            esc_index: 3,
        };
        let mut buf = [0u8; Status::MAX_BYTES];
        let n = s.encode(&mut buf).unwrap();
        // The spec vector's payload (frames without CRC and tails).
        assert_eq!(
            &buf[..n],
            &[0x01, 0x00, 0x00, 0x00, 0x00, 0x4C, 0x00, 0x41, 0xB0, 0x5C, 0xB0, 0x04, 0x19, 0x0C]
        );
        assert_eq!(Status::decode(&buf[..n]).unwrap(), s);
        assert!(Status::decode(&buf[..13]).is_err());
    }

    fn f16_value() -> impl Strategy<Value = f32> {
        any::<u16>()
            .prop_map(f32_from_f16_bits)
            .prop_filter("not NaN", |f| !f.is_nan())
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(1030),
            ..ProptestConfig::default()
        })]
        #[test]
        fn raw_command_round_trip(cmd in proptest::collection::vec(-8192i16..=8191, 0..=20)) {
            let c = RawCommand::new(&cmd).unwrap();
            let mut buf = [0u8; RawCommand::MAX_BYTES];
            let n = c.encode(&mut buf).unwrap();
            prop_assert_eq!(n, (cmd.len() * 14).div_ceil(8));
            prop_assert_eq!(RawCommand::decode(&buf[..n]).unwrap(), c);
        }

        #[test]
        fn rpm_command_round_trip(rpm in proptest::collection::vec(-131072i32..=131071, 0..=20)) {
            let c = RPMCommand::new(&rpm).unwrap();
            let mut buf = [0u8; RPMCommand::MAX_BYTES];
            let n = c.encode(&mut buf).unwrap();
            prop_assert_eq!(RPMCommand::decode(&buf[..n]).unwrap(), c);
        }

        #[test]
        fn status_round_trip(
            error_count in any::<u32>(), voltage in f16_value(), current in f16_value(),
            temperature in f16_value(), rpm in -131072i32..=131071, power in 0u8..=127, idx in 0u8..=31,
        ) {
            let s = Status { error_count, voltage, current, temperature, rpm, power_rating_pct: power, esc_index: idx };
            let mut buf = [0u8; Status::MAX_BYTES];
            let n = s.encode(&mut buf).unwrap();
            prop_assert_eq!(n, 14);
            let back = Status::decode(&buf[..n]).unwrap();
            // Compare bit patterns so that -0.0 and 0.0 are told apart.
            prop_assert_eq!(back.voltage.to_bits(), s.voltage.to_bits());
            prop_assert_eq!(back, s);
        }

        #[test]
        fn decoders_never_panic(payload in proptest::collection::vec(any::<u8>(), 0..64)) {
            let _ = RawCommand::decode(&payload);
            let _ = RPMCommand::decode(&payload);
            let _ = Status::decode(&payload);
        }
    }
}
