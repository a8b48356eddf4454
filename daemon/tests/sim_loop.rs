//! The sim loop without a helm engine: the bundled mission's simulator, PID and node
//! reporter driven by a scripted DESIRED_* source ([`ScriptedHelm`]), in simulated time.
//! Checks the vehicle turns and moves as commanded, the alog is well formed and complete,
//! the run is byte-for-byte deterministic, and two vehicles see each other's reports.

use std::path::PathBuf;
use std::time::Duration;

use backseat::alog::parse_record;
use backseat::sim::{self, MissionSource, SimOptions, VehicleSpec};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-simloop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: Option<PathBuf>) -> SimOptions {
    // East at 2 m/s for 40 s, then north at 1.5 m/s for 30 s, then stop (MISSION=complete).
    let helm = sim::scripted_helm(vec![(0.0, 90.0, 2.0), (40.0, 0.0, 1.5), (70.0, 0.0, 0.0)]);
    let mut o = SimOptions::new(MissionSource::Bundled, helm);
    o.out_dir = out;
    o.duration = Duration::from_secs(200);
    o
}

#[test]
fn scripted_run_moves_the_vehicle_and_logs() {
    let dir = tmp("run");
    let run = sim::run(&opts(Some(dir.clone())), |_| {}).unwrap();
    let s = &run.summary;
    assert_eq!(s.vehicles.len(), 1);
    let v = &s.vehicles[0];
    assert_eq!(v.name, "bravo");
    assert_eq!(run.outcome.stop_reason, "mission ended", "{s}");
    let deploy = s.deploy_at.unwrap();
    assert!((2.0..3.0).contains(&deploy), "deploy at {deploy}");
    let (end_t, why) = v.ended.clone().unwrap();
    assert_eq!(why, "MISSION=complete");
    assert!((end_t - deploy - 70.0).abs() < 0.6, "{end_t}");
    // 40 s east at ~2 m/s (minus acceleration and the turn), then ~30 s north.
    let (x, y) = v.position.unwrap();
    assert!((70.0..100.0).contains(&x), "x={x}\n{s}");
    assert!((25.0..50.0).contains(&y), "y={y}\n{s}");
    assert!(v.distance > 100.0 && v.distance < 130.0, "{}", v.distance);
    assert!(run.outcome.sim_secs >= end_t + 5.0, "lingers after the end");

    // The alog: header, then records in the reference columns, every writer present.
    let alog = std::fs::read_to_string(dir.join("backseat_demo_bravo.alog")).unwrap();
    let mut lines = alog.lines();
    assert!(lines.next().unwrap().starts_with("%%%%"));
    assert_eq!(
        lines.next().unwrap(),
        "%% LOG FILE:       backseat_demo_bravo.alog"
    );
    let recs: Vec<_> = alog.lines().filter_map(parse_record).collect();
    assert!(recs.len() > 1000, "{}", recs.len());
    let has = |var: &str, src: &str| recs.iter().any(|r| r.var == var && r.source == src);
    assert!(has("NAV_X", "uSimMarineV22"));
    assert!(has("DESIRED_RUDDER", "pMarinePIDV22"));
    assert!(has("DESIRED_HEADING", "pHelmIvP"));
    assert!(has("NODE_REPORT_LOCAL", "pNodeReporter"));
    assert!(has("DEPLOY", "uPokeDB"));
    let clients = recs.iter().rfind(|r| r.var == "DB_CLIENTS").unwrap();
    assert_eq!(clients.source, "MOOSDB_bravo");
    assert!(clients.value.contains("pHelmIvP,") && clients.value.contains("uSimMarineV22,"));
    assert!(has("SURVEY_UPDATE", "uTimerScript") || end_t - deploy < 80.0);
    let nr = recs.iter().rfind(|r| r.var == "NODE_REPORT_LOCAL").unwrap();
    assert!(nr.value.starts_with("NAME=bravo,X="), "{}", nr.value);
    assert!(
        nr.value.contains("TYPE=kayak,COLOR=orange,MODE=DRIVE"),
        "{}",
        nr.value
    );
    // Times are relative to LOGSTART and never before it.
    assert!(recs.iter().all(|r| r.time >= 0.0 && r.time < 200.0));
    let svg = std::fs::read_to_string(dir.join("backseat_demo.svg")).unwrap();
    assert!(svg.contains("<polyline"));
    let text = s.to_string();
    assert!(text.contains("wrote "), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn same_mission_same_seed_same_bytes() {
    let (a, b) = (tmp("det_a"), tmp("det_b"));
    sim::run(&opts(Some(a.clone())), |_| {}).unwrap();
    sim::run(&opts(Some(b.clone())), |_| {}).unwrap();
    for f in ["backseat_demo_bravo.alog", "backseat_demo.svg"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x.len() > 1000);
        assert!(x == y, "{f} differs between identical runs");
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn two_vehicles_share_node_reports() {
    let mut o = opts(None);
    o.vehicles = vec![
        VehicleSpec::parse("abe").unwrap(),
        VehicleSpec::parse("ben:START_POS=x=0,y=60,heading=90,speed=0").unwrap(),
    ];
    let dir = tmp("multi");
    o.out_dir = Some(dir.clone());
    let run = sim::run(&o, |_| {}).unwrap();
    let s = &run.summary;
    assert_eq!(s.vehicles.len(), 2);
    let (a, b, d, _) = s.closest.clone().unwrap();
    assert_eq!((a.as_str(), b.as_str()), ("abe", "ben"));
    // Both go east then north in formation 60 m apart: never closer than ~60 m.
    assert!((55.0..=60.5).contains(&d), "closest {d}");
    let alog = std::fs::read_to_string(dir.join("backseat_demo_abe.alog")).unwrap();
    let got = alog
        .lines()
        .filter_map(parse_record)
        .filter(|r| r.var == "NODE_REPORT" && r.source == "pShare")
        .count();
    assert!(got > 50, "abe received {got} of ben's reports");
    assert!(alog.contains("NAME=ben,"));
    assert!(!alog
        .lines()
        .filter_map(parse_record)
        .any(|r| r.var == "NODE_REPORT" && r.value.starts_with("NAME=abe,")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn until_and_duration_stop_the_run() {
    let mut o = opts(None);
    o.until = Some("NAV_Y > 10".into());
    let run = sim::run(&o, |_| {}).unwrap();
    assert!(
        run.outcome.stop_reason.contains("--until"),
        "{}",
        run.outcome.stop_reason
    );
    assert!(run.summary.vehicles[0].position.unwrap().1 > 10.0);
    let mut o = opts(None);
    o.duration = Duration::from_secs(20);
    let run = sim::run(&o, |_| {}).unwrap();
    assert!(run.outcome.stop_reason.contains("duration"));
    assert!(run.outcome.sim_secs <= 20.0 + 1e-9);
}
