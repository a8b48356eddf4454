//! The IvP solver against a brute-force argmax on random problems, and against the
//! reference solver's answers on the dumped problems of `shared/fixtures/ivp-problems`.

mod common;

use backseat_helm::bench_problems::dump::parse_dump;
use backseat_helm::ivp::IvpFunction;
use backseat_helm::solver::Solver;
use proptest::prelude::*;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn matches_brute_force(seed in any::<u64>(), dims in 1usize..=3, k in 1usize..=8) {
        let (domain, functions) = common::random_problem(seed, dims, k);
        for f in &functions {
            f.check_partition().unwrap();
        }
        let refs: Vec<&IvpFunction> = functions.iter().collect();
        let mut solver = Solver::new();
        let sol = solver.solve(&domain, &refs).unwrap().clone();
        let brute = common::brute_force(&domain, &functions);
        prop_assert!(close(sol.value, brute, 1e-9), "solver {} brute {}", sol.value, brute);
        // The reported decision really reaches the optimum.
        let at = common::objective(&domain, &functions, &sol.indices);
        prop_assert!(close(at, brute, 1e-9), "decision value {} brute {}", at, brute);
        // A reused solver gives the same answer.
        let again = solver.solve(&domain, &refs).unwrap();
        prop_assert_eq!(&sol.indices, &again.indices);
        // A hint changes nothing but speed: at the optimum, or anywhere else.
        let hinted = solver.solve_from(&domain, &refs, Some(&sol.indices)).unwrap();
        prop_assert_eq!(&sol.indices, &hinted.indices);
        let corner = vec![0u32; domain.len()];
        let hinted = solver.solve_from(&domain, &refs, Some(&corner)).unwrap();
        prop_assert_eq!(&sol.indices, &hinted.indices);
    }
}

#[test]
fn reference_dumps_give_the_reference_optimum() {
    let Some(dir) = common::fixture("ivp-problems") else {
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().is_some_and(|n| n != "params.txt"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 18, "expected the 18 configurations");
    let mut solver = Solver::new();
    let (mut total, mut same_decision) = (0, 0);
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let problems = parse_dump(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!problems.is_empty());
        for p in problems {
            let refs: Vec<&IvpFunction> = p.functions.iter().collect();
            let sol = solver.solve(&p.domain, &refs).unwrap();
            assert!(
                close(sol.value, p.value, 1e-9),
                "{} #{}: ours {} reference {}",
                p.config,
                p.index,
                sol.value,
                p.value
            );
            total += 1;
            let decided: Vec<(String, f64)> = p
                .domain
                .dims()
                .iter()
                .zip(&sol.values)
                .map(|(d, &v)| (d.name().to_string(), v))
                .collect();
            if decided
                .iter()
                .zip(&p.decision)
                .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).abs() < 1e-9)
            {
                same_decision += 1;
            }
        }
    }
    eprintln!("{same_decision}/{total} dumped problems: same decision as the reference");
    assert!(total > 200);
    // Ties are resolved in the reference's order for these problems (module docs of
    // solver::branch_and_bound), so every decision matches, not just every optimum.
    assert_eq!(same_decision, total);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Pieces that do not partition the domain (gaps, overlaps) are outside the
    /// contract, but the solver must still answer or fail cleanly, never panic.
    #[test]
    fn arbitrary_pieces_never_panic(seed in any::<u64>(), k in 1usize..=4) {
        use backseat_helm::ivp::{Domain, Piece};
        let mut rng = common::Rng::new(seed);
        let domain: Domain = "x:0:9:10 y:0:4:5".parse().unwrap();
        let functions: Vec<IvpFunction> = (0..k)
            .map(|_| {
                let pieces = (0..1 + rng.below(5))
                    .map(|_| {
                        let (x0, y0) = (rng.below(10) as u32, rng.below(5) as u32);
                        let (x1, y1) = (x0 + rng.below(10 - u64::from(x0)) as u32, y0 + rng.below(5 - u64::from(y0)) as u32);
                        Piece::new(vec![x0, y0], vec![x1, y1], vec![rng.unit() - 0.5, rng.unit()], rng.unit() * 50.0)
                    })
                    .collect::<Vec<_>>();
                IvpFunction::new(domain.clone(), pieces).unwrap()
            })
            .collect();
        let refs: Vec<&IvpFunction> = functions.iter().collect();
        let mut solver = Solver::new();
        if let Ok(sol) = solver.solve(&domain, &refs) {
            prop_assert!(sol.value.is_finite());
            prop_assert_eq!(sol.indices.len(), 2);
        }
    }
}
