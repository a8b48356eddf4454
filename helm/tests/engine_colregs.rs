//! COLREGS encounters closed-loop through the whole pure stack (spec §8.7, §10):
//! two vehicles, each with a helm (a straight-line BHV_Waypoint plus m2_berta's
//! BHV_AvdColregsV22 template) and a contact manager core, point-mass dynamics
//! (≤ 20°/s turns) and node reports relayed at 2 Hz. One own-ship (`abe`) and one
//! contact (`ben`) per encounter type; each test checks the rule's manoeuvre and that
//! the closest approach stays above `min_util_cpa_dist` (10 m):
//! * head-on: both turn to starboard (Rule 14);
//! * crossing from starboard: abe gives way and passes behind ben (Rules 15/16);
//! * crossing from port: abe stands on, holding course and speed unless in extremis
//!   (Rule 17);
//! * overtaking: abe passes ben clear (Rule 13) while ben stands on;
//! * being overtaken: abe stands on (Rules 13/17).

use backseat_helm::contacts::ContactManager;
use backseat_helm::engine::posts::value_text;
use backseat_helm::engine::{Helm, HelmConfig, Mail, Output};
use backseat_helm::logic::Value;
use backseat_helm::mission::parse_bhv;

const BHV: &str = r#"
initialize DEPLOY = true
initialize AVOID = true

Behavior = BHV_Waypoint
{
  name      = transit
  pwt       = 100
  speed     = $SPEED
  radius    = 4
  points    = $POINT
}

Behavior = BHV_AvdColregsV22
{
  name       = avdcol_
  pwt        = 150
  condition  = AVOID = true
  updates    = CONTACT_INFO
  templating = spawn
  contact    = to-be-set
  on_no_contact_ok = true
  post_per_contact_info = true
  pwt_outer_dist = 80
  pwt_inner_dist = 50
  completed_dist = 85
  min_util_cpa_dist = 10
  max_util_cpa_dist = 18
  pwt_grade = linear
}
"#;

const MIN_UTIL: f64 = 10.0;

struct Vehicle {
    name: String,
    helm: Helm,
    cmgr: ContactManager,
    x: f64,
    y: f64,
    hdg: f64,
    spd: f64,
    inbox: Vec<Mail>,
    /// `(t, x, y, heading, speed, mode)` after every step.
    track: Vec<(f64, f64, f64, f64, f64, String)>,
    mode: String,
    modes: Vec<String>,
    errors: Vec<String>,
}

impl Vehicle {
    /// A vehicle at (x, y) heading `hdg` toward `to` at `speed`.
    fn new(name: &str, x: f64, y: f64, hdg: f64, to: (f64, f64), speed: f64) -> Vehicle {
        let cfg = HelmConfig::from_params(
            name,
            &[
                ("domain".into(), "course:0:359:360".into()),
                ("domain".into(), "speed:0:3:31".into()),
            ],
        );
        let text = BHV
            .replace("$SPEED", &speed.to_string())
            .replace("$POINT", &format!("{},{}", to.0, to.1));
        let helm = Helm::new(cfg, parse_bhv(&text, "t.bhv").unwrap()).unwrap();
        let lines: Vec<(String, String)> = [
            ("contact_max_age", "20"),
            (
                "alert",
                "id=avdcol_,var=CONTACT_INFO,val=\"name=$[VNAME]#contact=$[VNAME]\"",
            ),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        let (cmgr, w) = ContactManager::new(name, &lines);
        assert!(w.is_empty(), "{w:?}");
        Vehicle {
            name: name.to_string(),
            helm,
            cmgr,
            x,
            y,
            hdg,
            spd: speed,
            inbox: vec![Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0)],
            track: Vec::new(),
            mode: "none".into(),
            modes: Vec::new(),
            errors: Vec::new(),
        }
    }

    fn report(&self, t: f64) -> String {
        format!(
            "NAME={},X={:.2},Y={:.2},SPD={:.2},HDG={:.1},TIME={t:.2},TYPE=kayak",
            self.name, self.x, self.y, self.spd, self.hdg
        )
    }

    fn nav(&self, t: f64) -> Vec<Mail> {
        vec![
            Mail::new("NAV_X", self.x, t),
            Mail::new("NAV_Y", self.y, t),
            Mail::new("NAV_HEADING", self.hdg, t),
            Mail::new("NAV_SPEED", self.spd, t),
        ]
    }

    /// One 0.25 s step: contact manager, helm, motion.
    fn step(&mut self, t: f64, other_report: Option<&str>) {
        for m in self.nav(t) {
            self.cmgr.on_mail(&m.var, &m.value, "sim");
        }
        if let Some(r) = other_report {
            self.cmgr
                .on_mail("NODE_REPORT", &Value::Str(r.to_string()), "relay");
            self.inbox.push(Mail::new("NODE_REPORT", r, t));
        }
        for p in self.cmgr.iterate(t) {
            self.inbox.push(Mail::new(&p.var, p.value, t));
        }
        let mut mail = std::mem::take(&mut self.inbox);
        mail.extend(self.nav(t));
        let out: Output = self.helm.tick(t, &mail);
        for p in &out.posts {
            match (p.var.as_str(), &p.value) {
                ("DESIRED_HEADING", Value::Double(h)) => {
                    let d = (h - self.hdg + 540.0).rem_euclid(360.0) - 180.0;
                    self.hdg = (self.hdg + d.clamp(-5.0, 5.0)).rem_euclid(360.0);
                }
                ("DESIRED_SPEED", Value::Double(s)) => self.spd = *s,
                ("BCM_ALERT_REQUEST", v) => {
                    self.cmgr.on_mail("BCM_ALERT_REQUEST", v, "pHelmIvP");
                }
                ("IVPHELM_STATE", v) => self.cmgr.on_mail("IVPHELM_STATE", v, "pHelmIvP"),
                ("BHV_ERROR", v) => self.errors.push(value_text(v)),
                (var, v) if var.starts_with("COLREGS_AVOID_MODE_") => {
                    self.mode = value_text(v);
                    if self.modes.last() != Some(&self.mode) {
                        self.modes.push(self.mode.clone());
                    }
                }
                _ => {}
            }
        }
        let r = self.hdg.to_radians();
        self.x += self.spd * 0.25 * r.sin();
        self.y += self.spd * 0.25 * r.cos();
        self.track
            .push((t, self.x, self.y, self.hdg, self.spd, self.mode.clone()));
    }
}

/// Runs both vehicles for `secs` seconds; returns the closest approach and the step
/// index where it happened.
fn run(abe: &mut Vehicle, ben: &mut Vehicle, secs: f64) -> (f64, usize) {
    let (mut t, mut k) = (0.0, 0usize);
    let mut best = (f64::INFINITY, 0);
    while t < secs {
        let (ra, rb) = if k % 2 == 0 {
            (Some(abe.report(t)), Some(ben.report(t)))
        } else {
            (None, None)
        };
        abe.step(t, rb.as_deref());
        ben.step(t, ra.as_deref());
        let r = (abe.x - ben.x).hypot(abe.y - ben.y);
        if r < best.0 {
            best = (r, k);
        }
        t += 0.25;
        k += 1;
    }
    for v in [&*abe, &*ben] {
        assert!(v.errors.is_empty(), "{}: {:?}", v.name, v.errors);
        eprintln!("{} modes: {:?}", v.name, v.modes);
    }
    eprintln!("closest approach {:.1} m at step {}", best.0, best.1);
    assert!(best.0 > MIN_UTIL, "closest approach {:.1} m", best.0);
    best
}

/// Signed heading change from `from` (positive = to starboard).
fn turn(from: f64, to: f64) -> f64 {
    (to - from + 540.0).rem_euclid(360.0) - 180.0
}

/// The largest turn to starboard and to port (both ≥ 0) from `course` while the
/// mode starts with `mode`, up to step `until`.
fn turns(v: &Vehicle, course: f64, mode: &str, until: usize) -> (f64, f64) {
    let during = v.track[..=until].iter().filter(|e| e.5.starts_with(mode));
    during.fold((0.0f64, 0.0f64), |(s, p), e| {
        let d = turn(course, e.3);
        (s.max(d), p.max(-d))
    })
}

/// Stand-on: until the first in-extremis iteration, course and speed are held.
fn holds_course_and_speed(v: &Vehicle, course: f64, speed: f64) {
    let mut stood = false;
    for e in &v.track {
        if e.5.contains("inextremis") {
            eprintln!("{}: in extremis at t={:.2}", v.name, e.0);
            break;
        }
        stood |= e.5.starts_with("standon");
        assert!(
            turn(course, e.3).abs() <= 2.0,
            "{} left its course at t={:.2} in mode {}: {:.1}",
            v.name,
            e.0,
            e.5,
            e.3
        );
        assert!(
            (e.4 - speed).abs() <= 0.1 + 1e-9,
            "{} changed speed at t={:.2} in mode {}: {}",
            v.name,
            e.0,
            e.5,
            e.4
        );
    }
    assert!(stood, "{}: never in a stand-on mode: {:?}", v.name, v.modes);
}

#[test]
fn head_on_both_turn_to_starboard() {
    let mut abe = Vehicle::new("abe", 0.0, 0.0, 0.0, (0.0, 400.0), 2.0);
    let mut ben = Vehicle::new("ben", 1.0, 200.0, 180.0, (1.0, -200.0), 2.0);
    let (_, k) = run(&mut abe, &mut ben, 120.0);
    for (v, other, course) in [(&abe, &ben, 0.0), (&ben, &abe, 180.0)] {
        assert!(v.modes.iter().any(|m| m == "headon"), "{:?}", v.modes);
        // The first clear course change is to starboard...
        let first = v
            .track
            .iter()
            .map(|e| turn(course, e.3))
            .find(|d| d.abs() > 5.0);
        assert!(
            first.is_some_and(|d| d > 0.0),
            "{}: first turn {first:?}",
            v.name
        );
        let (star, _) = turns(v, course, "headon", k);
        assert!(star >= 10.0, "{}: starboard turn only {star:.1}°", v.name);
        // ...and the vessels pass port to port.
        let (a, b) = (&v.track[k], &other.track[k]);
        let bng = (b.1 - a.1).atan2(b.2 - a.2).to_degrees();
        let rel = turn(a.3, bng);
        assert!(
            rel < 0.0,
            "{}: contact {rel:.0}° (starboard) at the CPA",
            v.name
        );
    }
}

#[test]
fn crossing_from_starboard_gives_way_behind_the_contact() {
    // ben comes from abe's starboard side, heading west, on a collision course.
    let mut abe = Vehicle::new("abe", 0.0, 0.0, 0.0, (0.0, 400.0), 2.0);
    let mut ben = Vehicle::new("ben", 120.0, 120.0, 270.0, (-300.0, 120.0), 2.0);
    let (_, k) = run(&mut abe, &mut ben, 140.0);
    assert!(
        abe.modes.iter().any(|m| m.starts_with("giveway")),
        "{:?}",
        abe.modes
    );
    // At the closest approach abe is astern of ben: it passed behind it.
    let (a, b) = (&abe.track[k], &ben.track[k]);
    let bearing_from_ben = (a.1 - b.1).atan2(a.2 - b.2).to_degrees();
    let rel = turn(b.3, bearing_from_ben).abs();
    assert!(
        rel > 90.0,
        "abe {rel:.0}° off ben's bow at the CPA: not behind"
    );
    // abe's manoeuvre is a starboard turn.
    let (star, port) = turns(&abe, 0.0, "giveway", k);
    assert!(star > port, "starboard {star:.0}°, port {port:.0}°");
    // ben, the stand-on vessel, held course and speed.
    holds_course_and_speed(&ben, 270.0, 2.0);
}

#[test]
fn crossing_from_port_stands_on() {
    // ben comes from abe's port side, heading east: ben gives way, abe stands on.
    let mut abe = Vehicle::new("abe", 0.0, 0.0, 0.0, (0.0, 400.0), 2.0);
    let mut ben = Vehicle::new("ben", -120.0, 120.0, 90.0, (300.0, 120.0), 2.0);
    run(&mut abe, &mut ben, 140.0);
    holds_course_and_speed(&abe, 0.0, 2.0);
    assert!(
        ben.modes.iter().any(|m| m.starts_with("giveway")),
        "{:?}",
        ben.modes
    );
}

#[test]
fn overtaking_passes_clear() {
    // ben 60 m ahead at 0.8 m/s, 4 m to starboard of abe's track; abe at 2 m/s.
    let mut abe = Vehicle::new("abe", 0.0, 0.0, 0.0, (0.0, 600.0), 2.0);
    let mut ben = Vehicle::new("ben", 4.0, 60.0, 0.0, (4.0, 600.0), 0.8);
    run(&mut abe, &mut ben, 160.0);
    assert!(
        abe.modes.iter().any(|m| m.starts_with("overtaking")),
        "{:?}",
        abe.modes
    );
    // abe got past ben.
    let (a, b) = (abe.track.last().unwrap(), ben.track.last().unwrap());
    assert!(a.2 > b.2 + 20.0, "abe at y={:.0}, ben at y={:.0}", a.2, b.2);
}

#[test]
fn being_overtaken_stands_on() {
    // abe 60 m ahead at 0.8 m/s; ben overtakes at 2 m/s, 4 m to abe's port.
    let mut abe = Vehicle::new("abe", 0.0, 60.0, 0.0, (0.0, 600.0), 0.8);
    let mut ben = Vehicle::new("ben", -4.0, 0.0, 0.0, (-4.0, 600.0), 2.0);
    run(&mut abe, &mut ben, 160.0);
    assert!(
        abe.modes.iter().any(|m| m.starts_with("standon_ot")),
        "{:?}",
        abe.modes
    );
    holds_course_and_speed(&abe, 0.0, 0.8);
    assert!(
        ben.modes.iter().any(|m| m.starts_with("overtaking")),
        "{:?}",
        ben.modes
    );
}
