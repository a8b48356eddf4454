//! The builders reproduce the reference dumps (`shared/fixtures/ivp-problems/`):
//! for every dumped problem of every configuration, the generator's functions have the
//! same pieces in the same order, the same boxes, coefficients within 1e-9 (relative
//! where large) and the same priority weights (issue 2 acceptance).
//!
//! Skips with a message when the shared fixtures are not present.

use backseat_helm::bench_problems::dump::parse_dump;
use backseat_helm::bench_problems::generator::{build_problem, configurations};

mod common;
use common::shared_path as shared;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn generator_reproduces_every_dumped_problem() {
    let dir = shared().join("fixtures/ivp-problems");
    if !dir.is_dir() {
        eprintln!("skipping: {} not found", dir.display());
        return;
    }
    let mut checked = 0;
    for config in configurations() {
        let path = dir.join(format!("{}.txt", config.name()));
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(_) => {
                eprintln!("skipping {}: not found", path.display());
                continue;
            }
        };
        let dumped = parse_dump(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!dumped.is_empty(), "{} holds no problems", path.display());
        for d in &dumped {
            let tag = format!("{} p{}", d.config, d.index);
            assert_eq!(d.seed, config.seed(d.index), "{tag}: seed");
            let g = build_problem(&config, d.index).unwrap();
            assert_eq!(g.domain, d.domain, "{tag}: domain");
            assert_eq!(
                g.functions.len(),
                d.functions.len(),
                "{tag}: function count"
            );
            for (i, (gf, df)) in g.functions.iter().zip(&d.functions).enumerate() {
                assert_eq!(gf.pwt(), df.pwt(), "{tag} f{i}: pwt");
                assert_eq!(gf.len(), df.len(), "{tag} f{i}: piece count");
                for (j, (gp, dp)) in gf.pieces().zip(df.pieces()).enumerate() {
                    assert_eq!((gp.lo, gp.hi), (dp.lo, dp.hi), "{tag} f{i} piece {j}: box");
                    for (s, (a, b)) in gp.slopes.iter().zip(dp.slopes).enumerate() {
                        assert!(close(*a, *b), "{tag} f{i} piece {j} slope {s}: {a} vs {b}");
                    }
                    assert!(
                        close(gp.intercept, dp.intercept),
                        "{tag} f{i} piece {j} intercept: {} vs {}",
                        gp.intercept,
                        dp.intercept
                    );
                }
            }
            checked += 1;
        }
    }
    eprintln!("checked {checked} dumped problems");
}
