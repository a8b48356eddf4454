//! `BHV_IPF` encoding benchmark (spec §3.8): the wall time to write the text of one
//! BHV_AvoidCollision function (the default 840-piece layout on m2_berta's
//! course:0:359:360 × speed:0:4:21 domain, as `contacts-bench` builds it) and to split
//! it into packets, which the helm does for every function it builds, every iteration;
//! and the same for the 90-piece layout of `contacts-bench tick5-90`.
//! Prints the median, p99 and max per call.
//!
//! Run: `cargo run --release -p backseat-helm --example encode-bench` (with
//! `ENCODE_BENCH_DUMP=1` it prints the text first).

use std::time::Instant;

use backseat_helm::behaviors::build_behavior;
use backseat_helm::behaviors::{BhvCtx, RunState};
use backseat_helm::engine::ContactLedger;
use backseat_helm::ivp::encode::{encode, packets};
use backseat_helm::ivp::{Domain, IvpFunction};
use backseat_helm::logic::InfoBuffer;

fn stats(name: &str, mut t: Vec<f64>) {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |p: f64| t[((t.len() as f64 - 1.0) * p).round() as usize];
    println!(
        "| {name:<40} | {:>6} | {:>9.2} | {:>9.2} | {:>9.2} |",
        t.len(),
        q(0.5) * 1e6,
        q(0.99) * 1e6,
        t[t.len() - 1] * 1e6
    );
}

/// One BHV_AvoidCollision function with a contact 95 m ahead, closing (as the
/// contacts of `contacts-bench`'s ring are), with the default piece layout or with
/// `build_info` lines.
fn avoid_collision_function(build_info: &[&'static str]) -> IvpFunction {
    let d: Domain = "course:0:359:360 speed:0:4:21".parse().unwrap();
    let mut lines = vec![
        ("name", "avd_ben"),
        ("pwt", "300"),
        ("contact", "ben"),
        ("pwt_outer_dist", "200"),
        ("pwt_inner_dist", "50"),
        ("completed_dist", "400"),
        ("min_util_cpa_dist", "10"),
        ("max_util_cpa_dist", "40"),
    ];
    lines.extend(build_info.iter().map(|b| ("build_info", *b)));
    let (mut bhv, mut core) = build_behavior("BHV_AvoidCollision", &d, "abe", lines).unwrap();
    let now = 10.0;
    let mut info = InfoBuffer::new(now);
    for (v, val) in [
        ("NAV_X", 0.0),
        ("NAV_Y", 0.0),
        ("NAV_HEADING", 0.0),
        ("NAV_SPEED", 2.0),
    ] {
        info.set_double(v, val, now);
    }
    let mut led = ContactLedger::new();
    led.process("NAME=ben,X=30,Y=90,HDG=200,SPD=1.5,TIME=10", "abe", now)
        .unwrap();
    let ctx = BhvCtx {
        info: &info,
        helm_domain: &d,
        now,
        iteration: 1,
        contacts: &led,
    };
    bhv.on_every_state(&mut core, &ctx, RunState::Running);
    bhv.on_run_state(&mut core, &ctx)
        .expect("the contact is in range: a function is built")
}

fn main() {
    println!(
        "| {:<40} | {:>6} | {:>9} | {:>9} | {:>9} |",
        "measurement", "n", "median µs", "p99 µs", "max µs"
    );
    println!("|{:-<42}|-------:|----------:|----------:|----------:|", "");
    // The default layout, and `contacts-bench`'s tick5-90 one.
    for (name, build_info, n) in [
        ("840 pcs", &[][..], 5000),
        (
            "90 pcs",
            &[
                "clear",
                "uniform_piece = discrete @ course:12,speed:7 # uniform_grid = discrete @ course:24,speed:7",
            ][..],
            20_000,
        ),
    ] {
        run(name, &avoid_collision_function(build_info), n);
    }
}

/// Encodes `f` and splits the text `n` times each.
fn run(name: &str, f: &IvpFunction, n: usize) {
    let mut text = encode(f, "1:avd_ben");
    if std::env::var_os("ENCODE_BENCH_DUMP").is_some() {
        println!("{text}");
    }
    let mut t = Vec::with_capacity(n);
    for k in 0..n {
        let ctx = format!("{}:avd_ben", k + 1);
        let t0 = Instant::now();
        text = encode(f, &ctx);
        t.push(t0.elapsed().as_secs_f64());
    }
    let packets_of = |text: &str| packets(text, "avd_ben^1").len();
    stats(
        &format!(
            "encode, {name} ({} bytes, {} packets)",
            text.len(),
            packets_of(&text)
        ),
        t,
    );
    let mut t = Vec::with_capacity(n);
    let mut count = 0;
    for k in 0..n {
        let id = format!("avd_ben^{}", k + 1);
        let t0 = Instant::now();
        let p = packets(&text, &id);
        t.push(t0.elapsed().as_secs_f64());
        count += p.len();
    }
    stats(&format!("packets, {name}"), t);
    assert!(count >= n, "every split gives a packet at least");
}
