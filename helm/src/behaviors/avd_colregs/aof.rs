//! The per-mode objective functions of BHV_AvdColregsV22 (spec §8.7.6; MOOS-IvP
//! `AOF_CPA`, `AOF_R13`, `AOF_R14`, `AOF_R16`): utilities over (course, speed) that
//! the Reflector samples, plus the stand-on course/speed ZAIC objective.
//!
//! All share `M25(d)`: 0 below the collision distance `c`, 100 beyond the all-clear
//! distance `a`, `25 + 75·(d − c)/(a − c)` between, of the CPA distance `d` a
//! candidate (θ, v) would reach. The rule objectives then zero the candidates that
//! break the rule:
//! * R13 (overtaking): passing the contact on the wrong side;
//! * R14 (head-on): crossing the contact's bow from its port side or passing it on
//!   its starboard side; candidates that swing the bearing the way a starboard turn
//!   of both vessels would get up to 100 extra (so 0..200 before normalisation);
//! * R16 (give-way): for the stern submode, crossing the bow, or neither turning to
//!   starboard nor crossing the stern; for the bow submode, turning to starboard
//!   without crossing the bow.
//!
//! Each constructor checks what the reference's `initialize` checks (course and
//! speed in the domain, `c ≤ a`) and fails with the reference's message, which the
//! behaviour posts as a `BHV_ERROR` (§8.7.8 item 8).

use crate::behaviors::course_speed::speed_spd;
use crate::behaviors::BehaviorCore;
use crate::build::{couple, Aof, ZaicHdg};
use crate::contacts::{CpaEngine, CpaTables};
use crate::geometry::angle::{angle360, rel_ang};
use crate::ivp::{Domain, IvpFunction};

/// Why an objective could not be initialised.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("Unable to init {aof}.")]
pub struct InitError {
    /// The AOF's reference name (`AOF_R13`, ...).
    pub aof: &'static str,
}

/// The CPA horizon R16, AOF_CPA and the "current CPA" always use (§8.7.8 item 6).
pub const FIXED_TOL: f64 = 120.0;

/// `M25`: the CPA utility shared by every objective.
pub fn m25(d: f64, c: f64, a: f64) -> f64 {
    if d < c {
        0.0
    } else if d > a || a <= c {
        100.0
    } else {
        25.0 + 75.0 * (d - c) / (a - c)
    }
}

/// [`m25`] as selections rather than branches (the same operations on the path each
/// value takes, so the same result), for the lane-wise corner evaluation.
#[inline]
pub(crate) fn m25_select(d: f64, c: f64, a: f64) -> f64 {
    let mid = 25.0 + 75.0 * (d - c) / (a - c);
    let m = if (d > a) | (a <= c) { 100.0 } else { mid };
    if d < c {
        0.0
    } else {
        m
    }
}

/// The courses and speeds of the four corners [`Aof::eval_corners`] names (corner `k`
/// is `(x0[k & 1], x1[k >> 1])` in domain order), whichever of the two dimensions is
/// the course. (Written out: `[T; N]::map` closures compiled to several times the
/// instructions here.)
#[inline(always)]
fn corner_lanes(ix: Ix, x0: [f64; 2], x1: [f64; 2]) -> ([f64; 4], [f64; 4]) {
    let a = [x0[0], x0[1], x0[0], x0[1]];
    let b = [x1[0], x1[0], x1[1], x1[1]];
    if ix.crs == 0 {
        (a, b)
    } else {
        (b, a)
    }
}

/// Domain indices of course and speed.
#[derive(Debug, Clone, Copy)]
struct Ix {
    crs: usize,
    spd: usize,
}

fn init(domain: &Domain, c: f64, a: f64, aof: &'static str) -> Result<Ix, InitError> {
    let (Some(crs), Some(spd)) = (domain.index("course"), domain.index("speed")) else {
        return Err(InitError { aof });
    };
    if !(c.is_finite() && a.is_finite()) || c > a {
        return Err(InitError { aof });
    }
    Ok(Ix { crs, spd })
}

/// AOF_CPA (mode cpa, stand-on in extremis): `M25(CPA(θ, v, 120))`.
#[derive(Debug)]
pub struct AofCpa<'a> {
    domain: &'a Domain,
    engine: CpaTables<'a>,
    ix: Ix,
    c: f64,
    a: f64,
}

impl<'a> AofCpa<'a> {
    /// The objective with collision distance `c` and all-clear distance `a`.
    pub fn new(
        domain: &'a Domain,
        engine: &'a CpaEngine,
        c: f64,
        a: f64,
    ) -> Result<Self, InitError> {
        let ix = init(domain, c, a, "AOF_AvoidCollision")?;
        Ok(AofCpa {
            domain,
            engine: engine.cpa_tables(),
            ix,
            c,
            a,
        })
    }
}

impl Aof for AofCpa<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (h, v) = (vals[self.ix.crs], vals[self.ix.spd]);
        m25(self.engine.eval_cpa(h, v, FIXED_TOL), self.c, self.a)
    }
    fn eval_corners(&self, x0: [f64; 2], x1: [f64; 2]) -> [f64; 4] {
        let (h, v) = corner_lanes(self.ix, x0, x1);
        let d = self.engine.eval_cpa4(h, v, FIXED_TOL);
        let (c, a) = (self.c, self.a);
        [
            m25_select(d[0], c, a),
            m25_select(d[1], c, a),
            m25_select(d[2], c, a),
            m25_select(d[3], c, a),
        ]
    }
}

/// AOF_R13 (overtaking): the CPA utility 15..100, zero when passing on the wrong side.
#[derive(Debug)]
pub struct AofR13<'a> {
    domain: &'a Domain,
    engine: &'a CpaEngine,
    cpa: CpaTables<'a>,
    ix: Ix,
    tol: f64,
    c: f64,
    a: f64,
    /// Pass on the contact's port side (else starboard).
    port: bool,
}

impl<'a> AofR13<'a> {
    /// `side` must be `port` or `starboard` (the overtaking submode).
    pub fn new(
        domain: &'a Domain,
        engine: &'a CpaEngine,
        tol: f64,
        c: f64,
        a: f64,
        side: &str,
    ) -> Result<Self, InitError> {
        let ix = init(domain, c, a, "AOF_R13")?;
        let port = match side {
            "port" => true,
            "starboard" => false,
            _ => return Err(InitError { aof: "AOF_R13" }),
        };
        // Each table is a cache of its formula: only the ones this objective reads.
        engine.prepare_cpa();
        engine.prepare_passing();
        Ok(AofR13 {
            domain,
            engine,
            cpa: engine.cpa_tables(),
            ix,
            tol,
            c,
            a,
            port,
        })
    }
}

impl Aof for AofR13<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (h, v) = (vals[self.ix.crs], vals[self.ix.spd]);
        self.utility(h, v, self.cpa.eval_cpa(h, v, self.tol))
    }
    fn eval_corners(&self, x0: [f64; 2], x1: [f64; 2]) -> [f64; 4] {
        let (h, v) = corner_lanes(self.ix, x0, x1);
        let d = self.cpa.eval_cpa4(h, v, self.tol);
        [
            self.utility(h[0], v[0], d[0]),
            self.utility(h[1], v[1], d[1]),
            self.utility(h[2], v[2], d[2]),
            self.utility(h[3], v[3], d[3]),
        ]
    }
}

impl AofR13<'_> {
    /// The utility of candidate `(h, v)` whose CPA distance is `d`.
    #[inline]
    fn utility(&self, h: f64, v: f64, d: f64) -> f64 {
        let e = self.engine;
        if d < self.c {
            return 0.0;
        }
        let u = if d > self.a {
            100.0
        } else if self.a == self.c {
            0.0
        } else {
            15.0 + 85.0 * (d - self.c) / (self.a - self.c)
        };
        if u > 0.0 && v != 0.0 {
            let wrong = if self.port {
                e.passes_star(h, v) && e.passes_port_dist(h, v) < self.c
            } else {
                e.passes_port(h, v) && e.passes_star_dist(h, v) < self.c
            };
            if wrong {
                return 0.0;
            }
        }
        u
    }
}

/// AOF_R14 (head-on): the CPA utility plus a bonus for swinging the bearing as a
/// starboard turn of both vessels would.
#[derive(Debug)]
pub struct AofR14<'a> {
    domain: &'a Domain,
    engine: &'a CpaEngine,
    cpa: CpaTables<'a>,
    ix: Ix,
    tol: f64,
    c: f64,
    a: f64,
    /// The bearing rate of both vessels turning to starboard at the contact's speed.
    beta0: f64,
}

impl<'a> AofR14<'a> {
    /// The objective for ownship at `os` and the contact at `cn` (x, y) with speed
    /// `cnv` (the engine's geometry).
    #[allow(clippy::too_many_arguments)] // the reference AOF's parameter set
    pub fn new(
        domain: &'a Domain,
        engine: &'a CpaEngine,
        os: (f64, f64),
        cn: (f64, f64),
        cnv: f64,
        tol: f64,
        c: f64,
        a: f64,
    ) -> Result<Self, InitError> {
        let ix = init(domain, c, a, "AOF_R14")?;
        engine.prepare_cpa();
        engine.prepare_passing();
        let os_turn = angle360(rel_ang(os.0, os.1, cn.0, cn.1) + 90.0);
        let cn_turn = angle360(rel_ang(cn.0, cn.1, os.0, os.1) + 90.0);
        let both = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn_turn, cnv);
        let beta0 = both.bearing_rate(os_turn, cnv);
        Ok(AofR14 {
            domain,
            engine,
            cpa: engine.cpa_tables(),
            ix,
            tol,
            c,
            a,
            beta0,
        })
    }

    /// The bearing-rate bonus of candidate (h, v), 0..100.
    fn bonus(&self, h: f64, v: f64) -> f64 {
        if self.beta0 >= 0.0 || !self.beta0.is_finite() {
            return 0.0;
        }
        let b = self.engine.bearing_rate(h, v);
        if b >= 0.0 {
            0.0
        } else if b <= self.beta0 {
            100.0
        } else {
            100.0 * b / self.beta0
        }
    }
}

impl Aof for AofR14<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (h, v) = (vals[self.ix.crs], vals[self.ix.spd]);
        if self.banned(h, v) {
            return 0.0;
        }
        m25(self.cpa.eval_cpa(h, v, self.tol), self.c, self.a) + self.bonus(h, v)
    }
    fn eval_corners(&self, x0: [f64; 2], x1: [f64; 2]) -> [f64; 4] {
        let (h, v) = corner_lanes(self.ix, x0, x1);
        // Every corner's CPA as lanes (a banned corner's is computed and dropped).
        let d = self.cpa.eval_cpa4(h, v, self.tol);
        let mut out = [0.0; 4];
        for k in 0..4 {
            out[k] = if self.banned(h[k], v[k]) {
                0.0
            } else {
                m25(d[k], self.c, self.a) + self.bonus(h[k], v[k])
            };
        }
        out
    }
}

impl AofR14<'_> {
    /// The candidate crosses the contact's bow from its port side or passes its
    /// starboard side (or ownship is on the contact).
    #[inline]
    fn banned(&self, h: f64, v: f64) -> bool {
        let e = self.engine;
        e.os_on_contact() || (e.port_of_contact() && e.crosses_bow(h, v)) || e.passes_star(h, v)
    }
}

/// AOF_R16 (give-way): the CPA utility over 120 s, zero for candidates that break
/// the chosen crossing side.
#[derive(Debug)]
pub struct AofR16<'a> {
    domain: &'a Domain,
    engine: &'a CpaEngine,
    cpa: CpaTables<'a>,
    ix: Ix,
    c: f64,
    a: f64,
    osh: f64,
    stern: bool,
    pts_port_turns_ok: bool,
}

impl<'a> AofR16<'a> {
    /// `side` must be `stern` or `bow` (the give-way submode); `osh` is ownship's
    /// current heading, which defines starboard and port turns.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        domain: &'a Domain,
        engine: &'a CpaEngine,
        osh: f64,
        c: f64,
        a: f64,
        side: &str,
        pts_port_turns_ok: bool,
    ) -> Result<Self, InitError> {
        let ix = init(domain, c, a, "AOF_R16")?;
        let stern = match side {
            "stern" => true,
            "bow" => false,
            _ => return Err(InitError { aof: "AOF_R16" }),
        };
        engine.prepare_cpa();
        engine.prepare_crossing();
        Ok(AofR16 {
            domain,
            engine,
            cpa: engine.cpa_tables(),
            ix,
            c,
            a,
            osh,
            stern,
            pts_port_turns_ok,
        })
    }

    fn turn(&self, h: f64) -> (bool, bool) {
        let d = angle360(h - self.osh);
        (d > 0.0 && d < 180.0, d > 180.0 && d < 360.0)
    }
}

impl Aof for AofR16<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }
    fn eval_point(&self, vals: &[f64]) -> f64 {
        let (h, v) = (vals[self.ix.crs], vals[self.ix.spd]);
        if self.banned(h, v) {
            return 0.0;
        }
        m25(self.cpa.eval_cpa(h, v, FIXED_TOL), self.c, self.a)
    }
    fn eval_corners(&self, x0: [f64; 2], x1: [f64; 2]) -> [f64; 4] {
        let (h, v) = corner_lanes(self.ix, x0, x1);
        // Every corner's CPA as lanes (a banned corner's is computed and dropped).
        let cpa = self.cpa.eval_cpa4(h, v, FIXED_TOL);
        let mut out = [0.0; 4];
        for k in 0..4 {
            out[k] = if self.banned(h[k], v[k]) {
                0.0
            } else {
                m25(cpa[k], self.c, self.a)
            };
        }
        out
    }
}

impl AofR16<'_> {
    /// The candidate breaks the crossing side the submode chose.
    #[inline]
    fn banned(&self, h: f64, v: f64) -> bool {
        let e = self.engine;
        let (star_turn, port_turn) = self.turn(h);
        if self.stern {
            if self.pts_port_turns_ok {
                e.crosses_bow(h, v) || (!star_turn && !e.crosses_stern(h, v))
            } else {
                !e.crosses_stern(h, v) || port_turn
            }
        } else {
            star_turn && !e.crosses_bow(h, v)
        }
    }
}

/// The stand-on objective (standon, standon_ot outside in-extremis): hold the course
/// `osh` and speed `spd` ownship had when it became the stand-on vessel — a ZAIC_SPD
/// peaking at `spd` (0.1 .. spd + 0.4 at utility 50) coupled 50/50 with a ZAIC_HDG
/// peaking at `osh` (±20° at utility 25). The error names the part that failed
/// (posted as a warning, as the reference does).
pub fn stand_on(core: &BehaviorCore, osh: f64, spd: f64) -> Result<IvpFunction, &'static str> {
    let spd_f = speed_spd(core, spd, 50.0, 50.0);
    let crs_f = ZaicHdg::new(&core.domain, "course").ok().and_then(|mut z| {
        z.set_params(osh, 20.0, 20.0, 25.0, 25.0, 0.0, 0.0, 100.0)
            .ok()?;
        z.extract().ok()
    });
    let spd_f = spd_f.ok_or("Failure on the SPD ZAIC")?;
    let crs_f = crs_f.ok_or("Failure on the CRS ZAIC")?;
    couple(&crs_f, &spd_f, 0.5, 0.5).map_err(|_| "Failure on the CRS_SPD COUPLER")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::corner_mismatch;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:2:21".parse().unwrap()
    }

    proptest::proptest! {
        /// AOF_CPA's four-corner evaluation gives `eval_point`'s values bit for bit,
        /// on either domain order.
        #[test]
        fn cpa_corners_match_eval_point(
            os in (-200.0f64..200.0, -200.0f64..200.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            x in (0u32..360, 0u32..360),
            y in (0u32..21, 0u32..21),
            ca in (0.0f64..30.0, 0.0f64..30.0),
            swapped in proptest::bool::ANY,
        ) {
            let d: Domain = if swapped {
                "speed:0:2:21 course:0:359:360".parse().unwrap()
            } else {
                dom()
            };
            let (c, a) = (ca.0.min(ca.1), ca.0.max(ca.1));
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let aof = AofCpa::new(&d, &e, c, a).unwrap();
            let (p, q) = if swapped {
                ([f64::from(y.0) * 0.1, f64::from(y.1) * 0.1], [f64::from(x.0), f64::from(x.1)])
            } else {
                ([f64::from(x.0), f64::from(x.1)], [f64::from(y.0) * 0.1, f64::from(y.1) * 0.1])
            };
            let bad = corner_mismatch(&aof, p, q);
            proptest::prop_assert!(bad.is_none(), "corner, lanes, point: {:?}", bad);
        }
    }

    proptest::proptest! {
        /// AOF_R16's four-corner evaluation gives `eval_point`'s values bit for bit, for
        /// both sides and both port-turn settings.
        #[test]
        fn r16_corners_match_eval_point(
            os in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            x in (0u32..360, 0u32..360),
            y in (0u32..21, 0u32..21),
            stern in proptest::bool::ANY,
            port_ok in proptest::bool::ANY,
        ) {
            let d = dom();
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let side = if stern { "stern" } else { "bow" };
            let aof = AofR16::new(&d, &e, os.2, 10.0, 18.0, side, port_ok).unwrap();
            let p = [f64::from(x.0), f64::from(x.1)];
            let q = [f64::from(y.0) * 0.1, f64::from(y.1) * 0.1];
            let bad = corner_mismatch(&aof, p, q);
            proptest::prop_assert!(bad.is_none(), "corner, lanes, point: {:?}", bad);
        }
    }

    proptest::proptest! {
        /// AOF_R13's and AOF_R14's four-corner evaluations give `eval_point`'s values
        /// bit for bit (both overtaking sides).
        #[test]
        fn r13_r14_corners_match_eval_point(
            os in (-200.0f64..200.0, -200.0f64..200.0),
            cn in (-200.0f64..200.0, -200.0f64..200.0, 0.0f64..360.0, 0.0f64..4.0),
            x in (0u32..360, 0u32..360),
            y in (0u32..21, 0u32..21),
            port in proptest::bool::ANY,
            tol in 10.0f64..200.0,
        ) {
            let d = dom();
            let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
            let side = if port { "port" } else { "starboard" };
            let r13 = AofR13::new(&d, &e, tol, 10.0, 18.0, side).unwrap();
            let r14 = AofR14::new(&d, &e, (os.0, os.1), (cn.0, cn.1), cn.3, tol, 10.0, 18.0)
                .unwrap();
            let p = [f64::from(x.0), f64::from(x.1)];
            let q = [f64::from(y.0) * 0.1, f64::from(y.1) * 0.1];
            let bad13 = corner_mismatch(&r13, p, q);
            proptest::prop_assert!(bad13.is_none(), "R13 corner, lanes, point: {:?}", bad13);
            let bad14 = corner_mismatch(&r14, p, q);
            proptest::prop_assert!(bad14.is_none(), "R14 corner, lanes, point: {:?}", bad14);
        }
    }

    #[test]
    fn m25_shape() {
        assert_eq!(m25(5.0, 10.0, 18.0), 0.0);
        assert_eq!(m25(10.0, 10.0, 18.0), 25.0);
        assert_eq!(m25(14.0, 10.0, 18.0), 62.5);
        assert_eq!(m25(18.5, 10.0, 18.0), 100.0);
    }

    #[test]
    fn init_checks() {
        let d = dom();
        let e = CpaEngine::new(0.0, 0.0, 0.0, 50.0, 180.0, 2.0);
        assert!(AofCpa::new(&d, &e, 20.0, 10.0).is_err());
        assert_eq!(
            AofR13::new(&d, &e, 120.0, 10.0, 18.0, "cpa")
                .unwrap_err()
                .to_string(),
            "Unable to init AOF_R13."
        );
        assert!(AofR16::new(&d, &e, 0.0, 10.0, 18.0, "unsure", true).is_err());
        let only_course: Domain = "course:0:359:360".parse().unwrap();
        assert!(AofCpa::new(&only_course, &e, 10.0, 18.0).is_err());
    }

    #[test]
    fn head_on_prefers_starboard() {
        // Contact 50 m ahead (slightly to port), reciprocal course, both at 2 m/s.
        let d = dom();
        let (os, cn) = ((0.0, 0.0), (-1.0, 50.0));
        let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, 180.0, 2.0);
        let f = AofR14::new(&d, &e, os, cn, 2.0, 120.0, 10.0, 18.0).unwrap();
        let star = f.eval_point(&[60.0, 2.0]);
        let port = f.eval_point(&[300.0, 2.0]);
        let ahead = f.eval_point(&[0.0, 2.0]);
        assert!(star > 100.0, "clear CPA plus bearing bonus: {star}");
        assert_eq!(port, 0.0, "a port turn passes the contact's starboard side");
        assert!(ahead < star);
    }

    #[test]
    fn give_way_stern_bans_crossing_the_bow() {
        // Contact 40 m off the starboard bow heading west at 1 m/s.
        let d = dom();
        let e = CpaEngine::new(0.0, 0.0, 30.0, 30.0, 270.0, 1.0);
        let f = AofR16::new(&d, &e, 0.0, 10.0, 18.0, "stern", true).unwrap();
        // Holding course north at full speed cuts ahead of it.
        assert!(e.crosses_bow(0.0, 2.0));
        assert_eq!(f.eval_point(&[0.0, 2.0]), 0.0);
        assert!(e.crosses_bow(10.0, 2.0));
        assert_eq!(f.eval_point(&[10.0, 2.0]), 0.0);
        // A hard starboard turn away from its track is allowed and clear.
        assert!(f.eval_point(&[120.0, 1.0]) > 90.0);
        // Heading north-east crosses astern of it: allowed.
        assert!(e.crosses_stern(45.0, 2.0));
        assert!(f.eval_point(&[45.0, 2.0]) > 0.0);
        // Without port turns: a port turn is banned even when it crosses astern.
        let strict = AofR16::new(&d, &e, 90.0, 10.0, 18.0, "stern", false).unwrap();
        assert!(e.crosses_stern(45.0, 2.0));
        assert_eq!(strict.eval_point(&[45.0, 2.0]), 0.0);
        // Bow submode: starboard turns that do not cross the bow are banned.
        let b = AofR16::new(&d, &e, 0.0, 10.0, 18.0, "bow", true).unwrap();
        assert_eq!(b.eval_point(&[120.0, 1.0]), 0.0);
    }

    #[test]
    fn overtaking_bans_the_wrong_side() {
        // Slow contact 40 m ahead, 5 m to starboard; pass it on its port side.
        let d = dom();
        let e = CpaEngine::new(0.0, 0.0, 5.0, 40.0, 0.0, 0.3);
        let f = AofR13::new(&d, &e, 120.0, 10.0, 18.0, "port").unwrap();
        // Veering to starboard passes on its starboard side, close: banned.
        assert!(e.passes_star(20.0, 2.0));
        assert_eq!(f.eval_point(&[20.0, 2.0]), 0.0);
        // Veering well to port passes clear on its port side.
        assert!(f.eval_point(&[330.0, 2.0]) >= 15.0);
    }

    #[test]
    fn stand_on_peaks_at_the_held_course_and_speed() {
        let d = dom();
        let core = BehaviorCore::new("BHV_AvdColregsV22", &d, &["course", "speed"]);
        let f = stand_on(&core, 90.0, 1.5).unwrap();
        let at = |c: u32, s: u32| f.eval(&[c, s]).unwrap();
        assert!((at(90, 15) - f.max_wt()).abs() < 1e-9);
        assert!(at(110, 15) < at(90, 15));
        assert!(at(90, 5) < at(90, 15));
    }
}
