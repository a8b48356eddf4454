//! Scenarios (issue 15): a leader runs east at 1.2 m/s; a follower starting 40 m behind
//! and 40 m to the south runs one contact behaviour against it (the contact named in
//! its `.bhv`, taken from the helm's ledger of relayed node reports):
//! * BHV_Trail settles on the trail point 25 m astern of the leader (within its 5 m
//!   radius) and keeps pace;
//! * BHV_Shadow turns from north to the leader's heading and matches its speed;
//! * BHV_CutRange (in pursuit within its give-up range) closes the range.
//!
//! Mission: `tests/missions/contacts/follow.moos` with `leader.bhv` and
//! `trail.bhv` / `shadow.bhv` / `cutrange.bhv`.

use std::collections::BTreeMap;
use std::time::Duration;

use backseat::alog::parse_record;
use backseat::sim::{self, MissionSource, SimOptions, VehicleSpec};
use backseat_e2e::manifest_dir;

/// One nav sample: (x, y, heading, speed).
type Pose = (f64, f64, f64, f64);

/// Nav per 0.1-s step.
type Nav = BTreeMap<i64, Pose>;

/// (time, leader, follower).
type Step = (f64, Pose, Pose);

fn nav(alog: &str) -> Nav {
    let mut out = Nav::new();
    let (mut x, mut h, mut s) = (None, 0.0, 0.0);
    for r in alog.lines().filter_map(parse_record) {
        let v = r.as_f64();
        match (r.var.as_str(), v) {
            ("NAV_X", Some(v)) => x = Some(v),
            ("NAV_HEADING", Some(v)) => h = v,
            ("NAV_SPEED", Some(v)) => s = v,
            ("NAV_Y", Some(y)) => {
                if let Some(x) = x {
                    out.insert((r.time * 10.0).round() as i64, (x, y, h, s));
                }
            }
            _ => {}
        }
    }
    out
}

/// Runs the follower with `bhv` from `start`; returns (time, leader, follower) at every
/// common nav step.
fn run(tag: &str, bhv: &str, start: &str) -> Vec<Step> {
    let out = std::env::temp_dir().join(format!("backseat-follow-{tag}-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(manifest_dir().join("missions/contacts/follow.moos")),
        backseat::cli::sim_helm(),
    );
    o.vehicles = vec![
        VehicleSpec::parse("leader:START_POS=x=0,y=0,heading=90,speed=0;BHV=leader.bhv").unwrap(),
        VehicleSpec::parse(&format!("follower:START_POS={start};BHV={bhv}")).unwrap(),
    ];
    o.until = Some("MISSION = complete".into());
    o.duration = Duration::from_secs(400);
    o.out_dir = Some(out.clone());
    let run = sim::run(&o, |_| {}).expect("the follow mission runs");
    let text = run.summary.to_string();
    for v in &run.summary.vehicles {
        assert!(v.bhv_errors.is_empty(), "{text}");
    }
    let l = nav(&std::fs::read_to_string(out.join("follow_leader.alog")).unwrap());
    let f = nav(&std::fs::read_to_string(out.join("follow_follower.alog")).unwrap());
    std::fs::remove_dir_all(&out).ok();
    l.iter()
        .filter_map(|(t, a)| f.get(t).map(|b| (*t as f64 / 10.0, *a, *b)))
        .collect()
}

#[test]
fn trail_keeps_station_astern() {
    let steps = run("trail", "trail.bhv", "x=-40,y=-40,heading=90,speed=0");
    let late: Vec<_> = steps.iter().filter(|s| s.0 > 120.0).collect();
    assert!(late.len() > 100);
    for (t, l, f) in late {
        // The trail point: 25 m astern of the leader (heading east).
        let (tx, ty) = (l.0 - 25.0, l.1);
        let d = (f.0 - tx).hypot(f.1 - ty);
        assert!(d < 8.0, "t={t}: {d:.1} m from the trail point");
        assert!(
            (f.3 - l.3).abs() < 0.3,
            "t={t}: speed {:.2} vs {:.2}",
            f.3,
            l.3
        );
    }
}

#[test]
fn shadow_matches_heading_and_speed() {
    let steps = run("shadow", "shadow.bhv", "x=-40,y=-40,heading=0,speed=0");
    let late: Vec<_> = steps.iter().filter(|s| s.0 > 60.0).collect();
    assert!(late.len() > 100);
    for (t, l, f) in late {
        let dh = ((f.2 - l.2 + 540.0) % 360.0 - 180.0).abs();
        assert!(dh < 5.0, "t={t}: heading {:.1} vs {:.1}", f.2, l.2);
        assert!(
            (f.3 - l.3).abs() < 0.2,
            "t={t}: speed {:.2} vs {:.2}",
            f.3,
            l.3
        );
    }
}

#[test]
fn cut_range_closes_on_the_contact() {
    let steps = run("cut", "cutrange.bhv", "x=-40,y=-40,heading=0,speed=0");
    let range = |s: &Step| (s.1 .0 - s.2 .0).hypot(s.1 .1 - s.2 .1);
    let first = range(&steps[0]);
    let min = steps.iter().map(range).fold(f64::INFINITY, f64::min);
    assert!(first > 50.0);
    assert!(min < 10.0, "closest {min:.1} m");
    // It got there faster than the leader runs: the range fell by more than 40 m in
    // the first minute.
    let at60 = steps.iter().find(|s| s.0 >= 60.0).map(range).unwrap();
    assert!(first - at60 > 40.0, "range {first:.1} → {at60:.1} m");
}
