//! The text form of an IvP function the helm posts as `BHV_IPF` (spec §3.8, MOOS-IvP
//! `FunctionEncoder`), for viewers such as pMarineViewer and uHelmScope.
//!
//! Whole string: `H,<ctxlen>,<ctx>,<dim>,<pieces>,<degree>,<pwt>,D,<domain>,G,<gel>,F,
//! <pieces>` where the domain is `name;low;high;points` joined by `:`, the gel box is
//! each dimension's highest index (the helm's functions keep the reference's default
//! gel box, the whole domain), and each piece is its `lo,hi` bounds per dimension then
//! its weights (slopes, then intercept). Weights are written as the reference's inline
//! formatter writes them: rounded to 4 decimals, trailing zeros dropped — but a whole
//! number keeps its decimal point (`25.`), a non-zero weight that rounds to 0 is
//! `0.0000`, and exactly 0 is `0`. The priority weight is
//! written with up to 5 decimals, trailing zeros and point dropped. The function is
//! encoded before the solver applies its weight.
//!
//! The helm encodes every function it builds, every iteration, so the pieces are written
//! as bytes (`PieceText`) rather than through `core::fmt`; a proptest checks the text
//! against the `core::fmt` encoder this module first had.
//!
//! [`packets`] splits the string for posting: `P,<id>,<count>,<k>,<chunk>` with
//! `id = <bhvname>^<iter>` and a chunk size of `2000 − (len(id) + 50)` characters.

use super::IvpFunction;
use std::fmt::Write;

/// A piece's text, assembled on the stack and appended to the output in one copy.
///
/// The helm encodes every function it builds at every iteration (≈6000 numbers for an
/// 840-piece function), so the numbers are written as bytes here rather than through
/// `core::fmt`, whose per-call dispatch and padding logic cost several times more, and
/// each piece is copied out once instead of once per number.
struct PieceText {
    buf: [u8; PieceText::CAP],
    len: usize,
}

impl PieceText {
    /// Room for the longest piece the fixed-point path writes in two dimensions: four
    /// 10-digit bounds and three weights of a sign, 19 digits, a point and 4 decimals,
    /// each with its comma (4·11 + 3·26 = 122). Longer pieces (more dimensions, or a
    /// weight past the fixed-point range) are flushed to the output as they go.
    const CAP: usize = 128;
    /// The most one number (with its comma) can take on the fixed-point path.
    const MAX_NUMBER: usize = 27;

    fn new() -> Self {
        PieceText {
            buf: [0; Self::CAP],
            len: 0,
        }
    }

    fn flush_into(&mut self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.buf[..self.len]);
        self.len = 0;
    }

    /// Makes room for one more number.
    fn room(&mut self, out: &mut Vec<u8>) {
        if self.len + Self::MAX_NUMBER > Self::CAP {
            self.flush_into(out);
        }
    }

    fn byte(&mut self, b: u8) {
        self.buf[self.len] = b;
        self.len += 1;
    }

    /// The decimal digits of `v` (the text of `v.to_string()`).
    fn uint(&mut self, mut v: u64) {
        if v < 10 {
            self.byte(b'0' + v as u8);
            return;
        }
        // Count the digits, then write them from the last one back, straight into the
        // buffer (a copy of a run-time length would be a `memmove` call per number).
        let mut n = 1;
        let mut rest = v / 10;
        while rest > 0 {
            n += 1;
            rest /= 10;
        }
        let mut at = self.len + n;
        while v > 0 {
            at -= 1;
            self.buf[at] = b'0' + (v % 10) as u8;
            v /= 10;
        }
        self.len += n;
    }

    /// A weight the way `IvPFunctionToString` writes it (see the module doc).
    fn weight(&mut self, w: f64, out: &mut Vec<u8>) {
        let mut v = w;
        if v < 0.0 {
            self.byte(b'-');
            v = -v;
        }
        if v == 0.0 {
            self.byte(b'0');
            return;
        }
        // Fixed point with 4 decimals (⌊v·10⁴ + ½⌋); the digits are then written without
        // the trailing zeros of the fraction, keeping the point when the fraction is all
        // zeros. `x` is positive here, so truncating it to an integer is its floor; and
        // above 2⁵² every double is a whole number, so `x > 9·10¹⁸` is `⌊x⌋ > 9·10¹⁸`.
        // (`f64::floor` is a libm call on the baseline x86-64 target.)
        let x = v * 10_000.0 + 0.5;
        if !x.is_finite() || x > 9.0e18 {
            self.flush_into(out);
            out.extend_from_slice(v.to_string().as_bytes());
            return;
        }
        let n = x as u64;
        let int = n / 10_000;
        let mut frac = n % 10_000;
        self.uint(int);
        self.byte(b'.');
        if n == 0 {
            // A non-zero weight that rounds to 0: all four decimals are written.
            self.buf[self.len..self.len + 4].copy_from_slice(b"0000");
            self.len += 4;
            return;
        }
        if frac == 0 {
            return;
        }
        let mut digits = 4;
        while frac % 10 == 0 {
            frac /= 10;
            digits -= 1;
        }
        // `frac` has at most `digits` digits: write them zero-padded to that width.
        for k in (0..digits).rev() {
            self.buf[self.len + k] = b'0' + (frac % 10) as u8;
            frac /= 10;
        }
        self.len += digits;
    }
}

/// Appends a weight the way `IvPFunctionToString` writes it.
#[cfg(test)]
fn push_weight(out: &mut Vec<u8>, w: f64) {
    let mut t = PieceText::new();
    t.weight(w, out);
    t.flush_into(out);
}

/// The priority weight with up to 5 decimals, trailing zeros (and point) dropped.
fn push_pwt(out: &mut String, pwt: f64) {
    let s = format!("{pwt:.5}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    out.push_str(s);
}

/// The whole-function string with context `ctx` (the helm uses `<iter>:<bhvname>`).
pub fn encode(f: &IvpFunction, ctx: &str) -> String {
    let d = f.domain();
    let dim = d.len();
    let mut s = String::with_capacity(64);
    let _ = write!(s, "H,{},{},{},{},1,", ctx.len(), ctx, dim, f.len());
    push_pwt(&mut s, f.pwt());
    s.push_str(",D,");
    for (i, x) in d.dims().iter().enumerate() {
        if i > 0 {
            s.push(':');
        }
        let _ = write!(s, "{};{};{};{}", x.name(), x.low(), x.high(), x.points());
    }
    s.push_str(",G,");
    for x in d.dims() {
        let _ = write!(s, "{},", x.max_index());
    }
    s.push_str("F,");
    // The pieces (nearly all of the text) are written as bytes; see `PieceText`.
    let mut b = s.into_bytes();
    b.reserve(f.len() * (dim * 8 + (dim + 1) * 8));
    let n = f.len();
    let mut t = PieceText::new();
    for (i, p) in f.pieces().enumerate() {
        for k in 0..dim {
            t.room(&mut b);
            t.uint(u64::from(p.lo[k]));
            t.byte(b',');
            t.room(&mut b);
            t.uint(u64::from(p.hi[k]));
            t.byte(b',');
        }
        for (j, w) in p
            .slopes
            .iter()
            .chain(std::iter::once(&p.intercept))
            .enumerate()
        {
            t.room(&mut b);
            t.weight(*w, &mut b);
            if i + 1 < n || j < dim {
                t.byte(b',');
            }
        }
        t.flush_into(&mut b);
    }
    // Only the `String` header and ASCII digits, signs and punctuation were written, so
    // this conversion cannot fail; the fallback keeps the function total all the same.
    String::from_utf8(b).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// Splits `whole` into the `BHV_IPF` packets for function `id`.
pub fn packets(whole: &str, id: &str) -> Vec<String> {
    const PACKET: usize = 2000;
    let body = PACKET.saturating_sub(id.len() + 50).max(1);
    let bytes = whole.as_bytes();
    let count = bytes.len() / body + 1;
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let lo = (k * body).min(bytes.len());
        let hi = ((k + 1) * body).min(bytes.len());
        // The string is ASCII (names, digits, punctuation); a split inside a multi-byte
        // character of a non-ASCII name is avoided by moving to a boundary.
        let chunk = whole.get(lo..hi).unwrap_or_else(|| {
            let mut l = lo;
            while !whole.is_char_boundary(l) {
                l -= 1;
            }
            let mut h = hi;
            while !whole.is_char_boundary(h) {
                h -= 1;
            }
            &whole[l..h.max(l)]
        });
        out.push(format!("P,{id},{count},{},{chunk}", k + 1));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::{Domain, Piece};

    /// The encoder as first written (`core::fmt` throughout), kept to check the byte
    /// writer against.
    fn encode_fmt(f: &IvpFunction, ctx: &str) -> String {
        fn weight(out: &mut String, w: f64) {
            let mut v = w;
            if v < 0.0 {
                out.push('-');
                v = -v;
            }
            if v == 0.0 {
                out.push('0');
                return;
            }
            let scaled = (v * 10_000.0 + 0.5).floor();
            if !scaled.is_finite() || scaled > 9.0e18 {
                let _ = write!(out, "{v}");
                return;
            }
            let n = scaled as u64;
            let int = n / 10_000;
            let mut frac = n % 10_000;
            let _ = write!(out, "{int}.");
            if n == 0 {
                out.push_str("0000");
                return;
            }
            if frac == 0 {
                return;
            }
            let mut digits = 4;
            while frac % 10 == 0 {
                frac /= 10;
                digits -= 1;
            }
            let _ = write!(out, "{frac:0digits$}");
        }
        let d = f.domain();
        let dim = d.len();
        let mut s = String::new();
        let _ = write!(s, "H,{},{},{},{},1,", ctx.len(), ctx, dim, f.len());
        push_pwt(&mut s, f.pwt());
        s.push_str(",D,");
        for (i, x) in d.dims().iter().enumerate() {
            if i > 0 {
                s.push(':');
            }
            let _ = write!(s, "{};{};{};{}", x.name(), x.low(), x.high(), x.points());
        }
        s.push_str(",G,");
        for x in d.dims() {
            let _ = write!(s, "{},", x.max_index());
        }
        s.push_str("F,");
        let n = f.len();
        for (i, p) in f.pieces().enumerate() {
            for k in 0..dim {
                let _ = write!(s, "{},{},", p.lo[k], p.hi[k]);
            }
            for (j, w) in p
                .slopes
                .iter()
                .chain(std::iter::once(&p.intercept))
                .enumerate()
            {
                weight(&mut s, *w);
                if i + 1 < n || j < dim {
                    s.push(',');
                }
            }
        }
        s
    }

    use proptest::prelude::*;

    proptest! {
        /// The byte writer gives exactly the text of the `core::fmt` one, on weights of
        /// every magnitude (including ones that round to 0, whole numbers and values too
        /// large for the fixed-point path).
        #[test]
        fn byte_writer_matches_fmt(
            ws in proptest::collection::vec(
                prop_oneof![
                    -1.0e4..1.0e4f64,
                    -1.0..1.0f64,
                    (-100i32..100).prop_map(f64::from),
                    (-100i32..100).prop_map(|k| f64::from(k) * 0.00001),
                    prop_oneof![Just(1.0e19), Just(-0.0), Just(9.2e18)],
                    proptest::num::f64::NORMAL,
                ],
                3..60,
            ),
            pwt in 0.0..500.0f64,
        ) {
            let d: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
            let pieces: Vec<Piece> = ws
                .chunks_exact(3)
                .enumerate()
                .map(|(k, w)| Piece {
                    lo: vec![k as u32, 0],
                    hi: vec![k as u32, 40],
                    slopes: vec![w[0], w[1]],
                    intercept: w[2],
                })
                .collect();
            let mut f = IvpFunction::new(d, pieces).unwrap();
            f.set_pwt(pwt);
            prop_assert_eq!(encode(&f, "7:avd_c1"), encode_fmt(&f, "7:avd_c1"));
        }
    }

    #[test]
    fn weights_print_like_the_reference() {
        let w = |v: f64| {
            let mut s = Vec::new();
            push_weight(&mut s, v);
            String::from_utf8(s).unwrap()
        };
        assert_eq!(w(0.3115), "0.3115");
        assert_eq!(w(2.5), "2.5");
        assert_eq!(w(-1.66666), "-1.6667");
        assert_eq!(w(25.0), "25.");
        assert_eq!(w(0.0), "0");
        assert_eq!(w(0.00001), "0.0000");
        assert_eq!(w(0.05), "0.05");
        assert_eq!(w(41.3488), "41.3488");
        let p = |v: f64| {
            let mut s = String::new();
            push_pwt(&mut s, v);
            s
        };
        assert_eq!(p(100.0), "100");
        assert_eq!(p(150.25), "150.25");
    }

    #[test]
    fn whole_string_and_packets() {
        let d: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let mut f = IvpFunction::new(
            d,
            [
                Piece {
                    lo: vec![0, 0],
                    hi: vec![108, 6],
                    slopes: vec![0.3115, 2.5],
                    intercept: 41.3488,
                },
                Piece {
                    lo: vec![109, 0],
                    hi: vec![359, 40],
                    slopes: vec![0.0, -1.0],
                    intercept: 30.0,
                },
                Piece {
                    lo: vec![0, 7],
                    hi: vec![108, 40],
                    slopes: vec![0.0, 0.0],
                    intercept: 1.0,
                },
            ],
        )
        .unwrap();
        f.set_pwt(100.0);
        let s = encode(&f, "1:waypt_survey");
        assert_eq!(
            s,
            "H,14,1:waypt_survey,2,3,1,100,D,course;0;359;360:speed;0;4;41,G,359,40,F,\
             0,108,0,6,0.3115,2.5,41.3488,109,359,0,40,0,-1.,30.,0,108,7,40,0,0,1."
        );
        let p = packets(&s, "waypt_survey^1");
        assert_eq!(p.len(), 1);
        assert_eq!(p[0], format!("P,waypt_survey^1,1,1,{s}"));
        let long = "x".repeat(5000);
        let p = packets(&long, "id");
        let body = 2000 - 52;
        assert_eq!(p.len(), 5000 / body + 1);
        let joined: String = p.iter().map(|x| x.splitn(5, ',').nth(4).unwrap()).collect();
        assert_eq!(joined, long);
    }
}
