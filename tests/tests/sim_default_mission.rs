//! `backseat sim` with no arguments: the bundled mission, with the real helm, finishes
//! (survey, speed update, loiter lap, return, `MISSION=complete`), and the same mission,
//! seed and flags give byte-identical logs.

use std::path::PathBuf;

use backseat::alog::parse_record;
use backseat::cli::{sim_options, Cli, Command};
use backseat::sim;
use clap::Parser;

fn run_default(out: &std::path::Path) -> sim::SimRun {
    let cli = Cli::try_parse_from(["backseat", "sim", "--out", &out.display().to_string()])
        .expect("arguments parse");
    let Command::Sim(args) = cli.command else {
        panic!("not sim");
    };
    let opts = sim_options(&args).expect("options");
    sim::run(&opts, |_| {}).expect("default mission runs")
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("backseat-default-{}-{name}", std::process::id()))
}

#[test]
fn default_mission_completes() {
    let out = tmp("run");
    let run = run_default(&out);
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    assert_eq!(v.name, "bravo");
    assert_eq!(
        v.ended.as_ref().map(|e| e.1.as_str()),
        Some("MISSION=complete"),
        "{text}"
    );
    let reached: Vec<(String, u32)> = v.waypoints_reached();
    for (bhv, n) in [("survey", 6), ("return", 1)] {
        assert!(
            reached.contains(&(bhv.to_string(), n)),
            "{bhv}: {reached:?}\n{text}"
        );
    }
    assert!(v.bhv_errors.is_empty(), "{text}");
    let (x, y) = v.position.unwrap();
    assert!(x.hypot(y) < 10.0, "home at ({x:.1},{y:.1})");
    // The timed update reached the survey and changed its speed.
    let alog = std::fs::read_to_string(out.join("backseat_demo_bravo.alog")).unwrap();
    let recs: Vec<_> = alog.lines().filter_map(parse_record).collect();
    let upd = recs
        .iter()
        .find(|r| r.var == "IVPHELM_UPDATE_RESULT")
        .expect("update result");
    assert!(upd.value.contains("bhv=survey") && upd.value.contains("result=success"));
    assert!(recs
        .iter()
        .any(|r| r.var == "DESIRED_SPEED" && r.as_f64() == Some(2.4) && r.time > upd.time));
    // The loiter went round its hexagon and completed by slingshot (a full turn).
    let mut vertices: Vec<&str> = recs
        .iter()
        .filter(|r| r.var == "LOITER_INDEX")
        .map(|r| r.value.as_str())
        .collect();
    vertices.sort_unstable();
    vertices.dedup();
    assert!(vertices.len() >= 5, "loiter vertices {vertices:?}");
    assert!(recs
        .iter()
        .any(|r| r.var == "LOITER_COMPLETE" && r.value == "true"));
    assert!(out.join("backseat_demo.svg").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn default_mission_logs_are_deterministic() {
    let (a, b) = (tmp("det_a"), tmp("det_b"));
    run_default(&a);
    run_default(&b);
    for f in ["backseat_demo_bravo.alog", "backseat_demo.svg"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x.len() > 10_000, "{f}");
        assert!(x == y, "{f} differs between identical runs");
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}
