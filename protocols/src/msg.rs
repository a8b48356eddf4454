//! The typed vehicle messages that travel between drivers and the daemon (STYLE §2.3,
//! platforms spec §1e): what a device *reports* ([`Reading`]) and what the back seat
//! *asks* of the vehicle ([`Setpoint`], [`Request`]).
//!
//! Drivers decode their protocol into these types and never see the bus; the daemon's
//! platform adapter turns readings into the standard MOOS variables (`NAV_LAT`, `NAV_X`,
//! `NAV_HEADING`, ...) using the mission's datum, and turns the helm's and controller's
//! outputs into setpoints. Units are in the field names (`_deg`, `_mps`, `_m`, ...).
//! Angles are degrees; headings and courses are true, clockwise from north, in [0, 360).
//!
//! Everything here is plain data (no IO, no clock): a reading carries no time of its own
//! unless the device sent one; the adapter stamps the time it arrived.

use std::fmt;

/// GNSS fix quality, as GGA's quality field gives it (platforms spec §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FixQuality {
    /// No fix: the position is not navigation.
    #[default]
    NoFix,
    /// Autonomous GNSS.
    Gps,
    /// Differential GNSS (SBAS, DGPS).
    Dgps,
    /// PPS / precise.
    Pps,
    /// RTK, fixed integers.
    RtkFixed,
    /// RTK, float.
    RtkFloat,
    /// Dead reckoning (estimated).
    DeadReckoning,
    /// Manual input.
    Manual,
    /// Simulated (a twin, a simulator).
    Simulation,
}

impl FixQuality {
    /// From GGA's numeric quality (0–8); other values are `None`.
    pub fn from_gga(q: u8) -> Option<FixQuality> {
        Some(match q {
            0 => FixQuality::NoFix,
            1 => FixQuality::Gps,
            2 => FixQuality::Dgps,
            3 => FixQuality::Pps,
            4 => FixQuality::RtkFixed,
            5 => FixQuality::RtkFloat,
            6 => FixQuality::DeadReckoning,
            7 => FixQuality::Manual,
            8 => FixQuality::Simulation,
            _ => return None,
        })
    }

    /// GGA's numeric quality.
    pub fn gga_code(self) -> u8 {
        match self {
            FixQuality::NoFix => 0,
            FixQuality::Gps => 1,
            FixQuality::Dgps => 2,
            FixQuality::Pps => 3,
            FixQuality::RtkFixed => 4,
            FixQuality::RtkFloat => 5,
            FixQuality::DeadReckoning => 6,
            FixQuality::Manual => 7,
            FixQuality::Simulation => 8,
        }
    }

    /// Whether a position of this quality may be used as navigation (not `NoFix`).
    pub fn is_fix(self) -> bool {
        self != FixQuality::NoFix
    }
}

/// A position fix.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavFix {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres, when known.
    pub alt_m: Option<f64>,
    /// Fix quality.
    pub quality: FixQuality,
    /// Satellites used, when known.
    pub sats: Option<u8>,
    /// Horizontal dilution of precision, when known.
    pub hdop: Option<f64>,
    /// The device's UTC time of the fix, seconds since midnight, when it sent one.
    pub utc_secs_of_day: Option<f64>,
}

/// Course and speed over ground.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CourseSpeed {
    /// Course over ground, degrees true (`None` when the device gave none, e.g. at rest).
    pub cog_deg: Option<f64>,
    /// Speed over ground, m/s.
    pub sog_mps: f64,
}

/// Where a heading came from (posted as `NAV_HEADING_SOURCE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HeadingSource {
    /// NMEA HDT (gyro or dual-antenna GNSS).
    Hdt,
    /// NMEA HDG (magnetic sensor corrected by deviation and variation).
    Hdg,
    /// NMEA THS.
    Ths,
    /// Course over ground (only above a speed threshold).
    Cog,
    /// An IMU / AHRS.
    Imu,
    /// A vendor front seat's own estimate.
    FrontSeat,
    /// An autopilot's estimate (MAVLink).
    Autopilot,
    /// A simulator.
    Sim,
}

impl HeadingSource {
    /// The name posted in `NAV_HEADING_SOURCE`.
    pub fn as_str(self) -> &'static str {
        match self {
            HeadingSource::Hdt => "hdt",
            HeadingSource::Hdg => "hdg",
            HeadingSource::Ths => "ths",
            HeadingSource::Cog => "cog",
            HeadingSource::Imu => "imu",
            HeadingSource::FrontSeat => "frontseat",
            HeadingSource::Autopilot => "autopilot",
            HeadingSource::Sim => "sim",
        }
    }
}

impl fmt::Display for HeadingSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A true heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    /// Degrees true, [0, 360).
    pub heading_deg: f64,
    /// Where it came from.
    pub source: HeadingSource,
}

/// Attitude and rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Attitude {
    /// Roll, degrees, positive starboard down.
    pub roll_deg: f64,
    /// Pitch, degrees, positive bow up.
    pub pitch_deg: f64,
    /// Yaw rate, degrees/s, positive clockwise, when known.
    pub yaw_rate_dps: Option<f64>,
}

/// Depth below the surface (0 for a surface vehicle).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Depth {
    /// Metres, positive down.
    pub depth_m: f64,
}

/// Battery or power-bus state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Battery {
    /// Volts.
    pub voltage_v: f64,
    /// Amps drawn, when known.
    pub current_a: Option<f64>,
    /// Remaining charge, percent, when known.
    pub remaining_pct: Option<f64>,
}

/// One thruster's (ESC's) report.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThrusterStatus {
    /// Thruster index (the mixer's, e.g. 0 = left, 1 = right).
    pub index: u8,
    /// Shaft speed, revolutions per minute (signed), when known.
    pub rpm: Option<f64>,
    /// Supply voltage, V.
    pub voltage_v: Option<f64>,
    /// Current, A.
    pub current_a: Option<f64>,
    /// Temperature, °C.
    pub temp_c: Option<f64>,
    /// The device's error counter, when it has one.
    pub error_count: Option<u32>,
    /// Power as a percentage of the ESC's rating, when known.
    pub power_pct: Option<f64>,
}

/// The front seat's own state (Goby's `FrontSeatState`, platforms spec §1c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FrontSeatState {
    /// No link to the vehicle.
    #[default]
    NotConnected,
    /// Connected, not accepting commands from the back seat.
    Idle,
    /// The back seat may command.
    AcceptingCommands,
    /// The front seat runs its own mission (the back seat may not command).
    InControl,
}

impl FrontSeatState {
    /// The name used in status posts.
    pub fn as_str(self) -> &'static str {
        match self {
            FrontSeatState::NotConnected => "NOT_CONNECTED",
            FrontSeatState::Idle => "IDLE",
            FrontSeatState::AcceptingCommands => "ACCEPTING_COMMANDS",
            FrontSeatState::InControl => "IN_CONTROL",
        }
    }
}

impl fmt::Display for FrontSeatState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a platform's driver says about whether the back seat may command.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrontSeatStatus {
    /// The front seat's state.
    pub state: FrontSeatState,
    /// The front seat has been ignoring our commands (e.g. Bluefin's ACK demerits).
    pub ignoring_commands: bool,
    /// Why, in words (posted with state changes), e.g. `mode HOLD`, `control revoked`.
    pub detail: String,
}

/// The state of a driver's link to its device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LinkState {
    /// Opening or reconnecting.
    Connecting,
    /// Open and receiving.
    Up,
    /// Lost; the driver retries with backoff.
    Down,
}

impl LinkState {
    /// The name used in health posts.
    pub fn as_str(self) -> &'static str {
        match self {
            LinkState::Connecting => "connecting",
            LinkState::Up => "up",
            LinkState::Down => "down",
        }
    }
}

/// A driver's periodic account of its link (posted as its health variable).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkHealth {
    /// Link state.
    pub state: LinkState,
    /// Messages (sentences, frames) decoded since the driver started.
    pub rx_ok: u64,
    /// Messages rejected (bad checksum, malformed, overlong) since the driver started.
    pub rx_errors: u64,
    /// Messages sent since the driver started.
    pub tx: u64,
    /// Reconnections since the driver started.
    pub reconnects: u64,
    /// The last problem, in words (empty when none).
    pub detail: String,
}

impl LinkHealth {
    /// A fresh account in `state`.
    pub fn new(state: LinkState) -> LinkHealth {
        LinkHealth {
            state,
            rx_ok: 0,
            rx_errors: 0,
            tx: 0,
            reconnects: 0,
            detail: String::new(),
        }
    }
}

/// A value for a named variable a driver wants published as it is.
#[derive(Debug, Clone, PartialEq)]
pub enum VarValue {
    /// A number.
    Double(f64),
    /// Text.
    Text(String),
}

/// Something a device reported.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading {
    /// A position fix.
    Fix(NavFix),
    /// Course and speed over ground.
    CourseSpeed(CourseSpeed),
    /// A true heading.
    Heading(Heading),
    /// Attitude.
    Attitude(Attitude),
    /// Depth.
    Depth(Depth),
    /// Battery.
    Battery(Battery),
    /// One thruster's report.
    Thruster(ThrusterStatus),
    /// The front seat's state.
    FrontSeat(FrontSeatStatus),
    /// The link's health.
    Link(LinkHealth),
    /// A named variable to publish as it is (`GPS_HDOP`, `MAVLINK_STATUSTEXT`, ...).
    Var {
        /// Variable name.
        name: String,
        /// Its value.
        value: VarValue,
    },
}

/// What the actuators should do now. A driver keeps sending the latest setpoint at its
/// own rate; [`Setpoint::Stop`] is the safe state (zero thrust, neutral rudder, or a
/// zero-velocity target) that every driver must understand.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Setpoint {
    /// Zero thrust, neutral actuators: the safe state.
    #[default]
    Stop,
    /// Per-thruster commands for platforms without an autopilot (from the mixer).
    Thrust(ThrustCommand),
    /// Course, speed (and depth) for platforms that run their own loops (an autopilot, a
    /// vendor front seat).
    Course(CourseCommand),
}

impl Setpoint {
    /// Whether this setpoint asks for no motion (a stop, or all-zero commands).
    pub fn is_stop(&self) -> bool {
        match self {
            Setpoint::Stop => true,
            Setpoint::Thrust(t) => t.thrusters.iter().all(|v| *v == 0.0),
            Setpoint::Course(c) => c.speed_mps == 0.0,
        }
    }
}

/// Normalised actuator commands.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ThrustCommand {
    /// Per thruster, −1 (full reverse) … 1 (full ahead), by thruster index.
    pub thrusters: Vec<f64>,
    /// Per rudder or steerable drive, −1 (full port) … 1 (full starboard), by index.
    pub rudders: Vec<f64>,
}

/// A course/speed/depth target.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CourseCommand {
    /// Desired heading, degrees true.
    pub heading_deg: f64,
    /// Desired speed, m/s.
    pub speed_mps: f64,
    /// Desired depth, m (underwater vehicles), when the helm decides depth.
    pub depth_m: Option<f64>,
}

/// A one-off request to the vehicle, beside the continuous setpoint.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// The mission was deployed: a driver that is configured to do so takes control (for
    /// example: switch an autopilot to GUIDED and arm it).
    Deploy,
    /// The back seat gives control back (all-stop, manual override, helm PARK, shutdown):
    /// a driver configured to do so hands over (e.g. switch to HOLD).
    Release {
        /// Why, in words.
        reason: String,
    },
    /// Abort the mission on the front seat (vendor abort sentence), with the reason.
    Abort {
        /// Why, in words.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gga_codes_round_trip() {
        for q in 0..=8u8 {
            let f = FixQuality::from_gga(q).unwrap();
            assert_eq!(f.gga_code(), q);
            assert_eq!(f.is_fix(), q != 0);
        }
        assert_eq!(FixQuality::from_gga(9), None);
    }

    #[test]
    fn stop_setpoints() {
        assert!(Setpoint::Stop.is_stop());
        assert!(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.0, 0.0],
            rudders: vec![0.3],
        })
        .is_stop());
        assert!(!Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.0, 0.1],
            rudders: vec![],
        })
        .is_stop());
        assert!(!Setpoint::Course(CourseCommand {
            heading_deg: 10.0,
            speed_mps: 1.0,
            depth_m: None
        })
        .is_stop());
    }
}
