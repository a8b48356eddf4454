//! The DroneCAN transfer CRC (spec §2.1 "Multi-frame").
//!
//! CRC-16-CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor;
//! the `crc` crate calls it CRC-16/IBM-3740) over the data type's 64-bit
//! signature, little-endian, then the transfer payload. It protects
//! multi-frame transfers only; the sender puts it little-endian in front of
//! the payload in the first frame.
//!
//! Because the algorithm has no final xor and no reflection, the register after
//! the 8 signature bytes is itself a CRC value: [`signature_crc`] computes it
//! once per data type (at compile time for the types in [`super::types`]) and
//! [`transfer_crc`] continues from it over each payload.

use crc::{Crc, CRC_16_IBM_3740};

const CCITT_FALSE: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// The CRC register after the data type signature (pydronecan's `base_crc`).
pub const fn signature_crc(signature: u64) -> u16 {
    CCITT_FALSE.checksum(&signature.to_le_bytes())
}

/// The transfer CRC of `payload`, continuing from a [`signature_crc`].
pub fn transfer_crc(signature_crc: u16, payload: &[u8]) -> u16 {
    let mut d = CCITT_FALSE.digest_with_initial(signature_crc);
    d.update(payload);
    d.finalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value() {
        // The catalogue check value of CRC-16-CCITT-FALSE.
        assert_eq!(CCITT_FALSE.checksum(b"123456789"), 0x29B1);
        // Continuing from the initial register is the same as one pass.
        assert_eq!(transfer_crc(0xFFFF, b"123456789"), 0x29B1);
    }

    #[test]
    fn signature_crcs_match_pydronecan() {
        // `base_crc` of pydronecan 1.0.27 for these types.
        assert_eq!(signature_crc(0x217F5C87D7EC951D), 0xE4B8); // esc.RawCommand
        assert_eq!(signature_crc(0xA9AF28AEA2FBB254), 0x1591); // esc.Status
        assert_eq!(signature_crc(0x0F0868D0C1A7C6F1), 0xBE5F); // protocol.NodeStatus
        assert_eq!(signature_crc(0xEE468A8121C46A9E), 0xD9A7); // protocol.GetNodeInfo
    }

    #[test]
    fn split_payload_is_the_same() {
        let base = signature_crc(0x217F5C87D7EC951D);
        let payload = [
            0x64, 0x03, 0x20, 0x02, 0xC0, 0x64, 0x01, 0xF4, 0x05, 0x60, 0x20,
        ];
        let whole = transfer_crc(base, &payload);
        let half = transfer_crc(transfer_crc(base, &payload[..4]), &payload[4..]);
        assert_eq!(whole, half);
        // The spec's six-value RawCommand vector carries CRC 0x0722.
        assert_eq!(whole, 0x0722);
    }
}
