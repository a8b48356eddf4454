//! Geometry of the helm: angles, points, segment lists, polygons, circles, their MOOS-IvP
//! string formats (parsed from `.bhv` parameters and posted as `VIEW_*` variables) and the
//! `NODE_REPORT` record.
//!
//! Implements spec §9 (geometry string formats, VIEW_* posts, NODE_REPORT) and the angle
//! "Conventions" at the top of the spec. Pure: no IO, no clock.
//!
//! The object parameters every drawable shares (`label`, colours, `active`, ..., spec §9.5)
//! live here in [`ObjectParams`], together with the number formatting the reference uses
//! for every spec string ([`fmt_num`], MOOS `doubleToStringX`) and the one error type of
//! the module, [`GeomError`].
//!
//! Numbers are formatted by [`push_fixed`], which gives exactly the text of Rust's
//! `{:.N}` (correctly rounded, ties to even) from integer arithmetic on the binary value,
//! into the caller's buffer: spec strings are rebuilt at every helm iteration, and the
//! general float formatter was a large part of their cost.

pub mod angle;
pub mod circle;
pub mod format;
pub mod node_report;
pub mod point;
pub mod polygon;
pub mod seglist;

pub use circle::XYCircle;
pub use node_report::NodeReport;
pub use point::XYPoint;
pub use polygon::XYPolygon;
pub use seglist::{Vertex, XYSegList};

/// Errors of the geometry parsers. Every variant names what was being parsed, the field at
/// fault and its byte position in the input string.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeomError {
    /// A field is malformed, out of range or not allowed in this format.
    #[error("{what}: field `{field}` at byte {pos}: {reason}")]
    Field {
        /// The kind of object being parsed (`polygon`, `seglist`, `point`, ...).
        what: &'static str,
        /// The field (parameter name, or the raw text when it has no name).
        field: String,
        /// Byte offset of the field in the input.
        pos: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A mandatory field is absent.
    #[error("{what}: missing mandatory field `{field}`")]
    Missing {
        /// The kind of object being parsed.
        what: &'static str,
        /// The missing field.
        field: &'static str,
    },
    /// The vertices parsed but do not form a convex polygon (the reference then yields an
    /// inactive null polygon carrying the label).
    #[error("polygon `{label}` is not convex")]
    NotConvex {
        /// The label given in the spec, possibly empty.
        label: String,
    },
    /// The string uses a format of the reference that this implementation does not build.
    #[error("{what}: format `{format}` is not supported")]
    Unsupported {
        /// The kind of object being parsed.
        what: &'static str,
        /// The format name.
        format: String,
    },
    /// The input is empty (or only blanks).
    #[error("{what}: empty specification")]
    Empty {
        /// The kind of object being parsed.
        what: &'static str,
    },
}

/// Format a number as the reference's `doubleToStringX(val, prec)`: fixed notation with at
/// most `prec` decimals, trailing zeros (and a trailing dot) removed, `-0` printed as `0`.
pub fn fmt_num(val: f64, prec: usize) -> String {
    let mut s = String::new();
    push_num(&mut s, val, prec);
    s
}

/// Appends [`fmt_num`]`(val, prec)` to `out` (no allocation beyond `out` growing).
pub fn push_num(out: &mut String, val: f64, prec: usize) {
    if !val.is_finite() {
        use std::fmt::Write;
        // Writing to a String cannot fail.
        let _ = write!(out, "{val}");
        return;
    }
    let start = out.len();
    push_fixed(out, val, prec);
    if out[start..].contains('.') {
        while out.ends_with('0') {
            out.pop();
        }
        if out.ends_with('.') {
            out.pop();
        }
    }
    if &out[start..] == "-0" {
        out.truncate(start);
        out.push('0');
    }
}

/// Appends `val` with exactly `prec` decimals to `out`, the same text as
/// `format!("{val:.prec$}")` (correctly rounded, ties to even, sign kept on negative
/// zero). Most values are done in integer arithmetic on the exact binary value, which
/// is much cheaper than the general float formatter; the rest (huge magnitudes, more
/// than 18 decimals, non-finite values) go through that formatter.
pub fn push_fixed(out: &mut String, val: f64, prec: usize) {
    match fixed_scaled(val, prec) {
        Some(q) => {
            if val.is_sign_negative() {
                out.push('-');
            }
            // `q` is `|val|·10^prec` rounded; split it into the integer part and the
            // `prec` decimals.
            let p10 = 10u128.pow(prec as u32);
            let (int, frac) = match u64::try_from(q) {
                // 64-bit division where it fits (10^prec ≤ 10^18 < 2^64).
                Ok(q) => {
                    let p10 = p10 as u64;
                    (u128::from(q / p10), u128::from(q % p10))
                }
                Err(_) => (q / p10, q % p10),
            };
            push_u128(out, int);
            if prec > 0 {
                out.push('.');
                let at = out.len();
                push_u128(out, frac);
                let digits = out.len() - at;
                // Left-pad the decimals with zeros to `prec` digits.
                for _ in digits..prec {
                    out.insert(at, '0');
                }
            }
        }
        None => {
            use std::fmt::Write;
            // Writing to a String cannot fail.
            let _ = write!(out, "{val:.prec$}");
        }
    }
}

/// `|val|·10^prec` rounded to the nearest integer, ties to even, computed exactly from
/// the binary value; `None` when it may not fit (or `val` is not finite).
fn fixed_scaled(val: f64, prec: usize) -> Option<u128> {
    if !val.is_finite() || prec > 18 {
        return None;
    }
    let bits = val.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = u128::from(bits & ((1u64 << 52) - 1));
    // |val| = m·2^e exactly.
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1u128 << 52), biased - 1075)
    };
    // m < 2^53 and 10^18 < 2^60: the product fits in 113 bits.
    let num = m * 10u128.pow(prec as u32);
    if e >= 0 {
        // Exact integer; keep well inside u128.
        return (e <= 12).then(|| num << e);
    }
    let k = (-e) as u32;
    if k >= 120 {
        // num < 2^113, so num / 2^k < 1/2: rounds to zero (never a tie).
        return Some(0);
    }
    let q = num >> k;
    let rem = num & ((1u128 << k) - 1);
    let half = 1u128 << (k - 1);
    Some(if rem > half || (rem == half && q & 1 == 1) {
        q + 1
    } else {
        q
    })
}

/// Appends the decimal digits of `v` (the text of `v.to_string()`).
pub fn push_uint(out: &mut String, mut v: u64) {
    if v < 10 {
        // One digit (counts and indices mostly are).
        out.push(char::from(b'0' + v as u8));
        return;
    }
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    // Only ASCII digits were written.
    if let Ok(digits) = std::str::from_utf8(&buf[i..]) {
        out.push_str(digits);
    }
}

/// Appends the decimal digits of `v`.
fn push_u128(out: &mut String, v: u128) {
    const TEN_19: u128 = 10_000_000_000_000_000_000;
    // 128-bit division is slow: most values fit in 64 bits.
    if let Ok(small) = u64::try_from(v) {
        push_uint(out, small);
        return;
    }
    // High digits first, then the low 19 (< 10^19 < 2^64) padded with zeros.
    push_u128(out, v / TEN_19);
    let start = out.len();
    push_uint(out, (v % TEN_19) as u64);
    while out.len() - start < 19 {
        out.insert(start, '0');
    }
}

/// Parse a decimal number as the reference's `isNumber` + `atof` accept it: optional sign,
/// digits with at most one dot, optional exponent; blanks around it allowed. `inf`/`nan`
/// and hexadecimal forms are rejected.
pub fn parse_num(s: &str) -> Option<f64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    // Bytes: every accepted character is ASCII, and no byte of a multi-byte character
    // is accepted.
    let ok = t
        .bytes()
        .all(|c| c.is_ascii_digit() || matches!(c, b'.' | b'-' | b'+' | b'e' | b'E'));
    if !ok || !t.bytes().any(|c| c.is_ascii_digit()) {
        return None;
    }
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Round `val` to the nearest multiple of `step` (the reference's `snapToStep`); a
/// non-positive step leaves the value unchanged.
pub fn snap_to_step(val: f64, step: f64) -> f64 {
    if step <= 0.0 || !step.is_finite() {
        return val;
    }
    let snapped = (val / step).round() * step;
    // Keep the representation short: e.g. 0.1*3 -> 0.30000000000000004.
    let decimals = (-step.log10()).ceil().max(0.0) as i32 + 1;
    let scale = 10f64.powi(decimals.min(12));
    (snapped * scale).round() / scale
}

/// Split `s` on `sep`, ignoring separators inside `{...}` braces or `"..."` quotes (the
/// reference's `parseStringQ`). Returns each piece with its byte offset in `s`.
pub fn split_top(s: &str, sep: char) -> Vec<(usize, &str)> {
    SplitTop::new(s, sep).collect()
}

/// The pieces of [`split_top`] one at a time, without collecting them.
#[derive(Debug, Clone)]
pub struct SplitTop<'a> {
    s: &'a str,
    sep: char,
    /// Byte offset of the next piece; `None` once the last piece is out.
    start: Option<usize>,
}

impl<'a> SplitTop<'a> {
    /// Splits `s` on `sep` as [`split_top`] does.
    pub fn new(s: &'a str, sep: char) -> Self {
        SplitTop {
            s,
            sep,
            start: Some(0),
        }
    }
}

impl<'a> Iterator for SplitTop<'a> {
    type Item = (usize, &'a str);

    fn next(&mut self) -> Option<(usize, &'a str)> {
        let start = self.start?;
        let rest = &self.s[start..];
        let mut depth: usize = 0;
        let mut quoted = false;
        // Bytes, not chars: the quote and braces are ASCII, and no byte of a multi-byte
        // character equals an ASCII one or a character's first byte (UTF-8 is
        // self-synchronising), so matching the separator's encoding where its first
        // byte appears finds the same split points as comparing characters.
        let mut buf = [0u8; 4];
        let sep = self.sep.encode_utf8(&mut buf).as_bytes();
        let bytes = rest.as_bytes();
        for (i, &b) in bytes.iter().enumerate() {
            match b {
                b'"' => quoted = !quoted,
                b'{' if !quoted => depth += 1,
                b'}' if !quoted => depth = depth.saturating_sub(1),
                _ if b == sep[0] && !quoted && depth == 0 && bytes[i..].starts_with(sep) => {
                    self.start = Some(start + i + sep.len());
                    return Some((start, &rest[..i]));
                }
                _ => {}
            }
        }
        self.start = None;
        Some((start, rest))
    }
}

/// Split `field` at the first `=` into a trimmed `(key, value)`; `value` is `None` when the
/// field has no `=`.
pub fn key_value(field: &str) -> (&str, Option<&str>) {
    match field.find('=') {
        Some(i) => (field[..i].trim(), Some(field[i + 1..].trim())),
        None => (field.trim(), None),
    }
}

/// True for the reference's boolean words (`true`/`false`, any case).
pub fn is_boolean(s: &str) -> bool {
    s.eq_ignore_ascii_case("true") || s.eq_ignore_ascii_case("false")
}

/// The drawing parameters common to every XY object (spec §9.5, `XYObject`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectParams {
    /// `label=`: viewers match drawings by label.
    pub label: String,
    /// `msg=`.
    pub msg: String,
    /// `source=`.
    pub source: String,
    /// `vsource=`.
    pub vsource: String,
    /// `id=`.
    pub id: String,
    /// `type=` (deprecated; kept, never printed).
    pub kind: String,
    /// `active=`: `Some(false)` erases a drawing; `Some(true)` is an explicit
    /// `active=true` (printed, as the reference prints it when a caller asks for it);
    /// `None` means unspecified (active, not printed).
    pub active: Option<bool>,
    /// `time=` (seconds).
    pub time: Option<f64>,
    /// `duration=`/`dur=` (seconds, -1 = forever).
    pub duration: Option<f64>,
    /// `vertex_size=` (≥ 0).
    pub vertex_size: Option<f64>,
    /// `edge_size=` (≥ 0).
    pub edge_size: Option<f64>,
    /// `label_color=`.
    pub label_color: Option<String>,
    /// `edge_color=`.
    pub edge_color: Option<String>,
    /// `vertex_color=`.
    pub vertex_color: Option<String>,
    /// `fill_color=`.
    pub fill_color: Option<String>,
    /// `fill_transparency=` (clipped to `[0, 1]`).
    pub fill_transparency: Option<f64>,
}

impl ObjectParams {
    /// Whether the object is active (drawn).
    pub fn active(&self) -> bool {
        self.active != Some(false)
    }

    /// Apply one `param=value` pair as the reference's `XYObject::set_param` does.
    /// Returns `Ok(false)` when `param` is not an object parameter, and an error message
    /// when it is one but the value is unusable.
    pub fn set_param(&mut self, param: &str, value: &str) -> Result<bool, String> {
        let num = |v: &str| parse_num(v).ok_or_else(|| format!("`{v}` is not a number"));
        let color = |v: &str| {
            let v = v.trim();
            if v.is_empty() {
                Err("empty colour".to_string())
            } else {
                Ok(Some(v.to_string()))
            }
        };
        match param {
            "label" => self.label = value.to_string(),
            "msg" => self.msg = value.to_string(),
            "source" => self.source = value.to_string(),
            "vsource" => self.vsource = value.to_string(),
            "id" => self.id = value.to_string(),
            "type" => self.kind = value.to_string(),
            "active" => {
                if !is_boolean(value) {
                    return Err(format!("`{value}` is not true/false"));
                }
                self.active = Some(value.eq_ignore_ascii_case("true"));
            }
            "time" => self.time = Some(num(value)?),
            "duration" | "dur" => {
                let d = num(value)?;
                self.duration = Some(if d < 0.0 { -1.0 } else { d });
            }
            "vertex_size" => {
                let v = num(value)?;
                if v >= 0.0 {
                    self.vertex_size = Some(v);
                }
            }
            "edge_size" => {
                let v = num(value)?;
                if v >= 0.0 {
                    self.edge_size = Some(v);
                }
            }
            "vertex_color" => self.vertex_color = color(value)?,
            "edge_color" => self.edge_color = color(value)?,
            "label_color" => self.label_color = color(value)?,
            "fill_color" => self.fill_color = color(value)?,
            "fill_transparency" => self.fill_transparency = Some(num(value)?.clamp(0.0, 1.0)),
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// The object part of a spec string in the reference's order: `active=` (the forced
    /// state, else the stored one), `label`, `msg`, `source`, `vsource`, `id`, colours (label, edge,
    /// vertex, fill), `time`, `duration`, `vertex_size`, `edge_size`, `fill_transparency`.
    pub fn spec(&self, force_active: Option<bool>) -> String {
        let mut out = String::new();
        // Every part is non-empty, so joining with commas is a comma before each part
        // but the first.
        let part = |out: &mut String, k: &str| {
            if !out.is_empty() {
                out.push(',');
            }
            out.push_str(k);
            out.push('=');
        };
        if let Some(active) = force_active.or(self.active) {
            part(&mut out, "active");
            out.push_str(if active { "true" } else { "false" });
        }
        for (k, v) in [
            ("label", &self.label),
            ("msg", &self.msg),
            ("source", &self.source),
            ("vsource", &self.vsource),
            ("id", &self.id),
        ] {
            if !v.is_empty() {
                part(&mut out, k);
                out.push_str(v);
            }
        }
        for (k, v) in [
            ("label_color", &self.label_color),
            ("edge_color", &self.edge_color),
            ("vertex_color", &self.vertex_color),
            ("fill_color", &self.fill_color),
        ] {
            if let Some(c) = v {
                part(&mut out, k);
                out.extend(c.chars().map(|ch| if ch == ',' { ':' } else { ch }));
            }
        }
        for (k, v, prec) in [
            ("time", self.time, 2),
            ("duration", self.duration, 2),
            ("vertex_size", self.vertex_size, 1),
            ("edge_size", self.edge_size, 1),
            ("fill_transparency", self.fill_transparency, 2),
        ] {
            if let Some(v) = v {
                part(&mut out, k);
                push_num(&mut out, v, prec);
            }
        }
        out
    }
}

/// Join a geometry part and an object-params part with a comma, skipping empty parts.
pub(crate) fn join_spec(geom: String, obj: String) -> String {
    match (geom.is_empty(), obj.is_empty()) {
        (_, true) => geom,
        (true, false) => obj,
        (false, false) => format!("{geom},{obj}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_integers_print_as_to_string() {
        let ten19 = 10_000_000_000_000_000_000u128;
        for v in [
            0,
            9,
            u128::from(u64::MAX),
            u128::from(u64::MAX) + 1,
            ten19 - 1,
            ten19,
            ten19 + 7,
            ten19 * ten19,
            ten19 * ten19 + 42,
            u128::MAX,
        ] {
            let mut s = String::new();
            push_u128(&mut s, v);
            assert_eq!(s, v.to_string());
        }
    }

    #[test]
    fn number_format_matches_reference() {
        assert_eq!(fmt_num(1.0, 2), "1");
        assert_eq!(fmt_num(-15.894, 2), "-15.89");
        assert_eq!(fmt_num(-0.001, 2), "0");
        assert_eq!(fmt_num(103.25, 1), "103.2");
        assert_eq!(fmt_num(100.0, 0), "100");
        assert_eq!(fmt_num(43.82446498, 8), "43.82446498");
    }

    /// The formatter this module had before [`push_fixed`]: the reference for it.
    fn fmt_num_old(val: f64, prec: usize) -> String {
        if !val.is_finite() {
            return format!("{val}");
        }
        let mut s = format!("{val:.prec$}");
        if s.contains('.') {
            while s.ends_with('0') {
                s.pop();
            }
            if s.ends_with('.') {
                s.pop();
            }
        }
        if s == "-0" {
            s = "0".to_string();
        }
        s
    }

    fn check_fixed(v: f64, prec: usize) {
        let mut s = String::from("x");
        push_fixed(&mut s, v, prec);
        assert_eq!(&s[1..], format!("{v:.prec$}"), "{v:e} prec {prec}");
        assert_eq!(fmt_num(v, prec), fmt_num_old(v, prec), "{v:e} prec {prec}");
    }

    #[test]
    fn fixed_format_matches_std_on_edge_values() {
        let edges = [
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.125,
            0.375,
            1.005,
            9.995,
            0.045,
            99.5,
            1e-300,
            -1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            9007199254740993.0,
            4503599627370495.5,
            1750000001.4,
            1e15,
            1e16,
            1e17,
            123_456_789.987_654_33,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for &v in &edges {
            for prec in 0..=20 {
                check_fixed(v, prec);
                check_fixed(-v, prec);
            }
        }
        // Every tie k/2^j at small precisions.
        for j in 1..12 {
            for k in 0..4000u32 {
                let v = f64::from(k) / f64::from(1u32 << j);
                for prec in 0..5 {
                    check_fixed(v, prec);
                    check_fixed(-v, prec);
                }
            }
        }
    }

    /// The collecting splitter this module had before [`SplitTop`].
    fn split_top_old(s: &str, sep: char) -> Vec<(usize, &str)> {
        let mut out = Vec::new();
        let mut depth: usize = 0;
        let mut quoted = false;
        let mut start = 0;
        for (i, c) in s.char_indices() {
            match c {
                '"' => quoted = !quoted,
                '{' if !quoted => depth += 1,
                '}' if !quoted => depth = depth.saturating_sub(1),
                c if c == sep && !quoted && depth == 0 => {
                    out.push((start, &s[start..i]));
                    start = i + c.len_utf8();
                }
                _ => {}
            }
        }
        out.push((start, &s[start..]));
        out
    }

    /// The character-based number check this module had before.
    fn parse_num_old(s: &str) -> Option<f64> {
        let t = s.trim();
        let ok = t
            .chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'));
        if t.is_empty() || !ok || !t.chars().any(|c| c.is_ascii_digit()) {
            return None;
        }
        t.parse::<f64>().ok().filter(|v| v.is_finite())
    }

    proptest::proptest! {
        #[test]
        fn parse_num_checks_bytes_as_it_checked_chars(s in "[0-9.eE+\\-é x]{0,12}") {
            proptest::prop_assert_eq!(parse_num(&s), parse_num_old(&s));
        }

        #[test]
        fn split_top_iterates_as_it_collected(s in "[a,{}\"=:é ]{0,40}", which in 0usize..3) {
            let sep = [':', ',', 'é'][which];
            proptest::prop_assert_eq!(split_top(&s, sep), split_top_old(&s, sep));
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]

        #[test]
        fn fixed_format_matches_std_on_random_bits(bits in proptest::prelude::any::<u64>(), prec in 0usize..20) {
            check_fixed(f64::from_bits(bits), prec);
        }

        #[test]
        fn fixed_format_matches_std_on_everyday_values(v in -1.0e7f64..1.0e7, prec in 0usize..10) {
            check_fixed(v, prec);
            check_fixed(v.round(), prec);
            check_fixed((v * 100.0).round() / 100.0, prec);
            check_fixed((v * 8.0).round() / 8.0, prec);
        }
    }

    #[test]
    fn integers_print_as_to_string() {
        for v in [
            0,
            1,
            9,
            10,
            11,
            99,
            100,
            12345,
            u64::from(u32::MAX),
            u64::MAX,
        ] {
            let mut s = String::from("x");
            push_uint(&mut s, v);
            assert_eq!(s, format!("x{v}"));
        }
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_num(" -3.5 "), Some(-3.5));
        assert_eq!(parse_num("1e3"), Some(1000.0));
        assert_eq!(parse_num("inf"), None);
        assert_eq!(parse_num("abc"), None);
        assert_eq!(parse_num(""), None);
        assert_eq!(parse_num("."), None);
        assert_eq!(snap_to_step(12.34, 0.5), 12.5);
        assert_eq!(snap_to_step(0.30000000001, 0.1), 0.3);
    }

    #[test]
    fn splitting() {
        let v = split_top("pts={1,2:3,4},label=a", ',');
        assert_eq!(v, vec![(0, "pts={1,2:3,4}"), (14, "label=a")]);
        let v = split_top("a=\"x,y\",b", ',');
        assert_eq!(v.len(), 2);
    }

    #[test]
    fn object_spec_order() {
        let mut o = ObjectParams::default();
        for (k, v) in [
            ("vertex_size", "3"),
            ("vertex_color", "dodger_blue"),
            ("edge_size", "1"),
            ("edge_color", "white"),
            ("label_color", "white"),
            ("label", "v1_path"),
        ] {
            assert_eq!(o.set_param(k, v), Ok(true));
        }
        assert_eq!(
            o.spec(None),
            "label=v1_path,label_color=white,edge_color=white,\
             vertex_color=dodger_blue,vertex_size=3,edge_size=1"
        );
        assert_eq!(o.set_param("bogus", "1"), Ok(false));
        assert!(o.set_param("active", "maybe").is_err());
        o.set_param("active", "FALSE").unwrap();
        assert!(o.spec(None).starts_with("active=false,label="));
    }
}
