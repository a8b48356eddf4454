//! Acceptance of issue 12's closed loop (platforms spec §1e, §2.1): `backseat sim
//! alpha.moos --platform can --warp 10` — the helm → PID → mixer → DroneCAN RawCommand
//! and ArrayCommand frames on an in-process CAN bus → twin ESC and servo nodes → the
//! simulated vehicle, with esc.Status coming back — completes s1_alpha, and its
//! deploy-to-complete time and distance are within 5 % of the plain sim's (run here too,
//! with the mission's own simulator). The same through an SLCAN adapter twin on a pty
//! (`--platform slcan`), where every frame also travels as SLCAN text.
//!
//! Skips with a message where `../shared/fixtures` is absent.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use backseat::config::{MoosMode, RawConfig};
use backseat::service::daemon::{self, DaemonClock, DaemonSpec};
use backseat::service::notify::Notifier;
use backseat::sim::{self, MissionSource, Poke, PokeWhen, SimOptions, StopRule};
use backseat_e2e::shared_dir;

/// Deploy-to-complete time (s) and distance (m) of one run.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    time: f64,
    dist: f64,
}

fn plain(mission: &Path) -> Outcome {
    let mut o = SimOptions::new(
        MissionSource::File(mission.to_path_buf()),
        backseat::cli::sim_helm(),
    );
    o.duration = Duration::from_secs(900);
    let run = sim::run(&o, |_| {}).expect("the plain sim runs");
    let v = &run.summary.vehicles[0];
    let (end, why) = v.ended.clone().expect("the plain sim completes");
    assert_eq!(why, "MISSION=complete");
    Outcome {
        time: end - run.summary.deploy_at.unwrap(),
        dist: v.distance_at_end.unwrap(),
    }
}

/// What `backseat sim MISSION --platform NAME --warp 10` does.
fn platform(mission: &Path, name: &str) -> Outcome {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let mut raw = RawConfig::default();
    raw.mission.moos = Some(mission.to_path_buf());
    // No .alog files (as `--no-log`).
    raw.logging.dir = Some(String::new());
    let mut config = raw.validate().expect("default config");
    config.moos.mode = MoosMode::Off;
    let deploy = ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
        .iter()
        .map(|d| Poke::parse(d, PokeWhen::Deploy).unwrap())
        .collect();
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Simulated {
            start_epoch: 1_750_000_000.0,
            warp: 10.0,
        },
        helm: backseat::cli::sim_helm(),
        seed: 1,
        stop: StopRule {
            until: None,
            duration: Some(Duration::from_secs(900)),
            on_mission_end: true,
            linger: Duration::from_secs(5),
        },
        deploy,
        pokes: Vec::new(),
        twins: Some(backseat::platform::twins::setup(name).expect("known platform")),
        notifier: Arc::new(Notifier::disabled()),
        on_bound: None,
    };
    let report = rt
        .block_on(daemon::run(spec, std::future::pending()))
        .expect("the daemon runs");
    let outcome = report.outcome.expect("the app loop ended");
    assert_eq!(outcome.stop_reason, "mission ended", "{outcome:?}");
    let v = &report.records[0];
    let (end, why) = v.ended.clone().expect("the mission ends");
    assert_eq!(why, "MISSION=complete");
    Outcome {
        time: end - outcome.deploy_at.unwrap(),
        dist: v.distance_at_end.unwrap(),
    }
}

fn within_5_percent(name: &str, got: Outcome, want: Outcome) {
    println!(
        "{name}: {:.1} s, {:.1} m; plain sim {:.1} s, {:.1} m",
        got.time, got.dist, want.time, want.dist
    );
    assert!(
        (got.time - want.time).abs() <= 0.05 * want.time,
        "{name}: deploy-to-complete {:.1} s vs the plain sim's {:.1} s",
        got.time,
        want.time
    );
    assert!(
        (got.dist - want.dist).abs() <= 0.05 * want.dist,
        "{name}: distance {:.1} m vs the plain sim's {:.1} m",
        got.dist,
        want.dist
    );
}

#[test]
fn s1_alpha_over_can_frames_and_twin_escs() {
    let Some(shared) = shared_dir("s1_alpha over CAN") else {
        return;
    };
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let want = plain(&mission);
    within_5_percent("--platform can", platform(&mission, "can"), want);
}

#[test]
fn s1_alpha_over_slcan_and_twin_escs() {
    let Some(shared) = shared_dir("s1_alpha over SLCAN") else {
        return;
    };
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let want = plain(&mission);
    within_5_percent("--platform slcan", platform(&mission, "slcan"), want);
}
