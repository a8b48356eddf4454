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
//! The helm encodes every function it builds, every iteration (≈6000 numbers for an
//! 840-piece function), so the pieces are written as bytes rather than through
//! `core::fmt`, and with as few instructions per number as we could make
//! (`fast_pieces`):
//! - a bound below `BOUND_TABLE_LEN` (every index of the usual domains) is one load
//!   from a table of the indices' texts and one store;
//! - a weight below 10⁴ (nearly all: utilities, slopes) is converted to its eight
//!   fixed-point digits at once, two digits per 16-bit lane of one 64-bit word
//!   (`eight_digits`), its leading and trailing zeros found by counting zero bits,
//!   and written as one 16-byte store, with no branch on its length (`WeightText`);
//! - a weight equal to the one at the same place of the previous piece (a run of flat
//!   pieces' intercepts, their zero slopes) is written again from the stores kept;
//! - the rest (a wider domain, a weight of 10⁴ and more, or past the fixed-point range)
//!   goes through a plainer path (`Text::piece`).
//!
//! Proptests check the text against the `core::fmt` encoder this module first had. The
//! formatting is hand-written rather than taken from a crate (`itoa`, `ryu`) because the
//! weight format is the reference's own (fixed 4 decimals with its rules for trailing
//! zeros), which no formatting crate writes.
//!
//! [`packets`] splits the string for posting: `P,<id>,<count>,<k>,<chunk>` with
//! `id = <bhvname>^<iter>` and a chunk size of `2000 − (len(id) + 50)` characters.

use super::{IvpFunction, PieceRef, MAX_DIMS};
use crate::geometry::{push_fixed, push_uint};
use std::fmt::Write;

/// `00`, `01`, … `99`: the two digits of every number below 100.
const PAIRS: [u8; 200] = {
    let mut t = [0u8; 200];
    let mut i = 0;
    while i < 100 {
        t[2 * i] = b'0' + (i / 10) as u8;
        t[2 * i + 1] = b'0' + (i % 10) as u8;
        i += 1;
    }
    t
};

/// The bounds [`BOUND_TEXT`] holds the text of: `0..BOUND_TABLE_LEN`.
const BOUND_TABLE_LEN: usize = 1024;

/// The text of every index below [`BOUND_TABLE_LEN`] followed by a comma, packed in a
/// `u64`: the text in the first bytes of its little-endian form, its length (2 to 5) in
/// the last byte. Writing a bound is then storing the eight bytes and advancing by the
/// length; the bytes past it are overwritten by what follows. (8 KiB, of which the
/// helm's usual domains, course:0:359:360 and a speed of up to 41 points, touch 3.)
static BOUND_TEXT: [u64; BOUND_TABLE_LEN] = {
    let mut t = [0u64; BOUND_TABLE_LEN];
    let mut i = 0;
    while i < BOUND_TABLE_LEN {
        // The digits, least significant first, then reversed into text order.
        let mut digits = [0u8; 4];
        let mut n = 0;
        let mut v = i;
        loop {
            digits[n] = b'0' + (v % 10) as u8;
            n += 1;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        let mut word = 0u64;
        let mut k = 0;
        while k < n {
            word |= (digits[n - 1 - k] as u64) << (8 * k);
            k += 1;
        }
        word |= (b',' as u64) << (8 * n);
        word |= ((n + 1) as u64) << 56;
        t[i] = word;
        i += 1;
    }
    t
};

/// The eight decimal digits of `n < 10⁸`, zero-padded, one per byte in text order (the
/// first byte of the little-endian form is the most significant digit), as values 0–9.
///
/// For a weight's fixed-point value `n = ⌊v·10⁴ + ½⌋` the first four are the whole part
/// and the last four the decimals. The word is split into two 32-bit lanes (`n / 10⁴`,
/// `n % 10⁴`), each lane into two 16-bit lanes (`/ 100`, `% 100`), each of those into two
/// bytes (`/ 10`, `% 10`): three multiply-shift-mask steps for all the digits at once.
/// The divisions are exact: `⌊x·10486 / 2²⁰⌋ = ⌊x / 100⌋` for every `x < 10⁴` and
/// `⌊x·103 / 2¹⁰⌋ = ⌊x / 10⌋` for every `x < 100` (checked for every value by
/// `eight_digits_divisions_are_exact`),
/// and no lane's product reaches the next lane's bits (`x·10486 < 2²⁷` in a 32-bit
/// lane, `x·103 < 2¹⁴` in a 16-bit one), nor do the bits shifted in from the next lane
/// reach the mask.
#[inline]
fn eight_digits(n: u64) -> u64 {
    let x = (n / 10_000) | ((n % 10_000) << 32);
    let hundreds = ((x * 10_486) >> 20) & 0x0000_007F_0000_007F;
    let y = hundreds | ((x - hundreds * 100) << 16);
    let tens = ((y * 103) >> 10) & 0x000F_000F_000F_000F;
    tens | ((y - tens * 10) << 8)
}

/// The four digits of `v < 10⁴`, zero-padded (`42` → `0042`).
#[inline]
fn four_digits(v: u32) -> [u8; 4] {
    let hi = (v / 100) as usize;
    let lo = (v % 100) as usize;
    [
        PAIRS[2 * hi],
        PAIRS[2 * hi + 1],
        PAIRS[2 * lo],
        PAIRS[2 * lo + 1],
    ]
}

/// The number of digits of `v < 10⁴` (1 for 0), as a sum of comparisons rather than
/// a loop whose exit the branch predictor would have to guess per number.
#[inline]
fn small_len(v: u32) -> usize {
    1 + usize::from(v >= 10) + usize::from(v >= 100) + usize::from(v >= 1000)
}

/// One piece's text on the fast path, written into `out` from `at` (with room for the
/// piece's longest form, [`Text::MAX_NUMBER`] per number): every bound below
/// [`BOUND_TABLE_LEN`] and every weight on the [`WeightText`] path. Returns the end of
/// the text, or `None` when a number is not on the fast path (the caller then writes
/// the piece again by [`Text::piece`]).
///
/// `last` holds, for each place of a piece (slopes, then the intercept), the weight
/// last written there by its bits, with its text: every entry is a weight and its text,
/// whatever the pieces, so a match writes the right text.
///
/// This is a function of a slice and a position rather than a method of [`Text`]: the
/// position then stays in a register (a `Text` whose buffer may be grown lives in
/// memory, and every byte stored through its buffer could, for the compiler, change its
/// length, so the length was stored and reloaded at each number — a chain of
/// store-to-load latencies; removing it took a sixth off the encoder's time, measured).
#[inline(always)]
fn fast_piece(
    out: &mut [u8],
    mut at: usize,
    p: &PieceRef<'_>,
    last: &mut [(u64, WeightText)],
) -> Option<usize> {
    for (lo, hi) in p.lo.iter().zip(p.hi) {
        for &v in [lo, hi] {
            let word = *BOUND_TEXT.get(v as usize)?;
            out[at..at + 8].copy_from_slice(&word.to_le_bytes());
            at += (word >> 56) as usize;
        }
    }
    // The slopes then the intercept, by index (an iterator chaining the intercept to
    // the slopes keeps it in memory and costs a state test per weight).
    let dim = p.slopes.len();
    for (j, last) in last.iter_mut().enumerate().take(dim + 1) {
        let w = if j < dim { p.slopes[j] } else { p.intercept };
        let bits = w.to_bits();
        // A new text is written from the value just made, not read back from `last`:
        // that read would be one wide load of the two narrower stores that filled
        // `last` a moment before, which the processor cannot forward from the stores,
        // so it waits for them to reach the cache (the encoder's hottest spot, measured).
        let text = if bits != last.0 {
            let t = WeightText::of(w)?;
            *last = (bits, t);
            t
        } else {
            last.1
        };
        at = text.put(out, at);
    }
    Some(at)
}

/// The most pieces [`fast_pieces`] writes in one call (the room made for them is this
/// many times a piece's longest text: a few kilobytes).
const PIECES_PER_RUN: usize = 64;

/// Pieces `range` of `f` on the fast path ([`fast_piece`]), written into `out` from
/// `at`, which has room for each one's longest text. Returns the end of the text and
/// the index of the first piece not written: `range.end`, or a piece off the fast path.
///
/// A function of its own (not inlined into [`encode`]) so that the loop has the
/// registers to itself: inlined, the pointers to the function's storage were spilled
/// to the stack and reloaded at every piece.
#[inline(never)]
fn fast_pieces(
    out: &mut [u8],
    mut at: usize,
    f: &IvpFunction,
    range: std::ops::Range<usize>,
    last: &mut [(u64, WeightText)],
) -> (usize, usize) {
    for i in range.clone() {
        match fast_piece(out, at, &f.piece(i), last) {
            Some(end) => at = end,
            None => return (at, i),
        }
    }
    (at, range.end)
}

/// The output text, written in place: a zero-filled buffer kept longer than the text
/// (`len` bytes so far), grown before each run of pieces to hold their longest form,
/// and cut to `len` at the end.
///
/// Writing in place rather than into a piece buffer on the stack that is then copied
/// out matters: the copy's wide loads span the narrow stores that wrote the digits just
/// before, which the processor cannot forward, so each one waits for the stores to
/// reach the cache (a sixth of the encoder's samples sat on those loads, measured).
/// Writing in place also lets a number be stored as a whole word and then cut to its
/// length, the bytes past `len` being overwritten by what follows.
///
/// Every number is written with the comma that follows it.
struct Text {
    buf: Vec<u8>,
    len: usize,
}

impl Text {
    /// The most one number needs past `len`, its comma and the bytes its word stores
    /// write past its end included: a bound is at most 10 digits and a comma (11), or
    /// one 8-byte store; a weight below 10⁴ one 16-byte store; a larger one on the
    /// fixed-point path a sign, at most 15 digits (`n ≤ 9·10¹⁸` over 10⁴), a point,
    /// then a 4-byte store and a comma (22).
    const MAX_NUMBER: usize = 24;

    /// A text with room for `capacity` bytes before its first growth.
    fn with_capacity(capacity: usize) -> Self {
        Text {
            buf: vec![0; capacity],
            len: 0,
        }
    }

    /// Makes room for `extra` more bytes (at least doubling, so that growth is rare).
    #[inline]
    fn room(&mut self, extra: usize) {
        if self.len + extra > self.buf.len() {
            let want = (self.len + extra).max(2 * self.buf.len());
            self.buf.resize(want, 0);
        }
    }

    /// The bytes written so far.
    fn into_bytes(mut self) -> Vec<u8> {
        self.buf.truncate(self.len);
        self.buf
    }

    #[inline]
    fn byte(&mut self, b: u8) {
        self.buf[self.len] = b;
        self.len += 1;
    }

    /// Stores the eight bytes of `word` (little-endian) at `len`, without advancing.
    #[inline]
    fn store8(&mut self, word: u64) {
        self.buf[self.len..self.len + 8].copy_from_slice(&word.to_le_bytes());
    }

    /// `bytes` as they are (the header, and a weight past the fixed-point range).
    fn bytes(&mut self, bytes: &[u8]) {
        self.room(bytes.len());
        self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
        self.len += bytes.len();
    }

    /// A bound and its comma.
    #[inline]
    fn bound(&mut self, v: u32) {
        if let Some(&word) = BOUND_TEXT.get(v as usize) {
            self.store8(word);
            self.len += (word >> 56) as usize;
        } else {
            self.uint(u64::from(v));
            self.byte(b',');
        }
    }

    /// The four digits of `v < 10⁴` without its leading zeros: shifted so that the first
    /// significant one leads, stored as four bytes, then `len` advanced by the digit
    /// count (see the type's doc).
    #[inline]
    fn small(&mut self, v: u32) {
        let n = small_len(v);
        let word = u32::from_be_bytes(four_digits(v)) << (8 * (4 - n));
        self.buf[self.len..self.len + 4].copy_from_slice(&word.to_be_bytes());
        self.len += n;
    }

    /// The decimal digits of `v` (the text of `v.to_string()`).
    #[inline]
    fn uint(&mut self, v: u64) {
        if v < 10_000 {
            // `v < 10⁴` fits a `u32`.
            self.small(v as u32);
        } else {
            self.uint_long(v);
        }
    }

    /// The decimal digits of `v ≥ 10⁴`: counted, then written from the last pair back.
    fn uint_long(&mut self, mut v: u64) {
        let mut n = 1;
        let mut rest = v / 10;
        while rest > 0 {
            n += 1;
            rest /= 10;
        }
        let mut at = self.len + n;
        while v >= 100 {
            let pair = (v % 100) as usize;
            v /= 100;
            at -= 2;
            self.buf[at] = PAIRS[2 * pair];
            self.buf[at + 1] = PAIRS[2 * pair + 1];
        }
        // One or two digits are left, ending at `at`.
        if v >= 10 {
            let pair = v as usize;
            at -= 2;
            self.buf[at] = PAIRS[2 * pair];
            self.buf[at + 1] = PAIRS[2 * pair + 1];
        } else {
            at -= 1;
            self.buf[at] = b'0' + v as u8;
        }
        debug_assert_eq!(at, self.len);
        self.len += n;
    }

    /// A weight the way `IvPFunctionToString` writes it (see the module doc), and its
    /// comma.
    #[inline(always)]
    fn weight(&mut self, w: f64) {
        match WeightText::of(w) {
            Some(text) => self.put(&text),
            None => self.weight_long(w),
        }
    }

    /// A weight's text from its stores (see [`WeightText`]).
    #[inline(always)]
    fn put(&mut self, text: &WeightText) {
        self.len = text.put(&mut self.buf, self.len);
    }

    /// A piece's text on any path (and each number's comma).
    fn piece(&mut self, p: &PieceRef<'_>) {
        for (&lo, &hi) in p.lo.iter().zip(p.hi) {
            self.bound(lo);
            self.bound(hi);
        }
        for &w in p.slopes {
            self.weight(w);
        }
        self.weight(p.intercept);
    }

    /// A weight whose fixed-point value is 10⁸ or more (or not a number), and its
    /// comma: the plainer path.
    fn weight_long(&mut self, w: f64) {
        let mut v = w;
        if v < 0.0 {
            self.byte(b'-');
            v = -v;
        }
        let x = v * 10_000.0 + 0.5;
        // Above 2⁵² every double is a whole number, so `x > 9·10¹⁸` is `⌊x⌋ > 9·10¹⁸`.
        if !x.is_finite() || x > 9.0e18 {
            // The room made for the piece stays free past this text.
            let text = v.to_string();
            let spare = self.buf.len() - self.len;
            self.room(text.len() + spare);
            self.bytes(text.as_bytes());
            self.byte(b',');
            return;
        }
        // `10⁸ ≤ x ≤ 9·10¹⁸ < 2⁶³`: the conversion is the truncation, in range.
        let n = x as i64 as u64;
        let int = n / 10_000;
        // `n % 10⁴ < 10⁴` fits a `u32`.
        let frac = (n % 10_000) as u32;
        self.uint(int);
        self.byte(b'.');
        // `n ≥ 10⁸` is not 0: the decimals lose their trailing zeros (all four for a
        // whole number, `25.`).
        let zeros = usize::from(frac % 10 == 0)
            + usize::from(frac % 100 == 0)
            + usize::from(frac % 1000 == 0)
            + usize::from(frac == 0);
        self.buf[self.len..self.len + 4].copy_from_slice(&four_digits(frac));
        self.len += 4 - zeros;
        self.byte(b',');
    }
}

/// A weight's text on the fast path (fixed-point value below 10⁸, or 0) with its comma:
/// at most 11 bytes (a sign, 4 digits, the point, 4 decimals, the comma), kept in the
/// first bytes of a `u128`'s little-endian form, to be written with one 16-byte store
/// and an advance.
///
/// The form is kept to write the same weight again: an IvP function's pieces often
/// repeat the previous piece's weight at the same place (the intercept of a run of
/// flat pieces, a speed slope), and a comparison of the bits replaces the conversion.
#[derive(Clone, Copy)]
struct WeightText {
    text: u128,
    len: usize,
}

impl WeightText {
    /// `0,` (a weight of exactly 0, of either sign).
    const ZERO: WeightText = WeightText {
        text: u128::from_le_bytes(*b"0,\0\0\0\0\0\0\0\0\0\0\0\0\0\0"),
        len: 2,
    };

    /// Writes the text into `out` at `at` (with room for [`Text::MAX_NUMBER`] bytes);
    /// returns its end.
    #[inline(always)]
    fn put(&self, out: &mut [u8], at: usize) -> usize {
        out[at..at + 16].copy_from_slice(&self.text.to_le_bytes());
        at + self.len
    }

    /// The text of `w`, or `None` when its fixed-point value is 10⁸ or more or it is
    /// not a number (the plainer path writes those): the whole part without its leading
    /// zeros (but at least one digit), the point, then the decimals without their
    /// trailing zeros, except that a non-zero weight that rounds to 0 keeps all four
    /// (`0.0000`).
    #[inline(always)]
    fn of(w: f64) -> Option<Self> {
        let negative = w < 0.0;
        let v = if negative { -w } else { w };
        if v == 0.0 {
            // Zero slopes are frequent (flat pieces); the test is well predicted.
            return Some(Self::ZERO);
        }
        // Fixed point with 4 decimals (⌊v·10⁴ + ½⌋). `x` is positive here, so
        // truncating it to an integer is its floor (`f64::floor` is a libm call on the
        // baseline x86-64 target).
        let x = v * 10_000.0 + 0.5;
        // `⌊x⌋ < 10⁸` (the whole part has at most 4 digits) is `x < 10⁸`; a NaN fails.
        if x.is_nan() || x >= 1.0e8 {
            return None;
        }
        // `0 < x < 10⁸`: the conversion is the truncation, in range (a conversion to
        // `i64` is one instruction, one to `u64` a few more).
        let n = x as i64 as u64;
        let digits = eight_digits(n);
        let text = digits | 0x3030_3030_3030_3030;
        // Leading zero digits of the whole part: its zero low bytes, at most 3 (the
        // marker bit in the fourth byte stops the count there).
        let lead = (digits | 1 << 24).trailing_zeros() as usize / 8;
        let whole_len = 4 - lead;
        // Trailing zero digits of the decimals: the zero high bytes of the upper half
        // (4 when the decimals are all zeros).
        let trail = ((digits >> 32) as u32).leading_zeros() as usize / 8;
        let decimals = if n == 0 { 4 } else { 4 - trail };
        // The digits past the kept ones are cleared, for the comma to take the place
        // of the first.
        let kept = (1u64 << (8 * decimals)) - 1;
        // The sign, the whole part and point, the decimals and comma, each part's bytes
        // above its text zero, so that they are joined by shifts and ORs.
        let sign = usize::from(negative);
        let whole = ((text & 0xFFFF_FFFF) >> (8 * lead)) | (u64::from(b'.') << (8 * whole_len));
        let rest = ((text >> 32) & kept) | (u64::from(b',') << (8 * decimals));
        Some(WeightText {
            text: (u128::from(negative) * u128::from(b'-'))
                | (u128::from(whole) << (8 * sign))
                | (u128::from(rest) << (8 * (sign + whole_len + 1))),
            len: sign + whole_len + 1 + decimals + 1,
        })
    }
}

/// Appends a weight the way `IvPFunctionToString` writes it.
#[cfg(test)]
fn push_weight(out: &mut Vec<u8>, w: f64) {
    let mut t = Text::with_capacity(0);
    t.room(Text::MAX_NUMBER);
    t.weight(w);
    let text = t.into_bytes();
    // Without the comma.
    out.extend_from_slice(&text[..text.len() - 1]);
}

/// The priority weight with up to 5 decimals, trailing zeros (and point) dropped.
///
/// The 5 decimals are `geometry::push_fixed`'s, the text of `format!("{pwt:.5}")`
/// without the general float formatter's cost (checked against it by
/// `pwt_matches_fmt`).
fn push_pwt(out: &mut String, pwt: f64) {
    let start = out.len();
    push_fixed(out, pwt, 5);
    let text = &out[start..];
    if text.contains('.') {
        let keep = text.trim_end_matches('0').trim_end_matches('.').len();
        out.truncate(start + keep);
    }
}

/// The whole-function string with context `ctx` (the helm uses `<iter>:<bhvname>`).
pub fn encode(f: &IvpFunction, ctx: &str) -> String {
    let d = f.domain();
    let dim = d.len();
    let n = f.len();
    // The header, then room for the pieces: each bound's digits and comma, and about
    // ten bytes per weight (a few digits, the point, four decimals, the comma). An
    // under-estimate only costs a reallocation.
    let bounds_len: usize = d
        .dims()
        .iter()
        .map(|x| 2 * (small_len(x.max_index().min(9_999)) + 1))
        .sum();
    let capacity = 64 + ctx.len() + n * (bounds_len + (dim + 1) * 10);
    let mut s = String::with_capacity(64 + ctx.len());
    // `H,<ctxlen>,<ctx>,<dim>,<pieces>,1,<pwt>,D,<domain>,G,<gel>,F,`, with
    // `core::fmt` only for the domain's bounds (the shortest text of a double).
    s.push_str("H,");
    push_uint(&mut s, ctx.len() as u64);
    s.push(',');
    s.push_str(ctx);
    s.push(',');
    push_uint(&mut s, dim as u64);
    s.push(',');
    push_uint(&mut s, n as u64);
    s.push_str(",1,");
    push_pwt(&mut s, f.pwt());
    s.push_str(",D,");
    for (i, x) in d.dims().iter().enumerate() {
        if i > 0 {
            s.push(':');
        }
        s.push_str(x.name());
        let _ = write!(s, ";{};{};", x.low(), x.high());
        push_uint(&mut s, u64::from(x.points()));
    }
    s.push_str(",G,");
    for x in d.dims() {
        push_uint(&mut s, u64::from(x.max_index()));
        s.push(',');
    }
    s.push_str("F,");
    // The pieces (nearly all of the text) are written as bytes; see `Text`.
    let mut t = Text::with_capacity(capacity);
    t.bytes(s.as_bytes());
    // The longest a piece is on the fixed-point path (a weight past it grows the
    // text itself).
    let piece_max = (3 * dim + 1) * Text::MAX_NUMBER;
    let mut last = [(0.0f64.to_bits(), WeightText::ZERO); MAX_DIMS + 1];
    // Runs of pieces on the fast path, with room made once per run; a piece off it is
    // written by the plainer path and the next run starts after it.
    let mut i = 0;
    while i < n {
        let end = (i + PIECES_PER_RUN).min(n);
        t.room((end - i) * piece_max);
        let (at, done) = fast_pieces(&mut t.buf, t.len, f, i..end, &mut last);
        t.len = at;
        i = done;
        if i < end {
            t.piece(&f.piece(i));
            i += 1;
        }
    }
    let mut b = t.into_bytes();
    // Every weight was followed by a comma; the text ends without one.
    if n > 0 {
        b.pop();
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
        // `P,<id>,<count>,<k>,<chunk>`, assembled in one buffer of the exact size.
        let mut p = String::with_capacity(id.len() + chunk.len() + 2 * 20 + 4);
        p.push_str("P,");
        p.push_str(id);
        p.push(',');
        push_uint(&mut p, count as u64);
        p.push(',');
        push_uint(&mut p, (k + 1) as u64);
        p.push(',');
        p.push_str(chunk);
        out.push(p);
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
        push_pwt_fmt(&mut s, f.pwt());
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

    /// `push_pwt` as first written (`format!` then trimmed), kept to check the other
    /// against.
    fn push_pwt_fmt(out: &mut String, pwt: f64) {
        let s = format!("{pwt:.5}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.')
        } else {
            &s
        };
        out.push_str(s);
    }

    /// `packets` as first written (`format!` per packet), kept to check the
    /// assembled one against.
    fn packets_fmt(whole: &str, id: &str) -> Vec<String> {
        let body = 2000usize.saturating_sub(id.len() + 50).max(1);
        let count = whole.len() / body + 1;
        (0..count)
            .map(|k| {
                let lo = (k * body).min(whole.len());
                let hi = ((k + 1) * body).min(whole.len());
                format!("P,{id},{count},{},{}", k + 1, &whole[lo..hi])
            })
            .collect()
    }

    use proptest::prelude::*;

    /// Weights of every kind the writer has a path or an edge for.
    fn any_weight() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1.0e4..1.0e4f64,
            -1.0..1.0f64,
            -1.0e15..1.0e15f64,
            // Whole numbers (the fraction is all zeros: `25.`).
            (-100_000i32..100_000).prop_map(f64::from),
            // Tiny: below, at and above the rounding to `0.0000` / `0.0001`.
            (-100i32..100).prop_map(|k| f64::from(k) * 0.00001),
            // Four decimals and fewer (trailing zeros dropped), and just below a whole
            // number or a power of ten (rounding carries into the whole part: 9.99996
            // is `10.`, 9999.99995 is `10000.`).
            (-10_000_000i64..10_000_000).prop_map(|k| k as f64 * 0.0001),
            (0u32..7, -3i32..3, any::<bool>()).prop_map(|(e, d, neg)| {
                let v = 10f64.powi(e as i32) + f64::from(d) * 0.00001 + 0.000004;
                if neg {
                    -v
                } else {
                    v
                }
            }),
            // The edges of the fixed-point path and past it, signed zeros, subnormal,
            // NaN and the infinities.
            prop_oneof![
                Just(1.0e19),
                Just(9.0e18 / 1.0e4),
                Just(9.2e18),
                Just(9.0e14),
                Just(-9.0e14 - 1.0),
                Just(-0.0),
                Just(0.0),
                Just(f64::MIN_POSITIVE),
                Just(-5.0e-324),
                Just(f64::MAX),
                Just(f64::MIN),
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY),
                Just(0.00005),
                Just(0.000049999),
                Just(0.99995),
                Just(9999.99995),
            ],
            proptest::num::f64::NORMAL,
            proptest::num::f64::ANY,
        ]
    }

    proptest! {
        /// The byte writer gives exactly the text of the `core::fmt` one, on weights of
        /// every magnitude (including ones that round to 0, whole numbers, ones that
        /// round up to the next whole number, values too large for the fixed-point
        /// path and non-finite ones) and bounds of every length, in one to three
        /// dimensions.
        #[test]
        fn byte_writer_matches_fmt(
            dim in 1usize..4,
            ws in proptest::collection::vec(any_weight(), 0..80),
            raw_bounds in proptest::collection::vec(any::<u32>(), 0..480),
            wide in any::<bool>(),
            pwt in 0.0..500.0f64,
        ) {
            // A wide domain takes bounds of up to ten digits, a narrow one the helm's
            // usual up-to-four-digit indices.
            let points: u32 = if wide { u32::MAX } else { 10_000 };
            let spec = ["course:0:359:", "speed:0:4:", "depth:0:100:"][..dim]
                .iter()
                .map(|s| format!("{s}{points}"))
                .collect::<Vec<_>>()
                .join(" ");
            let d: Domain = spec.parse().unwrap();
            let n = (ws.len() / (dim + 1)).min(raw_bounds.len() / (2 * dim));
            let pieces: Vec<Piece> = (0..n)
                .map(|k| {
                    let b = &raw_bounds[k * 2 * dim..(k + 1) * 2 * dim];
                    // Bounds below `points`, of every digit count.
                    let shrink = |v: u32| (v >> (v % 32)) % points;
                    let lo: Vec<u32> = b[..dim].iter().map(|&v| shrink(v)).collect();
                    let hi: Vec<u32> = b[dim..]
                        .iter()
                        .zip(&lo)
                        .map(|(&v, &l)| shrink(v).max(l))
                        .collect();
                    let w = &ws[k * (dim + 1)..(k + 1) * (dim + 1)];
                    Piece { lo, hi, slopes: w[..dim].to_vec(), intercept: w[dim] }
                })
                .collect();
            let mut f = IvpFunction::new(d, pieces).unwrap();
            f.set_pwt(pwt);
            prop_assert_eq!(encode(&f, "7:avd_c1"), encode_fmt(&f, "7:avd_c1"));
        }

        /// One weight at a time, from the same strategy: the writer's text is the
        /// `core::fmt` one's.
        #[test]
        fn each_weight_matches_fmt(w in any_weight()) {
            let d: Domain = "x:0:1:2".parse().unwrap();
            let f = IvpFunction::new(
                d,
                [Piece { lo: vec![0], hi: vec![1], slopes: vec![w], intercept: -w }],
            )
            .unwrap();
            prop_assert_eq!(encode(&f, "1:b"), encode_fmt(&f, "1:b"));
        }

        /// The priority weight's text is the `format!` one's, on weights of every
        /// magnitude and kind (whole, ending in zeros, rounding up at the fifth decimal,
        /// huge, tiny, negative, not finite).
        #[test]
        fn pwt_matches_fmt(
            pwt in prop_oneof![
                0.0..500.0f64,
                (0u32..100_000).prop_map(|k| f64::from(k) * 0.001),
                (0u32..1000).prop_map(|k| f64::from(k) + 0.999995),
                (0u32..1000).prop_map(f64::from),
                any_weight(),
            ]
        ) {
            let mut a = String::from("x");
            let mut b = String::from("x");
            push_pwt(&mut a, pwt);
            push_pwt_fmt(&mut b, pwt);
            prop_assert_eq!(a, b);
        }

        /// The packets are the `format!` ones, for strings of every length around the
        /// chunk size and ids of several lengths.
        #[test]
        fn packets_match_fmt(len in 0usize..9000, idlen in 0usize..40, iter in 0u64..100_000) {
            let whole: String = (0..len).map(|k| char::from(b'0' + (k % 43) as u8)).collect();
            let id = format!("{}^{iter}", "b".repeat(idlen));
            prop_assert_eq!(packets(&whole, &id), packets_fmt(&whole, &id));
        }
    }

    /// The multiply-shift divisions of [`eight_digits`] are exact on their ranges, and
    /// its digits are those of `n` on values of every length.
    #[test]
    fn eight_digits_divisions_are_exact() {
        for x in 0u64..10_000 {
            assert_eq!((x * 10_486) >> 20, x / 100, "{x}");
        }
        for x in 0u64..100 {
            assert_eq!((x * 103) >> 10, x / 10, "{x}");
        }
        let mut rng = 0x9E37_79B9_7F4A_7C15u64;
        let mut values: Vec<u64> = (0..8)
            .flat_map(|e| [10u64.pow(e), 10u64.pow(e) - 1])
            .collect();
        values.extend([0, 99_999_999, 12_345_678, 10_000_001]);
        for _ in 0..100_000 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            values.push(rng % 100_000_000);
        }
        for n in values {
            let text: Vec<u8> = eight_digits(n)
                .to_le_bytes()
                .iter()
                .map(|d| b'0' + d)
                .collect();
            assert_eq!(String::from_utf8(text).unwrap(), format!("{n:08}"));
        }
    }

    /// The bound table holds every index's text and comma.
    #[test]
    fn bound_table_holds_each_index() {
        for (i, &word) in BOUND_TEXT.iter().enumerate() {
            let len = (word >> 56) as usize;
            assert_eq!(&word.to_le_bytes()[..len], format!("{i},").as_bytes());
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
