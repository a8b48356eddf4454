//! Simulated-time throughput of `backseat sim` (BENCHMARKS.md "Simulation"): runs a
//! mission at `--fast` several times and prints simulated seconds per wall second.
//!
//! `cargo run --release -p backseat --example sim_throughput -- [MISSION.moos] [--scripted] [--no-log] [--runs N]`
//!
//! Default mission: the bundled one. `--scripted` replaces the helm with a fixed
//! DESIRED_* schedule (the cost of the sim, PID, node reporter, bus and logger alone).
//!
//! Besides wall time it prints the run's on-CPU time (Linux `schedstat` of this thread,
//! where the sim runs): on a shared machine other jobs stretch the wall time, while
//! sim s per CPU s stays put, so the two together tell load from a regression.

use std::time::Duration;

use backseat::sim::{self, MissionSource, SimOptions};

// The allocator of the `backseat` binary, so the figures are the binary's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Nanoseconds this thread has spent on a CPU (`None` off Linux).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn main() {
    let mut mission = MissionSource::Bundled;
    let mut scripted = false;
    let mut log = true;
    let mut runs = 5usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--scripted" => scripted = true,
            "--no-log" => log = false,
            "--runs" => runs = args.next().and_then(|n| n.parse().ok()).unwrap_or(5).max(1),
            p => mission = MissionSource::File(p.into()),
        }
    }
    let helm = if scripted {
        // A 450 s square-ish course, then stop: about as long as s1_alpha.
        sim::scripted_helm(vec![
            (0.0, 180.0, 1.5),
            (110.0, 90.0, 1.5),
            (220.0, 0.0, 1.5),
            (330.0, 270.0, 1.5),
            (450.0, 0.0, 0.0),
        ])
    } else {
        backseat::cli::sim_helm()
    };
    let mut o = SimOptions::new(mission, helm);
    let dir = std::env::temp_dir().join(format!("backseat-throughput-{}", std::process::id()));
    o.out_dir = log.then(|| dir.clone());
    o.duration = Duration::from_secs(3600);
    println!(
        "{:>4} {:>10} {:>10} {:>12} {:>10} {:>12} {:>10} {:>12}",
        "run", "sim s", "wall s", "sim/wall", "ticks", "helm iters", "cpu s", "sim/cpu"
    );
    let mut ratios = Vec::new();
    let mut cpu_ratios = Vec::new();
    for i in 0..runs {
        let cpu0 = thread_cpu_ns();
        let r = match sim::run(&o, |_| {}) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("sim failed: {e}");
                std::process::exit(1);
            }
        };
        let cpu = match (cpu0, thread_cpu_ns()) {
            (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 / 1e9),
            _ => None,
        };
        let ratio = r.outcome.sim_secs / r.outcome.wall_secs;
        ratios.push(ratio);
        let cpu_ratio = cpu.map(|c| r.outcome.sim_secs / c);
        if let Some(c) = cpu_ratio {
            cpu_ratios.push(c);
        }
        println!(
            "{i:>4} {:>10.1} {:>10.4} {:>12.0} {:>10} {:>12} {:>10} {:>12}",
            r.outcome.sim_secs,
            r.outcome.wall_secs,
            ratio,
            r.outcome.ticks,
            r.summary
                .vehicles
                .iter()
                .map(|v| v.helm_iterations)
                .sum::<u64>(),
            cpu.map_or("-".into(), |c| format!("{c:.4}")),
            cpu_ratio.map_or("-".into(), |c| format!("{c:.0}")),
        );
    }
    ratios.sort_by(f64::total_cmp);
    cpu_ratios.sort_by(f64::total_cmp);
    print!("median sim/wall: {:.0}x", ratios[ratios.len() / 2]);
    match cpu_ratios.get(cpu_ratios.len() / 2) {
        Some(c) => println!("   median sim/cpu: {c:.0}x"),
        None => println!(),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
