//! Property tests of the NMEA 0183 codec through its public API (issue 11;
//! platforms spec §3; STYLE §4): every typed sentence round-trips through its
//! encoder and decoder; the framer gives the same sentences at every chunk
//! size; good sentences survive any garbage between them (1 MB of it too);
//! nothing panics on any input.

use backseat_protocols::nmea0183::{
    checksum, parse_line, ChecksumPolicy, Config, Date, Decoder, FaaMode, FieldCount, Gga,
    GgaQuality, Gns, Gsa, GsaFix, Hdg, Hdt, Item, ModeString, NavStatus, Proprietary, Rmc, Rot,
    SelectionMode, Sentence, Status, Talker, Ths, ThsMode, Time, Unknown, Vtg, Zda, GSA_SLOTS,
};
use proptest::collection::vec;
use proptest::option::of;
use proptest::prelude::*;

// ---- strategies ---------------------------------------------------------------------

fn talker() -> impl Strategy<Value = Talker> {
    prop_oneof![
        prop::sample::select(vec![
            Talker::GP,
            Talker::GN,
            Talker::GL,
            Talker::GA,
            Talker::GB,
            Talker::BD,
            Talker::HE,
            Talker::HC,
            Talker::IN,
        ]),
        "[A-OQ-Z0-9][A-Z0-9]".prop_map(|s| Talker::new(&s).unwrap()),
    ]
}

fn time() -> impl Strategy<Value = Option<Time>> {
    of((
        0u8..24,
        0u8..60,
        0u8..=60,
        prop_oneof![Just(0u32), 0u32..100, 0u32..1_000_000_000],
    )
        .prop_map(|(h, m, s, n)| Time::new(h, m, s, n % 1_000_000_000).unwrap()))
}

fn date() -> impl Strategy<Value = Option<Date>> {
    of((1980u16..2080, 1u8..=12, 1u8..=31).prop_map(|(y, m, d)| Date::new(y, m, d).unwrap()))
}

/// Any finite value of a plausible size (the encoder writes the shortest form
/// that reads back exactly, so no grid is needed).
fn num() -> impl Strategy<Value = Option<f64>> {
    of(prop_oneof![
        -1e6f64..1e6,
        (-100_000i64..100_000).prop_map(|k| k as f64 / 100.0),
        Just(0.0)
    ])
}

fn lat() -> impl Strategy<Value = Option<f64>> {
    of(-90.0f64..=90.0)
}

fn lon() -> impl Strategy<Value = Option<f64>> {
    of(-180.0f64..=180.0)
}

fn letter<T: Copy + std::fmt::Debug + 'static>(
    all: &'static [T],
) -> impl Strategy<Value = Option<T>> {
    of(prop::sample::select(all))
}

fn gga() -> impl Strategy<Value = Sentence<'static>> {
    (
        talker(),
        time(),
        lat(),
        lon(),
        letter(GgaQuality::ALL),
        of(0u8..=99),
        num(),
        num(),
        num(),
        num(),
        of(0u16..=9999),
    )
        .prop_map(
            |(talker, time, lat, lon, quality, sats, hdop, alt, geoid, age, station)| {
                Sentence::Gga(Gga {
                    talker,
                    time,
                    lat_deg: lat,
                    lon_deg: lon,
                    quality,
                    satellites: sats,
                    hdop,
                    altitude_m: alt,
                    geoid_separation_m: geoid,
                    dgps_age_s: age,
                    dgps_station: station,
                })
            },
        )
}

fn rmc() -> impl Strategy<Value = Sentence<'static>> {
    (
        talker(),
        time(),
        letter(Status::ALL),
        lat(),
        lon(),
        num(),
        num(),
        date(),
        num(),
        letter(FaaMode::ALL),
        letter(NavStatus::ALL),
    )
        .prop_map(
            |(talker, time, status, lat, lon, sog, cog, date, var, mode, nav)| {
                Sentence::Rmc(Rmc {
                    talker,
                    time,
                    status,
                    lat_deg: lat,
                    lon_deg: lon,
                    sog_kn: sog,
                    cog_deg: cog,
                    date,
                    magnetic_variation_deg: var,
                    mode,
                    nav_status: nav,
                })
            },
        )
}

fn vtg() -> impl Strategy<Value = Sentence<'static>> {
    (talker(), num(), num(), num(), num(), letter(FaaMode::ALL)).prop_map(
        |(talker, t, m, kn, kmh, mode)| {
            Sentence::Vtg(Vtg {
                talker,
                cog_true_deg: t,
                cog_magnetic_deg: m,
                sog_kn: kn,
                sog_kmh: kmh,
                mode,
            })
        },
    )
}

fn gsa() -> impl Strategy<Value = Sentence<'static>> {
    (
        talker(),
        letter(SelectionMode::ALL),
        letter(GsaFix::ALL),
        vec(of(0u16..=9999), GSA_SLOTS),
        num(),
        num(),
        num(),
        of(0u8..16),
    )
        .prop_map(
            |(talker, selection, fix, sats, pdop, hdop, vdop, system_id)| {
                let mut satellites = [None; GSA_SLOTS];
                satellites.copy_from_slice(&sats);
                Sentence::Gsa(Gsa {
                    talker,
                    selection,
                    fix,
                    satellites,
                    pdop,
                    hdop,
                    vdop,
                    system_id,
                })
            },
        )
}

fn gns() -> impl Strategy<Value = Sentence<'static>> {
    let mode =
        of(vec(prop::sample::select(FaaMode::ALL), 1..=8)
            .prop_map(|m| ModeString::new(&m).unwrap()));
    (
        talker(),
        time(),
        lat(),
        lon(),
        mode,
        of(0u8..=99),
        num(),
        num(),
        num(),
        num(),
        of(0u16..=9999),
        letter(NavStatus::ALL),
    )
        .prop_map(
            |(talker, time, lat, lon, mode, sats, hdop, alt, geoid, age, station, nav)| {
                Sentence::Gns(Gns {
                    talker,
                    time,
                    lat_deg: lat,
                    lon_deg: lon,
                    mode,
                    satellites: sats,
                    hdop,
                    altitude_m: alt,
                    geoid_separation_m: geoid,
                    dgps_age_s: age,
                    dgps_station: station,
                    nav_status: nav,
                })
            },
        )
}

fn zda() -> impl Strategy<Value = Sentence<'static>> {
    (
        talker(),
        time(),
        of(1u8..=31),
        of(1u8..=12),
        of(0u16..=9999),
        of(-14i8..=14),
        of(-59i8..=59),
    )
        .prop_map(
            |(talker, time, day, month, year, zone_hours, zone_minutes)| {
                Sentence::Zda(Zda {
                    talker,
                    time,
                    day,
                    month,
                    year,
                    zone_hours,
                    zone_minutes,
                })
            },
        )
}

fn others() -> impl Strategy<Value = Sentence<'static>> {
    prop_oneof![
        (talker(), num()).prop_map(|(talker, h)| Sentence::Hdt(Hdt {
            talker,
            heading_deg: h
        })),
        (talker(), num(), num(), num()).prop_map(|(talker, h, d, v)| Sentence::Hdg(Hdg {
            talker,
            sensor_heading_deg: h,
            deviation_deg: d,
            variation_deg: v
        })),
        (talker(), num(), letter(ThsMode::ALL)).prop_map(|(talker, h, mode)| Sentence::Ths(Ths {
            talker,
            heading_deg: h,
            mode
        })),
        (talker(), num(), letter(Status::ALL)).prop_map(|(talker, r, status)| Sentence::Rot(Rot {
            talker,
            rate_deg_per_min: r,
            status
        })),
    ]
}

/// Field text for passthrough sentences: printable ASCII without `$ ! *`.
fn field_text() -> impl Strategy<Value = Option<String>> {
    of("[ -)+-~&&[^$!*]]{0,40}")
}

fn passthrough() -> impl Strategy<Value = Sentence<'static>> {
    prop_oneof![
        ("P[A-Z0-9]{1,15}", field_text()).prop_map(|(k, d)| {
            let k: &'static str = Box::leak(k.into_boxed_str());
            let d: Option<&'static str> = d.map(|d| &*Box::leak(d.into_boxed_str()));
            Sentence::Proprietary(Proprietary::new(k, d).unwrap())
        }),
        (talker(), "[A-Z0-9]{1,14}", field_text(), any::<bool>()).prop_filter_map(
            "not a typed sentence",
            |(t, kind, d, bang)| {
                let typed = [
                    "GGA", "RMC", "VTG", "HDT", "HDG", "GSA", "GNS", "ZDA", "THS", "ROT",
                ];
                if !bang && typed.contains(&kind.as_str()) {
                    return None;
                }
                let kind: &'static str = Box::leak(kind.into_boxed_str());
                let d: Option<&'static str> = d.map(|d| &*Box::leak(d.into_boxed_str()));
                Some(Sentence::Unknown(
                    Unknown::new(if bang { b'!' } else { b'$' }, t, kind, d).unwrap(),
                ))
            }
        ),
    ]
}

fn sentence() -> impl Strategy<Value = Sentence<'static>> {
    prop_oneof![
        gga(),
        rmc(),
        vtg(),
        gsa(),
        gns(),
        zda(),
        others(),
        passthrough()
    ]
}

// ---- helpers ------------------------------------------------------------------------

/// Half a unit of the encoder's last minute decimal, in degrees, plus rounding.
const COORD_TOL: f64 = 0.5e-6 / 60.0 + 1e-12;

/// `decoded` equals `want` with latitude and longitude within [`COORD_TOL`].
fn same(decoded: &Sentence<'_>, want: &Sentence<'_>) -> Result<(), TestCaseError> {
    fn coord(a: &mut Option<f64>, b: Option<f64>) -> Result<(), TestCaseError> {
        match (*a, b) {
            (Some(x), Some(y)) => {
                prop_assert!((x - y).abs() <= COORD_TOL, "coordinate {} vs {}", x, y);
                *a = Some(y);
            }
            (x, y) => prop_assert_eq!(x, y),
        }
        Ok(())
    }
    let mut d = *decoded;
    match (&mut d, want) {
        (Sentence::Gga(a), Sentence::Gga(b)) => {
            coord(&mut a.lat_deg, b.lat_deg)?;
            coord(&mut a.lon_deg, b.lon_deg)?;
        }
        (Sentence::Rmc(a), Sentence::Rmc(b)) => {
            coord(&mut a.lat_deg, b.lat_deg)?;
            coord(&mut a.lon_deg, b.lon_deg)?;
        }
        (Sentence::Gns(a), Sentence::Gns(b)) => {
            coord(&mut a.lat_deg, b.lat_deg)?;
            coord(&mut a.lon_deg, b.lon_deg)?;
        }
        _ => {}
    }
    prop_assert_eq!(&d, want);
    Ok(())
}

fn strict() -> Config {
    Config::default()
}

fn all_configs() -> Vec<Config> {
    let mut v = Vec::new();
    for checksum in [
        ChecksumPolicy::Require,
        ChecksumPolicy::ValidateIfPresent,
        ChecksumPolicy::Ignore,
    ] {
        for field_count in [FieldCount::Strict, FieldCount::Lenient] {
            v.push(Config {
                checksum,
                field_count,
                ..Config::default()
            });
        }
    }
    v
}

/// Every sentence in `stream` pushed in `chunk`-byte pieces, re-encoded to text.
fn decode_stream(stream: &[u8], chunk: usize, config: Config) -> Vec<String> {
    let mut d = Decoder::new(config);
    let mut out = Vec::new();
    for c in stream.chunks(chunk.max(1)) {
        d.push(c);
        while let Some(item) = d.next_item() {
            if let Item::Sentence(s) = item {
                out.push(s.to_line());
            }
        }
    }
    d.finish();
    while let Some(item) = d.next_item() {
        if let Item::Sentence(s) = item {
            out.push(s.to_line());
        }
    }
    out
}

/// splitmix64, for the large seeded garbage test.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

// ---- properties ---------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// decode(encode(x)) == x for every sentence type, under every policy.
    #[test]
    fn round_trip(s in sentence()) {
        let line = s.to_line();
        prop_assert!(line.ends_with("\r\n"));
        let body = line.trim_end_matches("\r\n");
        let star = body.rfind('*').unwrap();
        prop_assert_eq!(&body[star + 1..], format!("{:02X}", checksum(&body.as_bytes()[1..star])));
        for c in all_configs() {
            let back = parse_line(body.as_bytes(), &c).map_err(|e| TestCaseError::fail(format!("{line:?}: {e}")))?;
            same(&back, &s)?;
            prop_assert_eq!(back.to_line(), line.clone(), "re-encoding is stable");
        }
    }

    /// The framer yields the same sentences whatever the chunking and line endings.
    #[test]
    fn every_chunk_size(ss in vec(sentence(), 1..6), endings in vec(0u8..3, 6)) {
        let mut stream = Vec::new();
        let mut want = Vec::new();
        for (s, e) in ss.iter().zip(&endings) {
            let line = s.to_line();
            want.push(line.clone());
            let body = line.trim_end_matches("\r\n");
            stream.extend_from_slice(body.as_bytes());
            stream.extend_from_slice([&b"\r\n"[..], b"\n", b"\r"][usize::from(*e)]);
        }
        for chunk in 1..=stream.len() {
            prop_assert_eq!(&decode_stream(&stream, chunk, strict()), &want, "chunk {}", chunk);
        }
    }

    /// Random bytes between good sentences never cost a good sentence.
    #[test]
    fn garbage_between_sentences(ss in vec(sentence(), 1..5), junk in vec(vec(any::<u8>(), 0..300), 5), chunk in 1usize..64) {
        let mut stream = Vec::new();
        let mut want = Vec::new();
        for (s, j) in ss.iter().zip(&junk) {
            stream.extend_from_slice(j);
            let line = s.to_line();
            stream.extend_from_slice(line.as_bytes());
            want.push(line);
        }
        stream.extend_from_slice(&junk[4]);
        let got = decode_stream(&stream, chunk, strict());
        let mut it = got.iter();
        for w in &want {
            prop_assert!(it.any(|g| g == w), "lost {:?}", w);
        }
    }

    /// Nothing panics on arbitrary bytes, under any policy or chunking.
    #[test]
    fn never_panics(bytes in vec(any::<u8>(), 0..600), chunk in 1usize..50, config in 0usize..6, max_line in 0usize..300) {
        let config = Config { max_line, ..all_configs()[config] };
        let mut d = Decoder::new(config);
        for c in bytes.chunks(chunk) {
            d.push(c);
            while d.next_item().is_some() {}
        }
        let st = d.stats();
        prop_assert_eq!(st.rejected, st.checksum_errors + st.malformed + st.overlong + st.interrupted);
        let _ = parse_line(&bytes, &config);
    }

    /// Sentence-shaped noise (a typed address, random field text, a correct
    /// checksum) never panics, and whatever decodes re-encodes to a stable,
    /// decodable sentence.
    #[test]
    fn noisy_fields_decode_or_reject(
        kind in prop::sample::select(vec!["GGA", "RMC", "VTG", "HDT", "HDG", "GSA", "GNS", "ZDA", "THS", "ROT"]),
        fields in "[0-9.,NSEWAVTMKDFPRSCU+-]{0,90}",
        lenient: bool,
    ) {
        let body = format!("GP{kind},{fields}");
        let line = format!("${body}*{:02X}", checksum(body.as_bytes()));
        let c = Config { field_count: if lenient { FieldCount::Lenient } else { FieldCount::Strict }, ..Config::default() };
        if let Ok(s) = parse_line(line.as_bytes(), &c) {
            let once = s.to_line();
            let again = parse_line(once.trim_end().as_bytes(), &Config::default())
                .map_err(|e| TestCaseError::fail(format!("{line:?} -> {once:?}: {e}")))?;
            prop_assert_eq!(again.to_line(), once);
        }
    }
}

/// 1 MB of seeded random bytes spread between 200 good sentences, fed in
/// random chunks: every good sentence comes out, in order.
#[test]
fn one_megabyte_of_garbage_loses_nothing() {
    let mut rng = Rng(0xBAD5EED);
    let mut good = Vec::new();
    for i in 0..200u32 {
        let mut g = Gga::new(Talker::GN);
        g.time = Time::new((i / 3600) as u8, (i / 60 % 60) as u8, (i % 60) as u8, 0);
        g.lat_deg = Some(42.0 + f64::from(i) * 1e-4);
        g.lon_deg = Some(-71.0 - f64::from(i) * 1e-4);
        g.quality = Some(GgaQuality::Gps);
        let h = Hdt {
            talker: Talker::HE,
            heading_deg: Some(f64::from(i)),
        };
        good.push(
            if i % 2 == 0 {
                Sentence::Gga(g)
            } else {
                Sentence::Hdt(h)
            }
            .to_line(),
        );
    }
    let mut stream = Vec::new();
    for g in &good {
        for _ in 0..(1 << 20) / good.len() {
            stream.push(rng.next() as u8);
        }
        stream.extend_from_slice(g.as_bytes());
    }
    assert!(stream.len() > 1 << 20);
    let mut d = Decoder::new(Config::default());
    let mut got = Vec::new();
    let mut at = 0;
    while at < stream.len() {
        let n = (1 + rng.next() % 4096) as usize;
        let end = (at + n).min(stream.len());
        d.push(&stream[at..end]);
        at = end;
        while let Some(item) = d.next_item() {
            if let Item::Sentence(s) = item {
                got.push(s.to_line());
            }
        }
    }
    let mut it = got.iter();
    for (i, g) in good.iter().enumerate() {
        assert!(it.any(|x| x == g), "good sentence {i} lost: {g:?}");
    }
    let st = d.stats();
    assert!(st.sentences >= 200 && st.rejected > 1000, "{st:?}");
}

/// The spec's real-world quirks, end to end through the stream decoder.
#[test]
fn real_world_quirks_through_the_decoder() {
    let line = |body: &str| format!("${body}*{:02X}\r\n", checksum(body.as_bytes()));
    let mut stream = String::new();
    // Unpadded degrees (the Heron, §1a).
    stream.push_str(&line(
        "GPGGA,120000.00,4221.2,N,7105.28,W,1,08,0.9,10.0,M,-33.1,M,,",
    ));
    // GNS mode "AAN".
    stream.push_str(&line(
        "GNGNS,120000.00,4221.2,N,07105.28,W,AAN,08,0.9,10.0,-33.1,,,V",
    ));
    // Unpadded PRNs (nmeasim, §3).
    stream.push_str(&line("GPGSA,A,3,3,6,7,8,,,,,,,,,1.6,0.9,1.3"));
    // Longer than 82 characters.
    let long = format!("GPRMC,120000.000000,A,4221.20000000,N,07105.28000000,W,0.000001,359.999999,131226,{},W,A,S", "1".repeat(20));
    stream.push_str(&line(&long));
    // Missing checksums.
    stream.push_str("$HEHDT,91.5,T\r\n");
    stream.push_str("$PYDIR,10,-10\r\n");
    // Empty fields.
    stream.push_str(&line("GPRMC,,V,,,,,,,,,,N"));
    let bytes = stream.as_bytes();
    assert!(line(&long).len() > 82);

    let run = |config: Config| -> Vec<String> {
        let mut d = Decoder::new(config);
        d.push(bytes);
        let mut v = Vec::new();
        while let Some(item) = d.next_item() {
            v.push(match item {
                Item::Sentence(s) => s.kind().to_string(),
                Item::Rejected { reason, .. } => format!("rejected: {reason}"),
            });
        }
        v
    };
    let kinds = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(
        run(Config::default()),
        kinds(&[
            "GGA",
            "GNS",
            "GSA",
            "RMC",
            "rejected: checksum missing and the checksum policy requires one",
            "rejected: checksum missing and the checksum policy requires one",
            "RMC"
        ])
    );
    for checksum in [ChecksumPolicy::ValidateIfPresent, ChecksumPolicy::Ignore] {
        assert_eq!(
            run(Config {
                checksum,
                ..Config::default()
            }),
            kinds(&["GGA", "GNS", "GSA", "RMC", "HDT", "PYDIR", "RMC"])
        );
    }
    let Ok(Sentence::Gga(g)) = parse_line(
        line("GPGGA,120000.00,4221.2,N,7105.28,W,1,08,0.9,10.0,M,-33.1,M,,")
            .trim_end()
            .as_bytes(),
        &Config::default(),
    ) else {
        panic!()
    };
    assert!((g.lon_deg.unwrap() + (71.0 + 5.28 / 60.0)).abs() < 1e-12);
}
