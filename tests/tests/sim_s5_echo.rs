//! Acceptance: s5_echo (hierarchical modes on IVPHELM_MODE, a BHV_BearingLine template
//! cloned for each BEARING_POINT a uTimerScript posts once `AUTO_SPAWN=true`), run
//! unchanged by `backseat sim` with the schedule of `shared/fixtures/README.md`:
//! deploy; `AUTO_SPAWN=true` 30 s later; `RETURN=true` 600 s after deploy. Reference
//! outcome: the helm is in DRIVE from its first iteration; the survey cycles 3 times;
//! every BEARING_POINT spawns one clone (hundreds, most dying by `duration`); the return
//! completes.
//!
//! Skips where `../shared` is absent.

use std::collections::BTreeSet;
use std::time::Duration;

use backseat::alog::{parse_record, AlogRecord};
use backseat::sim::{self, MissionSource, Poke, PokeWhen, SimOptions};
use backseat_e2e::shared_dir;

#[test]
fn s5_echo_spawns_a_bearing_line_per_bearing_point() {
    let Some(shared) = shared_dir("s5_echo acceptance") else {
        return;
    };
    let out = std::env::temp_dir().join(format!("backseat-s5-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(shared.join("fixtures/missions/s5_echo/echo.moos")),
        backseat::cli::sim_helm(),
    );
    o.out_dir = Some(out.clone());
    for (at, poke) in [(30, "AUTO_SPAWN=true"), (600, "RETURN=true")] {
        o.pokes
            .push(Poke::parse(poke, PokeWhen::AfterDeploy(Duration::from_secs(at))).unwrap());
    }
    o.until = Some("IVPHELM_MODE = INACTIVE".into());
    o.duration = Duration::from_secs(1200);
    let run = sim::run(&o, |_| {}).expect("s5_echo runs");
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    assert!(run.outcome.stop_reason.contains("--until"), "{text}");
    assert!(!text.contains("uTimerScript not started"), "{text}");
    // `initialize MOOS_MANUAL_OVERRIDE = false`: DRIVE from the first iteration.
    assert_eq!(
        v.helm_states.first().map(|(_, st)| st.as_str()),
        Some("DRIVE"),
        "{text}"
    );
    assert!(
        !v.allstops.iter().any(|(_, a)| a == "ManualOverride"),
        "{text}"
    );
    assert!(v.bhv_errors.is_empty(), "{text}");

    let alog = std::fs::read_to_string(out.join("echo_echo.alog")).unwrap();
    let recs: Vec<AlogRecord> = alog.lines().filter_map(parse_record).collect();
    let posts = |var: &'static str| recs.iter().filter(move |r| r.var == var);
    let modes: Vec<&str> = posts("IVPHELM_MODE").map(|r| r.value.as_str()).collect();
    assert_eq!(
        modes,
        ["ACTIVE:SURVEYING", "ACTIVE:RETURNING", "INACTIVE"],
        "{text}"
    );
    let t_return = posts("IVPHELM_MODE").nth(1).unwrap().time;
    let deploy = s.deploy_at.unwrap();
    assert!((t_return - deploy - 600.0).abs() < 1.0);

    // The survey (repeat 100000) is three times round when RETURN comes.
    let cycles = posts("WPT_STAT")
        .filter(|r| r.value.contains("behavior-name=waypt_survey"))
        .filter_map(|r| r.value.split("cycles=").nth(1))
        .filter_map(|c| c.split(',').next()?.parse::<u32>().ok())
        .max();
    assert_eq!(cycles, Some(3), "{text}");

    // Every BEARING_POINT (name=B<n>, n = the script's total count) spawns exactly one
    // clone bng-line-B<n>; hundreds of them, most dying when their duration ends.
    let points: Vec<&AlogRecord> = posts("BEARING_POINT").collect();
    assert!(points.len() > 200, "{} BEARING_POINTs", points.len());
    assert!(points.iter().all(|r| r.source == "uTimerScript"));
    assert!(points[0].time >= deploy + 30.0);
    let names: Vec<String> = points
        .iter()
        .map(|r| {
            let n = r.value.split('#').next().unwrap().trim();
            format!("bng-line-{}", n.trim_start_matches("name=").trim())
        })
        .collect();
    let distinct: BTreeSet<&String> = names.iter().collect();
    assert_eq!(distinct.len(), names.len(), "one name per point");
    let events: Vec<&str> = posts("IVPHELM_LIFE_EVENT")
        .map(|r| r.value.as_str())
        .collect();
    let field = |e: &str, k: &str| {
        e.split(',')
            .find_map(|p| p.trim().strip_prefix(k).map(str::to_string))
            .unwrap_or_default()
    };
    let spawned: Vec<String> = events
        .iter()
        .filter(|e| field(e, "event=") == "spawn" && !e.contains("seed=helm_startup"))
        .map(|e| field(e, "bname="))
        .collect();
    assert_eq!(
        spawned, names,
        "every BEARING_POINT spawned its clone, in order"
    );
    let deaths = events
        .iter()
        .filter(|e| field(e, "event=") == "death" && field(e, "bname=").starts_with("bng-line-B"))
        .count();
    assert!(
        deaths > spawned.len() / 2,
        "{deaths} of {} died",
        spawned.len()
    );
    // Each clone takes its own point (the others' are a name mismatch to it).
    let results: Vec<&str> = posts("IVPHELM_UPDATE_RESULT")
        .map(|r| r.value.as_str())
        .filter(|r| r.contains("bhv=bng-line-B"))
        .collect();
    assert!(!results.iter().any(|r| r.contains("result=param_error")));
    let taken = results
        .iter()
        .filter(|r| r.contains("result=success"))
        .count();
    assert_eq!(taken, names.len());

    // The return completes at (0,0): its endflags end the mission (INACTIVE).
    assert!(
        v.wpt_completed
            .iter()
            .any(|(_, w)| w.contains("waypt_return")),
        "{text}"
    );
    let (x, y) = v.position.unwrap();
    assert!(x.hypot(y) < 8.0, "ended at ({x:.1},{y:.1})");
    std::fs::remove_dir_all(&out).unwrap();
}
