//! Criterion benchmarks of the IvP core on the synthetic problems of
//! `shared/bench/PROBLEMS.md`: building each configuration's functions, and solving
//! them (problem 0 of each configuration). `cargo bench -p backseat-helm`.
//! The full 21-problem table in the reference's shape comes from
//! `cargo run --release -p backseat-helm --example ivp-bench`.

use std::hint::black_box;

use backseat_helm::bench_problems::generator::{build_problem, configurations};
use backseat_helm::ivp::IvpFunction;
use backseat_helm::solver::Solver;
use criterion::{criterion_group, criterion_main, Criterion};

fn ivp(c: &mut Criterion) {
    let mut group = c.benchmark_group("ivp");
    group.sample_size(30);
    for config in configurations() {
        let name = config.name();
        group.bench_function(format!("build/{name}"), |b| {
            // With the grids, as the reference's build includes its PDMap grid.
            b.iter(|| {
                let problem = build_problem(&config, 0).expect("generator");
                for f in &problem.functions {
                    black_box(f.grid());
                }
                black_box(problem)
            })
        });
        let problem = build_problem(&config, 0).expect("generator");
        let refs: Vec<&IvpFunction> = problem.functions.iter().collect();
        let mut solver = Solver::new();
        group.bench_function(format!("solve/{name}"), |b| {
            b.iter(|| {
                black_box(
                    solver
                        .solve(&problem.domain, &refs)
                        .expect("solvable")
                        .value,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, ivp);
criterion_main!(benches);
