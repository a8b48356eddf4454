//! The closest-point-of-approach engine shared by every contact behaviour (spec §8.6,
//! §8.7.2; MOOS-IvP `CPAEngine`, the "CPX engine").
//!
//! [`CpaEngine::new`] fixes ownship's position and the contact's position, heading and
//! speed, and precomputes everything that does not depend on a candidate ownship
//! heading θ and speed v: the range, bearings, which side and end of the contact
//! ownship is on, the contact's speed toward ownship, the perpendicular (γ) and
//! along-track (ε) ranges. The per-candidate functions — CPA, rate of closure, bearing
//! rate, passing and crossing tests and distances — are then cheap to evaluate for the
//! thousands of (θ, v) points a Reflector samples.
//!
//! As in the reference, every quantity that depends on θ uses its integer part ⌊θ⌋ and
//! 360-entry cosine tables (quirk §8.7.8 item 7); the contact-side terms use exact
//! values; a cosine is exactly 0 where its angle is exactly 90° (and 270° for the
//! rate-of-closure table). The tables are built on first use only, so a behaviour that
//! needs only the CPA pays only for the CPA tables. The bearing-rate constant uses
//! π = 3.14159265359 as the reference does.
//!
//! Notation (spec §8.7.2): O ownship, C contact, h/v ownship heading/speed, ch/cv the
//! contact's, R = |O − C|. The "reverse" engine of a contact behaviour is the same type
//! built with the roles swapped (`CpaEngine::new(cnx, cny, osx, osy, osh, osv)`).

use std::sync::OnceLock;

use crate::geometry::angle::{angle180, angle360, deg_to_rad, rel_ang};

/// π as the reference's bearing-rate constant writes it.
#[allow(clippy::approx_constant)] // deliberately the reference's rounded value
const MPI: f64 = 3.14159265359;

/// Cosine and sine of every whole degree, shared by all engines.
fn trig() -> &'static [(f64, f64); 360] {
    static T: OnceLock<[(f64, f64); 360]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [(0.0, 0.0); 360];
        for (i, e) in t.iter_mut().enumerate() {
            let r = deg_to_rad(i as f64);
            *e = (r.cos(), r.sin());
        }
        t
    })
}

/// `relBearing`: bearing from `(x1,y1)` to `(x2,y2)` relative to heading `h1`, `[0,360)`.
pub fn rel_bearing(x1: f64, y1: f64, h1: f64, x2: f64, y2: f64) -> f64 {
    angle360(rel_ang(x1, y1, x2, y2) - h1)
}

/// The table index of a heading: normalised to `[0,360)`, then truncated.
fn ix(h: f64) -> usize {
    let h = if (0.0..360.0).contains(&h) {
        h
    } else {
        angle360(h)
    };
    if h.is_finite() {
        (h as usize).min(359)
    } else {
        0
    }
}

/// |angle180(a − b)| with the reference's one-wrap normalisation (inputs in range).
fn abs_delta(a: f64, b: f64) -> f64 {
    let mut d = a - b;
    if d > 180.0 {
        d -= 360.0;
    } else if d < -180.0 {
        d += 360.0;
    }
    d.abs()
}

/// cos of `delta` degrees, exactly 0 at 90°.
fn cos90(delta: f64) -> f64 {
    if delta == 90.0 {
        0.0
    } else {
        deg_to_rad(delta).cos()
    }
}

/// The CPA terms of one candidate heading ([`CpaEngine::cpa_row`]): what is left to
/// compute per candidate speed.
#[derive(Debug, Clone, Copy)]
pub struct CpaRow {
    thr: f64,
    k1_h: f64,
    k2_h: f64,
    closing: bool,
    cn_to_os_spd: f64,
    range: f64,
    stat_k1: f64,
    stat_k2: f64,
    k0: f64,
}

impl CpaRow {
    /// CPA distance at speed `osv` over `[0, tol]` seconds (see
    /// [`CpaEngine::eval_cpa`]).
    #[inline]
    pub fn cpa(&self, osv: f64, tol: f64) -> f64 {
        if self.closing {
            if osv > self.cn_to_os_spd && osv >= self.thr {
                return self.range;
            }
        } else if osv <= self.thr {
            return self.range;
        }
        let k2 = self.stat_k2 + (self.k2_h + osv) * osv;
        if k2 < 0.0 {
            return self.range;
        }
        let k1 = self.stat_k1 + self.k1_h * osv;
        let mut t = if k2 != 0.0 { k1 / (-2.0 * k2) } else { 0.0 };
        if t <= 0.0 {
            return self.range;
        }
        if t >= tol {
            t = tol;
        }
        let d2 = t * (k2 * t + k1) + self.k0;
        if d2 > 0.0 {
            d2.sqrt()
        } else {
            0.0
        }
    }
}

/// [`CpaRow::cpa`] for `N` (heading row, speed) lanes at once.
///
/// Written without branches: every lane computes every quantity, then the branches of
/// `cpa` become selections, so the compiler can evaluate two lanes per instruction (the
/// divide and square root that dominate cost the same for two lanes as for one). Each
/// lane performs exactly the operations `cpa` performs on the path it takes, so the
/// values are the same bit for bit (`tests::cpa_lanes_match_eval_cpa`); what is computed
/// for a path not taken (a division by 0, the root of a negative number) is discarded
/// and traps nothing.
#[inline(always)]
pub fn cpa_lanes<const N: usize>(rows: [CpaRow; N], speeds: [f64; N], tol: f64) -> [f64; N] {
    let mut out = [0.0; N];
    for k in 0..N {
        let r = &rows[k];
        let osv = speeds[k];
        let still_closing = (osv > r.cn_to_os_spd) & (osv >= r.thr);
        let still_opening = osv <= r.thr;
        let still = if r.closing {
            still_closing
        } else {
            still_opening
        };
        let terms = CpaTerms {
            stat_k1: r.stat_k1,
            stat_k2: r.stat_k2,
            k0: r.k0,
            range: r.range,
        };
        out[k] = cpa_branch_free(&terms, still, r.k1_h, r.k2_h, osv, tol);
    }
    out
}

/// The heading-independent terms of the CPA (the engine's, copied out).
#[derive(Debug, Clone, Copy)]
struct CpaTerms {
    stat_k1: f64,
    stat_k2: f64,
    k0: f64,
    range: f64,
}

/// One candidate's CPA without branches, once its "still" test (the path of `cpa`
/// that answers the range at once) is known: the lane of [`cpa_lanes`] and of
/// [`CpaTables::cpa_many`].
#[inline(always)]
fn cpa_branch_free(e: &CpaTerms, still: bool, k1_h: f64, k2_h: f64, osv: f64, tol: f64) -> f64 {
    let k2 = e.stat_k2 + (k2_h + osv) * osv;
    let k1 = e.stat_k1 + k1_h * osv;
    let q = k1 / (-2.0 * k2);
    let t = if k2 != 0.0 { q } else { 0.0 };
    let tc = if t >= tol { tol } else { t };
    let d2 = tc * (k2 * tc + k1) + e.k0;
    let root = d2.sqrt();
    let d = if d2 > 0.0 { root } else { 0.0 };
    if still | (k2 < 0.0) | (t <= 0.0) {
        e.range
    } else {
        d
    }
}

/// An engine's CPA tables, built ([`CpaEngine::cpa_tables`]): the same values as
/// [`CpaEngine::eval_cpa`] without its per-read "table built yet?" tests, for objectives
/// that sample thousands of candidates.
#[derive(Debug, Clone, Copy)]
pub struct CpaTables<'a> {
    engine: &'a CpaEngine,
    k1: &'a [f64; 360],
    k2: &'a [f64; 360],
    thr: &'a [f64; 360],
}

impl CpaTables<'_> {
    /// [`CpaEngine::cpa_row`] from the built tables.
    #[inline]
    pub fn row(&self, osh: f64) -> CpaRow {
        let i = ix(osh);
        self.engine.row_with(self.thr[i], self.k1[i], self.k2[i])
    }

    /// [`CpaEngine::eval_cpa`] from the built tables.
    #[inline]
    pub fn eval_cpa(&self, osh: f64, osv: f64, tol: f64) -> f64 {
        self.row(osh).cpa(osv, tol)
    }

    /// [`eval_cpa`](Self::eval_cpa) at four (heading, speed) candidates as lanes
    /// ([`cpa_lanes`]), for the four-corner evaluations.
    #[inline(always)]
    pub fn eval_cpa4(&self, osh: [f64; 4], osv: [f64; 4], tol: f64) -> [f64; 4] {
        let rows = [
            self.row(osh[0]),
            self.row(osh[1]),
            self.row(osh[2]),
            self.row(osh[3]),
        ];
        cpa_lanes(rows, osv, tol)
    }

    /// The CPA at many candidates, each given by its heading's table index (what
    /// [`heading_index`] gives for the heading) and its speed: `out[k]` is
    /// [`eval_cpa`](Self::eval_cpa) of candidate `k`, bit for bit
    /// (`tests::cpa_many_matches_eval_cpa`).
    ///
    /// Why it is faster than one `eval_cpa` per candidate: the table entries are read
    /// into runs of 64 candidates first, and then every candidate of a run goes
    /// through the same branch-free arithmetic as [`cpa_lanes`] in one plain loop over
    /// arrays, which the compiler turns into two-lane vector instructions (the divide
    /// and the square root that dominate cost the same for two lanes as for one). The
    /// engine's `closing` is the same for every candidate, so that choice is made once.
    pub fn cpa_many(&self, hix: &[u16], osv: &[f64], tol: f64, out: &mut [f64]) {
        assert!(hix.len() == out.len() && osv.len() == out.len());
        // Filled afresh for each run (a shorter last run reads only its own entries).
        let mut thr = [0.0; RUN];
        let mut k1_h = [0.0; RUN];
        let mut k2_h = [0.0; RUN];
        let runs = hix
            .chunks(RUN)
            .zip(osv.chunks(RUN))
            .zip(out.chunks_mut(RUN));
        for ((h, v), o) in runs {
            let n = o.len();
            for (k, &i) in h.iter().enumerate() {
                let i = usize::from(i);
                thr[k] = self.thr[i];
                k1_h[k] = self.k1[i];
                k2_h[k] = self.k2[i];
            }
            let t = (&thr[..n], &k1_h[..n], &k2_h[..n]);
            if self.engine.closing {
                cpa_run::<true>(self.engine, t, v, tol, o);
            } else {
                cpa_run::<false>(self.engine, t, v, tol, o);
            }
        }
    }
}

/// Candidates per run of [`CpaTables::cpa_many`]: the table entries of a run sit in
/// three arrays on the stack (1.5 KiB).
const RUN: usize = 64;

/// The table index of heading `osh` (normalised to `[0, 360)`, then truncated), as the
/// engine's CPA reads its tables; for [`CpaTables::cpa_many`].
pub fn heading_index(osh: f64) -> u16 {
    ix(osh) as u16
}

/// One run of [`CpaTables::cpa_many`]: [`cpa_lanes`]'s operations per candidate, for an
/// engine whose `closing` is `CLOSING`.
#[inline(always)]
fn cpa_run<const CLOSING: bool>(
    e: &CpaEngine,
    (thr, k1_h, k2_h): (&[f64], &[f64], &[f64]),
    osv: &[f64],
    tol: f64,
    out: &mut [f64],
) {
    // The engine's terms as a local copy: the engine holds its tables in cells, so the
    // compiler may not assume the stores to `out` leave its fields alone, and reading
    // them inside the loop would keep it from being vectorised.
    let terms = CpaTerms {
        stat_k1: e.stat_k1,
        stat_k2: e.stat_k2,
        k0: e.k0,
        range: e.range,
    };
    let cn_to_os_spd = e.cn_to_os_spd;
    let n = out.len();
    let (thr, k1_h, k2_h, osv) = (&thr[..n], &k1_h[..n], &k2_h[..n], &osv[..n]);
    for k in 0..n {
        let v = osv[k];
        let still = if CLOSING {
            (v > cn_to_os_spd) & (v >= thr[k])
        } else {
            v <= thr[k]
        };
        out[k] = cpa_branch_free(&terms, still, k1_h[k], k2_h[k], v, tol);
    }
}

type Table = OnceLock<Box<[f64; 360]>>;

/// Ownship/contact geometry for one instant (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct CpaEngine {
    osx: f64,
    osy: f64,
    cnx: f64,
    cny: f64,
    cnh: f64,
    cnv: f64,
    range: f64,
    k0: f64,
    stat_k1: f64,
    stat_k2: f64,
    cos_cnh: f64,
    sin_cnh: f64,
    rel_bng_cn_os: f64,
    abs_bng_os_cn: f64,
    theta_tn: f64,
    spd_cn_at_tangent: f64,
    tn_constant: f64,
    cn_to_os_spd: f64,
    closing: bool,
    on_contact: bool,
    on_bowline: bool,
    on_sternline: bool,
    on_beam: bool,
    fore: bool,
    aft: bool,
    port: bool,
    star: bool,
    theta_gam: f64,
    range_gam: f64,
    range_eps: f64,
    k1_t: Table,
    k2_t: Table,
    vthresh_t: Table,
    relbng_cos_t: Table,
    tn_cos_t: Table,
    gam_cos_t: Table,
    cnh_cos_t: Table,
}

impl CpaEngine {
    /// The engine for ownship at `(osx, osy)` and the contact at `(cnx, cny)` heading
    /// `cnh` at `cnv` (a negative speed counts as 0; the heading is normalised).
    pub fn new(osx: f64, osy: f64, cnx: f64, cny: f64, cnh: f64, cnv: f64) -> Self {
        let cnh = angle360(cnh);
        let cnv = cnv.max(0.0);
        let mut e = CpaEngine {
            osx,
            osy,
            cnx,
            cny,
            cnh,
            cnv,
            ..Default::default()
        };
        e.set_static();
        e
    }

    fn set_static(&mut self) {
        let (osx, osy, cnx, cny, cnh, cnv) =
            (self.osx, self.osy, self.cnx, self.cny, self.cnh, self.cnv);
        self.rel_bng_cn_os = rel_bearing(cnx, cny, cnh, osx, osy);
        self.abs_bng_os_cn = rel_ang(osx, osy, cnx, cny);
        self.theta_tn = angle360(self.abs_bng_os_cn + 90.0);
        let d = angle180(cnh - self.theta_tn).abs();
        self.spd_cn_at_tangent = if d == 90.0 {
            0.0
        } else {
            deg_to_rad(d).cos() * cnv
        };
        let r = deg_to_rad(cnh);
        self.cos_cnh = r.cos();
        self.sin_cnh = r.sin();
        self.stat_k2 = cnv * cnv;
        self.stat_k1 = -2.0 * osy * self.cos_cnh * cnv - 2.0 * osx * self.sin_cnh * cnv
            + 2.0 * cny * self.cos_cnh * cnv
            + 2.0 * cnx * self.sin_cnh * cnv;
        self.k0 = osy * osy + osx * osx - 2.0 * osy * cny - 2.0 * osx * cnx + cny * cny + cnx * cnx;
        self.range = self.k0.max(0.0).sqrt();
        self.on_contact = osx == cnx && osy == cny;
        let cn_to_os = rel_ang(cnx, cny, osx, osy);
        self.on_bowline = cn_to_os == cnh;
        self.on_sternline = !self.on_bowline && cn_to_os == angle360(cnh - 180.0);
        self.tn_constant = 360.0 / (2.0 * self.range * MPI);
        let rb = self.rel_bng_cn_os;
        if self.on_contact {
            (self.fore, self.aft, self.port, self.star) = (false, false, false, false);
        } else {
            self.fore = !(rb > 90.0 && rb < 270.0);
            self.aft = (90.0..=270.0).contains(&rb);
            self.port = rb == 0.0 || (180.0..360.0).contains(&rb);
            self.star = (0.0..=180.0).contains(&rb);
        }
        self.on_beam = self.on_contact || (self.fore && self.aft);
        self.theta_gam = if self.port {
            angle360(cnh + 90.0)
        } else {
            angle360(cnh - 90.0)
        };
        // Speed of the contact toward ownship.
        self.cn_to_os_spd = if rb == 90.0 {
            0.0
        } else {
            cnv * deg_to_rad(rb).cos()
        };
        self.closing = self.cn_to_os_spd > 0.0;
        // Perpendicular and along-track ranges.
        let mut rb180 = rb;
        if rb180 > 180.0 {
            rb180 -= 360.0;
        }
        let rb180 = rb180.abs();
        if rb180 == 0.0 || rb180 == 180.0 {
            self.range_gam = 0.0;
            self.range_eps = self.range;
        } else {
            let theta_b = 90.0 - rb180;
            self.range_gam = self.range * deg_to_rad(theta_b).cos();
            let eps2 = self.range * self.range - self.range_gam * self.range_gam;
            self.range_eps = eps2.max(0.0).sqrt();
        }
    }

    // ---- tables ---------------------------------------------------------------
    //
    // Each table entry has a formula (`*_val`); `*_at` reads the table when it has been
    // built (`prepare_*`) and evaluates the formula otherwise, so one-off evaluations at
    // the current heading cost no table and bulk evaluations cost one table each. Both
    // paths give the same value bit for bit.

    fn k1_val(&self, i: usize) -> f64 {
        self.k1_with(trig()[i])
    }

    fn k1_with(&self, (c, s): (f64, f64)) -> f64 {
        2.0 * c * self.osy + 2.0 * s * self.osx - 2.0 * c * self.cny - 2.0 * s * self.cnx
    }

    fn k2_val(&self, i: usize) -> f64 {
        self.k2_with(trig()[i])
    }

    fn k2_with(&self, (c, s): (f64, f64)) -> f64 {
        c * (-2.0 * self.cos_cnh * self.cnv) + s * (-2.0 * self.sin_cnh * self.cnv)
    }

    /// The heading-independent part of `vthresh`: the bearing β and the speed it is
    /// divided from.
    fn vthresh_beta(&self) -> (f64, f64) {
        if self.closing {
            (
                rel_ang(self.cnx, self.cny, self.osx, self.osy),
                self.cn_to_os_spd,
            )
        } else {
            (
                rel_ang(self.osx, self.osy, self.cnx, self.cny),
                -self.cn_to_os_spd,
            )
        }
    }

    fn vthresh_with((beta, s): (f64, f64), i: usize) -> f64 {
        let c = deg_to_rad(i as f64 - beta).cos();
        if c > 0.0001 {
            s / c
        } else {
            999.0
        }
    }

    fn vthresh_val(&self, i: usize) -> f64 {
        Self::vthresh_with(self.vthresh_beta(), i)
    }

    fn relbng_cos_val(&self, i: usize) -> f64 {
        let mut rb = self.abs_bng_os_cn - i as f64;
        if rb < 0.0 {
            rb += 360.0;
        } else if rb >= 360.0 {
            rb -= 360.0;
        }
        if rb == 90.0 || rb == 270.0 {
            0.0
        } else {
            deg_to_rad(rb).cos()
        }
    }

    fn tn_cos_val(&self, i: usize) -> f64 {
        cos90(abs_delta(i as f64, self.theta_tn))
    }

    fn gam_cos_val(&self, i: usize) -> f64 {
        cos90(abs_delta(i as f64, self.theta_gam))
    }

    fn cnh_cos_val(&self, i: usize) -> f64 {
        cos90(abs_delta(i as f64, self.cnh))
    }

    fn at(&self, cell: &Table, i: usize, f: fn(&Self, usize) -> f64) -> f64 {
        match cell.get() {
            Some(t) => t[i],
            None => f(self, i),
        }
    }

    fn build<'t>(&self, cell: &'t Table, f: fn(&Self, usize) -> f64) -> &'t [f64; 360] {
        cell.get_or_init(|| {
            let mut t = Box::new([0.0; 360]);
            for (i, e) in t.iter_mut().enumerate() {
                *e = f(self, i);
            }
            t
        })
    }

    fn k1_at(&self, i: usize) -> f64 {
        self.at(&self.k1_t, i, Self::k1_val)
    }
    fn k2_at(&self, i: usize) -> f64 {
        self.at(&self.k2_t, i, Self::k2_val)
    }
    fn vthresh_at(&self, i: usize) -> f64 {
        self.at(&self.vthresh_t, i, Self::vthresh_val)
    }
    fn relbng_cos_at(&self, i: usize) -> f64 {
        self.at(&self.relbng_cos_t, i, Self::relbng_cos_val)
    }
    fn tn_cos_at(&self, i: usize) -> f64 {
        self.at(&self.tn_cos_t, i, Self::tn_cos_val)
    }
    fn gam_cos_at(&self, i: usize) -> f64 {
        self.at(&self.gam_cos_t, i, Self::gam_cos_val)
    }
    fn cnh_cos_at(&self, i: usize) -> f64 {
        self.at(&self.cnh_cos_t, i, Self::cnh_cos_val)
    }

    /// Builds the tables of [`eval_cpa`](Self::eval_cpa), for evaluating many
    /// candidates.
    pub fn prepare_cpa(&self) {
        // The two trigonometric tables from one read of the shared sine/cosine table
        // (the entry formulas `k1_val`/`k2_val` each look it up).
        let t = trig();
        self.k1_t
            .get_or_init(|| Box::new(std::array::from_fn(|i| self.k1_with(t[i]))));
        self.k2_t
            .get_or_init(|| Box::new(std::array::from_fn(|i| self.k2_with(t[i]))));
        self.vthresh_table();
    }

    /// Builds the table of [`eval_roc`](Self::eval_roc) (360 cosines: only for the
    /// objectives that rate the closing speed of every candidate).
    pub fn prepare_roc(&self) {
        self.build(&self.relbng_cos_t, Self::relbng_cos_val);
    }

    /// The `vthresh` table, built on first use.
    fn vthresh_table(&self) -> &[f64; 360] {
        // β is the same for every entry: one `atan2` for the table instead of one per
        // heading (the entries are computed from the same β, so they are unchanged).
        self.vthresh_t.get_or_init(|| {
            let beta = self.vthresh_beta();
            let mut t = Box::new([0.0; 360]);
            for (i, e) in t.iter_mut().enumerate() {
                *e = Self::vthresh_with(beta, i);
            }
            t
        })
    }

    /// The CPA tables (built here if they were not, as
    /// [`prepare_cpa`](Self::prepare_cpa) builds them), for bulk evaluation that reads
    /// them without a "built yet?" test per read.
    pub fn cpa_tables(&self) -> CpaTables<'_> {
        self.prepare_cpa();
        CpaTables {
            engine: self,
            k1: self.build(&self.k1_t, Self::k1_val),
            k2: self.build(&self.k2_t, Self::k2_val),
            thr: self.vthresh_table(),
        }
    }

    /// Builds the tables of the bearing rate and of the crossing tests
    /// ([`bearing_rate`](Self::bearing_rate), [`crosses_bow`](Self::crosses_bow),
    /// [`crosses_stern`](Self::crosses_stern), [`crosses_bow_or_stern`](Self::crosses_bow_or_stern)).
    pub fn prepare_crossing(&self) {
        self.build(&self.tn_cos_t, Self::tn_cos_val);
        self.build(&self.gam_cos_t, Self::gam_cos_val);
    }

    /// Builds the tables of the passing tests and distances
    /// ([`passes_port`](Self::passes_port), [`passes_star`](Self::passes_star),
    /// [`passes_port_dist`](Self::passes_port_dist), ...) and of the crossing
    /// distances, which read the contact-heading table as well as the crossing tables.
    pub fn prepare_passing(&self) {
        self.prepare_crossing();
        self.build(&self.cnh_cos_t, Self::cnh_cos_val);
    }

    /// Builds every table (CPA, bearing rate, passing and crossing tests).
    pub fn prepare_all(&self) {
        self.prepare_cpa();
        self.prepare_roc();
        self.build(&self.tn_cos_t, Self::tn_cos_val);
        self.build(&self.gam_cos_t, Self::gam_cos_val);
        self.build(&self.cnh_cos_t, Self::cnh_cos_val);
    }

    // ---- static quantities ------------------------------------------------------

    /// Range R between ownship and contact.
    pub fn range(&self) -> f64 {
        self.range
    }
    /// Compass bearing from ownship to the contact.
    pub fn os_cn_abs_bng(&self) -> f64 {
        self.abs_bng_os_cn
    }
    /// Bearing of ownship relative to the contact's bow (the "contact angle").
    pub fn cn_os_rel_bng(&self) -> f64 {
        self.rel_bng_cn_os
    }
    /// Bearing of the contact relative to ownship heading `osh`.
    pub fn os_cn_rel_bng(&self, osh: f64) -> f64 {
        angle360(self.abs_bng_os_cn - osh)
    }
    /// The contact's speed toward ownship (s_c; positive = closing).
    pub fn cn_spd_in_os_pos(&self) -> f64 {
        self.cn_to_os_spd
    }
    /// Ownship is ahead of the contact's beam (`rb ≤ 90` or `≥ 270`).
    pub fn fore_of_contact(&self) -> bool {
        self.fore
    }
    /// Ownship is behind the contact's beam (`rb ∈ [90, 270]`).
    pub fn aft_of_contact(&self) -> bool {
        self.aft
    }
    /// Ownship is on the contact's port side (`rb ∈ [180, 360)` or exactly 0).
    pub fn port_of_contact(&self) -> bool {
        self.port
    }
    /// Ownship is on the contact's starboard side (`rb ∈ [0, 180]`).
    pub fn starboard_of_contact(&self) -> bool {
        self.star
    }
    /// Ownship and contact are at the same point.
    pub fn os_on_contact(&self) -> bool {
        self.on_contact
    }
    /// Ownship is exactly on the contact's bow line.
    pub fn os_on_bowline(&self) -> bool {
        self.on_bowline
    }
    /// Ownship is exactly on the contact's stern line.
    pub fn os_on_sternline(&self) -> bool {
        self.on_sternline
    }
    /// Ownship is on the contact's beam (or on the contact).
    pub fn os_on_beam(&self) -> bool {
        self.on_beam
    }
    /// γ: ownship's distance from the contact's bow–stern line.
    pub fn range_gamma(&self) -> f64 {
        self.range_gam
    }
    /// ε: ownship's distance from the contact's beam line.
    pub fn range_epsilon(&self) -> f64 {
        self.range_eps
    }

    // ---- per-candidate functions ----------------------------------------------

    /// CPA distance for ownship on heading `osh` at `osv` over `[0, tol]` seconds
    /// (evaluation order of §8.7.2: the "range not decreasing" shortcut, then the closed
    /// form).
    #[inline]
    pub fn eval_cpa(&self, osh: f64, osv: f64, tol: f64) -> f64 {
        self.cpa_row(osh).cpa(osv, tol)
    }

    /// The heading-dependent terms of [`eval_cpa`](Self::eval_cpa) for heading `osh`,
    /// read from the tables once, so that a Reflector sampling many speeds on one
    /// heading pays the table reads once per heading. `eval_cpa` itself goes through it,
    /// so the two give the same value by construction.
    #[inline]
    pub fn cpa_row(&self, osh: f64) -> CpaRow {
        let i = ix(osh);
        self.row_with(self.vthresh_at(i), self.k1_at(i), self.k2_at(i))
    }

    #[inline]
    fn row_with(&self, thr: f64, k1_h: f64, k2_h: f64) -> CpaRow {
        CpaRow {
            thr,
            k1_h,
            k2_h,
            closing: self.closing,
            cn_to_os_spd: self.cn_to_os_spd,
            range: self.range,
            stat_k1: self.stat_k1,
            stat_k2: self.stat_k2,
            k0: self.k0,
        }
    }

    /// Time of the CPA over `[0, tol]`, 0 when the range is not decreasing.
    pub fn eval_time_cpa(&self, osh: f64, osv: f64, tol: f64) -> f64 {
        let i = ix(osh);
        let thr = self.vthresh_at(i);
        if (self.closing && osv >= thr) || (!self.closing && osv <= thr) {
            return 0.0;
        }
        let k2 = self.stat_k2 + (self.k2_at(i) + osv) * osv;
        if k2 < 0.0 {
            return 0.0;
        }
        let k1 = self.stat_k1 + self.k1_at(i) * osv;
        let t = if k2 != 0.0 { k1 / (-2.0 * k2) } else { 0.0 };
        t.clamp(0.0, tol.max(0.0))
    }

    /// Rate of closure (m/s, positive = closing) for ownship on `osh` at `osv`.
    pub fn eval_roc(&self, osh: f64, osv: f64) -> f64 {
        self.relbng_cos_at(ix(osh)) * osv + self.cn_to_os_spd
    }

    /// The smallest and largest rate of closure over `clicks` evenly spaced headings
    /// at speed `speed` (the reference's `minMaxROC`).
    pub fn min_max_roc(&self, speed: f64, clicks: f64) -> (f64, f64) {
        let step = 360.0 / clicks.max(1.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut h = 0.0;
        while h < 360.0 {
            let r = self.eval_roc(h, speed);
            lo = lo.min(r);
            hi = hi.max(r);
            h += step;
        }
        (lo, hi)
    }

    /// Bearing rate (deg/s; positive = the bearing to the contact turns clockwise).
    pub fn bearing_rate(&self, osh: f64, osv: f64) -> f64 {
        let os_at_tangent = self.tn_cos_at(ix(osh)) * -osv;
        (os_at_tangent + self.spd_cn_at_tangent) * self.tn_constant
    }

    /// Ownship's speed component along the contact's heading.
    pub fn os_speed_in_cn_heading(&self, osh: f64, osv: f64) -> f64 {
        self.cnh_cos_at(ix(osh)) * osv
    }

    /// Ownship's speed component toward the contact's bow–stern line.
    pub fn os_speed_gamma(&self, osh: f64, osv: f64) -> f64 {
        self.gam_cos_at(ix(osh)) * osv
    }

    fn eps_speed(&self, osh: f64, osv: f64) -> f64 {
        let u = self.cnh_cos_at(ix(osh)) * osv;
        if self.aft {
            u - self.cnv
        } else {
            self.cnv - u
        }
    }

    /// Ownship will cross the contact's beam line.
    pub fn passes_port_or_star(&self, osh: f64, osv: f64) -> bool {
        self.on_beam || self.eps_speed(osh, osv) > 0.0
    }

    /// Ownship will pass the contact on the contact's port side.
    pub fn passes_port(&self, osh: f64, osv: f64) -> bool {
        if self.on_contact || !self.passes_port_or_star(osh, osv) {
            return false;
        }
        if self.aft && self.fore {
            return self.port;
        }
        if self.aft {
            self.bearing_rate(osh, osv) > 0.0
        } else {
            self.bearing_rate(osh, osv) < 0.0
        }
    }

    /// Ownship will pass the contact on the contact's starboard side.
    pub fn passes_star(&self, osh: f64, osv: f64) -> bool {
        !self.on_contact && self.passes_port_or_star(osh, osv) && !self.passes_port(osh, osv)
    }

    fn passes_dist(&self, osh: f64, osv: f64, to_port: bool) -> f64 {
        let (same, other) = if to_port {
            (self.port, self.star)
        } else {
            (self.star, self.port)
        };
        if self.on_contact || (self.on_beam && other) {
            return -1.0;
        }
        if self.on_beam && same {
            return self.range;
        }
        let e = self.eps_speed(osh, osv);
        if e <= 0.0 {
            return -1.0;
        }
        let t = self.range_eps / e;
        let g = t * self.gam_cos_at(ix(osh)) * osv;
        let mut d = -1.0;
        if same && g <= self.range_gam {
            d = self.range_gam - g;
        }
        if other && g > self.range_gam {
            d = g - self.range_gam;
        }
        if d > 0.0 {
            d
        } else {
            -1.0
        }
    }

    /// Lateral clearance when passing the contact's port side, −1 when not.
    pub fn passes_port_dist(&self, osh: f64, osv: f64) -> f64 {
        self.passes_dist(osh, osv, true)
    }

    /// Lateral clearance when passing the contact's starboard side, −1 when not.
    pub fn passes_star_dist(&self, osh: f64, osv: f64) -> f64 {
        self.passes_dist(osh, osv, false)
    }

    /// Ownship will reach the contact's track line.
    pub fn crosses_bow_or_stern(&self, osh: f64, osv: f64) -> bool {
        if self.on_contact || self.on_bowline || self.on_sternline {
            return true;
        }
        osv > 0.0 && self.gam_cos_at(ix(osh)) > 0.00001
    }

    /// Ownship will cross ahead of the contact (true on the stern line, quirk).
    pub fn crosses_bow(&self, osh: f64, osv: f64) -> bool {
        if self.on_sternline {
            return true;
        }
        if osv <= 0.0 || self.gam_cos_at(ix(osh)) <= 0.0 {
            return false;
        }
        let br = self.bearing_rate(osh, osv);
        if self.port {
            br >= 0.0
        } else {
            br <= 0.0
        }
    }

    /// Ownship will cross behind the contact (true on the stern line).
    pub fn crosses_stern(&self, osh: f64, osv: f64) -> bool {
        if self.on_sternline {
            return true;
        }
        if osv <= 0.0 || self.gam_cos_at(ix(osh)) <= 0.0 {
            return false;
        }
        let br = self.bearing_rate(osh, osv);
        if self.port {
            br <= 0.0
        } else {
            br >= 0.0
        }
    }

    fn cross_parts(&self, osh: f64, osv: f64) -> Option<(f64, f64)> {
        let g = self.gam_cos_at(ix(osh)) * osv;
        if g <= 0.0 {
            return None;
        }
        let t = self.range_gam / g;
        Some((t * self.cnv, t * self.cnh_cos_at(ix(osh)) * osv))
    }

    /// Distance ahead of the contact at which ownship crosses its track line, −1 when
    /// it does not cross ahead.
    pub fn crosses_bow_dist(&self, osh: f64, osv: f64) -> f64 {
        if self.on_bowline {
            return self.range;
        }
        if self.on_sternline || self.on_contact {
            return -1.0;
        }
        let Some((cn_run, os_run)) = self.cross_parts(osh, osv) else {
            return -1.0;
        };
        let mut d = os_run - cn_run;
        if self.fore {
            d += self.range_eps;
        } else {
            d -= self.range_eps;
        }
        if d > 0.0 {
            d
        } else {
            -1.0
        }
    }

    /// Distance behind the contact at which ownship crosses its track line, −1 when it
    /// does not cross behind.
    pub fn crosses_stern_dist(&self, osh: f64, osv: f64) -> f64 {
        if self.on_sternline {
            return self.range;
        }
        if self.on_bowline || self.on_contact {
            return -1.0;
        }
        let Some((cn_run, os_run)) = self.cross_parts(osh, osv) else {
            return -1.0;
        };
        let mut d = cn_run;
        if self.fore {
            d -= self.range_eps;
        } else {
            d += self.range_eps;
        }
        d -= os_run;
        if d > 0.0 {
            d
        } else {
            -1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brute-force CPA over [0, tol] by sampling.
    fn brute(
        e: &CpaEngine,
        os: (f64, f64),
        cn: (f64, f64, f64, f64),
        h: f64,
        v: f64,
        tol: f64,
    ) -> f64 {
        let _ = e;
        let (vx, vy) = (v * deg_to_rad(h).sin(), v * deg_to_rad(h).cos());
        let (wx, wy) = (cn.3 * deg_to_rad(cn.2).sin(), cn.3 * deg_to_rad(cn.2).cos());
        let mut best = f64::INFINITY;
        for k in 0..=20000 {
            let t = tol * k as f64 / 20000.0;
            let dx = (cn.0 + wx * t) - (os.0 + vx * t);
            let dy = (cn.1 + wy * t) - (os.1 + vy * t);
            best = best.min(dx.hypot(dy));
        }
        best
    }

    #[test]
    fn head_on_cpa_and_sides() {
        // Contact 100 m north heading south at 2; ownship heading north.
        let e = CpaEngine::new(0.0, 0.0, 0.0, 100.0, 180.0, 2.0);
        assert_eq!(e.range(), 100.0);
        assert!(e.os_on_bowline());
        assert!(e.fore_of_contact() && !e.aft_of_contact());
        assert!(e.port_of_contact(), "rb = 0 counts as port");
        assert!(e.starboard_of_contact());
        assert!((e.cn_spd_in_os_pos() - 2.0).abs() < 1e-12);
        assert!(e.eval_cpa(0.0, 2.0, 120.0).abs() < 1e-9, "collision course");
        // Standing still: the contact runs over ownship after 50 s.
        assert!(e.eval_cpa(0.0, 0.0, 120.0).abs() < 1e-9);
        // Short horizon: after 10 s at 2+2 m/s the range is 60.
        assert!((e.eval_cpa(0.0, 2.0, 10.0) - 60.0).abs() < 1e-9);
        // Heading away faster than the contact: the range never shrinks below ... the
        // current range minus nothing: opening at 1 m/s.
        assert_eq!(e.eval_cpa(180.0, 3.0, 120.0), 100.0);
        assert!((e.eval_roc(0.0, 2.0) - 4.0).abs() < 1e-12);
        assert!((e.eval_roc(180.0, 3.0) + 1.0).abs() < 1e-12);
        let (lo, hi) = e.min_max_roc(3.0, 360.0);
        assert!((lo + 1.0).abs() < 1e-9 && (hi - 5.0).abs() < 1e-9);
    }

    #[test]
    fn crossing_geometry() {
        // Contact at (0,100) heading east at 2; ownship at origin, port of its track
        // (ownship is south of an east-bound contact: on its starboard side).
        let e = CpaEngine::new(0.0, 0.0, 0.0, 100.0, 90.0, 2.0);
        assert!(e.starboard_of_contact() && !e.port_of_contact());
        assert!(e.os_on_beam(), "rb = 90: fore and aft both");
        assert!((e.range_gamma() - 100.0).abs() < 1e-9);
        assert!(e.range_epsilon().abs() < 1e-6);
        // Steering north-east at 4 m/s crosses ahead of the contact's bow.
        assert!(e.crosses_bow_or_stern(45.0, 4.0));
        assert!(!e.crosses_bow_or_stern(180.0, 4.0));
        let d = e.crosses_bow_dist(45.0, 4.0);
        // t = 100/(4 cos45) = 35.36 s; ownship east run = 100; contact run = 70.7.
        assert!(
            (d - (100.0 - 2.0 * 100.0 / (4.0 * deg_to_rad(45.0).cos()))).abs() < 1e-6,
            "{d}"
        );
        assert!(e.crosses_bow(45.0, 4.0));
        // Going north-west: behind the contact.
        assert!(e.crosses_stern(315.0, 4.0));
        assert!(e.crosses_stern_dist(315.0, 4.0) > 0.0);
        assert_eq!(e.crosses_bow_dist(315.0, 4.0), -1.0);
    }

    #[test]
    fn passing_sides() {
        // Ownship 50 m behind and 20 m to port of a north-bound contact at 1 m/s.
        let e = CpaEngine::new(-20.0, -50.0, 0.0, 0.0, 0.0, 1.0);
        assert!(e.aft_of_contact() && e.port_of_contact());
        // Overtaking straight north at 3 m/s passes on the contact's port side.
        assert!(e.passes_port_or_star(0.0, 3.0));
        assert!(e.passes_port(0.0, 3.0));
        assert!(!e.passes_star(0.0, 3.0));
        assert!((e.passes_port_dist(0.0, 3.0) - 20.0).abs() < 1e-6);
        assert_eq!(e.passes_star_dist(0.0, 3.0), -1.0);
        // Slower than the contact: never passes.
        assert!(!e.passes_port_or_star(0.0, 0.5));
        // Passing up the contact's port side from astern, the bearing to it swings
        // clockwise (from ahead toward the starboard beam).
        assert!(e.bearing_rate(0.0, 3.0) > 0.0);
    }

    #[test]
    fn tables_give_the_formula_values() {
        let lazy = CpaEngine::new(3.0, -7.0, 50.0, 80.0, 200.0, 1.5);
        let eager = lazy.clone();
        eager.prepare_all();
        for h in 0..360 {
            let h = f64::from(h) + 0.25;
            assert_eq!(lazy.eval_cpa(h, 1.2, 60.0), eager.eval_cpa(h, 1.2, 60.0));
            assert_eq!(lazy.eval_roc(h, 1.2), eager.eval_roc(h, 1.2));
            assert_eq!(lazy.bearing_rate(h, 1.2), eager.bearing_rate(h, 1.2));
            assert_eq!(
                lazy.crosses_bow_dist(h, 1.2),
                eager.crosses_bow_dist(h, 1.2)
            );
            assert_eq!(
                lazy.passes_star_dist(h, 1.2),
                eager.passes_star_dist(h, 1.2)
            );
        }
    }

    #[test]
    fn truncates_candidate_headings() {
        let e = CpaEngine::new(0.0, 0.0, 50.0, 80.0, 200.0, 1.5);
        assert_eq!(e.eval_cpa(33.9, 2.0, 60.0), e.eval_cpa(33.0, 2.0, 60.0));
        assert_eq!(e.eval_cpa(-327.0, 2.0, 60.0), e.eval_cpa(33.0, 2.0, 60.0));
    }

    /// `eval_cpa` as it was written before the row and lane forms: branches, and the
    /// tables read per call.
    fn eval_cpa_branchy(e: &CpaEngine, osh: f64, osv: f64, tol: f64) -> f64 {
        let i = ix(osh);
        let thr = e.vthresh_at(i);
        if e.closing {
            if osv > e.cn_to_os_spd && osv >= thr {
                return e.range;
            }
        } else if osv <= thr {
            return e.range;
        }
        let k2 = e.stat_k2 + (e.k2_at(i) + osv) * osv;
        if k2 < 0.0 {
            return e.range;
        }
        let k1 = e.stat_k1 + e.k1_at(i) * osv;
        let mut t = if k2 != 0.0 { k1 / (-2.0 * k2) } else { 0.0 };
        if t <= 0.0 {
            return e.range;
        }
        if t >= tol {
            t = tol;
        }
        let d2 = t * (k2 * t + k1) + e.k0;
        if d2 > 0.0 {
            d2.sqrt()
        } else {
            0.0
        }
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    proptest! {
        /// The row, table and lane forms give the branchy form's values bit for bit,
        /// including at the thresholds where the branches switch (speed 0, the
        /// contact's closing speed, the heading's `vthresh`) and a horizon cut short.
        #[test]
        fn cpa_many_matches_eval_cpa(
            ox in -300.0f64..300.0, oy in -300.0f64..300.0,
            cx in -300.0f64..300.0, cy in -300.0f64..300.0,
            ch in 0.0f64..360.0, cv in 0.0f64..5.0,
            cands in proptest::collection::vec((-30.0f64..400.0, 0.0f64..5.0, 0u8..5), 0..150),
            tol in 0.5f64..200.0,
        ) {
            let fresh = CpaEngine::new(ox, oy, cx, cy, ch, cv);
            let e = fresh.clone();
            let t = e.cpa_tables();
            let mut h = Vec::new();
            let mut v = Vec::new();
            for &(hs, vs, pick) in &cands {
                // Whole and fractional headings, some outside [0, 360); random speeds
                // and the values where a branch of `cpa` switches.
                let hd = if pick % 2 == 0 { hs.floor() } else { hs };
                h.push(hd);
                v.push(match pick {
                    0 => 0.0,
                    1 => e.cn_to_os_spd,
                    2 => e.vthresh_at(ix(hd)),
                    _ => vs,
                });
            }
            let hix: Vec<u16> = h.iter().map(|&x| heading_index(x)).collect();
            let mut got = vec![f64::NAN; h.len()];
            t.cpa_many(&hix, &v, tol, &mut got);
            for k in 0..h.len() {
                let want = eval_cpa_branchy(&fresh, h[k], v[k], tol);
                prop_assert!(same(got[k], want), "candidate {} {} vs {}", k, got[k], want);
            }
        }

        #[test]
        fn cpa_lanes_match_eval_cpa(
            ox in -300.0f64..300.0, oy in -300.0f64..300.0,
            cx in -300.0f64..300.0, cy in -300.0f64..300.0,
            ch in 0.0f64..360.0, cv in 0.0f64..5.0,
            hs in proptest::collection::vec(0u32..360, 4),
            vs in proptest::collection::vec(0.0f64..5.0, 4),
            pick in proptest::collection::vec(0u8..5, 4),
            tol in 0.5f64..200.0,
        ) {
            let fresh = CpaEngine::new(ox, oy, cx, cy, ch, cv);
            let e = fresh.clone();
            let t = e.cpa_tables();
            let mut rows = [e.cpa_row(0.0); 4];
            let mut speeds = [0.0; 4];
            for k in 0..4 {
                let h = f64::from(hs[k]);
                rows[k] = t.row(h);
                // Random speeds and the values where a branch of `cpa` switches.
                speeds[k] = match pick[k] {
                    0 => 0.0,
                    1 => e.cn_to_os_spd,
                    2 => e.vthresh_at(ix(h)),
                    _ => vs[k],
                };
            }
            let lanes = cpa_lanes(rows, speeds, tol);
            for k in 0..4 {
                let h = f64::from(hs[k]);
                // The untabled engine computes the same entries by formula.
                let want = eval_cpa_branchy(&fresh, h, speeds[k], tol);
                prop_assert!(same(lanes[k], want), "lane {} {} vs {}", k, lanes[k], want);
                prop_assert!(same(t.eval_cpa(h, speeds[k], tol), want));
                prop_assert!(same(e.eval_cpa(h, speeds[k], tol), want));
                prop_assert!(same(fresh.eval_cpa(h, speeds[k], tol), want));
            }
        }

        #[test]
        fn cpa_matches_brute_force(
            ox in -200.0f64..200.0, oy in -200.0f64..200.0,
            cx in -200.0f64..200.0, cy in -200.0f64..200.0,
            ch in 0u32..360, cv in 0.0f64..4.0,
            h in 0u32..360, v in 0.0f64..4.0, tol in 1.0f64..200.0,
        ) {
            let e = CpaEngine::new(ox, oy, cx, cy, f64::from(ch), cv);
            let c = e.eval_cpa(f64::from(h), v, tol);
            let b = brute(&e, (ox, oy), (cx, cy, f64::from(ch), cv), f64::from(h), v, tol);
            prop_assert!(c >= -1e-9 && c <= e.range() + 1e-9);
            prop_assert!((c - b).abs() < 0.05 + 1e-3 * b, "cpa {} brute {}", c, b);
        }

        #[test]
        fn never_panics(vals in proptest::collection::vec(-1e6f64..1e6, 8)) {
            let e = CpaEngine::new(vals[0], vals[1], vals[2], vals[3], vals[4], vals[5]);
            let _ = e.eval_cpa(vals[6], vals[7], 60.0);
            let _ = e.crosses_bow_dist(vals[6], vals[7]);
            let _ = e.passes_port_dist(vals[6], vals[7]);
            let _ = e.eval_cpa(f64::NAN, 1.0, 60.0);
        }
    }
}
