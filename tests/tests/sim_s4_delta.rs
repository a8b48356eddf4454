//! Acceptance: s4_delta (a UUV on a depth domain: loiter, a bowtie survey, periodic
//! surfacing marked by uTimerScript's GPS_UPDATE_RECEIVED, BHV_MaxDepth, return), run
//! unchanged by `backseat sim` with the schedule of `shared/fixtures/README.md`: deploy;
//! `SURVEY=true` 200 s later; `RETURN=true` 100 s after the survey ends. Reference
//! outcome: modes LOITERING, SURVEYING, LOITERING, RETURNING, INACTIVE; 11 survey
//! cycles; max depth 7.26 m (MaxDepth 7, tolerance 1); `BHV_ERROR
//! MissingDecVars:speed,course` for one iteration at each mode change where only depth
//! behaviours are active.
//!
//! Skips where `../shared` is absent.

use std::time::Duration;

use backseat::alog::{parse_record, AlogRecord};
use backseat::sim::{self, MissionSource, Poke, PokeWhen, SimOptions};
use backseat_e2e::shared_dir;
use backseat_helm::logic::Condition;

#[test]
fn s4_delta_loiter_survey_surface_return() {
    let Some(shared) = shared_dir("s4_delta acceptance") else {
        return;
    };
    let out = std::env::temp_dir().join(format!("backseat-s4-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(shared.join("fixtures/missions/s4_delta/delta.moos")),
        backseat::cli::sim_helm(),
    );
    o.out_dir = Some(out.clone());
    o.pokes.push(
        Poke::parse(
            "SURVEY=true",
            PokeWhen::AfterDeploy(Duration::from_secs(200)),
        )
        .unwrap(),
    );
    // The survey has ended: its endflag put SURVEY back to false after it posted
    // WPT_INDEX (which nothing posts before the survey).
    let ended = Condition::parse("(SURVEY = false) and (WPT_INDEX >= 0)").unwrap();
    o.pokes.push(
        Poke::parse(
            "RETURN=true",
            PokeWhen::AfterCondition(ended, Duration::from_secs(100)),
        )
        .unwrap(),
    );
    o.until = Some("MODE = INACTIVE".into());
    o.duration = Duration::from_secs(2500);
    let run = sim::run(&o, |_| {}).expect("s4_delta runs");
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    assert!(run.outcome.stop_reason.contains("--until"), "{text}");
    assert!(
        !text.contains("uTimerScript not started"),
        "the GPS script runs: {text}"
    );
    let modes: Vec<&str> = v.modes.iter().map(|(_, m)| m.as_str()).collect();
    assert_eq!(
        modes,
        [
            "ACTIVE:LOITERING",
            "ACTIVE:SURVEYING",
            "ACTIVE:LOITERING",
            "ACTIVE:RETURNING",
            "INACTIVE"
        ],
        "{text}"
    );
    let t_of = |i: usize| v.modes[i].0;
    let deploy = s.deploy_at.unwrap();
    assert!((t_of(1) - deploy - 200.0).abs() < 1.0, "{text}");
    assert!((t_of(3) - t_of(2) - 100.0).abs() < 1.0, "{text}");

    let alog = std::fs::read_to_string(out.join("delta_henry.alog")).unwrap();
    let recs: Vec<AlogRecord> = alog.lines().filter_map(parse_record).collect();
    let posts = |var: &'static str| recs.iter().filter(move |r| r.var == var);

    // 11 survey cycles: WPT_STAT counts cycles 0..=10, then the survey completes.
    let cycles = posts("WPT_STAT")
        .filter(|r| r.value.contains("behavior-name=waypt_survey"))
        .filter_map(|r| r.value.split("cycles=").nth(1))
        .filter_map(|c| c.split(',').next()?.parse::<u32>().ok())
        .max();
    assert_eq!(cycles, Some(10), "{text}");
    assert!(
        v.wpt_completed
            .iter()
            .any(|(_, w)| w.contains("waypt_survey")),
        "{text}"
    );

    // Depth: ConstantDepth asks for 50 m, MaxDepth (pwt 200) holds it near 7 m.
    let depths: Vec<(f64, f64)> = posts("NAV_DEPTH")
        .filter_map(|r| Some((r.time, r.as_f64()?)))
        .collect();
    let max = depths.iter().map(|d| d.1).fold(0.0, f64::max);
    assert!((6.0..=8.0).contains(&max), "max depth {max:.2} m");

    // Periodic surfacing in the first loiter (period 120 s): the vehicle comes up, the
    // behaviour counts its time at the surface, and the GPS script (condition
    // TIME_AT_SURFACE > 3, a 20–120 s start delay) marks it.
    let surfaced = depths
        .iter()
        .find(|(t, d)| *t > deploy + 100.0 && *d <= 0.5)
        .map(|d| d.0);
    let surfaced = surfaced.unwrap_or_else(|| panic!("never surfaced: {text}"));
    assert!(surfaced < t_of(1), "surfaces while loitering");
    let awake = posts("TIME_AT_SURFACE")
        .find(|r| r.as_f64().is_some_and(|x| x > 3.0))
        .map(|r| r.time)
        .expect("TIME_AT_SURFACE > 3");
    let gps = posts("GPS_UPDATE_RECEIVED")
        .next()
        .expect("the script posts GPS_UPDATE_RECEIVED");
    assert_eq!(gps.source, "uTimerScript");
    assert!(gps.value.starts_with("RCVD_"), "{}", gps.value);
    assert!(gps.time >= awake + 20.0, "after the start delay");

    // BHV_ERROR only `MissingDecVars:speed,course`, each for one iteration just before
    // a mode change (only the depth behaviours were active).
    assert!(!v.bhv_errors.is_empty(), "{text}");
    for (t, e) in &v.bhv_errors {
        assert_eq!(e, "MissingDecVars:speed,course", "{text}");
        assert!(
            v.modes.iter().any(|(tm, _)| tm - t >= 0.0 && tm - t <= 0.5),
            "BHV_ERROR at {t} not at a mode change: {text}"
        );
    }
    // The return: waypt_return completes near (0,0) and the helm has nothing to do.
    assert!(
        v.wpt_completed
            .iter()
            .any(|(_, w)| w.contains("waypt_return")),
        "{text}"
    );
    let (x, y) = v.position.unwrap();
    assert!(x.hypot(y) < 8.0, "ended at ({x:.1},{y:.1})");
    assert!(
        v.allstops
            .iter()
            .any(|(t, a)| *t >= t_of(4) - 0.5 && a == "NothingToDo"),
        "{text}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
