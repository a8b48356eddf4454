//! Closed-loop check of the pMarinePIDV22 + uSimMarineV22 models against the reference
//! run of the s1_alpha mission (spec §11, §13.1).
//!
//! The reference trace (`shared/fixtures/traces/s1_alpha.trace`) records the helm's
//! DESIRED_HEADING/DESIRED_SPEED posts and the NAV_* posts of the real uSimMarineV22, which
//! was driven by the real pMarinePIDV22. This test builds both models from the mission's
//! own `alpha.moos` ProcessConfig blocks, replays the helm's posts into the PID (20 Hz),
//! runs the simulator at the reference's nav post times (4 Hz, nav every 2nd iteration)
//! and compares each nav post with the reference's. Skips when the fixtures are absent.

use std::path::{Path, PathBuf};

use backseat::control::{MailValue, MarinePid, MarinePidConfig, PidInput, PostValue};
use backseat::vehicle::{Geodesy, SimConfig, VehicleModel};
use backseat_helm::geometry::angle::angle_diff;

fn shared() -> PathBuf {
    match std::env::var_os("BACKSEAT_SHARED") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
    }
}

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

#[test]
fn s1_alpha_pid_and_sim_track_the_reference() {
    let root = shared().join("fixtures");
    let (Ok(moos), Ok(trace)) = (
        std::fs::read_to_string(root.join("missions/s1_alpha/alpha.moos")),
        std::fs::read_to_string(root.join("traces/s1_alpha.trace")),
    ) else {
        println!(
            "skipping: shared fixtures (s1_alpha mission/trace) not found under {}",
            root.display()
        );
        return;
    };
    let pid_cfg = MarinePidConfig::from_pairs(&moos_block(&moos, "pMarinePIDV22")).unwrap();
    let sim_cfg = SimConfig::from_pairs(&moos_block(&moos, "uSimMarineV22")).unwrap();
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
    // The reference nav posts (complete groups X, Y, HEADING, SPEED) after the deploy.
    // The deploy: the helm's first non-zero DESIRED_SPEED (before it, all-stop zeros).
    let first_desired = events
        .iter()
        .find(|e| e.out && e.var == "DESIRED_SPEED" && e.val > 0.0)
        .map(|e| e.t)
        .unwrap();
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
    // Compare the first leg of the survey (about 55 s, ~110 nav posts).
    let horizon = start.t + 360.0;

    let mut sim = VehicleModel::new(&sim_cfg, Some(geo), start.t);
    assert_eq!(sim.state().y, start.y);
    // Align the posting phase: the reference posted at `start.t`, so our next post is the
    // 2nd iteration from now.
    sim.iterate(start.t);
    sim.iterate(start.t);
    let mut pid = MarinePid::new(pid_cfg);
    pid.on_mail(start.t, start.t, PidInput::ManualOverride("false".into()));
    pid.on_mail(start.t, start.t, PidInput::NavHeading(start.h));
    pid.on_mail(start.t, start.t, PidInput::NavSpeed(start.s));

    // Simulator iterations: every reference post time and the midpoints between them.
    let mut sim_times = Vec::new();
    for w in navs.windows(2).filter(|w| w[1].t <= horizon) {
        sim_times.push((w[0].t + w[1].t) / 2.0);
        sim_times.push(w[1].t);
    }
    let desired: Vec<&Event> = events
        .iter()
        .filter(|e| e.out && e.t >= start.t && e.t <= horizon)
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
                pid.on_mail(e.t, e.t, input);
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

    assert!(ours.len() >= 700, "only {} nav posts", ours.len());
    let (mut eh, mut es, mut ep) = (0.0f64, 0.0f64, 0.0f64);
    for (o, r) in ours.iter().zip(&navs[1..]) {
        assert!((o.t - r.t).abs() < 1e-9);
        eh = eh.max(angle_diff(o.h, r.h));
        es = es.max((o.s - r.s).abs());
        ep = ep.max((o.x - r.x).hypot(o.y - r.y));
    }
    println!(
        "s1_alpha survey, {} nav posts: max |heading err| {eh:.3} deg, max |speed err| {es:.3} m/s, max position err {ep:.3} m",
        ours.len()
    );
    // The first post after the deploy is reproduced closely (both speed steps and the
    // first heading change), then the loop stays close to the reference (measured:
    // 0.31 deg, 0.01 m/s, 0.28 m over 714 posts).
    assert!(
        (ours[0].s - navs[1].s).abs() < 0.011,
        "{:?} vs {:?}",
        ours[0],
        navs[1]
    );
    assert!(
        angle_diff(ours[0].h, navs[1].h) < 0.5,
        "{:?} vs {:?}",
        ours[0],
        navs[1]
    );
    assert!(
        eh < 1.0 && es < 0.03 && ep < 1.0,
        "heading {eh} speed {es} position {ep}"
    );
}
