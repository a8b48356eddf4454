//! OF_Coupler: joins two IvP functions over disjoint variables into one (spec §3.7,
//! `shared/bench/PROBLEMS.md` §5.4).
//!
//! Each input is normalised to `[0, w]` for its weight `w`; the union domain lists the
//! first function's variables then the second's; the result has one piece per pair of
//! input pieces (first function in the outer loop), whose coefficients are the sums of
//! the pair's; and it is normalised to `[0, 100]`. So a coupled course/speed function
//! is `u = 100·(w1·ĉ + w2·ŝ)/(w1 + w2)` with ĉ and ŝ the min-max normalised inputs.
//! BHV_Waypoint couples its course and speed ZAICs this way, through a
//! `CouplePartner`: the speed side flattened and normalised once, coupled with each
//! iteration's course pieces to the same result as [`couple`].

use super::flat::FlatPieces;
use super::BuildError;
use crate::ivp::{Domain, IvpFunction};

/// Couples `f1` and `f2` with weights `w1`, `w2` (both > 0) and normalises the result
/// to `[0, 100]`. The priority weight is left at the default; set it afterwards.
pub fn couple(
    f1: &IvpFunction,
    f2: &IvpFunction,
    w1: f64,
    w2: f64,
) -> Result<IvpFunction, BuildError> {
    couple_impl(f1, f2, w1, w2, true)
}

/// As [`couple`] but without the final normalisation (the reference's
/// `disableNormalize()`): the result spans `[0, w1 + w2]` when both inputs vary.
pub fn couple_unnormalized(
    f1: &IvpFunction,
    f2: &IvpFunction,
    w1: f64,
    w2: f64,
) -> Result<IvpFunction, BuildError> {
    couple_impl(f1, f2, w1, w2, false)
}

/// Couples three functions: `couple(couple(f1, f2, w1, w2), f3, w1 + w2, w3)`, i.e.
/// `u = 100·(w1·f̂1 + w2·f̂2 + w3·f̂3)/(w1 + w2 + w3)`.
pub fn couple3(
    f1: &IvpFunction,
    f2: &IvpFunction,
    f3: &IvpFunction,
    w1: f64,
    w2: f64,
    w3: f64,
) -> Result<IvpFunction, BuildError> {
    check_weights(w1, w2)?;
    check_weights(w1 + w2, w3)?;
    let (dom12, p12) = couple_pieces(f1, f2, w1, w2, true)?;
    let (dom, pieces) = couple_piece_sets(&dom12, p12, f3, w1 + w2, w3, true)?;
    Ok(pieces.into_function(dom)?)
}

/// The second function of a [`couple`] prepared once (flattened, normalised to its
/// weight, with the union domain) for coupling many first functions with it:
/// BHV_Waypoint couples a new course ZAIC with the same speed ZAIC at every iteration.
#[derive(Debug, Clone)]
pub(crate) struct CouplePartner {
    domain: Domain,
    w1: f64,
    b: FlatPieces,
}

impl CouplePartner {
    /// Prepares `f2` with weight `w2` for first functions over `d1` with weight `w1`;
    /// fails when [`couple`] of such functions would (bad weights, shared variable).
    pub(crate) fn new(
        d1: &Domain,
        f2: &IvpFunction,
        w1: f64,
        w2: f64,
    ) -> Result<CouplePartner, BuildError> {
        check_weights(w1, w2)?;
        let domain = union_domain(d1, f2.domain())?;
        let mut b = flat(f2);
        b.normalize(0.0, w2);
        Ok(CouplePartner { domain, w1, b })
    }

    /// `couple(f1, f2, w1, w2)` for the `f1` whose pieces are `a` (normalised in
    /// place): the same pieces, in the same order, with the same values.
    pub(crate) fn couple(&self, a: &mut FlatPieces) -> Result<IvpFunction, BuildError> {
        a.normalize(0.0, self.w1);
        let mut out = FlatPieces::cross(a, &self.b);
        out.normalize(0.0, 100.0);
        Ok(out.into_function(self.domain.clone())?)
    }
}

fn check_weights(w1: f64, w2: f64) -> Result<(), BuildError> {
    // NaN fails both comparisons and is rejected too.
    if w1 > 0.0 && w2 > 0.0 && w1.is_finite() && w2.is_finite() {
        Ok(())
    } else {
        Err(BuildError::BadWeights { w1, w2 })
    }
}

fn couple_impl(
    f1: &IvpFunction,
    f2: &IvpFunction,
    w1: f64,
    w2: f64,
    normalize: bool,
) -> Result<IvpFunction, BuildError> {
    check_weights(w1, w2)?;
    let (dom, pieces) = couple_pieces(f1, f2, w1, w2, normalize)?;
    Ok(pieces.into_function(dom)?)
}

fn flat(f: &IvpFunction) -> FlatPieces {
    FlatPieces::from_refs(f.dim(), f.pieces())
}

fn couple_pieces(
    f1: &IvpFunction,
    f2: &IvpFunction,
    w1: f64,
    w2: f64,
    normalize: bool,
) -> Result<(Domain, FlatPieces), BuildError> {
    couple_piece_sets(f1.domain(), flat(f1), f2, w1, w2, normalize)
}

fn couple_piece_sets(
    d1: &Domain,
    mut a: FlatPieces,
    f2: &IvpFunction,
    w1: f64,
    w2: f64,
    normalize: bool,
) -> Result<(Domain, FlatPieces), BuildError> {
    check_weights(w1, w2)?;
    let mut b = flat(f2);
    let dom = union_domain(d1, f2.domain())?;
    Ok((dom, couple_flat(&mut a, w1, &mut b, w2, normalize)))
}

/// The coupling arithmetic on flat piece lists: normalise `a` to `[0, wa]` and `b` to
/// `[0, wb]`, take the cross product (`a` outer), and normalise that to `[0, 100]` if
/// asked. Weights are not checked here.
pub(crate) fn couple_flat(
    a: &mut FlatPieces,
    wa: f64,
    b: &mut FlatPieces,
    wb: f64,
    normalize: bool,
) -> FlatPieces {
    a.normalize(0.0, wa);
    b.normalize(0.0, wb);
    let mut out = FlatPieces::cross(a, b);
    if normalize {
        out.normalize(0.0, 100.0);
    }
    out
}

/// The union of two disjoint domains, first's variables first.
pub(crate) fn union_domain(d1: &Domain, d2: &Domain) -> Result<Domain, BuildError> {
    let mut dom = d1.clone();
    for d in d2.dims() {
        if dom.index(d.name()).is_some() {
            return Err(BuildError::SharedVariable {
                name: d.name().to_string(),
            });
        }
        dom.push(d.clone())?;
    }
    Ok(dom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::ZaicPeak;

    fn peak(dom: &Domain, var: &str, summit: f64, pw: f64, bw: f64) -> IvpFunction {
        let mut z = ZaicPeak::new(dom, var).unwrap();
        z.set_params(summit, pw, bw, 10.0, 0.0, 100.0, 0).unwrap();
        z.extract(true).unwrap()
    }

    #[test]
    fn coupled_value_is_the_weighted_mean() {
        let dom: Domain = "course:0:359:360 speed:0:4:41 depth:0:50:51"
            .parse()
            .unwrap();
        let c = peak(&dom, "course", 90.0, 20.0, 60.0);
        let s = peak(&dom, "speed", 2.0, 0.5, 1.0);
        let (w1, w2) = (70.0, 30.0);
        let f = couple(&c, &s, w1, w2).unwrap();
        f.check_partition().unwrap();
        assert_eq!(f.domain().dim(0).name(), "course");
        assert_eq!(f.len(), c.len() * s.len());
        let norm = |g: &IvpFunction, x: u32| {
            (g.eval(&[x]).unwrap() - g.min_wt()) / (g.max_wt() - g.min_wt())
        };
        for &(ci, si) in &[(0u32, 0u32), (90, 20), (100, 35), (359, 40), (75, 13)] {
            let want = 100.0 * (w1 * norm(&c, ci) + w2 * norm(&s, si)) / (w1 + w2);
            let got = f.eval(&[ci, si]).unwrap();
            assert!((got - want).abs() < 1e-9, "{ci},{si}: {got} vs {want}");
        }
        assert!((f.max_wt() - 100.0).abs() < 1e-9);
        assert!(f.min_wt().abs() < 1e-9);

        let u = couple_unnormalized(&c, &s, w1, w2).unwrap();
        assert!((u.max_wt() - 100.0).abs() < 1e-9);
        let d = peak(&dom, "depth", 10.0, 2.0, 20.0);
        let g = couple3(&c, &s, &d, 50.0, 30.0, 20.0).unwrap();
        g.check_partition().unwrap();
        let want = 100.0 * (50.0 * norm(&c, 80) + 30.0 * norm(&s, 7) + 20.0 * norm(&d, 12)) / 100.0;
        assert!((g.eval(&[80, 7, 12]).unwrap() - want).abs() < 1e-9);
    }

    #[test]
    fn a_prepared_partner_couples_as_couple_does() {
        let dom: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let s = peak(&dom, "speed", 2.0, 0.5, 1.0);
        let p = CouplePartner::new(&"course:0:359:360".parse().unwrap(), &s, 30.0, 70.0).unwrap();
        for summit in [0.0, 45.5, 180.0, 359.0] {
            let c = peak(&dom, "course", summit, 20.0, 60.0);
            let mut a = flat(&c);
            assert_eq!(
                p.couple(&mut a).unwrap(),
                couple(&c, &s, 30.0, 70.0).unwrap()
            );
        }
        assert!(CouplePartner::new(s.domain(), &s, 1.0, 1.0).is_err());
        assert!(CouplePartner::new(&"course:0:359:360".parse().unwrap(), &s, 0.0, 1.0).is_err());
    }

    #[test]
    fn rejects_bad_inputs() {
        let dom: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let c = peak(&dom, "course", 90.0, 20.0, 60.0);
        let s = peak(&dom, "speed", 2.0, 0.5, 1.0);
        assert!(matches!(
            couple(&c, &c, 1.0, 1.0),
            Err(BuildError::SharedVariable { .. })
        ));
        assert!(matches!(
            couple(&c, &s, 0.0, 1.0),
            Err(BuildError::BadWeights { .. })
        ));
        assert!(couple(&c, &s, 1.0, f64::NAN).is_err());
    }
}
