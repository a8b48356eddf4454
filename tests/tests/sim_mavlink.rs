//! `backseat sim shared/fixtures/missions/s1_alpha/alpha.moos --platform mavlink --warp 10`
//! (issue 13): the mission runs through the real `mavlink` driver and the Rover twin over
//! UDP on 127.0.0.1 (GUIDED velocity targets in, GLOBAL_POSITION_INT and the rest out)
//! to `MISSION=complete`, with deploy-to-complete within 5 % of the plain `backseat sim`
//! of the same mission (the twin adds a link and the autopilot's target timing, not a
//! different vehicle).

use std::time::Duration;

use backseat::alog::parse_record;
use backseat::sim::{self, MissionSource, SimOptions};
use backseat_e2e::shared_dir;
use clap::Parser;

#[test]
fn s1_alpha_completes_through_the_mavlink_twin() {
    let Some(shared) = shared_dir("sim --platform mavlink") else {
        return;
    };
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let out = std::env::temp_dir().join(format!("backseat-simmav-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let cli = backseat::cli::Cli::try_parse_from([
        "backseat",
        "sim",
        mission.to_str().unwrap(),
        "--platform",
        "mavlink",
        "--warp",
        "10",
        "--duration",
        "700",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(backseat::cli::execute(cli, std::future::pending()))
        .expect("sim --platform mavlink runs");
    let alog = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "alog"))
        .expect("an alog");
    let text = std::fs::read_to_string(&alog).unwrap();
    let recs: Vec<_> = text.lines().filter_map(parse_record).collect();
    let first = |var: &str, val: &str| {
        recs.iter()
            .find(|r| r.var == var && r.value.contains(val))
            .map(|r| r.time)
    };
    let complete = first("MISSION", "complete").expect("MISSION=complete");
    let deploy = first("DEPLOY", "true").expect("DEPLOY");
    assert!(first("MAVLINK_MODE", "GUIDED").is_some());
    assert!(first("MAVLINK_STREAMS", "accepted 7").is_some());
    assert!(first("BACKSEAT_STATE", "COMMAND").is_some());
    assert!(first("NAV_HEADING_SOURCE", "autopilot").is_some());
    assert!(recs
        .iter()
        .any(|r| r.var == "BACKSEAT_SETPOINT" && r.value.starts_with("heading=")));

    // The plain sim of the same mission.
    let mut o = SimOptions::new(MissionSource::File(mission), backseat::cli::sim_helm());
    o.duration = Duration::from_secs(700);
    let run = sim::run(&o, |_| {}).expect("the plain sim runs");
    let (end, why) = run.summary.vehicles[0].ended.clone().expect("ended");
    assert_eq!(why, "MISSION=complete");
    let plain = end - run.summary.deploy_at.unwrap();
    let twin = complete - deploy;
    assert!(
        (twin - plain).abs() <= 0.05 * plain,
        "deploy-to-complete {twin:.1} s through the twin vs {plain:.1} s plain"
    );
    let _ = std::fs::remove_dir_all(&out);
}
