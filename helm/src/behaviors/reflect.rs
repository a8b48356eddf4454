//! Building a behaviour's objective with the Reflector (spec §3.6, §5.4 `build_info`):
//! the create string a behaviour hands the Reflector, and the build itself.
//!
//! The create string follows the reference: each `build_info` line is lower-cased and
//! put in *front* of the string so far, after the behaviour's own defaults, which were
//! set first in its constructor. So the Reflector reads the user's lines first and the
//! defaults last — a default `uniform_piece` therefore overrides a user's, as in the
//! reference (kept: missions tuned against pHelmIvP rely on what it really built). A
//! `build_info = clear` empties everything before it, the defaults included, so
//! `clear` followed by the mission's own lines replaces the layout.

//!
//! A contact behaviour builds its function every iteration from the same create string,
//! so [`reflect`] keeps the parameters parsed from the last few strings (per domain) and
//! reuses them: parsing is a pure function of the string and the domain.

use std::cell::RefCell;

use super::BehaviorCore;
use crate::build::{Aof, Reflector, ReflectorParams};
use crate::ivp::{Domain, IvpFunction};

/// How many (domain, create string) parses [`reflect`] keeps per thread.
const PARSED_KEPT: usize = 16;

/// A parse result kept by [`reflect`]: the domain, the string, and what parsing gave.
type Parsed = (Domain, String, Result<ReflectorParams, String>);

thread_local! {
    static PARSED: RefCell<Vec<Parsed>> = const { RefCell::new(Vec::new()) };
}

/// The Reflector parameters `create` sets on a fresh Reflector over `aof`, parsed once
/// per (domain, string) and then copied.
fn parsed_params<A: Aof + ?Sized>(aof: &A, create: &str) -> Result<ReflectorParams, String> {
    let domain = aof.domain();
    let hit = PARSED.with(|p| {
        p.borrow()
            .iter()
            .find(|(d, s, _)| s == create && d == domain)
            .map(|(_, _, r)| r.clone())
    });
    if let Some(r) = hit {
        return r;
    }
    let mut r = Reflector::new(aof);
    let parsed = r
        .set_params_str(create)
        .map(|()| r.params().clone())
        .map_err(|e| e.to_string());
    PARSED.with(|p| {
        let mut p = p.borrow_mut();
        if p.len() >= PARSED_KEPT {
            let _oldest = p.remove(0);
        }
        p.push((domain.clone(), create.to_string(), parsed.clone()));
    });
    parsed
}

/// The Reflector create string for `core` with the behaviour's `defaults` (in the order
/// its constructor set them).
pub fn build_info(core: &BehaviorCore, defaults: &[&str]) -> String {
    let mut s = String::new();
    for entry in defaults
        .iter()
        .map(|d| d.to_lowercase())
        .chain(core.params.build_info.iter().map(|b| b.to_lowercase()))
    {
        if entry == "clear" {
            s.clear();
            continue;
        }
        if s.is_empty() {
            s = entry;
        } else {
            s = format!("{entry} # {s}");
        }
    }
    s
}

/// Reflects `aof` with the create string `create` (plus any regions `extra` adds) and
/// extracts the function, normalised to 0..100 when `normalize`. The error text names
/// what went wrong (a bad create string, no pieces).
pub fn reflect<A: Aof + ?Sized>(
    aof: &A,
    create: &str,
    extra: impl FnOnce(&mut ReflectorParams),
    normalize: bool,
) -> Result<(IvpFunction, Vec<String>), String> {
    let mut r = Reflector::new(aof);
    *r.params_mut() = parsed_params(aof, create)?;
    extra(r.params_mut());
    r.build().map_err(|e| e.to_string())?;
    let warnings = r.warnings().to_vec();
    let f = r.into_function(normalize).map_err(|e| e.to_string())?;
    Ok((f, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ivp::Domain;

    #[test]
    fn kept_parses_are_the_parses() {
        use crate::build::Aof;
        struct Flat(Domain);
        impl Aof for Flat {
            fn domain(&self) -> &Domain {
                &self.0
            }
            fn eval_point(&self, _: &[f64]) -> f64 {
                1.0
            }
        }
        let a = Flat("course:0:359:360 speed:0:4:21".parse().unwrap());
        let b = Flat("course:0:359:360 speed:0:4:41".parse().unwrap());
        let fresh = |aof: &Flat, s: &str| {
            let mut r = Reflector::new(aof);
            r.set_params_str(s)
                .map(|()| r.params().clone())
                .map_err(|e| e.to_string())
        };
        let strings = [
            "uniform_piece=discrete@course:3,speed:3",
            "uniform_piece=discrete@course:6,speed:3 # refine_region=course:0:10,speed:0:4",
            "uniform_piece=discrete@course:3,speed:nine",
            "",
        ];
        // Twice over (the second round from the kept parses), on two domains, and more
        // strings than are kept so the oldest are dropped and parsed again.
        for round in 0..2 {
            for k in 0..(PARSED_KEPT + 3) {
                for aof in [&a, &b] {
                    let s = format!("{} # uniform_amount={}", strings[k % 4], k + 1);
                    assert_eq!(parsed_params(aof, &s), fresh(aof, &s), "round {round}: {s}");
                }
            }
        }
        let bad = parsed_params(&a, "uniform_amount=x");
        assert!(bad.is_err());
        assert_eq!(parsed_params(&a, "uniform_amount=x"), bad);
    }

    #[test]
    fn user_lines_go_in_front() {
        let d: Domain = "course:0:359:360 speed:0:4:21".parse().unwrap();
        let mut core = BehaviorCore::new("BHV_X", &d, &["course", "speed"]);
        assert_eq!(build_info(&core, &["A=1", "B=2"]), "b=2 # a=1");
        core.set_generic("build_info", "C=3").unwrap();
        assert_eq!(build_info(&core, &["A=1", "B=2"]), "c=3 # b=2 # a=1");
        core.set_generic("build_info", "clear").unwrap();
        assert_eq!(
            build_info(&core, &["A=1"]),
            "",
            "clear empties the defaults as well as the earlier lines"
        );
        core.set_generic("build_info", "uniform_piece=discrete@course:6,speed:3")
            .unwrap();
        assert_eq!(
            build_info(&core, &["uniform_piece=discrete@course:3,speed:3"]),
            "uniform_piece=discrete@course:6,speed:3",
            "after a clear the mission's layout is the only one"
        );
    }
}
