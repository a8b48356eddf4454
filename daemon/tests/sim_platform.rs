//! `backseat sim MISSION --platform sim`: the same mission through the platform framework
//! (the simulated vehicle behind the in-process driver, the adapter, the safety core and
//! the mixer, on simulated time paced at a warp) gives the plain sim's outcome: s1_alpha
//! completes, with deploy-to-complete time and distance within 5 % of the plain run.

mod common;

use std::process::Command;

use backseat::sim::{self, MissionSource, SimOptions};

/// `(seconds after deploy, metres run)` from a summary's `mission end` line.
fn mission_end(summary: &str) -> Option<(f64, f64)> {
    let line = summary
        .lines()
        .find(|l| l.trim_start().starts_with("mission end"))?;
    let open = line.find('(')?;
    let inner = &line[open + 1..line.rfind(')')?];
    let mut nums = inner
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter(|s| !s.is_empty())
        .filter_map(|s| s.parse::<f64>().ok());
    Some((nums.next()?, nums.next()?))
}

#[test]
fn s1_alpha_through_the_sim_platform_matches_the_plain_sim() {
    let shared = common::shared();
    let moos = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    if !moos.exists() {
        println!("skipping: {} not found", moos.display());
        return;
    }
    let plain = sim::run(
        &SimOptions::new(MissionSource::File(moos.clone()), backseat::cli::sim_helm()),
        |_| {},
    )
    .expect("plain sim runs");
    let plain = mission_end(&plain.summary.to_string()).expect("plain run completes");

    let out = std::env::temp_dir().join(format!("backseat-simplat-{}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_backseat"))
        .arg("sim")
        .arg(&moos)
        .args([
            "--platform",
            "sim",
            "--warp",
            "20",
            "--duration",
            "900",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (t, d) = mission_end(&text).unwrap_or_else(|| panic!("did not complete:\n{text}"));
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(t, plain.0) < 0.05,
        "time {t} vs plain {}:\n{text}",
        plain.0
    );
    assert!(
        rel(d, plain.1) < 0.05,
        "distance {d} vs plain {}:\n{text}",
        plain.1
    );
    let logs: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "alog"))
        .collect();
    assert_eq!(logs.len(), 1);
    let _ = std::fs::remove_dir_all(&out);
}
