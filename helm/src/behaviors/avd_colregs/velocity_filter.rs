//! `velocity_filter` of BHV_AvdColregsV22 (spec §8.7.1, §8.7.8 item 5; MOOS-IvP
//! `VelocityFilter`): shrinks the collision and all-clear distances when both vessels
//! are slow, so slow encounters may pass closer.
//!
//! Configured as `min_spd=<a>,max_spd=<b>,pct=<p>` (all three, `0 ≤ a ≤ b`,
//! `0 ≤ p ≤ 100`). With `s` the larger of the two speeds the factor is `p/100` at
//! `s ≤ a`, `1` at `s ≥ b` and linear between. **Deliberate fix** (helm/QUIRKS.md): the
//! reference returns 100 at `s ≥ b` and the raw `p` at `s ≤ a` (percentages where a
//! fraction is expected), which multiplies the distances by up to 100.

use crate::behaviors::parse_num;

/// A configured velocity filter and the latest speeds fed to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityFilter {
    min_spd: f64,
    max_spd: f64,
    pct: f64,
    os_spd: f64,
    cn_spd: f64,
}

impl VelocityFilter {
    /// Parses `min_spd=a,max_spd=b,pct=p`; `None` unless all three are given and
    /// consistent.
    pub fn parse(s: &str) -> Option<VelocityFilter> {
        let (mut lo, mut hi, mut pct) = (None, None, None);
        for part in s.split(',') {
            let (k, v) = part.split_once('=')?;
            let v = parse_num(v)?;
            match k.trim().to_ascii_lowercase().as_str() {
                "min_spd" => lo = Some(v),
                "max_spd" => hi = Some(v),
                "pct" => pct = Some(v),
                _ => return None,
            }
        }
        let (lo, hi, pct) = (lo?, hi?, pct?);
        (lo >= 0.0 && lo <= hi && (0.0..=100.0).contains(&pct)).then_some(VelocityFilter {
            min_spd: lo,
            max_spd: hi,
            pct,
            os_spd: 0.0,
            cn_spd: 0.0,
        })
    }

    /// Feeds this iteration's speeds.
    pub fn set_speeds(&mut self, os: f64, cn: f64) {
        self.os_spd = os;
        self.cn_spd = cn;
    }

    /// The factor applied to the min/max utility distances.
    pub fn factor(&self) -> f64 {
        let s = self.os_spd.max(self.cn_spd);
        if s >= self.max_spd {
            return 1.0;
        }
        if s <= self.min_spd {
            return self.pct / 100.0;
        }
        let frac = (s - self.min_spd) / (self.max_spd - self.min_spd);
        (self.pct + frac * (100.0 - self.pct)) / 100.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_factor() {
        assert!(VelocityFilter::parse("min_spd=1,max_spd=2").is_none());
        assert!(VelocityFilter::parse("min_spd=3,max_spd=2,pct=50").is_none());
        assert!(VelocityFilter::parse("min_spd=1,max_spd=2,pct=150").is_none());
        assert!(VelocityFilter::parse("min_spd=1,max_spd=2,pct=50,x=1").is_none());
        let mut f = VelocityFilter::parse("min_spd=0.5, max_spd=1.5, pct=50").unwrap();
        f.set_speeds(0.2, 0.4);
        assert_eq!(f.factor(), 0.5);
        f.set_speeds(1.0, 0.4);
        assert!((f.factor() - 0.75).abs() < 1e-12);
        f.set_speeds(0.1, 2.0);
        assert_eq!(f.factor(), 1.0);
    }
}
