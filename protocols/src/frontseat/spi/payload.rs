//! Sentences from the payload (the back seat; talker `PY` to the Heron, `BP` to the
//! Bluefin; platforms spec §1a and §1b), encoded and decoded. The twins and the
//! independent peers decode them; the drivers encode them.
//!
//! ```text
//! Heron   DIR  left %,right % (-100…100, at most one decimal)  thrusters; internal loops off
//!         DEV  heading deg,speed m/s                           the Heron's course loops on
//!         DEP  yaw rate deg/s,thrust %                         the Heron's helm loop on
//!         CLT  0/1                                             lights off
//! Bluefin LOG  id,ON|OFF          STS  time,1|0,text          RMB  time,v1,v2,k2,v3,k3,k1
//!         TRM  time   BOY  time   SIL  time,0/1   RCE  time,0   SMC  time,1
//!         ABT  time,backseat abort,reason      CTD  time,cond,temp,pressure,data time
//!         DCL  time,base64 DCCL                TMR  time,transport,relayed text
//! ```
//! `RMB` (modify current behavior): `v1` is a heading (`k1` = 0) or a rudder adjustment
//! (1); `v2` a depth (`k2` = 0), altitude (1) or pitch (2); `v3` an RPM (`k3` = 0) or a
//! speed in m/s (1). A stop is `0,0,2,0,0,1`: zero rudder, zero pitch, zero RPM.

use super::out::Out;
use super::vehicle::{decode_ctd, encode_ctd, Ctd};
use super::{Side, Talkers};
use crate::nmea0183::{Error, FieldCount, Reader, Time};

/// What `RMB`'s first value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RmbSteer {
    /// A heading, degrees (0).
    Heading,
    /// A rudder adjustment (1).
    Rudder,
}

/// What `RMB`'s second value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RmbVertical {
    /// Depth, m (0).
    Depth,
    /// Altitude, m (1).
    Altitude,
    /// Pitch, degrees (2).
    Pitch,
}

/// What `RMB`'s third value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RmbSpeed {
    /// Thruster RPM (0).
    Rpm,
    /// Speed, m/s (1).
    Speed,
}

/// `RMB`: modify the current behavior (the back seat's command to a Bluefin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmb {
    /// Time of the command.
    pub time: Option<Time>,
    /// Heading (deg) or rudder.
    pub steer: f64,
    /// Depth, altitude (m) or pitch (deg).
    pub vertical: f64,
    /// What `vertical` is.
    pub vertical_kind: RmbVertical,
    /// RPM or speed (m/s).
    pub speed: f64,
    /// What `speed` is.
    pub speed_kind: RmbSpeed,
    /// What `steer` is.
    pub steer_kind: RmbSteer,
}

impl Rmb {
    /// A heading/depth/speed command.
    pub fn course(time: Option<Time>, heading_deg: f64, depth_m: f64, speed_mps: f64) -> Rmb {
        Rmb {
            time,
            steer: heading_deg,
            vertical: depth_m,
            vertical_kind: RmbVertical::Depth,
            speed: speed_mps,
            speed_kind: RmbSpeed::Speed,
            steer_kind: RmbSteer::Heading,
        }
    }

    /// The stop command: zero rudder, zero pitch, zero RPM (`0,0,2,0,0,1`).
    pub fn stop(time: Option<Time>) -> Rmb {
        Rmb {
            time,
            steer: 0.0,
            vertical: 0.0,
            vertical_kind: RmbVertical::Pitch,
            speed: 0.0,
            speed_kind: RmbSpeed::Rpm,
            steer_kind: RmbSteer::Rudder,
        }
    }

    /// Whether this asks for no motion (zero speed or RPM).
    pub fn is_stop(&self) -> bool {
        self.speed == 0.0
    }
}

/// A sentence from the payload.
#[derive(Debug, Clone, PartialEq)]
pub enum ToVehicle {
    /// Heron `DIR`: thruster percentages (each `DIR` turns the Heron's own loops off).
    Dir {
        /// Left thruster, % (−100…100).
        left_pct: f64,
        /// Right thruster, %.
        right_pct: f64,
    },
    /// Heron `DEV`: heading and speed for the Heron's own loops.
    Dev {
        /// Desired heading, degrees (compass).
        heading_deg: f64,
        /// Desired speed, m/s.
        speed_mps: f64,
    },
    /// Heron `DEP`: yaw rate and thrust for the Heron's helm loop.
    Dep {
        /// Desired yaw rate, deg/s.
        yaw_rate_dps: f64,
        /// Thrust, %.
        thrust_pct: f64,
    },
    /// Heron `CLT`: lights off (1) or on (0).
    Clt {
        /// Lights disabled.
        lights_off: bool,
    },
    /// Bluefin `LOG`: ask for (or stop) a sentence.
    Log {
        /// The sentence id (`ACK`, `NVG`, ...).
        id: String,
        /// ON or OFF.
        on: bool,
    },
    /// Bluefin `STS`: the payload's heartbeat.
    Sts {
        /// Time.
        time: Option<Time>,
        /// All OK (1) or failed (0).
        ok: bool,
        /// Status text (`Deploy` by default).
        text: String,
    },
    /// Bluefin `RMB`: modify the current behavior.
    Rmb(Rmb),
    /// Bluefin `TRM`: request a trim adjustment.
    Trm {
        /// Time.
        time: Option<Time>,
    },
    /// Bluefin `BOY`: request a buoyancy adjustment.
    Boy {
        /// Time.
        time: Option<Time>,
    },
    /// Bluefin `SIL`: silent mode.
    Sil {
        /// Time.
        time: Option<Time>,
        /// Silent.
        on: bool,
    },
    /// Bluefin `RCE`: cancel the current mission element (also the mission-end confirm).
    Rce {
        /// Time.
        time: Option<Time>,
        /// The value (0).
        value: u32,
    },
    /// Bluefin `ABT`: abort the mission.
    Abt {
        /// Time.
        time: Option<Time>,
        /// Field 2 (`backseat abort`).
        what: String,
        /// Why.
        reason: String,
    },
    /// Bluefin `SMC`: confirm the mission start.
    Smc {
        /// Time.
        time: Option<Time>,
        /// The value (1).
        value: u32,
    },
    /// Bluefin `CTD`: the payload's CTD sample.
    Ctd(Ctd),
    /// Bluefin `DCL`: a DCCL message, base64.
    Dcl {
        /// Time.
        time: Option<Time>,
        /// Base64 text.
        data: String,
    },
    /// Bluefin `TMR`: topside message relay (commas written as `:`, `*` as `/`).
    Tmr {
        /// Time.
        time: Option<Time>,
        /// Transport (3 = acoustic modem).
        transport: u32,
        /// The relayed text.
        text: String,
    },
}

/// The sentence types decoded from the payload, as on the wire.
pub const PAYLOAD_KINDS: &[&str] = &[
    "DIR", "DEV", "DEP", "CLT", "LOG", "STS", "RMB", "TRM", "BOY", "SIL", "RCE", "ABT", "SMC",
    "CTD", "DCL", "TMR",
];

fn text_of(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn required<T>(
    v: Option<T>,
    sentence: &'static str,
    index: usize,
    name: &'static str,
) -> Result<T, Error> {
    v.ok_or(Error::BadField {
        sentence,
        index,
        name,
    })
}

fn flag(r: &mut Reader<'_>, name: &'static str) -> Option<bool> {
    match r.raw() {
        b"1" => Some(true),
        b"0" => Some(false),
        _ => {
            r.fail(name);
            None
        }
    }
}

/// Every field from the `skip`-th on, joined by commas.
fn rest_of(data: Option<&[u8]>, skip: usize) -> String {
    data.map(|d| {
        d.split(|&b| b == b',')
            .skip(skip)
            .map(text_of)
            .collect::<Vec<_>>()
            .join(",")
    })
    .unwrap_or_default()
}

fn two(
    sentence: &'static str,
    names: [&'static str; 2],
    data: Option<&[u8]>,
    count: FieldCount,
) -> Result<(f64, f64), Error> {
    let mut r = Reader::new(sentence, data);
    let a = r.f64(names[0]);
    let b = r.f64(names[1]);
    r.finish(count, 2, 2)?;
    Ok((
        required(a, sentence, 1, names[0])?,
        required(b, sentence, 2, names[1])?,
    ))
}

fn time_only(
    sentence: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
) -> Result<Option<Time>, Error> {
    let mut r = Reader::new(sentence, data);
    let t = r.time();
    r.finish(count, 1, 1).map(|()| t)
}

fn time_and_uint(
    sentence: &'static str,
    name: &'static str,
    data: Option<&[u8]>,
    count: FieldCount,
) -> Result<(Option<Time>, u32), Error> {
    let mut r = Reader::new(sentence, data);
    let t = r.time();
    let v = r.uint(name, u32::MAX);
    r.finish(count, 2, 2)?;
    Ok((t, required(v, sentence, 2, name)?))
}

impl ToVehicle {
    /// Decode the fields of a payload sentence of type `kind`; `None` if `kind` is not
    /// one of [`PAYLOAD_KINDS`].
    pub fn decode(
        kind: &[u8],
        data: Option<&[u8]>,
        count: FieldCount,
    ) -> Option<Result<ToVehicle, Error>> {
        Some(match kind {
            b"DIR" => two("DIR", ["left thrust", "right thrust"], data, count).map(|(l, r)| {
                ToVehicle::Dir {
                    left_pct: l,
                    right_pct: r,
                }
            }),
            b"DEV" => two("DEV", ["heading", "speed"], data, count).map(|(h, s)| ToVehicle::Dev {
                heading_deg: h,
                speed_mps: s,
            }),
            b"DEP" => {
                two("DEP", ["yaw rate", "thrust"], data, count).map(|(y, t)| ToVehicle::Dep {
                    yaw_rate_dps: y,
                    thrust_pct: t,
                })
            }
            b"CLT" => (|| {
                let mut r = Reader::new("CLT", data);
                let v = flag(&mut r, "lights");
                r.finish(count, 1, 1)?;
                Ok(ToVehicle::Clt {
                    lights_off: required(v, "CLT", 1, "lights")?,
                })
            })(),
            b"LOG" => (|| {
                let mut r = Reader::new("LOG", data);
                let id = text_of(r.raw());
                let on = match r.raw() {
                    b"ON" => Some(true),
                    b"OFF" => Some(false),
                    _ => None,
                };
                r.finish(count, 2, 2)?;
                if id.is_empty() {
                    return Err(Error::BadField {
                        sentence: "LOG",
                        index: 1,
                        name: "sentence id",
                    });
                }
                Ok(ToVehicle::Log {
                    id,
                    on: required(on, "LOG", 2, "ON/OFF")?,
                })
            })(),
            b"STS" => (|| {
                let mut r = Reader::new("STS", data);
                let time = r.time();
                let ok = flag(&mut r, "status");
                let text = text_of(r.raw());
                r.finish(count, 3, 3)?;
                Ok(ToVehicle::Sts {
                    time,
                    ok: required(ok, "STS", 2, "status")?,
                    text,
                })
            })(),
            b"RMB" => decode_rmb(data, count).map(ToVehicle::Rmb),
            b"TRM" => time_only("TRM", data, count).map(|time| ToVehicle::Trm { time }),
            b"BOY" => time_only("BOY", data, count).map(|time| ToVehicle::Boy { time }),
            b"SIL" => (|| {
                let mut r = Reader::new("SIL", data);
                let time = r.time();
                let on = flag(&mut r, "silent");
                r.finish(count, 2, 2)?;
                Ok(ToVehicle::Sil {
                    time,
                    on: required(on, "SIL", 2, "silent")?,
                })
            })(),
            b"RCE" => time_and_uint("RCE", "value", data, count)
                .map(|(time, value)| ToVehicle::Rce { time, value }),
            b"SMC" => time_and_uint("SMC", "value", data, count)
                .map(|(time, value)| ToVehicle::Smc { time, value }),
            b"ABT" => (|| {
                let n = data.map_or(0, |d| 1 + d.iter().filter(|&&b| b == b',').count());
                if count == FieldCount::Strict && n != 3 {
                    return Err(Error::FieldCount {
                        sentence: "ABT",
                        found: n,
                        min: 3,
                        max: 3,
                    });
                }
                let mut r = Reader::new("ABT", data);
                let time = r.time();
                let what = text_of(r.raw());
                r.finish(FieldCount::Lenient, 0, 0)?;
                Ok(ToVehicle::Abt {
                    time,
                    what,
                    reason: rest_of(data, 2),
                })
            })(),
            b"CTD" => decode_ctd("CTD", data, count).map(ToVehicle::Ctd),
            b"DCL" => (|| {
                let mut r = Reader::new("DCL", data);
                let time = r.time();
                let d = text_of(r.raw());
                r.finish(count, 2, 2)?;
                Ok(ToVehicle::Dcl { time, data: d })
            })(),
            b"TMR" => (|| {
                let mut r = Reader::new("TMR", data);
                let time = r.time();
                let transport = r.uint("transport", u32::MAX);
                let text = text_of(r.raw());
                r.finish(count, 3, 3)?;
                Ok(ToVehicle::Tmr {
                    time,
                    transport: required(transport, "TMR", 2, "transport")?,
                    text,
                })
            })(),
            _ => return None,
        })
    }

    /// The sentence type on the wire.
    pub fn kind(&self) -> &'static str {
        match self {
            ToVehicle::Dir { .. } => "DIR",
            ToVehicle::Dev { .. } => "DEV",
            ToVehicle::Dep { .. } => "DEP",
            ToVehicle::Clt { .. } => "CLT",
            ToVehicle::Log { .. } => "LOG",
            ToVehicle::Sts { .. } => "STS",
            ToVehicle::Rmb(_) => "RMB",
            ToVehicle::Trm { .. } => "TRM",
            ToVehicle::Boy { .. } => "BOY",
            ToVehicle::Sil { .. } => "SIL",
            ToVehicle::Rce { .. } => "RCE",
            ToVehicle::Abt { .. } => "ABT",
            ToVehicle::Smc { .. } => "SMC",
            ToVehicle::Ctd(_) => "CTD",
            ToVehicle::Dcl { .. } => "DCL",
            ToVehicle::Tmr { .. } => "TMR",
        }
    }

    /// Append the sentence with the payload's talker of `talkers` (checksum and CRLF
    /// included). `DIR` values are written with at most one decimal (as iM300 does);
    /// free text is cleaned of bytes a field cannot carry (for `TMR`, commas become `:`
    /// and `*` becomes `/` first, as Goby relays modem sentences).
    pub fn encode(&self, talkers: &Talkers, out: &mut Vec<u8>) {
        let mut o = Out::begin(out, talkers, Side::Payload, self.kind());
        match self {
            ToVehicle::Dir {
                left_pct,
                right_pct,
            } => {
                o.short(Some(*left_pct), 1);
                o.short(Some(*right_pct), 1);
            }
            ToVehicle::Dev {
                heading_deg,
                speed_mps,
            } => {
                o.num(Some(*heading_deg));
                o.num(Some(*speed_mps));
            }
            ToVehicle::Dep {
                yaw_rate_dps,
                thrust_pct,
            } => {
                o.num(Some(*yaw_rate_dps));
                o.num(Some(*thrust_pct));
            }
            ToVehicle::Clt { lights_off } => o.uint(Some(u64::from(*lights_off))),
            ToVehicle::Log { id, on } => {
                o.text(id, false);
                o.text(if *on { "ON" } else { "OFF" }, false);
            }
            ToVehicle::Sts { time, ok, text } => {
                o.time(*time);
                o.uint(Some(u64::from(*ok)));
                o.text(text, false);
            }
            ToVehicle::Rmb(m) => {
                o.time(m.time);
                o.num(Some(m.steer));
                o.num(Some(m.vertical));
                o.uint(Some(match m.vertical_kind {
                    RmbVertical::Depth => 0,
                    RmbVertical::Altitude => 1,
                    RmbVertical::Pitch => 2,
                }));
                o.num(Some(m.speed));
                o.uint(Some(match m.speed_kind {
                    RmbSpeed::Rpm => 0,
                    RmbSpeed::Speed => 1,
                }));
                o.uint(Some(match m.steer_kind {
                    RmbSteer::Heading => 0,
                    RmbSteer::Rudder => 1,
                }));
            }
            ToVehicle::Trm { time } | ToVehicle::Boy { time } => o.time(*time),
            ToVehicle::Sil { time, on } => {
                o.time(*time);
                o.uint(Some(u64::from(*on)));
            }
            ToVehicle::Rce { time, value } | ToVehicle::Smc { time, value } => {
                o.time(*time);
                o.uint(Some(u64::from(*value)));
            }
            ToVehicle::Abt { time, what, reason } => {
                o.time(*time);
                o.text(what, false);
                o.text(reason, false);
            }
            ToVehicle::Ctd(c) => encode_ctd(&mut o, c),
            ToVehicle::Dcl { time, data } => {
                o.time(*time);
                o.text(data, false);
            }
            ToVehicle::Tmr {
                time,
                transport,
                text,
            } => {
                o.time(*time);
                o.uint(Some(u64::from(*transport)));
                o.text(&text.replace(',', ":").replace('*', "/"), false);
            }
        }
        o.finish();
    }
}

fn decode_rmb(data: Option<&[u8]>, count: FieldCount) -> Result<Rmb, Error> {
    let mut r = Reader::new("RMB", data);
    let time = r.time();
    let steer = r.f64("heading or rudder");
    let vertical = r.f64("depth, altitude or pitch");
    let vk = r.uint("vertical kind", 2);
    let speed = r.f64("speed or RPM");
    let sk = r.uint("speed kind", 1);
    let hk = r.uint("heading kind", 1);
    r.finish(count, 7, 7)?;
    Ok(Rmb {
        time,
        steer: required(steer, "RMB", 2, "heading or rudder")?,
        vertical: required(vertical, "RMB", 3, "depth, altitude or pitch")?,
        vertical_kind: match required(vk, "RMB", 4, "vertical kind")? {
            0 => RmbVertical::Depth,
            1 => RmbVertical::Altitude,
            _ => RmbVertical::Pitch,
        },
        speed: required(speed, "RMB", 5, "speed or RPM")?,
        speed_kind: if required(sk, "RMB", 6, "speed kind")? == 0 {
            RmbSpeed::Rpm
        } else {
            RmbSpeed::Speed
        },
        steer_kind: if required(hk, "RMB", 7, "heading kind")? == 0 {
            RmbSteer::Heading
        } else {
            RmbSteer::Rudder
        },
    })
}
