//! ZAIC_PEAK: a one-dimensional utility with one or more peaks (spec §3.1,
//! `shared/bench/PROBLEMS.md` §5.2–5.3).
//!
//! Each component has a `summit`, a flat-ish `peakwidth` either side of it (falling by
//! `summitdelta`), then a `basewidth` ramp down to `minutil`. Components combine by max
//! or by sum; with `value_wrap` the domain is a circle (course). The sampled values are
//! fitted with the greedy rule of [`fit_pieces`](super::fit_pieces), tolerance 0.001.
//! BHV_Waypoint, BHV_Loiter and most marine behaviours build their speed and course
//! preferences with this ZAIC.

use super::fit::{fit_pieces_into, Segment, FIT_TOLERANCE};
use super::flat::FlatPieces;
use super::{finite, one_var, BuildError};
use crate::ivp::{Domain, IvpFunction, Piece};

/// One peak's parameters (native units for the widths, utility units for the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakComponent {
    /// The preferred value.
    pub summit: f64,
    /// Half-width of the peak, ≥ 0.
    pub peakwidth: f64,
    /// Width of the ramp outside the peak, ≥ 0.
    pub basewidth: f64,
    /// Utility drop across the peak, in `[0, maxutil − minutil]`.
    pub summitdelta: f64,
    /// Utility outside the base.
    pub minutil: f64,
    /// Utility at the summit.
    pub maxutil: f64,
}

impl Default for PeakComponent {
    fn default() -> Self {
        PeakComponent {
            summit: 0.0,
            peakwidth: 0.0,
            basewidth: 0.0,
            summitdelta: 0.0,
            minutil: 0.0,
            maxutil: 100.0,
        }
    }
}

/// The ZAIC_PEAK builder over one variable of a domain.
#[derive(Debug, Clone)]
pub struct ZaicPeak {
    domain: Domain,
    low: f64,
    high: f64,
    delta: f64,
    points: u32,
    components: Vec<PeakComponent>,
    value_wrap: bool,
    summit_insist: bool,
    warnings: Vec<String>,
}

impl ZaicPeak {
    /// A builder for variable `var` of `domain`, with one default component (summit 0,
    /// widths 0, utilities 0..100), no value wrap and summit insistence on.
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        let domain = one_var(domain, var)?;
        let d = domain.dim(0);
        let (low, high, delta, points) = (d.low(), d.high(), d.delta(), d.points());
        Ok(ZaicPeak {
            domain,
            low,
            high,
            delta,
            points,
            components: vec![PeakComponent::default()],
            value_wrap: false,
            summit_insist: true,
            warnings: Vec::new(),
        })
    }

    /// Adds a default component and returns its index.
    pub fn add_component(&mut self) -> usize {
        self.components.push(PeakComponent::default());
        self.components.len() - 1
    }

    /// The components.
    pub fn components(&self) -> &[PeakComponent] {
        &self.components
    }

    /// Sets all parameters of component `index`, as the reference's `setParams`:
    /// negative widths become 0, `summitdelta` is clipped to `[0, maxutil − minutil]`,
    /// and `minutil ≥ maxutil` is an error.
    #[allow(clippy::too_many_arguments)]
    pub fn set_params(
        &mut self,
        summit: f64,
        peakwidth: f64,
        basewidth: f64,
        summitdelta: f64,
        minutil: f64,
        maxutil: f64,
        index: usize,
    ) -> Result<(), BuildError> {
        let count = self.components.len();
        if index >= count {
            return Err(BuildError::NoSuchComponent { index, count });
        }
        let summit = finite("summit", summit)?;
        let peakwidth = finite("peakwidth", peakwidth)?;
        let basewidth = finite("basewidth", basewidth)?;
        let summitdelta = finite("summitdelta", summitdelta)?;
        for (name, v) in [
            ("peakwidth", peakwidth),
            ("basewidth", basewidth),
            ("summitdelta", summitdelta),
        ] {
            if v < 0.0 {
                self.warnings
                    .push(format!("component {index}: {name} {v} < 0 taken as 0"));
            }
        }
        let (peakwidth, basewidth) = (peakwidth.max(0.0), basewidth.max(0.0));
        let minutil = finite("minutil", minutil)?;
        let maxutil = finite("maxutil", maxutil)?;
        if minutil >= maxutil {
            return Err(BuildError::BadUtilityRange { minutil, maxutil });
        }
        let c = self
            .components
            .get_mut(index)
            .ok_or(BuildError::NoSuchComponent { index, count })?;
        *c = PeakComponent {
            summit,
            peakwidth,
            basewidth,
            summitdelta: summitdelta.max(0.0).min(maxutil - minutil),
            minutil,
            maxutil,
        };
        Ok(())
    }

    /// Notes about clamped parameters (negative widths or deltas).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Treats the domain as a circle (for course), off by default.
    pub fn set_value_wrap(&mut self, on: bool) {
        self.value_wrap = on;
    }

    /// Whether a component that touches no grid point gets one point at `maxutil`
    /// (on by default).
    pub fn set_summit_insist(&mut self, on: bool) {
        self.summit_insist = on;
    }

    /// Component `sx`'s utility at index `ix` (`minutil` outside the domain).
    pub fn eval_component(&self, sx: usize, ix: u32) -> f64 {
        let c = match self.components.get(sx) {
            Some(c) => c,
            None => return 0.0,
        };
        if ix >= self.points {
            return c.minutil;
        }
        let v = f64::from(ix) * self.delta + self.low;
        self.eval_prepared(&Prepared::new(c), v)
    }

    /// The combined utility at index `ix`: the max over components (`max = true`) or
    /// their sum.
    pub fn eval_point(&self, ix: u32, max: bool) -> f64 {
        let mut best = 0.0;
        let mut total = 0.0;
        for sx in 0..self.components.len() {
            let v = self.eval_component(sx, ix);
            if sx == 0 || v > best {
                best = v;
            }
            total += v;
        }
        if max {
            best
        } else {
            total
        }
    }

    /// The sampled values the pieces are fitted to: [`eval_point`](Self::eval_point)
    /// at every index, then summit insistence.
    pub fn values(&self, max: bool) -> Vec<f64> {
        let mut vals = Vec::new();
        self.values_into(max, &mut vals);
        vals
    }

    /// [`values`](Self::values) into `vals` (cleared first), reusing its storage.
    /// Up to `FAST_COMPONENTS` (4) components, the per-component constants are
    /// prepared once instead of at every index; the arithmetic per index is the same,
    /// so are the values.
    pub fn values_into(&self, max: bool, vals: &mut Vec<f64>) {
        vals.clear();
        let n = self.components.len();
        if n == 0 || n > FAST_COMPONENTS {
            vals.extend((0..self.points).map(|i| self.eval_point(i, max)));
        } else {
            let mut pre = [Prepared::default(); FAST_COMPONENTS];
            for (p, c) in pre.iter_mut().zip(&self.components) {
                *p = Prepared::new(c);
            }
            let pre = &pre[..n];
            for ix in 0..self.points {
                let v = f64::from(ix) * self.delta + self.low;
                let mut best = 0.0;
                let mut total = 0.0;
                for (sx, p) in pre.iter().enumerate() {
                    let u = self.eval_prepared(p, v);
                    if sx == 0 || u > best {
                        best = u;
                    }
                    total += u;
                }
                vals.push(if max { best } else { total });
            }
        }
        if self.summit_insist {
            for c in &self.components {
                self.insist_summit(c, vals);
            }
        }
    }

    /// A component's utility at native value `v` (an in-domain index's value), from its
    /// prepared constants: what [`eval_component`](Self::eval_component) computes.
    #[inline]
    fn eval_prepared(&self, p: &Prepared, v: f64) -> f64 {
        let c = &p.c;
        let dist = self.summit_distance(c.summit, v);
        let val = if dist <= c.peakwidth {
            if p.sd <= 0.0 {
                c.maxutil
            } else {
                c.maxutil - p.peak_slope * dist
            }
        } else if dist <= p.outer {
            p.edge - p.base_slope * (dist - c.peakwidth)
        } else {
            c.minutil
        };
        val.min(c.maxutil)
    }

    /// How far `v` is from `summit`: plain, or the shorter way round with value wrap
    /// (the wrap distance counts the step from `high` back to `low`).
    #[inline]
    fn summit_distance(&self, summit: f64, v: f64) -> f64 {
        if !self.value_wrap {
            return (summit - v).abs();
        }
        let (direct, around) = if summit > v {
            (
                summit - v,
                (v - self.low) + (self.high - summit) + self.delta,
            )
        } else {
            (
                v - summit,
                (self.high - v) + (summit - self.low) + self.delta,
            )
        };
        if around < direct {
            around
        } else {
            direct
        }
    }

    fn insist_summit(&self, c: &PeakComponent, vals: &mut [f64]) {
        if vals.iter().any(|&v| v != c.minutil) {
            return;
        }
        let ix = if c.summit < self.low {
            0
        } else if c.summit > self.high {
            vals.len().saturating_sub(1)
        } else {
            let mut best = (0usize, f64::INFINITY);
            for i in 0..vals.len() {
                let d = (i as f64 * self.delta + self.low - c.summit).abs();
                if i == 0 || d < best.1 {
                    best = (i, d);
                }
            }
            best.0
        };
        if let Some(v) = vals.get_mut(ix) {
            *v = c.maxutil;
        }
    }

    /// The fitted pieces as 1-D segments, appended to `out` (the allocation-light path
    /// used by the benchmark generator).
    pub fn extract_segments(&self, max: bool, out: &mut Vec<Segment>) -> Result<(), BuildError> {
        self.extract_segments_with(max, &mut Vec::new(), out)
    }

    /// [`extract_segments`](Self::extract_segments) with a caller's buffer for the
    /// sampled values.
    pub fn extract_segments_with(
        &self,
        max: bool,
        vals: &mut Vec<f64>,
        out: &mut Vec<Segment>,
    ) -> Result<(), BuildError> {
        if self.points < 2 {
            return Err(BuildError::BadDomain {
                domain: self.domain.to_string(),
                why: "ZAIC_PEAK needs at least two points (the reference yields no pieces)",
            });
        }
        self.values_into(max, vals);
        fit_pieces_into(vals, FIT_TOLERANCE, out);
        Ok(())
    }

    /// The builder's one-variable domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The pieces [`extract`](Self::extract) would give, as flat pieces written into
    /// `out` (cleared first), without making a function: for a caller that couples
    /// them straight away. `vals` and `segs` are scratch buffers. Fails exactly when
    /// `extract` fails.
    pub(crate) fn extract_flat(
        &self,
        max: bool,
        vals: &mut Vec<f64>,
        segs: &mut Vec<Segment>,
        out: &mut FlatPieces,
    ) -> Result<(), BuildError> {
        segs.clear();
        self.extract_segments_with(max, vals, segs)?;
        out.reset(1);
        out.reserve(segs.len());
        for s in segs.iter() {
            out.push(&[s.lo], &[s.hi], &[s.slope], s.intercept);
        }
        // The check making a function of them would make.
        out.check_in(&self.domain)?;
        Ok(())
    }

    /// The IvP function over the builder's one-variable domain; `max` selects
    /// max-combination of components (the reference's default), otherwise the sum.
    pub fn extract(&self, max: bool) -> Result<IvpFunction, BuildError> {
        let mut segs = Vec::new();
        self.extract_segments(max, &mut segs)?;
        Ok(segments_to_function(&self.domain, &segs)?)
    }
}

/// Components [`ZaicPeak::values_into`] prepares on the stack (more are evaluated
/// one index at a time by [`ZaicPeak::eval_point`]).
const FAST_COMPONENTS: usize = 4;

/// A component with the constants its utility is computed from (see
/// [`ZaicPeak::eval_component`]).
#[derive(Debug, Clone, Copy, Default)]
struct Prepared {
    c: PeakComponent,
    /// The summit delta in effect (0 without a peak width).
    sd: f64,
    /// `sd / peakwidth` (used only when both are positive).
    peak_slope: f64,
    /// `maxutil − sd`, the utility at the peak's edge.
    edge: f64,
    /// `(edge − minutil) / basewidth` (used only inside the base).
    base_slope: f64,
    /// `peakwidth + basewidth`.
    outer: f64,
}

impl Prepared {
    fn new(c: &PeakComponent) -> Prepared {
        let sd = if c.peakwidth <= 0.0 {
            0.0
        } else {
            c.summitdelta
        };
        let edge = c.maxutil - sd;
        Prepared {
            c: *c,
            sd,
            peak_slope: sd / c.peakwidth,
            edge,
            base_slope: (edge - c.minutil) / c.basewidth,
            outer: c.peakwidth + c.basewidth,
        }
    }
}

/// A one-variable function from fitted segments.
pub(crate) fn segments_to_function(
    domain: &Domain,
    segs: &[Segment],
) -> Result<IvpFunction, crate::ivp::IvpError> {
    IvpFunction::new(
        domain.clone(),
        segs.iter()
            .map(|s| Piece::new(vec![s.lo], vec![s.hi], vec![s.slope], s.intercept))
            .collect::<Vec<_>>(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn course() -> Domain {
        "course:0:359:360".parse().unwrap()
    }

    #[test]
    fn textbook_example_gives_six_pieces() {
        let mut z = ZaicPeak::new(&course(), "course").unwrap();
        z.set_params(180.0, 90.0, 45.0, 15.0, 0.0, 100.0, 0)
            .unwrap();
        let f = z.extract(true).unwrap();
        f.check_partition().unwrap();
        let got: Vec<(u32, u32, f64, f64)> = f
            .pieces()
            .map(|p| (p.lo[0], p.hi[0], p.slopes[0], p.intercept))
            .collect();
        let want = [
            (0, 45, 0.0, 0.0),
            (46, 90, 17.0 / 9.0, -85.0),
            (91, 180, 1.0 / 6.0, 70.0),
            (181, 270, -1.0 / 6.0, 130.0),
            (271, 315, -17.0 / 9.0, 595.0),
            (316, 359, 0.0, 0.0),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!((g.0, g.1), (w.0, w.1));
            assert!((g.2 - w.2).abs() < 1e-12, "{g:?} vs {w:?}");
            assert!((g.3 - w.3).abs() < 1e-9, "{g:?} vs {w:?}");
        }
    }

    #[test]
    fn wrap_and_insist() {
        let mut z = ZaicPeak::new(&course(), "course").unwrap();
        z.set_params(350.0, 0.0, 20.0, 0.0, 0.0, 100.0, 0).unwrap();
        z.set_value_wrap(true);
        assert_eq!(z.eval_point(350, true), 100.0);
        assert!((z.eval_point(0, true) - 50.0).abs() < 1e-9, "wraps around");
        assert_eq!(z.eval_point(20, true), 0.0);
        z.set_value_wrap(false);
        assert_eq!(z.eval_point(0, true), 0.0);
        // A summit between grid points with no width: insistence sets the nearest one.
        let speed: Domain = "speed:0:4:41".parse().unwrap();
        let mut s = ZaicPeak::new(&speed, "speed").unwrap();
        s.set_params(1.23, 0.0, 0.0, 0.0, 0.0, 100.0, 0).unwrap();
        let v = s.values(true);
        assert_eq!(v[12], 100.0);
        assert_eq!(v.iter().filter(|&&x| x == 100.0).count(), 1);
        s.set_summit_insist(false);
        assert!(s.values(true).iter().all(|&x| x == 0.0));
        s.set_params(9.0, 0.0, 0.0, 0.0, 0.0, 100.0, 0).unwrap();
        s.set_summit_insist(true);
        assert_eq!(s.values(true)[40], 100.0);
    }

    #[test]
    fn components_combine_by_max_or_sum() {
        let d: Domain = "x:0:10:11".parse().unwrap();
        let mut z = ZaicPeak::new(&d, "x").unwrap();
        z.set_params(2.0, 0.0, 4.0, 0.0, 0.0, 100.0, 0).unwrap();
        let i = z.add_component();
        z.set_params(4.0, 0.0, 4.0, 0.0, 0.0, 100.0, i).unwrap();
        assert_eq!(z.eval_point(3, true), 75.0);
        assert_eq!(z.eval_point(3, false), 150.0);
        z.extract(false).unwrap().check_partition().unwrap();
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(matches!(
            ZaicPeak::new(&course(), "speed"),
            Err(BuildError::UnknownVariable { .. })
        ));
        let mut z = ZaicPeak::new(&course(), "course").unwrap();
        assert!(matches!(
            z.set_params(1.0, 1.0, 1.0, 1.0, 50.0, 50.0, 0),
            Err(BuildError::BadUtilityRange { .. })
        ));
        assert!(matches!(
            z.set_params(1.0, 1.0, 1.0, 1.0, 0.0, 50.0, 3),
            Err(BuildError::NoSuchComponent { .. })
        ));
        assert!(z.set_params(f64::NAN, 1.0, 1.0, 1.0, 0.0, 50.0, 0).is_err());
        z.set_params(1.0, -5.0, -5.0, 500.0, 0.0, 50.0, 0).unwrap();
        let c = z.components()[0];
        assert_eq!((c.peakwidth, c.basewidth, c.summitdelta), (0.0, 0.0, 50.0));
        assert_eq!(z.warnings().len(), 2);
        let one: Domain = "x:3:3:1".parse().unwrap();
        assert!(ZaicPeak::new(&one, "x").unwrap().extract(true).is_err());
    }

    proptest! {
        #[test]
        fn random_peaks_partition_and_match(
            summit in -50.0f64..420.0, pw in -5.0f64..120.0, bw in -5.0f64..200.0,
            sd in -10.0f64..150.0, minu in -50.0f64..50.0, span in 0.5f64..200.0,
            wrap in any::<bool>(), second in proptest::option::of((0.0f64..359.0, 0.0f64..60.0)),
            max in any::<bool>(),
        ) {
            let mut z = ZaicPeak::new(&course(), "course").unwrap();
            z.set_params(summit, pw, bw, sd, minu, minu + span, 0).unwrap();
            if let Some((s2, w2)) = second {
                let i = z.add_component();
                z.set_params(s2, w2, w2, 5.0, minu, minu + span, i).unwrap();
            }
            z.set_value_wrap(wrap);
            // The prepared evaluation gives bit-identical values.
            let mut slow: Vec<f64> = (0..360).map(|i| z.eval_point(i, max)).collect();
            for c in z.components().to_vec() {
                z.insist_summit(&c, &mut slow);
            }
            let fast = z.values(max);
            prop_assert_eq!(
                fast.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                slow.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            let f = z.extract(max).unwrap();
            f.check_partition().unwrap();
            let vals = z.values(max);
            for (i, &v) in vals.iter().enumerate() {
                let got = f.eval(&[i as u32]).unwrap();
                prop_assert!((got - v).abs() <= 0.001 + 1e-9, "index {i}: {got} vs {v}");
            }
        }
    }
}
