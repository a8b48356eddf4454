//! Contact-behaviour benchmark: the wall time to build the objective functions of
//! BHV_AvoidCollision, BHV_AvoidObstacleV21 and BHV_AvoidObstacleV24 (one function per
//! geometry, on the course:0:359:360 × speed:0:4:21 domain), and of a whole
//! `Helm::tick` with one and with five spawned BHV_AvoidCollision behaviours (each producing a
//! function every iteration) plus a waypoint, on speed domains of 21 (m2_berta's) and
//! 41 points (s1_alpha's), and with five on coarser piece layouts (`build_info = clear`
//! then a `uniform_piece`), and (`colregs`) with one and four spawned BHV_AvdColregsV22
//! (m2_berta's template, speed:0:2:21). Prints the median, p99 and max wall time per
//! iteration and
//! the thread's mean CPU time per iteration (from `/proc/thread-self/schedstat`).
//!
//! Run: `cargo run --release -p backseat-helm --example contacts-bench`

use std::time::Instant;

use backseat_helm::behaviors::build_behavior;
use backseat_helm::behaviors::{BhvCtx, RunState};
use backseat_helm::engine::{ContactLedger, Helm, HelmConfig, Mail};
use backseat_helm::ivp::Domain;
use backseat_helm::logic::InfoBuffer;
use backseat_helm::mission::parse_bhv;

/// This thread's CPU time so far (s), from `/proc/thread-self/schedstat` (Linux);
/// `None` elsewhere.
fn cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Runs `f`, returning its per-iteration wall times and the thread's mean CPU time
/// per iteration over the whole loop (on a loaded machine the wall median includes
/// time the thread waited for a core; the CPU mean does not).
fn measured(f: impl FnOnce() -> Vec<f64>) -> (Vec<f64>, Option<f64>) {
    let c0 = cpu_time();
    let t = f();
    let cpu = c0
        .zip(cpu_time())
        .map(|(a, b)| (b - a) / t.len().max(1) as f64);
    (t, cpu)
}

fn stats(name: &str, (mut t, cpu): (Vec<f64>, Option<f64>)) {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |p: f64| t[((t.len() as f64 - 1.0) * p).round() as usize];
    let cpu = cpu.map_or_else(|| "n/a".to_string(), |c| format!("{:.3}", c * 1e3));
    println!(
        "| {name:<54} | {:>6} | {:>9.3} | {:>9.3} | {:>9.3} | {cpu:>12} |",
        t.len(),
        q(0.5) * 1e3,
        q(0.99) * 1e3,
        t[t.len() - 1] * 1e3
    );
}

fn domain() -> Domain {
    "course:0:359:360 speed:0:4:21".parse().unwrap()
}

/// Builds one behaviour's function `n` times at varying ownship positions.
fn function_build(kind: &str, lines: &[(&str, &str)], n: usize, contact: bool) -> Vec<f64> {
    let d = domain();
    let (mut bhv, mut core) = build_behavior(kind, &d, "abe", lines.iter().copied()).unwrap();
    let mut times = Vec::with_capacity(n);
    let mut built = 0;
    for k in 0..n {
        let now = 10.0 + k as f64;
        let mut info = InfoBuffer::new(now);
        let x = -30.0 + (k % 20) as f64;
        for (v, val) in [
            ("NAV_X", x),
            ("NAV_Y", -5.0),
            ("NAV_HEADING", 80.0),
            ("NAV_SPEED", 2.0),
        ] {
            info.set_double(v, val, now);
        }
        let mut led = ContactLedger::new();
        if contact {
            led.process(
                &format!("NAME=ben,X=40,Y={},HDG=250,SPD=1.5,TIME={now}", 10 + k % 7),
                "abe",
                now,
            )
            .unwrap();
        }
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now,
            iteration: k as u64 + 1,
            contacts: &led,
        };
        let t0 = Instant::now();
        bhv.on_every_state(&mut core, &ctx, RunState::Running);
        let f = bhv.on_run_state(&mut core, &ctx);
        times.push(t0.elapsed().as_secs_f64());
        if let Some(f) = &f {
            built += 1;
            if k == 0 {
                eprintln!("{kind}: {} pieces", f.len());
            }
        }
        core.posts.clear();
    }
    assert_eq!(built, n, "{kind}: every iteration builds a function");
    times
}

const WAYPOINT: &str = r#"
Behavior = BHV_Waypoint
{
  name   = transit
  pwt    = 100
  speed  = 2
  points = 0,500
}
"#;

/// m2_berta's BHV_AvdColregsV22 template (refinery flag, per-contact posts, bearing
/// line, runxflag with the COLREGS macros), with the relevance and completion ranges
/// widened so the ring of contacts below stays relevant.
const COLREGS_BHV: &str = r#"
Behavior = BHV_AvdColregsV22
{
  name       = avdcol_
  pwt        = 150
  updates    = CONTACT_INFO
  templating = spawn
  contact    = to-be-set
  on_no_contact_ok = true
  extrapolate = true
  decay = 30,60
  runxflag = STATUS={"TargetId":"$[CN_NAME]", "Priority":"$[APWT]", "Mode":"$[FULL_MODE]", "ModeId":"$[MODE_ID]"}
  can_disable = true
  post_per_contact_info = true
  use_refinery = true
  pwt_outer_dist = 200
  pwt_inner_dist = 50
  completed_dist = 400
  min_util_cpa_dist = 10
  max_util_cpa_dist = 18
  pwt_grade = linear
  bearing_line_config = white:0, green:0.65, yellow:0.8, red:1.0
}
"#;

const HELM_BHV: &str = r#"
Behavior = BHV_AvoidCollision
{
  name       = avd_
  pwt        = 300
  updates    = CONTACT_INFO
  templating = spawn
  contact    = to-be-set
  pwt_outer_dist    = 200
  pwt_inner_dist    = 50
  completed_dist    = 400
  min_util_cpa_dist = 10
  max_util_cpa_dist = 40
}
"#;

/// `build_info`: a piece layout for the AvoidCollision template, replacing its defaults
/// (`build_info = clear` first: a user's `uniform_piece` alone would not override the
/// default one, see `behaviors::reflect`).
/// `pieces`: the size each avoidance function must have (checked every iteration;
/// `None`: any size, for COLREGS whose stand-on functions are ZAICs). `colregs`: the
/// avoidance template is [`COLREGS_BHV`] instead of BHV_AvoidCollision.
fn helm_tick(
    n: usize,
    speed_domain: &str,
    contacts: usize,
    build_info: Option<&str>,
    pieces: Option<usize>,
    colregs: bool,
) -> Vec<f64> {
    let (template, kind) = if colregs {
        (COLREGS_BHV, "BHV_AvdColregsV22")
    } else {
        (HELM_BHV, "BHV_AvoidCollision")
    };
    let cfg = HelmConfig::from_params(
        "abe",
        &[
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), speed_domain.into()),
        ],
    );
    let bhv = match build_info {
        Some(b) => template.replace(
            "  templating = spawn",
            &format!("  templating = spawn\n  build_info = clear\n  build_info = {b}"),
        ),
        None => template.to_string(),
    };
    let bhv = format!("{WAYPOINT}{bhv}");
    let mut helm = Helm::new(cfg, parse_bhv(&bhv, "bench.bhv").unwrap()).unwrap();
    let names = &["c1", "c2", "c3", "c4", "c5"][..contacts];
    // Five contacts on a ring of 60..140 m around ownship (which runs north at
    // 0.5 m/s), each circling slowly: always within the 200 m relevance range.
    let report = |i: usize, t: f64| {
        let a = (i as f64) * 72.0 + 0.2 * t;
        let r = 100.0 + 40.0 * ((i as f64) + 0.05 * t).sin();
        let (x, y) = (r * a.to_radians().sin(), 0.5 * t + r * a.to_radians().cos());
        format!(
            "NAME={},X={x:.2},Y={y:.2},HDG={:.1},SPD=1.5,TIME={t:.2},TYPE=kayak",
            names[i],
            (a + 200.0) % 360.0
        )
    };
    let nav = |t: f64| {
        vec![
            Mail::new("NAV_X", 0.0, t),
            Mail::new("NAV_Y", 0.5 * t, t),
            Mail::new("NAV_HEADING", 0.0, t),
            Mail::new("NAV_SPEED", 2.0, t),
        ]
    };
    let mut mail = nav(0.0);
    mail.push(Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0));
    helm.tick(0.0, &mail);
    let mut spawn = nav(1.0);
    for (i, n) in names.iter().enumerate() {
        spawn.push(Mail::new("NODE_REPORT", report(i, 1.0), 1.0));
        spawn.push(Mail::new(
            "CONTACT_INFO",
            format!("name={n} # contact={n}"),
            1.0,
        ));
    }
    helm.tick(1.0, &spawn);
    let n = iterations(n);
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let t = 1.25 + 0.25 * k as f64;
        let mut m = nav(t);
        for i in 0..names.len() {
            m.push(Mail::new("NODE_REPORT", report(i, t), t));
        }
        let t0 = Instant::now();
        let out = helm.tick(t, &m);
        times.push(t0.elapsed().as_secs_f64());
        let active = out
            .reports
            .iter()
            .filter(|r| r.kind == kind && pieces.is_none_or(|p| r.pieces == p) && r.pieces > 0)
            .count();
        assert_eq!(
            active, contacts,
            "an avoidance function per contact every iteration"
        );
    }
    times
}

/// `n`, or `CONTACTS_BENCH_ITERATIONS` when set (fewer iterations for a run under
/// `valgrind --tool=callgrind`, whose instruction counts compare two builds on a loaded
/// machine where times do not).
fn iterations(n: usize) -> usize {
    std::env::var("CONTACTS_BENCH_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(n)
        .max(1)
}

fn main() {
    // An optional argument picks one group: ac, v21, v24, tick or colregs; or one row
    // of a group: tick1, tick5, tick5-420, tick5-90, tick5-41, colregs1, colregs4,
    // colregs4-90 (for profiling one case).
    let only = std::env::args().nth(1);
    let want = |k: &str| only.as_deref().is_none_or(|o| o == k);
    let row = |group: &str, k: &str| only.as_deref().is_none_or(|o| o == group || o == k);
    println!(
        "| {:<54} |      n | median ms |    p99 ms |    max ms | CPU mean ms |",
        "measurement"
    );
    println!(
        "|{}|-------:|----------:|----------:|----------:|-------------:|",
        "-".repeat(56)
    );
    let ac = [
        ("name", "avd_ben"),
        ("contact", "ben"),
        ("pwt_outer_dist", "200"),
        ("pwt_inner_dist", "50"),
    ];
    if want("ac") {
        stats(
            "AvoidCollision function build",
            measured(|| function_build("BHV_AvoidCollision", &ac, 2000, true)),
        );
    }
    let ob = [
        ("name", "avd_rock"),
        ("poly", "pts={50,-10:50,20:80,20:80,-10},label=rock"),
        ("min_util_cpa_dist", "8"),
        ("max_util_cpa_dist", "16"),
        ("allowable_ttc", "20"),
        ("pwt_outer_dist", "100"),
        ("pwt_inner_dist", "10"),
        ("completed_dist", "150"),
    ];
    let mut v21 = ob.to_vec();
    v21.push(("i_understand_this_behavior_is_deprecated", "true"));
    if want("v21") {
        stats(
            "AvoidObstacleV21 function build",
            measured(|| function_build("BHV_AvoidObstacleV21", &v21, 2000, false)),
        );
    }
    let mut v24 = ob.to_vec();
    v24.push(("holonomic_ok", "true"));
    if want("v24") {
        stats(
            "AvoidObstacleV24 function build",
            measured(|| function_build("BHV_AvoidObstacleV24", &v24, 2000, false)),
        );
    }
    {
        if row("tick", "tick1") {
            stats(
                "Helm::tick, 1 AvoidCollision + waypoint, speed:0:4:21",
                measured(|| helm_tick(2000, "speed:0:4:21", 1, None, Some(840), false)),
            );
        }
        if row("tick", "tick5") {
            stats(
                "Helm::tick, 5 AvoidCollision + waypoint, speed:0:4:21",
                measured(|| helm_tick(2000, "speed:0:4:21", 5, None, Some(840), false)),
            );
        }
        if row("tick", "tick5-420") {
            stats(
                "  same, build_info = clear, course:6,speed:3 (420 pcs)",
                measured(|| {
                    helm_tick(
                        2000,
                        "speed:0:4:21",
                        5,
                        Some("uniform_piece = discrete @ course:6,speed:3 # uniform_grid = discrete @ course:18,speed:6"),
                        Some(420),
                        false,
                    )
                }),
            );
        }
        if row("tick", "tick5-90") {
            stats(
                "  same, build_info = clear, course:12,speed:7 (90 pcs)",
                measured(|| {
                    helm_tick(
                        2000,
                        "speed:0:4:21",
                        5,
                        Some("uniform_piece = discrete @ course:12,speed:7 # uniform_grid = discrete @ course:24,speed:7"),
                        Some(90),
                        false,
                    )
                }),
            );
        }
        if row("tick", "tick5-41") {
            stats(
                "Helm::tick, 5 AvoidCollision + waypoint, speed:0:4:41",
                measured(|| helm_tick(1000, "speed:0:4:41", 5, None, Some(1680), false)),
            );
        }
    }
    {
        if row("colregs", "colregs1") {
            stats(
                "Helm::tick, 1 AvdColregsV22 + waypoint, speed:0:2:21",
                measured(|| helm_tick(2000, "speed:0:2:21", 1, None, None, true)),
            );
        }
        if row("colregs", "colregs4") {
            stats(
                "Helm::tick, 4 AvdColregsV22 + waypoint, speed:0:2:21",
                measured(|| helm_tick(2000, "speed:0:2:21", 4, None, None, true)),
            );
        }
        if row("colregs", "colregs4-90") {
            stats(
                "  same, build_info = clear, course:12,speed:7 (90 pcs)",
                measured(|| {
                    helm_tick(
                        2000,
                        "speed:0:2:21",
                        4,
                        Some("uniform_piece = discrete @ course:12,speed:7 # uniform_grid = discrete @ course:24,speed:7"),
                        None,
                        true,
                    )
                }),
            );
        }
    }
}
