//! VESC's own CAN protocol ("VESC" CAN mode): the single-frame motor commands
//! and the STATUS 1–6 broadcasts (spec §2.2; vedderb/bldc
//! `documentation/comm_can.md`, checked against `comm/comm_can.c`).
//!
//! ```text
//!  29-bit id:  bits 28..16 unused (0) | 15..8 command id | 7..0 VESC id (255 = all)
//!  command:    i32 big-endian value × scale  [ i16 big-endian off delay × 1000 s ]
//!
//!  id  command                       scale    unit
//!   0  SET_DUTY                      100000   duty cycle, -1..1
//!   1  SET_CURRENT                   1000     A          (6-byte form: off delay)
//!   2  SET_CURRENT_BRAKE             1000     A
//!   3  SET_RPM                       1        ERPM
//!   4  SET_POS                       1000000  degrees
//!  10  SET_CURRENT_REL               100000   -1..1 of the current limits (6-byte form)
//!  11  SET_CURRENT_BRAKE_REL         100000   0..1
//!  12  SET_CURRENT_HANDBRAKE         1000     A
//!  13  SET_CURRENT_HANDBRAKE_REL     100000   0..1
//!
//!  status, big-endian, sent by the VESC under its own id:
//!   9  STATUS    i32 ERPM, i16 current ×10 A, i16 duty ×1000
//!  14  STATUS_2  i32 Ah used ×1e4, i32 Ah charged ×1e4
//!  15  STATUS_3  i32 Wh used ×1e4, i32 Wh charged ×1e4
//!  16  STATUS_4  i16 FET temp ×10 °C, i16 motor temp ×10 °C, i16 input current ×10 A,
//!                i16 PID position ×50 deg
//!  27  STATUS_5  i32 tachometer (6 steps per electrical turn), i16 input voltage ×10 V,
//!                i16 reserved (the firmware sends 0; the doc lists 6 bytes)
//!  28  STATUS_6  i16 ADC1, ADC2, ADC3 ×1000 V, i16 PPM ×1000 (-1..1)
//! ```
//!
//! Two places where the firmware and its doc differ, and what we follow:
//! SET_RPM's scale is 1 in the firmware (the doc's table says 1000; its own C
//! example sends the ERPM unscaled), and the doc shows STATUS_5 as 6 bytes where
//! the firmware sends 8. We encode 8 and accept 6 or more. The off delay is
//! honoured by the firmware only for SET_CURRENT and SET_CURRENT_REL, so only
//! those accept it here; we put it after the value as the doc's
//! `comm_can_set_current_off_delay` does (the firmware revision we read parses
//! SET_CURRENT's 6-byte form with the delay first, which looks like a firmware
//! bug; SET_CURRENT_REL reads it after the value).
//!
//! Values are kept as the integers on the wire (`value`, `*_x10`, ...), so
//! decoding and re-encoding is exact; the `*_amps`/`duty`/... constructors and
//! accessors convert, rounding to the nearest step and saturating at the i32
//! or i16 range (the firmware's C code truncates toward zero instead).

use thiserror::Error;

use crate::can::{CanFrame, ExtendedId, Id};

/// The VESC id that addresses every VESC.
pub const BROADCAST: u8 = 255;

/// Why a frame is not a VESC frame we understand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum VescError {
    /// VESC uses 29-bit ids only.
    #[error("standard (11-bit) id: not a VESC frame")]
    StandardId,
    /// A remote frame.
    #[error("remote frame: not a VESC frame")]
    RemoteFrame,
    /// A command id this module does not know (or unused id bits set).
    #[error("unknown VESC command id {command} in id {id:#010x}")]
    UnknownCommand {
        /// Bits 28..8 of the id.
        command: u32,
        /// The whole id.
        id: u32,
    },
    /// Fewer data bytes than the command needs.
    #[error("{command}: {len} data bytes, {needed} needed")]
    Truncated {
        /// The command's name.
        command: &'static str,
        /// Bytes present.
        len: usize,
        /// Bytes needed.
        needed: usize,
    },
}

/// The motor commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandKind {
    /// `SET_DUTY` (0): duty cycle ×100000.
    SetDuty,
    /// `SET_CURRENT` (1): motor current, mA.
    SetCurrent,
    /// `SET_CURRENT_BRAKE` (2): braking current, mA.
    SetCurrentBrake,
    /// `SET_RPM` (3): electrical RPM.
    SetRpm,
    /// `SET_POS` (4): position, degrees ×1e6.
    SetPos,
    /// `SET_CURRENT_REL` (10): current relative to the limits, ×100000.
    SetCurrentRel,
    /// `SET_CURRENT_BRAKE_REL` (11): relative braking current, ×100000.
    SetCurrentBrakeRel,
    /// `SET_CURRENT_HANDBRAKE` (12): handbrake current, mA.
    SetCurrentHandbrake,
    /// `SET_CURRENT_HANDBRAKE_REL` (13): relative handbrake current, ×100000.
    SetCurrentHandbrakeRel,
}

impl CommandKind {
    /// Every command, in id order.
    pub const ALL: [CommandKind; 9] = [
        CommandKind::SetDuty,
        CommandKind::SetCurrent,
        CommandKind::SetCurrentBrake,
        CommandKind::SetRpm,
        CommandKind::SetPos,
        CommandKind::SetCurrentRel,
        CommandKind::SetCurrentBrakeRel,
        CommandKind::SetCurrentHandbrake,
        CommandKind::SetCurrentHandbrakeRel,
    ];

    /// The command id (bits 15..8 of the CAN id).
    pub const fn id(self) -> u8 {
        match self {
            CommandKind::SetDuty => 0,
            CommandKind::SetCurrent => 1,
            CommandKind::SetCurrentBrake => 2,
            CommandKind::SetRpm => 3,
            CommandKind::SetPos => 4,
            CommandKind::SetCurrentRel => 10,
            CommandKind::SetCurrentBrakeRel => 11,
            CommandKind::SetCurrentHandbrake => 12,
            CommandKind::SetCurrentHandbrakeRel => 13,
        }
    }

    /// The command with id `id`.
    pub fn from_id(id: u8) -> Option<CommandKind> {
        CommandKind::ALL.into_iter().find(|k| k.id() == id)
    }

    /// Wire value per physical unit.
    pub const fn scale(self) -> f64 {
        match self {
            CommandKind::SetDuty
            | CommandKind::SetCurrentRel
            | CommandKind::SetCurrentBrakeRel
            | CommandKind::SetCurrentHandbrakeRel => 1e5,
            CommandKind::SetCurrent
            | CommandKind::SetCurrentBrake
            | CommandKind::SetCurrentHandbrake => 1e3,
            CommandKind::SetRpm => 1.0,
            CommandKind::SetPos => 1e6,
        }
    }

    /// Whether the firmware reads the 6-byte form's off delay.
    pub const fn takes_off_delay(self) -> bool {
        matches!(self, CommandKind::SetCurrent | CommandKind::SetCurrentRel)
    }

    /// The firmware's name.
    pub const fn name(self) -> &'static str {
        match self {
            CommandKind::SetDuty => "SET_DUTY",
            CommandKind::SetCurrent => "SET_CURRENT",
            CommandKind::SetCurrentBrake => "SET_CURRENT_BRAKE",
            CommandKind::SetRpm => "SET_RPM",
            CommandKind::SetPos => "SET_POS",
            CommandKind::SetCurrentRel => "SET_CURRENT_REL",
            CommandKind::SetCurrentBrakeRel => "SET_CURRENT_BRAKE_REL",
            CommandKind::SetCurrentHandbrake => "SET_CURRENT_HANDBRAKE",
            CommandKind::SetCurrentHandbrakeRel => "SET_CURRENT_HANDBRAKE_REL",
        }
    }
}

/// A motor command as on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Command {
    /// Which command.
    pub kind: CommandKind,
    /// The scaled value (physical value × [`CommandKind::scale`]).
    pub value: i32,
    /// The 6-byte form's off delay, ms (only for kinds that
    /// [take one](CommandKind::takes_off_delay)).
    pub off_delay_ms: Option<i16>,
}

fn scaled_i32(x: f64, scale: f64) -> i32 {
    // `as` saturates at the i32 range and maps NaN to 0.
    (x * scale).round() as i32
}

impl Command {
    /// A command from a physical value (see [`CommandKind::scale`]).
    pub fn from_physical(kind: CommandKind, x: f64) -> Command {
        Command {
            kind,
            value: scaled_i32(x, kind.scale()),
            off_delay_ms: None,
        }
    }

    /// `SET_DUTY`, -1..1.
    pub fn duty(d: f64) -> Command {
        Command::from_physical(CommandKind::SetDuty, d)
    }

    /// `SET_CURRENT`, A.
    pub fn current_amps(a: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrent, a)
    }

    /// `SET_CURRENT_BRAKE`, A.
    pub fn brake_current_amps(a: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrentBrake, a)
    }

    /// `SET_RPM`, electrical RPM.
    pub fn rpm(erpm: i32) -> Command {
        Command {
            kind: CommandKind::SetRpm,
            value: erpm,
            off_delay_ms: None,
        }
    }

    /// `SET_POS`, degrees.
    pub fn position_deg(deg: f64) -> Command {
        Command::from_physical(CommandKind::SetPos, deg)
    }

    /// `SET_CURRENT_REL`, -1..1 of the current limits.
    pub fn current_rel(r: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrentRel, r)
    }

    /// `SET_CURRENT_BRAKE_REL`, 0..1.
    pub fn brake_current_rel(r: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrentBrakeRel, r)
    }

    /// `SET_CURRENT_HANDBRAKE`, A.
    pub fn handbrake_amps(a: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrentHandbrake, a)
    }

    /// `SET_CURRENT_HANDBRAKE_REL`, 0..1.
    pub fn handbrake_rel(r: f64) -> Command {
        Command::from_physical(CommandKind::SetCurrentHandbrakeRel, r)
    }

    /// The 6-byte form: keep the current controller running `seconds` after
    /// the current falls below the minimum (rounded to ms, at most 32.767 s).
    /// `None` for a command the firmware reads no delay for.
    pub fn with_off_delay(self, seconds: f64) -> Option<Command> {
        if !self.kind.takes_off_delay() {
            return None;
        }
        Some(Command {
            off_delay_ms: Some((seconds * 1e3).round() as i16),
            ..self
        })
    }

    /// The physical value (A, duty, ERPM, degrees, or a fraction).
    pub fn physical(&self) -> f64 {
        f64::from(self.value) / self.kind.scale()
    }

    /// The off delay, s.
    pub fn off_delay_s(&self) -> Option<f64> {
        self.off_delay_ms.map(|ms| f64::from(ms) / 1e3)
    }

    /// The frame sending this command to VESC `target` ([`BROADCAST`] for all).
    pub fn to_frame(&self, target: u8) -> CanFrame {
        let mut data = [0u8; 6];
        data[..4].copy_from_slice(&self.value.to_be_bytes());
        let len = match self.off_delay_ms {
            Some(d) if self.kind.takes_off_delay() => {
                data[4..6].copy_from_slice(&d.to_be_bytes());
                6
            }
            _ => 4,
        };
        frame(self.kind.id(), target, &data[..len])
    }
}

fn frame(command: u8, vesc: u8, data: &[u8]) -> CanFrame {
    let id = ExtendedId::masked((u32::from(command) << 8) | u32::from(vesc));
    // Every caller passes at most 8 bytes (a 4- or 6-byte command, an 8-byte
    // status), so the frame always builds.
    CanFrame::new(id, data).expect("VESC frames carry at most 8 bytes")
}

/// `STATUS` (9): speed, current, duty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status1 {
    /// Electrical RPM.
    pub erpm: i32,
    /// Motor current ×10, A.
    pub current_x10: i16,
    /// Duty cycle ×1000.
    pub duty_x1000: i16,
}

impl Status1 {
    /// Motor current, A.
    pub fn current_a(&self) -> f64 {
        f64::from(self.current_x10) / 10.0
    }

    /// Duty cycle, -1..1.
    pub fn duty(&self) -> f64 {
        f64::from(self.duty_x1000) / 1000.0
    }
}

/// `STATUS_2` (14): charge drawn and regenerated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status2 {
    /// Ah used ×1e4.
    pub amp_hours_x1e4: i32,
    /// Ah charged ×1e4.
    pub amp_hours_charged_x1e4: i32,
}

/// `STATUS_3` (15): energy drawn and regenerated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status3 {
    /// Wh used ×1e4.
    pub watt_hours_x1e4: i32,
    /// Wh charged ×1e4.
    pub watt_hours_charged_x1e4: i32,
}

/// `STATUS_4` (16): temperatures, input current, PID position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status4 {
    /// MOSFET temperature ×10, °C.
    pub temp_fet_x10: i16,
    /// Motor temperature ×10, °C.
    pub temp_motor_x10: i16,
    /// Input (battery) current ×10, A.
    pub current_in_x10: i16,
    /// PID position ×50, degrees.
    pub pid_pos_x50: i16,
}

impl Status4 {
    /// MOSFET temperature, °C.
    pub fn temp_fet_c(&self) -> f64 {
        f64::from(self.temp_fet_x10) / 10.0
    }

    /// Motor temperature, °C.
    pub fn temp_motor_c(&self) -> f64 {
        f64::from(self.temp_motor_x10) / 10.0
    }

    /// Input current, A.
    pub fn current_in_a(&self) -> f64 {
        f64::from(self.current_in_x10) / 10.0
    }
}

/// `STATUS_5` (27): tachometer and input voltage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status5 {
    /// Tachometer, 6 steps per electrical revolution.
    pub tachometer: i32,
    /// Input voltage ×10, V.
    pub volts_in_x10: i16,
}

impl Status5 {
    /// Input voltage, V.
    pub fn volts_in(&self) -> f64 {
        f64::from(self.volts_in_x10) / 10.0
    }
}

/// `STATUS_6` (28): ADC inputs and PPM input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Status6 {
    /// ADC1 ×1000, V.
    pub adc1_x1000: i16,
    /// ADC2 ×1000, V.
    pub adc2_x1000: i16,
    /// ADC3 ×1000, V.
    pub adc3_x1000: i16,
    /// PPM input ×1000, -1..1.
    pub ppm_x1000: i16,
}

/// One status broadcast.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StatusFrame {
    /// `STATUS` (9).
    Status1(Status1),
    /// `STATUS_2` (14).
    Status2(Status2),
    /// `STATUS_3` (15).
    Status3(Status3),
    /// `STATUS_4` (16).
    Status4(Status4),
    /// `STATUS_5` (27).
    Status5(Status5),
    /// `STATUS_6` (28).
    Status6(Status6),
}

/// Command id of `STATUS`.
pub const STATUS_1: u8 = 9;
/// Command id of `STATUS_2`.
pub const STATUS_2: u8 = 14;
/// Command id of `STATUS_3`.
pub const STATUS_3: u8 = 15;
/// Command id of `STATUS_4`.
pub const STATUS_4: u8 = 16;
/// Command id of `STATUS_5`.
pub const STATUS_5: u8 = 27;
/// Command id of `STATUS_6`.
pub const STATUS_6: u8 = 28;

fn be_i32(d: &[u8], at: usize) -> i32 {
    i32::from_be_bytes([d[at], d[at + 1], d[at + 2], d[at + 3]])
}

fn be_i16(d: &[u8], at: usize) -> i16 {
    i16::from_be_bytes([d[at], d[at + 1]])
}

impl StatusFrame {
    /// Its command id.
    pub const fn command_id(&self) -> u8 {
        match self {
            StatusFrame::Status1(_) => STATUS_1,
            StatusFrame::Status2(_) => STATUS_2,
            StatusFrame::Status3(_) => STATUS_3,
            StatusFrame::Status4(_) => STATUS_4,
            StatusFrame::Status5(_) => STATUS_5,
            StatusFrame::Status6(_) => STATUS_6,
        }
    }

    /// The frame VESC `sender` broadcasts (always 8 bytes, as the firmware).
    pub fn to_frame(&self, sender: u8) -> CanFrame {
        let mut d = [0u8; 8];
        match self {
            StatusFrame::Status1(s) => {
                d[..4].copy_from_slice(&s.erpm.to_be_bytes());
                d[4..6].copy_from_slice(&s.current_x10.to_be_bytes());
                d[6..].copy_from_slice(&s.duty_x1000.to_be_bytes());
            }
            StatusFrame::Status2(s) => {
                d[..4].copy_from_slice(&s.amp_hours_x1e4.to_be_bytes());
                d[4..].copy_from_slice(&s.amp_hours_charged_x1e4.to_be_bytes());
            }
            StatusFrame::Status3(s) => {
                d[..4].copy_from_slice(&s.watt_hours_x1e4.to_be_bytes());
                d[4..].copy_from_slice(&s.watt_hours_charged_x1e4.to_be_bytes());
            }
            StatusFrame::Status4(s) => {
                d[..2].copy_from_slice(&s.temp_fet_x10.to_be_bytes());
                d[2..4].copy_from_slice(&s.temp_motor_x10.to_be_bytes());
                d[4..6].copy_from_slice(&s.current_in_x10.to_be_bytes());
                d[6..].copy_from_slice(&s.pid_pos_x50.to_be_bytes());
            }
            StatusFrame::Status5(s) => {
                d[..4].copy_from_slice(&s.tachometer.to_be_bytes());
                d[4..6].copy_from_slice(&s.volts_in_x10.to_be_bytes());
            }
            StatusFrame::Status6(s) => {
                d[..2].copy_from_slice(&s.adc1_x1000.to_be_bytes());
                d[2..4].copy_from_slice(&s.adc2_x1000.to_be_bytes());
                d[4..6].copy_from_slice(&s.adc3_x1000.to_be_bytes());
                d[6..].copy_from_slice(&s.ppm_x1000.to_be_bytes());
            }
        }
        frame(self.command_id(), sender, &d)
    }

    fn decode(command: u8, d: &[u8]) -> Option<Result<StatusFrame, VescError>> {
        let (name, needed) = match command {
            STATUS_1 => ("STATUS", 8),
            STATUS_2 => ("STATUS_2", 8),
            STATUS_3 => ("STATUS_3", 8),
            STATUS_4 => ("STATUS_4", 8),
            STATUS_5 => ("STATUS_5", 6),
            STATUS_6 => ("STATUS_6", 8),
            _ => return None,
        };
        if d.len() < needed {
            return Some(Err(VescError::Truncated {
                command: name,
                len: d.len(),
                needed,
            }));
        }
        // Every read below is within `needed` bytes, checked above.
        Some(Ok(match command {
            STATUS_1 => StatusFrame::Status1(Status1 {
                erpm: be_i32(d, 0),
                current_x10: be_i16(d, 4),
                duty_x1000: be_i16(d, 6),
            }),
            STATUS_2 => StatusFrame::Status2(Status2 {
                amp_hours_x1e4: be_i32(d, 0),
                amp_hours_charged_x1e4: be_i32(d, 4),
            }),
            STATUS_3 => StatusFrame::Status3(Status3 {
                watt_hours_x1e4: be_i32(d, 0),
                watt_hours_charged_x1e4: be_i32(d, 4),
            }),
            STATUS_4 => StatusFrame::Status4(Status4 {
                temp_fet_x10: be_i16(d, 0),
                temp_motor_x10: be_i16(d, 2),
                current_in_x10: be_i16(d, 4),
                pid_pos_x50: be_i16(d, 6),
            }),
            STATUS_5 => StatusFrame::Status5(Status5 {
                tachometer: be_i32(d, 0),
                volts_in_x10: be_i16(d, 4),
            }),
            _ => StatusFrame::Status6(Status6 {
                adc1_x1000: be_i16(d, 0),
                adc2_x1000: be_i16(d, 2),
                adc3_x1000: be_i16(d, 4),
                ppm_x1000: be_i16(d, 6),
            }),
        }))
    }
}

/// A decoded VESC frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VescFrame {
    /// A command to VESC `target`.
    Command {
        /// The addressed VESC ([`BROADCAST`] for all).
        target: u8,
        /// The command.
        command: Command,
    },
    /// A status broadcast from VESC `sender`.
    Status {
        /// The VESC that sent it.
        sender: u8,
        /// What it reports.
        status: StatusFrame,
    },
}

/// Decode a CAN frame as a VESC command or status frame. Extra data bytes are
/// ignored, as the firmware does.
pub fn decode(frame: &CanFrame) -> Result<VescFrame, VescError> {
    let Id::Extended(id) = frame.id() else {
        return Err(VescError::StandardId);
    };
    if frame.is_remote() {
        return Err(VescError::RemoteFrame);
    }
    let raw = id.as_raw();
    let vesc = (raw & 0xFF) as u8;
    let unknown = VescError::UnknownCommand {
        command: raw >> 8,
        id: raw,
    };
    let Ok(command) = u8::try_from(raw >> 8) else {
        return Err(unknown);
    };
    let d = frame.data();
    if let Some(status) = StatusFrame::decode(command, d) {
        return Ok(VescFrame::Status {
            sender: vesc,
            status: status?,
        });
    }
    let kind = CommandKind::from_id(command).ok_or(unknown)?;
    if d.len() < 4 {
        return Err(VescError::Truncated {
            command: kind.name(),
            len: d.len(),
            needed: 4,
        });
    }
    let off_delay_ms = (kind.takes_off_delay() && d.len() >= 6).then(|| be_i16(d, 4));
    Ok(VescFrame::Command {
        target: vesc,
        command: Command {
            kind,
            value: be_i32(d, 0),
            off_delay_ms,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn doc_example_51_amps_to_vesc_23() {
        let f = Command::current_amps(51.0).to_frame(23);
        assert!(f.is_extended());
        assert_eq!(f.id().as_raw(), 0x0117);
        assert_eq!(f.data(), &[0x00, 0x00, 0xC7, 0x38]);
        let VescFrame::Command { target, command } = decode(&f).unwrap() else {
            panic!()
        };
        assert_eq!(target, 23);
        assert_eq!(command.kind, CommandKind::SetCurrent);
        assert_eq!(command.physical(), 51.0);
    }

    #[test]
    fn scales() {
        assert_eq!(Command::duty(-0.5).value, -50_000);
        assert_eq!(
            Command::rpm(12_000).to_frame(1).data(),
            &12_000i32.to_be_bytes()
        );
        assert_eq!(Command::position_deg(90.0).value, 90_000_000);
        assert_eq!(Command::current_rel(0.25).value, 25_000);
        assert_eq!(Command::handbrake_amps(0.3).value, 300);
        assert_eq!(Command::current_amps(1e12).value, i32::MAX);
        assert_eq!(Command::duty(f64::NAN).value, 0);
        for k in CommandKind::ALL {
            assert_eq!(CommandKind::from_id(k.id()), Some(k));
        }
    }

    #[test]
    fn off_delay_form() {
        let c = Command::current_rel(-0.1).with_off_delay(1.5).unwrap();
        let f = c.to_frame(7);
        assert_eq!(f.id().as_raw(), (10 << 8) | 7);
        assert_eq!(f.data(), &[0xFF, 0xFF, 0xD8, 0xF0, 0x05, 0xDC]);
        assert_eq!(
            decode(&f).unwrap(),
            VescFrame::Command {
                target: 7,
                command: c
            }
        );
        assert_eq!(c.off_delay_s(), Some(1.5));
        assert!(Command::duty(0.1).with_off_delay(1.0).is_none());
    }

    #[test]
    fn status_5_short_form_and_errors() {
        let ext = |raw| ExtendedId::new(raw).unwrap();
        let six = CanFrame::new(ext((27 << 8) | 3), &[0, 0, 1, 0, 0x01, 0xF4]).unwrap();
        assert_eq!(
            decode(&six).unwrap(),
            VescFrame::Status {
                sender: 3,
                status: StatusFrame::Status5(Status5 {
                    tachometer: 256,
                    volts_in_x10: 500
                })
            }
        );
        let short = CanFrame::new(ext((9 << 8) | 3), &[0; 7]).unwrap();
        assert_eq!(
            decode(&short),
            Err(VescError::Truncated {
                command: "STATUS",
                len: 7,
                needed: 8
            })
        );
        let unknown = CanFrame::new(ext((99 << 8) | 3), &[0; 8]).unwrap();
        assert!(matches!(
            decode(&unknown),
            Err(VescError::UnknownCommand { command: 99, .. })
        ));
        let high = CanFrame::new(ext(0x1_0001), &[0; 4]).unwrap();
        assert!(matches!(
            decode(&high),
            Err(VescError::UnknownCommand { command: 0x100, .. })
        ));
        let std = CanFrame::new(crate::can::StandardId::new(0x117).unwrap(), &[0; 4]).unwrap();
        assert_eq!(decode(&std), Err(VescError::StandardId));
        let cmd3 = CanFrame::new(ext(0x117), &[0; 3]).unwrap();
        assert!(matches!(
            decode(&cmd3),
            Err(VescError::Truncated { needed: 4, .. })
        ));
    }

    fn status() -> impl Strategy<Value = StatusFrame> {
        let i16s = || any::<[i16; 4]>();
        prop_oneof![
            (any::<i32>(), any::<i16>(), any::<i16>()).prop_map(|(e, c, d)| StatusFrame::Status1(
                Status1 {
                    erpm: e,
                    current_x10: c,
                    duty_x1000: d
                }
            )),
            (any::<i32>(), any::<i32>()).prop_map(|(a, b)| StatusFrame::Status2(Status2 {
                amp_hours_x1e4: a,
                amp_hours_charged_x1e4: b
            })),
            (any::<i32>(), any::<i32>()).prop_map(|(a, b)| StatusFrame::Status3(Status3 {
                watt_hours_x1e4: a,
                watt_hours_charged_x1e4: b
            })),
            i16s().prop_map(|v| StatusFrame::Status4(Status4 {
                temp_fet_x10: v[0],
                temp_motor_x10: v[1],
                current_in_x10: v[2],
                pid_pos_x50: v[3]
            })),
            (any::<i32>(), any::<i16>()).prop_map(|(t, v)| StatusFrame::Status5(Status5 {
                tachometer: t,
                volts_in_x10: v
            })),
            i16s().prop_map(|v| StatusFrame::Status6(Status6 {
                adc1_x1000: v[0],
                adc2_x1000: v[1],
                adc3_x1000: v[2],
                ppm_x1000: v[3]
            })),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x117),
            ..ProptestConfig::default()
        })]
        #[test]
        fn command_round_trip(k in 0usize..9, value in any::<i32>(), delay in proptest::option::of(any::<i16>()), target in any::<u8>()) {
            let kind = CommandKind::ALL[k];
            let command = Command { kind, value, off_delay_ms: delay.filter(|_| kind.takes_off_delay()) };
            let f = command.to_frame(target);
            prop_assert_eq!(decode(&f).unwrap(), VescFrame::Command { target, command });
        }

        #[test]
        fn status_round_trip(s in status(), sender in any::<u8>()) {
            let f = s.to_frame(sender);
            prop_assert_eq!(f.data().len(), 8);
            prop_assert_eq!(decode(&f).unwrap(), VescFrame::Status { sender, status: s });
        }

        #[test]
        fn physical_round_trip(k in 0usize..9, x in -1000.0f64..1000.0) {
            let kind = CommandKind::ALL[k];
            let c = Command::from_physical(kind, x);
            prop_assert!((c.physical() - x).abs() <= 0.5 / kind.scale() + 1e-9);
        }

        #[test]
        fn never_panics(raw in 0u32..0x2000_0000, data in proptest::collection::vec(any::<u8>(), 0..=8)) {
            let f = CanFrame::new(ExtendedId::new(raw).unwrap(), &data).unwrap();
            if let Ok(v) = decode(&f) {
                // Whatever decodes re-encodes to a frame that decodes the same.
                let again = match v {
                    VescFrame::Command { target, command } => command.to_frame(target),
                    VescFrame::Status { sender, status } => status.to_frame(sender),
                };
                prop_assert_eq!(decode(&again).unwrap(), v);
            }
        }
    }
}
