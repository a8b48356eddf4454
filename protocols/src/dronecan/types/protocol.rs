//! `uavcan.protocol`: NodeStatus and the GetNodeInfo service (spec §2.1 table).
//!
//! ```text
//!  NodeStatus        msg 341   uint32 uptime_sec
//!                              uint2  health      OK 0, WARNING 1, ERROR 2, CRITICAL 3
//!                              uint3  mode        OPERATIONAL 0, INITIALIZATION 1,
//!                                                 MAINTENANCE 2, SOFTWARE_UPDATE 3, OFFLINE 7
//!                              uint3  sub_mode
//!                              uint16 vendor_specific_status_code      = 7 bytes
//!  GetNodeInfo       svc 1     request: empty
//!                              response: NodeStatus status
//!                                        SoftwareVersion software_version
//!                                        HardwareVersion hardware_version
//!                                        uint8[<=80] name  (last field: no length)
//!  SoftwareVersion             uint8 major, uint8 minor, uint8 optional_field_flags,
//!                              uint32 vcs_commit, uint64 image_crc      = 15 bytes
//!  HardwareVersion             uint8 major, uint8 minor, uint8[16] unique_id,
//!                              uint8[<=255] certificate_of_authenticity
//!                              (not last: 8-bit length prefix)
//! ```
//! Every node broadcasts NodeStatus at least once a second; one silent for 3 s
//! is offline.

use arrayvec::ArrayVec;

use crate::dronecan::dsdl::{read_array, write_array, BitReader, BitWriter, DataType, DsdlError};
use crate::dronecan::id::TransferKind;

/// NodeStatus `health`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Health {
    /// Functioning properly.
    #[default]
    Ok,
    /// A parameter is out of range or a minor failure happened.
    Warning,
    /// A major failure.
    Error,
    /// A fatal malfunction.
    Critical,
}

impl Health {
    /// The health with wire code `c` (its low 2 bits).
    pub fn from_code(c: u8) -> Health {
        match c & 3 {
            0 => Health::Ok,
            1 => Health::Warning,
            2 => Health::Error,
            _ => Health::Critical,
        }
    }

    /// The wire code, 0..=3.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// NodeStatus `mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Mode {
    /// Normal operation.
    #[default]
    Operational,
    /// Starting up.
    Initialization,
    /// Calibration, bootloader, and the like.
    Maintenance,
    /// Loading new firmware.
    SoftwareUpdate,
    /// No longer available.
    Offline,
    /// A reserved code (4, 5 or 6); a larger value saturates to 7 on encoding.
    Reserved(u8),
}

impl Mode {
    /// The mode with wire code `c` (its low 3 bits).
    pub fn from_code(c: u8) -> Mode {
        match c & 7 {
            0 => Mode::Operational,
            1 => Mode::Initialization,
            2 => Mode::Maintenance,
            3 => Mode::SoftwareUpdate,
            7 => Mode::Offline,
            r => Mode::Reserved(r),
        }
    }

    /// The wire code (a `Reserved` value above 7 saturates on encoding).
    pub fn code(self) -> u8 {
        match self {
            Mode::Operational => 0,
            Mode::Initialization => 1,
            Mode::Maintenance => 2,
            Mode::SoftwareUpdate => 3,
            Mode::Offline => 7,
            Mode::Reserved(r) => r,
        }
    }
}

/// `uavcan.protocol.NodeStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct NodeStatus {
    /// Seconds since the node started.
    pub uptime_sec: u32,
    /// Overall health.
    pub health: Health,
    /// Operating mode.
    pub mode: Mode,
    /// Vendor-defined sub-mode, `0..=7`.
    pub sub_mode: u8,
    /// Vendor-defined status code.
    pub vendor_specific_status_code: u16,
}

impl NodeStatus {
    /// Longest a node may go between broadcasts.
    pub const MAX_BROADCASTING_PERIOD_MS: u16 = 1000;
    /// Silence after which a node counts as offline.
    pub const OFFLINE_TIMEOUT_MS: u16 = 3000;
}

impl DataType for NodeStatus {
    const NAME: &'static str = "uavcan.protocol.NodeStatus";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 341;
    const SIGNATURE: u64 = 0x0F08_68D0_C1A7_C6F1;
    const MAX_BYTES: usize = 7;

    fn encode_bits(&self, w: &mut BitWriter<'_>, _tao: bool) -> Result<(), DsdlError> {
        w.write_unsigned(u64::from(self.uptime_sec), 32)?;
        w.write_unsigned(u64::from(self.health.code()), 2)?;
        w.write_unsigned(u64::from(self.mode.code()), 3)?;
        w.write_unsigned(u64::from(self.sub_mode), 3)?;
        w.write_unsigned(u64::from(self.vendor_specific_status_code), 16)
    }

    fn decode_bits(r: &mut BitReader<'_>, _tao: bool) -> Result<Self, DsdlError> {
        Ok(NodeStatus {
            uptime_sec: r.read_unsigned(32, "uptime_sec")? as u32,
            health: Health::from_code(r.read_unsigned(2, "health")? as u8),
            mode: Mode::from_code(r.read_unsigned(3, "mode")? as u8),
            sub_mode: r.read_unsigned(3, "sub_mode")? as u8,
            vendor_specific_status_code: r.read_unsigned(16, "vendor_specific_status_code")? as u16,
        })
    }
}

/// `uavcan.protocol.SoftwareVersion` (nested in GetNodeInfo).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SoftwareVersion {
    /// Major version.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// Which optional fields are set ([`Self::FLAG_VCS_COMMIT`], [`Self::FLAG_IMAGE_CRC`]).
    pub optional_field_flags: u8,
    /// Version-control commit id, when flagged.
    pub vcs_commit: u32,
    /// CRC-64-WE of the firmware image, when flagged.
    pub image_crc: u64,
}

impl SoftwareVersion {
    /// `vcs_commit` is set.
    pub const FLAG_VCS_COMMIT: u8 = 1;
    /// `image_crc` is set.
    pub const FLAG_IMAGE_CRC: u8 = 2;

    fn encode_bits(&self, w: &mut BitWriter<'_>) -> Result<(), DsdlError> {
        w.write_unsigned(u64::from(self.major), 8)?;
        w.write_unsigned(u64::from(self.minor), 8)?;
        w.write_unsigned(u64::from(self.optional_field_flags), 8)?;
        w.write_unsigned(u64::from(self.vcs_commit), 32)?;
        w.write_unsigned(self.image_crc, 64)
    }

    fn decode_bits(r: &mut BitReader<'_>) -> Result<Self, DsdlError> {
        Ok(SoftwareVersion {
            major: r.read_unsigned(8, "software_version.major")? as u8,
            minor: r.read_unsigned(8, "software_version.minor")? as u8,
            optional_field_flags: r.read_unsigned(8, "software_version.optional_field_flags")?
                as u8,
            vcs_commit: r.read_unsigned(32, "software_version.vcs_commit")? as u32,
            image_crc: r.read_unsigned(64, "software_version.image_crc")?,
        })
    }
}

/// Bound of HardwareVersion's certificate.
pub const MAX_CERTIFICATE: usize = 255;
/// Bound of GetNodeInfo's name.
pub const MAX_NAME: usize = 80;

/// `uavcan.protocol.HardwareVersion` (nested in GetNodeInfo).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct HardwareVersion {
    /// Major version.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// 128-bit unique id (all zero if unknown).
    pub unique_id: [u8; 16],
    /// Certificate of authenticity, up to 255 bytes.
    pub certificate_of_authenticity: ArrayVec<u8, MAX_CERTIFICATE>,
}

impl HardwareVersion {
    fn encode_bits(&self, w: &mut BitWriter<'_>) -> Result<(), DsdlError> {
        w.write_unsigned(u64::from(self.major), 8)?;
        w.write_unsigned(u64::from(self.minor), 8)?;
        for &b in &self.unique_id {
            w.write_unsigned(u64::from(b), 8)?;
        }
        // Never the payload's last field, so always length-prefixed.
        write_array(
            w,
            &self.certificate_of_authenticity,
            MAX_CERTIFICATE,
            8,
            false,
            |w, &b, _| w.write_unsigned(u64::from(b), 8),
        )
    }

    fn decode_bits(r: &mut BitReader<'_>) -> Result<Self, DsdlError> {
        let major = r.read_unsigned(8, "hardware_version.major")? as u8;
        let minor = r.read_unsigned(8, "hardware_version.minor")? as u8;
        let mut unique_id = [0u8; 16];
        for b in &mut unique_id {
            *b = r.read_unsigned(8, "hardware_version.unique_id")? as u8;
        }
        let mut certificate_of_authenticity = ArrayVec::new();
        read_array(
            r,
            MAX_CERTIFICATE,
            8,
            false,
            "hardware_version.certificate_of_authenticity",
            |r, _| {
                certificate_of_authenticity
                    .push(r.read_unsigned(8, "certificate_of_authenticity")? as u8);
                Ok(())
            },
        )?;
        Ok(HardwareVersion {
            major,
            minor,
            unique_id,
            certificate_of_authenticity,
        })
    }
}

const GET_NODE_INFO_SIGNATURE: u64 = 0xEE46_8A81_21C4_6A9E;

/// `uavcan.protocol.GetNodeInfo` request (empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct GetNodeInfoRequest;

impl DataType for GetNodeInfoRequest {
    const NAME: &'static str = "uavcan.protocol.GetNodeInfo.Request";
    const KIND: TransferKind = TransferKind::Request;
    const TYPE_ID: u16 = 1;
    const SIGNATURE: u64 = GET_NODE_INFO_SIGNATURE;
    const MAX_BYTES: usize = 0;

    fn encode_bits(&self, _w: &mut BitWriter<'_>, _tao: bool) -> Result<(), DsdlError> {
        Ok(())
    }

    fn decode_bits(_r: &mut BitReader<'_>, _tao: bool) -> Result<Self, DsdlError> {
        Ok(GetNodeInfoRequest)
    }
}

/// `uavcan.protocol.GetNodeInfo` response.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct GetNodeInfoResponse {
    /// The node's current status.
    pub status: NodeStatus,
    /// Firmware version.
    pub software_version: SoftwareVersion,
    /// Hardware version and identity.
    pub hardware_version: HardwareVersion,
    /// Node name, reverse-domain style (`org.example.esc`), up to 80 bytes.
    pub name: ArrayVec<u8, MAX_NAME>,
}

impl GetNodeInfoResponse {
    /// The name as text, if it is UTF-8.
    pub fn name_str(&self) -> Option<&str> {
        core::str::from_utf8(&self.name).ok()
    }
}

impl DataType for GetNodeInfoResponse {
    const NAME: &'static str = "uavcan.protocol.GetNodeInfo.Response";
    const KIND: TransferKind = TransferKind::Response;
    const TYPE_ID: u16 = 1;
    const SIGNATURE: u64 = GET_NODE_INFO_SIGNATURE;
    const MAX_BYTES: usize = 7 + 15 + (2 + 16 + 1 + MAX_CERTIFICATE) + MAX_NAME;

    fn encode_bits(&self, w: &mut BitWriter<'_>, tao: bool) -> Result<(), DsdlError> {
        self.status.encode_bits(w, false)?;
        self.software_version.encode_bits(w)?;
        self.hardware_version.encode_bits(w)?;
        write_array(w, &self.name, MAX_NAME, 8, tao, |w, &b, _| {
            w.write_unsigned(u64::from(b), 8)
        })
    }

    fn decode_bits(r: &mut BitReader<'_>, tao: bool) -> Result<Self, DsdlError> {
        let status = NodeStatus::decode_bits(r, false)?;
        let software_version = SoftwareVersion::decode_bits(r)?;
        let hardware_version = HardwareVersion::decode_bits(r)?;
        let mut name = ArrayVec::new();
        read_array(r, MAX_NAME, 8, tao, "name", |r, _| {
            name.push(r.read_unsigned(8, "name")? as u8);
            Ok(())
        })?;
        Ok(GetNodeInfoResponse {
            status,
            software_version,
            hardware_version,
            name,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn node_status_layout() {
        let s = NodeStatus {
            uptime_sec: 0x0102_0304,
            health: Health::Warning,
            mode: Mode::Maintenance,
            sub_mode: 5,
            vendor_specific_status_code: 0xBEEF,
        };
        let mut buf = [0u8; 7];
        assert_eq!(s.encode(&mut buf).unwrap(), 7);
        // health 01, mode 010, sub_mode 101 -> 0b01010101.
        assert_eq!(buf, [0x04, 0x03, 0x02, 0x01, 0x55, 0xEF, 0xBE]);
        assert_eq!(NodeStatus::decode(&buf).unwrap(), s);
    }

    #[test]
    fn mode_codes() {
        for c in 0..8 {
            assert_eq!(Mode::from_code(c).code(), c);
        }
        for c in 0..4 {
            assert_eq!(Health::from_code(c).code(), c);
        }
    }

    #[test]
    fn get_node_info_layout() {
        let mut r = GetNodeInfoResponse {
            name: ArrayVec::try_from(&b"org.backseat"[..]).unwrap(),
            ..Default::default()
        };
        r.hardware_version.certificate_of_authenticity.push(0xAA);
        r.software_version.major = 1;
        let mut buf = [0u8; GetNodeInfoResponse::MAX_BYTES];
        let n = r.encode(&mut buf).unwrap();
        // 7 status + 15 software + 2 + 16 + (1 length + 1) hardware + 12 name.
        assert_eq!(n, 7 + 15 + 2 + 16 + 2 + 12);
        assert_eq!(buf[7], 1);
        assert_eq!(buf[7 + 15 + 18], 1, "certificate length prefix");
        assert_eq!(&buf[n - 12..n], b"org.backseat");
        let back = GetNodeInfoResponse::decode(&buf[..n]).unwrap();
        assert_eq!(back.name_str(), Some("org.backseat"));
        assert_eq!(back, r);
        assert_eq!(GetNodeInfoRequest::decode(&[]).unwrap(), GetNodeInfoRequest);
    }

    fn response() -> impl Strategy<Value = GetNodeInfoResponse> {
        (
            (any::<u32>(), 0u8..4, 0u8..8, 0u8..8, any::<u16>()),
            (
                any::<u8>(),
                any::<u8>(),
                any::<u8>(),
                any::<u32>(),
                any::<u64>(),
            ),
            (
                any::<u8>(),
                any::<u8>(),
                any::<[u8; 16]>(),
                proptest::collection::vec(any::<u8>(), 0..=255),
            ),
            proptest::collection::vec(any::<u8>(), 0..=80),
        )
            .prop_map(|(s, sw, hw, name)| GetNodeInfoResponse {
                status: NodeStatus {
                    uptime_sec: s.0,
                    health: Health::from_code(s.1),
                    mode: Mode::from_code(s.2),
                    sub_mode: s.3,
                    vendor_specific_status_code: s.4,
                },
                software_version: SoftwareVersion {
                    major: sw.0,
                    minor: sw.1,
                    optional_field_flags: sw.2,
                    vcs_commit: sw.3,
                    image_crc: sw.4,
                },
                hardware_version: HardwareVersion {
                    major: hw.0,
                    minor: hw.1,
                    unique_id: hw.2,
                    certificate_of_authenticity: ArrayVec::try_from(hw.3.as_slice()).unwrap(),
                },
                name: ArrayVec::try_from(name.as_slice()).unwrap(),
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(341),
            ..ProptestConfig::default()
        })]
        #[test]
        fn node_status_round_trip(up in any::<u32>(), h in 0u8..4, m in 0u8..8, sub in 0u8..8, v in any::<u16>()) {
            let s = NodeStatus { uptime_sec: up, health: Health::from_code(h), mode: Mode::from_code(m), sub_mode: sub, vendor_specific_status_code: v };
            let mut buf = [0u8; 7];
            prop_assert_eq!(s.encode(&mut buf).unwrap(), 7);
            prop_assert_eq!(NodeStatus::decode(&buf).unwrap(), s);
        }

        #[test]
        fn get_node_info_round_trip(r in response()) {
            let mut buf = [0u8; GetNodeInfoResponse::MAX_BYTES];
            let n = r.encode(&mut buf).unwrap();
            prop_assert_eq!(GetNodeInfoResponse::decode(&buf[..n]).unwrap(), r);
        }

        #[test]
        fn decoders_never_panic(payload in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = NodeStatus::decode(&payload);
            let _ = GetNodeInfoResponse::decode(&payload);
        }
    }
}
