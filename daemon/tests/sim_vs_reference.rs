//! Closed-loop check of the marine PID + vehicle simulator models against reference runs
//! (spec §11, §13.1).
//!
//! A reference trace (`shared/fixtures/traces/<mission>.trace`) records the helm's
//! DESIRED_HEADING/DESIRED_SPEED posts and the NAV_* posts of the real simulator, which was
//! driven by the real PID. Each test builds both models from the mission's own `.moos`
//! ProcessConfig blocks, replays the helm's posts into the PID (20 Hz), runs the simulator
//! at the reference's iteration times (nav post times, plus the non-posting iterations
//! between them for uSimMarineV22) and compares every nav post with the reference's.
//!
//! * s1_alpha: uSimMarineV22 (4 Hz, nav every 2nd iteration) + pMarinePIDV22.
//! * m2_berta (vehicle abe): uSimMarineV22 with `max_speed` and COLREGS manoeuvres.
//! * s3_charlie: the deprecated uSimMarine (10 Hz, nav every iteration, `dual_state`) +
//!   pMarinePID, run with [`SimVariant::Legacy`] and the V22 controller.
//!
//! Skips when the fixtures are absent.

use backseat::control::{MailValue, MarinePid, MarinePidConfig, PidInput, PostValue};
use backseat::geodesy::Geodesy;
use backseat::vehicle::{SimConfig, SimVariant, VehicleModel};
use backseat_helm::geometry::angle::angle_diff;

mod common;
use common::shared;

/// The (key, value) pairs of `ProcessConfig = <app>` in a .moos file, and the global
/// `LatOrigin`/`LongOrigin`.
fn moos_block(text: &str, app: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut inside = false;
    let mut seen_open = false;
    for raw in text.lines() {
        let line = raw.split("//").next().unwrap_or("").trim();
        if !inside {
            if let Some((k, v)) = line.split_once('=') {
                if k.trim().eq_ignore_ascii_case("processconfig") && v.trim() == app {
                    inside = true;
                    seen_open = false;
                }
            }
            continue;
        }
        if line == "{" {
            seen_open = true;
            continue;
        }
        if line == "}" && seen_open {
            break;
        }
        if let Some((k, v)) = line.split_once('=') {
            out.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    out
}

fn global(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|l| {
        let l = l.split("//").next()?.trim();
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().parse().ok())?
    })
}

struct Event {
    t: f64,
    out: bool,
    var: String,
    val: f64,
}

#[derive(Debug, Clone, Copy)]
struct Nav {
    t: f64,
    x: f64,
    y: f64,
    h: f64,
    s: f64,
}

/// Largest errors of a replay: (posts compared, heading deg, speed m/s, position m,
/// first post's heading and speed error).
struct Replay {
    posts: usize,
    heading: f64,
    speed: f64,
    position: f64,
    speed_at: f64,
    first: (f64, f64),
}

fn replay(
    mission: &str,
    trace_name: &str,
    sim_app: &str,
    pid_app: &str,
    span_s: f64,
) -> Option<Replay> {
    replay_with(&[mission], &[], trace_name, sim_app, pid_app, span_s)
}

/// As [`replay`], with the mission given as several `.moos` files (concatenated) and
/// nsplug macros expanded by plain substitution.
fn replay_with(
    files: &[&str],
    macros: &[(&str, &str)],
    trace_name: &str,
    sim_app: &str,
    pid_app: &str,
    span_s: f64,
) -> Option<Replay> {
    let root = shared().join("fixtures");
    let mut moos = String::new();
    for f in files {
        let Ok(t) = std::fs::read_to_string(root.join(format!("missions/{f}"))) else {
            println!(
                "skipping: shared fixture {f} not found under {}",
                root.display()
            );
            return None;
        };
        moos.push_str(&t);
        moos.push('\n');
    }
    for (k, v) in macros {
        moos = moos.replace(&format!("$({k})"), v);
    }
    let Ok(trace) = std::fs::read_to_string(root.join(format!("traces/{trace_name}"))) else {
        println!(
            "skipping: shared fixture {trace_name} not found under {}",
            root.display()
        );
        return None;
    };
    let pid_cfg = MarinePidConfig::from_pairs(&moos_block(&moos, pid_app)).unwrap();
    let sim_pairs = moos_block(&moos, sim_app);
    let sim_cfg = if sim_app == "uSimMarineV22" {
        SimConfig::from_pairs(&sim_pairs).unwrap()
    } else {
        SimConfig::from_legacy_pairs(&sim_pairs).unwrap()
    };
    let legacy = sim_cfg.variant == SimVariant::Legacy;
    let geo = Geodesy::new(
        global(&moos, "LatOrigin").unwrap(),
        global(&moos, "LongOrigin").unwrap(),
    )
    .unwrap();

    let mut events = Vec::new();
    for line in trace.lines().filter(|l| !l.starts_with('#')) {
        let mut it = line.splitn(4, ' ');
        let (Some(t), Some(kind), Some(var), Some(val)) =
            (it.next(), it.next(), it.next(), it.next())
        else {
            continue;
        };
        let wanted = matches!(
            (kind, var),
            ("OUT", "DESIRED_HEADING" | "DESIRED_SPEED")
                | ("IN", "NAV_X" | "NAV_Y" | "NAV_HEADING" | "NAV_SPEED")
        );
        if let (true, Ok(t), Ok(val)) = (wanted, t.parse::<f64>(), val.parse::<f64>()) {
            events.push(Event {
                t,
                out: kind == "OUT",
                var: var.to_string(),
                val,
            });
        }
    }
    // The deploy: the helm's first non-zero DESIRED_SPEED (before it, all-stop zeros).
    let first_desired = events
        .iter()
        .find(|e| e.out && e.var == "DESIRED_SPEED" && e.val > 0.0)
        .map(|e| e.t)?;
    // The reference nav posts (complete groups X, Y, HEADING, SPEED).
    let mut navs: Vec<Nav> = Vec::new();
    let mut cur = Nav {
        t: 0.0,
        x: f64::NAN,
        y: f64::NAN,
        h: f64::NAN,
        s: f64::NAN,
    };
    for e in events.iter().filter(|e| !e.out) {
        if (e.t - cur.t).abs() > 1e-3 {
            if cur.h.is_finite() && cur.x.is_finite() && cur.s.is_finite() {
                navs.push(cur);
            }
            cur = Nav {
                t: e.t,
                x: f64::NAN,
                y: f64::NAN,
                h: f64::NAN,
                s: f64::NAN,
            };
        }
        match e.var.as_str() {
            "NAV_X" => cur.x = e.val,
            "NAV_Y" => cur.y = e.val,
            "NAV_HEADING" => cur.h = e.val,
            _ => cur.s = e.val,
        }
    }
    let navs: Vec<Nav> = navs.into_iter().filter(|n| n.t > first_desired).collect();
    let start = navs[0];
    let horizon = start.t + span_s;

    let mut sim = VehicleModel::new(&sim_cfg, Some(geo), start.t);
    assert_eq!((sim.state().x, sim.state().y), (start.x, start.y));
    if !legacy {
        // Align the posting phase: the reference posted at `start.t`, so our next post is
        // the 2nd iteration from now.
        sim.iterate(start.t);
        sim.iterate(start.t);
    }
    let mut pid = MarinePid::new(pid_cfg);
    pid.on_mail(start.t, start.t, PidInput::ManualOverride("false".into()));
    pid.on_mail(start.t, start.t, PidInput::NavHeading(start.h));
    pid.on_mail(start.t, start.t, PidInput::NavSpeed(start.s));

    let mut sim_times = Vec::new();
    for w in navs.windows(2).filter(|w| w[1].t <= horizon) {
        if !legacy {
            sim_times.push((w[0].t + w[1].t) / 2.0);
        }
        sim_times.push(w[1].t);
    }
    // The helm's posts from the deploy on (those made before our start are delivered at
    // the start).
    let desired: Vec<&Event> = events
        .iter()
        .filter(|e| e.out && e.t >= first_desired && e.t <= horizon)
        .collect();

    let mut ours: Vec<Nav> = Vec::new();
    let (mut di, mut si) = (0, 0);
    let mut k = 1u32;
    loop {
        let t_pid = start.t + f64::from(k) * 0.05;
        if t_pid > horizon {
            break;
        }
        // Everything that happened before this PID tick, in time order.
        loop {
            let td = desired.get(di).map_or(f64::INFINITY, |e| e.t);
            let ts = sim_times.get(si).copied().unwrap_or(f64::INFINITY);
            if td.min(ts) > t_pid {
                break;
            }
            if td <= ts {
                let e = desired[di];
                let input = if e.var == "DESIRED_HEADING" {
                    PidInput::DesiredHeading(e.val)
                } else {
                    PidInput::DesiredSpeed(e.val)
                };
                let t = e.t.max(start.t);
                pid.on_mail(t, t, input);
                di += 1;
            } else {
                if let Some(nav) = sim.iterate(ts) {
                    pid.on_mail(ts, ts, PidInput::NavHeading(nav.heading));
                    pid.on_mail(ts, ts, PidInput::NavSpeed(nav.speed));
                    ours.push(Nav {
                        t: ts,
                        x: nav.x,
                        y: nav.y,
                        h: nav.heading,
                        s: nav.speed,
                    });
                }
                si += 1;
            }
        }
        for p in pid.iterate(t_pid).posts {
            if let PostValue::Num(v) = p.value {
                sim.handle_mail(t_pid, &p.name, MailValue::Num(v));
            }
        }
        k += 1;
    }

    let mut r = Replay {
        posts: ours.len(),
        heading: 0.0,
        speed: 0.0,
        position: 0.0,
        speed_at: 0.0,
        first: (f64::NAN, f64::NAN),
    };
    for (o, n) in ours.iter().zip(&navs[1..]) {
        assert!((o.t - n.t).abs() < 1e-9);
        r.heading = r.heading.max(angle_diff(o.h, n.h));
        if (o.s - n.s).abs() > r.speed {
            r.speed = (o.s - n.s).abs();
            r.speed_at = o.t;
        }
        r.position = r.position.max((o.x - n.x).hypot(o.y - n.y));
    }
    r.first = (
        angle_diff(ours[0].h, navs[1].h),
        (ours[0].s - navs[1].s).abs(),
    );
    println!(
        "{trace_name}: {} nav posts over {span_s} s: max |heading err| {:.3} deg, max |speed err| {:.3} m/s (t={:.2}), max position err {:.3} m; first post err {:.4} deg {:.3} m/s",
        r.posts, r.heading, r.speed, r.speed_at, r.position, r.first.0, r.first.1
    );
    Some(r)
}

#[test]
fn s1_alpha_pid_and_sim_track_the_reference() {
    // The whole 5-point survey (deploy at ~82.7 s, survey complete at ~451 s).
    let Some(r) = replay(
        "s1_alpha/alpha.moos",
        "s1_alpha.trace",
        "uSimMarineV22",
        "pMarinePIDV22",
        365.0,
    ) else {
        return;
    };
    assert!(r.posts >= 700, "only {} nav posts", r.posts);
    // The first post after the deploy is reproduced closely (both speed steps and the
    // first heading change), then the loop stays close to the reference (measured:
    // 0.31 deg, 0.01 m/s, 0.28 m over 714 posts).
    assert!(r.first.0 < 0.5 && r.first.1 < 0.011, "{:?}", r.first);
    assert!(
        r.heading < 1.0 && r.speed < 0.03 && r.position < 1.0,
        "heading {} speed {} position {}",
        r.heading,
        r.speed,
        r.position
    );
}

#[test]
fn s3_charlie_legacy_sim_tracks_the_reference() {
    // Deploy (~74.7 s), loiter, return (~374 s), station keeping, until just before
    // DEPLOY=false (~593 s).
    let Some(r) = replay(
        "s3_charlie/charlie.moos",
        "s3_charlie.trace",
        "uSimMarine",
        "pMarinePID",
        515.0,
    ) else {
        return;
    };
    assert!(r.posts >= 5000, "only {} nav posts", r.posts);
    // Measured: 0.93 deg, 0.10 m/s, 0.31 m over 5059 posts. The speed bound allows one
    // iteration of timing jitter: at t=406.49 the helm's DESIRED_SPEED 1.4 and a simulator
    // iteration were 0.2 ms apart; the reference simulator applied the new thrust one
    // iteration later than this replay.
    assert!(r.first.0 < 0.5 && r.first.1 < 0.011, "{:?}", r.first);
    assert!(
        r.heading < 1.5 && r.speed < 0.15 && r.position < 1.0,
        "heading {} speed {} position {}",
        r.heading,
        r.speed,
        r.position
    );
}

#[test]
fn m2_berta_abe_sim_tracks_the_reference() {
    // nsplug-expanded as the fixture README gives for vehicle abe; 900 s of loitering with
    // COLREGS avoidance (max_speed 2, turn_spd_loss 0.6).
    let Some(r) = replay_with(
        &["m2_berta/plugs.moos", "m2_berta/meta_vehicle.moos"],
        &[("START_POS", "x=0,y=0,heading=180"), ("MAX_SPD", "2")],
        "m2_berta_abe.trace",
        "uSimMarineV22",
        "pMarinePIDV22",
        600.0,
    ) else {
        return;
    };
    assert!(r.posts >= 1000, "only {} nav posts", r.posts);
    // Measured: 2.87 deg, 0.06 m/s, 0.50 m over 2945 posts (the largest heading errors
    // follow the avoidance manoeuvres' abrupt DESIRED_HEADING changes, where one
    // iteration of timing jitter matters most).
    assert!(r.first.0 < 0.5 && r.first.1 < 0.011, "{:?}", r.first);
    assert!(
        r.heading < 4.0 && r.speed < 0.15 && r.position < 1.5,
        "heading {} speed {} position {}",
        r.heading,
        r.speed,
        r.position
    );
}
