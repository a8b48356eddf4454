//! The BlueBoat broker v2 frame (platforms spec §1d): golden frames written from the
//! spec's description (sorted keys, `%.16g`, percent-encoding outside
//! `[A-Za-z0-9_.:-]`), errors that name the field, and property tests: round trips within
//! the 16th digit, stable re-encoding, garbage.

use backseat_protocols::frontseat::broker::{format_g16, Error, Frame, Value};
use proptest::prelude::*;

#[test]
fn golden() {
    let mut f = Frame::new();
    f.set_f64("DESIRED_THRUST_R", 40.0);
    f.set_f64("DESIRED_THRUST_L", 42.5);
    f.set_f64("BS_BROKER_TX_COUNT", 120.0);
    f.set_str("ALL_STOP", "false");
    f.set_str("NOTE", "a b|c%>é");
    assert!(!f.set_f64("BAD KEY", 1.0));
    assert_eq!(
        String::from_utf8(f.to_bytes()).unwrap(),
        "<ALL_STOP=S:false|BS_BROKER_TX_COUNT=D:120|DESIRED_THRUST_L=D:42.5|DESIRED_THRUST_R=D:40|NOTE=S:a%20b%7Cc%25%3E%C3%A9>\n"
    );
    let back = Frame::decode(&f.to_bytes()).unwrap();
    assert_eq!(back, f);
    let nav = Frame::decode(b"<NAV_LAT_DGNSS=D:42.35845612345678|NAV_LONG_DGNSS=D:-71.08758912345678|NAV_SPEED_DGNSS=D:1.25>").unwrap();
    assert_eq!(nav.get_f64("NAV_LAT_DGNSS"), Some(42.35845612345678));
    assert_eq!(nav.get_f64("NAV_SPEED_DGNSS"), Some(1.25));
    assert_eq!(Frame::decode(b"<>\n").unwrap().len(), 0);
    // Order does not matter when reading; CRLF is accepted.
    let f2 = Frame::decode(b"<B=D:1|A=S:x>\r\n").unwrap();
    assert_eq!(f2.iter().map(|(k, _)| k).collect::<Vec<_>>(), ["A", "B"]);
    assert_eq!(f2.get_str("B").as_deref(), Some("1"));
}

#[test]
fn errors_name_the_field() {
    for (d, e) in [
        (&b"A=D:1>"[..], Error::NoStart),
        (b"<A=D:1", Error::NoEnd),
        (b"<A=D:1|B>", Error::BadField { index: 2 }),
        (b"<=D:1>", Error::BadKey { index: 1 }),
        (b"<A=X:1>", Error::BadField { index: 1 }),
        (b"<A=D:one>", Error::BadNumber { key: "A".into() }),
        (b"<A=D:>", Error::BadNumber { key: "A".into() }),
        (b"<A=S:%4>", Error::BadText { key: "A".into() }),
        (b"<A=S:%FF>", Error::BadText { key: "A".into() }),
        (b"<A=D:1|A=D:2>", Error::Duplicate { key: "A".into() }),
    ] {
        assert_eq!(Frame::decode(d), Err(e), "{}", String::from_utf8_lossy(d));
    }
}

proptest! {
    #[test]
    fn round_trip(fields in proptest::collection::btree_map("[A-Z][A-Z0-9_]{0,15}", prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()).prop_map(Value::Double),
        (-1.0e6f64..1.0e6).prop_map(Value::Double),
        ".{0,16}".prop_map(Value::Text),
    ], 0..12)) {
        let mut f = Frame::new();
        for (k, v) in &fields {
            prop_assert!(f.set(k, v.clone()));
        }
        let bytes = f.to_bytes();
        let back = Frame::decode(&bytes).unwrap();
        prop_assert_eq!(back.len(), f.len());
        for ((k, a), (k2, b)) in f.iter().zip(back.iter()) {
            prop_assert_eq!(k, k2);
            match (a, b) {
                (Value::Double(x), Value::Double(y)) => {
                    prop_assert!((x - y).abs() <= x.abs() * 1e-15, "{} {}", x, y);
                }
                _ => prop_assert_eq!(a, b),
            }
        }
        // What was read re-encodes to the same bytes.
        prop_assert_eq!(back.to_bytes(), bytes);
    }

    #[test]
    fn sixteen_digits_are_kept(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
        let s = format_g16(v);
        let back: f64 = s.parse().unwrap();
        prop_assert_eq!(format_g16(back), s.clone());
        // Sixteen significant digits: the text has at most 16 digits of mantissa.
        let mant = s.split('e').next().unwrap();
        let digits: String = mant.chars().filter(char::is_ascii_digit).collect();
        prop_assert!(digits.trim_start_matches('0').len() <= 16, "{}", s);
    }

    #[test]
    fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = Frame::decode(&bytes);
        let mut framed = vec![b'<'];
        framed.extend_from_slice(&bytes);
        framed.push(b'>');
        let _ = Frame::decode(&framed);
    }
}
