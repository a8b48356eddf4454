//! MAVLink glue (platforms spec §4, §1d, §1e): the pure mapping between ArduPilot Rover's
//! messages (`mavlink::dialects::ardupilotmega`, the `mavlink` crate 0.21 with its default
//! features off, so no transport and no tokio here) and our typed messages
//! ([`crate::msg`]). The IO (connection strings, sockets, timers) is in
//! `backseat-drivers`' `mavlink` module; everything that can be decided from bytes and
//! values alone is here, so it is tested and fuzzed without a socket.
//!
//! * **Frames.** [`decode_raw`] turns a frame the crate's reader accepted (CRC checked)
//!   into a [`Frame`] (version, header, message), with an error naming the message id at
//!   fault; [`encode`] writes one in either version (MAVLink 2 normally, MAVLink 1 for a
//!   vehicle that speaks only that; ArduPilot answers in the version it receives);
//!   [`decode_datagram`] reads every frame of a datagram (v1 and v2, resyncing after
//!   garbage), which is what a UDP peer sends.
//! * **Navigation in.** [`NavMapper`] turns GLOBAL_POSITION_INT (position, velocity,
//!   heading), ATTITUDE, VFR_HUD, GPS_RAW_INT, SYS_STATUS, BATTERY_STATUS,
//!   EKF_STATUS_REPORT and STATUSTEXT into [`Reading`]s. It keeps the little state a
//!   reading needs from other messages (the GPS fix type, satellites and HDOP for the fix
//!   of GLOBAL_POSITION_INT; whether the EKF has an absolute position; whether
//!   BATTERY_STATUS is flowing, in which case SYS_STATUS's battery is not used twice).
//!   "Unknown" sentinels (UINT16_MAX, −1, 65535 heading) give no value, never a number.
//! * **HEARTBEAT.** [`Heartbeat`] reads type, autopilot, mode, armed flag (base_mode bit
//!   128) and system status; [`rover_mode_name`] names Rover's custom modes (GUIDED 15,
//!   HOLD 4, ...).
//! * **Control out.** [`velocity_target`] builds the velocity-only
//!   SET_POSITION_TARGET_LOCAL_NED (type_mask 0x0DE7, MAV_FRAME_LOCAL_NED, vx = s·cos ψ
//!   north, vy = s·sin ψ east) and refuses NaN, infinite, negative or too-fast targets
//!   ([`TargetError`]): those are never sent. [`command_long`], [`set_mode`], [`arm`],
//!   [`set_message_interval`] and [`our_heartbeat`] (MAV_TYPE_ONBOARD_CONTROLLER,
//!   MAV_AUTOPILOT_INVALID) build the rest of what the back seat says.

use mavlink::dialects::ardupilotmega as apm;
use thiserror::Error;

pub use mavlink::dialects::ardupilotmega::MavMessage;
pub use mavlink::{MAVLinkMessageRaw, MAVLinkV1MessageRaw, MAVLinkV2MessageRaw};
pub use mavlink::{MavHeader, MavlinkVersion};

use crate::msg::{
    Attitude, Battery, CourseCommand, CourseSpeed, FixQuality, Heading, HeadingSource, NavFix,
    Reading, VarValue,
};

/// Rover's custom mode numbers (HEARTBEAT `custom_mode`, platforms spec §1d).
pub mod mode {
    /// MANUAL.
    pub const MANUAL: u32 = 0;
    /// ACRO.
    pub const ACRO: u32 = 1;
    /// STEERING.
    pub const STEERING: u32 = 3;
    /// HOLD: the vehicle stops (a boat holds position loosely).
    pub const HOLD: u32 = 4;
    /// LOITER.
    pub const LOITER: u32 = 5;
    /// FOLLOW.
    pub const FOLLOW: u32 = 6;
    /// SIMPLE.
    pub const SIMPLE: u32 = 7;
    /// DOCK.
    pub const DOCK: u32 = 8;
    /// CIRCLE.
    pub const CIRCLE: u32 = 9;
    /// AUTO: the autopilot's own mission.
    pub const AUTO: u32 = 10;
    /// RTL.
    pub const RTL: u32 = 11;
    /// SMART_RTL.
    pub const SMART_RTL: u32 = 12;
    /// GUIDED: the only mode that takes our targets.
    pub const GUIDED: u32 = 15;
    /// INITIALISING.
    pub const INITIALISING: u32 = 16;
}

/// Rover's name for a custom mode, or `MODE_<n>` for one it does not have.
pub fn rover_mode_name(custom_mode: u32) -> String {
    let n = match custom_mode {
        mode::MANUAL => "MANUAL",
        mode::ACRO => "ACRO",
        mode::STEERING => "STEERING",
        mode::HOLD => "HOLD",
        mode::LOITER => "LOITER",
        mode::FOLLOW => "FOLLOW",
        mode::SIMPLE => "SIMPLE",
        mode::DOCK => "DOCK",
        mode::CIRCLE => "CIRCLE",
        mode::AUTO => "AUTO",
        mode::RTL => "RTL",
        mode::SMART_RTL => "SMART_RTL",
        mode::GUIDED => "GUIDED",
        mode::INITIALISING => "INITIALISING",
        other => return format!("MODE_{other}"),
    };
    n.to_string()
}

/// A Rover custom mode from its name (case-insensitive), for configs.
pub fn rover_mode_from_name(name: &str) -> Option<u32> {
    (0..=16).find(|m| rover_mode_name(*m).eq_ignore_ascii_case(name.trim()))
}

/// Whether Rover runs its own navigation in this mode (AUTO, RTL, LOITER, ...), as
/// opposed to a pilot's or a stopped mode (MANUAL, HOLD, ...).
pub fn rover_mode_is_autonomous(custom_mode: u32) -> bool {
    matches!(
        custom_mode,
        mode::LOITER
            | mode::FOLLOW
            | mode::DOCK
            | mode::CIRCLE
            | mode::AUTO
            | mode::RTL
            | mode::SMART_RTL
    )
}

/// SET_POSITION_TARGET_LOCAL_NED type_mask for a velocity-only target: ignore position,
/// acceleration, yaw and yaw rate (bits 0–2, 6–8, 10, 11 set: 0x0DE7 = 3559).
pub const VELOCITY_ONLY_MASK: u16 = 0x0DE7;

/// HEARTBEAT base_mode bit: the vehicle is armed.
pub const ARMED_FLAG: u8 = 128;
/// HEARTBEAT base_mode bit: `custom_mode` is valid.
pub const CUSTOM_MODE_FLAG: u8 = 1;

/// A decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The version it came in.
    pub version: MavlinkVersion,
    /// Sender and sequence.
    pub header: MavHeader,
    /// The message.
    pub msg: MavMessage,
}

/// What goes wrong turning bytes into messages, or messages into bytes.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MavError {
    /// A frame whose payload the dialect cannot read (unknown id, bad enum value, ...).
    #[error("message id {msgid}: {reason}")]
    Payload {
        /// The frame's message id.
        msgid: u32,
        /// The crate's reason.
        reason: String,
    },
    /// A message MAVLink 1 cannot carry (id above 255, or a system id above 255).
    #[error("message id {msgid} (system {system_id}) cannot be sent as MAVLink 1")]
    NotV1 {
        /// The message id.
        msgid: u32,
        /// The sender's system id.
        system_id: u32,
    },
}

/// Decode a frame the crate's reader has accepted (CRC checked against the dialect).
pub fn decode_raw(raw: &MAVLinkMessageRaw) -> Result<Frame, MavError> {
    let version = raw.version();
    let msgid = raw.message_id();
    let msg =
        <MavMessage as mavlink::Message>::parse(version, msgid, raw.payload()).map_err(|e| {
            MavError::Payload {
                msgid,
                reason: e.to_string(),
            }
        })?;
    Ok(Frame {
        version,
        header: MavHeader {
            system_id: raw.system_id(),
            component_id: raw.component_id(),
            sequence: raw.sequence(),
        },
        msg,
    })
}

/// Encode `msg` as one frame in `version`.
pub fn encode(
    version: MavlinkVersion,
    header: MavHeader,
    msg: &MavMessage,
) -> Result<MAVLinkMessageRaw, MavError> {
    use mavlink::Message;
    match version {
        MavlinkVersion::V1 => {
            // The crate panics on what v1 cannot carry; refuse it here instead.
            if msg.message_id() > 255 || header.system_id > 255 {
                return Err(MavError::NotV1 {
                    msgid: msg.message_id(),
                    system_id: header.system_id,
                });
            }
            let mut raw = MAVLinkV1MessageRaw::new();
            raw.serialize_message(header, msg);
            Ok(MAVLinkMessageRaw::V1(raw))
        }
        MavlinkVersion::V2 => {
            let mut raw = MAVLinkV2MessageRaw::new();
            raw.serialize_message(header, msg);
            Ok(MAVLinkMessageRaw::V2(raw))
        }
    }
}

/// The bytes of a raw frame.
pub fn raw_bytes(raw: &MAVLinkMessageRaw) -> &[u8] {
    match raw {
        MAVLinkMessageRaw::V1(r) => r.raw_bytes(),
        MAVLinkMessageRaw::V2(r) => r.raw_bytes(),
    }
}

/// What [`decode_datagram`] found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Datagram {
    /// The frames, in order.
    pub frames: Vec<Frame>,
    /// Frames with a valid CRC whose payload the dialect rejected.
    pub rejected: Vec<MavError>,
}

/// Every frame in `bytes` (a UDP datagram, or any buffer), MAVLink 1 and 2 alike. The
/// crate's reader skips bytes that do not start a frame with a valid CRC, one at a time,
/// so garbage before, between or after frames loses nothing that follows it.
pub fn decode_datagram(bytes: &[u8]) -> Datagram {
    let mut out = Datagram::default();
    let mut reader = mavlink::MavlinkReader::new(bytes);
    // Each successful read consumes at least one frame's bytes, so this ends.
    while let Ok(raw) = reader.read_any_raw_message::<MavMessage>() {
        match decode_raw(&raw) {
            Ok(f) => out.frames.push(f),
            Err(e) => out.rejected.push(e),
        }
    }
    out
}

/// A vehicle's HEARTBEAT as the back seat reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Heartbeat {
    /// MAV_TYPE (11 = surface boat, 10 = ground rover).
    pub mav_type: u8,
    /// MAV_AUTOPILOT (3 = ArduPilot, 8 = none: not an autopilot).
    pub autopilot: u8,
    /// The autopilot's mode number (Rover's, see [`mode`]).
    pub custom_mode: u32,
    /// base_mode bit 128.
    pub armed: bool,
    /// MAV_STATE (3 standby, 4 active, 5 critical, ...).
    pub system_status: u8,
}

impl Heartbeat {
    /// From the message.
    pub fn from_data(h: &apm::HEARTBEAT_DATA) -> Heartbeat {
        Heartbeat {
            mav_type: h.mavtype as u8,
            autopilot: h.autopilot as u8,
            custom_mode: h.custom_mode,
            armed: h.base_mode.bits() & ARMED_FLAG != 0,
            system_status: h.system_status as u8,
        }
    }

    /// Whether this heartbeat is an autopilot's (not a GCS's, a camera's or ours).
    pub fn is_autopilot(&self) -> bool {
        self.autopilot != apm::MavAutopilot::MAV_AUTOPILOT_INVALID as u8
    }

    /// The mode's name (Rover's names).
    pub fn mode_name(&self) -> String {
        rover_mode_name(self.custom_mode)
    }

    /// MAV_STATE in words.
    pub fn system_status_name(&self) -> &'static str {
        match self.system_status {
            0 => "UNINIT",
            1 => "BOOT",
            2 => "CALIBRATING",
            3 => "STANDBY",
            4 => "ACTIVE",
            5 => "CRITICAL",
            6 => "EMERGENCY",
            7 => "POWEROFF",
            8 => "FLIGHT_TERMINATION",
            _ => "UNKNOWN",
        }
    }
}

/// Our HEARTBEAT: an onboard controller, not an autopilot (platforms spec §1d).
pub fn our_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(apm::HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: apm::MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: apm::MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: apm::MavModeFlag::empty(),
        system_status: apm::MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// A course target that must not be sent.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TargetError {
    /// NaN or infinite heading or speed.
    #[error("non-finite target (heading {heading_deg}, speed {speed_mps})")]
    NotFinite {
        /// Heading given.
        heading_deg: f64,
        /// Speed given.
        speed_mps: f64,
    },
    /// Speed below zero or above the configured maximum.
    #[error("speed {speed_mps} m/s outside 0..={max_mps} m/s")]
    SpeedOutOfRange {
        /// Speed given.
        speed_mps: f64,
        /// The limit.
        max_mps: f64,
    },
}

/// Where a target goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Target {
    /// The vehicle's system id.
    pub system: u8,
    /// Its autopilot's component id.
    pub component: u8,
}

/// The velocity-only SET_POSITION_TARGET_LOCAL_NED for `cmd`: heading ψ (degrees true)
/// and speed s become vx = s·cos ψ (north), vy = s·sin ψ (east), vz = 0, in
/// MAV_FRAME_LOCAL_NED with type_mask 0x0DE7. A non-finite value or a speed outside
/// `0..=max_speed_mps` is an error and nothing is built.
pub fn velocity_target(
    cmd: &CourseCommand,
    max_speed_mps: f64,
    to: Target,
    time_boot_ms: u32,
) -> Result<MavMessage, TargetError> {
    let (h, s) = (cmd.heading_deg, cmd.speed_mps);
    if !h.is_finite() || !s.is_finite() {
        return Err(TargetError::NotFinite {
            heading_deg: h,
            speed_mps: s,
        });
    }
    if !(0.0..=max_speed_mps).contains(&s) {
        return Err(TargetError::SpeedOutOfRange {
            speed_mps: s,
            max_mps: max_speed_mps,
        });
    }
    let psi = h.rem_euclid(360.0).to_radians();
    Ok(velocity_message(
        (s * psi.cos()) as f32,
        (s * psi.sin()) as f32,
        to,
        time_boot_ms,
    ))
}

/// The zero-velocity target (stop).
pub fn stop_target(to: Target, time_boot_ms: u32) -> MavMessage {
    velocity_message(0.0, 0.0, to, time_boot_ms)
}

fn velocity_message(vx: f32, vy: f32, to: Target, time_boot_ms: u32) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(apm::SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        vx,
        vy,
        vz: 0.0,
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: apm::PositionTargetTypemask::from_bits_retain(VELOCITY_ONLY_MASK),
        target_system: to.system,
        target_component: to.component,
        coordinate_frame: apm::MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

/// A velocity-only target read back: the heading (degrees true) and speed it asks for,
/// or `None` if the message is not a velocity-only local NED target.
pub fn read_velocity_target(t: &apm::SET_POSITION_TARGET_LOCAL_NED_DATA) -> Option<(f64, f64)> {
    if t.type_mask.bits() != VELOCITY_ONLY_MASK
        || t.coordinate_frame != apm::MavFrame::MAV_FRAME_LOCAL_NED
    {
        return None;
    }
    let (vx, vy) = (f64::from(t.vx), f64::from(t.vy));
    if !vx.is_finite() || !vy.is_finite() {
        return None;
    }
    let speed = vx.hypot(vy);
    let heading = vy.atan2(vx).to_degrees().rem_euclid(360.0);
    Some((heading, speed))
}

/// A COMMAND_LONG.
pub fn command_long(
    to: Target,
    command: apm::MavCmd,
    params: [f32; 7],
    confirmation: u8,
) -> MavMessage {
    MavMessage::COMMAND_LONG(apm::COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
        command,
        target_system: to.system,
        target_component: to.component,
        confirmation,
    })
}

/// MAV_CMD_DO_SET_MODE (176) to a custom mode (param1 = 1: custom mode enabled).
pub fn set_mode(to: Target, custom_mode: u32, confirmation: u8) -> MavMessage {
    command_long(
        to,
        apm::MavCmd::MAV_CMD_DO_SET_MODE,
        [1.0, custom_mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
        confirmation,
    )
}

/// MAV_CMD_COMPONENT_ARM_DISARM (400).
pub fn arm(to: Target, armed: bool, confirmation: u8) -> MavMessage {
    command_long(
        to,
        apm::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [f32::from(u8::from(armed)), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        confirmation,
    )
}

/// MAV_CMD_SET_MESSAGE_INTERVAL (511): `msgid` every `interval_us` µs (−1 stops it).
pub fn set_message_interval(
    to: Target,
    msgid: u32,
    interval_us: i64,
    confirmation: u8,
) -> MavMessage {
    command_long(
        to,
        apm::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [msgid as f32, interval_us as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
        confirmation,
    )
}

/// The message ids the back seat asks for (platforms spec §1d).
pub mod ids {
    /// HEARTBEAT.
    pub const HEARTBEAT: u32 = 0;
    /// SYS_STATUS.
    pub const SYS_STATUS: u32 = 1;
    /// SYSTEM_TIME.
    pub const SYSTEM_TIME: u32 = 2;
    /// GPS_RAW_INT.
    pub const GPS_RAW_INT: u32 = 24;
    /// ATTITUDE.
    pub const ATTITUDE: u32 = 30;
    /// GLOBAL_POSITION_INT.
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// VFR_HUD.
    pub const VFR_HUD: u32 = 74;
    /// COMMAND_LONG.
    pub const COMMAND_LONG: u32 = 76;
    /// COMMAND_ACK.
    pub const COMMAND_ACK: u32 = 77;
    /// SET_POSITION_TARGET_LOCAL_NED.
    pub const SET_POSITION_TARGET_LOCAL_NED: u32 = 84;
    /// BATTERY_STATUS.
    pub const BATTERY_STATUS: u32 = 147;
    /// EKF_STATUS_REPORT.
    pub const EKF_STATUS_REPORT: u32 = 193;
    /// STATUSTEXT.
    pub const STATUSTEXT: u32 = 253;
}

/// MAV_RESULT in words (`ACCEPTED`, `DENIED`, ...).
pub fn result_name(r: apm::MavResult) -> &'static str {
    use apm::MavResult as R;
    match r {
        R::MAV_RESULT_ACCEPTED => "ACCEPTED",
        R::MAV_RESULT_TEMPORARILY_REJECTED => "TEMPORARILY_REJECTED",
        R::MAV_RESULT_DENIED => "DENIED",
        R::MAV_RESULT_UNSUPPORTED => "UNSUPPORTED",
        R::MAV_RESULT_FAILED => "FAILED",
        R::MAV_RESULT_IN_PROGRESS => "IN_PROGRESS",
        R::MAV_RESULT_CANCELLED => "CANCELLED",
        R::MAV_RESULT_COMMAND_LONG_ONLY => "COMMAND_LONG_ONLY",
        R::MAV_RESULT_COMMAND_INT_ONLY => "COMMAND_INT_ONLY",
        R::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME => "UNSUPPORTED_MAV_FRAME",
        R::MAV_RESULT_NOT_IN_CONTROL => "NOT_IN_CONTROL",
    }
}

/// MAV_SEVERITY in words.
fn severity_name(s: apm::MavSeverity) -> &'static str {
    use apm::MavSeverity as S;
    match s {
        S::MAV_SEVERITY_EMERGENCY => "EMERGENCY",
        S::MAV_SEVERITY_ALERT => "ALERT",
        S::MAV_SEVERITY_CRITICAL => "CRITICAL",
        S::MAV_SEVERITY_ERROR => "ERROR",
        S::MAV_SEVERITY_WARNING => "WARNING",
        S::MAV_SEVERITY_NOTICE => "NOTICE",
        S::MAV_SEVERITY_INFO => "INFO",
        S::MAV_SEVERITY_DEBUG => "DEBUG",
    }
}

/// The EKF flags ArduPilot needs for navigation: attitude, horizontal velocity and an
/// absolute horizontal position.
const EKF_NAV_FLAGS: u16 = 1 | 2 | 16;
/// EKF_STATUS_REPORT flag: the EKF has never been healthy.
const EKF_UNINITIALIZED: u16 = 1024;

/// GPS_RAW_INT's fix type as our fix quality. No fix (or no GPS) while the autopilot
/// still reports a position means its estimate is dead reckoning.
pub fn fix_quality(fix_type: u8) -> FixQuality {
    match fix_type {
        0 | 1 => FixQuality::DeadReckoning,
        2 | 3 | 7 => FixQuality::Gps,
        4 => FixQuality::Dgps,
        5 => FixQuality::RtkFloat,
        6 => FixQuality::RtkFixed,
        8 => FixQuality::Pps,
        _ => FixQuality::Gps,
    }
}

/// Navigation messages → readings, with the state they share.
#[derive(Debug, Clone, Default)]
pub struct NavMapper {
    gps_fix: Option<u8>,
    gps_sats: Option<u8>,
    gps_hdop: Option<f64>,
    ekf_ok: Option<bool>,
    battery_status_seen: bool,
}

/// Below this ground speed (m/s) the course over ground is noise and not reported.
const COG_MIN_SPEED: f64 = 0.05;

fn var_num(name: &str, v: f64) -> Reading {
    Reading::Var {
        name: name.to_string(),
        value: VarValue::Double(v),
    }
}

fn var_text(name: &str, v: impl Into<String>) -> Reading {
    Reading::Var {
        name: name.to_string(),
        value: VarValue::Text(v.into()),
    }
}

impl NavMapper {
    /// A mapper that has seen nothing.
    pub fn new() -> NavMapper {
        NavMapper::default()
    }

    /// Whether the EKF last said it has a usable absolute position (`None`: no report).
    pub fn ekf_ok(&self) -> Option<bool> {
        self.ekf_ok
    }

    /// The readings `msg` gives (none for messages that are not navigation or status).
    pub fn readings(&mut self, msg: &MavMessage) -> Vec<Reading> {
        match msg {
            MavMessage::GLOBAL_POSITION_INT(p) => self.position(p),
            MavMessage::ATTITUDE(a) => {
                let (r, p, y) = (
                    f64::from(a.roll).to_degrees(),
                    f64::from(a.pitch).to_degrees(),
                    f64::from(a.yawspeed).to_degrees(),
                );
                if !r.is_finite() || !p.is_finite() {
                    return Vec::new();
                }
                vec![Reading::Attitude(Attitude {
                    roll_deg: r,
                    pitch_deg: p,
                    yaw_rate_dps: y.is_finite().then_some(y),
                })]
            }
            MavMessage::VFR_HUD(v) => {
                let mut out = Vec::new();
                let gs = f64::from(v.groundspeed);
                if gs.is_finite() {
                    out.push(var_num("MAVLINK_GROUNDSPEED", gs));
                }
                out.push(var_num("MAVLINK_THROTTLE", f64::from(v.throttle)));
                out
            }
            MavMessage::GPS_RAW_INT(g) => {
                let fix = g.fix_type as u8;
                self.gps_fix = Some(fix);
                self.gps_sats = (g.satellites_visible != u8::MAX).then_some(g.satellites_visible);
                self.gps_hdop = (g.eph != u16::MAX).then(|| f64::from(g.eph) / 100.0);
                vec![var_num("MAVLINK_GPS_FIX_TYPE", f64::from(fix))]
            }
            MavMessage::SYS_STATUS(s) => {
                let mut out = Vec::new();
                let missing = s.onboard_control_sensors_enabled.bits()
                    & !s.onboard_control_sensors_health.bits();
                out.push(var_text(
                    "MAVLINK_SENSORS",
                    if missing == 0 {
                        "ok".to_string()
                    } else {
                        format!("unhealthy:0x{missing:x}")
                    },
                ));
                if !self.battery_status_seen && s.voltage_battery != u16::MAX {
                    out.push(Reading::Battery(Battery {
                        voltage_v: f64::from(s.voltage_battery) / 1000.0,
                        current_a: (s.current_battery != -1)
                            .then(|| f64::from(s.current_battery) / 100.0),
                        remaining_pct: (s.battery_remaining >= 0)
                            .then(|| f64::from(s.battery_remaining)),
                    }));
                }
                out
            }
            MavMessage::BATTERY_STATUS(b) => {
                self.battery_status_seen = true;
                let cells: Vec<u16> = b
                    .voltages
                    .iter()
                    .copied()
                    .take_while(|v| *v != u16::MAX)
                    .collect();
                if cells.is_empty() {
                    return Vec::new();
                }
                let volts: f64 = cells.iter().map(|v| f64::from(*v)).sum::<f64>() / 1000.0;
                vec![Reading::Battery(Battery {
                    voltage_v: volts,
                    current_a: (b.current_battery != -1)
                        .then(|| f64::from(b.current_battery) / 100.0),
                    remaining_pct: (b.battery_remaining >= 0)
                        .then(|| f64::from(b.battery_remaining)),
                })]
            }
            MavMessage::EKF_STATUS_REPORT(e) => {
                let f = e.flags.bits();
                let ok = f & EKF_NAV_FLAGS == EKF_NAV_FLAGS && f & EKF_UNINITIALIZED == 0;
                self.ekf_ok = Some(ok);
                vec![
                    var_text(
                        "MAVLINK_EKF",
                        if ok {
                            "ok".to_string()
                        } else {
                            format!("bad:0x{f:x}")
                        },
                    ),
                    var_num("MAVLINK_EKF_FLAGS", f64::from(f)),
                ]
            }
            MavMessage::STATUSTEXT(t) => {
                let text =
                    String::from_utf8_lossy(t.text.split(|b| *b == 0).next().unwrap_or_default())
                        .trim()
                        .to_string();
                vec![var_text(
                    "MAVLINK_STATUSTEXT",
                    format!("{}: {text}", severity_name(t.severity)),
                )]
            }
            _ => Vec::new(),
        }
    }

    fn position(&mut self, p: &apm::GLOBAL_POSITION_INT_DATA) -> Vec<Reading> {
        let lat = f64::from(p.lat) / 1e7;
        let lon = f64::from(p.lon) / 1e7;
        let valid = (-90.0..=90.0).contains(&lat)
            && (-180.0..=180.0).contains(&lon)
            && !(p.lat == 0 && p.lon == 0);
        let quality = if !valid || self.ekf_ok == Some(false) {
            FixQuality::NoFix
        } else {
            self.gps_fix.map(fix_quality).unwrap_or(FixQuality::Gps)
        };
        let mut out = vec![Reading::Fix(NavFix {
            lat_deg: if valid { lat } else { f64::NAN },
            lon_deg: if valid { lon } else { f64::NAN },
            alt_m: Some(f64::from(p.alt) / 1000.0),
            quality,
            sats: self.gps_sats,
            hdop: self.gps_hdop,
            utc_secs_of_day: None,
        })];
        let (vn, ve) = (f64::from(p.vx) / 100.0, f64::from(p.vy) / 100.0);
        let sog = vn.hypot(ve);
        out.push(Reading::CourseSpeed(CourseSpeed {
            cog_deg: (sog >= COG_MIN_SPEED).then(|| ve.atan2(vn).to_degrees().rem_euclid(360.0)),
            sog_mps: sog,
        }));
        if p.hdg != u16::MAX {
            out.push(Reading::Heading(Heading {
                heading_deg: (f64::from(p.hdg) / 100.0).rem_euclid(360.0),
                source: HeadingSource::Autopilot,
            }));
        }
        out
    }
}

/// The autopilot's boot time in a message that carries one (for reboot detection).
pub fn time_boot_ms(msg: &MavMessage) -> Option<u32> {
    match msg {
        MavMessage::GLOBAL_POSITION_INT(p) => Some(p.time_boot_ms),
        MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
        MavMessage::SYSTEM_TIME(t) => Some(t.time_boot_ms),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const TO: Target = Target {
        system: 1,
        component: 1,
    };

    fn hdr(seq: u8) -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        }
    }

    fn boat(custom_mode: u32, armed: bool) -> MavMessage {
        MavMessage::HEARTBEAT(apm::HEARTBEAT_DATA {
            custom_mode,
            mavtype: apm::MavType::MAV_TYPE_SURFACE_BOAT,
            autopilot: apm::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: apm::MavModeFlag::from_bits_retain(
                CUSTOM_MODE_FLAG | if armed { ARMED_FLAG } else { 0 },
            ),
            system_status: apm::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn position(lat: f64, lon: f64, vn: f64, ve: f64, hdg: u16) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(apm::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: 1000,
            lat: (lat * 1e7).round() as i32,
            lon: (lon * 1e7).round() as i32,
            alt: 1500,
            relative_alt: 0,
            vx: (vn * 100.0) as i16,
            vy: (ve * 100.0) as i16,
            vz: 0,
            hdg,
        })
    }

    #[test]
    fn frames_round_trip_in_both_versions() {
        for v in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let raw = encode(v, hdr(7), &boat(mode::GUIDED, true)).unwrap();
            let f = decode_raw(&raw).unwrap();
            assert_eq!(f.version, v);
            assert_eq!(f.header, hdr(7));
            let MavMessage::HEARTBEAT(h) = &f.msg else {
                panic!("{f:?}")
            };
            let hb = Heartbeat::from_data(h);
            assert!(hb.armed && hb.is_autopilot());
            assert_eq!(hb.mode_name(), "GUIDED");
            assert_eq!(hb.mav_type, 11);
            let d = decode_datagram(raw_bytes(&raw));
            assert_eq!(d.frames, vec![f]);
        }
    }

    #[test]
    fn v1_refuses_what_it_cannot_carry() {
        let big = MavMessage::HEARTBEAT(apm::HEARTBEAT_DATA::default());
        let h = MavHeader {
            system_id: 300,
            ..hdr(0)
        };
        assert!(matches!(
            encode(MavlinkVersion::V1, h, &big),
            Err(MavError::NotV1 { .. })
        ));
        assert!(encode(MavlinkVersion::V2, h, &big).is_ok());
    }

    #[test]
    fn our_heartbeat_is_not_an_autopilot() {
        let MavMessage::HEARTBEAT(h) = our_heartbeat() else {
            unreachable!()
        };
        let hb = Heartbeat::from_data(&h);
        assert!(!hb.is_autopilot());
        assert_eq!(hb.mav_type, 18);
        assert_eq!(hb.autopilot, 8);
    }

    #[test]
    fn targets_are_velocity_only_north_east() {
        let cmd = CourseCommand {
            heading_deg: 90.0,
            speed_mps: 1.5,
            depth_m: None,
        };
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) =
            velocity_target(&cmd, 5.0, TO, 42).unwrap()
        else {
            unreachable!()
        };
        assert_eq!(t.type_mask.bits(), 3559);
        assert_eq!(t.coordinate_frame, apm::MavFrame::MAV_FRAME_LOCAL_NED);
        assert!(t.vx.abs() < 1e-6 && (t.vy - 1.5).abs() < 1e-6, "{t:?}");
        assert_eq!(
            (t.target_system, t.target_component, t.time_boot_ms),
            (1, 1, 42)
        );
        let (h, s) = read_velocity_target(&t).unwrap();
        assert!((h - 90.0).abs() < 1e-4 && (s - 1.5).abs() < 1e-6);
        // 225°: south-west.
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) = velocity_target(
            &CourseCommand {
                heading_deg: 225.0,
                speed_mps: 2.0,
                depth_m: None,
            },
            5.0,
            TO,
            0,
        )
        .unwrap() else {
            unreachable!()
        };
        assert!(t.vx < -1.4 && t.vy < -1.4, "{t:?}");
    }

    #[test]
    fn bad_targets_are_refused() {
        for (h, s) in [
            (f64::NAN, 1.0),
            (10.0, f64::NAN),
            (f64::INFINITY, 1.0),
            (10.0, -0.1),
            (10.0, 5.01),
        ] {
            let cmd = CourseCommand {
                heading_deg: h,
                speed_mps: s,
                depth_m: None,
            };
            assert!(velocity_target(&cmd, 5.0, TO, 0).is_err(), "{h} {s}");
        }
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) = stop_target(TO, 0) else {
            unreachable!()
        };
        assert_eq!((t.vx, t.vy, t.type_mask.bits()), (0.0, 0.0, 3559));
    }

    #[test]
    fn commands_carry_their_parameters() {
        let MavMessage::COMMAND_LONG(c) = set_mode(TO, mode::GUIDED, 0) else {
            unreachable!()
        };
        assert_eq!(c.command, apm::MavCmd::MAV_CMD_DO_SET_MODE);
        assert_eq!((c.param1, c.param2), (1.0, 15.0));
        let MavMessage::COMMAND_LONG(c) = arm(TO, true, 2) else {
            unreachable!()
        };
        assert_eq!((c.command as u32, c.param1, c.confirmation), (400, 1.0, 2));
        let MavMessage::COMMAND_LONG(c) = set_message_interval(TO, 33, 100_000, 0) else {
            unreachable!()
        };
        assert_eq!(
            (c.command as u32, c.param1, c.param2),
            (511, 33.0, 100_000.0)
        );
    }

    #[test]
    fn position_velocity_and_heading_become_readings() {
        let mut m = NavMapper::new();
        let r = m.readings(&position(43.8253, -70.3304, 0.0, 1.0, 9000));
        let Reading::Fix(f) = r[0] else {
            panic!("{r:?}")
        };
        assert!((f.lat_deg - 43.8253).abs() < 1e-7 && (f.lon_deg + 70.3304).abs() < 1e-7);
        assert_eq!(f.quality, FixQuality::Gps);
        assert_eq!(f.alt_m, Some(1.5));
        let Reading::CourseSpeed(c) = r[1] else {
            panic!("{r:?}")
        };
        assert!((c.sog_mps - 1.0).abs() < 1e-9);
        assert!((c.cog_deg.unwrap() - 90.0).abs() < 1e-9);
        assert_eq!(
            r[2],
            Reading::Heading(Heading {
                heading_deg: 90.0,
                source: HeadingSource::Autopilot
            })
        );
        // Unknown heading: none; at rest: no course.
        let r = m.readings(&position(43.0, -70.0, 0.0, 0.0, u16::MAX));
        assert_eq!(r.len(), 2);
        let Reading::CourseSpeed(c) = r[1] else {
            panic!()
        };
        assert_eq!(c.cog_deg, None);
        // No position yet (0, 0) is no fix.
        let r = m.readings(&position(0.0, 0.0, 0.0, 0.0, 0));
        let Reading::Fix(f) = r[0] else { panic!() };
        assert_eq!(f.quality, FixQuality::NoFix);
        assert!(f.lat_deg.is_nan());
    }

    #[test]
    fn gps_and_ekf_shape_the_fix() {
        let mut m = NavMapper::new();
        m.readings(&MavMessage::GPS_RAW_INT(apm::GPS_RAW_INT_DATA {
            fix_type: apm::GpsFixType::GPS_FIX_TYPE_RTK_FIXED,
            satellites_visible: 17,
            eph: 70,
            ..Default::default()
        }));
        let r = m.readings(&position(43.0, -70.0, 0.0, 0.0, 0));
        let Reading::Fix(f) = r[0] else { panic!() };
        assert_eq!(
            (f.quality, f.sats, f.hdop),
            (FixQuality::RtkFixed, Some(17), Some(0.7))
        );
        let r = m.readings(&MavMessage::EKF_STATUS_REPORT(
            apm::EKF_STATUS_REPORT_DATA {
                flags: apm::EkfStatusFlags::from_bits_retain(1 | 2 | 8),
                ..Default::default()
            },
        ));
        assert_eq!(
            r[0],
            Reading::Var {
                name: "MAVLINK_EKF".into(),
                value: VarValue::Text("bad:0xb".into())
            }
        );
        let r = m.readings(&position(43.0, -70.0, 0.0, 0.0, 0));
        let Reading::Fix(f) = r[0] else { panic!() };
        assert_eq!(f.quality, FixQuality::NoFix);
        m.readings(&MavMessage::EKF_STATUS_REPORT(
            apm::EKF_STATUS_REPORT_DATA {
                flags: apm::EkfStatusFlags::from_bits_retain(0x1ff),
                ..Default::default()
            },
        ));
        assert_eq!(m.ekf_ok(), Some(true));
    }

    #[test]
    fn batteries_use_battery_status_when_present() {
        let mut m = NavMapper::new();
        let sys = MavMessage::SYS_STATUS(apm::SYS_STATUS_DATA {
            voltage_battery: 15800,
            current_battery: -1,
            battery_remaining: -1,
            ..Default::default()
        });
        let r = m.readings(&sys);
        assert!(r.contains(&Reading::Battery(Battery {
            voltage_v: 15.8,
            current_a: None,
            remaining_pct: None
        })));
        let mut volts = [u16::MAX; 10];
        volts[0] = 4000;
        volts[1] = 4100;
        let r = m.readings(&MavMessage::BATTERY_STATUS(apm::BATTERY_STATUS_DATA {
            voltages: volts,
            current_battery: 250,
            battery_remaining: 80,
            ..Default::default()
        }));
        let Reading::Battery(b) = r[0] else { panic!() };
        assert!((b.voltage_v - 8.1).abs() < 1e-9);
        assert_eq!((b.current_a, b.remaining_pct), (Some(2.5), Some(80.0)));
        assert!(!m
            .readings(&sys)
            .iter()
            .any(|r| matches!(r, Reading::Battery(_))));
    }

    #[test]
    fn statustext_is_posted_with_its_severity() {
        let mut m = NavMapper::new();
        let r = m.readings(&MavMessage::STATUSTEXT(apm::STATUSTEXT_DATA {
            severity: apm::MavSeverity::MAV_SEVERITY_WARNING,
            text: "PreArm: GPS not healthy".into(),
        }));
        assert_eq!(
            r,
            vec![Reading::Var {
                name: "MAVLINK_STATUSTEXT".into(),
                value: VarValue::Text("WARNING: PreArm: GPS not healthy".into())
            }]
        );
    }

    #[test]
    fn mode_names() {
        assert_eq!(rover_mode_name(4), "HOLD");
        assert_eq!(rover_mode_name(99), "MODE_99");
        assert_eq!(rover_mode_from_name("guided"), Some(15));
        assert_eq!(rover_mode_from_name("nope"), None);
        assert!(rover_mode_is_autonomous(mode::AUTO));
        assert!(!rover_mode_is_autonomous(mode::HOLD));
    }

    fn some_message() -> impl Strategy<Value = MavMessage> {
        prop_oneof![
            (any::<u32>(), any::<bool>()).prop_map(|(m, a)| boat(m, a)),
            (
                -90.0f64..90.0,
                -180.0f64..180.0,
                -50.0f64..50.0,
                -50.0f64..50.0,
                any::<u16>()
            )
                .prop_map(|(a, b, c, d, e)| position(a, b, c, d, e)),
            (any::<f32>(), any::<f32>(), any::<u32>())
                .prop_map(|(vx, vy, t)| { velocity_message(vx, vy, TO, t) }),
            (any::<u32>(), any::<bool>(), any::<u8>()).prop_map(|(m, a, c)| if a {
                set_mode(TO, m, c)
            } else {
                arm(TO, a, c)
            }),
        ]
    }

    proptest! {
        #[test]
        fn any_message_round_trips(msg in some_message(), seq in any::<u8>(), v2 in any::<bool>()) {
            let v = if v2 { MavlinkVersion::V2 } else { MavlinkVersion::V1 };
            let raw = encode(v, hdr(seq), &msg).unwrap();
            let f = decode_raw(&raw).unwrap();
            // NaN payloads compare unequal; compare the bytes re-encoded instead.
            let again = encode(v, hdr(seq), &f.msg).unwrap();
            prop_assert_eq!(raw_bytes(&raw), raw_bytes(&again));
        }

        #[test]
        fn garbage_never_panics_and_frames_survive_it(
            junk in proptest::collection::vec(any::<u8>(), 0..300),
            msgs in proptest::collection::vec(some_message(), 1..5),
        ) {
            let mut m = NavMapper::new();
            for f in decode_datagram(&junk).frames {
                let _ = m.readings(&f.msg);
            }
            // Frames after garbage are all found (garbage free of start bytes so that it
            // cannot swallow a frame as a bogus length).
            let clean: Vec<u8> = junk.into_iter().filter(|b| *b != 0xFD && *b != 0xFE).collect();
            let mut bytes = clean.clone();
            for (i, msg) in msgs.iter().enumerate() {
                let raw = encode(MavlinkVersion::V2, hdr(i as u8), msg).unwrap();
                bytes.extend_from_slice(raw_bytes(&raw));
            }
            let d = decode_datagram(&bytes);
            prop_assert_eq!(d.frames.len(), msgs.len());
        }

        #[test]
        fn every_chunk_of_a_stream_decodes_to_the_same_frames(
            msgs in proptest::collection::vec(some_message(), 1..6),
            chunk in 1usize..64,
        ) {
            let mut bytes = Vec::new();
            for (i, msg) in msgs.iter().enumerate() {
                let v = if i % 2 == 0 { MavlinkVersion::V2 } else { MavlinkVersion::V1 };
                bytes.extend_from_slice(raw_bytes(&encode(v, hdr(i as u8), msg).unwrap()));
            }
            // The crate's reader over a source that yields `chunk` bytes per read.
            struct Chunks<'a>(&'a [u8], usize);
            impl std::io::Read for Chunks<'_> {
                fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                    let n = self.1.min(buf.len()).min(self.0.len());
                    buf[..n].copy_from_slice(&self.0[..n]);
                    self.0 = &self.0[n..];
                    Ok(n)
                }
            }
            let mut r = mavlink::MavlinkReader::new(Chunks(&bytes, chunk));
            let mut n = 0;
            while let Ok(raw) = r.read_any_raw_message::<MavMessage>() {
                prop_assert!(decode_raw(&raw).is_ok());
                n += 1;
            }
            prop_assert_eq!(n, msgs.len());
        }
    }
}
