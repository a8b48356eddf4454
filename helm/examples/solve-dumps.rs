//! Times the solver on the reference dumps (`shared/fixtures/ivp-problems`): for each
//! configuration, the median over problems of the median of 7 solves.
//! `cargo run --release -p backseat-helm --example solve-dumps [DIR]`; `CONFIG=NAME` keeps
//! only matching configurations, `VERBOSE=1` prints per-problem search statistics.

use std::time::Instant;

use backseat_helm::bench_problems::dump::parse_dump;
use backseat_helm::ivp::IvpFunction;
use backseat_helm::solver::Solver;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let dir = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/fixtures/ivp-problems"
        )
        .into()
    });
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("dump directory")
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().is_some_and(|n| n != "params.txt"))
        .collect();
    files.sort();
    let mut solver = Solver::new();
    println!("| config | problems | solve µs (median) | nodes | leaves |");
    println!("|---|---|---|---|---|");
    for path in files {
        if let Ok(only) = std::env::var("CONFIG") {
            if !path.to_string_lossy().contains(&only) {
                continue;
            }
        }
        let problems = parse_dump(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut times = Vec::new();
        let mut nodes = Vec::new();
        let mut leaves = Vec::new();
        for p in &problems {
            let refs: Vec<&IvpFunction> = p.functions.iter().collect();
            let mut reps = Vec::new();
            for _ in 0..7 {
                let t = Instant::now();
                let s = solver.solve(&p.domain, &refs).unwrap();
                std::hint::black_box(s.value);
                reps.push(t.elapsed().as_secs_f64() * 1e6);
            }
            let s = solver.solve(&p.domain, &refs).unwrap();
            nodes.push(s.stats.nodes as f64);
            if std::env::var_os("VERBOSE").is_some() {
                eprintln!(
                    "{} #{} seed/opt {:.4} nodes {} bounds {} leaves {}",
                    p.config,
                    p.index,
                    s.stats.seed / s.value,
                    s.stats.nodes,
                    s.stats.bound_queries,
                    s.stats.leaves
                );
            }
            leaves.push(s.stats.leaves as f64);
            times.push(median(&mut reps));
        }
        println!(
            "| {} | {} | {:.1} | {} | {} |",
            problems[0].config,
            problems.len(),
            median(&mut times),
            median(&mut nodes),
            median(&mut leaves)
        );
    }
}
