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
//! [`packets`] splits the string for posting: `P,<id>,<count>,<k>,<chunk>` with
//! `id = <bhvname>^<iter>` and a chunk size of `2000 − (len(id) + 50)` characters.

use super::IvpFunction;
use std::fmt::Write;

/// Appends a weight the way `IvPFunctionToString` writes it.
fn push_weight(out: &mut String, w: f64) {
    let mut v = w;
    if v < 0.0 {
        out.push('-');
        v = -v;
    }
    if v == 0.0 {
        out.push('0');
        return;
    }
    // Fixed point with 4 decimals; the digits are then written without the trailing
    // zeros of the fraction, keeping the point when the fraction is all zeros.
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
        // A non-zero weight that rounds to 0: all four decimals are written.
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
    let mut s = String::with_capacity(64 + f.len() * (dim * 8 + (dim + 1) * 8));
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
            push_weight(&mut s, *w);
            if i + 1 < n || j < dim {
                s.push(',');
            }
        }
    }
    s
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

    #[test]
    fn weights_print_like_the_reference() {
        let w = |v: f64| {
            let mut s = String::new();
            push_weight(&mut s, v);
            s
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
