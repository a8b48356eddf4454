//! The Iver Remote Helm sentences (platforms spec §1c, Iver notes): golden lines (the
//! spec's compass sample, Goby's request, an `$OSI` as the table lays it out, the
//! `$OMS` command), both switches, and property tests: round trips, every chunk size,
//! garbage.

use backseat_protocols::frontseat::iver::{
    parse_line, standard_request, Compass, Decoder, Error, Item, IverSentence, Oms, Osi,
};
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount};
use proptest::prelude::*;

fn p(line: &str) -> Result<IverSentence, Error> {
    parse_line(
        line.trim_end().as_bytes(),
        ChecksumPolicy::ValidateIfPresent,
        FieldCount::Strict,
    )
}

#[test]
fn golden() {
    // The spec's compass sample.
    assert_eq!(
        p("$C82.8P-3.89R-2.63T20.3D3.2*78").unwrap(),
        IverSentence::Compass(Compass {
            heading_deg: 82.8,
            pitch_deg: Some(-3.89),
            roll_deg: Some(-2.63),
            temp_c: Some(20.3),
            depth: Some(3.2),
        })
    );
    assert_eq!(standard_request().to_line(), "$OSD,G,C,S,P,,,,*5F\r\n");
    let osi = p("$OSI,8080808080,N,WP2,42.358456,-71.087589,2.9,41.2,0,12.5,0,-14.5,survey.mis,320,187.5,3.3,0*53").unwrap();
    let IverSentence::Osi(o) = &osi else { panic!() };
    assert_eq!(o.mode, Some('N'));
    assert_eq!((o.lat_deg, o.lon_deg), (Some(42.358456), Some(-71.087589)));
    assert_eq!(
        (o.speed_kn, o.heading_deg, o.depth_ft),
        (Some(2.9), Some(187.5), Some(3.3))
    );
    assert_eq!(o.mission, "survey.mis");
    let oms = IverSentence::Oms(Oms {
        heading_deg: -172.46,
        depth: 10.0,
        max_pitch_deg: 45.0,
        speed_kn: 2.94,
        timeout_s: 5,
    });
    // Heading wrapped into [0, 360), one decimal at most.
    assert_eq!(oms.to_line(), "$OMS,187.5,10,45,2.9,5*48\r\n");
    assert_eq!(IverSentence::OmStop(0).to_line(), "$OMSTOP,0*06\r\n");
    assert!(matches!(
        p("$OMSTART,0,0,0,0,survey.mis,*05").unwrap(),
        IverSentence::OmStart(f) if f[4] == "survey.mis"
    ));
    // "mP" (manual parking) reads as mode 'm'.
    let mp = "$OSI,,mP,,,,,,,,,,,,,,";
    let IverSentence::Osi(o) = p(mp).unwrap() else {
        panic!()
    };
    assert_eq!(o.mode, Some('m'));
}

#[test]
fn switches_are_separate() {
    let short = "$OSI,,N,,42.1,-71.2";
    assert!(matches!(p(short), Err(Error::FieldCount { found: 5, .. })));
    let lenient = parse_line(
        short.as_bytes(),
        ChecksumPolicy::Require,
        FieldCount::Lenient,
    );
    assert!(matches!(lenient, Err(Error::Line(e)) if e.is_checksum()));
    let lenient = parse_line(
        short.as_bytes(),
        ChecksumPolicy::ValidateIfPresent,
        FieldCount::Lenient,
    )
    .unwrap();
    let IverSentence::Osi(o) = lenient else {
        panic!()
    };
    assert_eq!(o.lon_deg, Some(-71.2));
    assert!(matches!(
        p("$C82.8P-3.89R-2.63T20.3D3.2*00"),
        Err(Error::Line(e)) if e.is_checksum()
    ));
    assert!(parse_line(
        b"$C82.8P-3.89R-2.63T20.3D3.2*00",
        ChecksumPolicy::Ignore,
        FieldCount::Strict
    )
    .is_ok());
    assert!(matches!(
        p("$OSI,,N,,91,0,,,,,,,,,,,"),
        Err(Error::BadField { index: 4, .. })
    ));
    assert!(matches!(p("$cxp,1"), Err(Error::BadAddress)));
    assert!(matches!(p("$C1Q2"), Err(Error::Compass(_))));
}

fn opt() -> impl Strategy<Value = Option<f64>> {
    proptest::option::of(-1.0e4f64..1.0e4)
}

fn text() -> impl Strategy<Value = String> {
    "[A-Za-z0-9 ._-]{0,10}"
}

fn tenth(lo: i32, hi: i32) -> impl Strategy<Value = f64> {
    (lo..hi).prop_map(|v| f64::from(v) / 10.0)
}

fn sentence() -> impl Strategy<Value = IverSentence> {
    prop_oneof![
        proptest::collection::vec("[A-Z]{0,2}", 0..9).prop_map(IverSentence::Osd),
        (
            (
                text(),
                proptest::option::of(prop::sample::select(vec![
                    'N', 'S', 'P', 'M', 'm', 'A', 'W'
                ])),
                text()
            ),
            (
                proptest::option::of(-90.0f64..90.0),
                proptest::option::of(-180.0f64..180.0),
                opt(),
                opt()
            ),
            (text(), opt(), opt(), opt()),
            (text(), opt(), opt(), opt(), text()),
        )
            .prop_map(
                |(
                    (fin_motor, mode, next_wp),
                    (lat_deg, lon_deg, speed_kn, dist_to_next),
                    (error, altimeter_ft, park_time, declination_deg),
                    (mission, remaining, heading_deg, depth_ft, srp_active),
                )| {
                    IverSentence::Osi(Box::new(Osi {
                        fin_motor,
                        mode,
                        next_wp,
                        lat_deg,
                        lon_deg,
                        speed_kn,
                        dist_to_next,
                        error,
                        altimeter_ft,
                        park_time,
                        declination_deg,
                        mission,
                        remaining,
                        heading_deg,
                        depth_ft,
                        srp_active,
                    }))
                }
            ),
        (-1.0e3f64..1.0e3, opt(), opt(), opt(), opt()).prop_map(
            |(heading_deg, pitch_deg, roll_deg, temp_c, depth)| {
                IverSentence::Compass(Compass {
                    heading_deg,
                    pitch_deg,
                    roll_deg,
                    temp_c,
                    depth,
                })
            }
        ),
        (
            tenth(0, 3600),
            tenth(0, 3000),
            tenth(0, 900),
            tenth(0, 100),
            0u32..60
        )
            .prop_map(|(heading_deg, depth, max_pitch_deg, speed_kn, timeout_s)| {
                IverSentence::Oms(Oms {
                    heading_deg,
                    depth,
                    max_pitch_deg,
                    speed_kn,
                    timeout_s,
                })
            }),
        proptest::collection::vec(text(), 6).prop_map(IverSentence::OmStart),
        (0u32..9).prop_map(IverSentence::OmStop),
        ("[A-Z]{3,6}", proptest::collection::vec(text(), 0..5))
            .prop_filter("not one of ours", |(a, _)| !matches!(
                a.as_str(),
                "OSD" | "OSI" | "OMS" | "OMSTART" | "OMSTOP"
            ))
            .prop_map(|(address, fields)| IverSentence::Other { address, fields }),
    ]
}

proptest! {
    #[test]
    fn round_trip(s in sentence()) {
        let line = s.to_line();
        let back = parse_line(line.trim_end().as_bytes(), ChecksumPolicy::Require, FieldCount::Strict);
        prop_assert_eq!(back.as_ref(), Ok(&s), "{}", line);
    }

    #[test]
    fn every_chunk_size(ss in proptest::collection::vec(sentence(), 1..5), chunk in 1usize..40) {
        let mut stream = Vec::new();
        for s in &ss {
            s.encode(&mut stream);
            stream.extend_from_slice(b"\x00noise");
        }
        let mut d = Decoder::new(ChecksumPolicy::Require, FieldCount::Strict);
        let mut got = Vec::new();
        for part in stream.chunks(chunk) {
            d.push(part);
            while let Some(i) = d.next_item() {
                if let Item::Sentence(s) = i { got.push(s); }
            }
        }
        prop_assert_eq!(got, ss);
    }

    #[test]
    fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200), lenient in any::<bool>()) {
        let count = if lenient { FieldCount::Lenient } else { FieldCount::Strict };
        let mut d = Decoder::new(ChecksumPolicy::Ignore, count);
        d.push(&bytes);
        d.finish();
        while d.next_item().is_some() {}
        let _ = parse_line(&bytes, ChecksumPolicy::Ignore, count);
    }

    #[test]
    fn iver_looking_garbage_never_panics(head in prop::sample::select(vec!["OSI", "OMS", "OMSTART", "OMSTOP", "OSD", "C", "C1", "C-"]), fields in proptest::collection::vec("[-+0-9.eEnNaA]{0,6}", 0..18)) {
        let line = format!("${head},{}", fields.join(","));
        let _ = parse_line(line.as_bytes(), ChecksumPolicy::Ignore, FieldCount::Lenient);
        let line = format!("${head}{}", fields.join("P"));
        let _ = parse_line(line.as_bytes(), ChecksumPolicy::Ignore, FieldCount::Strict);
    }
}
