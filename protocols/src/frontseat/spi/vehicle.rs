//! Sentences from the vehicle (talker `CP` on the Heron, `BF` on the Bluefin; platforms
//! spec §1a and §1b), decoded and encoded. Field numbers are 1-based after the address,
//! as in the spec's tables and Goby's parsers.
//!
//! ```text
//! NVG  time,lat,N/S,lon,E/W,quality,altitude,depth,heading,roll,pitch,nav time   (12)
//! NVR  time,v east,v north,v down,pitch rate,roll rate,yaw rate                   (7)
//! IMU  time,wx,wy,wz,ax,ay,az                       (sea frame: x fwd, y stbd, z down)
//! RCM  time,compass id,heading (magnetic),pitch,roll,IMU time                      (6)
//! RBS  time,V,V,V,0                                   heron_nmea's layout          (5)
//!      time,battery id,stack V,min cell V,max cell V,temperature  iM300's layout   (6)
//! ALT  time,lights 1/0                 RCS  time,RC mode,throttle,rotation,enable
//! TIME time                            SHT  time (the vehicle is shutting down)
//! ACK  time,acked id,its time,behavior insert id,status,future use,description    (7)
//! MIS  time,mission,status (… "Running" …),…       MSC  time,arbitrary text
//! CTL  time,0/1 (SPI 1.10+)                        RVL  time,thruster RPM,speed
//! DVL  time,vx,vy,vz,range 1-4,temperature,DVL time                               (10)
//! CTD  time,conductivity µS/cm,temperature °C,pressure kPa,data time              (5)
//! BOY  time,status,error,debug text,buoyancy N     TRM  time,status,error,debug,pitch,roll
//! MBS/MBE  time,dive file,behavior number (deprecated),payload behavior id,behavior type
//! ```
//! Coordinates are read with the tolerant DDMM reader (minutes are the two digits left of
//! the point: the Heron's unpadded `7105.28` is 71°05.28'), unlike Goby's fixed-width one.

use super::out::Out;
use super::{Side, Style, Talkers};
use crate::nmea0183::{Axis, Error, FieldCount, Reader, Time};

/// `NVG`: the navigation solution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Nvg {
    /// Time of the message.
    pub time: Option<Time>,
    /// Latitude, degrees north.
    pub lat_deg: Option<f64>,
    /// Longitude, degrees east.
    pub lon_deg: Option<f64>,
    /// Position quality (1 = GPS; the Heron always sends 1).
    pub quality: Option<u32>,
    /// Altitude above the bottom, m (0 or empty on a surface vehicle).
    pub altitude_m: Option<f64>,
    /// Depth, m.
    pub depth_m: Option<f64>,
    /// Heading, degrees true.
    pub heading_deg: Option<f64>,
    /// Roll, degrees.
    pub roll_deg: Option<f64>,
    /// Pitch, degrees.
    pub pitch_deg: Option<f64>,
    /// Time of the navigation solution.
    pub nav_time: Option<Time>,
}

/// `NVR`: velocities and rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Nvr {
    /// Time of the message.
    pub time: Option<Time>,
    /// East velocity, m/s.
    pub east_mps: Option<f64>,
    /// North velocity, m/s.
    pub north_mps: Option<f64>,
    /// Down velocity, m/s.
    pub down_mps: Option<f64>,
    /// Pitch rate, deg/s.
    pub pitch_rate_dps: Option<f64>,
    /// Roll rate, deg/s.
    pub roll_rate_dps: Option<f64>,
    /// Yaw rate, deg/s.
    pub yaw_rate_dps: Option<f64>,
}

impl Nvr {
    /// Speed over ground, √(vN² + vE²), when both are given.
    pub fn speed_mps(&self) -> Option<f64> {
        Some(self.north_mps?.hypot(self.east_mps?))
    }
}

/// `IMU`: angular velocity and linear acceleration (sea frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Imu {
    /// Time of the message.
    pub time: Option<Time>,
    /// Angular velocity x, y, z, deg/s.
    pub gyro_dps: [Option<f64>; 3],
    /// Linear acceleration x, y, z, m/s².
    pub accel_mps2: [Option<f64>; 3],
}

/// `RCM`: raw compass.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rcm {
    /// Time of the message.
    pub time: Option<Time>,
    /// Compass id.
    pub compass_id: Option<u32>,
    /// Heading, degrees magnetic.
    pub heading_deg: Option<f64>,
    /// Pitch, degrees.
    pub pitch_deg: Option<f64>,
    /// Roll, degrees.
    pub roll_deg: Option<f64>,
    /// IMU time.
    pub imu_time: Option<Time>,
}

/// `RBS`: battery, in either of its two layouts (§1a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rbs {
    /// heron_nmea's five fields: time, three voltages, 0.
    Short {
        /// Time of the message.
        time: Option<Time>,
        /// The three voltages (fields 2–4).
        volts: [Option<f64>; 3],
        /// Field 5 (always 0).
        spare: Option<f64>,
    },
    /// iM300's six fields: time, battery id, stack, min cell, max cell, temperature.
    Long {
        /// Time of the message.
        time: Option<Time>,
        /// Battery id.
        battery_id: Option<u32>,
        /// Stack voltage, V.
        stack_v: Option<f64>,
        /// Lowest cell, V.
        min_cell_v: Option<f64>,
        /// Highest cell, V.
        max_cell_v: Option<f64>,
        /// Temperature, °C.
        temp_c: Option<f64>,
    },
}

impl Rbs {
    /// The battery voltage: field 3, as iM300 reads it, in either layout.
    pub fn voltage(&self) -> Option<f64> {
        match self {
            Rbs::Short { volts, .. } => volts[1],
            Rbs::Long { stack_v, .. } => *stack_v,
        }
    }
}

/// `RCS`: the RC link.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rcs {
    /// Time of the message.
    pub time: Option<Time>,
    /// RC mode: 0 inactive, 3 the RC transmitter drives.
    pub mode: Option<u32>,
    /// Throttle PWM.
    pub throttle_pwm: Option<f64>,
    /// Rotation PWM.
    pub rotation_pwm: Option<f64>,
    /// RC enable.
    pub enable: Option<u32>,
}

impl Rcs {
    /// Whether a person with the RC transmitter is driving (mode 3).
    pub fn rc_active(&self) -> bool {
        self.mode == Some(3)
    }
}

/// `ACK` status (field 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AckStatus {
    /// 0: invalid request.
    Invalid,
    /// 1: processed, unsuccessfully.
    Failed,
    /// 2: processed successfully.
    Done,
    /// 3: pending; a final ACK follows.
    Pending,
}

impl AckStatus {
    fn from_code(c: u32) -> Option<AckStatus> {
        Some(match c {
            0 => AckStatus::Invalid,
            1 => AckStatus::Failed,
            2 => AckStatus::Done,
            3 => AckStatus::Pending,
            _ => return None,
        })
    }

    /// The code on the wire.
    pub fn code(self) -> u32 {
        match self {
            AckStatus::Invalid => 0,
            AckStatus::Failed => 1,
            AckStatus::Done => 2,
            AckStatus::Pending => 3,
        }
    }
}

/// `ACK`: the vehicle acknowledges one of our sentences.
#[derive(Debug, Clone, PartialEq)]
pub struct Ack {
    /// Time of the message.
    pub time: Option<Time>,
    /// The acknowledged sentence's three-letter id (`RMB`, `LOG`, ...).
    pub acked: String,
    /// The time field of the acknowledged sentence.
    pub acked_time: Option<Time>,
    /// Behavior insert id.
    pub behavior_id: Option<u32>,
    /// Status.
    pub status: AckStatus,
    /// Field 6 (future use), as sent.
    pub future: String,
    /// Description (why it failed).
    pub description: String,
}

/// `MIS`: mission status.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mis {
    /// Time of the message.
    pub time: Option<Time>,
    /// Field 2 (the mission).
    pub mission: String,
    /// Field 3 (the status: the payload behavior runs when it contains `Running`).
    pub status: String,
    /// Any further fields, as sent.
    pub rest: Vec<String>,
}

impl Mis {
    /// Whether field 3 says the mission is running.
    pub fn running(&self) -> bool {
        self.status.contains("Running")
    }
}

/// `DVL`: raw DVL data.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dvl {
    /// Time of the message.
    pub time: Option<Time>,
    /// Velocity x (forward), y (starboard), z (down), m/s.
    pub velocity_mps: [Option<f64>; 3],
    /// Beam ranges, m.
    pub ranges_m: [Option<f64>; 4],
    /// Temperature, °C.
    pub temp_c: Option<f64>,
    /// Time of the DVL data.
    pub dvl_time: Option<Time>,
}

/// `CTD` (both ways): conductivity, temperature, pressure.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ctd {
    /// Time of the message.
    pub time: Option<Time>,
    /// Conductivity (µS/cm from the vehicle; Goby sends S/m to it).
    pub conductivity: Option<f64>,
    /// Temperature, °C.
    pub temp_c: Option<f64>,
    /// Pressure, kPa.
    pub pressure_kpa: Option<f64>,
    /// Time of the sample.
    pub data_time: Option<Time>,
}

/// `BOY` and `TRM` status: time, status, error, debug text, then the values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DeviceStatus {
    /// Time of the message.
    pub time: Option<Time>,
    /// Status code.
    pub status: Option<i64>,
    /// Error code.
    pub error: Option<i64>,
    /// Debug text.
    pub debug: String,
    /// The values: buoyancy (N) for BOY; pitch and roll trim (deg) for TRM.
    pub values: Vec<Option<f64>>,
}

/// `MBS` / `MBE`: a behavior began or ended.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Behavior {
    /// Time of the message.
    pub time: Option<Time>,
    /// Current dive file.
    pub dive_file: String,
    /// Behavior number (deprecated).
    pub number: Option<i64>,
    /// Payload behavior identifier.
    pub payload_id: Option<i64>,
    /// Behavior type.
    pub kind: String,
}

/// A sentence from the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub enum FromVehicle {
    /// Navigation.
    Nvg(Nvg),
    /// Velocities and rates.
    Nvr(Nvr),
    /// IMU.
    Imu(Imu),
    /// Raw compass.
    Rcm(Rcm),
    /// Battery.
    Rbs(Rbs),
    /// Lights (`ALT`): time, lights on.
    Alt {
        /// Time of the message.
        time: Option<Time>,
        /// Lights on.
        lights: Option<bool>,
    },
    /// The RC link.
    Rcs(Rcs),
    /// Time (`TIME`).
    Time(Option<Time>),
    /// Acknowledgement.
    Ack(Ack),
    /// Mission status.
    Mis(Mis),
    /// Payload mission command (`MSC`): arbitrary text.
    Msc {
        /// Time of the message.
        time: Option<Time>,
        /// The text (fields 2… joined by commas).
        text: String,
    },
    /// Back-seat control (`CTL`, SPI 1.10+): true grants, false revokes.
    Ctl {
        /// Time of the message.
        time: Option<Time>,
        /// Control granted.
        control: bool,
    },
    /// Raw vehicle speed (`RVL`).
    Rvl {
        /// Time of the message.
        time: Option<Time>,
        /// Thruster RPM.
        rpm: Option<f64>,
        /// Speed from the RPM table, m/s (may be empty).
        speed_mps: Option<f64>,
    },
    /// DVL.
    Dvl(Dvl),
    /// CTD.
    Ctd(Ctd),
    /// Buoyancy status (`BOY`).
    Boy(DeviceStatus),
    /// Trim status (`TRM`).
    Trm(DeviceStatus),
    /// Behavior begins (`MBS`).
    Mbs(Behavior),
    /// Behavior ends (`MBE`).
    Mbe(Behavior),
    /// The vehicle is shutting down (`SHT`).
    Sht(Option<Time>),
}

/// The sentence types decoded from the vehicle, as on the wire.
pub const VEHICLE_KINDS: &[&str] = &[
    "NVG", "NVR", "IMU", "RCM", "RBS", "ALT", "RCS", "TIME", "ACK", "MIS", "MSC", "CTL", "RVL",
    "DVL", "CTD", "BOY", "TRM", "MBS", "MBE", "SHT",
];

fn text_of(b: &[u8]) -> String {
    // Fields were checked to be printable ASCII by the line parser.
    String::from_utf8_lossy(b).into_owned()
}

fn opt_time(r: &mut Reader<'_>) -> Option<Time> {
    r.time()
}

fn bool01(r: &mut Reader<'_>, name: &'static str) -> Option<bool> {
    match r.raw() {
        b"" => None,
        b"1" => Some(true),
        b"0" => Some(false),
        f if f.eq_ignore_ascii_case(b"true") => Some(true),
        f if f.eq_ignore_ascii_case(b"false") => Some(false),
        _ => {
            r.fail(name);
            None
        }
    }
}

fn int(r: &mut Reader<'_>, name: &'static str) -> Option<i64> {
    r.int(name, i32::MIN..=i32::MAX).map(i64::from)
}

/// Every field after `skip` (already taken) as text.
fn fields_from(data: Option<&[u8]>, skip: usize) -> Vec<String> {
    match data {
        None => Vec::new(),
        Some(d) => d.split(|&b| b == b',').skip(skip).map(text_of).collect(),
    }
}

fn field_count(data: Option<&[u8]>) -> usize {
    data.map_or(0, |d| 1 + d.iter().filter(|&&b| b == b',').count())
}

fn check_count(
    sentence: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
    min: usize,
    max: usize,
) -> Result<(), Error> {
    let found = field_count(data);
    if count == FieldCount::Strict && (found < min || found > max) {
        return Err(Error::FieldCount {
            sentence,
            found,
            min,
            max,
        });
    }
    Ok(())
}

impl FromVehicle {
    /// Decode the fields of a vehicle sentence of type `kind`; `None` if `kind` is not one
    /// of [`VEHICLE_KINDS`].
    pub fn decode(
        kind: &[u8],
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Option<Result<FromVehicle, Error>> {
        Some(match kind {
            b"NVG" => decode_nvg(data, count),
            b"NVR" => {
                let mut r = Reader::new("NVR", data);
                let v = Nvr {
                    time: opt_time(&mut r),
                    east_mps: r.f64("east velocity"),
                    north_mps: r.f64("north velocity"),
                    down_mps: r.f64("down velocity"),
                    pitch_rate_dps: r.f64("pitch rate"),
                    roll_rate_dps: r.f64("roll rate"),
                    yaw_rate_dps: r.f64("yaw rate"),
                };
                r.finish(count, 7, 7).map(|()| FromVehicle::Nvr(v))
            }
            b"IMU" => {
                let mut r = Reader::new("IMU", data);
                let v = Imu {
                    time: opt_time(&mut r),
                    gyro_dps: [
                        r.f64("angular velocity x"),
                        r.f64("angular velocity y"),
                        r.f64("angular velocity z"),
                    ],
                    accel_mps2: [
                        r.f64("acceleration x"),
                        r.f64("acceleration y"),
                        r.f64("acceleration z"),
                    ],
                };
                r.finish(count, 7, 7).map(|()| FromVehicle::Imu(v))
            }
            b"RCM" => {
                let mut r = Reader::new("RCM", data);
                let v = Rcm {
                    time: opt_time(&mut r),
                    compass_id: r.uint("compass id", u32::MAX),
                    heading_deg: r.f64("heading"),
                    pitch_deg: r.f64("pitch"),
                    roll_deg: r.f64("roll"),
                    imu_time: r.time(),
                };
                r.finish(count, 6, 6).map(|()| FromVehicle::Rcm(v))
            }
            b"RBS" => decode_rbs(data, count),
            b"ALT" => {
                let mut r = Reader::new("ALT", data);
                let time = opt_time(&mut r);
                let lights = bool01(&mut r, "lights");
                r.finish(count, 2, 2)
                    .map(|()| FromVehicle::Alt { time, lights })
            }
            b"RCS" => {
                let mut r = Reader::new("RCS", data);
                let v = Rcs {
                    time: opt_time(&mut r),
                    mode: r.uint("RC mode", u32::MAX),
                    throttle_pwm: r.f64("throttle"),
                    rotation_pwm: r.f64("rotation"),
                    enable: r.uint("RC enable", u32::MAX),
                };
                r.finish(count, 5, 5).map(|()| FromVehicle::Rcs(v))
            }
            b"TIME" => {
                let mut r = Reader::new("TIME", data);
                let t = opt_time(&mut r);
                r.finish(count, 1, 1).map(|()| FromVehicle::Time(t))
            }
            b"SHT" => {
                let mut r = Reader::new("SHT", data);
                let t = opt_time(&mut r);
                // Anything after the time is kept by no one; allow it.
                r.finish(count, 1, 16).map(|()| FromVehicle::Sht(t))
            }
            b"ACK" => decode_ack(data, count),
            b"MIS" => (|| {
                check_count("MIS", data, count, 3, 32)?;
                let mut r = Reader::new("MIS", data);
                let time = opt_time(&mut r);
                let mission = text_of(r.raw());
                let status = text_of(r.raw());
                r.finish(FieldCount::Lenient, 0, 0)?;
                Ok(FromVehicle::Mis(Mis {
                    time,
                    mission,
                    status,
                    rest: fields_from(data, 3),
                }))
            })(),
            b"MSC" => (|| {
                check_count("MSC", data, count, 2, 64)?;
                let mut r = Reader::new("MSC", data);
                let time = opt_time(&mut r);
                r.finish(FieldCount::Lenient, 0, 0)?;
                Ok(FromVehicle::Msc {
                    time,
                    text: fields_from(data, 1).join(","),
                })
            })(),
            b"CTL" => {
                let mut r = Reader::new("CTL", data);
                let time = opt_time(&mut r);
                let control = bool01(&mut r, "control");
                match (r.finish(count, 2, 2), control) {
                    (Ok(()), Some(control)) => Ok(FromVehicle::Ctl { time, control }),
                    (Err(e), _) => Err(e),
                    (Ok(()), None) => Err(Error::BadField {
                        sentence: "CTL",
                        index: 2,
                        name: "control",
                    }),
                }
            }
            b"RVL" => {
                let mut r = Reader::new("RVL", data);
                let time = opt_time(&mut r);
                let rpm = r.f64("thruster RPM");
                let speed_mps = r.f64("speed");
                r.finish(count, 3, 3).map(|()| FromVehicle::Rvl {
                    time,
                    rpm,
                    speed_mps,
                })
            }
            b"DVL" => {
                let mut r = Reader::new("DVL", data);
                let v = Dvl {
                    time: opt_time(&mut r),
                    velocity_mps: [
                        r.f64("x velocity"),
                        r.f64("y velocity"),
                        r.f64("z velocity"),
                    ],
                    ranges_m: [
                        r.f64("beam 1 range"),
                        r.f64("beam 2 range"),
                        r.f64("beam 3 range"),
                        r.f64("beam 4 range"),
                    ],
                    temp_c: r.f64("temperature"),
                    dvl_time: r.time(),
                };
                r.finish(count, 10, 10).map(|()| FromVehicle::Dvl(v))
            }
            b"CTD" => decode_ctd("CTD", data, count).map(FromVehicle::Ctd),
            b"BOY" => decode_status("BOY", data, count, 1).map(FromVehicle::Boy),
            b"TRM" => decode_status("TRM", data, count, 2).map(FromVehicle::Trm),
            b"MBS" => decode_behavior("MBS", data, count).map(FromVehicle::Mbs),
            b"MBE" => decode_behavior("MBE", data, count).map(FromVehicle::Mbe),
            _ => return None,
        })
    }

    /// The sentence type on the wire (`NVG`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            FromVehicle::Nvg(_) => "NVG",
            FromVehicle::Nvr(_) => "NVR",
            FromVehicle::Imu(_) => "IMU",
            FromVehicle::Rcm(_) => "RCM",
            FromVehicle::Rbs(_) => "RBS",
            FromVehicle::Alt { .. } => "ALT",
            FromVehicle::Rcs(_) => "RCS",
            FromVehicle::Time(_) => "TIME",
            FromVehicle::Ack(_) => "ACK",
            FromVehicle::Mis(_) => "MIS",
            FromVehicle::Msc { .. } => "MSC",
            FromVehicle::Ctl { .. } => "CTL",
            FromVehicle::Rvl { .. } => "RVL",
            FromVehicle::Dvl(_) => "DVL",
            FromVehicle::Ctd(_) => "CTD",
            FromVehicle::Boy(_) => "BOY",
            FromVehicle::Trm(_) => "TRM",
            FromVehicle::Mbs(_) => "MBS",
            FromVehicle::Mbe(_) => "MBE",
            FromVehicle::Sht(_) => "SHT",
        }
    }

    /// Append the sentence with the vehicle's talker of `talkers` (checksum and CRLF
    /// included). Free text is cleaned of bytes a field cannot carry.
    pub fn encode(&self, talkers: &Talkers, style: Style, out: &mut Vec<u8>) {
        let mut o = Out::begin(out, talkers, Side::Vehicle, self.kind());
        match self {
            FromVehicle::Nvg(v) => {
                o.time(v.time);
                o.coord(v.lat_deg, Axis::Lat, style.pad_coords);
                o.coord(v.lon_deg, Axis::Lon, style.pad_coords);
                o.uint(v.quality.map(u64::from));
                o.num(v.altitude_m);
                o.num(v.depth_m);
                o.num(v.heading_deg);
                o.num(v.roll_deg);
                o.num(v.pitch_deg);
                o.time(v.nav_time);
            }
            FromVehicle::Nvr(v) => {
                o.time(v.time);
                for x in [
                    v.east_mps,
                    v.north_mps,
                    v.down_mps,
                    v.pitch_rate_dps,
                    v.roll_rate_dps,
                    v.yaw_rate_dps,
                ] {
                    o.num(x);
                }
            }
            FromVehicle::Imu(v) => {
                o.time(v.time);
                for x in v.gyro_dps.iter().chain(v.accel_mps2.iter()) {
                    o.num(*x);
                }
            }
            FromVehicle::Rcm(v) => {
                o.time(v.time);
                o.uint(v.compass_id.map(u64::from));
                o.num(v.heading_deg);
                o.num(v.pitch_deg);
                o.num(v.roll_deg);
                o.time(v.imu_time);
            }
            FromVehicle::Rbs(Rbs::Short { time, volts, spare }) => {
                o.time(*time);
                for v in volts {
                    o.num(*v);
                }
                o.num(*spare);
            }
            FromVehicle::Rbs(Rbs::Long {
                time,
                battery_id,
                stack_v,
                min_cell_v,
                max_cell_v,
                temp_c,
            }) => {
                o.time(*time);
                o.uint(battery_id.map(u64::from));
                for v in [stack_v, min_cell_v, max_cell_v, temp_c] {
                    o.num(*v);
                }
            }
            FromVehicle::Alt { time, lights } => {
                o.time(*time);
                o.uint(lights.map(u64::from));
            }
            FromVehicle::Rcs(v) => {
                o.time(v.time);
                o.uint(v.mode.map(u64::from));
                o.num(v.throttle_pwm);
                o.num(v.rotation_pwm);
                o.uint(v.enable.map(u64::from));
            }
            FromVehicle::Time(t) | FromVehicle::Sht(t) => o.time(*t),
            FromVehicle::Ack(a) => {
                o.time(a.time);
                o.text(&a.acked, false);
                o.time(a.acked_time);
                o.uint(a.behavior_id.map(u64::from));
                o.uint(Some(u64::from(a.status.code())));
                o.text(&a.future, false);
                o.text(&a.description, false);
            }
            FromVehicle::Mis(m) => {
                o.time(m.time);
                o.text(&m.mission, false);
                o.text(&m.status, false);
                for f in &m.rest {
                    o.text(f, false);
                }
            }
            FromVehicle::Msc { time, text } => {
                o.time(*time);
                o.text(text, true);
            }
            FromVehicle::Ctl { time, control } => {
                o.time(*time);
                o.uint(Some(u64::from(*control)));
            }
            FromVehicle::Rvl {
                time,
                rpm,
                speed_mps,
            } => {
                o.time(*time);
                o.num(*rpm);
                o.num(*speed_mps);
            }
            FromVehicle::Dvl(d) => {
                o.time(d.time);
                for x in d.velocity_mps.iter().chain(d.ranges_m.iter()) {
                    o.num(*x);
                }
                o.num(d.temp_c);
                o.time(d.dvl_time);
            }
            FromVehicle::Ctd(c) => encode_ctd(&mut o, c),
            FromVehicle::Boy(s) | FromVehicle::Trm(s) => {
                o.time(s.time);
                o.int(s.status);
                o.int(s.error);
                o.text(&s.debug, false);
                for v in &s.values {
                    o.num(*v);
                }
            }
            FromVehicle::Mbs(b) | FromVehicle::Mbe(b) => {
                o.time(b.time);
                o.text(&b.dive_file, false);
                o.int(b.number);
                o.int(b.payload_id);
                o.text(&b.kind, false);
            }
        }
        o.finish();
    }
}

fn decode_nvg(data: Option<&[u8]>, count: FieldCount) -> Result<FromVehicle, Error> {
    let mut r = Reader::new("NVG", data);
    let v = Nvg {
        time: opt_time(&mut r),
        lat_deg: r.coord("latitude", Axis::Lat),
        lon_deg: r.coord("longitude", Axis::Lon),
        quality: r.uint("position quality", u32::MAX),
        altitude_m: r.f64("altitude"),
        depth_m: r.f64("depth"),
        heading_deg: r.f64("heading"),
        roll_deg: r.f64("roll"),
        pitch_deg: r.f64("pitch"),
        nav_time: r.time(),
    };
    r.finish(count, 12, 12).map(|()| FromVehicle::Nvg(v))
}

fn decode_rbs(data: Option<&[u8]>, count: FieldCount) -> Result<FromVehicle, Error> {
    let n = field_count(data);
    if count == FieldCount::Strict && !(5..=6).contains(&n) {
        return Err(Error::FieldCount {
            sentence: "RBS",
            found: n,
            min: 5,
            max: 6,
        });
    }
    let mut r = Reader::new("RBS", data);
    let time = opt_time(&mut r);
    let v = if n >= 6 {
        Rbs::Long {
            time,
            battery_id: r.uint("battery id", u32::MAX),
            stack_v: r.f64("stack voltage"),
            min_cell_v: r.f64("min cell voltage"),
            max_cell_v: r.f64("max cell voltage"),
            temp_c: r.f64("temperature"),
        }
    } else {
        Rbs::Short {
            time,
            volts: [r.f64("voltage"), r.f64("voltage"), r.f64("voltage")],
            spare: r.f64("field 5"),
        }
    };
    r.finish(FieldCount::Lenient, 0, 0)
        .map(|()| FromVehicle::Rbs(v))
}

fn decode_ack(data: Option<&[u8]>, count: FieldCount) -> Result<FromVehicle, Error> {
    let mut r = Reader::new("ACK", data);
    let time = opt_time(&mut r);
    let acked = text_of(r.raw());
    let acked_time = r.time();
    let behavior_id = r.uint("behavior insert id", u32::MAX);
    let status = r.uint("status", 3).and_then(AckStatus::from_code);
    let future = text_of(r.raw());
    let description = text_of(r.raw());
    r.finish(count, 7, 7)?;
    let status = status.ok_or(Error::BadField {
        sentence: "ACK",
        index: 5,
        name: "status",
    })?;
    Ok(FromVehicle::Ack(Ack {
        time,
        acked,
        acked_time,
        behavior_id,
        status,
        future,
        description,
    }))
}

pub(crate) fn decode_ctd(
    sentence: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
) -> Result<Ctd, Error> {
    let mut r = Reader::new(sentence, data);
    let c = Ctd {
        time: opt_time(&mut r),
        conductivity: r.f64("conductivity"),
        temp_c: r.f64("temperature"),
        pressure_kpa: r.f64("pressure"),
        data_time: r.time(),
    };
    r.finish(count, 5, 5).map(|()| c)
}

pub(crate) fn encode_ctd(o: &mut Out<'_>, c: &Ctd) {
    o.time(c.time);
    o.num(c.conductivity);
    o.num(c.temp_c);
    o.num(c.pressure_kpa);
    o.time(c.data_time);
}

fn decode_status(
    sentence: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
    values: usize,
) -> Result<DeviceStatus, Error> {
    let mut r = Reader::new(sentence, data);
    let time = opt_time(&mut r);
    let status = int(&mut r, "status");
    let error = int(&mut r, "error");
    let debug = text_of(r.raw());
    let names = ["value", "second value"];
    let vals = (0..values).map(|i| r.f64(names[i.min(1)])).collect();
    r.finish(count, 4 + values, 4 + values)
        .map(|()| DeviceStatus {
            time,
            status,
            error,
            debug,
            values: vals,
        })
}

fn decode_behavior(
    sentence: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
) -> Result<Behavior, Error> {
    let mut r = Reader::new(sentence, data);
    let b = Behavior {
        time: opt_time(&mut r),
        dive_file: text_of(r.raw()),
        number: int(&mut r, "behavior number"),
        payload_id: int(&mut r, "payload behavior id"),
        kind: text_of(r.raw()),
    };
    r.finish(count, 5, 5).map(|()| b)
}
