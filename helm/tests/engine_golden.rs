//! Golden tests of the helm engine with the project's own missions
//! (`tests/data/engine/`, see its README): scripted mail plus a kinematic stepper that
//! closes the loop; the posts are compared with `<name>.expected` and the key events are
//! asserted directly.

use backseat_helm::engine::posts::value_text;
use backseat_helm::engine::{Helm, HelmConfig, Mail, Output};
use backseat_helm::mission::parse_bhv_file;

mod engine_common;

use engine_common::{data, posts_of};

/// The helm configuration of vehicle `alpha`.
fn config() -> HelmConfig {
    engine_common::config("alpha")
}

/// Runs one of the project's missions as vehicle `alpha` (see `engine_common::run`).
fn run(bhv: &str, script: &str, end: f64, golden: &str) -> Vec<(f64, Output)> {
    engine_common::run("alpha", bhv, script, end, golden, &[])
}

#[test]
fn survey_mission() {
    let outs = run("survey.bhv", "survey.script", 200.0, "survey");
    let idx: Vec<String> = posts_of(&outs, "WPT_INDEX").map(|(_, v)| v).collect();
    assert_eq!(
        idx,
        ["0.00000", "1.00000", "2.00000", "0.00000"],
        "survey 0,1,2 then home 0"
    );
    let hits: Vec<String> = posts_of(&outs, "HIT").map(|(_, v)| v).collect();
    assert_eq!(hits, ["50,50", "50,0"], "wptflag on each new target");
    let mission: Vec<(f64, String)> = posts_of(&outs, "MISSION").collect();
    assert_eq!(mission.len(), 1);
    let (t_done, _) = mission[0];
    // The survey's completion iteration has no function (NothingToDo, grace), home takes
    // over (clear); after home completes: NothingToDo, then again with zeros.
    let allstops: Vec<String> = posts_of(&outs, "IVPHELM_ALLSTOP").map(|(_, v)| v).collect();
    assert_eq!(
        allstops,
        [
            "ManualOverride",
            "clear",
            "NothingToDo",
            "clear",
            "NothingToDo",
            "NothingToDo"
        ]
    );
    let speeds: Vec<f64> = outs
        .iter()
        .filter(|(t, _)| *t > 5.0 && *t < t_done - 40.0)
        .filter_map(|(_, o)| o.decision.as_ref().and_then(|d| d.speed()))
        .collect();
    assert!(
        speeds.iter().all(|s| (*s - 2.0).abs() < 1e-9),
        "survey speed 2"
    );
    // Home speed 1.5 near the end.
    let last_speed = outs
        .iter()
        .filter(|(t, _)| *t < t_done)
        .filter_map(|(_, o)| o.decision.as_ref().and_then(|d| d.speed()))
        .next_back();
    assert_eq!(last_speed, Some(1.5));
    let life: Vec<String> = posts_of(&outs, "IVPHELM_LIFE_EVENT")
        .map(|(_, v)| v)
        .collect();
    assert_eq!(life.len(), 4, "{life:?}");
    assert!(life[2].contains("bname=survey, btype=BHV_Waypoint, event=death"));
    assert!(life[3].contains("bname=home, btype=BHV_Waypoint, event=death"));
}

#[test]
fn survey_with_speed_update() {
    let outs = run("survey.bhv", "survey_update.script", 60.0, "survey_update");
    let speed_at = |lo: f64, hi: f64| -> Vec<f64> {
        outs.iter()
            .filter(|(t, _)| *t > lo && *t < hi)
            .filter_map(|(_, o)| o.decision.as_ref().and_then(|d| d.speed()))
            .collect()
    };
    assert!(speed_at(5.0, 19.9).iter().all(|s| *s == 2.0));
    assert!(speed_at(20.1, 60.0).iter().all(|s| *s == 1.0));
    let results: Vec<String> = posts_of(&outs, "IVPHELM_UPDATE_RESULT")
        .map(|(_, v)| v)
        .collect();
    assert_eq!(results.len(), 2, "{results:?}");
    assert!(
        results[0].contains("result=success,val=speed=1"),
        "{results:?}"
    );
    assert!(results[1].contains("result=param_error"), "{results:?}");
    let warn: Vec<String> = posts_of(&outs, "BHV_CONFIG_WARNING")
        .map(|(_, v)| v)
        .collect();
    assert_eq!(
        warn,
        ["Faulty update for behavior: survey. Bad parameter(s): speeed"]
    );
}

#[test]
fn mode_changes() {
    let outs = run("modes.bhv", "modes.script", 25.0, "modes");
    let modes: Vec<String> = posts_of(&outs, "MODE").map(|(_, v)| v).collect();
    assert_eq!(
        modes,
        ["INACTIVE", "ACTIVE:TRANSIT", "ACTIVE:RETURNING", "INACTIVE"]
    );
    let hdg = |lo: f64, hi: f64| -> Vec<f64> {
        outs.iter()
            .filter(|(t, _)| *t > lo && *t < hi)
            .filter_map(|(_, o)| o.decision.as_ref().and_then(|d| d.heading()))
            .collect()
    };
    assert!(!hdg(3.0, 9.9).is_empty() && hdg(3.0, 9.9).iter().all(|h| *h == 90.0));
    assert!(!hdg(10.1, 19.9).is_empty() && hdg(10.1, 19.9).iter().all(|h| *h == 270.0));
    assert!(hdg(20.1, 25.0).is_empty());
}

#[test]
fn spawning_and_death() {
    let outs = run("spawn.bhv", "spawn.script", 15.0, "spawn");
    let life: Vec<String> = posts_of(&outs, "IVPHELM_LIFE_EVENT")
        .map(|(_, v)| v)
        .collect();
    let spawned: Vec<&String> = life.iter().filter(|l| l.contains("event=spawn")).collect();
    let died: Vec<&String> = life.iter().filter(|l| l.contains("event=death")).collect();
    assert_eq!(spawned.len(), 5, "2 at startup + 3 spawns: {life:?}");
    for n in ["avoid_gilda", "avoid_henry", "avoid_ike"] {
        assert!(
            spawned.iter().any(|l| l.contains(&format!("bname={n},"))),
            "{n}"
        );
        assert!(
            died.iter().any(|l| l.contains(&format!("bname={n},"))),
            "{n}"
        );
    }
    assert!(spawned
        .iter()
        .any(|l| l.contains("seed=name=gilda # heading=30")));
    assert_eq!(died.len(), 3);
    let spawned_flags: Vec<String> = posts_of(&outs, "SPAWNED").map(|(_, v)| v).collect();
    assert_eq!(spawned_flags, ["avoid_gilda", "avoid_henry", "avoid_ike"]);
    let gone: Vec<String> = posts_of(&outs, "GONE").map(|(_, v)| v).collect();
    assert_eq!(gone, ["avoid_gilda", "avoid_henry", "avoid_ike"]);
    let results: Vec<String> = posts_of(&outs, "IVPHELM_UPDATE_RESULT")
        .map(|(_, v)| v)
        .collect();
    assert!(
        results.iter().any(|r| r.starts_with("bhv=avoid_gilda,")
            && r.contains("result=success,val=name=gilda # heading=35")),
        "{results:?}"
    );
    // While gilda (pwt 50, 30°→35°) lives it dominates base_hdg (pwt 10, 0°).
    let h = outs
        .iter()
        .find(|(t, _)| *t > 6.5)
        .and_then(|(_, o)| o.decision.as_ref().and_then(|d| d.heading()));
    assert!(matches!(h, Some(x) if (30.0..=60.0).contains(&x)), "{h:?}");
    let last = outs
        .last()
        .and_then(|(_, o)| o.decision.as_ref().and_then(|d| d.heading()));
    assert_eq!(last, Some(0.0), "back to base heading after the deaths");
}

#[test]
fn allstop_reasons() {
    let outs = run("allstop.bhv", "allstop.script", 14.0, "allstop");
    let stops: Vec<(f64, String)> = posts_of(&outs, "IVPHELM_ALLSTOP").collect();
    let reasons: Vec<&str> = stops.iter().map(|(_, v)| v.as_str()).collect();
    assert_eq!(
        reasons,
        [
            "ManualOverride",
            "NothingToDo",
            "NothingToDo",
            // Third consecutive no-decision episode: no grace, zeros at once.
            "MissingDecVars:course",
            "clear",
            "ManualOverride"
        ]
    );
    let errs: Vec<String> = posts_of(&outs, "BHV_ERROR").map(|(_, v)| v).collect();
    assert!(
        errs.iter().all(|e| e == "MissingDecVars:course"),
        "{errs:?}"
    );
    // Zeros are posted once per episode, after one iteration of grace.
    let zeros: Vec<f64> = posts_of(&outs, "DESIRED_SPEED")
        .filter(|(_, v)| v == "0.00000")
        .map(|(t, _)| t)
        .collect();
    assert_eq!(zeros.len(), 4, "{zeros:?}");
}

#[test]
fn determinism_two_runs_identical() {
    let a = run("spawn.bhv", "spawn.script", 15.0, "spawn");
    let b = run("spawn.bhv", "spawn.script", 15.0, "spawn");
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn spawn_with_invalid_name_aborts() {
    let mission = parse_bhv_file(&data("spawn.bhv")).unwrap();
    let mut helm = Helm::new(config(), mission).unwrap();
    let mut nav = vec![
        Mail::new("NAV_X", 0.0, 0.0),
        Mail::new("NAV_Y", 0.0, 0.0),
        Mail::new("NAV_HEADING", 0.0, 0.0),
        Mail::new("NAV_SPEED", 0.0, 0.0),
        Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0),
    ];
    helm.tick(0.0, &nav);
    nav.clear();
    nav.push(Mail::new("CONTACT_INFO", "name=bad name # heading=3", 1.0));
    let out = helm.tick(1.5, &nav);
    let life: Vec<String> = out
        .posts
        .iter()
        .filter(|p| p.var == "IVPHELM_LIFE_EVENT")
        .map(|p| value_text(&p.value))
        .collect();
    assert!(
        life.iter()
            .any(|l| l.contains("bname=avoid_bad name") && l.contains("event=abort")),
        "{life:?}"
    );
    assert!(!helm.behavior_names().iter().any(|n| n.contains("bad")));
}
