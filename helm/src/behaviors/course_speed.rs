//! The coupled course/speed objective shared by the steering behaviours (spec §8.19,
//! §8.20, §8.23–§8.25): a course ZAIC_PEAK around a heading with value wrap, a speed
//! ZAIC (ZAIC_SPD, ZAIC_PEAK or ZAIC_LEQ) and the OF_Coupler joining them with weights
//! (`couple`, normalised to `[0, 100]`).
//!
//! Each behaviour states its own shape; these helpers only remove the repeated builder
//! calls and turn every builder error into "no function this iteration" (the
//! reference's behaviours post a warning and return no function then).

use super::BehaviorCore;
use crate::build::{couple, ZaicLeq, ZaicPeak, ZaicSpd};
use crate::ivp::IvpFunction;

/// A course ZAIC_PEAK with value wrap (one component; `extract` sums components, as
/// `extractIvPFunction(false)` does).
pub fn course_peak(
    core: &BehaviorCore,
    summit: f64,
    peakwidth: f64,
    basewidth: f64,
    summitdelta: f64,
) -> Option<IvpFunction> {
    let mut z = ZaicPeak::new(&core.domain, "course").ok()?;
    z.set_value_wrap(true);
    z.set_params(summit, peakwidth, basewidth, summitdelta, 0.0, 100.0, 0)
        .ok()?;
    z.extract(false).ok()
}

/// A speed ZAIC_PEAK without wrap.
pub fn speed_peak(
    core: &BehaviorCore,
    summit: f64,
    peakwidth: f64,
    basewidth: f64,
    summitdelta: f64,
) -> Option<IvpFunction> {
    let mut z = ZaicPeak::new(&core.domain, "speed").ok()?;
    z.set_params(summit, peakwidth, basewidth, summitdelta, 0.0, 100.0, 0)
        .ok()?;
    z.extract(true).ok()
}

/// ZAIC_SPD with the five-argument form `setParams(med, 0.1, med + 0.4, low_util,
/// hgh_util)` the behaviours use (utility 100 at `med`, 0 at the domain ends).
pub fn speed_spd(
    core: &BehaviorCore,
    med: f64,
    low_util: f64,
    hgh_util: f64,
) -> Option<IvpFunction> {
    let mut z = ZaicSpd::new(&core.domain, "speed").ok()?;
    z.set_params(med, 0.1, med + 0.4, low_util, hgh_util, 0.0, 0.0, 100.0)
        .ok()?;
    z.extract().ok()
}

/// ZAIC_LEQ over `var` with summit, base width and summit delta, utilities 0..100.
pub fn leq(
    core: &BehaviorCore,
    var: &str,
    summit: f64,
    basewidth: f64,
    summit_delta: f64,
) -> Option<IvpFunction> {
    let mut z = ZaicLeq::new(&core.domain, var).ok()?;
    z.set_params(summit, basewidth, summit_delta, 0.0, 100.0)
        .ok()?;
    z.extract().ok()
}

/// `OF_Coupler::couple(crs, spd, crs_pct, 100 − crs_pct)`, normalised to `[0, 100]`,
/// with the behaviour's priority weight (`pwt = None` keeps the IvPFunction default of
/// 10, for the behaviours whose reference never sets it).
pub fn couple_weighted(
    crs: &IvpFunction,
    spd: &IvpFunction,
    crs_pct: f64,
    pwt: Option<f64>,
) -> Option<IvpFunction> {
    let mut f = couple(crs, spd, crs_pct, 100.0 - crs_pct).ok()?;
    if let Some(w) = pwt {
        f.set_pwt(w);
    }
    Some(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::Domain;

    fn core() -> BehaviorCore {
        let d: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        BehaviorCore::new("BHV_X", &d, &["course", "speed"])
    }

    #[test]
    fn coupled_function_peaks_at_heading_and_speed() {
        let c = core();
        let crs = course_peak(&c, 90.0, 0.0, 180.0, 0.0).unwrap();
        let spd = speed_spd(&c, 2.0, 85.0, 20.0).unwrap();
        let f = couple_weighted(&crs, &spd, 50.0, Some(100.0)).unwrap();
        assert_eq!(f.pwt(), 100.0);
        let at = |h: u32, s: u32| f.eval(&[h, s]).unwrap();
        assert!((at(90, 20) - 100.0).abs() < 1e-6, "{}", at(90, 20));
        assert!(at(90, 20) > at(80, 20));
        assert!(at(90, 20) > at(90, 30));
        // Wrap: 350 and 190 are equally far from 90 (100 degrees).
        assert!((at(350, 20) - at(190, 20)).abs() < 1e-6);
        assert!(at(270, 20) < 50.0 + 1e-6);
        let f = couple_weighted(&crs, &spd, 50.0, None).unwrap();
        assert_eq!(f.pwt(), 10.0, "IvPFunction default");
    }

    #[test]
    fn leq_prefers_values_below_the_summit() {
        let d: Domain = "depth:0:199:200".parse().unwrap();
        let c = BehaviorCore::new("BHV_X", &d, &["depth"]);
        let f = leq(&c, "depth", 7.0, 1.0, 0.0).unwrap();
        let at = |i: u32| f.eval(&[i]).unwrap();
        assert!(at(3) >= 99.0);
        assert!(at(7) >= 99.0);
        assert!(at(9) <= 1.0);
        assert!(at(50) <= 1.0);
    }
}
