//! SplitMix64: the small, seeded random number generator of `shared/bench/PROBLEMS.md`
//! §3, used by the benchmark generator and wherever the reference library calls
//! `rand()` (the Reflector's bounded priority queue, spec §3.6 and §14 item 23), so
//! that our builds are deterministic for a given seed.

/// The SplitMix64 generator (Steele, Lea and Flood), one 64-bit word of state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator starting from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A double in `[0, 1)`: the top 53 bits scaled by 2⁻⁵³.
    pub fn u01(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// An integer in `lo..=hi` (inclusive): `lo + floor(u01 · (hi − lo + 1))`.
    /// Returns `lo` when `hi < lo`.
    pub fn randint(&mut self, lo: i64, hi: i64) -> i64 {
        if hi < lo {
            return lo;
        }
        let span = (hi - lo + 1) as f64;
        lo + (self.u01() * span).floor() as i64
    }

    /// An index in `0..n` (0 when `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        ((self.u01() * n as f64).floor() as usize).min(n - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_first_output() {
        let mut r = SplitMix64::new(1);
        assert_eq!(r.next_u64(), 0x910A_2DEC_8902_5CC1);
    }

    #[test]
    fn randint_stays_in_range() {
        let mut r = SplitMix64::new(7);
        for _ in 0..1000 {
            let v = r.randint(3, 9);
            assert!((3..=9).contains(&v));
            assert!(r.u01() < 1.0);
            assert!(r.below(5) < 5);
        }
        assert_eq!(r.randint(4, 2), 4);
        assert_eq!(r.below(0), 0);
    }
}
