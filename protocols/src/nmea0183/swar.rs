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

/// XOR of all bytes of `p`, and whether every byte may stand before `*` in
/// a sentence: printable ASCII (0x20–0x7E) other than `*`, `$` and `!`.
#[inline]
pub(crate) fn checksum_and_check(p: &[u8]) -> (u8, bool) {
    let mut sum = 0u64;
    let mut bad = 0u64;
    let blocks = p.chunks_exact(8);
    let tail = blocks.remainder();
    for block in blocks {
        let x = word(block);
        sum ^= x;
        // Any byte >= 0x80, any byte < 0x20 (exact as a yes/no for bytes
        // below 0x80), DEL, and the three reserved bytes.
        bad |= x & HI;
        bad |= x.wrapping_sub(LO * 0x20) & !x & HI;
        bad |= eq(x, 0x7f) | eq(x, b'*') | eq(x, b'$') | eq(x, b'!');
    }
    let mut s = sum.to_le_bytes().iter().fold(0u8, |a, &b| a ^ b);
    let mut ok = bad == 0;
    for &b in tail {
        s ^= b;
        ok &= (0x20..=0x7e).contains(&b) && b != b'*' && b != b'$' && b != b'!';
    }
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
        for pos in 0..20 {
            for b in 0..=255u8 {
                let mut h = vec![b'A'; 20];
                h[pos] = b;
                assert_eq!(checksum_and_check(&h).1, clean(b), "byte {b:#x} at {pos}");
            }
        }
    }
}
