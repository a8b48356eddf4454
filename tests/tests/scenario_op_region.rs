//! Scenario: BHV_OpRegion halts the helm when the vehicle leaves its operating region
//! (spec §8.9, §4.9). A vehicle drives east from the origin toward (200,0) with a
//! square region of half-width 60 m around the origin; once it has been outside for
//! `trigger_exit_time` the behaviour posts its breach flag and `BHV_ERROR`, and from then
//! on every iteration halts: all-stop `BehaviorError` with `DESIRED_SPEED/HEADING = 0`,
//! no other decision, and the vehicle coasts to a stop outside the region.

use std::time::Duration;

use backseat::alog::{parse_record, AlogRecord};
use backseat::sim::{self, MissionSource, SimOptions};

const MOOS: &str = "\
ServerHost   = localhost
ServerPort   = 9000
Community    = oscar
MOOSTimeWarp = 1
LatOrigin    = 42.3584
LongOrigin   = -71.0876

ProcessConfig = ANTLER
{
  MSBetweenLaunches = 100
  Run = MOOSDB          @ NewConsole = false
  Run = uSimMarineV22   @ NewConsole = false
  Run = pMarinePIDV22   @ NewConsole = false
  Run = pHelmIvP        @ NewConsole = false
}

ProcessConfig = uSimMarineV22
{
  AppTick   = 10
  CommsTick = 10
  start_pos     = x=0,y=0,heading=90,speed=0
  prefix        = NAV
  turn_rate     = 80
  thrust_map    = 0:0, 25:1, 50:2, 75:3, 100:4
}

ProcessConfig = pMarinePIDV22
{
  AppTick   = 20
  CommsTick = 20
  depth_control = false
  yaw_pid_kp             = 1.0
  yaw_pid_kd             = 0.2
  yaw_pid_ki             = 0.2
  yaw_pid_integral_limit = 0.1
  speed_pid_kp             = 1.0
  speed_pid_kd             = 0.0
  speed_pid_ki             = 0.0
  speed_pid_integral_limit = 0.1
  maxrudder = 100
  maxthrust = 100
  speed_factor = 25
}

ProcessConfig = pHelmIvP
{
  AppTick   = 4
  CommsTick = 4
  behaviors = oscar.bhv
  domain    = course:0:359:360
  domain    = speed:0:4:41
}
";

const BHV: &str = "\
initialize DEPLOY = false

Behavior = BHV_Waypoint
{
  name      = east
  pwt       = 100
  condition = DEPLOY = true
  speed     = 2.0
  radius    = 4
  points    = 200,0
}

Behavior = BHV_OpRegion
{
  name              = opreg
  condition         = DEPLOY = true
  polygon           = -60,-60 : -60,60 : 60,60 : 60,-60
  trigger_exit_time = 1
  breached_poly_flag = OUT_OF_REGION = true
}
";

#[test]
fn leaving_the_op_region_halts_the_helm() {
    let dir = std::env::temp_dir().join(format!("backseat-opreg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("oscar.moos"), MOOS).unwrap();
    std::fs::write(dir.join("oscar.bhv"), BHV).unwrap();
    let out = dir.join("out");
    let mut o = SimOptions::new(
        MissionSource::File(dir.join("oscar.moos")),
        backseat::cli::sim_helm(),
    );
    o.out_dir = Some(out.clone());
    o.duration = Duration::from_secs(150);
    let run = sim::run(&o, |_| {}).expect("the scenario runs");
    let s = &run.summary;
    let text = s.to_string();
    let v = &s.vehicles[0];
    let alog = std::fs::read_to_string(out.join("oscar_oscar.alog")).unwrap();
    let recs: Vec<AlogRecord> = alog.lines().filter_map(parse_record).collect();
    let posts = |var: &'static str| recs.iter().filter(move |r| r.var == var);

    // The breach: first outside the square at x > 60, declared after 1 s outside.
    let x_at = |t: f64| {
        posts("NAV_X")
            .rfind(|r| r.time <= t)
            .and_then(|r| r.as_f64())
            .unwrap()
    };
    let err = posts("BHV_ERROR")
        .next()
        .unwrap_or_else(|| panic!("no BHV_ERROR: {text}"));
    assert!(
        err.value.contains("Polygon containment failure"),
        "{}",
        err.value
    );
    let t_breach = err.time;
    assert!(x_at(t_breach) > 60.0, "breached at x={}", x_at(t_breach));
    let t_out = posts("NAV_X")
        .find(|r| r.as_f64().is_some_and(|x| x > 60.0))
        .unwrap()
        .time;
    assert!(
        t_breach - t_out >= 1.0 - 0.3 && t_breach - t_out < 2.0,
        "{t_out} → {t_breach}"
    );
    let flag = posts("OUT_OF_REGION").next().expect("breach flag");
    assert_eq!(flag.value, "true");

    // Halted: BehaviorError all-stop with zero decisions, every iteration after.
    assert!(
        v.allstops
            .iter()
            .any(|(t, a)| (*t - t_breach).abs() < 0.3 && a == "BehaviorError"),
        "{text}"
    );
    assert!(
        v.allstops
            .iter()
            .all(|(t, a)| *t < t_breach - 0.1 || a == "BehaviorError"),
        "never cleared: {text}"
    );
    let speeds_after: Vec<f64> = posts("DESIRED_SPEED")
        .filter(|r| r.time >= t_breach)
        .filter_map(|r| r.as_f64())
        .collect();
    assert!(!speeds_after.is_empty() && speeds_after.iter().all(|s| *s == 0.0));
    assert!(posts("DESIRED_SPEED")
        .filter(|r| r.time < t_breach && r.time > t_breach - 5.0)
        .any(|r| r.as_f64() == Some(2.0)));
    // The summary (a diff of the previous one) reports the halt once, with its message.
    let halts: Vec<&AlogRecord> = posts("IVPHELM_SUMMARY")
        .filter(|r| r.value.contains("halted="))
        .collect();
    let last = halts.last().expect("halted field");
    assert!(last.value.contains("halted=true") && (last.time - t_breach).abs() < 0.3);
    assert!(last.value.contains("halt_msg=BHV_ERROR"), "{}", last.value);
    // The vehicle coasts to a stop outside the region, well short of (200,0).
    let (x, _) = v.position.unwrap();
    assert!(x > 60.0 && x < 120.0, "stopped at x={x:.1}");
    assert!(v.speed_heading.0 < 0.1, "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}
