//! The platform adapter (platforms spec §1c, §1e; STYLE §2.3): the one task between the
//! drivers and the bus. Event-driven in both directions, so a reading reaches the bus and
//! a command reaches the drivers without waiting for a tick:
//!
//! * **Readings → bus.** A position fix becomes `NAV_LAT`, `NAV_LONG`, `NAV_X`, `NAV_Y`
//!   (the mission's datum, MOOS's projection) and `GPS_QUALITY/SATS/HDOP`; course/speed
//!   `NAV_SPEED`; a heading `NAV_HEADING` and `NAV_HEADING_SOURCE`; depth `NAV_DEPTH` (0
//!   is posted with the position where no driver reports depth: a surface vehicle);
//!   attitude `NAV_ROLL/PITCH`; batteries `BATTERY_*`; thrusters `THRUSTER_<i>_*`; each
//!   driver's link `<NAME>_HEALTH` (state, messages/s, errors, reconnects, age of its
//!   last fix). Where several drivers give the same quantity, the first in the config
//!   whose data is fresh wins. A fix of quality 0 is not navigation, and neither is
//!   anything from a driver configured with `navigation = false`.
//! * **Bus → setpoints.** In COMMAND, `DESIRED_THRUST`/`DESIRED_RUDDER` (from the
//!   controller) go through the [`Mixer`] to every driver that takes thrust, and
//!   `DESIRED_HEADING/SPEED/DEPTH` (from the helm) to every driver that takes a course.
//!   Anything else is a stop: not in COMMAND, `MOOS_MANUAL_OVERRIDE` true,
//!   `IVPHELM_ALLSTOP` other than `clear`, or commands older than `command_stale_after`.
//!   Setpoints are re-issued at `control_rate_hz` (drivers treat an old one as a stop).
//! * **The safety core** ([`SafetyCore`]) is evaluated on every event and on each tick; it
//!   sees the front seat's state (the least permissive of those the drivers report, or
//!   derived from the command drivers' links), nav freshness (`nav_stale_after`) and `IVPHELM_STATE`. Every state
//!   change is posted (`BACKSEAT_STATE`), with `BACKSEAT_STATUS` every `status_period`
//!   and `BACKSEAT_SETPOINT` whenever what is commanded changes (so the log shows every
//!   stop). A driver that stops reporting nav posts `<NAME>_STALE`.
//! * On shutdown every driver gets a stop (logged), then the adapter ends.

use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::driver::{SetpointTx, Tagged};
use backseat_drivers::{Accepts, DriverId};
use backseat_protocols::msg::{
    CourseCommand, FrontSeatState, LinkHealth, LinkState, Reading, Request, Setpoint, VarValue,
};
use tokio::sync::{mpsc, watch};

use super::mixer::{Mixer, MixerConfig};
use super::safety::{HelmState, Inputs, SafetyConfig, SafetyCore};
use crate::bus::{Bus, Client, ClientOptions, Value, Var};
use crate::clock::Timestamp;
use crate::config::PlatformKind;
use crate::geodesy::Geodesy;

/// The adapter's bus client name (the source of everything it posts).
pub const CLIENT_NAME: &str = "iBackseat";

/// What the adapter knows of one driver.
#[derive(Debug, Clone)]
pub struct DriverInfo {
    /// Configured name.
    pub name: String,
    /// Which setpoints it takes.
    pub accepts: Accepts,
    /// Whether its position, course, speed, heading, depth and attitude are navigation
    /// (`navigation = false` in its `[[driver]]` table: e.g. an autopilot's own estimate
    /// on a boat whose GPS should be the only source). Its link, front-seat state,
    /// battery and thruster readings are used either way.
    pub navigation: bool,
}

/// The adapter's settings.
#[derive(Debug, Clone)]
pub struct AdapterConfig {
    /// What the vehicle side is.
    pub kind: PlatformKind,
    /// Older nav is no nav.
    pub nav_stale_after: Duration,
    /// Older commands are no command.
    pub command_stale_after: Duration,
    /// Between status posts.
    pub status_period: Duration,
    /// Setpoint refresh rate.
    pub control_rate_hz: f64,
    /// The safety core.
    pub safety: SafetyConfig,
    /// The mixer.
    pub mixer: MixerConfig,
    /// The mission's datum.
    pub geodesy: Option<Geodesy>,
    /// Ask drivers to take control on `DEPLOY=true`.
    pub takeover_on_deploy: bool,
    /// Ask drivers to hand back control when leaving COMMAND.
    pub release_on_stop: bool,
    /// The drivers, by [`DriverId`] index.
    pub drivers: Vec<DriverInfo>,
}

/// The adapter's channel ends.
#[derive(Debug)]
pub struct AdapterIo {
    /// Readings from every driver.
    pub readings: mpsc::Receiver<Tagged>,
    /// One setpoint sender per driver, by index (shared with the driver's supervisor,
    /// which subscribes each incarnation).
    pub setpoints: Vec<Arc<SetpointTx>>,
    /// One request sender per driver, by index.
    pub requests: Vec<mpsc::Sender<Request>>,
    /// Becomes true at shutdown.
    pub shutdown: watch::Receiver<bool>,
}

/// Receives the one-line service status (`STATUS=` for systemd) when it changes.
pub type StatusSink = Arc<dyn Fn(&str) + Send + Sync>;

/// The variables the adapter reads.
const INPUTS: &[&str] = &[
    "DESIRED_THRUST",
    "DESIRED_RUDDER",
    "DESIRED_HEADING",
    "DESIRED_SPEED",
    "DESIRED_DEPTH",
    "IVPHELM_STATE",
    "IVPHELM_ALLSTOP",
    "MOOS_MANUAL_OVERRIDE",
    "DEPLOY",
    "MODE",
];

/// Nav read from the bus itself (platform `moos`: other programs publish it).
const MOOS_NAV: &[&str] = &["NAV_X", "NAV_LAT"];

#[derive(Debug, Default)]
struct DriverState {
    link: Option<LinkHealth>,
    last_fix: Option<Timestamp>,
    last_heading: Option<Timestamp>,
    last_speed: Option<Timestamp>,
    frontseat: Option<(FrontSeatState, bool, String)>,
    stale: bool,
    rate_base: Option<(Timestamp, u64)>,
    rate: f64,
    reports_depth: bool,
}

/// How far a front-seat state lets the back seat command: the lowest wins when several
/// drivers report one.
fn permissiveness(s: FrontSeatState) -> u8 {
    match s {
        FrontSeatState::NotConnected => 0,
        FrontSeatState::InControl => 1,
        FrontSeatState::Idle => 2,
        FrontSeatState::AcceptingCommands => 3,
    }
}

fn fresh(t: Option<Timestamp>, now: Timestamp, within: Duration) -> bool {
    t.is_some_and(|t| now.saturating_since(t) <= within)
}

struct Adapter {
    cfg: AdapterConfig,
    bus: Bus,
    client: Client,
    core: SafetyCore,
    mixer: Mixer,
    start: Timestamp,
    drivers: Vec<DriverState>,
    // Bus inputs.
    thrust: Option<(f64, Timestamp)>,
    rudder: Option<(f64, Timestamp)>,
    heading: Option<(f64, Timestamp)>,
    speed: Option<(f64, Timestamp)>,
    depth: Option<(f64, Timestamp)>,
    helm: HelmState,
    allstop: bool,
    manual_override: bool,
    mode: String,
    moos_nav: Option<Timestamp>,
    // What went out.
    last_setpoint: String,
    last_status: String,
    last_fs_post: String,
    status_sink: Option<StatusSink>,
}

fn text(v: &Value) -> Option<&str> {
    v.as_str()
}

impl Adapter {
    fn now(&self) -> Timestamp {
        self.bus.now()
    }

    fn post(&self, name: &str, value: Value) {
        if let Err(e) = self.client.publish(Var::new(name, value, "", self.now())) {
            tracing::debug!(error = %e, "adapter post rejected");
        }
    }

    fn post_many(&self, vars: Vec<(String, Value)>) {
        let now = self.now();
        let batch = vars.into_iter().map(|(n, v)| Var::new(n, v, "", now));
        for e in self.client.publish_many(batch) {
            tracing::debug!(error = %e, "adapter post rejected");
        }
    }

    /// The first driver (in config order) with fresh data of this kind.
    fn preferred(&self, pick: impl Fn(&DriverState) -> Option<Timestamp>) -> Option<usize> {
        let now = self.now();
        self.drivers
            .iter()
            .position(|d| fresh(pick(d), now, self.cfg.nav_stale_after))
    }

    fn any_depth_source(&self) -> bool {
        self.drivers.iter().any(|d| d.reports_depth)
    }

    fn on_reading(&mut self, t: Tagged) {
        let i = usize::from(t.driver.0);
        if i >= self.drivers.len() {
            self.drivers.resize_with(i + 1, DriverState::default);
        }
        let now = self.now();
        let nav = matches!(
            t.reading,
            Reading::Fix(_)
                | Reading::CourseSpeed(_)
                | Reading::Heading(_)
                | Reading::Depth(_)
                | Reading::Attitude(_)
        );
        if nav && self.cfg.drivers.get(i).is_some_and(|d| !d.navigation) {
            return;
        }
        match t.reading {
            Reading::Fix(f) => {
                let mut out: Vec<(String, Value)> = vec![(
                    "GPS_QUALITY".into(),
                    Value::Double(f64::from(f.quality.gga_code())),
                )];
                if let Some(s) = f.sats {
                    out.push(("GPS_SATS".into(), Value::Double(f64::from(s))));
                }
                if let Some(h) = f.hdop {
                    out.push(("GPS_HDOP".into(), Value::Double(h)));
                }
                let usable = f.quality.is_fix() && f.lat_deg.is_finite() && f.lon_deg.is_finite();
                if usable {
                    self.drivers[i].last_fix = Some(now);
                    let first = self.preferred(|d| d.last_fix);
                    if first == Some(i) {
                        out.push(("NAV_LAT".into(), Value::Double(f.lat_deg)));
                        out.push(("NAV_LONG".into(), Value::Double(f.lon_deg)));
                        if let Some(g) = &self.cfg.geodesy {
                            let (x, y) = g.latlon_to_local(f.lat_deg, f.lon_deg);
                            if x.is_finite() && y.is_finite() {
                                out.push(("NAV_X".into(), Value::Double(x)));
                                out.push(("NAV_Y".into(), Value::Double(y)));
                            }
                        }
                        if !self.any_depth_source() {
                            out.push(("NAV_DEPTH".into(), Value::Double(0.0)));
                        }
                    }
                    if self.drivers[i].stale {
                        self.drivers[i].stale = false;
                        let name = format!(
                            "{}_STALE",
                            self.cfg
                                .drivers
                                .get(i)
                                .map(|d| d.name.to_ascii_uppercase())
                                .unwrap_or_default()
                        );
                        out.push((name, Value::String("false".into())));
                    }
                }
                self.post_many(out);
            }
            Reading::CourseSpeed(c) => {
                if c.sog_mps.is_finite() {
                    self.drivers[i].last_speed = Some(now);
                    if self.preferred(|d| d.last_speed) == Some(i) {
                        let mut out = vec![("NAV_SPEED".into(), Value::Double(c.sog_mps))];
                        if let Some(cog) = c.cog_deg.filter(|c| c.is_finite()) {
                            out.push(("NAV_COG".into(), Value::Double(cog.rem_euclid(360.0))));
                        }
                        self.post_many(out);
                    }
                }
            }
            Reading::Heading(h) => {
                if h.heading_deg.is_finite() {
                    self.drivers[i].last_heading = Some(now);
                    if self.preferred(|d| d.last_heading) == Some(i) {
                        self.post_many(vec![
                            (
                                "NAV_HEADING".into(),
                                Value::Double(h.heading_deg.rem_euclid(360.0)),
                            ),
                            (
                                "NAV_HEADING_SOURCE".into(),
                                Value::String(h.source.as_str().into()),
                            ),
                        ]);
                    }
                }
            }
            Reading::Depth(d) => {
                self.drivers[i].reports_depth = true;
                if d.depth_m.is_finite() {
                    self.post("NAV_DEPTH", Value::Double(d.depth_m));
                }
            }
            Reading::Attitude(a) => {
                let mut out = Vec::new();
                if a.roll_deg.is_finite() {
                    out.push(("NAV_ROLL".into(), Value::Double(a.roll_deg)));
                }
                if a.pitch_deg.is_finite() {
                    out.push(("NAV_PITCH".into(), Value::Double(a.pitch_deg)));
                }
                if let Some(r) = a.yaw_rate_dps.filter(|r| r.is_finite()) {
                    out.push(("NAV_YAW_RATE".into(), Value::Double(r)));
                }
                self.post_many(out);
            }
            Reading::Battery(b) => {
                let mut out = Vec::new();
                if b.voltage_v.is_finite() {
                    out.push(("BATTERY_VOLTAGE".into(), Value::Double(b.voltage_v)));
                }
                if let Some(c) = b.current_a.filter(|c| c.is_finite()) {
                    out.push(("BATTERY_CURRENT".into(), Value::Double(c)));
                }
                if let Some(p) = b.remaining_pct.filter(|c| c.is_finite()) {
                    out.push(("BATTERY_PCT".into(), Value::Double(p)));
                }
                self.post_many(out);
            }
            Reading::Thruster(s) => {
                let p = format!("THRUSTER_{}", s.index);
                let mut out = Vec::new();
                for (suffix, v) in [
                    ("RPM", s.rpm),
                    ("VOLTAGE", s.voltage_v),
                    ("CURRENT", s.current_a),
                    ("TEMP", s.temp_c),
                    ("POWER_PCT", s.power_pct),
                    ("ERRORS", s.error_count.map(f64::from)),
                ] {
                    if let Some(v) = v.filter(|v| v.is_finite()) {
                        out.push((format!("{p}_{suffix}"), Value::Double(v)));
                    }
                }
                self.post_many(out);
            }
            Reading::FrontSeat(fs) => {
                self.drivers[i].frontseat = Some((fs.state, fs.ignoring_commands, fs.detail));
            }
            Reading::Link(h) => {
                let changed = self.drivers[i].link.as_ref().map(|l| l.state) != Some(h.state);
                if h.state != LinkState::Up {
                    self.drivers[i].rate_base = None;
                    self.drivers[i].rate = 0.0;
                }
                self.drivers[i].link = Some(h);
                if changed {
                    self.post_health(i);
                }
            }
            Reading::Var { name, value } => {
                let v = match value {
                    VarValue::Double(d) if d.is_finite() => Value::Double(d),
                    VarValue::Double(_) => return,
                    VarValue::Text(s) => Value::String(s),
                };
                self.post(&name, v);
            }
        }
    }

    fn health_text(&mut self, i: usize) -> Option<(String, String)> {
        let now = self.now();
        let name = self.cfg.drivers.get(i)?.name.to_ascii_uppercase();
        let d = self.drivers.get_mut(i)?;
        let h = d.link.as_ref()?;
        if h.state == LinkState::Up {
            if let Some((t0, n0)) = d.rate_base {
                let dt = now.saturating_since(t0).as_secs_f64();
                if dt >= 0.5 {
                    d.rate = h.rx_ok.saturating_sub(n0) as f64 / dt;
                    d.rate_base = Some((now, h.rx_ok));
                }
            } else {
                d.rate_base = Some((now, h.rx_ok));
            }
        }
        let mut s = format!(
            "state={},rx={},rate={:.1},errors={},tx={},reconnects={}",
            h.state.as_str(),
            h.rx_ok,
            d.rate,
            h.rx_errors,
            h.tx,
            h.reconnects
        );
        if let Some(t) = d.last_fix {
            s.push_str(&format!(
                ",fix_age={:.2}",
                now.saturating_since(t).as_secs_f64()
            ));
        }
        if !h.detail.is_empty() {
            s.push_str(",detail=");
            s.push_str(&h.detail.replace(',', ";"));
        }
        Some((format!("{name}_HEALTH"), s))
    }

    fn post_health(&mut self, i: usize) {
        if let Some((n, s)) = self.health_text(i) {
            self.post(&n, Value::String(s));
        }
    }

    fn on_mail(&mut self, v: &Var) {
        let t = v.time;
        let num = v.value.as_f64();
        match v.name.as_str() {
            "DESIRED_THRUST" => self.thrust = num.map(|x| (x, t)),
            "DESIRED_RUDDER" => self.rudder = num.map(|x| (x, t)),
            "DESIRED_HEADING" => self.heading = num.map(|x| (x, t)),
            "DESIRED_SPEED" => self.speed = num.map(|x| (x, t)),
            "DESIRED_DEPTH" => self.depth = num.map(|x| (x, t)),
            "IVPHELM_STATE" => {
                self.helm = text(&v.value).map(HelmState::from_post).unwrap_or_default()
            }
            "IVPHELM_ALLSTOP" => {
                self.allstop =
                    text(&v.value).is_some_and(|s| !s.trim().eq_ignore_ascii_case("clear"))
            }
            "MOOS_MANUAL_OVERRIDE" => {
                self.manual_override = match &v.value {
                    Value::String(s) => s.trim().eq_ignore_ascii_case("true"),
                    Value::Double(d) => *d != 0.0,
                    Value::Binary(_) => self.manual_override,
                }
            }
            "MODE" => {
                if let Some(s) = text(&v.value) {
                    self.mode = s.to_string();
                }
            }
            "NAV_X" | "NAV_LAT" if v.source != CLIENT_NAME => self.moos_nav = Some(t),
            _ => {}
        }
    }

    fn deploy_requested(v: &Var) -> bool {
        v.name == "DEPLOY"
            && match &v.value {
                Value::String(s) => s.trim().eq_ignore_ascii_case("true"),
                Value::Double(d) => *d != 0.0,
                Value::Binary(_) => false,
            }
    }

    /// The front seat as the safety core sees it.
    fn frontseat(&self) -> (FrontSeatState, bool) {
        if self.cfg.kind == PlatformKind::Moos {
            let up = fresh(self.moos_nav, self.now(), self.cfg.nav_stale_after);
            return (
                if up {
                    FrontSeatState::AcceptingCommands
                } else {
                    FrontSeatState::NotConnected
                },
                false,
            );
        }
        // The drivers that report a front seat's state speak for the vehicle, the least
        // permissive of them first: with an autopilot, a vendor front seat and ESCs on one
        // boat, any of them not accepting commands means no commands (zero thrust when in
        // doubt). Ignoring commands anywhere counts.
        let reported = self.drivers.iter().filter_map(|d| d.frontseat.as_ref());
        let worst = reported.clone().min_by_key(|(s, _, _)| permissiveness(*s));
        if let Some((s, _, _)) = worst {
            return (*s, reported.clone().any(|(_, ignoring, _)| *ignoring));
        }
        let cmd: Vec<usize> = self
            .cfg
            .drivers
            .iter()
            .enumerate()
            .filter(|(_, d)| d.accepts != Accepts::Nothing)
            .map(|(i, _)| i)
            .collect();
        if cmd.is_empty() {
            return (FrontSeatState::Idle, false);
        }
        let all_up = cmd.iter().all(|i| {
            self.drivers
                .get(*i)
                .and_then(|d| d.link.as_ref())
                .is_some_and(|l| l.state == LinkState::Up)
        });
        (
            if all_up {
                FrontSeatState::AcceptingCommands
            } else {
                FrontSeatState::NotConnected
            },
            false,
        )
    }

    fn providing_data(&self) -> bool {
        let now = self.now();
        if self.cfg.kind == PlatformKind::Moos {
            return fresh(self.moos_nav, now, self.cfg.nav_stale_after);
        }
        self.drivers
            .iter()
            .any(|d| fresh(d.last_fix, now, self.cfg.nav_stale_after))
    }

    fn inputs(&self) -> Inputs {
        let (fs, ignoring) = self.frontseat();
        Inputs {
            frontseat: fs,
            providing_data: self.providing_data(),
            ignoring_commands: ignoring,
            helm: self.helm,
            uptime: self.now().saturating_since(self.start),
        }
    }

    fn evaluate(&mut self, requests: &[mpsc::Sender<Request>]) {
        let inputs = self.inputs();
        let was = self.core.state();
        for step in self.core.update(&inputs) {
            tracing::info!(from = %step.from, to = %step.to, "platform state");
            self.post("BACKSEAT_STATE", Value::String(step.to.to_string()));
        }
        let now_state = self.core.state();
        if was.may_command() && !now_state.may_command() && self.cfg.release_on_stop {
            let reason = now_state.to_string();
            for r in requests {
                let _ = r.try_send(Request::Release {
                    reason: reason.clone(),
                });
            }
        }
        self.update_status();
    }

    fn status_line(&self) -> String {
        let mut s = format!("{} helm={}", self.core.state(), self.helm.as_str());
        if !self.mode.is_empty() {
            s.push_str(" mode=");
            s.push_str(&self.mode);
        }
        s
    }

    fn update_status(&mut self) {
        let s = self.status_line();
        if s != self.last_status {
            if let Some(sink) = &self.status_sink {
                sink(&s);
            }
            self.last_status = s;
        }
        let (fs, ignoring) = self.frontseat();
        let detail = self
            .drivers
            .iter()
            .find_map(|d| d.frontseat.as_ref().map(|f| f.2.clone()))
            .unwrap_or_default();
        let fs_post = format!(
            "{fs}{}{}",
            if ignoring { ",ignoring_commands" } else { "" },
            if detail.is_empty() {
                String::new()
            } else {
                format!(",{detail}")
            }
        );
        if fs_post != self.last_fs_post {
            self.post("FRONTSEAT_STATE", Value::String(fs_post.clone()));
            self.last_fs_post = fs_post;
        }
    }

    fn post_status(&mut self) {
        let now = self.now();
        let nav_age = self
            .drivers
            .iter()
            .filter_map(|d| d.last_fix)
            .max()
            .or(self.moos_nav)
            .map(|t| format!("{:.2}", now.saturating_since(t).as_secs_f64()))
            .unwrap_or_else(|| "none".into());
        let (fs, _) = self.frontseat();
        let s = format!(
            "state={},frontseat={},helm={},nav_age={},setpoint={}",
            self.core.state(),
            fs,
            self.helm.as_str(),
            nav_age,
            if self.last_setpoint.is_empty() {
                "stop"
            } else {
                &self.last_setpoint
            }
        );
        self.post("BACKSEAT_STATUS", Value::String(s));
        for i in 0..self.drivers.len() {
            self.post_health(i);
        }
        self.check_stale_sources();
    }

    fn check_stale_sources(&mut self) {
        let now = self.now();
        let mut out = Vec::new();
        for (i, d) in self.drivers.iter_mut().enumerate() {
            if d.last_fix.is_some() && !d.stale && !fresh(d.last_fix, now, self.cfg.nav_stale_after)
            {
                d.stale = true;
                if let Some(info) = self.cfg.drivers.get(i) {
                    out.push((
                        format!("{}_STALE", info.name.to_ascii_uppercase()),
                        Value::String("true".into()),
                    ));
                }
            }
        }
        self.post_many(out);
    }

    /// The thrust and course setpoints to issue now (stops unless commanding is allowed).
    fn setpoints(&mut self) -> (Setpoint, Setpoint, String) {
        let now = self.now();
        let within = self.cfg.command_stale_after;
        let recent = |v: Option<(f64, Timestamp)>| {
            v.filter(|(x, t)| x.is_finite() && now.saturating_since(*t) <= within)
                .map(|(x, _)| x)
        };
        let gate = self.core.state().may_command() && !self.manual_override && !self.allstop;
        if !gate {
            self.mixer.reset();
            return (Setpoint::Stop, Setpoint::Stop, "stop".into());
        }
        let thrust = match (recent(self.thrust), recent(self.rudder)) {
            (Some(t), r) => {
                let c = self.mixer.mix(now.as_secs_f64(), t, r.unwrap_or(0.0));
                Setpoint::Thrust(c)
            }
            _ => {
                self.mixer.reset();
                Setpoint::Stop
            }
        };
        let course = match (recent(self.heading), recent(self.speed)) {
            (Some(h), Some(s)) => Setpoint::Course(CourseCommand {
                heading_deg: h.rem_euclid(360.0),
                speed_mps: s.max(0.0),
                depth_m: recent(self.depth),
            }),
            _ => Setpoint::Stop,
        };
        let mut desc = String::new();
        let uses = |a: Accepts| self.cfg.drivers.iter().any(|d| d.accepts == a);
        if uses(Accepts::Thrust) {
            desc.push_str(&describe(&thrust));
        }
        if uses(Accepts::Course) {
            if !desc.is_empty() {
                desc.push(';');
            }
            desc.push_str(&describe(&course));
        }
        if desc.is_empty() {
            desc = "none".into();
        }
        (thrust, course, desc)
    }

    fn issue(&mut self, txs: &[Arc<SetpointTx>]) {
        let (thrust, course, desc) = self.setpoints();
        for (i, tx) in txs.iter().enumerate() {
            match self.cfg.drivers.get(i).map(|d| d.accepts) {
                Some(Accepts::Thrust) => tx.issue(thrust.clone()),
                Some(Accepts::Course) => tx.issue(course.clone()),
                _ => tx.issue(Setpoint::Stop),
            }
        }
        if desc != self.last_setpoint {
            self.post("BACKSEAT_SETPOINT", Value::String(desc.clone()));
            self.last_setpoint = desc;
        }
    }
}

fn describe(s: &Setpoint) -> String {
    match s {
        Setpoint::Stop => "stop".into(),
        Setpoint::Thrust(t) => {
            let mut d = String::from("thrust=");
            for (i, v) in t.thrusters.iter().enumerate() {
                if i > 0 {
                    d.push(':');
                }
                d.push_str(&format!("{v:.3}"));
            }
            if !t.rudders.is_empty() {
                d.push_str(",rudder=");
                for (i, v) in t.rudders.iter().enumerate() {
                    if i > 0 {
                        d.push(':');
                    }
                    d.push_str(&format!("{v:.3}"));
                }
            }
            d
        }
        Setpoint::Course(c) => {
            let mut d = format!("heading={:.1},speed={:.2}", c.heading_deg, c.speed_mps);
            if let Some(z) = c.depth_m {
                d.push_str(&format!(",depth={z:.2}"));
            }
            d
        }
    }
}

/// Run the adapter until shutdown; every driver is sent a stop at the end.
pub async fn run(
    bus: Bus,
    cfg: AdapterConfig,
    mut io: AdapterIo,
    status_sink: Option<StatusSink>,
) -> Result<(), crate::bus::BusError> {
    let client = bus.connect(
        CLIENT_NAME,
        ClientOptions {
            echo: false,
            ..ClientOptions::default()
        },
    )?;
    for v in INPUTS {
        client.subscribe(v, Duration::ZERO);
    }
    if cfg.kind == PlatformKind::Moos {
        for v in MOOS_NAV {
            client.subscribe(v, Duration::ZERO);
        }
    }
    let start = bus.now();
    let n = cfg.drivers.len();
    let mut a = Adapter {
        core: SafetyCore::new(cfg.safety),
        mixer: Mixer::new(cfg.mixer.clone()),
        drivers: (0..n).map(|_| DriverState::default()).collect(),
        cfg,
        bus,
        client,
        start,
        thrust: None,
        rudder: None,
        heading: None,
        speed: None,
        depth: None,
        helm: HelmState::NotRunning,
        allstop: false,
        manual_override: false,
        mode: String::new(),
        moos_nav: None,
        last_setpoint: String::new(),
        last_status: String::new(),
        last_fs_post: String::new(),
        status_sink,
    };
    a.post("BACKSEAT_STATE", Value::String(a.core.state().to_string()));
    a.update_status();
    let period = Duration::from_secs_f64(1.0 / a.cfg.control_rate_hz.clamp(1.0, 400.0));
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut status = tokio::time::interval(a.cfg.status_period);
    status.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut mail: Vec<Arc<Var>> = Vec::new();
    let mut readings_open = true;
    loop {
        tokio::select! {
            biased;
            _ = io.shutdown.changed() => {
                if *io.shutdown.borrow() {
                    break;
                }
            }
            r = io.readings.recv(), if readings_open => match r {
                Some(t) => {
                    a.on_reading(t);
                    // Take whatever else is queued before evaluating once.
                    while let Ok(t) = io.readings.try_recv() {
                        a.on_reading(t);
                    }
                    a.evaluate(&io.requests);
                    a.issue(&io.setpoints);
                }
                None => readings_open = false,
            },
            k = a.client.recv_many(&mut mail, 1024) => {
                if k == 0 {
                    break;
                }
                let mut deploy = false;
                for v in mail.drain(..) {
                    deploy |= Adapter::deploy_requested(&v);
                    a.on_mail(&v);
                }
                a.evaluate(&io.requests);
                a.issue(&io.setpoints);
                if deploy && a.cfg.takeover_on_deploy {
                    for r in &io.requests {
                        let _ = r.try_send(Request::Deploy);
                    }
                }
            }
            _ = tick.tick() => {
                a.check_stale_sources();
                a.evaluate(&io.requests);
                a.issue(&io.setpoints);
            }
            _ = status.tick() => a.post_status(),
        }
    }
    // Shutdown: stop everything, say so, and tell the front seats.
    for tx in &io.setpoints {
        tx.issue(Setpoint::Stop);
    }
    for r in &io.requests {
        let _ = r.try_send(Request::Release {
            reason: "backseat shutting down".into(),
        });
    }
    a.post("BACKSEAT_SETPOINT", Value::String("stop".into()));
    a.post("BACKSEAT_STATE", Value::String("STOPPED".into()));
    Ok(())
}

/// What the adapter wants of a set of drivers, by id: for building [`AdapterConfig`].
pub fn driver_infos<'a>(drivers: impl IntoIterator<Item = (&'a str, Accepts)>) -> Vec<DriverInfo> {
    drivers
        .into_iter()
        .map(|(name, accepts)| DriverInfo {
            name: name.to_string(),
            accepts,
            navigation: true,
        })
        .collect()
}

/// The ids of drivers `0..n` (helper for building channels).
pub fn ids(n: usize) -> impl Iterator<Item = DriverId> {
    (0..n).map(|i| DriverId(u16::try_from(i).unwrap_or(u16::MAX)))
}
