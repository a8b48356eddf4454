//! The synthetic benchmark problems of `shared/bench/PROBLEMS.md`, generated exactly:
//! SplitMix64 seeds and draws (§3–4), ZAIC_PEAK + coupler functions and Reflector
//! functions (§5), priority weights set (§5 "Priority weight").
//!
//! The benchmark rebuilds every problem's functions on each repetition, so building
//! is kept lean: ZAIC functions are coupled as flat piece lists and turned into an
//! [`IvpFunction`] once, and Reflector functions hand their pieces over without a copy.

use crate::build::{couple_flat, Aof, FlatPieces};
use crate::build::{BuildError, Reflector, Segment, SplitMix64, ZaicPeak};
use crate::ivp::{Domain, IvpFunction};

/// The kind of functions in a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// ZAIC_PEAK functions coupled with OF_Coupler.
    Zaic,
    /// Reflector functions with 100 requested pieces.
    Refl100,
    /// Reflector functions with 1000 requested pieces.
    Refl1000,
}

impl Kind {
    /// The name used in configuration names.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Zaic => "zaic",
            Kind::Refl100 => "refl100",
            Kind::Refl1000 => "refl1000",
        }
    }

    /// The `kind_id` of the seed formula.
    pub fn id(self) -> u64 {
        match self {
            Kind::Zaic => 0,
            Kind::Refl100 => 1,
            Kind::Refl1000 => 2,
        }
    }

    /// The Reflector's requested piece count (0 for ZAIC).
    pub fn pieces(self) -> u32 {
        match self {
            Kind::Zaic => 0,
            Kind::Refl100 => 100,
            Kind::Refl1000 => 1000,
        }
    }
}

/// One benchmark configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// 2 (course, speed) or 3 (course, speed, depth).
    pub dim: u32,
    /// Functions per problem.
    pub k: u32,
    /// The function kind.
    pub kind: Kind,
}

impl Config {
    /// `<dim>D_<kind>_k<k>`, e.g. `2D_zaic_k2`.
    pub fn name(&self) -> String {
        format!("{}D_{}_k{}", self.dim, self.kind.name(), self.k)
    }

    /// The seed of problem `p`.
    pub fn seed(&self, p: u32) -> u64 {
        20_240_601
            + 100_000 * u64::from(self.dim)
            + 10_000 * self.kind.id()
            + 1000 * u64::from(self.k)
            + u64::from(p)
    }

    /// The problem domain.
    pub fn domain(&self) -> Result<Domain, BuildError> {
        let mut d = Domain::new();
        d.add("course", 0.0, 359.0, 360)?;
        d.add("speed", 0.0, 5.0, 26)?;
        if self.dim == 3 {
            d.add("depth", 0.0, 100.0, 101)?;
        }
        Ok(d)
    }
}

/// The 18 configurations, in the order of the reference table: dimension, then `k`,
/// then kind.
pub fn configurations() -> Vec<Config> {
    let mut out = Vec::with_capacity(18);
    for dim in [2, 3] {
        for k in [2, 4, 8] {
            for kind in [Kind::Zaic, Kind::Refl100, Kind::Refl1000] {
                out.push(Config { dim, k, kind });
            }
        }
    }
    out
}

/// One ZAIC_PEAK's drawn parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakDraw {
    /// Summit.
    pub summit: f64,
    /// Peak width.
    pub peakwidth: f64,
    /// Base width.
    pub basewidth: f64,
    /// Summit delta.
    pub summitdelta: f64,
}

/// The drawn parameters of one function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FunctionDraw {
    /// A coupled ZAIC function.
    Zaic {
        /// Priority weight.
        pwt: f64,
        /// Course ZAIC (value wrap on).
        course: PeakDraw,
        /// Speed ZAIC.
        speed: PeakDraw,
        /// Course weight in the course/speed coupling.
        w_crs: f64,
        /// Speed weight in the course/speed coupling.
        w_spd: f64,
        /// 3D only: depth ZAIC, depth weight, course/speed weight.
        depth: Option<(PeakDraw, f64, f64)>,
    },
    /// A Gaussian bump sampled by the Reflector.
    Refl {
        /// Priority weight.
        pwt: f64,
        /// Course centre and spread.
        c0: f64,
        /// Course spread.
        sc: f64,
        /// Speed centre.
        s0: f64,
        /// Speed spread.
        ss: f64,
        /// 3D only: depth centre and spread.
        depth: Option<(f64, f64)>,
    },
}

/// The parameter draws of problem `p` (PROBLEMS.md §4), in function order.
pub fn draw_problem(config: &Config, p: u32) -> Vec<FunctionDraw> {
    let mut r = SplitMix64::new(config.seed(p));
    let mut ri = |lo: i64, hi: i64| r.randint(lo, hi) as f64;
    let mut out = Vec::with_capacity(config.k as usize);
    for _ in 0..config.k {
        let f = match config.kind {
            Kind::Zaic => {
                let pwt = ri(1, 100);
                let course = PeakDraw {
                    summit: ri(0, 359),
                    peakwidth: ri(0, 30),
                    basewidth: ri(30, 180),
                    summitdelta: ri(0, 50),
                };
                let speed = PeakDraw {
                    summit: 0.2 * ri(0, 25),
                    peakwidth: 0.1 * ri(0, 10),
                    basewidth: 0.1 * ri(5, 30),
                    summitdelta: ri(0, 50),
                };
                let w_crs = ri(20, 80);
                let depth = (config.dim == 3).then(|| {
                    let d = PeakDraw {
                        summit: ri(0, 100),
                        peakwidth: ri(0, 20),
                        basewidth: ri(10, 100),
                        summitdelta: ri(0, 50),
                    };
                    let w_dep = ri(10, 50);
                    (d, w_dep, 100.0 - w_dep)
                });
                FunctionDraw::Zaic {
                    pwt,
                    course,
                    speed,
                    w_crs,
                    w_spd: 100.0 - w_crs,
                    depth,
                }
            }
            Kind::Refl100 | Kind::Refl1000 => {
                let pwt = ri(1, 100);
                let c0 = ri(0, 359);
                let sc = ri(20, 90);
                let s0 = 0.2 * ri(0, 25);
                let ss = 0.1 * ri(5, 25);
                let depth = (config.dim == 3).then(|| (ri(0, 100), ri(10, 50)));
                FunctionDraw::Refl {
                    pwt,
                    c0,
                    sc,
                    s0,
                    ss,
                    depth,
                }
            }
        };
        out.push(f);
    }
    out
}

/// A generated problem: its domain and its functions with priority weights set.
#[derive(Debug, Clone)]
pub struct GeneratedProblem {
    /// The problem domain.
    pub domain: Domain,
    /// The functions, coefficients before the priority weight, `pwt` set.
    pub functions: Vec<IvpFunction>,
}

/// Builds problem `p` of `config` (PROBLEMS.md §5).
pub fn build_problem(config: &Config, p: u32) -> Result<GeneratedProblem, BuildError> {
    let domain = config.domain()?;
    let draws = draw_problem(config, p);
    let mut functions = Vec::with_capacity(draws.len());
    let mut segs = Vec::new();
    for draw in &draws {
        let f = match *draw {
            FunctionDraw::Zaic {
                pwt,
                course,
                speed,
                w_crs,
                w_spd,
                depth,
            } => {
                let mut c = peak_pieces(&domain, "course", &course, true, &mut segs)?;
                let mut s = peak_pieces(&domain, "speed", &speed, false, &mut segs)?;
                let mut cs = couple_flat(&mut c, w_crs, &mut s, w_spd, true);
                if let Some((d, w_dep, w_cs)) = depth {
                    let mut dp = peak_pieces(&domain, "depth", &d, false, &mut segs)?;
                    cs = couple_flat(&mut cs, w_cs, &mut dp, w_dep, true);
                }
                let mut f = cs.into_function(domain.clone())?;
                f.set_pwt(pwt);
                f
            }
            FunctionDraw::Refl {
                pwt,
                c0,
                sc,
                s0,
                ss,
                depth,
            } => {
                let aof = Bump {
                    domain: &domain,
                    c0,
                    sc,
                    s0,
                    ss,
                    depth,
                };
                let mut r = Reflector::new(&aof);
                r.create_with(i64::from(config.kind.pieces()), 0, 0.0)?;
                let mut f = r.into_function(true)?;
                f.set_pwt(pwt);
                f
            }
        };
        functions.push(f);
    }
    Ok(GeneratedProblem { domain, functions })
}

/// A ZAIC_PEAK (utility 0..100) over one variable, as flat 1-D pieces.
fn peak_pieces(
    domain: &Domain,
    var: &str,
    d: &PeakDraw,
    wrap: bool,
    segs: &mut Vec<Segment>,
) -> Result<FlatPieces, BuildError> {
    let mut z = ZaicPeak::new(domain, var)?;
    z.set_params(
        d.summit,
        d.peakwidth,
        d.basewidth,
        d.summitdelta,
        0.0,
        100.0,
        0,
    )?;
    z.set_value_wrap(wrap);
    segs.clear();
    z.extract_segments(true, segs)?;
    let mut out = FlatPieces::with_capacity(1, segs.len());
    for s in segs.iter() {
        out.push(&[s.lo], &[s.hi], &[s.slope], s.intercept);
    }
    Ok(out)
}

/// The smooth bump the refl configurations sample (PROBLEMS.md §5 "refl").
struct Bump<'a> {
    domain: &'a Domain,
    c0: f64,
    sc: f64,
    s0: f64,
    ss: f64,
    depth: Option<(f64, f64)>,
}

impl Aof for Bump<'_> {
    fn domain(&self) -> &Domain {
        self.domain
    }

    fn eval_point(&self, v: &[f64]) -> f64 {
        let mut dc = (v[0] - self.c0).abs();
        if dc > 180.0 {
            dc = 360.0 - dc;
        }
        let ds = v[1] - self.s0;
        let mut q = dc * dc / (self.sc * self.sc) + ds * ds / (self.ss * self.ss);
        if let (Some((d0, sd)), Some(&d)) = (self.depth, v.get(2)) {
            let dd = d - d0;
            q += dd * dd / (sd * sd);
        }
        100.0 * (-0.5 * q).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configurations_and_seeds() {
        let c = configurations();
        assert_eq!(c.len(), 18);
        assert_eq!(c[0].name(), "2D_zaic_k2");
        assert_eq!(c[17].name(), "3D_refl1000_k8");
        assert_eq!(c[0].seed(0), 20_442_601);
        let r = Config {
            dim: 2,
            k: 2,
            kind: Kind::Refl100,
        };
        assert_eq!(r.seed(0), 20_452_601);
    }

    #[test]
    fn first_draws_match_params_txt() {
        // params.txt: problem 2D_zaic_k2 0: f0 pwt=33 crs(summit=146,pw=26,bw=175,sd=47)
        // spd(summit=2.2,pw=0.1,bw=2.7,sd=37) w_crs=54 w_spd=46.
        let d = draw_problem(&configurations()[0], 0);
        match d[0] {
            FunctionDraw::Zaic {
                pwt,
                course,
                speed,
                w_crs,
                w_spd,
                depth,
            } => {
                assert_eq!(pwt, 33.0);
                assert_eq!(
                    (
                        course.summit,
                        course.peakwidth,
                        course.basewidth,
                        course.summitdelta
                    ),
                    (146.0, 26.0, 175.0, 47.0)
                );
                assert!(
                    (speed.summit - 2.2).abs() < 1e-12 && (speed.basewidth - 2.7).abs() < 1e-12
                );
                assert_eq!((w_crs, w_spd, depth.is_none()), (54.0, 46.0, true));
            }
            _ => panic!("expected a zaic draw"),
        }
    }

    #[test]
    fn problems_build_as_partitions() {
        for c in configurations().iter().filter(|c| c.k == 2) {
            let p = build_problem(c, 0).unwrap();
            assert_eq!(p.functions.len(), 2);
            for f in &p.functions {
                assert!(f.pwt() >= 1.0);
                assert!((f.max_wt() - 100.0).abs() < 1e-9);
                if c.dim == 2 {
                    f.check_partition().unwrap();
                }
            }
        }
    }
}
