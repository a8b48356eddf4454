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
    // Its uTimerScript uses random variables and resets, which the subset lacks.
    assert!(notes.contains("uTimerScript"), "{notes}");
    assert!(notes.contains("not simulated: pMarineViewer"), "{notes}");
    let (x, y) = s.vehicles[0].position.unwrap();
    assert!(x > 10.0 && y < -20.0, "({x},{y})");
}
