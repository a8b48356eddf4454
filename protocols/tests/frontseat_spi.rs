//! The SPI-style front-seat codec (platforms spec §1a, §1b): golden sentences written from
//! the spec's descriptions and samples (the Heron's unpadded longitude, both `RBS`
//! layouts, a line past 82 characters, Goby's stop `RMB`, the start-up `LOG`, the
//! heartbeat, abort and mission-start confirm), the checksum policy and the field-count
//! switch as separate settings, and property tests: round trips of every sentence both
//! ways, every chunk size, and garbage.

use backseat_protocols::frontseat::spi::{
    parse_line, Ack, AckStatus, Behavior, Config, Ctd, Decoder, DeviceStatus, Dvl, FromVehicle,
    Imu, Item, Mis, Nvg, Nvr, Parsed, Rbs, Rcm, Rcs, Rmb, Style, Talkers, ToVehicle,
};
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount, Sentence, Time};
use proptest::prelude::*;

fn t(h: u8, m: u8, s: u8, ms: u32) -> Option<Time> {
    Time::new(h, m, s, ms * 1_000_000)
}

fn vehicle(line: &str, c: &Config) -> FromVehicle {
    match parse_line(line.trim_end().as_bytes(), c) {
        Ok(Parsed::Vehicle(v)) => v,
        other => panic!("{line}: {other:?}"),
    }
}

fn payload(line: &str, c: &Config) -> ToVehicle {
    match parse_line(line.trim_end().as_bytes(), c) {
        Ok(Parsed::Payload(v)) => v,
        other => panic!("{line}: {other:?}"),
    }
}

fn enc_payload(s: &ToVehicle, talkers: &Talkers) -> String {
    let mut out = Vec::new();
    s.encode(talkers, &mut out);
    String::from_utf8(out).unwrap()
}

fn enc_vehicle(s: &FromVehicle, talkers: &Talkers, style: Style) -> String {
    let mut out = Vec::new();
    s.encode(talkers, style, &mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn heron_nvg_with_an_unpadded_longitude() {
    let c = Config::heron();
    let line = "$CPNVG,143025.200,4221.507413,N,7105.28,W,1,,,187.5,0.4,-1.2,143025.100*60";
    let FromVehicle::Nvg(n) = vehicle(line, &c) else {
        panic!()
    };
    assert!((n.lat_deg.unwrap() - (42.0 + 21.507413 / 60.0)).abs() < 1e-12);
    // 71°05.28' W, not 7°10.528' (Goby's fixed-width reading).
    assert!((n.lon_deg.unwrap() + (71.0 + 5.28 / 60.0)).abs() < 1e-12);
    assert_eq!(n.quality, Some(1));
    assert_eq!((n.altitude_m, n.depth_m), (None, None));
    assert_eq!(n.heading_deg, Some(187.5));
    assert_eq!(n.time, t(14, 30, 25, 200));
    assert_eq!(n.nav_time, t(14, 30, 25, 100));
    // The Heron's own style writes it back byte for byte.
    let again = enc_vehicle(
        &FromVehicle::Nvg(Nvg {
            lon_deg: Some(-(71.0 + 5.28 / 60.0)),
            ..n
        }),
        &c.talkers,
        Style { pad_coords: false },
    );
    assert_eq!(
        again,
        "$CPNVG,143025.200,4221.507413,N,7105.280000,W,1,,,187.5,0.4,-1.2,143025.100*60\r\n"
    );
}

#[test]
fn both_rbs_layouts_give_field_three_as_the_voltage() {
    let c = Config::heron();
    let short = vehicle("$CPRBS,143025.200,12.61,12.61,12.61,0*7B", &c);
    let long = vehicle("$CPRBS,143025.200,1,12.61,3.12,3.19,31.5*44", &c);
    for s in [&short, &long] {
        let FromVehicle::Rbs(r) = s else { panic!() };
        assert_eq!(r.voltage(), Some(12.61), "{s:?}");
    }
    assert!(matches!(
        long,
        FromVehicle::Rbs(Rbs::Long {
            battery_id: Some(1),
            temp_c: Some(31.5),
            ..
        })
    ));
    // Four fields is neither layout (strict), but is read leniently.
    let four = "$CPRBS,143025.200,12.61,12.61,12.61";
    assert!(parse_line(four.as_bytes(), &c).is_err());
    let lenient = Config {
        field_count: FieldCount::Lenient,
        ..c
    };
    assert!(matches!(
        vehicle(four, &lenient),
        FromVehicle::Rbs(Rbs::Short { .. })
    ));
}

#[test]
fn payload_commands_golden() {
    let h = Talkers::HERON;
    let b = Talkers::BLUEFIN;
    let dir = ToVehicle::Dir {
        left_pct: 35.54,
        right_pct: -12.0,
    };
    // At most one decimal, as iM300 prints them.
    assert_eq!(enc_payload(&dir, &h), "$PYDIR,35.5,-12*65\r\n");
    assert_eq!(
        enc_payload(
            &ToVehicle::Dev {
                heading_deg: 270.0,
                speed_mps: 1.5
            },
            &h
        ),
        "$PYDEV,270,1.5*41\r\n"
    );
    let log = ToVehicle::Log {
        id: "ACK".into(),
        on: true,
    };
    assert_eq!(enc_payload(&log, &b), "$BPLOG,ACK,ON*1E\r\n");
    let now = t(14, 30, 25, 200);
    let sts = ToVehicle::Sts {
        time: now,
        ok: true,
        text: "Deploy".into(),
    };
    assert_eq!(enc_payload(&sts, &b), "$BPSTS,143025.200,1,Deploy*6D\r\n");
    // Goby's zero-speed command: zero rudder, zero pitch, zero RPM.
    assert_eq!(
        enc_payload(&ToVehicle::Rmb(Rmb::stop(now)), &b),
        "$BPRMB,143025.200,0,0,2,0,0,1*7D\r\n"
    );
    assert_eq!(
        enc_payload(&ToVehicle::Rmb(Rmb::course(now, 90.0, 5.0, 1.5)), &b),
        "$BPRMB,143025.200,90,5,0,1.5,1,0*59\r\n"
    );
    let abt = ToVehicle::Abt {
        time: now,
        what: "backseat abort".into(),
        reason: "FS_ERROR".into(),
    };
    assert_eq!(
        enc_payload(&abt, &b),
        "$BPABT,143025.200,backseat abort,FS_ERROR*24\r\n"
    );
    assert_eq!(
        enc_payload(
            &ToVehicle::Smc {
                time: now,
                value: 1
            },
            &b
        ),
        "$BPSMC,143025.200,1*63\r\n"
    );
    // And they read back.
    let c = Config::bluefin();
    assert_eq!(
        payload("$BPRMB,143025.200,0,0,2,0,0,1*7D", &c),
        ToVehicle::Rmb(Rmb::stop(now))
    );
    assert_eq!(payload("$BPSTS,143025.200,1,Deploy*6D", &c), sts);
    assert_eq!(
        payload("$PYDIR,35.5,-12*65", &Config::heron()),
        ToVehicle::Dir {
            left_pct: 35.5,
            right_pct: -12.0
        }
    );
}

#[test]
fn bluefin_control_sentences_golden() {
    let c = Config::bluefin();
    let FromVehicle::Ack(a) = vehicle("$BFACK,143025.300,RMB,143025.200,,2,,*0F", &c) else {
        panic!()
    };
    assert_eq!(
        a,
        Ack {
            time: t(14, 30, 25, 300),
            acked: "RMB".into(),
            acked_time: t(14, 30, 25, 200),
            behavior_id: None,
            status: AckStatus::Done,
            future: String::new(),
            description: String::new(),
        }
    );
    let FromVehicle::Mis(m) = vehicle("$BFMIS,143025.300,alpha.mis,Running Payload*67", &c) else {
        panic!()
    };
    assert!(m.running());
    assert_eq!(
        vehicle("$BFCTL,143025.300,1*72", &c),
        FromVehicle::Ctl {
            time: t(14, 30, 25, 300),
            control: true
        }
    );
    let FromVehicle::Nvr(v) = vehicle("$BFNVR,143025.300,0.5,1.2,0,0.1,0,-2.5*53", &c) else {
        panic!()
    };
    assert!((v.speed_mps().unwrap() - 1.3).abs() < 1e-12);
    // The Heron's talkers do not read Bluefin sentences as SPI: they pass through as NMEA.
    assert!(matches!(
        parse_line(b"$BFCTL,143025.300,1*72", &Config::heron()),
        Ok(Parsed::Nmea(Sentence::Unknown(_)))
    ));
}

#[test]
fn gps_sentences_pass_through_typed() {
    let c = Config::heron();
    let line = "$GPRMC,143025.00,A,4221.507413,N,07105.280000,W,2.9,187.5,171226,,,A*44";
    match parse_line(line.as_bytes(), &c) {
        Ok(Parsed::Nmea(Sentence::Rmc(r))) => {
            assert_eq!(r.cog_deg, Some(187.5));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn checksum_policy_and_field_count_are_separate_switches() {
    let no_sum = "$CPRBS,143025.200,12.61,12.61,12.61,0";
    let bad_sum = "$CPRBS,143025.200,12.61,12.61,12.61,0*00";
    let short = "$CPNVR,143025.300,0.5,1.2*4F";
    let mut c = Config::heron();
    assert!(parse_line(no_sum.as_bytes(), &c).is_ok());
    assert!(parse_line(bad_sum.as_bytes(), &c)
        .unwrap_err()
        .is_checksum());
    c.checksum = ChecksumPolicy::Require;
    assert!(parse_line(no_sum.as_bytes(), &c).unwrap_err().is_checksum());
    // Ignoring checksums does not relax field counts (iM300 ties the two; we do not).
    c.checksum = ChecksumPolicy::Ignore;
    assert!(parse_line(bad_sum.as_bytes(), &c).is_ok());
    let e = parse_line(short.as_bytes(), &c).unwrap_err();
    assert!(e.to_string().contains("NVR"), "{e}");
    c.field_count = FieldCount::Lenient;
    c.checksum = ChecksumPolicy::Ignore;
    let FromVehicle::Nvr(v) = vehicle(short, &c) else {
        panic!()
    };
    assert_eq!((v.north_mps, v.yaw_rate_dps), (Some(1.2), None));
    // And the reverse: lenient counts with a required checksum.
    c.checksum = ChecksumPolicy::Require;
    assert!(parse_line(bad_sum.as_bytes(), &c)
        .unwrap_err()
        .is_checksum());
}

#[test]
fn long_lines_noise_and_resync() {
    let c = Config::heron();
    let mut long = FromVehicle::Nvg(Nvg {
        time: t(1, 2, 3, 456),
        lat_deg: Some(42.358456123),
        lon_deg: Some(-71.087589123),
        quality: Some(1),
        altitude_m: Some(0.0),
        depth_m: Some(0.0),
        heading_deg: Some(123.456789012345),
        roll_deg: Some(-0.123456789012345),
        pitch_deg: Some(0.987654321098765),
        nav_time: t(1, 2, 3, 400),
    });
    let text = enc_vehicle(&long, &c.talkers, Style { pad_coords: false });
    assert!(text.len() > 82, "{}", text.len());
    let mut d = Decoder::new(c);
    d.push(b"\x00\xffjunk$CPNVG,12"); // a broken start, then noise
    d.push(text.as_bytes());
    d.push(b"$CPALT,010203.000,1*XX\r\n"); // bad checksum digits
    let mut got = Vec::new();
    while let Some(item) = d.next_item() {
        got.push(match item {
            Item::Parsed(Parsed::Vehicle(v)) => v.kind().to_string(),
            Item::Parsed(p) => format!("{p:?}"),
            Item::Rejected { reason, .. } => format!("rejected: {reason}"),
        });
    }
    assert_eq!(got.len(), 3, "{got:?}");
    assert!(got[0].starts_with("rejected"), "{got:?}");
    assert_eq!(got[1], "NVG");
    assert!(got[2].starts_with("rejected"), "{got:?}");
    assert_eq!(d.stats().rejected, 2);
    // Round trip within 1e-6 minute.
    if let FromVehicle::Nvg(n) = &mut long {
        let back = vehicle(&text, &c);
        let FromVehicle::Nvg(b) = back else { panic!() };
        assert!((b.lat_deg.unwrap() - n.lat_deg.unwrap()).abs() < 2e-8);
        assert!((b.lon_deg.unwrap() - n.lon_deg.unwrap()).abs() < 2e-8);
        assert_eq!(b.heading_deg, n.heading_deg);
    }
}

// ---- property tests ----

fn time() -> impl Strategy<Value = Option<Time>> {
    prop_oneof![
        1 => Just(None),
        6 => (0u8..24, 0u8..60, 0u8..60, 0u32..1000).prop_map(|(h, m, s, ms)| t(h, m, s, ms)),
    ]
}

fn num() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        1 => Just(None),
        4 => (-1.0e5f64..1.0e5).prop_map(Some),
        1 => (-1000i32..1000).prop_map(|v| Some(f64::from(v))),
    ]
}

fn word() -> impl Strategy<Value = String> {
    "[A-Za-z0-9 ._:-]{0,12}"
}

fn vehicle_sentence() -> impl Strategy<Value = FromVehicle> {
    prop_oneof![
        (
            time(),
            -90.0f64..90.0,
            -180.0f64..180.0,
            proptest::option::of(0u32..10),
            num(),
            num(),
            num(),
            num(),
            num(),
            time()
        )
            .prop_map(
                |(a, lat, lon, q, alt, dep, h, r, p, n)| FromVehicle::Nvg(Nvg {
                    time: a,
                    lat_deg: Some(lat),
                    lon_deg: Some(lon),
                    quality: q,
                    altitude_m: alt,
                    depth_m: dep,
                    heading_deg: h,
                    roll_deg: r,
                    pitch_deg: p,
                    nav_time: n,
                })
            ),
        (time(), num(), num(), num(), num(), num(), num()).prop_map(|(a, e, n, d, p, r, y)| {
            FromVehicle::Nvr(Nvr {
                time: a,
                east_mps: e,
                north_mps: n,
                down_mps: d,
                pitch_rate_dps: p,
                roll_rate_dps: r,
                yaw_rate_dps: y,
            })
        }),
        (time(), [num(), num(), num()], [num(), num(), num()]).prop_map(|(a, g, c)| {
            FromVehicle::Imu(Imu {
                time: a,
                gyro_dps: g,
                accel_mps2: c,
            })
        }),
        (
            time(),
            proptest::option::of(0u32..9),
            num(),
            num(),
            num(),
            time()
        )
            .prop_map(|(a, i, h, p, r, m)| FromVehicle::Rcm(Rcm {
                time: a,
                compass_id: i,
                heading_deg: h,
                pitch_deg: p,
                roll_deg: r,
                imu_time: m,
            })),
        (time(), [num(), num(), num()], num())
            .prop_map(|(time, volts, spare)| FromVehicle::Rbs(Rbs::Short { time, volts, spare })),
        (
            time(),
            proptest::option::of(0u32..9),
            num(),
            num(),
            num(),
            num()
        )
            .prop_map(
                |(time, battery_id, stack_v, min_cell_v, max_cell_v, temp_c)| FromVehicle::Rbs(
                    Rbs::Long {
                        time,
                        battery_id,
                        stack_v,
                        min_cell_v,
                        max_cell_v,
                        temp_c,
                    }
                )
            ),
        (time(), proptest::option::of(any::<bool>()))
            .prop_map(|(time, lights)| FromVehicle::Alt { time, lights }),
        (
            time(),
            proptest::option::of(0u32..4),
            num(),
            num(),
            proptest::option::of(0u32..2)
        )
            .prop_map(|(time, mode, th, ro, en)| FromVehicle::Rcs(Rcs {
                time,
                mode,
                throttle_pwm: th,
                rotation_pwm: ro,
                enable: en,
            })),
        time().prop_map(FromVehicle::Time),
        time().prop_map(FromVehicle::Sht),
        (
            time(),
            "[A-Z]{3}",
            time(),
            proptest::option::of(0u32..99),
            0u32..4,
            word(),
            word()
        )
            .prop_map(|(a, id, at, b, s, f, d)| FromVehicle::Ack(Ack {
                time: a,
                acked: id,
                acked_time: at,
                behavior_id: b,
                status: [
                    AckStatus::Invalid,
                    AckStatus::Failed,
                    AckStatus::Done,
                    AckStatus::Pending
                ][s as usize],
                future: f,
                description: d,
            })),
        (
            time(),
            word(),
            word(),
            proptest::collection::vec(word(), 0..3)
        )
            .prop_map(|(time, mission, status, rest)| FromVehicle::Mis(Mis {
                time,
                mission,
                status,
                rest
            })),
        (time(), "[A-Za-z0-9 ,._-]{0,20}").prop_map(|(time, text)| FromVehicle::Msc { time, text }),
        (time(), any::<bool>()).prop_map(|(time, control)| FromVehicle::Ctl { time, control }),
        (time(), num(), num()).prop_map(|(time, rpm, speed_mps)| FromVehicle::Rvl {
            time,
            rpm,
            speed_mps
        }),
        (
            time(),
            [num(), num(), num()],
            [num(), num(), num(), num()],
            num(),
            time()
        )
            .prop_map(
                |(time, velocity_mps, ranges_m, temp_c, dvl_time)| FromVehicle::Dvl(Dvl {
                    time,
                    velocity_mps,
                    ranges_m,
                    temp_c,
                    dvl_time,
                })
            ),
        (time(), num(), num(), num(), time()).prop_map(
            |(time, conductivity, temp_c, pressure_kpa, data_time)| FromVehicle::Ctd(Ctd {
                time,
                conductivity,
                temp_c,
                pressure_kpa,
                data_time,
            })
        ),
        (
            time(),
            proptest::option::of(-9i64..9),
            proptest::option::of(-9i64..9),
            word(),
            num()
        )
            .prop_map(
                |(time, status, error, debug, v)| FromVehicle::Boy(DeviceStatus {
                    time,
                    status,
                    error,
                    debug,
                    values: vec![v],
                })
            ),
        (
            time(),
            proptest::option::of(-9i64..9),
            proptest::option::of(-9i64..9),
            word(),
            num(),
            num()
        )
            .prop_map(|(time, status, error, debug, a, b)| FromVehicle::Trm(
                DeviceStatus {
                    time,
                    status,
                    error,
                    debug,
                    values: vec![a, b],
                }
            )),
        (
            time(),
            word(),
            proptest::option::of(-9i64..99),
            proptest::option::of(-9i64..99),
            word(),
            any::<bool>()
        )
            .prop_map(|(time, dive_file, number, payload_id, kind, begin)| {
                let b = Behavior {
                    time,
                    dive_file,
                    number,
                    payload_id,
                    kind,
                };
                if begin {
                    FromVehicle::Mbs(b)
                } else {
                    FromVehicle::Mbe(b)
                }
            }),
    ]
}

fn tenth() -> impl Strategy<Value = f64> {
    (-1000i32..=1000).prop_map(|v| f64::from(v) / 10.0)
}

fn finite() -> impl Strategy<Value = f64> {
    -1.0e4f64..1.0e4
}

fn payload_sentence() -> impl Strategy<Value = ToVehicle> {
    prop_oneof![
        (tenth(), tenth()).prop_map(|(l, r)| ToVehicle::Dir {
            left_pct: l,
            right_pct: r
        }),
        (finite(), finite()).prop_map(|(h, s)| ToVehicle::Dev {
            heading_deg: h,
            speed_mps: s
        }),
        (finite(), finite()).prop_map(|(y, t)| ToVehicle::Dep {
            yaw_rate_dps: y,
            thrust_pct: t
        }),
        any::<bool>().prop_map(|lights_off| ToVehicle::Clt { lights_off }),
        ("[A-Z]{3}", any::<bool>()).prop_map(|(id, on)| ToVehicle::Log { id, on }),
        (time(), any::<bool>(), word()).prop_map(|(time, ok, text)| ToVehicle::Sts {
            time,
            ok,
            text
        }),
        (
            time(),
            finite(),
            finite(),
            0usize..3,
            finite(),
            any::<bool>(),
            any::<bool>()
        )
            .prop_map(|(time, a, b, vk, c, sk, hk)| {
                let mut m = Rmb::course(time, a, b, c);
                m.vertical_kind = [
                    backseat_protocols::frontseat::spi::RmbVertical::Depth,
                    backseat_protocols::frontseat::spi::RmbVertical::Altitude,
                    backseat_protocols::frontseat::spi::RmbVertical::Pitch,
                ][vk];
                if sk {
                    m.speed_kind = backseat_protocols::frontseat::spi::RmbSpeed::Rpm;
                }
                if hk {
                    m.steer_kind = backseat_protocols::frontseat::spi::RmbSteer::Rudder;
                }
                ToVehicle::Rmb(m)
            }),
        time().prop_map(|time| ToVehicle::Trm { time }),
        time().prop_map(|time| ToVehicle::Boy { time }),
        (time(), any::<bool>()).prop_map(|(time, on)| ToVehicle::Sil { time, on }),
        (time(), 0u32..3).prop_map(|(time, value)| ToVehicle::Rce { time, value }),
        (time(), 0u32..3).prop_map(|(time, value)| ToVehicle::Smc { time, value }),
        (time(), word(), word()).prop_map(|(time, what, reason)| ToVehicle::Abt {
            time,
            what,
            reason
        }),
        (time(), num(), num(), num(), time()).prop_map(
            |(time, conductivity, temp_c, pressure_kpa, data_time)| ToVehicle::Ctd(Ctd {
                time,
                conductivity,
                temp_c,
                pressure_kpa,
                data_time,
            })
        ),
        (time(), "[A-Za-z0-9+/=]{0,24}").prop_map(|(time, data)| ToVehicle::Dcl { time, data }),
        (time(), 0u32..9, "[A-Za-z0-9 ._:/-]{0,16}").prop_map(|(time, transport, text)| {
            ToVehicle::Tmr {
                time,
                transport,
                text,
            }
        }),
    ]
}

/// Equality, with coordinates within 1e-6 minute (what six decimals of minutes keep).
fn same_vehicle(a: &FromVehicle, b: &FromVehicle) -> bool {
    match (a, b) {
        (FromVehicle::Nvg(x), FromVehicle::Nvg(y)) => {
            let close = |p: Option<f64>, q: Option<f64>| match (p, q) {
                (Some(p), Some(q)) => (p - q).abs() < 2e-8,
                (p, q) => p == q,
            };
            close(x.lat_deg, y.lat_deg)
                && close(x.lon_deg, y.lon_deg)
                && Nvg {
                    lat_deg: None,
                    lon_deg: None,
                    ..*x
                } == Nvg {
                    lat_deg: None,
                    lon_deg: None,
                    ..*y
                }
        }
        _ => a == b,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn vehicle_sentences_round_trip(s in vehicle_sentence(), heron in any::<bool>(), pad in any::<bool>()) {
        let c = if heron { Config::heron() } else { Config::bluefin() };
        let text = enc_vehicle(&s, &c.talkers, Style { pad_coords: pad });
        let strict = Config { checksum: ChecksumPolicy::Require, ..c };
        let back = vehicle(&text, &strict);
        prop_assert!(same_vehicle(&s, &back), "{s:?}\n{text}\n{back:?}");
    }

    #[test]
    fn payload_sentences_round_trip(s in payload_sentence(), heron in any::<bool>()) {
        let c = if heron { Config::heron() } else { Config::bluefin() };
        let text = enc_payload(&s, &c.talkers);
        let strict = Config { checksum: ChecksumPolicy::Require, ..c };
        let back = payload(&text, &strict);
        // TMR writes commas as ':' and '*' as '/': the generated text has neither.
        prop_assert_eq!(&s, &back, "{}", text);
    }

    #[test]
    fn any_chunking_gives_the_same_items(ss in proptest::collection::vec(vehicle_sentence(), 1..6), junk in proptest::collection::vec(any::<u8>(), 0..8), chunk in 1usize..64) {
        let c = Config::bluefin();
        let mut stream = Vec::new();
        for s in &ss {
            stream.extend_from_slice(&junk);
            s.encode(&c.talkers, Style::default(), &mut stream);
        }
        let collect = |step: usize| {
            let mut d = Decoder::new(c);
            let mut out = Vec::new();
            for part in stream.chunks(step) {
                d.push(part);
                while let Some(item) = d.next_item() {
                    if let Item::Parsed(Parsed::Vehicle(v)) = item {
                        out.push(v);
                    }
                }
            }
            out
        };
        let whole = collect(stream.len());
        prop_assert_eq!(&collect(chunk), &whole);
        prop_assert_eq!(&collect(1), &whole);
        // Junk before a sentence can eat it only if the junk holds a start byte that
        // swallows the next one's... it cannot: a new '$' always starts a new line.
        prop_assert_eq!(whole.len(), ss.len());
    }

    #[test]
    fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300), lenient in any::<bool>(), ignore in any::<bool>()) {
        let mut c = Config::heron();
        if lenient { c.field_count = FieldCount::Lenient; }
        if ignore { c.checksum = ChecksumPolicy::Ignore; }
        let mut d = Decoder::new(c);
        d.push(&bytes);
        d.finish();
        while d.next_item().is_some() {}
        let _ = parse_line(&bytes, &c);
    }

    #[test]
    fn spi_looking_garbage_never_panics(kind in prop::sample::select(vec!["NVG","NVR","IMU","RCM","RBS","ALT","RCS","TIME","ACK","MIS","MSC","CTL","RVL","DVL","CTD","BOY","TRM","MBS","MBE","SHT","DIR","DEV","DEP","CLT","LOG","STS","RMB","SIL","RCE","ABT","SMC","DCL","TMR"]),
        fields in proptest::collection::vec("[-0-9.,A-Za-z]{0,8}", 0..16), lenient in any::<bool>(), heron in any::<bool>()) {
        let mut c = if heron { Config::heron() } else { Config::bluefin() };
        if lenient { c.field_count = FieldCount::Lenient; }
        for talker in [c.talkers.of(backseat_protocols::frontseat::spi::Side::Vehicle), c.talkers.of(backseat_protocols::frontseat::spi::Side::Payload)] {
            let line = format!("${talker}{kind},{}", fields.join(","));
            let _ = parse_line(line.as_bytes(), &c);
        }
    }
}
