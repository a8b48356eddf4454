//! The uSimMarineV22 kinematic vehicle model (spec §11.2; reference `USM_Model.cpp`,
//! `SimEngine.cpp`, `TurnSpeedMap.cpp`, `USM_MOOSApp::postNodeRecordUpdate`) as a pure
//! struct: time is an input.
//!
//! Per propagation over `dt` (`USM_Model::propagateNodeRecord`):
//! 1. speed: `thrust_map(thrust)` × `(1 − |rudder|/100 · turn_spd_loss)`, limited by
//!    `max_acceleration`/`max_deceleration` (0 = unlimited);
//! 2. heading: rudder treated as 0 at zero speed; turn rate from the turn-speed map (full
//!    rate `turn_rate` at ≥ 5 m/s, forced every step: quirk 25);
//!    `Δh = rudder·(rate/100)·dt·(thrust/50) + rotate_speed·dt`;
//! 3. depth: sinks/rises by buoyancy at zero speed, else elevator and pitch drive it;
//! 4. position: the mean of the previous and new speed along the vector mean of the
//!    previous and new heading, plus drift; the stored speed becomes that mean (as the
//!    reference stores it); heading/speed over ground from the displacement; lat/lon
//!    from [`Geodesy`].
//!
//! Nav is posted on every 2nd iteration only ([`NAV_MODULO`], quirk 25):
//! [`VehicleModel::iterate`] returns `Some(nav)` on those iterations.
//!
//! [`SimVariant::Legacy`] models the deprecated uSimMarine as the spec describes it: turn
//! rate independent of speed, turn speed loss 0.85, nav every iteration.
//!
//! Deviations: a non-positive or non-finite `dt` changes nothing (the reference would
//! still apply a negative heading change); the turn-radius limiter clamps its `asin`
//! argument instead of producing NaN positions. Sailing, wormholes and the trim/buoyancy
//! report handshakes are not simulated.
//!
//! [`VehicleModel::handle_mail`] also implements `USM_ENABLED` (while disabled the model
//! follows `NAV_X`/`NAV_Y`/`NAV_HEADING` from another simulator) and `OBSTACLE_HIT`.

use backseat_helm::geometry::angle::{
    angle180, angle360, angle_diff, deg_to_rad, heading_to_radians, port_turn, project_point,
    rad_to_deg, rel_ang,
};
use backseat_helm::geometry::{fmt_num, snap_to_step};

use crate::control::marine_pid::{MailValue, MarinePid, PidInput};

use super::config::{drift_vector_xy, SimConfig, SimVariant, StartPose};
use super::thrust_map::ThrustMap;
use crate::geodesy::Geodesy;

/// Nav is posted when `iteration % NAV_MODULO == 0` (iterations count from 1).
pub const NAV_MODULO: u64 = 2;

/// Full-rate speed the simulator forces on the turn-speed map each step (quirk 25).
pub const TURN_MAP_FULL_SPEED: f64 = 5.0;

/// The simulated state of one record (the reference's `NodeRecord` fields it uses).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NodeState {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Compass heading, degrees `[0, 360)`.
    pub heading: f64,
    /// Speed through water, m/s.
    pub speed: f64,
    /// Depth, metres (≥ 0).
    pub depth: f64,
    /// Pitch, radians.
    pub pitch: f64,
    /// Yaw, radians: `−rad(angle180(heading))`.
    pub yaw: f64,
    /// Latitude (when a geodesy is set).
    pub lat: Option<f64>,
    /// Longitude (when a geodesy is set).
    pub lon: Option<f64>,
    /// Heading over ground, degrees.
    pub heading_og: f64,
    /// Speed over ground, m/s.
    pub speed_og: f64,
    /// Altitude above the bottom (when the water depth is known).
    pub altitude: Option<f64>,
    /// Time of the state (model time, pauses excluded), seconds.
    pub time: f64,
}

/// The NAV_* values one post publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavOutput {
    /// `<P>_X`.
    pub x: f64,
    /// `<P>_Y`.
    pub y: f64,
    /// `<P>_LAT` (with geodesy).
    pub lat: Option<f64>,
    /// `<P>_LONG` (with geodesy).
    pub lon: Option<f64>,
    /// `<P>_HEADING`.
    pub heading: f64,
    /// `<P>_SPEED`: snapped to 0.01 and clipped to `max_speed`.
    pub speed: f64,
    /// `<P>_DEPTH`.
    pub depth: f64,
    /// `<P>_Z` = −depth (depth extras).
    pub z: f64,
    /// `<P>_PITCH` (depth extras).
    pub pitch: f64,
    /// `<P>_YAW` (depth extras).
    pub yaw: f64,
    /// `<P>_HEADING_OVER_GROUND`.
    pub heading_og: f64,
    /// `<P>_SPEED_OVER_GROUND`.
    pub speed_og: f64,
    /// `<P>_ALTITUDE` (when the water depth is known).
    pub altitude: Option<f64>,
}

/// The posted names of one prefix (`NAV_X`, `NAV_Y`, ...), built once so that an
/// iteration formats no names.
#[derive(Debug, Clone)]
pub struct NavNames {
    x: String,
    y: String,
    lat: String,
    long: String,
    heading: String,
    speed: String,
    depth: String,
    z: String,
    pitch: String,
    yaw: String,
    heading_og: String,
    speed_og: String,
    altitude: String,
}

impl NavNames {
    /// The names with `prefix` (`NAV` gives `NAV_X` ...).
    pub fn new(prefix: &str) -> Self {
        let n = |s: &str| format!("{prefix}_{s}");
        NavNames {
            x: n("X"),
            y: n("Y"),
            lat: n("LAT"),
            long: n("LONG"),
            heading: n("HEADING"),
            speed: n("SPEED"),
            depth: n("DEPTH"),
            z: n("Z"),
            pitch: n("PITCH"),
            yaw: n("YAW"),
            heading_og: n("HEADING_OVER_GROUND"),
            speed_og: n("SPEED_OVER_GROUND"),
            altitude: n("ALTITUDE"),
        }
    }
}

impl NavOutput {
    /// The numeric variables in the reference's posting order, named by `names`
    /// (prefix `NAV`: `NAV_X` ...):
    /// `X, Y, (LAT, LONG), HEADING, SPEED, DEPTH, (Z, PITCH, YAW, TRUE_X, TRUE_Y),
    /// HEADING_OVER_GROUND, SPEED_OVER_GROUND, (ALTITUDE)`, parenthesised ones when
    /// available or enabled. With `depth_extras` the app
    /// also posts the string `SIMULATION_MODE=TRUE` (before `<P>_Z`).
    pub fn variables<'a>(&self, names: &'a NavNames, depth_extras: bool) -> Vec<(&'a str, f64)> {
        let mut v = Vec::with_capacity(16);
        v.push((names.x.as_str(), self.x));
        v.push((names.y.as_str(), self.y));
        if let (Some(lat), Some(lon)) = (self.lat, self.lon) {
            v.push((names.lat.as_str(), lat));
            v.push((names.long.as_str(), lon));
        }
        v.push((names.heading.as_str(), self.heading));
        v.push((names.speed.as_str(), self.speed));
        v.push((names.depth.as_str(), self.depth));
        if depth_extras {
            v.push((names.z.as_str(), self.z));
            v.push((names.pitch.as_str(), self.pitch));
            v.push((names.yaw.as_str(), self.yaw));
            v.push(("TRUE_X", self.x));
            v.push(("TRUE_Y", self.y));
        }
        v.push((names.heading_og.as_str(), self.heading_og));
        v.push((names.speed_og.as_str(), self.speed_og));
        if let Some(a) = self.altitude {
            v.push((names.altitude.as_str(), a));
        }
        v
    }

    /// The `USM_NAVPOS_SUMMARY` string: `x=..,y=..[,lat=..,lon=..]`.
    pub fn navpos_summary(&self) -> String {
        let mut s = format!("x={},y={}", fmt_num(self.x, 3), fmt_num(self.y, 3));
        if let (Some(lat), Some(lon)) = (self.lat, self.lon) {
            if lat != 0.0 && lon != 0.0 {
                s.push_str(&format!(",lat={},lon={}", fmt_num(lat, 7), fmt_num(lon, 7)));
            }
        }
        s
    }
}

/// Turn rate as a function of speed (reference `TurnSpeedMap`): `null_rate` at or below
/// `null_speed`, `full_rate` at or above `full_speed`, linear in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnSpeedMap {
    full_speed: f64,
    null_speed: f64,
    full_rate: f64,
    null_rate: f64,
}

impl Default for TurnSpeedMap {
    fn default() -> Self {
        TurnSpeedMap {
            full_speed: 1.0,
            null_speed: 0.0,
            full_rate: 100.0,
            null_rate: 0.0,
        }
    }
}

impl TurnSpeedMap {
    /// Set the full-rate speed (> 0; otherwise ignored).
    pub fn set_full_speed(&mut self, v: f64) {
        if v > 0.0 {
            self.full_speed = v;
            self.null_speed = self.null_speed.min(v);
        }
    }
    /// Set the null-rate speed (> 0; otherwise ignored).
    pub fn set_null_speed(&mut self, v: f64) {
        if v > 0.0 {
            self.null_speed = v;
            self.full_speed = self.full_speed.max(v);
        }
    }
    /// Set the full rate (in (0, 100]; otherwise ignored).
    pub fn set_full_rate(&mut self, v: f64) {
        if v > 0.0 && v <= 100.0 {
            self.full_rate = v;
            self.null_rate = self.null_rate.min(v);
        }
    }
    /// Set the null rate (in [0, 100]; otherwise ignored).
    pub fn set_null_rate(&mut self, v: f64) {
        if (0.0..=100.0).contains(&v) {
            self.null_rate = v;
            self.full_rate = self.full_rate.max(v);
        }
    }
    /// The turn rate at `speed`.
    pub fn rate(&self, speed: f64) -> f64 {
        if self.full_speed < 0.0 || self.full_rate < 0.0 {
            return 0.0;
        }
        if speed <= self.null_speed {
            return self.null_rate;
        }
        if speed >= self.full_speed {
            return self.full_rate;
        }
        let range = self.full_speed - self.null_speed;
        if range <= 0.0 {
            return 0.0;
        }
        (speed - self.null_speed) / range * (self.full_rate - self.null_rate) + self.null_rate
    }
}

/// The simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    record: NodeState,
    gt: Option<NodeState>,
    thrust_map: ThrustMap,
    tsm: TurnSpeedMap,
    geodesy: Option<Geodesy>,
    prefix: String,
    turn_rate: f64,
    turn_spd_loss: f64,
    turn_radius: f64,
    max_speed: f64,
    max_accel: f64,
    max_decel: f64,
    buoyancy_rate: f64,
    max_depth_rate: f64,
    max_depth_rate_speed: f64,
    max_rudder_rate: f64,
    water_depth: f64,
    drift_x: f64,
    drift_y: f64,
    rotate_speed: f64,
    rudder: f64,
    rudder_tstamp: f64,
    thrust: f64,
    elevator: f64,
    thrust_l: f64,
    thrust_r: f64,
    differential: bool,
    reverse: bool,
    paused_since: Option<f64>,
    paused_total: f64,
    enabled: bool,
    obstacle_hit: bool,
    posts_depth_extras: bool,
    variant: SimVariant,
    iteration: u64,
}

fn state_from(start: &StartPose, now: f64) -> NodeState {
    NodeState {
        x: start.x,
        y: start.y,
        heading: start.heading,
        speed: start.speed,
        depth: start.depth.max(0.0),
        yaw: -deg_to_rad(angle180(start.heading)),
        time: now,
        ..Default::default()
    }
}

impl VehicleModel {
    /// A simulator at the configured start pose; `now` is the start time. `geodesy` (from
    /// the mission's `LatOrigin`/`LongOrigin`) enables lat/lon.
    pub fn new(cfg: &SimConfig, geodesy: Option<Geodesy>, now: f64) -> VehicleModel {
        let mut tsm = TurnSpeedMap::default();
        tsm.set_full_speed(cfg.tsm_full_speed);
        tsm.set_null_speed(cfg.tsm_null_speed);
        tsm.set_full_rate(cfg.tsm_full_rate);
        tsm.set_null_rate(cfg.tsm_null_rate);
        let mut m = VehicleModel {
            record: state_from(&cfg.start, now),
            gt: cfg.dual_state.then(|| state_from(&cfg.start, now)),
            thrust_map: cfg.thrust_map.clone(),
            tsm,
            geodesy,
            prefix: cfg.prefix.clone(),
            turn_rate: cfg.turn_rate,
            turn_spd_loss: cfg.turn_spd_loss,
            turn_radius: cfg.turn_radius,
            max_speed: cfg.max_speed,
            max_accel: cfg.max_acceleration,
            max_decel: cfg.max_deceleration,
            buoyancy_rate: cfg.buoyancy_rate,
            max_depth_rate: cfg.max_depth_rate,
            max_depth_rate_speed: cfg.max_depth_rate_speed,
            max_rudder_rate: cfg.max_rudder_degs_per_sec,
            water_depth: cfg.water_depth,
            drift_x: cfg.drift_x,
            drift_y: cfg.drift_y,
            rotate_speed: cfg.rotate_speed,
            rudder: 0.0,
            rudder_tstamp: 0.0,
            thrust: 0.0,
            elevator: 0.0,
            thrust_l: 0.0,
            thrust_r: 0.0,
            differential: cfg.thrust_mode_differential,
            reverse: cfg.thrust_mode_reverse,
            paused_since: cfg.paused.then_some(now),
            paused_total: 0.0,
            enabled: true,
            obstacle_hit: false,
            posts_depth_extras: cfg.posts_depth_extras,
            variant: cfg.variant,
            iteration: 0,
        };
        m.update_derived_all();
        m
    }

    /// The (nav) record.
    pub fn state(&self) -> &NodeState {
        &self.record
    }

    /// The ground-truth record with drift (dual-state mode only).
    pub fn ground_truth(&self) -> Option<&NodeState> {
        self.gt.as_ref()
    }

    /// The output prefix (`NAV`, `USM`, ...).
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Whether the depth extras (`_Z`, `_PITCH`, `_YAW`, `TRUE_X/Y`, `SIMULATION_MODE`)
    /// are posted.
    pub fn posts_depth_extras(&self) -> bool {
        self.posts_depth_extras
    }

    /// Iterations run by [`VehicleModel::iterate`].
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Whether the current iteration posts nav (quirk 25: every 2nd iteration).
    pub fn nav_due(&self) -> bool {
        self.variant == SimVariant::Legacy || self.iteration % NAV_MODULO == 0
    }

    /// Current actuator commands: (rudder, thrust, elevator).
    pub fn actuators(&self) -> (f64, f64, f64) {
        (self.rudder, self.thrust, self.elevator)
    }

    /// `DESIRED_THRUST` (normal thrust mode only).
    pub fn set_thrust(&mut self, thrust: f64) {
        if !self.differential {
            self.thrust = thrust;
        }
    }

    /// `DESIRED_RUDDER` received at `now` (normal thrust mode only). The change per
    /// message is limited to `max_rudder_degs_per_sec · Δt`, or to 100 when unlimited
    /// (as the reference).
    pub fn set_rudder(&mut self, rudder: f64, now: f64) {
        if self.differential {
            return;
        }
        let prev = self.rudder;
        let max_change = if self.max_rudder_rate > 0.0 {
            (now - self.rudder_tstamp) * self.max_rudder_rate
        } else {
            100.0
        };
        let change = rudder - prev;
        let change = if change > 0.0 {
            change.min(max_change)
        } else {
            change.max(-max_change)
        };
        self.rudder = prev + change;
        self.rudder_tstamp = now;
    }

    /// `DESIRED_ELEVATOR`.
    pub fn set_elevator(&mut self, elevator: f64) {
        self.elevator = elevator;
    }

    /// `DESIRED_THRUST_L` (differential mode only), clipped to ±100.
    pub fn set_thrust_left(&mut self, v: f64) {
        if !self.differential {
            return;
        }
        let v = v.clamp(-100.0, 100.0);
        if self.reverse {
            self.thrust_r = -v;
        } else {
            self.thrust_l = v;
        }
    }

    /// `DESIRED_THRUST_R` (differential mode only), clipped to ±100.
    pub fn set_thrust_right(&mut self, v: f64) {
        if !self.differential {
            return;
        }
        let v = v.clamp(-100.0, 100.0);
        if self.reverse {
            self.thrust_l = -v;
        } else {
            self.thrust_r = v;
        }
    }

    /// `THRUST_MODE_DIFFERENTIAL`.
    pub fn set_differential(&mut self, on: bool) {
        self.differential = on;
    }

    /// `THRUST_MODE_REVERSE`.
    pub fn set_reverse(&mut self, on: bool) {
        self.reverse = on;
    }

    /// `DRIFT_X` / `CURRENT_X` (m/s).
    pub fn set_drift_x(&mut self, v: f64) {
        self.drift_x = v;
    }

    /// `DRIFT_Y` / `CURRENT_Y` (m/s).
    pub fn set_drift_y(&mut self, v: f64) {
        self.drift_y = v;
    }

    /// The current drift `(x, y)` in m/s.
    pub fn drift(&self) -> (f64, f64) {
        (self.drift_x, self.drift_y)
    }

    /// `DRIFT_VECTOR` (`add = false`) / `DRIFT_VECTOR_ADD` (`add = true`): compass angle and
    /// magnitude.
    pub fn set_drift_vector(&mut self, ang_deg: f64, mag: f64, add: bool) {
        let (x, y) = drift_vector_xy(angle360(ang_deg), mag);
        if add {
            self.drift_x += x;
            self.drift_y += y;
        } else {
            self.drift_x = x;
            self.drift_y = y;
        }
    }

    /// `DRIFT_VECTOR_MULT`: scale the drift magnitude by `pct`.
    pub fn mult_drift(&mut self, pct: f64) {
        let ang = rel_ang(0.0, 0.0, self.drift_x, self.drift_y);
        let mag = self.drift_x.hypot(self.drift_y) * pct;
        let r = heading_to_radians(ang);
        self.drift_x = r.cos() * mag;
        self.drift_y = r.sin() * mag;
    }

    /// `ROTATE_SPEED` (deg/s).
    pub fn set_rotate_speed(&mut self, v: f64) {
        self.rotate_speed = v;
    }

    /// `BUOYANCY_RATE` (m/s, positive = rising).
    pub fn set_buoyancy_rate(&mut self, v: f64) {
        self.buoyancy_rate = v;
    }

    /// `USM_TURN_RATE` (clipped to 0..100).
    pub fn set_turn_rate(&mut self, v: f64) {
        if v.is_finite() {
            self.turn_rate = v.clamp(0.0, 100.0);
        }
    }

    /// `WATER_DEPTH` (ignored when negative).
    pub fn set_water_depth(&mut self, v: f64) {
        if v >= 0.0 {
            self.water_depth = v;
        }
    }

    /// `USM_SIM_PAUSED` at `now`: paused time is excluded from the model's clock.
    pub fn set_paused(&mut self, paused: bool, now: f64) {
        match (paused, self.paused_since) {
            (true, None) => self.paused_since = Some(now),
            (false, Some(since)) => {
                self.paused_total += (now - since).max(0.0);
                self.paused_since = None;
            }
            _ => {}
        }
    }

    /// `USM_RESET`: re-apply a start-pose spec to the records.
    pub fn reset(&mut self, spec: &str) -> Result<(), crate::control::ConfigError> {
        let mut p = StartPose {
            x: self.record.x,
            y: self.record.y,
            heading: self.record.heading,
            speed: self.record.speed,
            depth: self.record.depth,
        };
        p.apply_spec("USM_RESET", spec)?;
        for r in std::iter::once(&mut self.record).chain(self.gt.as_mut()) {
            r.x = p.x;
            r.y = p.y;
            r.heading = p.heading;
            r.speed = p.speed;
            r.depth = p.depth;
        }
        Ok(())
    }

    /// Handle one MOOS variable of the simulator's subscriptions (`DESIRED_THRUST`,
    /// `DESIRED_RUDDER`, `DESIRED_ELEVATOR`, `DESIRED_THRUST_L/_R`, drift, rotation,
    /// buoyancy, pause, thrust modes, water depth, `USM_RESET`, `USM_TURN_RATE`). Returns
    /// false for variables it does not handle or values of the wrong type.
    pub fn handle_mail(&mut self, now: f64, name: &str, value: MailValue<'_>) -> bool {
        use MailValue::{Num, Str};
        let flag = |s: &str, on: &str| s.eq_ignore_ascii_case(on) || s.eq_ignore_ascii_case("true");
        match (name, value) {
            ("DESIRED_THRUST", Num(v)) => self.set_thrust(v),
            ("DESIRED_RUDDER", Num(v)) => self.set_rudder(v, now),
            ("DESIRED_ELEVATOR", Num(v)) => self.set_elevator(v),
            ("DESIRED_THRUST_L", Num(v)) => self.set_thrust_left(v),
            ("DESIRED_THRUST_R", Num(v)) => self.set_thrust_right(v),
            ("DRIFT_X" | "CURRENT_X", Num(v)) => self.set_drift_x(v),
            ("DRIFT_Y" | "CURRENT_Y", Num(v)) => self.set_drift_y(v),
            ("DRIFT_VECTOR" | "DRIFT_VECTOR_ADD", Str(s)) => {
                let Some((a, m)) = s.split_once(',') else {
                    return false;
                };
                let (Ok(a), Ok(m)) = (a.trim().parse::<f64>(), m.trim().parse::<f64>()) else {
                    return false;
                };
                self.set_drift_vector(a, m, name == "DRIFT_VECTOR_ADD");
            }
            ("DRIFT_VECTOR_MULT", Num(v)) => self.mult_drift(v),
            ("ROTATE_SPEED", Num(v)) => self.set_rotate_speed(v),
            ("BUOYANCY_RATE", Num(v)) => self.set_buoyancy_rate(v),
            ("WATER_DEPTH", Num(v)) => self.set_water_depth(v),
            ("USM_TURN_RATE", Num(v)) => self.set_turn_rate(v),
            ("USM_SIM_PAUSED", Str(s)) => self.set_paused(s.eq_ignore_ascii_case("true"), now),
            ("THRUST_MODE_REVERSE", Str(s)) => self.set_reverse(flag(s, "reverse")),
            ("THRUST_MODE_DIFFERENTIAL", Str(s)) => self.set_differential(flag(s, "differential")),
            ("USM_RESET", Str(s)) => return self.reset(s).is_ok(),
            ("USM_ENABLED", Str(s)) => match s.to_ascii_lowercase().as_str() {
                "true" => self.enabled = true,
                "false" => self.enabled = false,
                _ => return false,
            },
            ("OBSTACLE_HIT", Str(s)) => match s.to_ascii_lowercase().as_str() {
                "true" => self.obstacle_hit = true,
                "false" => self.obstacle_hit = false,
                _ => return false,
            },
            // While disabled another simulator moves the vehicle: follow its nav.
            ("NAV_X", Num(v)) if !self.enabled => self.inform(|r| r.x = v),
            ("NAV_Y", Num(v)) if !self.enabled => self.inform(|r| r.y = v),
            ("NAV_HEADING", Num(v)) if !self.enabled => self.inform(|r| r.heading = v),
            _ => return false,
        }
        true
    }

    /// Feed the embedded PID the record's heading, speed, depth and pitch (the coupling
    /// uSimMarineV22 uses when its block has PID gains).
    pub fn feed_pid(&self, pid: &mut MarinePid, now: f64) {
        let r = &self.record;
        pid.on_mail(now, now, PidInput::NavHeading(r.heading));
        pid.on_mail(now, now, PidInput::NavSpeed(r.speed));
        if pid.config().depth_control {
            pid.on_mail(now, now, PidInput::NavDepth(r.depth));
            pid.on_mail(now, now, PidInput::NavPitch(r.pitch));
        }
    }

    fn inform(&mut self, f: impl Fn(&mut NodeState)) {
        f(&mut self.record);
        if let Some(g) = self.gt.as_mut() {
            f(g);
        }
        self.rudder = 0.0;
    }

    /// Whether the simulator is enabled (`USM_ENABLED`).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Whether an obstacle hit froze the vehicle (`OBSTACLE_HIT`).
    pub fn obstacle_hit(&self) -> bool {
        self.obstacle_hit
    }

    /// One app iteration at `now`: propagate, then return the nav to post if this is a
    /// posting iteration (every [`NAV_MODULO`]-th, quirk 25). As the reference: after an
    /// obstacle hit the vehicle stays put and is reported at speed 0; while disabled
    /// (`USM_ENABLED=false`) the model's clock follows `now` and nothing is posted.
    pub fn iterate(&mut self, now: f64) -> Option<NavOutput> {
        self.iteration = self.iteration.saturating_add(1);
        if self.obstacle_hit {
            let mut nav = self.nav();
            nav.speed = 0.0;
            return self.nav_due().then_some(nav);
        }
        if !self.enabled {
            self.record.time = now - self.paused_total;
            if let Some(g) = self.gt.as_mut() {
                g.time = now - self.paused_total;
            }
            return None;
        }
        self.propagate(now);
        self.nav_due().then(|| self.nav())
    }

    /// Set the actuators and advance the model by `dt` seconds of model time.
    pub fn step(&mut self, dt: f64, rudder: f64, thrust: f64, elevator: f64) {
        let now = self.record.time + self.paused_total + dt;
        self.set_thrust(thrust);
        self.set_rudder(rudder, now);
        self.set_elevator(elevator);
        self.propagate(now);
    }

    /// Advance the records to time `now` (pauses excluded).
    pub fn propagate(&mut self, now: f64) {
        if self.paused_since.is_some() {
            return;
        }
        let dt = now - self.paused_total - self.record.time;
        if dt.is_nan() || dt <= 0.0 || !dt.is_finite() {
            return;
        }
        if let Some(mut gt) = self.gt {
            let mut rec = self.record;
            self.propagate_record(&mut rec, dt, false);
            self.propagate_record(&mut gt, dt, true);
            self.record = rec;
            self.gt = Some(gt);
        } else {
            let mut rec = self.record;
            self.propagate_record(&mut rec, dt, true);
            self.record = rec;
        }
    }

    /// The nav values of the record as posted.
    pub fn nav(&self) -> NavOutput {
        self.nav_of(&self.record)
    }

    /// The ground-truth nav (dual-state mode; posted as `<P>_GT_*`).
    pub fn nav_gt(&self) -> Option<NavOutput> {
        self.gt.as_ref().map(|g| self.nav_of(g))
    }

    fn nav_of(&self, r: &NodeState) -> NavOutput {
        NavOutput {
            x: r.x,
            y: r.y,
            lat: r.lat,
            lon: r.lon,
            heading: r.heading,
            speed: snap_to_step(r.speed, 0.01).min(self.max_speed),
            depth: r.depth,
            z: -r.depth,
            pitch: r.pitch,
            yaw: r.yaw,
            heading_og: angle360(r.heading_og),
            speed_og: r.speed_og,
            altitude: r.altitude,
        }
    }

    fn update_derived(&self, r: &mut NodeState) {
        if let Some(g) = &self.geodesy {
            let (lat, lon) = g.local_to_latlon(r.x, r.y);
            r.lat = Some(lat);
            r.lon = Some(lon);
        }
        if self.water_depth > 0.0 {
            r.altitude = Some((self.water_depth - r.depth).max(0.0));
        }
    }

    fn update_derived_all(&mut self) {
        let mut rec = self.record;
        self.update_derived(&mut rec);
        self.record = rec;
        if let Some(mut g) = self.gt {
            self.update_derived(&mut g);
            self.gt = Some(g);
        }
    }

    fn propagate_record(&self, r: &mut NodeState, dt: f64, external: bool) {
        let prior_spd = r.speed;
        let prior_hdg = r.heading;
        if self.differential {
            self.speed_diff(r, dt);
            self.heading_diff(r, dt);
        } else {
            self.propagate_speed(r, dt, self.thrust, self.rudder);
            self.propagate_heading(r, dt);
        }
        self.propagate_depth(r, dt);
        if self.reverse {
            r.heading = angle360(r.heading + 180.0);
            // The reference adds this truncated value of pi, not M_PI.
            #[allow(clippy::approx_constant)]
            let pi = 3.1415926;
            let mut yaw = r.yaw + pi;
            if yaw > 2.0 * pi {
                yaw -= 2.0 * pi;
            }
            r.yaw = yaw;
        }
        let (dx, dy) = if external {
            (self.drift_x, self.drift_y)
        } else {
            (0.0, 0.0)
        };
        self.propagate_position(r, dt, prior_hdg, prior_spd, dx, dy);
        self.update_derived(r);
    }

    fn propagate_speed(&self, r: &mut NodeState, dt: f64, thrust: f64, rudder: f64) {
        let (thrust, rudder) = if self.reverse {
            (-thrust, -rudder)
        } else {
            (thrust, rudder)
        };
        let prev = r.speed;
        let rudder = rudder.clamp(-100.0, 100.0);
        let mut next =
            self.thrust_map.speed(thrust) * (1.0 - rudder.abs() / 100.0 * self.turn_spd_loss);
        if next > prev && self.max_accel > 0.0 && (next - prev) / dt > self.max_accel {
            next = prev + self.max_accel * dt;
        }
        if next < prev && self.max_decel > 0.0 && (prev - next) / dt > self.max_decel {
            next = prev - self.max_decel * dt;
        }
        r.speed = next;
    }

    fn propagate_heading(&self, r: &mut NodeState, dt: f64) {
        let mut rudder = self.rudder;
        let mut thrust = self.thrust;
        if r.speed == 0.0 {
            rudder = 0.0;
        }
        if self.reverse {
            thrust = -thrust;
            rudder = -rudder;
        }
        let mut tsm = self.tsm;
        tsm.set_full_rate(self.turn_rate);
        tsm.set_full_speed(TURN_MAP_FULL_SPEED);
        let rate = match self.variant {
            SimVariant::V22 => tsm.rate(r.speed),
            SimVariant::Legacy => self.turn_rate,
        }
        .clamp(0.0, 100.0);
        let rudder = rudder.clamp(-100.0, 100.0);
        let mut delta = rudder * (rate / 100.0) * dt;
        delta *= 1.0 + (thrust - 50.0) / 50.0;
        delta += dt * self.rotate_speed;
        r.heading = angle360(r.heading + delta);
        r.yaw = -deg_to_rad(angle180(r.heading));
    }

    fn speed_diff(&self, r: &mut NodeState, dt: f64) {
        let thrust = (self.thrust_l + self.thrust_r) / 2.0;
        let rudder = (self.thrust_l - self.thrust_r) / 2.0;
        self.propagate_speed(r, dt, thrust, rudder);
    }

    fn heading_diff(&self, r: &mut NodeState, dt: f64) {
        let (l, rt) = if self.reverse {
            (-self.thrust_r, self.thrust_l)
        } else {
            (self.thrust_l, self.thrust_r)
        };
        let turn_mag = (l - rt) / 200.0;
        let delta = 36.0 * turn_mag * dt + dt * self.rotate_speed;
        r.heading = angle360(r.heading + delta);
        r.yaw = -deg_to_rad(angle180(r.heading));
    }

    fn propagate_depth(&self, r: &mut NodeState, dt: f64) {
        let speed = r.speed;
        let elevator = self.elevator.clamp(-100.0, 100.0);
        if speed <= 0.0 {
            r.depth -= self.buoyancy_rate * dt;
            r.pitch = 0.0;
        } else {
            let mut pct = 1.0;
            if self.max_depth_rate_speed > 0.0 {
                pct = (speed / self.max_depth_rate_speed).min(1.0);
            }
            let pct = if pct < 0.0 {
                -(-pct).sqrt()
            } else {
                pct.sqrt()
            };
            let depth_rate = pct * self.max_depth_rate;
            let pitch_rate = -r.pitch.sin() * speed;
            let actuator_rate = elevator / 100.0 * depth_rate;
            let total = -self.buoyancy_rate + pitch_rate + actuator_rate;
            r.depth += total * dt;
            let driven = pitch_rate + actuator_rate;
            r.pitch = if driven.abs() <= speed {
                -(driven / speed).asin()
            } else {
                0.0
            };
        }
        if r.depth < 0.0 {
            r.depth = 0.0;
        }
    }

    fn propagate_position(
        &self,
        r: &mut NodeState,
        dt: f64,
        prior_hdg: f64,
        prior_spd: f64,
        dx: f64,
        dy: f64,
    ) {
        let before = *r;
        let speed = (r.speed + prior_spd) / 2.0;
        let s = deg_to_rad(prior_hdg).sin() + deg_to_rad(r.heading).sin();
        let c = deg_to_rad(prior_hdg).cos() + deg_to_rad(r.heading).cos();
        let h = s.atan2(c);
        let xdot = h.sin() * speed;
        let ydot = h.cos() * speed;
        let mut new_speed = xdot.hypot(ydot);
        if speed < 0.0 {
            new_speed = -new_speed;
        }
        let (px, py) = (r.x, r.y);
        r.x = px + xdot * dt + dx * dt;
        r.y = py + ydot * dt + dy * dt;
        r.time += dt;
        r.speed = new_speed;
        r.speed_og = (xdot + dx).hypot(ydot + dy);
        r.heading_og = rel_ang(px, py, r.x, r.y);
        if self.turn_radius > 0.0 {
            let mut prev = before;
            prev.heading = prior_hdg;
            self.enforce_turn_limit(&prev, r);
        }
    }

    /// The reference's `SimEngine::enforceTurnLimit`: limit the heading change implied by
    /// two records to what a circle of `turn_radius` (scaled by speed/max_speed) allows.
    fn enforce_turn_limit(&self, r1: &NodeState, r2: &mut NodeState) {
        let (h1, h2) = (r1.heading, r2.heading);
        if h1 == h2 {
            return;
        }
        let osv = (r1.speed + r2.speed) / 2.0;
        let mut radius = self.turn_radius;
        if self.max_speed > 0.0 && osv < self.max_speed {
            radius *= 1.0 - (self.max_speed - osv) / self.max_speed;
        }
        if radius <= 0.0 {
            return;
        }
        let dist = (r1.x - r2.x).hypot(r1.y - r2.y);
        let rang = rel_ang(r1.x, r1.y, r2.x, r2.y);
        let adiff = angle_diff(rang, h1);
        let phi = rad_to_deg((dist / (2.0 * radius)).clamp(0.0, 1.0).asin());
        if phi >= adiff {
            return;
        }
        let port = port_turn(h1, h2);
        let phix = if port { h1 - phi } else { h1 + phi };
        let (nx, ny) = project_point(phix, dist, r1.x, r1.y);
        r2.x = nx;
        r2.y = ny;
        r2.heading = angle360(if port { h1 - 2.0 * phi } else { h1 + 2.0 * phi });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::config::tests::{kayak_block, pairs};
    use crate::control::{MarinePidConfig, PostValue};
    use crate::vehicle::config::tests::kayak_sim;

    fn kayak_model() -> VehicleModel {
        let cfg = SimConfig::from_pairs(&kayak_sim()).unwrap();
        VehicleModel::new(&cfg, Geodesy::new(43.8253, -70.3304).ok(), 0.0)
    }

    #[test]
    fn straight_line_reaches_thrust_map_speed() {
        let mut m = kayak_model();
        for _ in 0..400 {
            m.step(0.25, 0.0, 60.0, 0.0);
        }
        let s = m.state();
        assert!((s.speed - 3.0).abs() < 1e-9, "{}", s.speed);
        assert_eq!(s.heading, 180.0);
        assert!(s.x.abs() < 1e-9);
        // 100 s south at (almost all the time) 3 m/s.
        assert!(s.y < -10.0 - 290.0 && s.y > -10.0 - 300.0, "{}", s.y);
        assert_eq!(m.nav().speed, 3.0);
        assert!(m.nav().lat.unwrap() < 43.8253);
    }

    #[test]
    fn full_rudder_turn_rate() {
        let mut m = kayak_model();
        for _ in 0..400 {
            m.step(0.25, 0.0, 100.0, 0.0);
        }
        // At full thrust, full rudder: speed 5 * (1 - 0.5) = 2.5 m/s, below the 5 m/s full
        // speed: rate = 90 * 2.5/5 = 45; deg/s = 100 * 0.45 * (100/50) = 90.
        for _ in 0..200 {
            m.step(0.25, 100.0, 100.0, 0.0);
        }
        assert!((m.state().speed - 2.5).abs() < 1e-6);
        let h0 = m.state().heading;
        m.step(0.1, 100.0, 100.0, 0.0);
        let dh = angle180(m.state().heading - h0);
        assert!((dh - 9.0).abs() < 1e-9, "{dh}");
        // Without max_rudder_degs_per_sec a rudder message may still move the rudder by
        // at most 100 (reference): +100 -> -100 first lands on 0, then on -100.
        m.step(0.1, -100.0, 100.0, 0.0);
        assert_eq!(m.actuators().0, 0.0);
        m.step(0.1, -100.0, 100.0, 0.0);
        assert_eq!(m.actuators().0, -100.0);
        let h0 = m.state().heading;
        m.step(0.1, -100.0, 100.0, 0.0);
        assert!(angle180(m.state().heading - h0) < 0.0);
    }

    #[test]
    fn deceleration_is_limited_and_zero_speed_does_not_turn() {
        let mut m = kayak_model();
        for _ in 0..400 {
            m.step(0.25, 0.0, 100.0, 0.0);
        }
        let v0 = m.state().speed;
        m.step(1.0, 0.0, 0.0, 0.0);
        // Target 0, limited to v0 - 0.5; the stored speed is the mean of the two.
        assert!((m.state().speed - (v0 + (v0 - 0.5)) / 2.0).abs() < 1e-9);
        let mut still = kayak_model();
        still.step(1.0, 100.0, 0.0, 0.0);
        assert_eq!(still.state().heading, 180.0);
    }

    #[test]
    fn nav_every_second_iteration_quirk_25() {
        let mut m = kayak_model();
        let posts: Vec<bool> = (1..=6)
            .map(|k| m.iterate(f64::from(k) * 0.25).is_some())
            .collect();
        assert_eq!(posts, vec![false, true, false, true, false, true]);
        let nav = m.nav();
        let names = NavNames::new("NAV");
        let vars = nav.variables(&names, m.posts_depth_extras());
        let names: Vec<&str> = vars.iter().map(|(n, _)| *n).collect();
        assert_eq!(
            names,
            vec![
                "NAV_X",
                "NAV_Y",
                "NAV_LAT",
                "NAV_LONG",
                "NAV_HEADING",
                "NAV_SPEED",
                "NAV_DEPTH",
                "NAV_Z",
                "NAV_PITCH",
                "NAV_YAW",
                "TRUE_X",
                "TRUE_Y",
                "NAV_HEADING_OVER_GROUND",
                "NAV_SPEED_OVER_GROUND"
            ]
        );
        // Yaw = -rad(angle180(180)).
        assert!((nav.yaw + std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn drift_and_dual_state() {
        let cfg =
            SimConfig::from_pairs(&pairs(&[("dual_state", "true"), ("drift_x", "0.5")])).unwrap();
        let mut m = VehicleModel::new(&cfg, None, 10.0);
        m.propagate(20.0);
        assert_eq!(m.state().x, 0.0);
        let gt = m.ground_truth().unwrap();
        assert!((gt.x - 5.0).abs() < 1e-12);
        assert!((m.nav_gt().unwrap().speed_og - 0.5).abs() < 1e-12);
        assert_eq!(m.nav_gt().unwrap().heading_og, 90.0);
    }

    #[test]
    fn buoyancy_and_diving() {
        let cfg = SimConfig::from_pairs(&pairs(&[("start_depth", "10")])).unwrap();
        let mut m = VehicleModel::new(&cfg, None, 0.0);
        m.propagate(4.0);
        assert!((m.state().depth - 9.9).abs() < 1e-12); // rises 0.025 m/s at zero speed
                                                        // Moving at 2 m/s with full dive elevator: depth rate 0.5 - 0.025.
        let mut m = VehicleModel::new(&cfg, None, 0.0);
        for _ in 0..100 {
            m.step(0.1, 0.0, 40.0, 0.0);
        }
        let d0 = m.state().depth;
        m.step(0.1, 0.0, 40.0, 100.0);
        assert!(m.state().depth > d0);
        assert!(m.state().pitch < 0.0);
    }

    #[test]
    fn pause_excludes_time() {
        let mut m = kayak_model();
        m.set_thrust(100.0);
        m.set_paused(true, 1.0);
        m.propagate(5.0);
        assert_eq!(m.state().y, -10.0);
        m.set_paused(false, 5.0);
        m.propagate(6.0);
        // Unpaused time since the last propagation (t=0): 0..1 and 5..6, 2 s at the mean of
        // 0 and 5 m/s (no acceleration limit).
        assert!((m.state().y - (-15.0)).abs() < 1e-9, "{}", m.state().y);
    }

    #[test]
    fn mail_handling() {
        let mut m = kayak_model();
        assert!(m.handle_mail(0.0, "DESIRED_THRUST", MailValue::Num(40.0)));
        assert!(m.handle_mail(0.0, "DESIRED_RUDDER", MailValue::Num(20.0)));
        assert!(m.handle_mail(0.0, "DRIFT_VECTOR", MailValue::Str("180,1")));
        assert!(!m.handle_mail(0.0, "DESIRED_THRUST", MailValue::Str("x")));
        assert!(!m.handle_mail(0.0, "NAV_X", MailValue::Num(1.0)));
        assert_eq!(m.actuators(), (20.0, 40.0, 0.0));
        let (dx, dy) = m.drift();
        assert!(dx.abs() < 1e-12 && (dy + 1.0).abs() < 1e-12);
        assert!(m.handle_mail(0.0, "USM_RESET", MailValue::Str("x=5,y=6,heading=90")));
        assert_eq!(
            (m.state().x, m.state().y, m.state().heading),
            (5.0, 6.0, 90.0)
        );
        // Disabled: follows another simulator's nav, does not propagate or post.
        assert!(!m.handle_mail(0.0, "NAV_X", MailValue::Num(50.0)));
        assert!(m.handle_mail(0.0, "USM_ENABLED", MailValue::Str("false")));
        assert!(m.handle_mail(0.0, "NAV_X", MailValue::Num(50.0)));
        assert_eq!(m.state().x, 50.0);
        assert_eq!(m.iterate(10.0), None);
        assert_eq!(m.iterate(20.0), None);
        assert_eq!(m.state().x, 50.0);
        assert!(m.handle_mail(20.0, "USM_ENABLED", MailValue::Str("TRUE")));
        // The clock followed `now`, so re-enabling does not jump.
        m.iterate(20.25);
        assert!((m.state().y - 6.0).abs() < 0.5, "{}", m.state().y);
        // Obstacle hit: frozen, reported at speed 0.
        assert!(m.handle_mail(20.25, "OBSTACLE_HIT", MailValue::Str("true")));
        let (x, y) = (m.state().x, m.state().y);
        let nav = m.iterate(30.0).or_else(|| m.iterate(30.25)).unwrap();
        assert_eq!((nav.x, nav.y, nav.speed), (x, y, 0.0));
    }

    /// A closed loop as missions run it: uSimMarineV22 (4 Hz) and pMarinePIDV22 (20 Hz),
    /// NAV fed to the PID only when the simulator posts it (every 2nd simulator
    /// iteration).
    fn run_closed_loop(schedule: &[(f64, f64, f64)], end: f64) -> Vec<(f64, f64, f64, f64, f64)> {
        let sim_cfg = SimConfig::from_pairs(&kayak_sim()).unwrap();
        let mut sim = VehicleModel::new(&sim_cfg, Geodesy::new(43.8253, -70.3304).ok(), 0.0);
        let mut pid = MarinePid::new(MarinePidConfig::from_pairs(&kayak_block()).unwrap());
        pid.on_mail(0.0, 0.0, PidInput::ManualOverride("false".into()));
        let mut trace = Vec::new();
        let dt_pid = 0.05;
        let mut k: u64 = 0;
        loop {
            let now = k as f64 * dt_pid;
            if now > end {
                break;
            }
            // Helm posts at 4 Hz.
            if k % 5 == 0 {
                let (_, hdg, spd) = schedule
                    .iter()
                    .rev()
                    .find(|(t, _, _)| *t <= now)
                    .copied()
                    .unwrap_or((0.0, 0.0, 0.0));
                pid.on_mail(now, now, PidInput::DesiredHeading(hdg));
                pid.on_mail(now, now, PidInput::DesiredSpeed(spd));
            }
            // Simulator at 4 Hz.
            if k % 5 == 0 && k > 0 {
                if let Some(nav) = sim.iterate(now) {
                    pid.on_mail(now, now, PidInput::NavHeading(nav.heading));
                    pid.on_mail(now, now, PidInput::NavSpeed(nav.speed));
                    trace.push((now, nav.x, nav.y, nav.heading, nav.speed));
                }
            }
            let out = pid.iterate(now);
            for p in &out.posts {
                if let PostValue::Num(v) = p.value {
                    sim.handle_mail(now, &p.name, MailValue::Num(v));
                }
            }
            k += 1;
        }
        trace
    }

    #[test]
    fn pid_turns_vehicle_from_0_to_90_and_settles() {
        let cfg = SimConfig::from_pairs(&pairs(&[
            ("start_pos", "x=0,y=0,heading=0,speed=2"),
            ("turn_rate", "95"),
            ("thrust_map", "0:0, 20:1, 40:2, 60:3, 80:4, 100:5"),
            ("turn_spd_loss", "0.4"),
        ]))
        .unwrap();
        let mut sim = VehicleModel::new(&cfg, None, 0.0);
        let mut pid = MarinePid::new(MarinePidConfig::from_pairs(&kayak_block()).unwrap());
        pid.on_mail(0.0, 0.0, PidInput::ManualOverride("false".into()));
        let mut max_over: f64 = 0.0;
        for k in 1..=1200 {
            let now = f64::from(k) * 0.05;
            pid.on_mail(now, now, PidInput::DesiredHeading(90.0));
            pid.on_mail(now, now, PidInput::DesiredSpeed(2.0));
            sim.feed_pid(&mut pid, now);
            let out = pid.iterate(now);
            let a = out.actuators.unwrap();
            sim.set_thrust(a.thrust);
            sim.set_rudder(a.rudder, now);
            sim.propagate(now);
            if now > 5.0 {
                max_over = max_over.max(angle180(sim.state().heading - 90.0));
            }
        }
        let err = angle180(sim.state().heading - 90.0);
        assert!(err.abs() < 0.5, "heading {}", sim.state().heading);
        assert!(max_over < 15.0, "overshoot {max_over}");
        assert!(
            (sim.state().speed - 2.0).abs() < 0.05,
            "{}",
            sim.state().speed
        );
    }

    #[test]
    fn closed_loop_schedule_is_followed_and_deterministic() {
        let schedule = [(0.0, 180.0, 2.0), (30.0, 270.0, 3.0), (60.0, 45.0, 1.5)];
        let a = run_closed_loop(&schedule, 110.0);
        let b = run_closed_loop(&schedule, 110.0);
        assert_eq!(a, b, "closed loop must be deterministic");
        // Nav posted at 2 Hz: every 2nd of the simulator's 4 Hz iterations.
        assert!((a.len() as i64 - 220).abs() <= 1, "{}", a.len());
        let at = |t: f64| a.iter().find(|r| r.0 >= t).copied().unwrap();
        let (_, _, _, h, s) = at(29.0);
        assert!(
            angle_diff(h, 180.0) < 2.0 && (s - 2.0).abs() < 0.1,
            "{h} {s}"
        );
        let (_, _, _, h, s) = at(59.0);
        assert!(
            angle_diff(h, 270.0) < 2.0 && (s - 3.0).abs() < 0.1,
            "{h} {s}"
        );
        let (_, _, _, h, s) = at(109.0);
        assert!(
            angle_diff(h, 45.0) < 2.0 && (s - 1.5).abs() < 0.1,
            "{h} {s}"
        );
    }

    proptest::proptest! {
        /// Any actuator sequence keeps the state finite and in range.
        #[test]
        fn state_stays_finite(steps in proptest::collection::vec((0.0f64..2.0, -200.0f64..200.0, -200.0f64..200.0, -200.0f64..200.0), 1..60)) {
            let cfg = SimConfig::from_pairs(&pairs(&[("turn_radius", "5"), ("start_depth", "3")])).unwrap();
            let mut m = VehicleModel::new(&cfg, Geodesy::new(43.8253, -70.3304).ok(), 0.0);
            for (dt, rudder, thrust, elevator) in steps {
                m.step(dt, rudder, thrust, elevator);
                let s = m.state();
                proptest::prop_assert!(s.x.is_finite() && s.y.is_finite() && s.speed.is_finite());
                proptest::prop_assert!((0.0..360.0).contains(&s.heading));
                proptest::prop_assert!(s.depth >= 0.0 && s.pitch.is_finite());
                proptest::prop_assert!(s.lat.is_some_and(f64::is_finite));
            }
        }
    }
}
