//! The IvP benchmark of `shared/bench/PROBLEMS.md`: for each of the 18 configurations,
//! build the functions of 21 problems and solve them, 7 times each, and print the
//! reference's table shape (median over problems of the per-problem median).
//!
//! `cargo run --release -p backseat-helm --example ivp-bench [-- --problems P --reps R --only NAME]`
//!
//! "Build" includes each function's grid, as the reference's build includes its PDMap
//! grid. (The helm builds a grid on first use, so a one-function solve never makes
//! one; here every problem has several functions and each solve would.)
//!
//! When `shared/bench/REFERENCE.md` is beside the workspace (or under
//! `$BACKSEAT_SHARED`), a second table puts our medians next to the reference's.

use std::path::PathBuf;
use std::time::Instant;

use backseat_helm::bench_problems::generator::{build_problem, configurations};
use backseat_helm::ivp::IvpFunction;
use backseat_helm::solver::Solver;

struct Row {
    name: String,
    pieces: usize,
    build: f64,
    solve: f64,
    p10: f64,
    p90: f64,
    optimum: f64,
    leaves: f64,
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

fn arg(name: &str, default: u32) -> u32 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn reference() -> Option<Vec<(String, f64, f64)>> {
    let dir = std::env::var_os("BACKSEAT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    let text = std::fs::read_to_string(dir.join("bench/REFERENCE.md")).ok()?;
    let rows = text
        .lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split('|').map(str::trim).collect();
            if f.len() < 5 || !f[1].contains("_k") {
                return None;
            }
            Some((f[1].to_string(), f[3].parse().ok()?, f[4].parse().ok()?))
        })
        .collect();
    Some(rows)
}

fn main() {
    let problems = arg("--problems", 21);
    let reps = arg("--reps", 7);
    let mut solver = Solver::new();
    let mut rows = Vec::new();
    let only: Option<String> = std::env::args()
        .position(|a| a == "--only")
        .and_then(|i| std::env::args().nth(i + 1));
    for config in configurations() {
        if only
            .as_ref()
            .is_some_and(|o| !config.name().contains(o.as_str()))
        {
            continue;
        }
        let (mut build, mut solve, mut opt, mut leaves) = (vec![], vec![], vec![], vec![]);
        let mut pieces = vec![];
        for p in 0..problems {
            let (mut b, mut s) = (vec![], vec![]);
            for _ in 0..reps {
                let t = Instant::now();
                let problem = build_problem(&config, p).expect("generator");
                for f in &problem.functions {
                    std::hint::black_box(f.grid());
                }
                b.push(t.elapsed().as_secs_f64() * 1e6);
                let refs: Vec<&IvpFunction> = problem.functions.iter().collect();
                let t = Instant::now();
                let sol = solver.solve(&problem.domain, &refs).expect("solvable");
                s.push(t.elapsed().as_secs_f64() * 1e6);
                if b.len() == 1 {
                    opt.push(sol.value);
                    leaves.push(sol.stats.leaves as f64);
                    pieces.extend(problem.functions.iter().map(|f| f.len() as f64));
                }
            }
            build.push(quantile(&mut b, 0.5));
            solve.push(quantile(&mut s, 0.5));
        }
        rows.push(Row {
            name: config.name(),
            pieces: quantile(&mut pieces, 0.5) as usize,
            build: quantile(&mut build, 0.5),
            solve: quantile(&mut solve, 0.5),
            p10: quantile(&mut solve, 0.1),
            p90: quantile(&mut solve, 0.9),
            optimum: quantile(&mut opt, 0.5),
            leaves: quantile(&mut leaves, 0.5),
        });
    }
    println!("{problems} problems per configuration, {reps} repetitions each\n");
    println!("| config | pieces/function | build µs | solve µs | solve p10 µs | solve p90 µs | optimum (median over problems) | leaves |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.4} | {} |",
            r.name, r.pieces, r.build, r.solve, r.p10, r.p90, r.optimum, r.leaves
        );
    }
    if let Some(reference) = reference() {
        println!("\n| config | build µs (ours / reference) | solve µs (ours / reference) | solve ratio | target |");
        println!("|---|---|---|---|---|");
        for r in &rows {
            if let Some((_, rb, rs)) = reference.iter().find(|(n, _, _)| *n == r.name) {
                let target = if r.name == "3D_zaic_k8" { 10.0 } else { 3.0 };
                let ratio = rs / r.solve;
                println!(
                    "| {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.1}x | {} |",
                    r.name,
                    r.build,
                    rb,
                    r.solve,
                    rs,
                    ratio,
                    if ratio >= target && r.build <= *rb {
                        format!("met ({target}x)")
                    } else {
                        format!("MISSED ({target}x)")
                    }
                );
            }
        }
    }
}
