//! gpsd's JSON protocol, client side, sans-IO (platforms spec §3, "gpsd as an
//! integration point"): for boats where gpsd already owns the receiver, the back seat
//! is one more gpsd client.
//!
//! ```text
//!  client ──▶ ?WATCH={"enable":true,"json":true};
//!  gpsd   ──▶ {"class":"VERSION",...}\r\n {"class":"DEVICES",...}\r\n {"class":"WATCH",...}\r\n
//!             {"class":"TPV","mode":3,"time":"2026-12-17T16:54:09.000Z","lat":43.8253,
//!              "lon":-70.3304,"altMSL":5.0,"track":45.0,"speed":1.286,"eph":17.1,...}\r\n
//!             {"class":"SKY","hdop":0.9,"satellites":[{"PRN":5,"used":true},...]}\r\n ...
//! ```
//! One JSON object per line. [`GpsdDecoder`] frames lines (with a cap: a line longer
//! than the limit is skipped to its end and counted, never fatal) and decodes the
//! classes the driver uses into [`Report`]s: `TPV` (time-position-velocity), `SKY`
//! (DOPs and satellites), `ATT` (attitude, a compass behind gpsd), `VERSION`, `ERROR`;
//! every other class (`DEVICES`, `WATCH`, `DEVICE`, `TOFF`, `PPS`, ...) is
//! [`Report::Other`]. Unknown keys are ignored (gpsd adds keys between releases); a line
//! that is not a JSON object with a `class` string, or whose known keys have the wrong
//! type, is rejected with the reason and counted.
//!
//! Key names and meanings follow gpsd's `gpsd_json(5)` (3.22, the version in Debian 12,
//! checked against the real gpsd in `tests/tests/peer_gpsd.rs`). JSON itself is
//! `serde_json`'s: a well-kept parser that never panics on input. This module writes only
//! the framing, the typed reports and the mapping helpers, so the codec is testable
//! without a socket; the TCP client is `backseat_drivers::gps::gpsd`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The command that starts the JSON stream of every device.
pub const WATCH_JSON: &str = "?WATCH={\"enable\":true,\"json\":true};\n";

/// Default longest line (gpsd's own reports stay well under it; a SKY with many
/// satellites is the longest).
pub const DEFAULT_MAX_LINE: usize = 16 * 1024;

/// The `?WATCH` command, for every device or only `device`.
pub fn watch_command(device: Option<&str>) -> String {
    match device {
        None => WATCH_JSON.to_string(),
        Some(d) => {
            // A JSON string literal (serde_json escapes quotes and control characters).
            let d = serde_json::Value::String(d.to_string());
            format!("?WATCH={{\"enable\":true,\"json\":true,\"device\":{d}}};\n")
        }
    }
}

/// Why a line was rejected.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GpsdError {
    /// No line ending within the limit; the line is skipped to its end.
    #[error("line longer than the {max}-byte limit (skipped to its end)")]
    Overlong {
        /// The limit in bytes.
        max: usize,
    },
    /// Not JSON, not an object with a `class`, or a known key of the wrong type.
    #[error("line {line}: {message}")]
    Json {
        /// The decoder's line number (1 = the first line it framed).
        line: u64,
        /// serde_json's account (with the column).
        message: String,
    },
}

/// gpsd's `mode` in a TPV: the fix dimension.
pub mod mode {
    /// Unknown (no data yet).
    pub const UNKNOWN: u8 = 0;
    /// No fix.
    pub const NO_FIX: u8 = 1;
    /// 2D fix.
    pub const FIX_2D: u8 = 2;
    /// 3D fix.
    pub const FIX_3D: u8 = 3;
}

/// A time-position-velocity report (`"class":"TPV"`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Tpv {
    /// The device it came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// Fix dimension, see [`mode`].
    #[serde(default)]
    pub mode: u8,
    /// Fix status (gpsd 3.22: absent or 1 normal, 2 DGPS, 3 RTK fixed, 4 RTK float,
    /// 5 dead reckoning, 6 GNSS + DR, 7 time only, 8 simulated, 9 P(Y)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<u8>,
    /// ISO-8601 UTC time of the fix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// Latitude, degrees north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    /// Altitude above mean sea level, m.
    #[serde(default, rename = "altMSL", skip_serializing_if = "Option::is_none")]
    pub alt_msl: Option<f64>,
    /// Altitude above the WGS-84 ellipsoid, m.
    #[serde(default, rename = "altHAE", skip_serializing_if = "Option::is_none")]
    pub alt_hae: Option<f64>,
    /// Altitude (deprecated; MSL in 3.22).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alt: Option<f64>,
    /// Course over ground, degrees true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<f64>,
    /// Course over ground, degrees magnetic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magtrack: Option<f64>,
    /// Magnetic variation, degrees (east positive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magvar: Option<f64>,
    /// Speed over ground, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Climb rate, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub climb: Option<f64>,
    /// Geoid separation, m.
    #[serde(default, rename = "geoidSep", skip_serializing_if = "Option::is_none")]
    pub geoid_sep: Option<f64>,
    /// Estimated horizontal position error, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eph: Option<f64>,
}

impl Tpv {
    /// Whether this TPV holds a usable position (a 2D or 3D fix with latitude and
    /// longitude in range).
    pub fn has_position(&self) -> bool {
        self.mode >= mode::FIX_2D
            && self.lat.is_some_and(|l| l.is_finite() && l.abs() <= 90.0)
            && self.lon.is_some_and(|l| l.is_finite() && l.abs() <= 180.0)
    }

    /// Seconds since UTC midnight from [`Tpv::time`] (`YYYY-MM-DDTHH:MM:SS[.fff]Z`).
    pub fn utc_secs_of_day(&self) -> Option<f64> {
        let t = self.time.as_deref()?;
        let (_, clock) = t.split_once('T')?;
        let clock = clock.trim_end_matches('Z');
        let mut parts = clock.splitn(3, ':');
        let h: u32 = parts.next()?.parse().ok()?;
        let m: u32 = parts.next()?.parse().ok()?;
        let s: f64 = parts.next()?.parse().ok()?;
        if h > 23 || m > 59 || !(0.0..61.0).contains(&s) {
            return None;
        }
        Some(f64::from(h * 3600 + m * 60) + s)
    }
}

/// One satellite of a SKY report.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SkySatellite {
    /// Satellite id.
    #[serde(default, rename = "PRN", skip_serializing_if = "Option::is_none")]
    pub prn: Option<i64>,
    /// Used in the fix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub used: Option<bool>,
    /// Signal strength, dB-Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ss: Option<f64>,
}

/// A sky view (`"class":"SKY"`): DOPs and satellites.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Sky {
    /// The device it came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// Horizontal dilution of precision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hdop: Option<f64>,
    /// Position dilution of precision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pdop: Option<f64>,
    /// Satellites seen (gpsd 3.23+).
    #[serde(default, rename = "nSat", skip_serializing_if = "Option::is_none")]
    pub n_sat: Option<u32>,
    /// Satellites used (gpsd 3.23+).
    #[serde(default, rename = "uSat", skip_serializing_if = "Option::is_none")]
    pub u_sat: Option<u32>,
    /// The satellites.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub satellites: Option<Vec<SkySatellite>>,
}

impl Sky {
    /// Satellites used in the fix: `uSat`, else the count of `used` satellites.
    pub fn used(&self) -> Option<u32> {
        self.u_sat.or_else(|| {
            self.satellites.as_ref().map(|s| {
                let n = s.iter().filter(|s| s.used == Some(true)).count();
                u32::try_from(n).unwrap_or(u32::MAX)
            })
        })
    }
}

/// Attitude (`"class":"ATT"`), from a compass or IMU gpsd reads.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Att {
    /// The device it came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// Heading, degrees true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Pitch, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch: Option<f64>,
    /// Roll, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll: Option<f64>,
}

/// gpsd's version banner (`"class":"VERSION"`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Version {
    /// Release, e.g. `3.22`.
    #[serde(default)]
    pub release: String,
    /// Protocol major version.
    #[serde(default)]
    pub proto_major: u32,
    /// Protocol minor version.
    #[serde(default)]
    pub proto_minor: u32,
}

/// An error gpsd reports about a command (`"class":"ERROR"`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ErrorReport {
    /// What gpsd says.
    #[serde(default)]
    pub message: String,
}

/// One decoded line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "class")]
pub enum Report {
    /// Time, position, velocity.
    #[serde(rename = "TPV")]
    Tpv(Tpv),
    /// DOPs and satellites.
    #[serde(rename = "SKY")]
    Sky(Sky),
    /// Attitude.
    #[serde(rename = "ATT")]
    Att(Att),
    /// The banner.
    #[serde(rename = "VERSION")]
    Version(Version),
    /// A command error.
    #[serde(rename = "ERROR")]
    Error(ErrorReport),
    /// Any other class (DEVICES, WATCH, DEVICE, TOFF, PPS, ...).
    #[serde(other)]
    Other,
}

impl Report {
    /// The report as one line of JSON, CRLF-terminated (as gpsd writes it).
    pub fn to_line(&self) -> String {
        // Serialising these plain structs cannot fail (no maps with non-string keys).
        let mut s = serde_json::to_string(self).unwrap_or_default();
        s.push_str("\r\n");
        s
    }
}

/// One item out of the decoder.
// Items are matched as soon as they are made; boxing the report would only add an
// allocation per line.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum GpsdItem {
    /// A decoded report.
    Report(Report),
    /// A line that did not decode: skipped, counted.
    Rejected(GpsdError),
}

/// What the decoder has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GpsdStats {
    /// Reports decoded.
    pub reports: u64,
    /// Lines rejected (the sum of the two below).
    pub rejected: u64,
    /// Not JSON objects of the expected shape.
    pub malformed: u64,
    /// Longer than the limit.
    pub overlong: u64,
}

/// The sans-IO decoder of gpsd's JSON stream.
#[derive(Debug, Clone)]
pub struct GpsdDecoder {
    buf: Vec<u8>,
    /// Where unconsumed data starts.
    start: usize,
    /// Where to resume looking for a line ending.
    scan: usize,
    max_line: usize,
    /// Dropping the rest of an overlong line.
    discarding: bool,
    lines: u64,
    stats: GpsdStats,
}

impl Default for GpsdDecoder {
    fn default() -> Self {
        GpsdDecoder::new(DEFAULT_MAX_LINE)
    }
}

impl GpsdDecoder {
    /// A decoder with a line limit of `max_line` bytes (at least 64).
    pub fn new(max_line: usize) -> GpsdDecoder {
        GpsdDecoder {
            buf: Vec::new(),
            start: 0,
            scan: 0,
            max_line: max_line.max(64),
            discarding: false,
            lines: 0,
            stats: GpsdStats::default(),
        }
    }

    /// Append received bytes (any amount, any chunking).
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.scan -= self.start;
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Drop everything buffered (after a reconnect); counters are kept.
    pub fn clear(&mut self) {
        self.buf.clear();
        self.start = 0;
        self.scan = 0;
        self.discarding = false;
    }

    /// The counters so far.
    pub fn stats(&self) -> GpsdStats {
        self.stats
    }

    /// The next item, or `None` when more bytes are needed.
    pub fn next_item(&mut self) -> Option<GpsdItem> {
        loop {
            let data = &self.buf[self.scan..];
            match data.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    let end = self.scan + i;
                    let line_start = self.start;
                    self.start = end + 1;
                    self.scan = self.start;
                    if self.discarding {
                        self.discarding = false;
                        continue;
                    }
                    if end - line_start > self.max_line {
                        return Some(self.overlong());
                    }
                    let line = trim(&self.buf[line_start..end]);
                    if line.is_empty() {
                        continue;
                    }
                    self.lines += 1;
                    return Some(match serde_json::from_slice::<Report>(line) {
                        Ok(r) => {
                            self.stats.reports += 1;
                            GpsdItem::Report(r)
                        }
                        Err(e) => {
                            self.stats.malformed += 1;
                            self.stats.rejected += 1;
                            GpsdItem::Rejected(GpsdError::Json {
                                line: self.lines,
                                message: e.to_string(),
                            })
                        }
                    });
                }
                None => {
                    self.scan = self.buf.len();
                    let pending = self.buf.len() - self.start;
                    if pending > self.max_line {
                        // Drop what is buffered and the rest of the line when it ends.
                        self.start = self.buf.len();
                        self.scan = self.start;
                        if !self.discarding {
                            self.discarding = true;
                            return Some(self.overlong());
                        }
                    }
                    return None;
                }
            }
        }
    }

    fn overlong(&mut self) -> GpsdItem {
        self.stats.overlong += 1;
        self.stats.rejected += 1;
        GpsdItem::Rejected(GpsdError::Overlong { max: self.max_line })
    }
}

fn trim(mut s: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = s {
        if first.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    while let [rest @ .., last] = s {
        if last.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// What gpsd 3.22 wrote in `tests/tests/peer_gpsd.rs`'s first run (a real session).
    const SESSION: &str = concat!(
        "{\"class\":\"VERSION\",\"release\":\"3.22\",\"rev\":\"3.22\",\"proto_major\":3,\"proto_minor\":14}\r\n",
        "{\"class\":\"DEVICES\",\"devices\":[{\"class\":\"DEVICE\",\"path\":\"/tmp/gx/b\",\"activated\":\"2026-12-17T16:54:08.637Z\",\"native\":0,\"bps\":38400,\"parity\":\"N\",\"stopbits\":1,\"cycle\":1.00}]}\r\n",
        "{\"class\":\"WATCH\",\"enable\":true,\"json\":true,\"nmea\":false,\"raw\":0,\"scaled\":false,\"timing\":false,\"split24\":false,\"pps\":false}\r\n",
        "{\"class\":\"TPV\",\"device\":\"/tmp/gx/b\",\"mode\":3,\"time\":\"2026-12-17T16:54:09.000Z\",\"ept\":0.005,\"lat\":43.825300000,\"lon\":-70.330400000,\"altHAE\":-25.0000,\"altMSL\":5.0000,\"alt\":5.0000,\"track\":45.0000,\"magtrack\":29.8149,\"magvar\":-15.2,\"speed\":1.286,\"geoidSep\":-30.000,\"eph\":17.100}\r\n",
        "{\"class\":\"SKY\",\"device\":\"/tmp/gx/b\",\"hdop\":0.90,\"satellites\":[{\"PRN\":5,\"el\":40.0,\"az\":83.0,\"ss\":46.0,\"used\":true},{\"PRN\":7,\"ss\":0.0,\"used\":false}]}\r\n",
    );

    fn decode_all(d: &mut GpsdDecoder, input: &[u8], chunk: usize) -> Vec<GpsdItem> {
        let mut out = Vec::new();
        for part in input.chunks(chunk.max(1)) {
            d.push(part);
            while let Some(i) = d.next_item() {
                out.push(i);
            }
        }
        out
    }

    #[test]
    fn a_real_session() {
        let mut d = GpsdDecoder::default();
        let items = decode_all(&mut d, SESSION.as_bytes(), 4096);
        assert_eq!(items.len(), 5);
        let GpsdItem::Report(Report::Version(v)) = &items[0] else {
            panic!("{:?}", items[0])
        };
        assert_eq!((v.release.as_str(), v.proto_major), ("3.22", 3));
        assert_eq!(items[1], GpsdItem::Report(Report::Other));
        assert_eq!(items[2], GpsdItem::Report(Report::Other));
        let GpsdItem::Report(Report::Tpv(t)) = &items[3] else {
            panic!("{:?}", items[3])
        };
        assert!(t.has_position());
        assert_eq!((t.lat, t.lon), (Some(43.8253), Some(-70.3304)));
        assert_eq!(
            (t.track, t.speed, t.alt_msl),
            (Some(45.0), Some(1.286), Some(5.0))
        );
        assert_eq!(t.utc_secs_of_day(), Some(16.0 * 3600.0 + 54.0 * 60.0 + 9.0));
        let GpsdItem::Report(Report::Sky(s)) = &items[4] else {
            panic!("{:?}", items[4])
        };
        assert_eq!((s.hdop, s.used()), (Some(0.9), Some(1)));
        assert_eq!(d.stats().reports, 5);
    }

    #[test]
    fn bad_lines_are_counted_not_fatal() {
        let mut d = GpsdDecoder::new(100);
        let long = format!("{{\"class\":\"TPV\",\"x\":\"{}\"}}\n", "a".repeat(300));
        let input = format!(
            "not json\n{{\"class\":3}}\n{{\"class\":\"TPV\",\"lat\":\"north\"}}\n{long}\n\r\n{}",
            Report::Tpv(Tpv {
                mode: 2,
                lat: Some(1.0),
                lon: Some(2.0),
                ..Tpv::default()
            })
            .to_line()
        );
        let items = decode_all(&mut d, input.as_bytes(), 7);
        let st = d.stats();
        assert_eq!(
            (st.malformed, st.overlong, st.reports),
            (3, 1, 1),
            "{items:?}"
        );
        assert!(matches!(
            &items[0],
            GpsdItem::Rejected(GpsdError::Json { line: 1, .. })
        ));
        assert!(matches!(
            items.last(),
            Some(GpsdItem::Report(Report::Tpv(_)))
        ));
    }

    #[test]
    fn watch_commands() {
        assert_eq!(
            watch_command(None),
            "?WATCH={\"enable\":true,\"json\":true};\n"
        );
        assert_eq!(
            watch_command(Some("/dev/a\"b")),
            "?WATCH={\"enable\":true,\"json\":true,\"device\":\"/dev/a\\\"b\"};\n"
        );
    }

    #[test]
    fn times_of_day() {
        let t = |s: &str| {
            Tpv {
                time: Some(s.into()),
                ..Tpv::default()
            }
            .utc_secs_of_day()
        };
        assert_eq!(t("2026-01-02T00:00:01.500Z"), Some(1.5));
        assert_eq!(t("2026-01-02T23:59:59Z"), Some(86399.0));
        assert_eq!(t("2026-01-02T24:00:00Z"), None);
        assert_eq!(t("garbage"), None);
    }

    fn opt_f64() -> impl Strategy<Value = Option<f64>> {
        prop::option::of(-1e7f64..1e7)
    }

    fn tpv() -> impl Strategy<Value = Tpv> {
        (
            0u8..4,
            prop::option::of(0u8..10),
            prop::option::of("[0-9T:.Z-]{0,24}"),
            (opt_f64(), opt_f64(), opt_f64(), opt_f64()),
            (opt_f64(), opt_f64(), opt_f64(), opt_f64()),
            prop::option::of("[ -~]{0,20}"),
        )
            .prop_map(
                |(
                    mode,
                    status,
                    time,
                    (lat, lon, alt_msl, track),
                    (speed, climb, eph, magvar),
                    device,
                )| Tpv {
                    device,
                    mode,
                    status,
                    time,
                    lat,
                    lon,
                    alt_msl,
                    track,
                    speed,
                    climb,
                    eph,
                    magvar,
                    ..Tpv::default()
                },
            )
    }

    fn report() -> impl Strategy<Value = Report> {
        prop_oneof![
            tpv().prop_map(Report::Tpv),
            (
                opt_f64(),
                prop::option::of(0u32..40),
                prop::collection::vec((0i64..300, any::<bool>()), 0..20)
            )
                .prop_map(|(hdop, u_sat, sats)| Report::Sky(Sky {
                    hdop,
                    u_sat,
                    satellites: Some(
                        sats.into_iter()
                            .map(|(p, u)| SkySatellite {
                                prn: Some(p),
                                used: Some(u),
                                ss: None
                            })
                            .collect()
                    ),
                    ..Sky::default()
                })),
            (opt_f64(), opt_f64()).prop_map(|(heading, roll)| Report::Att(Att {
                heading,
                roll,
                ..Att::default()
            })),
            "[ -~]{0,30}".prop_map(|message| Report::Error(ErrorReport { message })),
        ]
    }

    proptest! {
        #[test]
        fn reports_round_trip_at_every_chunk_size(
            reports in prop::collection::vec(report(), 1..6),
            chunk in 1usize..64,
        ) {
            let text: String = reports.iter().map(Report::to_line).collect();
            let mut d = GpsdDecoder::default();
            let got = decode_all(&mut d, text.as_bytes(), chunk);
            let want: Vec<GpsdItem> = reports.into_iter().map(GpsdItem::Report).collect();
            prop_assert_eq!(got, want);
        }

        #[test]
        fn garbage_never_panics_and_good_lines_survive(
            garbage in prop::collection::vec(any::<u8>(), 0..3000),
            r in report(),
            chunk in 1usize..50,
        ) {
            let mut input = garbage.clone();
            input.push(b'\n');
            input.extend_from_slice(r.to_line().as_bytes());
            let mut d = GpsdDecoder::new(1024);
            let got = decode_all(&mut d, &input, chunk);
            let st = d.stats();
            prop_assert_eq!(st.rejected, st.malformed + st.overlong);
            prop_assert_eq!(got.last(), Some(&GpsdItem::Report(r)));
        }
    }
}
