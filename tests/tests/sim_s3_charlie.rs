//! Acceptance: spec §13.1 item 2, s3_charlie (hierarchical modes with ELSE, Loiter,
//! station keeping), run unchanged by `backseat sim` with the reference's poke schedule
//! (`shared/fixtures/traces/README.md`): deploy; `RETURN=true` 300 s later;
//! `DEPLOY=false` 120 s after reaching `ACTIVE:STATION-KEEPING`.
//!
//! Skips where `../shared` is absent (or, as before BHV_Loiter / BHV_StationKeep
//! existed, when the helm lacks a behaviour type the mission uses).

use std::time::Duration;

use backseat::sim::{self, MissionSource, Poke, PokeWhen, SimOptions};
use backseat_e2e::shared_dir;
use backseat_helm::logic::Condition;

#[test]
fn s3_charlie_modes_loiter_return_station_keep() {
    let Some(shared) = shared_dir("s3_charlie acceptance") else {
        return;
    };
    let mut o = SimOptions::new(
        MissionSource::File(shared.join("fixtures/missions/s3_charlie/charlie.moos")),
        backseat::cli::sim_helm(),
    );
    o.deploy = Some(vec![
        "MOOS_MANUAL_OVERRIDE=false".into(),
        "DEPLOY=true".into(),
    ]);
    o.pokes.push(
        Poke::parse(
            "RETURN=true",
            PokeWhen::AfterDeploy(Duration::from_secs(300)),
        )
        .unwrap(),
    );
    let sk = Condition::parse("MODE = ACTIVE:STATION-KEEPING").unwrap();
    o.pokes.push(
        Poke::parse(
            "DEPLOY=false",
            PokeWhen::AfterCondition(sk, Duration::from_secs(120)),
        )
        .unwrap(),
    );
    o.until = Some("MODE = INACTIVE".into());
    o.duration = Duration::from_secs(900);
    let run = match sim::run(&o, |_| {}) {
        Err(e) if e.to_string().contains("unknown behavior type") => {
            println!("skipping s3_charlie acceptance: {e}");
            return;
        }
        r => r.expect("s3_charlie runs"),
    };
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    assert!(run.outcome.stop_reason.contains("--until"), "{text}");
    let modes: Vec<&str> = v.modes.iter().map(|(_, m)| m.as_str()).collect();
    // The reference posts no MODE while parked: its first MODE is ACTIVE:LOITERING at
    // deploy (shared/fixtures/traces/s3_charlie.trace).
    assert_eq!(
        modes,
        [
            "ACTIVE:LOITERING",
            "ACTIVE:RETURNING",
            "ACTIVE:STATION-KEEPING",
            "INACTIVE"
        ],
        "{text}"
    );
    assert!(v.bhv_errors.is_empty(), "{text}");
    let t_of = |m: &str| v.modes.iter().find(|(_, x)| x == m).unwrap().0;
    let (t_loiter, t_ret, t_sk) = (
        t_of("ACTIVE:LOITERING"),
        t_of("ACTIVE:RETURNING"),
        t_of("ACTIVE:STATION-KEEPING"),
    );
    // Loiter: after acquiring, counter-clockwise around (0,-75), near the radius-40 hexagon.
    let lap: Vec<(f64, f64, f64)> = v
        .track
        .iter()
        .copied()
        .filter(|(t, _, _)| *t > t_loiter + 60.0 && *t < t_ret)
        .collect();
    assert!(lap.len() > 50);
    let mut turned = 0.0;
    for w in lap.windows(2) {
        let a0 = (w[0].2 + 75.0).atan2(w[0].1);
        let a1 = (w[1].2 + 75.0).atan2(w[1].1);
        let mut d = a1 - a0;
        if d > std::f64::consts::PI {
            d -= 2.0 * std::f64::consts::PI;
        } else if d < -std::f64::consts::PI {
            d += 2.0 * std::f64::consts::PI;
        }
        turned += d;
    }
    assert!(
        turned > 2.0 * std::f64::consts::PI,
        "counter-clockwise: {turned:.2} rad"
    );
    for (_, x, y) in &lap {
        let r = x.hypot(y + 75.0);
        assert!((25.0..50.0).contains(&r), "loiter radius {r:.1}");
    }
    // Return to (15,0), then keep station near there.
    let at = |t0: f64| {
        v.track
            .iter()
            .find(|(t, _, _)| *t >= t0)
            .map(|(_, x, y)| (*x, *y))
            .unwrap()
    };
    let arrive = at(t_sk);
    assert!(
        (arrive.0 - 15.0).hypot(arrive.1) < 6.0,
        "arrived at {arrive:?}"
    );
    // The vehicle arrives at speed and coasts (max_deceleration 0.1 m/s²); the behaviour
    // fixes its station once the coast is over, about 12 s after the mode change in the
    // reference trace and here alike (DIST_TO_STATION starts then). From there on it
    // must keep within 10 m of that station (the reference peaks at 7.7 m).
    let station = at(t_sk + 15.0);
    for (t, x, y) in &v.track {
        if *t > t_sk + 15.0 {
            let d = (x - station.0).hypot(y - station.1);
            assert!(d < 10.0, "station keeping drifted {d:.1} m at {t:.1}");
        }
    }
    let t_end = v.modes.last().unwrap().0;
    assert!(
        v.allstops
            .iter()
            .any(|(t, a)| *t >= t_end && a == "NothingToDo"),
        "{text}"
    );
}
