//! Golden tests of the helm engine with the project's own missions
//! (`tests/data/engine/`, see its README): scripted mail plus a kinematic stepper that
//! closes the loop; the posts are compared with `<name>.expected` and the key events are
//! asserted directly.

use backseat_helm::engine::posts::value_text;
use backseat_helm::engine::replay::{parse_script, run_script};
use backseat_helm::engine::{Helm, HelmConfig, Mail, Output};
use backseat_helm::logic::Value;
use backseat_helm::mission::parse_bhv_file;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/engine")
        .join(name)
}

/// A point-mass vehicle: turns toward DESIRED_HEADING at ≤ 30°/s, takes DESIRED_SPEED.
struct Stepper {
    x: f64,
    y: f64,
    hdg: f64,
    spd: f64,
    last: f64,
}

impl Stepper {
    fn step(&mut self, t: f64, out: &Output) -> Vec<Mail> {
        let dt = t - self.last;
        self.last = t;
        for p in &out.posts {
            match (p.var.as_str(), &p.value) {
                ("DESIRED_HEADING", Value::Double(h)) => {
                    let d = (h - self.hdg + 540.0).rem_euclid(360.0) - 180.0;
                    let lim = 30.0 * 0.25;
                    self.hdg = (self.hdg + d.clamp(-lim, lim)).rem_euclid(360.0);
                }
                ("DESIRED_SPEED", Value::Double(s)) => self.spd = *s,
                _ => {}
            }
        }
        let _ = dt;
        let r = self.hdg.to_radians();
        self.x += self.spd * 0.25 * r.sin();
        self.y += self.spd * 0.25 * r.cos();
        let t1 = t + 0.1;
        vec![
            Mail::new("NAV_X", self.x, t1),
            Mail::new("NAV_Y", self.y, t1),
            Mail::new("NAV_HEADING", self.hdg, t1),
            Mail::new("NAV_SPEED", self.spd, t1),
            Mail::new("NAV_DEPTH", 0.0, t1),
        ]
    }
}

fn config() -> HelmConfig {
    HelmConfig::from_params(
        "alpha",
        &[
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), "speed:0:4:41".into()),
        ],
    )
}

/// Runs mission `bhv` with `script` for `end` seconds; returns the outputs and checks
/// the golden file `<golden>.expected`.
fn run(bhv: &str, script: &str, end: f64, golden: &str) -> Vec<(f64, Output)> {
    let mission = parse_bhv_file(&data(bhv)).unwrap();
    let mut helm = Helm::new(config(), mission).unwrap();
    let text = std::fs::read_to_string(data(script)).unwrap();
    let events = parse_script(&text).unwrap();
    let mut st = Stepper {
        x: 0.0,
        y: 0.0,
        hdg: 0.0,
        spd: 0.0,
        last: 0.0,
    };
    let mut first = st.step(0.0, &Output::default());
    for m in &mut first {
        m.time = 0.0;
    }
    let mut all = events.clone();
    all.splice(
        0..0,
        first
            .into_iter()
            .map(|mail| backseat_helm::engine::replay::ScriptEvent { t: -1.0, mail }),
    );
    let outs = run_script(&mut helm, &all, 0.0, 0.25, end, &mut |t, o| st.step(t, o));
    let mut text = String::new();
    let mut last_state = String::new();
    for (t, o) in &outs {
        for p in &o.posts {
            if p.var.starts_with("VIEW_")
                || p.var == "IVPHELM_SUMMARY"
                || p.var == "IVPHELM_LEDGER_SUMMARY"
            {
                continue;
            }
            let v = value_text(&p.value);
            if p.var == "IVPHELM_STATE" {
                if v == last_state {
                    continue;
                }
                last_state = v.clone();
            }
            text.push_str(&format!("{t:.2} {}={v}\n", p.var));
        }
    }
    let path = data(&format!("{golden}.expected"));
    if std::env::var_os("BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("{} missing: run with BLESS=1", path.display()));
    if expected != text {
        let diff: Vec<String> = expected
            .lines()
            .zip(text.lines())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .take(10)
            .map(|(i, (a, b))| format!("line {}: expected `{a}`, got `{b}`", i + 1))
            .collect();
        panic!(
            "{golden}: output differs from golden ({} vs {} lines):\n{}",
            expected.lines().count(),
            text.lines().count(),
            diff.join("\n")
        );
    }
    outs
}

fn posts_of<'a>(
    outs: &'a [(f64, Output)],
    var: &'a str,
) -> impl Iterator<Item = (f64, String)> + 'a {
    outs.iter().flat_map(move |(t, o)| {
        o.posts
            .iter()
            .filter(move |p| p.var == var)
            .map(move |p| (*t, value_text(&p.value)))
    })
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
