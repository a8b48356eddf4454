//! The pMarinePIDV22 controller (spec §11.1; reference `PIDEngine.cpp`, `MarinePID.cpp`)
//! as a pure state machine: feed it mail with [`MarinePid::on_mail`] and call
//! [`MarinePid::iterate`] once per app tick; it returns the posts to make.
//!
//! Control law per iteration:
//! * no output until desired heading and speed (and depth) and nav heading and speed (and
//!   depth and pitch) have all been received since the last override release;
//! * stale (a desired value older than `tardy_helm_threshold`, or a nav value older than
//!   `tardy_nav_threshold`, checked unless `simulation`) ⇒ zero outputs and `PID_STALE`
//!   posts naming the stale inputs;
//! * thrust first: `speed_factor ≠ 0` ⇒ `desired_speed · factor`, else the speed PID's
//!   output is added to the previous thrust; anything below 0.01 (every negative value
//!   included) becomes 0; then clipped to ±maxthrust — so no reverse thrust (quirk 24);
//! * rudder only if thrust > 0: `−PID(angle180(nav_hdg − angle180(desired_hdg)))`, plus the
//!   `sim_instability` bias, clipped to ±maxrudder;
//! * elevator only with depth control and thrust > 0: desired pitch = PID(depth − desired)
//!   clipped ±maxpitch; elevator = degrees(PID(pitch − desired pitch)) clipped ±maxelevator;
//! * no control (initially overridden until `MOOS_MANUAL_OVERRIDE=false`, or stale) ⇒
//!   zeros are posted once, then nothing until control resumes.
//!
//! Quirk 24: the `PID_THRUST_CAP` cap is computed ([`Actuators::thrust_capped`]) but the
//! posted `DESIRED_THRUST` is the uncapped value, as in the reference.
//!
//! Deviations (documented choices): in `simulation` mode the controller is never stale
//! (the reference starts stale and, skipping the check, never clears it, so it would never
//! take control); a stale episode does not latch the override (some reference versions set
//! the override on staleness, requiring a new `MOOS_MANUAL_OVERRIDE=false`).

use backseat_helm::geometry::angle::{angle180, angle360, rad_to_deg};

use super::config::MarinePidConfig;
use super::pid::ScalarPid;

/// Mail older or newer than this many seconds (message time vs now) is ignored.
pub const MAIL_SKEW_LIMIT_S: f64 = 360.0;

/// One input to the controller.
#[derive(Debug, Clone, PartialEq)]
pub enum PidInput {
    /// `DESIRED_HEADING` (degrees).
    DesiredHeading(f64),
    /// `DESIRED_SPEED` (m/s).
    DesiredSpeed(f64),
    /// `DESIRED_DEPTH` (m).
    DesiredDepth(f64),
    /// `NAV_HEADING` (degrees).
    NavHeading(f64),
    /// `NAV_YAW` (radians, math convention); ignored with `ignore_nav_yaw`.
    NavYaw(f64),
    /// `NAV_SPEED` (m/s).
    NavSpeed(f64),
    /// `NAV_DEPTH` (m).
    NavDepth(f64),
    /// `NAV_PITCH` (radians).
    NavPitch(f64),
    /// `MOOS_MANUAL_OVERRIDE` / `MOOS_MANUAL_OVERIDE` (string `true`/`false`, any case).
    ManualOverride(String),
    /// `SPEED_FACTOR`.
    SpeedFactor(f64),
    /// `PID_THRUST_CAP` (clipped to 20..100; only with `enable_thrust_cap`).
    ThrustCap(String),
    /// `PID_VERBOSE`.
    Verbose(String),
}

/// A MOOS value as it arrives on the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MailValue<'a> {
    /// A double.
    Num(f64),
    /// A string.
    Str(&'a str),
}

impl PidInput {
    /// Map a MOOS variable to an input (`None` for variables the controller ignores or
    /// values of the wrong type).
    pub fn from_var(name: &str, value: MailValue<'_>) -> Option<PidInput> {
        use MailValue::{Num, Str};
        Some(match (name, value) {
            ("DESIRED_HEADING", Num(v)) => PidInput::DesiredHeading(v),
            ("DESIRED_SPEED", Num(v)) => PidInput::DesiredSpeed(v),
            ("DESIRED_DEPTH", Num(v)) => PidInput::DesiredDepth(v),
            ("NAV_HEADING", Num(v)) => PidInput::NavHeading(v),
            ("NAV_YAW", Num(v)) => PidInput::NavYaw(v),
            ("NAV_SPEED", Num(v)) => PidInput::NavSpeed(v),
            ("NAV_DEPTH", Num(v)) => PidInput::NavDepth(v),
            ("NAV_PITCH", Num(v)) => PidInput::NavPitch(v),
            ("MOOS_MANUAL_OVERRIDE" | "MOOS_MANUAL_OVERIDE", Str(s)) => {
                PidInput::ManualOverride(s.to_string())
            }
            ("SPEED_FACTOR", Num(v)) => PidInput::SpeedFactor(v),
            ("PID_THRUST_CAP", Str(s)) => PidInput::ThrustCap(s.to_string()),
            ("PID_THRUST_CAP", Num(v)) => PidInput::ThrustCap(v.to_string()),
            ("PID_VERBOSE", Str(s)) => PidInput::Verbose(s.to_string()),
            _ => return None,
        })
    }
}

/// The value of a post.
#[derive(Debug, Clone, PartialEq)]
pub enum PostValue {
    /// A double.
    Num(f64),
    /// A string.
    Str(String),
}

/// One variable to publish.
#[derive(Debug, Clone, PartialEq)]
pub struct Post {
    /// Variable name (suffix already applied to the actuator variables).
    pub name: String,
    /// Value.
    pub value: PostValue,
}

/// Actuator commands of one iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuators {
    /// `DESIRED_RUDDER` (degrees, ±maxrudder).
    pub rudder: f64,
    /// `DESIRED_THRUST` (percent, 0..maxthrust) — the posted, uncapped value.
    pub thrust: f64,
    /// The thrust after `PID_THRUST_CAP` (computed, not posted: quirk 24).
    pub thrust_capped: f64,
    /// `DESIRED_ELEVATOR` (degrees), present only with depth control.
    pub elevator: Option<f64>,
}

/// What one iteration produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PidOutput {
    /// Whether the controller has control (not overridden, not stale).
    pub has_control: bool,
    /// The actuator values posted this iteration (`None` when nothing is posted: the
    /// all-stop zeros were already posted).
    pub actuators: Option<Actuators>,
    /// Every post in order: `PID_HAS_CONTROL`/`PID_STALE` notes, then the actuators.
    pub posts: Vec<Post>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Stamped {
    value: f64,
    time: Option<f64>,
}

impl Stamped {
    fn set(&mut self, v: f64, now: f64) {
        self.value = v;
        self.time = Some(now);
    }
}

/// The controller state.
#[derive(Debug, Clone, PartialEq)]
pub struct MarinePid {
    cfg: MarinePidConfig,
    heading_pid: ScalarPid,
    speed_pid: ScalarPid,
    z_to_pitch_pid: ScalarPid,
    pitch_pid: ScalarPid,
    des_hdg: Stamped,
    des_spd: Stamped,
    des_dep: Stamped,
    nav_hdg: Stamped,
    nav_spd: Stamped,
    nav_dep: Stamped,
    nav_pitch: Stamped,
    speed_factor: f64,
    overridden: bool,
    stale: bool,
    curr_thrust: f64,
    thrust_cap: f64,
    allstop_posted: bool,
    bias_side: f64,
    bias_stamp: f64,
    verbose: bool,
    iterations: u64,
    notes: Vec<Post>,
    /// `DESIRED_RUDDER`, `DESIRED_THRUST`, `DESIRED_ELEVATOR` with the output suffix,
    /// built once.
    out_names: [String; 3],
}

/// Seconds after which the `sim_instability` rudder bias flips side.
const RUDDER_BIAS_DURATION: f64 = 10.0;

impl MarinePid {
    /// A controller in its start state: overridden, nothing received.
    pub fn new(cfg: MarinePidConfig) -> Self {
        MarinePid {
            heading_pid: ScalarPid::new(cfg.yaw, cfg.max_rudder),
            speed_pid: ScalarPid::new(cfg.speed, cfg.max_thrust),
            z_to_pitch_pid: ScalarPid::new(cfg.z_to_pitch, cfg.max_pitch_rad),
            pitch_pid: ScalarPid::new(cfg.pitch, cfg.max_elevator),
            des_hdg: Stamped::default(),
            des_spd: Stamped::default(),
            des_dep: Stamped::default(),
            nav_hdg: Stamped::default(),
            nav_spd: Stamped::default(),
            nav_dep: Stamped::default(),
            nav_pitch: Stamped::default(),
            speed_factor: cfg.speed_factor,
            overridden: true,
            stale: !cfg.simulation,
            curr_thrust: 0.0,
            thrust_cap: 100.0,
            allstop_posted: false,
            bias_side: 1.0,
            bias_stamp: 0.0,
            verbose: cfg.verbose,
            iterations: 0,
            notes: Vec::new(),
            out_names: ["DESIRED_RUDDER", "DESIRED_THRUST", "DESIRED_ELEVATOR"]
                .map(|n| format!("{n}{}", cfg.output_suffix)),
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &MarinePidConfig {
        &self.cfg
    }

    /// Whether the controller currently has control.
    pub fn has_control(&self) -> bool {
        !self.overridden && !self.stale
    }

    /// Whether the manual override is in force.
    pub fn is_overridden(&self) -> bool {
        self.overridden
    }

    /// Whether the last staleness check found stale inputs.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// The `PID_VERBOSE` / `verbose` flag.
    pub fn verbose(&self) -> bool {
        self.verbose
    }

    /// Number of iterations run.
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    /// The variables the app must subscribe to.
    pub fn subscriptions(&self) -> Vec<&'static str> {
        let mut v = vec![
            "NAV_HEADING",
            "NAV_SPEED",
            "NAV_DEPTH",
            "NAV_PITCH",
            "DESIRED_HEADING",
            "DESIRED_SPEED",
            "DESIRED_DEPTH",
            "PID_VERBOSE",
            "SPEED_FACTOR",
            "MOOS_MANUAL_OVERIDE",
            "MOOS_MANUAL_OVERRIDE",
        ];
        if self.cfg.enable_thrust_cap {
            v.push("PID_THRUST_CAP");
        }
        if !self.cfg.ignore_nav_yaw {
            v.push("NAV_YAW");
        }
        v
    }

    /// Handle one piece of mail at time `now`. `msg_time` is the message's own time stamp;
    /// mail more than [`MAIL_SKEW_LIMIT_S`] away from `now` is ignored (returns false).
    pub fn on_mail(&mut self, now: f64, msg_time: f64, input: PidInput) -> bool {
        if (now - msg_time).abs() >= MAIL_SKEW_LIMIT_S {
            return false;
        }
        match input {
            PidInput::DesiredHeading(v) => self.des_hdg.set(v, now),
            PidInput::DesiredSpeed(v) => self.des_spd.set(v, now),
            PidInput::DesiredDepth(v) => self.des_dep.set(v, now),
            PidInput::NavHeading(v) => self.nav_hdg.set(angle360(v), now),
            PidInput::NavYaw(v) => {
                if self.cfg.ignore_nav_yaw {
                    return false;
                }
                self.nav_hdg.set(angle360(-rad_to_deg(v)), now)
            }
            PidInput::NavSpeed(v) => self.nav_spd.set(v, now),
            PidInput::NavDepth(v) => self.nav_dep.set(v, now),
            PidInput::NavPitch(v) => self.nav_pitch.set(v, now),
            PidInput::ManualOverride(s) => self.set_override(&s),
            PidInput::SpeedFactor(v) => self.speed_factor = v,
            PidInput::ThrustCap(s) => {
                if let Ok(v) = s.trim().parse::<f64>() {
                    if v.is_finite() {
                        self.thrust_cap = v.clamp(20.0, 100.0);
                    }
                }
            }
            PidInput::Verbose(s) => match s.to_ascii_lowercase().as_str() {
                "true" => self.verbose = true,
                "false" => self.verbose = false,
                _ => return false,
            },
        }
        true
    }

    fn note(&mut self, name: &str, value: String) {
        self.notes.push(Post {
            name: name.to_string(),
            value: PostValue::Str(value),
        });
    }

    fn set_override(&mut self, s: &str) {
        if s.eq_ignore_ascii_case("true") {
            if !self.overridden {
                self.note("PID_HAS_CONTROL", "false".into());
            }
            self.overridden = true;
        } else if s.eq_ignore_ascii_case("false") {
            if self.overridden {
                // New values of everything are needed before outputs resume.
                for s in [
                    &mut self.des_hdg,
                    &mut self.des_spd,
                    &mut self.des_dep,
                    &mut self.nav_hdg,
                    &mut self.nav_spd,
                    &mut self.nav_dep,
                    &mut self.nav_pitch,
                ] {
                    s.time = None;
                }
            }
            self.overridden = false;
            self.note("PID_HAS_CONTROL", "true".into());
        }
    }

    fn check_staleness(&mut self, now: f64) {
        let mut stale = false;
        let helm = self.cfg.tardy_helm_threshold;
        let nav = self.cfg.tardy_nav_threshold;
        let mut checks: Vec<(&str, Option<f64>, f64)> = vec![
            ("Stale DesHdg:", self.des_hdg.time, helm),
            ("Stale DesSpd:", self.des_spd.time, helm),
            ("Stale NavHdg:", self.nav_hdg.time, nav),
            ("Stale NavSpd:", self.nav_spd.time, nav),
        ];
        if self.cfg.depth_control {
            checks.push(("Stale DesDepth:", self.des_dep.time, helm));
            checks.push(("Stale NavDep:", self.nav_dep.time, nav));
            checks.push(("Stale NavPitch:", self.nav_pitch.time, nav));
        }
        let mut notes = Vec::new();
        for (label, t, thresh) in checks {
            let delta = now - t.unwrap_or(f64::NEG_INFINITY);
            if delta > thresh {
                notes.push(format!(
                    "{label}{}",
                    backseat_helm::geometry::fmt_num(delta, 3)
                ));
                stale = true;
            }
        }
        for n in notes {
            self.note("PID_STALE", n);
        }
        self.stale = stale;
    }

    fn all_received(&self) -> bool {
        let base = self.des_hdg.time.is_some()
            && self.des_spd.time.is_some()
            && self.nav_hdg.time.is_some()
            && self.nav_spd.time.is_some();
        let depth = !self.cfg.depth_control
            || (self.des_dep.time.is_some()
                && self.nav_dep.time.is_some()
                && self.nav_pitch.time.is_some());
        base && depth
    }

    fn desired_thrust(&mut self, now: f64) -> f64 {
        let mut thrust = self.curr_thrust;
        if self.speed_factor != 0.0 {
            thrust = self.des_spd.value * self.speed_factor;
        } else {
            let err = self.des_spd.value - self.nav_spd.value;
            thrust += self.speed_pid.run(err, now);
        }
        if thrust < 0.01 || thrust.is_nan() {
            thrust = 0.0;
        }
        let max = self.cfg.max_thrust;
        if thrust > max {
            thrust = max;
        } else if thrust < -max {
            thrust = -max;
        }
        self.curr_thrust = thrust;
        thrust
    }

    fn desired_rudder(&mut self, now: f64) -> f64 {
        self.des_hdg.value = angle180(self.des_hdg.value);
        let err = angle180(self.nav_hdg.value - self.des_hdg.value);
        let mut rudder = -self.heading_pid.run(err, now);
        let mut age = now - self.bias_stamp;
        if age > RUDDER_BIAS_DURATION {
            age = 0.0;
            self.bias_stamp = now;
            self.bias_side = -self.bias_side;
        }
        rudder += self.bias_side * (age / RUDDER_BIAS_DURATION) * self.cfg.sim_instability;
        let max = self.cfg.max_rudder.abs();
        rudder.clamp(-max, max)
    }

    fn desired_elevator(&mut self, now: f64) -> f64 {
        let depth_err = self.nav_dep.value - self.des_dep.value;
        let maxp = self.cfg.max_pitch_rad;
        let mut des_pitch = self.z_to_pitch_pid.run(depth_err, now);
        if des_pitch > maxp {
            des_pitch = maxp;
        } else if des_pitch < -maxp {
            des_pitch = -maxp;
        }
        let pitch_err = self.nav_pitch.value - des_pitch;
        let elevator = rad_to_deg(self.pitch_pid.run(pitch_err, now));
        let maxe = self.cfg.max_elevator;
        if elevator > maxe {
            maxe
        } else if elevator < -maxe {
            -maxe
        } else {
            elevator
        }
    }

    /// Run one iteration at time `now` and return what to post.
    pub fn iterate(&mut self, now: f64) -> PidOutput {
        self.iterations = self.iterations.saturating_add(1);
        let mut act = Actuators::default();
        if self.all_received() {
            if !self.cfg.simulation {
                self.check_staleness(now);
            } else {
                self.stale = false;
            }
            if !self.stale {
                act.thrust = self.desired_thrust(now);
                if act.thrust > 0.0 {
                    act.rudder = self.desired_rudder(now);
                    if self.cfg.depth_control {
                        act.elevator = Some(self.desired_elevator(now));
                    }
                }
            }
        }
        if self.cfg.depth_control && act.elevator.is_none() {
            act.elevator = Some(0.0);
        }
        act.thrust_capped = act.thrust.min(self.thrust_cap);

        let has_control = self.has_control();
        let mut posts = std::mem::take(&mut self.notes);
        let posted = if !has_control {
            if self.allstop_posted {
                None
            } else {
                self.allstop_posted = true;
                let mut zero = Actuators::default();
                if self.cfg.depth_control {
                    zero.elevator = Some(0.0);
                }
                Some(zero)
            }
        } else {
            self.allstop_posted = false;
            // As the reference: in control but waiting for fresh inputs (after an override
            // release) posts the zero-initialised values every iteration.
            Some(act)
        };
        if let Some(a) = posted {
            let [rudder, thrust, elevator] = &self.out_names;
            posts.push(Post {
                name: rudder.clone(),
                value: PostValue::Num(a.rudder),
            });
            posts.push(Post {
                name: thrust.clone(),
                value: PostValue::Num(a.thrust),
            });
            if let Some(e) = a.elevator {
                posts.push(Post {
                    name: elevator.clone(),
                    value: PostValue::Num(e),
                });
            }
        }
        PidOutput {
            has_control,
            actuators: posted,
            posts,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::config::tests::kayak_block;

    fn kayak() -> MarinePid {
        MarinePid::new(MarinePidConfig::from_pairs(&kayak_block()).unwrap())
    }

    fn feed(p: &mut MarinePid, now: f64, dh: f64, ds: f64, nh: f64, ns: f64) {
        p.on_mail(now, now, PidInput::DesiredHeading(dh));
        p.on_mail(now, now, PidInput::DesiredSpeed(ds));
        p.on_mail(now, now, PidInput::NavHeading(nh));
        p.on_mail(now, now, PidInput::NavSpeed(ns));
    }

    fn num(o: &PidOutput, name: &str) -> Option<f64> {
        o.posts
            .iter()
            .find(|p| p.name == name)
            .and_then(|p| match p.value {
                PostValue::Num(v) => Some(v),
                PostValue::Str(_) => None,
            })
    }

    #[test]
    fn overridden_until_released_and_zeros_posted_once() {
        let mut p = kayak();
        feed(&mut p, 1.0, 90.0, 2.0, 0.0, 0.0);
        let o = p.iterate(1.0);
        assert!(!o.has_control);
        assert_eq!(num(&o, "DESIRED_THRUST"), Some(0.0));
        assert_eq!(num(&o, "DESIRED_RUDDER"), Some(0.0));
        assert_eq!(num(&o, "DESIRED_ELEVATOR"), None); // depth_control = false
        let o = p.iterate(1.1);
        assert!(o.posts.is_empty() && o.actuators.is_none());

        // Release: timestamps reset, so nothing until fresh values arrive.
        p.on_mail(1.2, 1.2, PidInput::ManualOverride("false".into()));
        let o = p.iterate(1.2);
        assert_eq!(o.posts[0].name, "PID_HAS_CONTROL");
        // Not stale at the last check and not overridden: "in control", posting zeros
        // while waiting for fresh inputs (reference behaviour).
        assert!(o.has_control);
        assert_eq!(num(&o, "DESIRED_THRUST"), Some(0.0));
        feed(&mut p, 1.3, 90.0, 2.0, 0.0, 0.0);
        let o = p.iterate(1.3);
        assert!(o.has_control);
        assert_eq!(num(&o, "DESIRED_THRUST"), Some(40.0)); // 2 m/s * speed_factor 20
        let r = num(&o, "DESIRED_RUDDER").unwrap();
        // error = angle180(0 - 90) = -90. The loops also ran at t=1.0 while overridden (as
        // in the reference), so this is the second call: P = -72, D = 0, I saturates at
        // -0.05: rudder = 72.05.
        assert!((r - 72.05).abs() < 1e-9, "{r}");
    }

    #[test]
    fn stale_nav_zeros_outputs() {
        let mut p = kayak();
        p.on_mail(0.0, 0.0, PidInput::ManualOverride("FALSE".into()));
        feed(&mut p, 0.0, 10.0, 1.0, 0.0, 1.0);
        assert!(p.iterate(0.5).has_control);
        // Helm keeps posting, nav stops.
        p.on_mail(3.0, 3.0, PidInput::DesiredHeading(10.0));
        p.on_mail(3.0, 3.0, PidInput::DesiredSpeed(1.0));
        let o = p.iterate(3.0);
        assert!(!o.has_control);
        let stale: Vec<_> = o.posts.iter().filter(|p| p.name == "PID_STALE").collect();
        assert_eq!(stale.len(), 2);
        assert_eq!(stale[0].value, PostValue::Str("Stale NavHdg:3".into()));
        assert_eq!(num(&o, "DESIRED_THRUST"), Some(0.0));
        // Nav resumes: control returns without a new override release.
        p.on_mail(3.5, 3.5, PidInput::NavHeading(0.0));
        p.on_mail(3.5, 3.5, PidInput::NavSpeed(1.0));
        assert!(p.iterate(3.5).has_control);
    }

    #[test]
    fn no_reverse_thrust_and_rudder_needs_thrust() {
        let mut cfg = MarinePidConfig::from_pairs(&kayak_block()).unwrap();
        cfg.speed_factor = 0.0;
        let mut p = MarinePid::new(cfg);
        p.on_mail(0.0, 0.0, PidInput::ManualOverride("false".into()));
        // Going faster than desired: the PID wants negative thrust.
        feed(&mut p, 0.0, 90.0, 0.5, 0.0, 2.0);
        let o = p.iterate(0.0);
        let a = o.actuators.unwrap();
        assert_eq!(a.thrust, 0.0);
        assert_eq!(a.rudder, 0.0);
        // Slower than desired: thrust accumulates incrementally (kp = 1).
        feed(&mut p, 0.1, 90.0, 2.0, 0.0, 0.0);
        assert_eq!(p.iterate(0.1).actuators.unwrap().thrust, 2.0);
        feed(&mut p, 0.2, 90.0, 2.0, 0.0, 0.5);
        assert_eq!(p.iterate(0.2).actuators.unwrap().thrust, 3.5);
    }

    #[test]
    fn thrust_cap_is_not_applied_quirk_24() {
        let mut b = kayak_block();
        b.push(("enable_thrust_cap".into(), "true".into()));
        let mut p = MarinePid::new(MarinePidConfig::from_pairs(&b).unwrap());
        assert!(p.subscriptions().contains(&"PID_THRUST_CAP"));
        p.on_mail(0.0, 0.0, PidInput::ManualOverride("false".into()));
        p.on_mail(0.0, 0.0, PidInput::ThrustCap("30".into()));
        feed(&mut p, 0.0, 0.0, 4.0, 0.0, 0.0);
        let a = p.iterate(0.0).actuators.unwrap();
        assert_eq!(a.thrust, 80.0);
        assert_eq!(a.thrust_capped, 30.0);
    }

    #[test]
    fn nav_yaw_and_skew() {
        let mut p = kayak();
        assert!(p.on_mail(0.0, 0.0, PidInput::NavYaw(-std::f64::consts::FRAC_PI_2)));
        assert_eq!(p.nav_hdg.value, 90.0);
        assert!(!p.on_mail(1000.0, 0.0, PidInput::NavHeading(5.0)));
        assert_eq!(p.nav_hdg.value, 90.0);
        assert_eq!(
            PidInput::from_var("MOOS_MANUAL_OVERIDE", MailValue::Str("false")),
            Some(PidInput::ManualOverride("false".into()))
        );
        assert_eq!(
            PidInput::from_var("DESIRED_HEADING", MailValue::Str("x")),
            None
        );
    }

    #[test]
    fn depth_loop_outputs_elevator() {
        let mut b = kayak_block();
        b.retain(|(k, _)| k != "depth_control");
        for (k, v) in [
            ("z_to_pitch_pid_kp", "0.12"),
            ("z_to_pitch_pid_kd", "0"),
            ("z_to_pitch_pid_ki", "0"),
            ("z_to_pitch_pid_integral_limit", "0.05"),
            ("maxpitch", "15"),
            ("pitch_pid_kp", "0.5"),
            ("pitch_pid_kd", "0"),
            ("pitch_pid_ki", "0"),
            ("pitch_pid_integral_limit", "0"),
            ("maxelevator", "13"),
        ] {
            b.push((k.into(), v.into()));
        }
        let mut p = MarinePid::new(MarinePidConfig::from_pairs(&b).unwrap());
        p.on_mail(0.0, 0.0, PidInput::ManualOverride("false".into()));
        feed(&mut p, 0.0, 0.0, 2.0, 0.0, 2.0);
        p.on_mail(0.0, 0.0, PidInput::DesiredDepth(10.0));
        p.on_mail(0.0, 0.0, PidInput::NavDepth(0.0));
        p.on_mail(0.0, 0.0, PidInput::NavPitch(0.0));
        let a = p.iterate(0.0).actuators.unwrap();
        // depth error -10 -> pitch -1.2 rad clipped to -15 deg; elevator = deg(0.5*(0 - -0.2618)) = 7.5.
        let e = a.elevator.unwrap();
        assert!((e - 7.5).abs() < 1e-9, "{e}");
    }
}
