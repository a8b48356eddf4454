//! `backseat sim` loads the unmodified MOOS-IvP acceptance missions of
//! `shared/fixtures/missions` (spec §13.1): every app block it implements is configured
//! from the mission as written, and the loop runs. The helm here is a scripted stand-in,
//! so these tests check the mission plumbing, not the helm's decisions.

use std::time::Duration;

use backseat::sim::{self, MissionSource, SimOptions};
use backseat_e2e::shared_dir;

fn run_scripted(rel: &str, secs: u64) -> Option<sim::SimRun> {
    let shared = shared_dir(rel)?;
    let path = shared.join("fixtures/missions").join(rel);
    let helm = sim::scripted_helm(vec![(0.0, 135.0, 1.5), (1000.0, 0.0, 0.0)]);
    let mut o = SimOptions::new(MissionSource::File(path), helm);
    o.duration = Duration::from_secs(secs);
    Some(sim::run(&o, |_| {}).expect("mission runs"))
}

#[test]
fn s1_alpha_apps_start_from_the_mission_file() {
    let Some(run) = run_scripted("s1_alpha/alpha.moos", 60) else {
        return;
    };
    let s = &run.summary;
    let v = &s.vehicles[0];
    assert_eq!(v.name, "alpha");
    // Start pose of the mission: (0,-20), heading 180, then south-east at 1.5 m/s.
    let (x, y) = v.position.unwrap();
    assert!(x > 20.0 && y < -40.0, "({x},{y})\n{s}");
    let notes = s.notes.join("\n");
    assert!(
        notes.contains("not simulated: pMarineViewer, uProcessWatch, pRealm"),
        "{notes}"
    );
}

#[test]
fn s3_charlie_legacy_apps_and_dual_state() {
    let Some(run) = run_scripted("s3_charlie/charlie.moos", 40) else {
        return;
    };
    let s = &run.summary;
    assert_eq!(s.vehicles[0].name, "charlie");
    let notes = s.notes.join("\n");
    // Its uTimerScript (random variables, resets, time warp, gated by WIND_GUSTS) runs.
    assert!(!notes.contains("uTimerScript"), "{notes}");
    assert!(notes.contains("not simulated: pMarineViewer"), "{notes}");
    let (x, y) = s.vehicles[0].position.unwrap();
    assert!(x > 10.0 && y < -20.0, "({x},{y})");
}

#[test]
fn m2_berta_two_vehicles_from_the_meta_files() {
    let Some(shared) = shared_dir("m2_berta meta files") else {
        return;
    };
    let dir = shared.join("fixtures/missions/m2_berta");
    let helm = sim::scripted_helm(vec![(0.0, 180.0, 2.0), (1000.0, 0.0, 0.0)]);
    let mut o = SimOptions::new(MissionSource::File(dir.join("meta_vehicle.moos")), helm);
    o.bhv_files = vec![dir.join("meta_vehicle.bhv")];
    for (k, v) in [
        ("WARP", "10"),
        ("IP_ADDR", "localhost"),
        ("SHORE_IP", "localhost"),
        ("SHORE_PSHARE", "9200"),
        ("XMODE", "SIM"),
        ("STOCK_SPD", "2"),
        ("MAX_SPD", "2"),
    ] {
        o.macros.push((k.into(), v.into()));
    }
    o.vehicles = vec![
        sim::VehicleSpec::parse(
            "abe:START_POS=x=0,y=0,heading=180;LOITER_POS=x=0,y=-75;MOOS_PORT=9001;PSHARE_PORT=9201",
        )
        .unwrap(),
        sim::VehicleSpec::parse(
            "ben:START_POS=x=180,y=0,heading=180;LOITER_POS=x=125,y=-50;MOOS_PORT=9002;PSHARE_PORT=9202",
        )
        .unwrap(),
    ];
    o.duration = Duration::from_secs(40);
    let run = sim::run(&o, |_| {}).expect("m2_berta runs");
    let s = &run.summary;
    let names: Vec<&str> = s.vehicles.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["abe", "ben"]);
    // Both head south from their start points, 180 m apart.
    let (a, b) = (
        s.vehicles[0].position.unwrap(),
        s.vehicles[1].position.unwrap(),
    );
    assert!(a.1 < -30.0 && b.1 < -30.0, "{a:?} {b:?}");
    assert!((b.0 - a.0 - 180.0).abs() < 1.0, "{a:?} {b:?}");
    let (_, _, d, _) = s.closest.clone().unwrap();
    assert!((d - 180.0).abs() < 1.0, "{d}");
    let notes = s.notes.join("\n");
    // pContactMgrV20 runs as a simulated app (daemon/src/apps/contact_manager.rs).
    assert!(notes.contains("not simulated"), "{notes}");
    assert!(!notes.contains("pContactMgrV20"), "{notes}");
}
