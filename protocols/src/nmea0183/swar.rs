//! Byte scans eight bytes at a time in a `u64` ("SIMD within a register"),
//! for the framer's line-end search and the sentence check (platforms spec §3).
//!
//! Safe, portable code: each 8-byte block is read with `u64::from_le_bytes`,
//! so byte 0 of the block is the lowest byte of the word. The test for "some
//! byte equals `b`" is the classic `(y - 0x01…01) & !y & 0x80…80` on
//! `y = x ^ b·0x01…01`; its lowest set bit is exact (a false positive can only
//! sit above a true match), which is all a "first match" search needs.

const LO: u64 = 0x0101_0101_0101_0101;
const HI: u64 = 0x8080_8080_8080_8080;

/// The high bit of every byte of `x` equal to `b` (exact up to the first match).
#[inline(always)]
fn eq(x: u64, b: u8) -> u64 {
    let y = x ^ (LO * u64::from(b));
    y.wrapping_sub(LO) & !y & HI
}

#[inline(always)]
fn word(block: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(block);
    u64::from_le_bytes(a)
}

/// Index of the first byte of `h` equal to any of `needles`.
#[inline(always)]
pub(crate) fn find_any<const N: usize>(h: &[u8], needles: [u8; N]) -> Option<usize> {
    let mut i = 0;
    for block in h.chunks_exact(8) {
        let x = word(block);
        let mut m = 0;
        for n in needles {
            m |= eq(x, n);
        }
        if m != 0 {
            return Some(i + (m.trailing_zeros() / 8) as usize);
        }
        i += 8;
    }
    h[i..]
        .iter()
        .position(|b| needles.contains(b))
        .map(|j| i + j)
}

/// Index of the first `b` in `h`. Most fields are shorter than eight bytes,
/// so the first word is tested on its own before the general search.
#[inline(always)]
pub(crate) fn find_byte(h: &[u8], b: u8) -> Option<usize> {
    if h.len() >= 8 {
        let m = eq(word(&h[..8]), b);
        if m != 0 {
            return Some((m.trailing_zeros() / 8) as usize);
        }
        return find_any(&h[8..], [b]).map(|j| j + 8);
    }
    h.iter().position(|&x| x == b)
}

/// Whether some byte of `x` is below `n` (exact as a yes/no for `n <= 128`).
#[inline(always)]
fn any_below(x: u64, n: u8) -> bool {
    x.wrapping_sub(LO * u64::from(n)) & !x & HI != 0
}

/// Index of the first line end or start byte (`\r \n $ !`) in `h`. A word
/// with no byte below `$ + 1` (NMEA text is almost all above it) is passed
/// with one test; only a word that has one is searched exactly.
#[inline]
pub(crate) fn find_line_end(h: &[u8]) -> Option<usize> {
    let mut i = 0;
    for block in h.chunks_exact(8) {
        let x = word(block);
        if any_below(x, b'$' + 1) {
            let m = eq(x, b'$') | eq(x, b'!') | eq(x, b'\r') | eq(x, b'\n');
            if m != 0 {
                return Some(i + (m.trailing_zeros() / 8) as usize);
            }
        }
        i += 8;
    }
    h[i..]
        .iter()
        .position(|&b| matches!(b, b'$' | b'!' | b'\r' | b'\n'))
        .map(|j| i + j)
}

/// XOR of all bytes of `p`, and whether every byte may stand before `*` in
/// a sentence: printable ASCII (0x20–0x7E) other than `*`, `$` and `!`.
///
/// The fast pass flags any word with a byte below `+` (0x2B, which covers
/// `! $ *` and control bytes) or above `~`; sentences almost never have one,
/// and a flagged payload is checked again byte by byte.
#[inline]
pub(crate) fn checksum_and_check(p: &[u8]) -> (u8, bool) {
    let mut sum = 0u64;
    let mut flag = false;
    let blocks = p.chunks_exact(8);
    let tail = blocks.remainder();
    for block in blocks {
        let x = word(block);
        sum ^= x;
        flag |= any_below(x, b'+') | ((x.wrapping_add(LO) | x) & HI != 0);
    }
    if !tail.is_empty() {
        if p.len() >= 8 {
            // The last eight bytes as one word: checking bytes twice is
            // harmless, and only the tail's bytes (its high end) enter the sum.
            let x = word(&p[p.len() - 8..]);
            sum ^= x >> (8 * (8 - tail.len()));
            flag |= any_below(x, b'+') | ((x.wrapping_add(LO) | x) & HI != 0);
        } else {
            for &b in tail {
                sum ^= u64::from(b);
                flag |= !(b'+'..=b'~').contains(&b);
            }
        }
    }
    let s = sum.to_le_bytes().iter().fold(0u8, |a, &b| a ^ b);
    if flag {
        return checksum_and_check_exact(p);
    }
    (s, true)
}

#[cold]
fn checksum_and_check_exact(p: &[u8]) -> (u8, bool) {
    let s = p.iter().fold(0u8, |a, &b| a ^ b);
    let ok = p
        .iter()
        .all(|&b| (0x20..=0x7e).contains(&b) && b != b'*' && b != b'$' && b != b'!');
    (s, ok)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn clean(b: u8) -> bool {
        (0x20..=0x7e).contains(&b) && b != b'*' && b != b'$' && b != b'!'
    }

    proptest! {
        #[test]
        fn find_matches_position(h in proptest::collection::vec(any::<u8>(), 0..80)) {
            let needles = [b'$', b'!', b'\r', b'\n'];
            prop_assert_eq!(find_any(&h, needles), h.iter().position(|b| needles.contains(b)));
            prop_assert_eq!(find_line_end(&h), h.iter().position(|b| needles.contains(b)));
            prop_assert_eq!(find_byte(&h, b','), h.iter().position(|&b| b == b','));
            prop_assert_eq!(find_any(&h, [b',']), h.iter().position(|&b| b == b','));
        }

        #[test]
        fn check_matches_bytewise(h in proptest::collection::vec(prop_oneof![any::<u8>(), 0x20u8..0x7f], 0..80)) {
            let want = (h.iter().fold(0u8, |a, &b| a ^ b), h.iter().all(|&b| clean(b)));
            prop_assert_eq!(checksum_and_check(&h), want);
        }
    }

    #[test]
    fn every_single_bad_byte_is_seen() {
        for len in 1..=24 {
            for pos in 0..len {
                for b in 0..=255u8 {
                    let mut h: Vec<u8> = (0..len).map(|i| b'0' + (i % 10) as u8).collect();
                    h[pos] = b;
                    let want = (h.iter().fold(0u8, |a, &x| a ^ x), clean(b));
                    assert_eq!(
                        checksum_and_check(&h),
                        want,
                        "byte {b:#x} at {pos} of {len}"
                    );
                }
            }
        }
    }
}
