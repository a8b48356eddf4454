//! Configuration of the vehicle simulator, built from the `ProcessConfig = uSimMarineV22`
//! block's (key, value) pairs (spec §11.2; reference `USM_MOOSApp::OnStartUp`,
//! `USM_Model::setParam`, `initPosition`). Keys are case-insensitive and processed in
//! order, so a later `start_x` overrides an earlier `start_pos`. Unknown keys and unusable
//! values are errors naming the key (the reference only warns). Keys the reference accepts
//! but this model does not simulate (sailing, wormholes, trim/buoyancy handshakes) are
//! listed in [`SimConfig::unsupported`] for the app to warn about.

use crate::control::config::{
    parse_bool, parse_f64, ConfigError, MarinePidConfig, MOOS_APP_KEYS, PID_ENGINE_KEYS,
};

use super::thrust_map::ThrustMap;

const APP: &str = "uSimMarineV22";

/// Which simulator application the configuration is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SimVariant {
    /// `uSimMarineV22`: turn-speed map, configurable turn speed loss, nav every 2nd
    /// iteration.
    #[default]
    V22,
    /// The deprecated `uSimMarine` (many older missions, e.g. s3_charlie): turn rate
    /// independent of speed, turn speed loss fixed at 0.85, nav posted every iteration.
    Legacy,
}

/// Initial pose.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StartPose {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Compass heading, degrees.
    pub heading: f64,
    /// Speed, m/s.
    pub speed: f64,
    /// Depth, metres (≥ 0).
    pub depth: f64,
}

impl StartPose {
    /// Apply a `start_pos` / `USM_RESET` value: `x=..,y=..,heading=..,speed=..,depth=..`
    /// (aliases `deg`/`hdg`, `spd`, `dep`), or positional `x,y,heading,speed,depth` for
    /// items without `=` (so `x=0,y=0,heading=180, 0` sets speed 0, as in the m2_berta
    /// mission).
    pub fn apply_spec(&mut self, key: &str, spec: &str) -> Result<(), ConfigError> {
        let invalid = |reason: String| ConfigError::InvalidValue {
            app: APP,
            key: key.to_string(),
            value: spec.to_string(),
            reason,
        };
        for (i, item) in spec.split(',').enumerate() {
            let item = item.trim().to_ascii_lowercase();
            let (param, value) = match item.split_once('=') {
                Some((p, v)) => (p.trim().to_string(), v.trim().to_string()),
                None => {
                    let p = match i {
                        0 => "x",
                        1 => "y",
                        2 => "heading",
                        3 => "speed",
                        4 => "depth",
                        _ => return Err(invalid(format!("too many positional items at item {i}"))),
                    };
                    (p.to_string(), item.clone())
                }
            };
            let v = parse_f64(APP, key, &value)
                .map_err(|_| invalid(format!("item {i} `{item}`: not a number")))?;
            match param.as_str() {
                "x" => self.x = v,
                "y" => self.y = v,
                "heading" | "deg" | "hdg" => self.heading = v,
                "speed" | "spd" => self.speed = v,
                "depth" | "dep" => {
                    if v < 0.0 {
                        return Err(invalid("depth must be >= 0".into()));
                    }
                    self.depth = v
                }
                other => return Err(invalid(format!("item {i}: unknown field `{other}`"))),
            }
        }
        Ok(())
    }
}

/// The validated uSimMarineV22 configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Start pose (`start_pos`, `start_x`, ...).
    pub start: StartPose,
    /// Output prefix (`prefix`, default `USM`; missions use `NAV`).
    pub prefix: String,
    /// `turn_rate` (0..100, default 70).
    pub turn_rate: f64,
    /// `thrust_map`, `thrust_factor`, `thrust_reflect`.
    pub thrust_map: ThrustMap,
    /// `max_acceleration` (m/s², 0 = unlimited).
    pub max_acceleration: f64,
    /// `max_deceleration` (m/s², 0 = unlimited, default 0.5).
    pub max_deceleration: f64,
    /// `turn_spd_loss` (0..1, default 0.85).
    pub turn_spd_loss: f64,
    /// `max_speed` clip of the posted speed (default 5); also scales `turn_radius`.
    pub max_speed: f64,
    /// `buoyancy_rate` (m/s, positive = rising, default 0.025).
    pub buoyancy_rate: f64,
    /// `max_depth_rate` (m/s, default 0.5).
    pub max_depth_rate: f64,
    /// `max_depth_rate_speed` (m/s, default 2).
    pub max_depth_rate_speed: f64,
    /// `drift_x` (m/s).
    pub drift_x: f64,
    /// `drift_y` (m/s).
    pub drift_y: f64,
    /// `rotate_speed` (deg/s).
    pub rotate_speed: f64,
    /// `turn_radius` (m, 0 = off).
    pub turn_radius: f64,
    /// `default_water_depth` (m, 0 = unknown: no altitude).
    pub water_depth: f64,
    /// `dual_state`: also simulate a ground-truth record with drift (`<P>_GT_*`).
    pub dual_state: bool,
    /// `sim_pause`.
    pub paused: bool,
    /// `thrust_mode_diff`.
    pub thrust_mode_differential: bool,
    /// `thrust_mode_reverse`.
    pub thrust_mode_reverse: bool,
    /// `max_rudder_degs_per_sec` (0 = unlimited).
    pub max_rudder_degs_per_sec: f64,
    /// `turn_spd_map_null_speed` (m/s, default 0).
    pub tsm_null_speed: f64,
    /// `turn_spd_map_null_rate` (default 0).
    pub tsm_null_rate: f64,
    /// `turn_spd_map_full_speed` (accepted; no effect, quirk 25).
    pub tsm_full_speed: f64,
    /// `turn_spd_map_full_rate` (accepted; overwritten by `turn_rate` every step).
    pub tsm_full_rate: f64,
    /// `post_des_thrust`: also post the embedded PID's thrust under this name.
    pub post_des_thrust: Option<String>,
    /// `post_des_rudder`: also post the embedded PID's rudder under this name.
    pub post_des_rudder: Option<String>,
    /// `post_navpos_summary`: post `USM_NAVPOS_SUMMARY`.
    pub post_navpos_summary: bool,
    /// Embedded PID, present when the block has yaw PID keys.
    pub pid: Option<MarinePidConfig>,
    /// Whether the `<P>_Z`, `_PITCH`, `_YAW`, `TRUE_X/Y`, `SIMULATION_MODE` extras are
    /// posted: the embedded PID engine's depth-control flag, default true.
    pub posts_depth_extras: bool,
    /// Keys accepted but not simulated (`wind_conditions`, `polar_plot`, `wormhole`,
    /// `trim_tolerance`, `max_trim_delay`).
    pub unsupported: Vec<String>,
    /// The application variant.
    pub variant: SimVariant,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            start: StartPose::default(),
            prefix: "USM".into(),
            turn_rate: 70.0,
            thrust_map: ThrustMap::default(),
            max_acceleration: 0.0,
            max_deceleration: 0.5,
            turn_spd_loss: 0.85,
            max_speed: 5.0,
            buoyancy_rate: 0.025,
            max_depth_rate: 0.5,
            max_depth_rate_speed: 2.0,
            drift_x: 0.0,
            drift_y: 0.0,
            rotate_speed: 0.0,
            turn_radius: 0.0,
            water_depth: 0.0,
            dual_state: false,
            paused: false,
            thrust_mode_differential: false,
            thrust_mode_reverse: false,
            max_rudder_degs_per_sec: 0.0,
            tsm_null_speed: 0.0,
            tsm_null_rate: 0.0,
            tsm_full_speed: 1.0,
            tsm_full_rate: 100.0,
            post_des_thrust: None,
            post_des_rudder: None,
            post_navpos_summary: false,
            pid: None,
            posts_depth_extras: true,
            unsupported: Vec::new(),
            variant: SimVariant::V22,
        }
    }
}

/// Parse a compass-angle,magnitude `drift_vector` into `(drift_x, drift_y)`.
pub fn drift_vector_xy(ang_deg: f64, mag: f64) -> (f64, f64) {
    let r = backseat_helm::geometry::angle::heading_to_radians(ang_deg);
    (r.cos() * mag, r.sin() * mag)
}

fn word(key: &str, value: &str) -> Result<String, ConfigError> {
    let v = value.trim();
    if v.is_empty() || v.contains(char::is_whitespace) {
        return Err(ConfigError::InvalidValue {
            app: APP,
            key: key.to_string(),
            value: value.to_string(),
            reason: "must be a non-empty word".into(),
        });
    }
    Ok(v.to_string())
}

impl SimConfig {
    /// Build from a deprecated `uSimMarine` ProcessConfig block: the same keys are
    /// accepted (a superset of the legacy app's), with [`SimVariant::Legacy`] behaviour.
    pub fn from_legacy_pairs(pairs: &[(String, String)]) -> Result<SimConfig, ConfigError> {
        let mut c = SimConfig::from_pairs(pairs)?;
        c.variant = SimVariant::Legacy;
        c.turn_spd_loss = 0.85;
        Ok(c)
    }

    /// Build from a uSimMarineV22 ProcessConfig block's (key, value) pairs.
    pub fn from_pairs(pairs: &[(String, String)]) -> Result<SimConfig, ConfigError> {
        let mut c = SimConfig::default();
        let has_pid = pairs.iter().any(|(k, _)| {
            matches!(
                k.trim().to_ascii_lowercase().as_str(),
                "yaw_pid_kp"
                    | "yaw_pid_kd"
                    | "yaw_pid_ki"
                    | "yaw_pid_integral_limit"
                    | "yaw_pid_ki_limit"
            )
        });
        if has_pid {
            let pid = MarinePidConfig::from_engine_pairs(APP, pairs)?;
            c.posts_depth_extras = pid.depth_control;
            c.pid = Some(pid);
        }
        for (key, value) in pairs {
            let k = key.trim().to_ascii_lowercase();
            let num = || parse_f64(APP, key, value);
            let boolean = || parse_bool(APP, key, value);
            let invalid = |reason: &str| ConfigError::InvalidValue {
                app: APP,
                key: key.clone(),
                value: value.clone(),
                reason: reason.into(),
            };
            let nonneg = |v: f64| {
                if v < 0.0 {
                    Err(invalid("must be >= 0"))
                } else {
                    Ok(v)
                }
            };
            match k.as_str() {
                "start_x" => c.start.x = num()?,
                "start_y" => c.start.y = num()?,
                "start_heading" => c.start.heading = num()?,
                "start_speed" => c.start.speed = num()?,
                "start_depth" => c.start.depth = nonneg(num()?)?,
                "start_pos" => c.start.apply_spec(key, value)?,
                "prefix" => c.prefix = word(key, value)?,
                "turn_rate" => c.turn_rate = num()?.clamp(0.0, 100.0),
                "thrust_map" => c
                    .thrust_map
                    .add_spec(value)
                    .map_err(|e| invalid(&e.to_string()))?,
                "thrust_factor" => c.thrust_map.set_thrust_factor(nonneg(num()?)?),
                "thrust_reflect" => c.thrust_map.set_reflect(boolean()?),
                "max_acceleration" => c.max_acceleration = nonneg(num()?)?,
                "max_deceleration" => c.max_deceleration = nonneg(num()?)?,
                "turn_spd_loss" => {
                    let v = num()?;
                    if !(0.0..=1.0).contains(&v) {
                        return Err(invalid("must be in [0, 1]"));
                    }
                    c.turn_spd_loss = v;
                }
                "max_speed" => c.max_speed = nonneg(num()?)?,
                "buoyancy_rate" => c.buoyancy_rate = num()?,
                "max_depth_rate" => c.max_depth_rate = num()?,
                "max_depth_rate_speed" => c.max_depth_rate_speed = num()?,
                "drift_x" => c.drift_x = num()?,
                "drift_y" => c.drift_y = num()?,
                "drift_vector" => {
                    let (a, m) = value
                        .split_once(',')
                        .ok_or_else(|| invalid("expected angle,magnitude"))?;
                    let a = parse_f64(APP, key, a)?;
                    let m = parse_f64(APP, key, m)?;
                    (c.drift_x, c.drift_y) = drift_vector_xy(a, m);
                }
                "rotate_speed" => c.rotate_speed = num()?,
                "turn_radius" => c.turn_radius = nonneg(num()?)?,
                "default_water_depth" => c.water_depth = nonneg(num()?)?,
                "dual_state" => c.dual_state = boolean()?,
                "sim_pause" => c.paused = boolean()?,
                "thrust_mode_diff" => {
                    c.thrust_mode_differential = match value.trim().to_ascii_lowercase().as_str() {
                        "differential" | "true" => true,
                        "normal" | "false" => false,
                        _ => return Err(invalid("expected differential/normal/true/false")),
                    }
                }
                "thrust_mode_reverse" => {
                    c.thrust_mode_reverse = match value.trim().to_ascii_lowercase().as_str() {
                        "reverse" | "true" => true,
                        "normal" | "false" => false,
                        _ => return Err(invalid("expected reverse/normal/true/false")),
                    }
                }
                "max_rudder_degs_per_sec" => c.max_rudder_degs_per_sec = nonneg(num()?)?,
                "turn_spd_map_full_speed" => c.tsm_full_speed = num()?,
                "turn_spd_map_null_speed" => c.tsm_null_speed = num()?,
                "turn_spd_map_full_rate" => c.tsm_full_rate = num()?,
                "turn_spd_map_null_rate" => c.tsm_null_rate = num()?,
                "post_des_thrust" => {
                    let w = word(key, value)?;
                    c.post_des_thrust = (w != "DESIRED_THRUST").then_some(w);
                }
                "post_des_rudder" => {
                    let w = word(key, value)?;
                    c.post_des_rudder = (w != "DESIRED_RUDDER").then_some(w);
                }
                "post_navpos_summary" => c.post_navpos_summary = boolean()?,
                "wind_conditions" | "polar_plot" | "wormhole" | "trim_tolerance"
                | "max_trim_delay" => c.unsupported.push(k.clone()),
                k if PID_ENGINE_KEYS.contains(&k) => {
                    // Handled by the embedded PID above. Without yaw keys the reference
                    // ignores them (and keeps depth control on).
                }
                k if MOOS_APP_KEYS.contains(&k) => {}
                _ => {
                    return Err(ConfigError::UnknownKey {
                        app: APP,
                        key: key.clone(),
                    })
                }
            }
        }
        Ok(c)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::control::config::tests::pairs;

    /// A kayak uSimMarineV22 block (this crate's own test values).
    pub(crate) fn kayak_sim() -> Vec<(String, String)> {
        pairs(&[
            ("AppTick", "4"),
            ("CommsTick", "4"),
            ("start_pos", "x=0, y=-10, heading=180, speed=0"),
            ("prefix", "NAV"),
            ("turn_rate", "90"),
            ("thrust_map", "0:0, 20:1, 40:2, 60:3, 80:4, 100:5"),
            ("turn_spd_loss", "0.5"),
        ])
    }

    #[test]
    fn kayak_config() {
        let c = SimConfig::from_pairs(&kayak_sim()).unwrap();
        assert_eq!(
            c.start,
            StartPose {
                x: 0.0,
                y: -10.0,
                heading: 180.0,
                speed: 0.0,
                depth: 0.0
            }
        );
        assert_eq!(c.prefix, "NAV");
        assert_eq!(c.turn_rate, 90.0);
        assert_eq!(c.turn_spd_loss, 0.5);
        assert_eq!(c.thrust_map.speed(60.0), 3.0);
        assert!(c.pid.is_none());
        assert!(c.posts_depth_extras);
    }

    #[test]
    fn other_mission_forms() {
        // s3_charlie style separate keys, m2_berta style positional trailing speed.
        let c = SimConfig::from_pairs(&pairs(&[
            ("start_x", "0"),
            ("start_y", "-10"),
            ("start_speed", "0"),
            ("start_heading", "180"),
            ("max_deceleration", "0.1"),
            ("dual_state", "true"),
        ]))
        .unwrap();
        assert_eq!(
            (c.start.y, c.start.heading, c.max_deceleration, c.dual_state),
            (-10.0, 180.0, 0.1, true)
        );
        let c = SimConfig::from_pairs(&pairs(&[
            ("start_pos", "x=180,y=0,heading=180, 0"),
            ("max_speed", "2"),
            ("post_des_thrust", "DESIRED_THRUSTX"),
            ("post_navpos_summary", "true"),
        ]))
        .unwrap();
        assert_eq!(
            (c.start.x, c.start.heading, c.max_speed),
            (180.0, 180.0, 2.0)
        );
        assert_eq!(c.post_des_thrust.as_deref(), Some("DESIRED_THRUSTX"));
        let c = SimConfig::from_pairs(&pairs(&[("start_pos", "5,10,90,2.0,3")])).unwrap();
        assert_eq!(
            c.start,
            StartPose {
                x: 5.0,
                y: 10.0,
                heading: 90.0,
                speed: 2.0,
                depth: 3.0
            }
        );
        let c = SimConfig::from_pairs(&pairs(&[("drift_vector", "90,0.5")])).unwrap();
        assert!((c.drift_x - 0.5).abs() < 1e-12 && c.drift_y.abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_key() {
        assert_eq!(
            SimConfig::from_pairs(&pairs(&[("trun_rate", "5")])),
            Err(ConfigError::UnknownKey {
                app: "uSimMarineV22",
                key: "trun_rate".into()
            })
        );
        assert!(matches!(
            SimConfig::from_pairs(&pairs(&[("start_pos", "x=1,q=2")])),
            Err(ConfigError::InvalidValue { ref key, .. }) if key == "start_pos"
        ));
        assert!(matches!(
            SimConfig::from_pairs(&pairs(&[("thrust_map", "20:2,40:1")])),
            Err(ConfigError::InvalidValue { ref key, .. }) if key == "thrust_map"
        ));
        assert!(matches!(
            SimConfig::from_pairs(&pairs(&[("turn_spd_loss", "2")])),
            Err(ConfigError::InvalidValue { ref key, .. }) if key == "turn_spd_loss"
        ));
    }

    #[test]
    fn embedded_pid() {
        let mut b = kayak_sim();
        b.extend(
            crate::control::config::tests::kayak_block()
                .into_iter()
                .filter(|(k, _)| !matches!(k.as_str(), "AppTick" | "CommsTick" | "verbose")),
        );
        let c = SimConfig::from_pairs(&b).unwrap();
        let pid = c.pid.unwrap();
        assert_eq!(pid.speed_factor, 20.0);
        assert!(!c.posts_depth_extras);
    }

    proptest::proptest! {
        #[test]
        fn never_panics(pairs in proptest::collection::vec(("[a-zA-Z_]{0,24}", "\\PC{0,24}"), 0..16)) {
            let _ = SimConfig::from_pairs(&pairs);
            let _ = SimConfig::from_legacy_pairs(&pairs);
        }

        #[test]
        fn start_pos_never_panics(spec in "[-0-9.,=a-z ]{0,40}") {
            let mut p = StartPose::default();
            let _ = p.apply_spec("start_pos", &spec);
            let _ = SimConfig::from_pairs(&[("thrust_map".to_string(), spec.clone())]);
        }
    }
}
