//! Acceptance: `backseat sim shared/fixtures/missions/s1_alpha/alpha.moos` runs the
//! unmodified MOOS-IvP mission and meets spec §13.1 item 1, compared with the reference
//! run's outcome (`shared/fixtures/traces/s1_alpha.summary`): the five survey points in
//! order, the return point (0,−20) reached within its capture/slip radius,
//! `MISSION=complete`, then the NothingToDo all-stop; deploy-to-complete time and distance
//! within 3 % of the reference's.

use std::time::Duration;

use backseat::alog::{parse_record, AlogRecord};
use backseat::sim::{self, MissionSource, SimOptions};
use backseat_e2e::shared_dir;

/// A number following `key` in the reference summary text (e.g. `DRIVE@` → 82.73).
fn after(text: &str, key: &str) -> f64 {
    let i = text
        .find(key)
        .unwrap_or_else(|| panic!("{key} not in summary"))
        + key.len();
    let num: String = text[i..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    num.parse().unwrap()
}

#[test]
fn s1_alpha_meets_the_acceptance_criteria() {
    let Some(shared) = shared_dir("s1_alpha acceptance") else {
        return;
    };
    let reference =
        std::fs::read_to_string(shared.join("fixtures/traces/s1_alpha.summary")).unwrap();
    let ref_deploy = after(&reference, "DRIVE@");
    let ref_complete = after(&reference, "MISSION posts: complete@");
    let ref_time = ref_complete - ref_deploy;
    let ref_odometry = after(&reference, "odometry (sum of NAV_X/NAV_Y steps): ");
    assert!((440.0..455.0).contains(&ref_time), "{ref_time}");

    let out = std::env::temp_dir().join(format!("backseat-s1-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(shared.join("fixtures/missions/s1_alpha/alpha.moos")),
        backseat::cli::sim_helm(),
    );
    o.out_dir = Some(out.clone());
    o.duration = Duration::from_secs(900);
    let run = sim::run(&o, |_| {}).expect("s1_alpha runs");
    let s = &run.summary;
    let v = &s.vehicles[0];
    let text = s.to_string();
    assert_eq!(run.outcome.stop_reason, "mission ended", "{text}");
    assert!(v.helm_states.iter().any(|(_, st)| st == "DRIVE"), "{text}");
    assert!(v.bhv_errors.is_empty(), "{text}");

    // WPT_INDEX of the survey goes 0 → 1 → 2 → 3 → 4, then it completes.
    let survey: Vec<f64> = v
        .wpt_index
        .iter()
        .filter(|(_, b, _)| b == "waypt_survey")
        .map(|(_, _, i)| *i)
        .collect();
    assert_eq!(survey, [0.0, 1.0, 2.0, 3.0, 4.0], "{text}");
    assert!(
        v.wpt_completed
            .iter()
            .any(|(_, s)| s.contains("waypt_survey")),
        "{text}"
    );
    // Each survey point passed within its slip radius (15 m), in order.
    let pts = [
        (60.0, -40.0),
        (60.0, -160.0),
        (150.0, -160.0),
        (180.0, -100.0),
        (150.0, -40.0),
    ];
    let mut t_prev = 0.0;
    for (px, py) in pts {
        let (t, d) = v
            .track
            .iter()
            .filter(|(t, _, _)| *t >= t_prev)
            .map(|(t, x, y)| (*t, ((x - px).powi(2) + (y - py).powi(2)).sqrt()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d <= 15.0, "survey point ({px},{py}): closest {d:.1} m");
        t_prev = t;
    }

    // The end: MISSION=complete within the return point's slip radius, then all-stop.
    let (end_t, why) = v.ended.clone().expect("mission ended");
    assert_eq!(why, "MISSION=complete");
    let deploy = s.deploy_at.unwrap();
    let time = end_t - deploy;
    assert!(
        (time - ref_time).abs() <= 0.03 * ref_time,
        "deploy-to-complete {time:.1} s vs reference {ref_time:.1} s"
    );
    let dist = v.distance_at_end.unwrap();
    assert!(
        (dist - ref_odometry).abs() <= 0.03 * ref_odometry,
        "distance {dist:.1} m vs reference {ref_odometry:.1} m"
    );

    let alog = std::fs::read_to_string(out.join("alpha_alpha.alog")).unwrap();
    let recs: Vec<AlogRecord> = alog.lines().filter_map(parse_record).collect();
    fn of<'a>(recs: &'a [AlogRecord], var: &'a str) -> impl Iterator<Item = &'a AlogRecord> {
        recs.iter().filter(move |r| r.var == var)
    }
    let posts = |var: &'static str| of(&recs, var);
    let complete_t = posts("MISSION").next().unwrap().time;
    let pos_at = |t: f64| {
        let x = posts("NAV_X").filter(|r| r.time <= t).last().unwrap();
        let y = posts("NAV_Y").filter(|r| r.time <= t).last().unwrap();
        (x.as_f64().unwrap(), y.as_f64().unwrap())
    };
    let (x, y) = pos_at(complete_t);
    let d_home = (x.powi(2) + (y + 20.0).powi(2)).sqrt();
    assert!(
        d_home <= 8.0,
        "({x:.1},{y:.1}) is {d_home:.1} m from (0,-20)"
    );
    // configflag CRUISE_SPD=3; the survey flies at speed_alt 1.2 (use_alt_speed).
    assert_eq!(posts("CRUISE_SPD").next().unwrap().as_f64(), Some(3.0));
    let mut survey_speeds: Vec<f64> = posts("DESIRED_SPEED")
        .filter(|r| r.time > deploy + 5.0 && r.time < deploy + 300.0)
        .filter_map(|r| r.as_f64())
        .collect();
    survey_speeds.sort_by(f64::total_cmp);
    let median = survey_speeds[survey_speeds.len() / 2];
    assert!((median - 1.2).abs() < 0.05, "survey speed {median}");
    for (var, val) in [("RETURN", "true"), ("RETURN", "false"), ("DEPLOY", "false")] {
        assert!(
            posts(var).any(|r| r.value == val && r.source.starts_with("pHelmIvP:")),
            "{var}={val}"
        );
    }
    assert!(posts("SUMMARY")
        .next()
        .unwrap()
        .value
        .starts_with("speed=3,time="));
    // After the end no behaviour has a function: NothingToDo, and zeros once.
    assert!(posts("IVPHELM_ALLSTOP").any(|r| r.time >= complete_t && r.value == "NothingToDo"));
    let zeros_after = posts("DESIRED_SPEED")
        .filter(|r| r.time > complete_t)
        .filter(|r| r.as_f64() == Some(0.0))
        .count();
    assert_eq!(zeros_after, 1);
    std::fs::remove_dir_all(&out).unwrap();
}
