//! Acceptance (issue 11): `backseat sim s1_alpha/alpha.moos --platform nmea --warp 10`
//! runs the simulated vehicle through the NMEA twin → pty → the real `nmea` driver → the
//! platform adapter → the bus (the world's thrust from the mixer through a nav-less
//! `SimDriver`), and completes the mission with the same outcome as the plain `backseat
//! sim` of the same mission, within the noise: both post `MISSION=complete`, pass the five
//! survey points in order within their slip radius, and take the same time and distance
//! from deploy to complete to within 3 %. The NMEA run's navigation really came through
//! the driver: NAV_HEADING_SOURCE is `hdt`, GPS_HEALTH counts sentences and no errors.
//! Both runs go through the CLI in-process; the comparison reads their `.alog`s.

use std::path::{Path, PathBuf};

use backseat::alog::{parse_record, AlogRecord};
use backseat_e2e::shared_dir;
use clap::Parser;

/// What a run did, from its log.
#[derive(Debug)]
struct Outcome {
    deploy: f64,
    complete: f64,
    distance: f64,
    survey_closest: Vec<f64>,
    wpt_index: Vec<f64>,
    recs: Vec<AlogRecord>,
}

fn the_alog(dir: &Path) -> PathBuf {
    let logs: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "alog"))
        .collect();
    assert_eq!(logs.len(), 1, "{logs:?}");
    logs[0].clone()
}

fn outcome(alog: &Path) -> Outcome {
    let text = std::fs::read_to_string(alog).unwrap();
    let recs: Vec<AlogRecord> = text.lines().filter_map(parse_record).collect();
    let first = |var: &str, val: &str| {
        recs.iter()
            .find(|r| r.var == var && r.value == val)
            .map(|r| r.time)
            .unwrap_or_else(|| panic!("no {var}={val} in {}", alog.display()))
    };
    let deploy = first("DEPLOY", "true");
    let complete = first("MISSION", "complete");
    // The track as NAV_X/NAV_Y pairs (the latest of each at every NAV_Y).
    let mut x = None;
    let mut track = Vec::new();
    for r in &recs {
        match r.var.as_str() {
            "NAV_X" => x = r.as_f64(),
            "NAV_Y" => {
                if let (Some(x), Some(y)) = (x, r.as_f64()) {
                    track.push((r.time, x, y));
                }
            }
            _ => {}
        }
    }
    let mut distance = 0.0;
    for w in track.windows(2) {
        if w[1].0 > deploy && w[1].0 <= complete {
            distance += ((w[1].1 - w[0].1).powi(2) + (w[1].2 - w[0].2).powi(2)).sqrt();
        }
    }
    let pts = [
        (60.0, -40.0),
        (60.0, -160.0),
        (150.0, -160.0),
        (180.0, -100.0),
        (150.0, -40.0),
    ];
    let mut t_prev = deploy;
    let mut survey_closest = Vec::new();
    for (px, py) in pts {
        let (t, d) = track
            .iter()
            .filter(|(t, _, _)| *t >= t_prev)
            .map(|(t, x, y)| (*t, ((x - px).powi(2) + (y - py).powi(2)).sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        survey_closest.push(d);
        t_prev = t;
    }
    let wpt_index = recs
        .iter()
        .filter(|r| r.var == "WPT_INDEX" && r.source.ends_with(":waypt_survey"))
        .filter_map(|r| r.as_f64())
        .fold(Vec::new(), |mut v, i| {
            if v.last() != Some(&i) {
                v.push(i);
            }
            v
        });
    Outcome {
        deploy,
        complete,
        distance,
        survey_closest,
        wpt_index,
        recs,
    }
}

fn run_cli(args: &[&str]) {
    let cli = backseat::cli::Cli::try_parse_from(args).expect("arguments parse");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(backseat::cli::execute(cli, std::future::pending::<()>()))
        .expect("the run succeeds");
}

#[test]
fn s1_alpha_through_the_nmea_twin_matches_the_plain_sim() {
    let Some(shared) = shared_dir("sim --platform nmea") else {
        return;
    };
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let mission = mission.to_str().unwrap();
    let base = std::env::temp_dir().join(format!("backseat-nmea-platform-{}", std::process::id()));
    let (plain_dir, nmea_dir) = (base.join("plain"), base.join("nmea"));
    let _ = std::fs::remove_dir_all(&base);
    run_cli(&[
        "backseat",
        "sim",
        mission,
        "--out",
        plain_dir.to_str().unwrap(),
        "-q",
    ]);
    run_cli(&[
        "backseat",
        "sim",
        mission,
        "--platform",
        "nmea",
        "--warp",
        "10",
        "--out",
        nmea_dir.to_str().unwrap(),
        "-q",
    ]);
    let plain = outcome(&the_alog(&plain_dir));
    let nmea = outcome(&the_alog(&nmea_dir));
    let (tp, tn) = (plain.complete - plain.deploy, nmea.complete - nmea.deploy);
    println!(
        "plain: deploy-to-complete {tp:.1} s, {:.1} m, survey closest {:?}\n\
         nmea:  deploy-to-complete {tn:.1} s, {:.1} m, survey closest {:?}",
        plain.distance, plain.survey_closest, nmea.distance, nmea.survey_closest
    );
    for o in [&plain, &nmea] {
        assert_eq!(o.wpt_index, [0.0, 1.0, 2.0, 3.0, 4.0], "{:?}", o.wpt_index);
        for d in &o.survey_closest {
            assert!(*d <= 15.0, "{:?}", o.survey_closest);
        }
    }
    assert!((tn - tp).abs() <= 0.03 * tp, "{tn:.1} s vs {tp:.1} s");
    assert!(
        (nmea.distance - plain.distance).abs() <= 0.03 * plain.distance,
        "{:.1} m vs {:.1} m",
        nmea.distance,
        plain.distance
    );
    // The NMEA run's navigation came through the driver.
    let sources: Vec<&str> = nmea
        .recs
        .iter()
        .filter(|r| r.var == "NAV_HEADING_SOURCE")
        .map(|r| r.value.as_str())
        .collect();
    assert!(!sources.is_empty() && sources.iter().all(|s| *s == "hdt" || *s == "cog"));
    assert!(sources.iter().filter(|s| **s == "hdt").count() > sources.len() / 2);
    let health = nmea
        .recs
        .iter()
        .rfind(|r| r.var == "GPS_HEALTH")
        .expect("GPS_HEALTH posted");
    assert!(health.value.starts_with("state=up,"), "{}", health.value);
    assert!(health.value.contains(",errors=0,"), "{}", health.value);
    let rx: u64 = health.value["state=up,rx=".len()..]
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // 4 sentences at 10 Hz of simulated time, less the epochs the world's clock skipped
    // (it moves in the apps' ticks, and a loaded machine runs some ticks late: at load
    // average 11 on the 2 cores about a quarter of them, so the bound is half; what this
    // checks is that the navigation came through the driver, errors=0 above that none
    // was lost on the pty).
    assert!(
        rx as f64 > 4.0 * 10.0 * 0.5 * health.time,
        "{}",
        health.value
    );
    let _ = std::fs::remove_dir_all(&base);
}
