//! Acceptance of issue 14: `backseat sim s1_alpha/alpha.moos --platform
//! heron|bluefin|iver|blueboat` completes the mission through each vendor front seat's
//! twin and real driver over the real transport (TCP, TCP, a pty, UDP), on simulated time
//! at warp 10: the five survey points in order, `MISSION=complete`, the vehicle back near
//! the return point (0,−20), and the front seat's own nav and commands in the loop
//! (`<NAME>_HEALTH` shows traffic both ways).
//!
//! Skips with a message where `../shared/fixtures` is absent.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use backseat::alog::parse_record;
use backseat::config::{MoosMode, RawConfig};
use backseat::service::daemon::{self, DaemonClock, DaemonSpec};
use backseat::sim::{Poke, PokeWhen, StopRule};
use backseat_e2e::shared_dir;

fn completes_s1_alpha(shared: &Path, platform: &str) {
    let out = std::env::temp_dir().join(format!(
        "backseat-platform-{platform}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let mut raw = RawConfig::default();
    raw.mission.moos = Some(shared.join("fixtures/missions/s1_alpha/alpha.moos"));
    raw.logging.dir = Some(out.display().to_string());
    let mut config = raw.validate().expect("config");
    config.moos.mode = MoosMode::Off;
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Simulated {
            start_epoch: 1.7e9,
            warp: 10.0,
        },
        helm: backseat::cli::sim_helm(),
        seed: 1,
        stop: StopRule {
            until: None,
            duration: Some(Duration::from_secs(900)),
            on_mission_end: true,
            linger: Duration::from_secs(2),
        },
        deploy: ["DEPLOY=true", "MOOS_MANUAL_OVERRIDE=false"]
            .iter()
            .map(|p| Poke::parse(p, PokeWhen::Deploy).unwrap())
            .collect(),
        pokes: Vec::new(),
        twins: Some(backseat::platform::twins::setup(platform).expect("a platform")),
        notifier: Arc::new(backseat::service::notify::Notifier::disabled()),
        on_bound: None,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let report = rt
        .block_on(daemon::run(spec, std::future::pending()))
        .expect("the daemon runs");
    let outcome = report.outcome.as_ref().expect("the app loop ran");
    assert_eq!(outcome.stop_reason, "mission ended", "{platform}");
    let v = &report.records[0];
    assert_eq!(
        v.ended.as_ref().map(|(_, w)| w.as_str()),
        Some("MISSION=complete"),
        "{platform}"
    );
    let survey: Vec<f64> = v
        .wpt_index
        .iter()
        .filter(|(_, b, _)| b == "waypt_survey")
        .map(|(_, _, i)| *i)
        .collect();
    assert_eq!(survey, [0.0, 1.0, 2.0, 3.0, 4.0], "{platform}");
    let &(_, x, y) = v.track.last().expect("a track");
    let home = (x.powi(2) + (y + 20.0).powi(2)).sqrt();
    assert!(home <= 12.0, "{platform}: ended {home:.1} m from (0,-20)");
    // The driver's health: frames or lines both ways, no errors.
    let health_var = format!("{}_HEALTH", platform.to_ascii_uppercase());
    let last_health = report
        .logs
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "alog"))
        .flat_map(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .filter_map(parse_record)
                .filter(|r| r.var == health_var)
                .map(|r| r.value)
                .collect::<Vec<_>>()
        })
        .last()
        .unwrap_or_else(|| panic!("no {health_var}"));
    let field = |k: &str| -> f64 {
        last_health
            .split(',')
            .find_map(|kv| kv.strip_prefix(&format!("{k}=")))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{k} in {last_health}"))
    };
    assert!(field("rx") > 1000.0, "{last_health}");
    assert!(field("tx") > 100.0, "{last_health}");
    assert_eq!(field("errors"), 0.0, "{last_health}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn heron_platform_completes_s1_alpha() {
    if let Some(shared) = shared_dir("--platform heron") {
        completes_s1_alpha(&shared, "heron");
    }
}

#[test]
fn bluefin_platform_completes_s1_alpha() {
    if let Some(shared) = shared_dir("--platform bluefin") {
        completes_s1_alpha(&shared, "bluefin");
    }
}

#[test]
fn iver_platform_completes_s1_alpha() {
    if let Some(shared) = shared_dir("--platform iver") {
        completes_s1_alpha(&shared, "iver");
    }
}

#[test]
fn blueboat_platform_completes_s1_alpha() {
    if let Some(shared) = shared_dir("--platform blueboat") {
        completes_s1_alpha(&shared, "blueboat");
    }
}
