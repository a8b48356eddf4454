//! Our NMEA 0183 decoding checked against the `nmea` crate 0.8 as an oracle
//! (issue 11; platforms spec §3): seeded random GGA, RMC, VTG, HDT, GSA, GNS
//! and ZDA sentences, written by our encoder within what that crate accepts
//! (a checksum, an RMC status, a GNS satellite count, GNS mode strings of at
//! most two letters, all three GSA DOPs), are parsed by both, and every field the crate reports
//! must agree with ours: coordinates within 1e-9°, its `f32` fields within
//! 1e-6 relative, times and dates exactly, and the fix-validity rules
//! ([`GgaQuality::is_valid`], [`ModeString::is_valid`]) the same as its
//! `FixType::is_valid`.

use backseat_protocols::nmea0183::{
    parse_line, Config, Date, FaaMode, Gga, GgaQuality, Gns, Gsa, GsaFix, Hdt, ModeString,
    NavStatus, Rmc, SelectionMode, Sentence, Status, Talker, Time, Vtg, Zda, GSA_SLOTS,
};
use nmea::sentences::FixType;
use nmea::ParseResult;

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
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn num(&mut self, lo: f64, hi: f64, dp: i32) -> Option<f64> {
        if self.below(10) == 0 {
            return None;
        }
        let s = 10f64.powi(dp);
        Some(((lo + (hi - lo) * self.unit()) * s).round() / s)
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }
    fn time(&mut self) -> Option<Time> {
        let ms = if self.below(2) == 0 {
            0
        } else {
            self.below(1000) as u32
        };
        Time::new(
            self.below(24) as u8,
            self.below(60) as u8,
            self.below(60) as u8,
            ms * 1_000_000,
        )
    }
    fn coords(&mut self) -> (Option<f64>, Option<f64>) {
        if self.below(10) == 0 {
            return (None, None);
        }
        (
            Some(self.unit() * 180.0 - 90.0),
            Some(self.unit() * 360.0 - 180.0),
        )
    }
}

/// chrono's `NaiveTime` Display for whole seconds or milliseconds.
fn time_text(t: Option<Time>) -> Option<String> {
    t.map(|t| {
        let mut s = format!("{:02}:{:02}:{:02}", t.hour, t.minute, t.second);
        if t.nanos != 0 {
            s.push_str(&format!(".{:03}", t.nanos / 1_000_000));
        }
        s
    })
}

fn near64(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9,
        (None, None) => true,
        _ => false,
    }
}

fn near32(ours: Option<f64>, theirs: Option<f32>) -> bool {
    match (ours, theirs) {
        (Some(x), Some(y)) => (x - f64::from(y)).abs() <= 1e-6 * x.abs().max(1.0),
        (None, None) => true,
        _ => false,
    }
}

fn fix_type(q: GgaQuality) -> FixType {
    FixType::from(char::from(q.as_byte()))
}

fn sentences(n: usize) -> Vec<Sentence<'static>> {
    let mut rng = Rng(0x0AC1E);
    let talkers = [Talker::GP, Talker::GN, Talker::GL, Talker::GA, Talker::GB];
    (0..n)
        .map(|i| {
            let talker = rng.pick(&talkers);
            match i % 7 {
                0 => {
                    let (lat, lon) = rng.coords();
                    let mut g = Gga::new(talker);
                    g.time = rng.time();
                    (g.lat_deg, g.lon_deg) = (lat, lon);
                    g.quality = Some(rng.pick(GgaQuality::ALL));
                    g.satellites = Some(rng.below(30) as u8);
                    g.hdop = rng.num(0.5, 99.0, 2);
                    g.altitude_m = rng.num(-50.0, 3000.0, 1);
                    g.geoid_separation_m = rng.num(-100.0, 100.0, 1);
                    Sentence::Gga(g)
                }
                1 => {
                    let (lat, lon) = rng.coords();
                    let mut r = Rmc::new(talker);
                    r.time = rng.time();
                    r.status = Some(rng.pick(Status::ALL));
                    (r.lat_deg, r.lon_deg) = (lat, lon);
                    r.sog_kn = rng.num(0.0, 40.0, 3);
                    r.cog_deg = rng.num(0.0, 360.0, 2);
                    r.date = Date::new(
                        2000 + rng.below(80) as u16,
                        1 + rng.below(12) as u8,
                        1 + rng.below(28) as u8,
                    );
                    r.magnetic_variation_deg = rng.num(-30.0, 30.0, 1);
                    r.mode = Some(rng.pick(&[
                        FaaMode::Autonomous,
                        FaaMode::Differential,
                        FaaMode::Estimated,
                        FaaMode::NoFix,
                    ]));
                    r.nav_status = if rng.below(2) == 0 {
                        Some(rng.pick(NavStatus::ALL))
                    } else {
                        None
                    };
                    Sentence::Rmc(r)
                }
                2 => {
                    let mut v = Vtg::new(talker);
                    v.cog_true_deg = rng.num(0.0, 360.0, 2);
                    v.cog_magnetic_deg = rng.num(0.0, 360.0, 2);
                    v.sog_kn = rng.num(0.0, 40.0, 3);
                    v.sog_kmh = v.sog_kn.map(|k| (k * 1852.0).round() / 1000.0);
                    v.mode = Some(FaaMode::Autonomous);
                    Sentence::Vtg(v)
                }
                3 => Sentence::Hdt(Hdt {
                    talker,
                    heading_deg: rng.num(0.0, 360.0, 2),
                }),
                4 => {
                    let mut g = Gsa::new(talker);
                    g.selection = Some(rng.pick(SelectionMode::ALL));
                    g.fix = Some(rng.pick(GsaFix::ALL));
                    let used = rng.below(GSA_SLOTS as u64 + 1) as usize;
                    for s in g.satellites.iter_mut().take(used) {
                        *s = Some(1 + rng.below(96) as u16);
                    }
                    // The crate needs all three DOPs (it rejects an empty one).
                    g.pdop = Some(rng.unit() * 20.0);
                    g.hdop = Some((rng.unit() * 2000.0).round() / 100.0);
                    g.vdop = Some(1.0 + rng.below(20) as f64);
                    Sentence::Gsa(g)
                }
                5 => {
                    let (lat, lon) = rng.coords();
                    let mut g = Gns::new(talker);
                    g.time = rng.time();
                    (g.lat_deg, g.lon_deg) = (lat, lon);
                    let modes: Vec<FaaMode> = (0..1 + rng.below(2))
                        .map(|_| rng.pick(FaaMode::ALL))
                        .collect();
                    g.mode = ModeString::new(&modes);
                    g.satellites = Some(rng.below(40) as u8);
                    g.hdop = rng.num(0.5, 99.0, 1);
                    g.altitude_m = rng.num(-50.0, 3000.0, 2);
                    g.geoid_separation_m = rng.num(-100.0, 100.0, 2);
                    Sentence::Gns(g)
                }
                _ => Sentence::Zda(Zda {
                    talker,
                    time: rng.time(),
                    day: Some(1 + rng.below(28) as u8),
                    month: Some(1 + rng.below(12) as u8),
                    year: Some(1990 + rng.below(60) as u16),
                    zone_hours: Some(rng.below(27) as i8 - 13),
                    zone_minutes: Some(rng.pick(&[0i8, 30, 45])),
                }),
            }
        })
        .collect()
}

/// Compare one sentence; `Err` says which field differs.
fn agree(ours: &Sentence<'_>, theirs: &ParseResult) -> Result<(), String> {
    let ok = |c: bool, what: &str| if c { Ok(()) } else { Err(what.to_string()) };
    match (ours, theirs) {
        (Sentence::Gga(o), ParseResult::GGA(t)) => {
            ok(
                time_text(o.time) == t.fix_time.map(|x| x.to_string()),
                "time",
            )?;
            ok(
                near64(o.lat_deg, t.latitude) && near64(o.lon_deg, t.longitude),
                "position",
            )?;
            ok(o.quality.map(fix_type) == t.fix_type, "fix type")?;
            ok(
                o.quality.map(GgaQuality::is_valid) == t.fix_type.map(FixType::is_valid),
                "validity",
            )?;
            ok(
                o.satellites.map(u32::from) == t.fix_satellites,
                "satellites",
            )?;
            ok(near32(o.hdop, t.hdop), "hdop")?;
            ok(near32(o.altitude_m, t.altitude), "altitude")?;
            ok(
                near32(o.geoid_separation_m, t.geoid_separation),
                "geoid separation",
            )
        }
        (Sentence::Rmc(o), ParseResult::RMC(t)) => {
            ok(
                time_text(o.time) == t.fix_time.map(|x| x.to_string()),
                "time",
            )?;
            let valid = !matches!(
                t.status_of_fix,
                nmea::sentences::rmc::RmcStatusOfFix::Invalid
            );
            ok((o.status == Some(Status::Valid)) == valid, "status")?;
            ok(
                near64(o.lat_deg, t.lat) && near64(o.lon_deg, t.lon),
                "position",
            )?;
            ok(
                near32(o.sog_kn, t.speed_over_ground) && near32(o.cog_deg, t.true_course),
                "speed/course",
            )?;
            let date = o
                .date
                .map(|d| format!("{:04}-{:02}-{:02}", d.year, d.month, d.day));
            ok(date == t.fix_date.map(|d| d.to_string()), "date")?;
            ok(
                near32(o.magnetic_variation_deg, t.magnetic_variation),
                "magnetic variation",
            )?;
            ok(
                o.mode.map(FaaMode::as_byte).map(char::from) == t.faa_mode.map(faa_letter),
                "mode",
            )
        }
        (Sentence::Vtg(o), ParseResult::VTG(t)) => ok(
            near32(o.cog_true_deg, t.true_course) && near32(o.sog_kn, t.speed_over_ground),
            "course/speed",
        ),
        (Sentence::Hdt(o), ParseResult::HDT(t)) => ok(near32(o.heading_deg, t.heading), "heading"),
        (Sentence::Gsa(o), ParseResult::GSA(t)) => {
            ok(
                o.used().map(u32::from).collect::<Vec<_>>()
                    == t.fix_sats_prn.iter().copied().collect::<Vec<_>>(),
                "satellites",
            )?;
            ok(
                near32(o.pdop, t.pdop) && near32(o.hdop, t.hdop) && near32(o.vdop, t.vdop),
                "DOPs",
            )
        }
        (Sentence::Gns(o), ParseResult::GNS(t)) => {
            ok(
                time_text(o.time) == t.fix_time.map(|x| x.to_string()),
                "time",
            )?;
            ok(
                near64(o.lat_deg, t.lat) && near64(o.lon_deg, t.lon),
                "position",
            )?;
            ok(
                o.mode.map(|m| m.is_valid()) == Some(FixType::from(t.faa_modes).is_valid()),
                "mode validity",
            )?;
            ok(
                o.satellites.map(u16::from) == Some(t.nsattelites),
                "satellites",
            )?;
            ok(
                near32(o.hdop, t.hdop)
                    && near32(o.altitude_m, t.alt)
                    && near32(o.geoid_separation_m, t.geoid_separation),
                "hdop/altitude/geoid",
            )
        }
        (Sentence::Zda(o), ParseResult::ZDA(t)) => {
            ok(
                time_text(o.time) == t.utc_time.map(|x| x.to_string()),
                "time",
            )?;
            ok((o.day, o.month, o.year) == (t.day, t.month, t.year), "date")?;
            let theirs = i32::from(t.local_zone_hours.unwrap_or(0)) * 60
                + i32::from(t.local_zone_minutes.unwrap_or(0));
            ok(o.zone_offset_min() == Some(theirs), "zone")
        }
        _ => Err(format!("different sentence kinds: {theirs:?}")),
    }
}

fn faa_letter(m: nmea::sentences::FaaMode) -> char {
    use nmea::sentences::FaaMode as F;
    match m {
        F::Autonomous => 'A',
        F::Caution => 'C',
        F::Differential => 'D',
        F::Estimated => 'E',
        F::FloatRtk => 'F',
        F::DataNotValid => 'N',
        F::Precise => 'P',
        F::FixedRtk => 'R',
        F::Manual => 'M',
        F::Simulator => 'S',
        F::Unsafe => 'U',
    }
}

#[test]
fn agrees_with_the_nmea_crate() {
    let all = sentences(2100);
    let mut failures = Vec::new();
    for s in &all {
        let line = s.to_line();
        let line = line.trim_end();
        let ours =
            parse_line(line.as_bytes(), &Config::default()).expect("our own sentence decodes");
        match nmea::parse_str(line) {
            Ok(theirs) => {
                if let Err(field) = agree(&ours, &theirs) {
                    failures.push(format!("{line}: {field}"));
                }
            }
            Err(e) => failures.push(format!("{line}: the nmea crate rejects it: {e:?}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} disagree:\n{}",
        failures.len(),
        all.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}

/// The GGA quality table and validity rule are the crate's `FixType` ones,
/// digit by digit, and a GNS mode pair is valid exactly when the crate says so.
#[test]
fn validity_rules_match() {
    for q in GgaQuality::ALL {
        assert_eq!(q.is_valid(), fix_type(*q).is_valid(), "{q:?}");
    }
    for a in FaaMode::ALL {
        for b in FaaMode::ALL {
            let ours = ModeString::new(&[*a, *b]).unwrap().is_valid();
            let line = {
                let body = format!(
                    "GNGNS,120000.00,4807.038,N,01131.000,E,{}{},08,0.9,545.4,46.9,,",
                    char::from(a.as_byte()),
                    char::from(b.as_byte())
                );
                format!(
                    "${body}*{:02X}",
                    backseat_protocols::nmea0183::checksum(body.as_bytes())
                )
            };
            let Ok(ParseResult::GNS(t)) = nmea::parse_str(&line) else {
                panic!("{line}")
            };
            assert_eq!(ours, FixType::from(t.faa_modes).is_valid(), "{a:?}{b:?}");
        }
    }
}

/// The spec's list of the crate's gaps (§3), which this codec covers: a
/// three-letter GNS mode string, HDG fields, proprietary sentences and a
/// missing checksum. Each line decodes here; the crate turns each away (if it
/// stops doing so, the module doc's evaluation needs a second look).
#[test]
fn gaps_of_the_nmea_crate_that_we_cover() {
    let with_sum = |body: &str| {
        format!(
            "${body}*{:02X}",
            backseat_protocols::nmea0183::checksum(body.as_bytes())
        )
    };
    let lines = [
        with_sum("GNGNS,120000.00,4807.038,N,01131.000,E,AAN,08,0.9,545.4,46.9,,,V"),
        with_sum("HCHDG,98.3,0.0,E,12.6,W"),
        with_sum("PYDIR,10,-10"),
        with_sum("CPNVG,120000.5,4221.2,N,7105.28,W,1,,,91.5,0.2,-1.1,120000.4"),
        "$GPHDT,274.07,T".to_string(),
    ];
    let lenient = Config {
        checksum: backseat_protocols::nmea0183::ChecksumPolicy::ValidateIfPresent,
        ..Config::default()
    };
    for l in &lines {
        assert!(parse_line(l.as_bytes(), &lenient).is_ok(), "{l}");
        let theirs = nmea::parse_str(l);
        let usable = matches!(theirs, Ok(ref r) if !matches!(r, ParseResult::Unsupported(_)));
        assert!(!usable, "the nmea crate now reads {l}: {theirs:?}");
    }
}
