//! The OceanServer Iver "Remote Helm" sentences (platforms spec §1c, the Iver notes; as
//! Goby3's Iver driver uses them), sans-IO, both ways, on the NMEA module's line framing.
//!
//! ```text
//! back seat → Iver   $OSD,G,C,S,P,,,,                      request: GPS, compass, state, power
//!                    $OMS,hdg,depth,max pitch,speed kn,timeout s        command (depth in ft
//!                                                           before Remote Helm v5, m from v5)
//!                    $OMSTART,gps,sounder,pressure,type,mission,srp   start a mission
//!                    $OMSTOP,0                              stop the mission
//! Iver → back seat   $OSI,fin/motor,mode,next wp,lat,lon,speed kn,dist to next,error,
//!                        altimeter ft,park time,declination,mission,remaining,true heading,
//!                        depth ft,SRP active                                    (16 fields)
//!                    $C82.8P-3.89R-2.63T20.3D3.2*78         compass: heading, pitch, roll,
//!                                                           temperature, depth (no commas)
//! ```
//! The `$OSI` mode character is N (normal), S (stopped), P (parking), M (manual override),
//! m (manual parking), A (servo), W (mission); the driver maps it to a front-seat state
//! through a configurable table. Latitude and longitude are decimal degrees. Checksums
//! follow a [`ChecksumPolicy`]; field counts a [`FieldCount`] switch, separately. Any
//! other sentence comes out as [`IverSentence::Other`] (its address and fields), so
//! nothing the Iver adds stops the stream.

use crate::nmea0183::{checksum, ChecksumPolicy, FieldCount, Line, LineFramer, DEFAULT_MAX_LINE};

/// Why a line was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A framing or checksum problem (as the NMEA module names it).
    #[error(transparent)]
    Line(#[from] crate::nmea0183::Error),
    /// The address is not upper-case letters and digits (and not a compass line).
    #[error("bad address field")]
    BadAddress,
    /// A field that cannot be read.
    #[error("{sentence}: field {index} ({name}) is malformed or out of range")]
    BadField {
        /// The sentence (`OSI`, `OMS`, ...).
        sentence: &'static str,
        /// 1-based field number.
        index: usize,
        /// What it holds.
        name: &'static str,
    },
    /// Wrong number of fields (strict field counts).
    #[error("{sentence}: {found} fields, expected {expected}")]
    FieldCount {
        /// The sentence.
        sentence: &'static str,
        /// Fields on the line.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A compass line (`$C…P…R…T…D…`) that cannot be read.
    #[error("compass line: {0}")]
    Compass(&'static str),
}

/// `$OSI`: the Iver's state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Osi {
    /// Field 1: fin and motor positions, as sent.
    pub fin_motor: String,
    /// Field 2: the mode character (`N`, `S`, `P`, `M`, `m`, `A`, `W`), `None` if empty.
    pub mode: Option<char>,
    /// Field 3: next waypoint, as sent.
    pub next_wp: String,
    /// Latitude, decimal degrees.
    pub lat_deg: Option<f64>,
    /// Longitude, decimal degrees.
    pub lon_deg: Option<f64>,
    /// Speed, knots.
    pub speed_kn: Option<f64>,
    /// Distance to the next waypoint.
    pub dist_to_next: Option<f64>,
    /// Field 8: error, as sent.
    pub error: String,
    /// Altimeter, feet.
    pub altimeter_ft: Option<f64>,
    /// Park time.
    pub park_time: Option<f64>,
    /// Magnetic declination, degrees.
    pub declination_deg: Option<f64>,
    /// Current mission name.
    pub mission: String,
    /// Remaining mission time.
    pub remaining: Option<f64>,
    /// True heading, degrees.
    pub heading_deg: Option<f64>,
    /// Depth from surface, feet.
    pub depth_ft: Option<f64>,
    /// Field 16: SRP active, as sent.
    pub srp_active: String,
}

/// The compass line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Compass {
    /// Heading, degrees (C).
    pub heading_deg: f64,
    /// Pitch, degrees (P).
    pub pitch_deg: Option<f64>,
    /// Roll, degrees (R).
    pub roll_deg: Option<f64>,
    /// Temperature, °C (T).
    pub temp_c: Option<f64>,
    /// Depth (D), the compass's units.
    pub depth: Option<f64>,
}

/// `$OMS`: the back seat's command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Oms {
    /// Heading, degrees [0, 360).
    pub heading_deg: f64,
    /// Depth (feet before Remote Helm v5, metres from v5).
    pub depth: f64,
    /// Largest pitch, degrees.
    pub max_pitch_deg: f64,
    /// Speed, knots.
    pub speed_kn: f64,
    /// The Iver drops the command after this many seconds without a new one.
    pub timeout_s: u32,
}

/// One Iver sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum IverSentence {
    /// The request (`$OSD`): its fields as sent (`G,C,S,P,,,,`).
    Osd(Vec<String>),
    /// The state reply (boxed: it is much the largest).
    Osi(Box<Osi>),
    /// The compass reply.
    Compass(Compass),
    /// A command.
    Oms(Oms),
    /// Start a mission (`$OMSTART`): its fields (ignore GPS, ignore sounder, ignore
    /// pressure, mission type, mission name, SRP mission).
    OmStart(Vec<String>),
    /// Stop the mission (`$OMSTOP`), with its flag (0).
    OmStop(u32),
    /// Anything else: address and fields.
    Other {
        /// The address (`ACK`, `GPRMC`, ...).
        address: String,
        /// The fields.
        fields: Vec<String>,
    },
}

/// The request Goby sends every tick: GPS, compass, state and power.
pub fn standard_request() -> IverSentence {
    IverSentence::Osd(
        ["G", "C", "S", "P", "", "", "", ""]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    )
}

fn num_field(s: &str) -> Result<Option<f64>, ()> {
    if s.is_empty() {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && !s.contains(['e', 'E', 'i', 'I', 'n', 'N']) => Ok(Some(v)),
        _ => Err(()),
    }
}

fn write_num(out: &mut String, v: Option<f64>) {
    use std::fmt::Write as _;
    if let Some(v) = v.filter(|v| v.is_finite()) {
        let _ = write!(out, "{v}");
    }
}

/// Text for a field: printable ASCII without `$ ! * ,` (others become `_`).
fn clean(s: &str) -> String {
    crate::frontseat::spi::clean_text(s, false)
}

fn check_count(
    sentence: &'static str,
    fields: &[&str],
    expected: usize,
    count: FieldCount,
) -> Result<(), Error> {
    if count == FieldCount::Strict && fields.len() != expected {
        return Err(Error::FieldCount {
            sentence,
            found: fields.len(),
            expected,
        });
    }
    Ok(())
}

fn parse_compass(body: &str) -> Result<Compass, Error> {
    // Tokens: a letter then a number, in the order C P R T D (each but C optional).
    let b = body.as_bytes();
    let mut i = 0;
    let mut values: [Option<f64>; 5] = [None; 5];
    let order = b"CPRTD";
    let mut next = 0;
    while i < b.len() {
        let letter = b[i];
        let slot = order[next..]
            .iter()
            .position(|&c| c == letter)
            .map(|p| p + next)
            .ok_or(Error::Compass("unexpected letter"))?;
        i += 1;
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'-' | b'+' | b'.')) {
            i += 1;
        }
        let v = num_field(&body[start..i]).map_err(|()| Error::Compass("bad number"))?;
        values[slot] = v;
        next = slot + 1;
    }
    let heading_deg = values[0].ok_or(Error::Compass("no heading"))?;
    Ok(Compass {
        heading_deg,
        pitch_deg: values[1],
        roll_deg: values[2],
        temp_c: values[3],
        depth: values[4],
    })
}

fn is_compass(body: &[u8]) -> bool {
    matches!(body, [b'C', c, ..] if c.is_ascii_digit() || matches!(c, b'-' | b'+' | b'.'))
}

/// Decode one line (from `$` to before the line ending).
pub fn parse_line(
    line: &[u8],
    policy: ChecksumPolicy,
    count: FieldCount,
) -> Result<IverSentence, Error> {
    use crate::nmea0183::Error as E;
    let Some((&b'$', rest)) = line.split_first() else {
        return Err(E::NoStartByte.into());
    };
    let (body, sum) = match rest.iter().position(|&b| b == b'*') {
        Some(i) => (&rest[..i], Some(&rest[i + 1..])),
        None => (rest, None),
    };
    if let Some((offset, &byte)) = body
        .iter()
        .enumerate()
        .find(|(_, b)| !(0x20..=0x7e).contains(*b) || **b == b'$' || **b == b'!')
    {
        return Err(E::BadByte {
            offset: offset + 1,
            byte,
        }
        .into());
    }
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    match (sum, policy) {
        (None, ChecksumPolicy::Require) => return Err(E::MissingChecksum.into()),
        (Some(s), ChecksumPolicy::Require | ChecksumPolicy::ValidateIfPresent) => {
            let found = match s {
                [h, l] => hex(*h).zip(hex(*l)).map(|(h, l)| h << 4 | l),
                _ => None,
            }
            .ok_or(E::MalformedChecksum)?;
            let calculated = checksum(body);
            if found != calculated {
                return Err(E::ChecksumMismatch { calculated, found }.into());
            }
        }
        _ => {}
    }
    // Checked printable ASCII above.
    let body = std::str::from_utf8(body).map_err(|_| Error::BadAddress)?;
    if is_compass(body.as_bytes()) {
        return parse_compass(body).map(IverSentence::Compass);
    }
    let mut parts = body.split(',');
    let address = parts.next().unwrap_or_default();
    if address.is_empty()
        || !address
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
    {
        return Err(Error::BadAddress);
    }
    let fields: Vec<&str> = parts.collect();
    let owned = || fields.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    Ok(match address {
        "OSD" => IverSentence::Osd(owned()),
        "OSI" => IverSentence::Osi(Box::new(parse_osi(&fields, count)?)),
        "OMS" => IverSentence::Oms(parse_oms(&fields, count)?),
        "OMSTART" => {
            check_count("OMSTART", &fields, 6, count)?;
            IverSentence::OmStart(owned())
        }
        "OMSTOP" => {
            check_count("OMSTOP", &fields, 1, count)?;
            let f = fields.first().copied().unwrap_or("0");
            let v = if f.is_empty() {
                0
            } else {
                f.parse::<u32>().map_err(|_| Error::BadField {
                    sentence: "OMSTOP",
                    index: 1,
                    name: "flag",
                })?
            };
            IverSentence::OmStop(v)
        }
        _ => IverSentence::Other {
            address: address.to_string(),
            fields: owned(),
        },
    })
}

fn parse_osi(f: &[&str], count: FieldCount) -> Result<Osi, Error> {
    check_count("OSI", f, 16, count)?;
    let get = |i: usize| f.get(i - 1).copied().unwrap_or("");
    let n = |i: usize, name: &'static str| {
        num_field(get(i)).map_err(|()| Error::BadField {
            sentence: "OSI",
            index: i,
            name,
        })
    };
    let mode = match get(2).as_bytes() {
        [] => None,
        // "mP" is manual parking: the first character is the mode.
        [c, ..] if c.is_ascii_alphabetic() => Some(*c as char),
        _ => {
            return Err(Error::BadField {
                sentence: "OSI",
                index: 2,
                name: "mode",
            })
        }
    };
    let lat = n(4, "latitude")?;
    if lat.is_some_and(|v| v.abs() > 90.0) {
        return Err(Error::BadField {
            sentence: "OSI",
            index: 4,
            name: "latitude",
        });
    }
    let lon = n(5, "longitude")?;
    if lon.is_some_and(|v| v.abs() > 180.0) {
        return Err(Error::BadField {
            sentence: "OSI",
            index: 5,
            name: "longitude",
        });
    }
    Ok(Osi {
        fin_motor: get(1).to_string(),
        mode,
        next_wp: get(3).to_string(),
        lat_deg: lat,
        lon_deg: lon,
        speed_kn: n(6, "speed")?,
        dist_to_next: n(7, "distance to next")?,
        error: get(8).to_string(),
        altimeter_ft: n(9, "altimeter")?,
        park_time: n(10, "park time")?,
        declination_deg: n(11, "magnetic declination")?,
        mission: get(12).to_string(),
        remaining: n(13, "remaining mission time")?,
        heading_deg: n(14, "true heading")?,
        depth_ft: n(15, "depth")?,
        srp_active: get(16).to_string(),
    })
}

fn parse_oms(f: &[&str], count: FieldCount) -> Result<Oms, Error> {
    check_count("OMS", f, 5, count)?;
    let get = |i: usize| f.get(i - 1).copied().unwrap_or("");
    let n = |i: usize, name: &'static str| {
        num_field(get(i)).ok().flatten().ok_or(Error::BadField {
            sentence: "OMS",
            index: i,
            name,
        })
    };
    Ok(Oms {
        heading_deg: n(1, "heading")?,
        depth: n(2, "depth")?,
        max_pitch_deg: n(3, "max pitch")?,
        speed_kn: n(4, "speed")?,
        timeout_s: get(5).parse::<u32>().map_err(|_| Error::BadField {
            sentence: "OMS",
            index: 5,
            name: "timeout",
        })?,
    })
}

fn tenths(out: &mut String, v: f64) {
    out.push_str(&crate::frontseat::spi::short_number(v, 1));
}

impl IverSentence {
    /// Append the sentence, `*hh` and CRLF. `$OMS` values are written with at most one
    /// decimal, the heading wrapped into [0, 360) (as Goby writes them); text is cleaned
    /// of bytes a field cannot carry.
    pub fn encode(&self, out: &mut Vec<u8>) {
        let mut s = String::with_capacity(96);
        match self {
            IverSentence::Osd(f) => join(&mut s, "OSD", f),
            IverSentence::OmStart(f) => join(&mut s, "OMSTART", f),
            IverSentence::Other { address, fields } => {
                let a: String = address
                    .chars()
                    .filter(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
                    .collect();
                join(&mut s, if a.is_empty() { "X" } else { &a }, fields)
            }
            IverSentence::OmStop(v) => s.push_str(&format!("OMSTOP,{v}")),
            IverSentence::Oms(o) => {
                s.push_str("OMS,");
                let h = if o.heading_deg.is_finite() {
                    let h = o.heading_deg.rem_euclid(360.0);
                    // 359.96 rounds to 360.0: write 0.
                    if crate::frontseat::spi::short_number(h, 1) == "360" {
                        0.0
                    } else {
                        h
                    }
                } else {
                    0.0
                };
                tenths(&mut s, h);
                s.push(',');
                tenths(&mut s, finite(o.depth));
                s.push(',');
                tenths(&mut s, finite(o.max_pitch_deg));
                s.push(',');
                tenths(&mut s, finite(o.speed_kn));
                s.push_str(&format!(",{}", o.timeout_s));
            }
            IverSentence::Osi(o) => {
                s.push_str("OSI,");
                s.push_str(&clean(&o.fin_motor));
                s.push(',');
                if let Some(m) = o.mode.filter(|c| c.is_ascii_alphabetic()) {
                    s.push(m);
                }
                s.push(',');
                s.push_str(&clean(&o.next_wp));
                for v in [o.lat_deg, o.lon_deg, o.speed_kn, o.dist_to_next] {
                    s.push(',');
                    write_num(&mut s, v);
                }
                s.push(',');
                s.push_str(&clean(&o.error));
                for v in [o.altimeter_ft, o.park_time, o.declination_deg] {
                    s.push(',');
                    write_num(&mut s, v);
                }
                s.push(',');
                s.push_str(&clean(&o.mission));
                for v in [o.remaining, o.heading_deg, o.depth_ft] {
                    s.push(',');
                    write_num(&mut s, v);
                }
                s.push(',');
                s.push_str(&clean(&o.srp_active));
            }
            IverSentence::Compass(c) => {
                s.push('C');
                write_num(&mut s, Some(finite(c.heading_deg)));
                for (l, v) in [
                    ('P', c.pitch_deg),
                    ('R', c.roll_deg),
                    ('T', c.temp_c),
                    ('D', c.depth),
                ] {
                    if let Some(v) = v.filter(|v| v.is_finite()) {
                        s.push(l);
                        write_num(&mut s, Some(v));
                    }
                }
            }
        }
        out.push(b'$');
        out.extend_from_slice(s.as_bytes());
        out.extend_from_slice(format!("*{:02X}\r\n", checksum(s.as_bytes())).as_bytes());
    }

    /// The sentence as text (checksum and CRLF included).
    pub fn to_line(&self) -> String {
        let mut v = Vec::new();
        self.encode(&mut v);
        String::from_utf8_lossy(&v).into_owned()
    }
}

fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn join(s: &mut String, address: &str, fields: &[String]) {
    s.push_str(address);
    for f in fields {
        s.push(',');
        s.push_str(&clean(f));
    }
}

/// One item out of the decoder.
#[derive(Debug, Clone, PartialEq)]
pub enum Item<'a> {
    /// A sentence.
    Sentence(IverSentence),
    /// A line that did not decode: skipped and counted.
    Rejected {
        /// Why.
        reason: Error,
        /// Its bytes.
        raw: &'a [u8],
    },
}

/// The sans-IO stream decoder.
#[derive(Debug, Clone)]
pub struct Decoder {
    framer: LineFramer,
    policy: ChecksumPolicy,
    count: FieldCount,
    rejected: u64,
}

impl Decoder {
    /// A decoder with this checksum policy and field-count switch (256-byte lines).
    pub fn new(policy: ChecksumPolicy, count: FieldCount) -> Decoder {
        Decoder {
            framer: LineFramer::with_max_line(DEFAULT_MAX_LINE),
            policy,
            count,
            rejected: 0,
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.framer.push(bytes);
    }

    /// The stream ended.
    pub fn finish(&mut self) {
        self.framer.finish();
    }

    /// Drop what is buffered.
    pub fn clear(&mut self) {
        self.framer.clear();
    }

    /// Lines rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The next item, or `None` when more bytes are needed.
    pub fn next_item(&mut self) -> Option<Item<'_>> {
        let (policy, count) = (self.policy, self.count);
        let item = match self.framer.next_line()? {
            Line::Complete(b) => match parse_line(b, policy, count) {
                Ok(s) => Item::Sentence(s),
                Err(reason) => Item::Rejected { reason, raw: b },
            },
            Line::Rejected { reason, raw } => Item::Rejected {
                reason: reason.into(),
                raw,
            },
        };
        if matches!(item, Item::Rejected { .. }) {
            self.rejected += 1;
        }
        Some(item)
    }
}
