//! The NMEA 0183 codec against an independent peer, PyPI `pynmea2` 1.19.0
//! (issue 11; platforms spec §3, §8), through `tests/peers/nmea_peer.py`:
//!
//! * (a) pynmea2 parses every sentence type our encoder writes (a few hundred,
//!   seeded random values) and its fields equal ours;
//! * (b) pynmea2 renders a few thousand sentences from seeded random values
//!   (padded and unpadded degrees, unpadded PRNs, GNS mode strings such as
//!   "AAN", empty fields, every RMC version) and we parse them with equal fields;
//! * (c) pynmea2 parses every sentence our NMEA twin (`drivers::gps::NmeaTwin`) writes,
//!   about 11,000 from four twins (GP/GN/GL talkers, HE/HC gyros, fix qualities 0, 1, 2
//!   and 4, both hemispheres, the equator, the prime meridian and the antimeridian, rates
//!   of 5 to 20 Hz, noise, dropouts, corrupted bytes): its fields equal ours, those of
//!   the noise-free twin equal the vehicle's state to the twin's rounding, and every line
//!   with a corrupted byte is rejected by both.
//!
//! Both sides reduce a sentence to the same record (`KIND`, then `name=value`
//! fields, empty for absent). Numbers are compared with a tolerance of
//! 1e-9 relative (at least 1e-9 absolute), times within 2 µs (pynmea2 turns
//! fractions of a second into microseconds through a float and truncates),
//! dates by day, month and two-digit year (pynmea2's `%y` pivot is 1969, ours
//! 1980); letters and text exactly. pynmea2 has no THS: the script registers
//! one (field names only) through pynmea2's own sentence-class mechanism.
//! Skips with a message where the peer venv is absent.

use std::io::Write;
use std::process::{Command, Stdio};

use backseat_protocols::nmea0183::{
    parse_line, Config, Date, FaaMode, Gga, GgaQuality, Gns, Gsa, GsaFix, Hdg, Hdt, ModeString,
    NavStatus, Proprietary, Rmc, Rot, SelectionMode, Sentence, Status, Talker, Ths, ThsMode, Time,
    Unknown, Vtg, Zda, GSA_SLOTS,
};

/// A sentence as (kind, fields), both sides' common form.
type Record = (String, Vec<(String, String)>);

fn rec(kind: &str, fields: Vec<(&str, String)>) -> Record {
    (
        kind.to_string(),
        fields
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
    )
}

fn f(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:?}"))
}

fn u<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

fn ch(v: Option<u8>) -> String {
    v.map_or(String::new(), |b| char::from(b).to_string())
}

fn t(v: Option<Time>) -> String {
    f(v.map(|t| t.seconds_of_day()))
}

/// Our record of a decoded sentence.
fn ours(s: &Sentence<'_>) -> Record {
    match s {
        Sentence::Gga(g) => rec(
            "GGA",
            vec![
                ("time", t(g.time)),
                ("lat", f(g.lat_deg)),
                ("lon", f(g.lon_deg)),
                ("quality", u(g.quality.map(GgaQuality::as_u8))),
                ("sats", u(g.satellites)),
                ("hdop", f(g.hdop)),
                ("alt", f(g.altitude_m)),
                ("geoid", f(g.geoid_separation_m)),
                ("age", f(g.dgps_age_s)),
                ("station", u(g.dgps_station)),
            ],
        ),
        Sentence::Rmc(r) => rec(
            "RMC",
            vec![
                ("time", t(r.time)),
                ("status", ch(r.status.map(Status::as_byte))),
                ("lat", f(r.lat_deg)),
                ("lon", f(r.lon_deg)),
                ("sog", f(r.sog_kn)),
                ("cog", f(r.cog_deg)),
                (
                    "date",
                    r.date.map_or(String::new(), |d| {
                        format!("{:04}-{:02}-{:02}", d.year, d.month, d.day)
                    }),
                ),
                ("magvar", f(r.magnetic_variation_deg)),
                ("mode", ch(r.mode.map(FaaMode::as_byte))),
                ("nav_status", ch(r.nav_status.map(NavStatus::as_byte))),
            ],
        ),
        Sentence::Vtg(v) => rec(
            "VTG",
            vec![
                ("cog_true", f(v.cog_true_deg)),
                ("cog_mag", f(v.cog_magnetic_deg)),
                ("sog_kn", f(v.sog_kn)),
                ("sog_kmh", f(v.sog_kmh)),
                ("mode", ch(v.mode.map(FaaMode::as_byte))),
            ],
        ),
        Sentence::Hdt(h) => rec("HDT", vec![("heading", f(h.heading_deg))]),
        Sentence::Hdg(h) => rec(
            "HDG",
            vec![
                ("heading", f(h.sensor_heading_deg)),
                ("deviation", f(h.deviation_deg)),
                ("variation", f(h.variation_deg)),
            ],
        ),
        Sentence::Gsa(g) => {
            let mut v = vec![
                (
                    "selection".to_string(),
                    ch(g.selection.map(SelectionMode::as_byte)),
                ),
                ("fix".to_string(), ch(g.fix.map(GsaFix::as_byte))),
            ];
            for (i, s) in g.satellites.iter().enumerate() {
                v.push((format!("sv{:02}", i + 1), u(*s)));
            }
            v.push(("pdop".into(), f(g.pdop)));
            v.push(("hdop".into(), f(g.hdop)));
            v.push(("vdop".into(), f(g.vdop)));
            v.push(("system".into(), u(g.system_id)));
            ("GSA".into(), v)
        }
        Sentence::Gns(g) => rec(
            "GNS",
            vec![
                ("time", t(g.time)),
                ("lat", f(g.lat_deg)),
                ("lon", f(g.lon_deg)),
                (
                    "mode",
                    g.mode.map_or(String::new(), |m| m.as_str().to_string()),
                ),
                ("sats", u(g.satellites)),
                ("hdop", f(g.hdop)),
                ("alt", f(g.altitude_m)),
                ("geoid", f(g.geoid_separation_m)),
                ("age", f(g.dgps_age_s)),
                ("station", u(g.dgps_station)),
                ("nav_status", ch(g.nav_status.map(NavStatus::as_byte))),
            ],
        ),
        Sentence::Zda(z) => rec(
            "ZDA",
            vec![
                ("time", t(z.time)),
                ("day", u(z.day)),
                ("month", u(z.month)),
                ("year", u(z.year)),
                ("zone_h", u(z.zone_hours)),
                ("zone_m", u(z.zone_minutes)),
            ],
        ),
        Sentence::Ths(h) => rec(
            "THS",
            vec![
                ("heading", f(h.heading_deg)),
                ("mode", ch(h.mode.map(ThsMode::as_byte))),
            ],
        ),
        Sentence::Rot(r) => rec(
            "ROT",
            vec![
                ("rate", f(r.rate_deg_per_min)),
                ("status", ch(r.status.map(Status::as_byte))),
            ],
        ),
        Sentence::Proprietary(p) => rec(
            "P",
            vec![(
                "text",
                match p.data() {
                    Some(d) => format!("{},{d}", p.key()),
                    None => p.key().to_string(),
                },
            )],
        ),
        Sentence::Unknown(x) => rec(
            "OTHER",
            vec![(
                "text",
                format!("{}{},{}", x.talker(), x.kind(), x.data().unwrap_or("")),
            )],
        ),
    }
}

/// Parse one line of the script's output.
fn parse_record(line: &str) -> Result<Record, String> {
    let mut parts = line.split('\t');
    let kind = parts.next().unwrap_or_default().to_string();
    if kind == "ERROR" {
        return Err(line.to_string());
    }
    let fields = parts
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            (k.to_string(), v.to_string())
        })
        .collect();
    Ok((kind, fields))
}

/// Compare records (see the module doc for the tolerances).
fn compare(theirs: &Record, ours: &Record) -> Result<(), String> {
    if theirs.0 != ours.0 || theirs.1.len() != ours.1.len() {
        return Err(format!(
            "shape differs:\n  pynmea2 {theirs:?}\n  ours    {ours:?}"
        ));
    }
    for ((ka, a), (kb, b)) in theirs.1.iter().zip(&ours.1) {
        if ka != kb {
            return Err(format!("field names differ: {ka} vs {kb}"));
        }
        let ok = match ka.as_str() {
            _ if a == b => true,
            "date" => a.len() == 10 && b.len() == 10 && a[2..] == b[2..],
            "text" | "status" | "mode" | "nav_status" | "selection" | "fix" => false,
            key => match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(y)) if key == "time" => (x - y).abs() <= 2e-6,
                (Ok(x), Ok(y)) => (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                _ => false,
            },
        };
        if !ok {
            return Err(format!(
                "{} field {ka}: pynmea2 {a:?}, ours {b:?}",
                theirs.0
            ));
        }
    }
    Ok(())
}

/// splitmix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, p_percent: u64) -> bool {
        self.below(100) < p_percent
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }
    /// A value in [lo, hi) rounded to 0–3 decimals, or `None` one time in ten.
    fn num(&mut self, lo: f64, hi: f64) -> Option<f64> {
        if self.chance(10) {
            return None;
        }
        let s = 10f64.powi(self.below(4) as i32);
        let x = lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64;
        Some((x * s).round() / s)
    }
    /// `Some(f(self))`, or `None` one time in ten.
    fn opt<T>(&mut self, f: impl FnOnce(&mut Self) -> T) -> Option<T> {
        if self.chance(10) {
            None
        } else {
            Some(f(self))
        }
    }
    fn talker(&mut self) -> Talker {
        self.pick(&[
            Talker::GP,
            Talker::GN,
            Talker::GL,
            Talker::GA,
            Talker::GB,
            Talker::BD,
            Talker::HE,
            Talker::HC,
            Talker::IN,
        ])
    }
    fn time(&mut self) -> Option<Time> {
        // No leap second: pynmea2 (Python's datetime) cannot hold one.
        let n = self.pick(&[0, 500_000_000, 250_000_000, 123_000_000]);
        self.opt(|r| Time::new(r.below(24) as u8, r.below(60) as u8, r.below(60) as u8, n).unwrap())
    }
    fn coords(&mut self) -> (Option<f64>, Option<f64>) {
        if self.chance(10) {
            return (None, None);
        }
        let lat = (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 180.0 - 90.0;
        let lon = (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 360.0 - 180.0;
        (Some(lat), Some(lon))
    }
}

/// `n` sentences of every type our encoder writes, seeded.
fn our_sentences(n: usize, rng: &mut Rng) -> Vec<String> {
    let mut out = Vec::new();
    for i in 0..n {
        let talker = rng.talker();
        let s = match i % 12 {
            0 => {
                let (lat, lon) = rng.coords();
                Sentence::Gga(Gga {
                    talker,
                    time: rng.time(),
                    lat_deg: lat,
                    lon_deg: lon,
                    quality: rng.opt(|rng| rng.pick(GgaQuality::ALL)),
                    satellites: rng.opt(|rng| rng.below(40) as u8),
                    hdop: rng.num(0.5, 99.0),
                    altitude_m: rng.num(-50.0, 3000.0),
                    geoid_separation_m: rng.num(-100.0, 100.0),
                    dgps_age_s: rng.num(0.0, 30.0),
                    dgps_station: rng.opt(|rng| rng.below(1024) as u16),
                })
            }
            1 => {
                let (lat, lon) = rng.coords();
                let mode = rng.opt(|rng| rng.pick(FaaMode::ALL));
                Sentence::Rmc(Rmc {
                    talker,
                    time: rng.time(),
                    status: rng.opt(|rng| rng.pick(Status::ALL)),
                    lat_deg: lat,
                    lon_deg: lon,
                    sog_kn: rng.num(0.0, 40.0),
                    cog_deg: rng.num(0.0, 360.0),
                    date: rng.opt(|rng| {
                        Date::new(
                            1980 + rng.below(100) as u16,
                            1 + rng.below(12) as u8,
                            1 + rng.below(28) as u8,
                        )
                        .unwrap()
                    }),
                    magnetic_variation_deg: rng.num(-30.0, 30.0),
                    mode,
                    nav_status: if mode.is_some() {
                        rng.opt(|rng| rng.pick(NavStatus::ALL))
                    } else {
                        None
                    },
                })
            }
            2 => Sentence::Vtg(Vtg {
                talker,
                cog_true_deg: rng.num(0.0, 360.0),
                cog_magnetic_deg: rng.num(0.0, 360.0),
                sog_kn: rng.num(0.0, 40.0),
                sog_kmh: rng.num(0.0, 75.0),
                mode: rng.opt(|rng| rng.pick(FaaMode::ALL)),
            }),
            3 => Sentence::Hdt(Hdt {
                talker,
                heading_deg: rng.num(0.0, 360.0),
            }),
            4 => Sentence::Hdg(Hdg {
                talker,
                sensor_heading_deg: rng.num(0.0, 360.0),
                deviation_deg: rng.num(-10.0, 10.0),
                variation_deg: rng.num(-30.0, 30.0),
            }),
            5 => {
                let mut sats = [None; GSA_SLOTS];
                for s in sats.iter_mut().take(rng.below(13) as usize) {
                    *s = Some(1 + rng.below(200) as u16);
                }
                Sentence::Gsa(Gsa {
                    talker,
                    selection: rng.opt(|rng| rng.pick(SelectionMode::ALL)),
                    fix: rng.opt(|rng| rng.pick(GsaFix::ALL)),
                    satellites: sats,
                    pdop: rng.num(0.5, 20.0),
                    hdop: rng.num(0.5, 20.0),
                    vdop: rng.num(0.5, 20.0),
                    system_id: if rng.chance(50) {
                        Some(1 + rng.below(6) as u8)
                    } else {
                        None
                    },
                })
            }
            6 => {
                let (lat, lon) = rng.coords();
                let modes: Vec<FaaMode> = (0..1 + rng.below(6))
                    .map(|_| rng.pick(FaaMode::ALL))
                    .collect();
                Sentence::Gns(Gns {
                    talker,
                    time: rng.time(),
                    lat_deg: lat,
                    lon_deg: lon,
                    mode: rng.opt(|_| ModeString::new(&modes).unwrap()),
                    satellites: rng.opt(|rng| rng.below(60) as u8),
                    hdop: rng.num(0.5, 99.0),
                    altitude_m: rng.num(-50.0, 3000.0),
                    geoid_separation_m: rng.num(-100.0, 100.0),
                    dgps_age_s: rng.num(0.0, 30.0),
                    dgps_station: rng.opt(|rng| rng.below(1024) as u16),
                    nav_status: rng.opt(|rng| rng.pick(NavStatus::ALL)),
                })
            }
            7 => Sentence::Zda(Zda {
                talker,
                time: rng.time(),
                day: rng.opt(|rng| 1 + rng.below(31) as u8),
                month: rng.opt(|rng| 1 + rng.below(12) as u8),
                year: rng.opt(|rng| 1980 + rng.below(100) as u16),
                zone_hours: rng.opt(|rng| rng.below(27) as i8 - 13),
                zone_minutes: rng.opt(|rng| rng.pick(&[0i8, 30, 45])),
            }),
            8 => Sentence::Ths(Ths {
                talker,
                heading_deg: rng.num(0.0, 360.0),
                mode: rng.opt(|rng| rng.pick(ThsMode::ALL)),
            }),
            9 => Sentence::Rot(Rot {
                talker,
                rate_deg_per_min: rng.num(-500.0, 500.0),
                status: rng.opt(|rng| rng.pick(Status::ALL)),
            }),
            10 => {
                // Keys pynmea2 has no parser for (it has e.g. PUBX, PGRM…).
                let key = rng.pick(&["PYDIR", "PXYZ", "PBSB1", "PQQQ"]);
                let data: Vec<String> = (0..rng.below(5))
                    .map(|_| format!("{}", rng.below(201) as i64 - 100))
                    .collect();
                let data: &'static str = Box::leak(data.join(",").into_boxed_str());
                Sentence::Proprietary(Proprietary::new(key, Some(data)).unwrap())
            }
            _ => {
                let data: &'static str =
                    Box::leak(format!("1,1,{:02}", rng.below(40)).into_boxed_str());
                Sentence::Unknown(Unknown::new(b'$', talker, "GSV", Some(data)).unwrap())
            }
        };
        out.push(s.to_line());
    }
    out
}

fn run_peer(args: &[&str], stdin: &str) -> Option<String> {
    let py = backseat_e2e::peer_python("peer_nmea (pynmea2)")?;
    let script = backseat_e2e::peers_dir().join("nmea_peer.py");
    let mut child = Command::new(py)
        .arg(script)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the peer");
    // Written from another thread: the peer answers line by line, and a large input
    // would otherwise fill both pipes.
    let mut input = child.stdin.take().expect("stdin");
    let stdin = stdin.to_string();
    let writer = std::thread::spawn(move || {
        input
            .write_all(stdin.as_bytes())
            .expect("write to the peer");
    });
    let out = child.wait_with_output().expect("peer output");
    writer.join().expect("the writer thread");
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8(out.stdout).expect("utf-8"))
}

#[test]
fn pynmea2_parses_what_we_write() {
    let mut rng = Rng(0x0A11_2026);
    let lines = our_sentences(360, &mut rng);
    let Some(out) = run_peer(&["parse"], &lines.concat()) else {
        return;
    };
    let theirs: Vec<&str> = out.lines().collect();
    assert_eq!(theirs.len(), lines.len(), "one record per sentence");
    let mut failures = Vec::new();
    for (line, t) in lines.iter().zip(&theirs) {
        let ours_now = ours(
            &parse_line(line.trim_end().as_bytes(), &Config::default())
                .expect("our own sentence decodes"),
        );
        match parse_record(t).and_then(|r| compare(&r, &ours_now)) {
            Ok(()) => {}
            Err(e) => failures.push(format!("{}: {e}", line.trim_end())),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} differ:\n{}",
        failures.len(),
        lines.len(),
        failures.join("\n")
    );
    let kinds: std::collections::BTreeSet<&str> = theirs
        .iter()
        .map(|t| t.split('\t').next().unwrap_or(""))
        .collect();
    assert_eq!(
        kinds.len(),
        12,
        "every sentence type was checked: {kinds:?}"
    );
    println!(
        "pynmea2 read {} of our sentences ({} kinds) with equal fields",
        lines.len(),
        kinds.len()
    );
}

#[test]
fn we_parse_what_pynmea2_writes() {
    let Some(out) = run_peer(&["generate", "3000", "20261213"], "") else {
        return;
    };
    let mut failures = Vec::new();
    let mut n = 0;
    for l in out.lines() {
        let (sentence, record) = l.split_once('\t').expect("sentence<TAB>record");
        n += 1;
        let theirs = parse_record(record).expect("a record");
        match parse_line(sentence.as_bytes(), &Config::default()) {
            Ok(s) => {
                if let Err(e) = compare(&theirs, &ours(&s)) {
                    failures.push(format!("{sentence}: {e}"));
                }
            }
            Err(e) => failures.push(format!("{sentence}: we reject it: {e}")),
        }
    }
    assert_eq!(n, 3000);
    assert!(
        failures.is_empty(),
        "{} of {n} differ:\n{}",
        failures.len(),
        failures[..failures.len().min(30)].join("\n")
    );
    println!("we read {n} pynmea2 sentences with equal fields");
}

/// A vehicle moving along a straight line with a turning heading, from `(lat0, lon0)`.
fn twin_state(t: f64, lat0: f64, lon0: f64) -> backseat_drivers::twin::VehicleState {
    let k = t - 1.8e9;
    backseat_drivers::twin::VehicleState {
        time_s: t,
        lat_deg: lat0 + k * 2e-6,
        lon_deg: lon0 - k * 3e-6,
        x_m: 0.0,
        y_m: 0.0,
        // Through the whole circle and across 360/0 (with the twin's rounding to 0.01°).
        heading_deg: (k * 7.3).rem_euclid(360.0) - 0.001,
        speed_mps: 1.0 + (k * 0.1).sin(),
        cog_deg: (k * 7.3 + 5.0).rem_euclid(360.0),
        sog_mps: (1.0 + (k * 0.1).sin()).max(0.0),
        depth_m: 0.0,
        yaw_rate_dps: 7.3,
        battery_v: 16.0,
    }
}

#[test]
fn pynmea2_parses_every_sentence_our_twin_writes() {
    use backseat_drivers::gps::{NmeaTwin, NmeaTwinConfig};
    // Four twins: noise-free GPS in the north-west, noisy GN RTK with corrupted bytes in
    // the south-east, no fix (status V) across the equator and the prime meridian, and
    // 20 Hz near the pole and the antimeridian.
    let cases: [(NmeaTwinConfig, f64, f64); 4] = [
        (NmeaTwinConfig::default(), 43.825, -70.330),
        (
            NmeaTwinConfig {
                talker: "GN".into(),
                quality: 4,
                satellites: 23,
                hdop: 0.61,
                position_noise_m: 1.5,
                heading_noise_deg: 0.5,
                speed_noise_mps: 0.05,
                dropout_rate: 0.05,
                dropout_s: 2.0,
                corrupt_fraction: 0.05,
                seed: 11,
                ..NmeaTwinConfig::default()
            },
            -33.86,
            151.21,
        ),
        (
            NmeaTwinConfig {
                talker: "GN".into(),
                heading_talker: "HC".into(),
                quality: 0,
                satellites: 0,
                hdop: 99.0,
                ..NmeaTwinConfig::default()
            },
            -0.0002,
            0.0003,
        ),
        (
            NmeaTwinConfig {
                gga_hz: 20.0,
                rmc_hz: 5.0,
                vtg_hz: 20.0,
                hdt_hz: 20.0,
                talker: "GL".into(),
                quality: 2,
                ..NmeaTwinConfig::default()
            },
            89.99,
            179.9995,
        ),
    ];
    // Every line the twins wrote (split at any line end, as both readers split), with
    // the state it came from.
    let mut lines: Vec<(Vec<u8>, usize, backseat_drivers::twin::VehicleState)> = Vec::new();
    let mut written = 0;
    let mut corrupted = 0;
    for (case, (cfg, lat0, lon0)) in cases.iter().enumerate() {
        let mut twin = NmeaTwin::new(cfg).expect("a valid twin");
        let mut t = 1.8e9;
        while t < 1.8e9 + 60.0 {
            let s = twin_state(t, *lat0, *lon0);
            let bytes = twin.step(&s).to_vec();
            for l in bytes.split(|&b| b == b'\r' || b == b'\n') {
                if !l.is_empty() {
                    lines.push((l.to_vec(), case, s));
                }
            }
            t += 0.025;
        }
        written += twin.stats().sentences;
        corrupted += twin.stats().corrupted;
    }
    assert!(written > 8000, "{written} sentences");
    assert!(corrupted > 50, "{corrupted} corrupted");
    let input: String = lines
        .iter()
        .map(|(l, ..)| format!("{}\n", String::from_utf8_lossy(l)))
        .collect();
    let Some(out) = run_peer(&["parse"], &input) else {
        return;
    };
    let theirs: Vec<&str> = out.lines().collect();
    assert_eq!(theirs.len(), lines.len(), "one record per line");
    let mut failures = Vec::new();
    let mut both_read = 0;
    let mut both_rejected = 0;
    let mut kinds = std::collections::BTreeSet::new();
    for ((line, case, state), t) in lines.iter().zip(&theirs) {
        let shown = String::from_utf8_lossy(line);
        let ours_now = parse_line(line, &Config::default()).map(|s| ours(&s));
        match (parse_record(t), ours_now) {
            (Ok(theirs), Ok(ours_now)) => {
                both_read += 1;
                kinds.insert(theirs.0.clone());
                if let Err(e) = compare(&theirs, &ours_now) {
                    failures.push(format!("{shown}: {e}"));
                    continue;
                }
                // The noise-free twin: pynmea2's values are the vehicle's (to the
                // twin's rounding: 1e-6 minute, 0.01°, 0.001 kn).
                if *case == 0 {
                    let get = |k: &str| {
                        theirs
                            .1
                            .iter()
                            .find(|(n, _)| n == k)
                            .and_then(|(_, v)| v.parse::<f64>().ok())
                    };
                    let near = |k: &str, want: f64, tol: f64| match get(k) {
                        Some(v) if (v - want).abs() <= tol => Ok(()),
                        v => Err(format!("{k}: pynmea2 {v:?}, vehicle {want}")),
                    };
                    let heading = |d: f64| (d * 100.0).round().rem_euclid(36_000.0) / 100.0;
                    let r = match theirs.0.as_str() {
                        "GGA" => {
                            near("lat", state.lat_deg, 2e-8).and(near("lon", state.lon_deg, 2e-8))
                        }
                        "RMC" => near("lat", state.lat_deg, 2e-8)
                            .and(near("lon", state.lon_deg, 2e-8))
                            .and(near("sog", state.sog_mps * 3600.0 / 1852.0, 6e-4))
                            .and(near("cog", heading(state.cog_deg), 1e-9)),
                        "VTG" => near("sog_kn", state.sog_mps * 3600.0 / 1852.0, 6e-4).and(near(
                            "cog_true",
                            heading(state.cog_deg),
                            1e-9,
                        )),
                        "HDT" => near("heading", heading(state.heading_deg), 1e-9),
                        _ => Ok(()),
                    };
                    if let Err(e) = r {
                        failures.push(format!("{shown}: {e}"));
                    }
                }
            }
            (Err(_), Err(_)) => both_rejected += 1,
            (theirs, ours_now) => failures.push(format!(
                "{shown}: pynmea2 {theirs:?}, ours {:?}",
                ours_now.map_err(|e| e.to_string())
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} lines differ:\n{}",
        failures.len(),
        lines.len(),
        failures[..failures.len().min(30)].join("\n")
    );
    let kinds: Vec<&str> = kinds.iter().map(String::as_str).collect();
    assert_eq!(kinds, ["GGA", "HDT", "RMC", "VTG"]);
    assert_eq!(
        both_read as u64,
        written - corrupted,
        "every intact sentence read by both"
    );
    assert!(
        both_rejected as u64 >= corrupted,
        "every corrupted one rejected by both"
    );
    println!(
        "pynmea2 and we read {both_read} twin sentences with equal fields and both rejected \
         {both_rejected} lines ({corrupted} sentences corrupted by the twin)"
    );
}
