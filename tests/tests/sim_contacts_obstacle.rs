//! Scenario (issue 15): one vehicle drives to a goal behind a convex obstacle in
//! `backseat sim`. The simulated obstacle field posts the obstacle as `GIVEN_OBSTACLE`;
//! pObstacleMgr, once the helm's `OBM_ALERT_REQUEST` has arrived and the vehicle comes
//! within the alert range, posts the spawn string; the helm spawns one avoidance
//! behaviour for the obstacle, the vehicle goes round it without entering it, and the
//! behaviour dies once the obstacle is beyond its completed distance.
//!
//! Two runs: BHV_AvoidObstacleV24 with the mission's uFldObstacleSim block
//! (`obstacle.txt`), and BHV_AvoidObstacleV21 with `--obstacles obstacle2.txt`.
//! Mission: `tests/missions/contacts/obstacle.moos`.

use std::time::Duration;

use backseat::alog::parse_record;
use backseat::sim::{self, MissionSource, SimOptions};
use backseat_e2e::manifest_dir;
use backseat_helm::geometry::format::parse_polygon;

fn run(tag: &str, bhv: &str, obstacles: Option<&str>, poly: &str, bname: &str) {
    let dir = manifest_dir().join("missions/contacts");
    let out = std::env::temp_dir().join(format!("backseat-obstacle-{tag}-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(dir.join("obstacle.moos")),
        backseat::cli::sim_helm(),
    );
    o.macros = vec![("BHV".into(), bhv.into())];
    o.obstacles = obstacles.map(|f| dir.join(f));
    o.duration = Duration::from_secs(400);
    o.out_dir = Some(out.clone());
    let run = sim::run(&o, |_| {}).expect("the obstacle mission runs");
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    assert!(v.bhv_errors.is_empty(), "{text}");
    assert_eq!(
        v.ended.as_ref().map(|e| e.1.as_str()),
        Some("MISSION=complete"),
        "{text}"
    );
    let (x, y) = v.position.unwrap();
    assert!((x - 160.0).hypot(y) < 8.0, "ended at ({x:.1},{y:.1})");
    // Never inside, and kept clear of it.
    let p = parse_polygon(poly).unwrap();
    let closest = v
        .track
        .iter()
        .map(|&(_, x, y)| {
            assert!(
                !p.contains(x, y),
                "{tag}: inside the obstacle at ({x:.1},{y:.1})"
            );
            p.dist_to_poly(x, y).unwrap()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest > 3.0,
        "{tag}: {closest:.1} m from the obstacle\n{text}"
    );
    // The track went round: it left the straight line by more than the obstacle's
    // half-height.
    let max_dev = v.track.iter().map(|t| t.2.abs()).fold(0.0, f64::max);
    assert!(max_dev > 10.0, "{tag}: max deviation {max_dev:.1}");
    let alog = std::fs::read_to_string(out.join("obstacle_alpha.alog")).unwrap();
    let events: Vec<String> = alog
        .lines()
        .filter_map(parse_record)
        .filter(|r| r.var == "IVPHELM_LIFE_EVENT" && r.value.contains(&format!("bname={bname},")))
        .map(|r| r.value.clone())
        .collect();
    assert_eq!(events.len(), 2, "{tag}: {events:?}");
    assert!(events[0].contains("event=spawn") && events[0].contains("#poly=pts={"));
    assert!(events[1].contains("event=death"), "{events:?}");
    assert!(
        alog.contains("OBM_ALERT_REQUEST"),
        "{tag}: the template asked the obstacle manager"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn avoid_obstacle_v24_goes_round_a_rock() {
    run(
        "v24",
        "obstacle_v24.bhv",
        None,
        "pts={60,-12:60,12:86,12:86,-12}",
        "avdobs_rock",
    );
}

#[test]
fn avoid_obstacle_v21_goes_round_a_fin() {
    run(
        "v21",
        "obstacle_v21.bhv",
        Some("obstacle2.txt"),
        "pts={55,-8:85,-8:70,20}",
        "avd_obs_fin",
    );
}
