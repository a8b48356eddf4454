//! `uavcan.equipment.safety.ArmingStatus` (spec §2.1 table): some ESCs will not
//! spin until the bus says the system is armed.
//!
//! ```text
//!  ArmingStatus  msg 1100  uint8 status   DISARMED 0, FULLY_ARMED 255
//! ```

use crate::dronecan::dsdl::{BitReader, BitWriter, DataType, DsdlError};
use crate::dronecan::id::TransferKind;

/// `uavcan.equipment.safety.ArmingStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ArmingStatus {
    /// 0 disarmed, 255 fully armed (values between are vendor-defined).
    pub status: u8,
}

impl ArmingStatus {
    /// Disarmed.
    pub const DISARMED: ArmingStatus = ArmingStatus { status: 0 };
    /// Fully armed.
    pub const FULLY_ARMED: ArmingStatus = ArmingStatus { status: 255 };
}

impl DataType for ArmingStatus {
    const NAME: &'static str = "uavcan.equipment.safety.ArmingStatus";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 1100;
    const SIGNATURE: u64 = 0x8700_F375_556A_8003;
    const MAX_BYTES: usize = 1;

    fn encode_bits(&self, w: &mut BitWriter<'_>, _tao: bool) -> Result<(), DsdlError> {
        w.write_unsigned(u64::from(self.status), 8)
    }

    fn decode_bits(r: &mut BitReader<'_>, _tao: bool) -> Result<Self, DsdlError> {
        Ok(ArmingStatus {
            status: r.read_unsigned(8, "status")? as u8,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_round_trips() {
        for status in 0..=255u8 {
            let mut buf = [0u8; 1];
            assert_eq!(ArmingStatus { status }.encode(&mut buf).unwrap(), 1);
            assert_eq!(buf[0], status);
            assert_eq!(ArmingStatus::decode(&buf).unwrap().status, status);
        }
        assert!(ArmingStatus::decode(&[]).is_err());
    }
}
