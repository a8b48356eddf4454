//! Helm tick benchmark: replays the s1_alpha reference trace through the helm (inputs
//! fed by the trace README's rule) and reports the wall time of `Helm::tick` over the
//! deciding (DRIVE) iterations: median, p99, max.
//!
//! Run: `cargo run --release -p backseat-helm --example helm-tick [TRACE MOOS]`
//! (defaults to `shared/fixtures/traces/s1_alpha.trace` and its mission).

use backseat_helm::engine::replay::{load_mission, parse_trace, TraceKind, DELIVERY_MARGIN};
use backseat_helm::engine::{Helm, Mail};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() {
    let shared = std::env::var("BACKSEAT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    let args: Vec<String> = std::env::args().collect();
    let trace = args
        .get(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| shared.join("fixtures/traces/s1_alpha.trace"));
    let moos = args
        .get(2)
        .map(PathBuf::from)
        .unwrap_or_else(|| shared.join("fixtures/missions/s1_alpha/alpha.moos"));
    let Ok(text) = std::fs::read_to_string(&trace) else {
        eprintln!("skipping: {} not found", trace.display());
        return;
    };
    let (cfg, mission) = match load_mission(&moos) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{}: {e}", moos.display());
            return;
        }
    };
    let (events, _) = parse_trace(&text);
    let rounds = 5;
    let mut times: Vec<f64> = Vec::new();
    for _ in 0..rounds {
        let mut helm = match Helm::new(cfg.clone(), mission.clone()) {
            Ok(h) => h,
            Err(e) => {
                eprintln!("{e}");
                return;
            }
        };
        let mut fed = 0;
        for e in events
            .iter()
            .filter(|e| e.kind == TraceKind::Out && e.var == "IVPHELM_CPU")
        {
            let s_n = e.t;
            let mut mail = Vec::new();
            while fed < events.len() && events[fed].t < s_n - DELIVERY_MARGIN {
                let ev = &events[fed];
                if matches!(
                    ev.kind,
                    TraceKind::In | TraceKind::Echo | TraceKind::EchoInit
                ) {
                    let mut m = Mail::new(&ev.var, ev.value.clone(), ev.t);
                    if ev.kind != TraceKind::In {
                        m.src = "pHelmIvP".into();
                    }
                    if ev.kind == TraceKind::EchoInit {
                        m.src_aux = "HELM_VAR_INIT".into();
                    }
                    mail.push(m);
                }
                fed += 1;
            }
            let t0 = Instant::now();
            let out = helm.tick(s_n, &mail);
            let dt = t0.elapsed().as_secs_f64() * 1e6;
            if out.iteration.is_some() {
                times.push(dt);
            }
        }
    }
    times.sort_by(f64::total_cmp);
    if times.is_empty() {
        eprintln!("no deciding iterations");
        return;
    }
    let pct = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    println!(
        "helm tick, s1_alpha DRIVE iterations ({} ticks over {rounds} runs)",
        times.len()
    );
    println!("| statistic | µs |");
    println!("|---|---|");
    println!("| median | {:.1} |", pct(0.5));
    println!("| p90 | {:.1} |", pct(0.9));
    println!("| p99 | {:.1} |", pct(0.99));
    println!("| max | {:.1} |", times[times.len() - 1]);
}
