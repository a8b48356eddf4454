//! Configuration of the marine PID, built from the `ProcessConfig = pMarinePIDV22` block's
//! (key, value) pairs (spec §11.1; reference `PIDEngine::handle*Settings`,
//! `MarinePID::OnStartUp`). Keys are case-insensitive. Unlike the reference, which only
//! warns, an unknown key, an unusable value or a missing mandatory gain is an error naming
//! the key. The generic MOOS application keys (`AppTick`, `CommsTick`, ...) are accepted
//! and ignored here.

use std::f64::consts::PI;

/// Errors building a controller or simulator configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The key is not a parameter of this application.
    #[error("{app}: unknown parameter `{key}`")]
    UnknownKey {
        /// The application (`pMarinePIDV22`, `uSimMarineV22`).
        app: &'static str,
        /// The key as written.
        key: String,
    },
    /// The value cannot be used for this key.
    #[error("{app}: parameter `{key}` has invalid value `{value}`: {reason}")]
    InvalidValue {
        /// The application.
        app: &'static str,
        /// The key as written.
        key: String,
        /// The value as written.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A mandatory key is absent.
    #[error("{app}: missing mandatory parameter `{key}`")]
    Missing {
        /// The application.
        app: &'static str,
        /// The missing key (lower case).
        key: &'static str,
    },
}

/// Keys every MOOS application accepts in its ProcessConfig block (handled by the MOOS and
/// AppCasting base classes, not by the application).
pub const MOOS_APP_KEYS: &[&str] = &[
    "apptick",
    "commstick",
    "maxapptick",
    "iteratemode",
    "app_logging",
    "term_reporting",
    "max_appcast_events",
    "max_appcast_run_warnings",
    "deprecated_ok",
    "comms_policy",
    "debug",
];

/// Gains of one PID loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Derivative gain.
    pub kd: f64,
    /// Integral gain (≤ 0 disables the integral).
    pub ki: f64,
    /// Bound on the integral term's magnitude.
    pub integral_limit: f64,
}

/// The validated pMarinePIDV22 configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct MarinePidConfig {
    /// Heading loop (`yaw_pid_*`).
    pub yaw: PidGains,
    /// `maxrudder` (degrees).
    pub max_rudder: f64,
    /// Speed loop (`speed_pid_*`).
    pub speed: PidGains,
    /// `maxthrust` (percent).
    pub max_thrust: f64,
    /// `speed_factor`: non-zero ⇒ open loop `thrust = desired_speed · factor`.
    pub speed_factor: f64,
    /// `depth_control` (default true).
    pub depth_control: bool,
    /// Depth → pitch loop (`z_to_pitch_pid_*`); used only with depth control.
    pub z_to_pitch: PidGains,
    /// `maxpitch`, converted to radians (configured in degrees, default 15°).
    pub max_pitch_rad: f64,
    /// Pitch → elevator loop (`pitch_pid_*`).
    pub pitch: PidGains,
    /// `maxelevator` (degrees, default 13).
    pub max_elevator: f64,
    /// `tardy_helm_threshold` (s, default 2).
    pub tardy_helm_threshold: f64,
    /// `tardy_nav_threshold` (s, default 2).
    pub tardy_nav_threshold: f64,
    /// `simulation`: skip the staleness checks.
    pub simulation: bool,
    /// `sim_instability`: rudder bias limit in percent (0..100).
    pub sim_instability: f64,
    /// `ignore_nav_yaw`: do not take heading from `NAV_YAW`.
    pub ignore_nav_yaw: bool,
    /// `verbose` / `pid_verbose`.
    pub verbose: bool,
    /// `enable_thrust_cap`: subscribe to `PID_THRUST_CAP` (the cap is still not applied to
    /// the posted value, quirk 24).
    pub enable_thrust_cap: bool,
    /// `output_suffix` appended (upper-cased) to `DESIRED_RUDDER/THRUST/ELEVATOR`.
    pub output_suffix: String,
    /// `heading_debug`, `speed_debug`, `depth_debug`.
    pub debug: (bool, bool, bool),
}

impl Default for MarinePidConfig {
    fn default() -> Self {
        MarinePidConfig {
            yaw: PidGains::default(),
            max_rudder: 100.0,
            speed: PidGains::default(),
            max_thrust: 100.0,
            speed_factor: 0.0,
            depth_control: true,
            z_to_pitch: PidGains::default(),
            max_pitch_rad: 15.0 * PI / 180.0,
            pitch: PidGains::default(),
            max_elevator: 13.0,
            tardy_helm_threshold: 2.0,
            tardy_nav_threshold: 2.0,
            simulation: false,
            sim_instability: 0.0,
            ignore_nav_yaw: false,
            verbose: true,
            enable_thrust_cap: false,
            output_suffix: String::new(),
            debug: (false, false, false),
        }
    }
}

/// The PID-engine keys (shared with uSimMarineV22's embedded PID).
pub const PID_ENGINE_KEYS: &[&str] = &[
    "speed_factor",
    "simulation",
    "sim_instability",
    "tardy_helm_threshold",
    "tardy_nav_threshold",
    "yaw_pid_kp",
    "yaw_pid_kd",
    "yaw_pid_ki",
    "yaw_pid_integral_limit",
    "yaw_pid_ki_limit",
    "maxrudder",
    "heading_debug",
    "speed_pid_kp",
    "speed_pid_kd",
    "speed_pid_ki",
    "speed_pid_integral_limit",
    "maxthrust",
    "speed_debug",
    "depth_control",
    "z_to_pitch_pid_kp",
    "z_to_pitch_pid_kd",
    "z_to_pitch_pid_ki",
    "z_to_pitch_pid_integral_limit",
    "maxpitch",
    "depth_debug",
    "pitch_pid_kp",
    "pitch_pid_kd",
    "pitch_pid_ki",
    "pitch_pid_integral_limit",
    "maxelevator",
];

const APP: &str = "pMarinePIDV22";

pub(crate) fn parse_f64(app: &'static str, key: &str, value: &str) -> Result<f64, ConfigError> {
    let v = value.trim();
    let ok = !v.is_empty()
        && v.chars().any(|c| c.is_ascii_digit())
        && v.chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'));
    match v.parse::<f64>() {
        Ok(n) if ok && n.is_finite() => Ok(n),
        _ => Err(ConfigError::InvalidValue {
            app,
            key: key.to_string(),
            value: value.to_string(),
            reason: "not a number".into(),
        }),
    }
}

pub(crate) fn parse_bool(app: &'static str, key: &str, value: &str) -> Result<bool, ConfigError> {
    match value.trim().to_ascii_lowercase().as_str() {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(ConfigError::InvalidValue {
            app,
            key: key.to_string(),
            value: value.to_string(),
            reason: "expected true or false".into(),
        }),
    }
}

impl MarinePidConfig {
    /// Build from a pMarinePIDV22 ProcessConfig block's (key, value) pairs.
    pub fn from_pairs(pairs: &[(String, String)]) -> Result<Self, ConfigError> {
        Self::build(APP, pairs, true)
    }

    /// Build from the PID-engine subset of another application's block (uSimMarineV22's
    /// embedded PID): keys outside [`PID_ENGINE_KEYS`] are ignored.
    pub fn from_engine_pairs(
        app: &'static str,
        pairs: &[(String, String)],
    ) -> Result<Self, ConfigError> {
        let sub: Vec<(String, String)> = pairs
            .iter()
            .filter(|(k, _)| PID_ENGINE_KEYS.contains(&k.trim().to_ascii_lowercase().as_str()))
            .cloned()
            .collect();
        Self::build(app, &sub, false)
    }

    fn build(
        app: &'static str,
        pairs: &[(String, String)],
        app_keys: bool,
    ) -> Result<Self, ConfigError> {
        let mut c = MarinePidConfig::default();
        let mut found: Vec<&'static str> = Vec::new();
        let mut max_pitch_deg = None;
        for (key, value) in pairs {
            let k = key.trim().to_ascii_lowercase();
            let num = || parse_f64(app, key, value);
            let boolean = || parse_bool(app, key, value);
            let invalid = |reason: &str| ConfigError::InvalidValue {
                app,
                key: key.clone(),
                value: value.clone(),
                reason: reason.into(),
            };
            match k.as_str() {
                "yaw_pid_kp" => {
                    c.yaw.kp = num()?;
                    found.push("yaw_pid_kp");
                }
                "yaw_pid_kd" => {
                    c.yaw.kd = num()?;
                    found.push("yaw_pid_kd");
                }
                "yaw_pid_ki" => {
                    c.yaw.ki = num()?;
                    found.push("yaw_pid_ki");
                }
                "yaw_pid_integral_limit" | "yaw_pid_ki_limit" => {
                    c.yaw.integral_limit = num()?;
                    found.push("yaw_pid_integral_limit");
                }
                "maxrudder" => {
                    c.max_rudder = num()?;
                    found.push("maxrudder");
                }
                "speed_pid_kp" => {
                    c.speed.kp = num()?;
                    found.push("speed_pid_kp");
                }
                "speed_pid_kd" => {
                    c.speed.kd = num()?;
                    found.push("speed_pid_kd");
                }
                "speed_pid_ki" => {
                    c.speed.ki = num()?;
                    found.push("speed_pid_ki");
                }
                "speed_pid_integral_limit" => {
                    c.speed.integral_limit = num()?;
                    found.push("speed_pid_integral_limit");
                }
                "maxthrust" => {
                    c.max_thrust = num()?;
                    found.push("maxthrust");
                }
                "speed_factor" => {
                    let v = num()?;
                    if v < 0.0 {
                        return Err(invalid("must be >= 0"));
                    }
                    c.speed_factor = v;
                }
                "depth_control" => c.depth_control = boolean()?,
                "z_to_pitch_pid_kp" => {
                    c.z_to_pitch.kp = num()?;
                    found.push("z_to_pitch_pid_kp");
                }
                "z_to_pitch_pid_kd" => {
                    c.z_to_pitch.kd = num()?;
                    found.push("z_to_pitch_pid_kd");
                }
                "z_to_pitch_pid_ki" => {
                    c.z_to_pitch.ki = num()?;
                    found.push("z_to_pitch_pid_ki");
                }
                "z_to_pitch_pid_integral_limit" => {
                    c.z_to_pitch.integral_limit = num()?;
                    found.push("z_to_pitch_pid_integral_limit");
                }
                "maxpitch" => {
                    max_pitch_deg = Some(num()?);
                    found.push("maxpitch");
                }
                "pitch_pid_kp" => {
                    c.pitch.kp = num()?;
                    found.push("pitch_pid_kp");
                }
                "pitch_pid_kd" => {
                    c.pitch.kd = num()?;
                    found.push("pitch_pid_kd");
                }
                "pitch_pid_ki" => {
                    c.pitch.ki = num()?;
                    found.push("pitch_pid_ki");
                }
                "pitch_pid_integral_limit" => {
                    c.pitch.integral_limit = num()?;
                    found.push("pitch_pid_integral_limit");
                }
                "maxelevator" => {
                    c.max_elevator = num()?;
                    found.push("maxelevator");
                }
                "tardy_helm_threshold" => c.tardy_helm_threshold = num()?.max(0.0),
                "tardy_nav_threshold" => c.tardy_nav_threshold = num()?.max(0.0),
                "simulation" => c.simulation = boolean()?,
                "sim_instability" => c.sim_instability = num()?.clamp(0.0, 100.0),
                "heading_debug" => c.debug.0 = boolean()?,
                "speed_debug" => c.debug.1 = boolean()?,
                "depth_debug" => c.debug.2 = boolean()?,
                "ignore_nav_yaw" if app_keys => c.ignore_nav_yaw = boolean()?,
                "verbose" | "pid_verbose" if app_keys => c.verbose = boolean()?,
                "active_start" if app_keys => {
                    boolean()?;
                }
                "enable_thrust_cap" if app_keys => c.enable_thrust_cap = boolean()?,
                "output_suffix" if app_keys => {
                    let v = value.trim();
                    if v.is_empty() || v.contains(char::is_whitespace) {
                        return Err(invalid("must be a non-empty word"));
                    }
                    c.output_suffix = v.to_ascii_uppercase();
                }
                k if app_keys && MOOS_APP_KEYS.contains(&k) => {}
                _ => {
                    return Err(ConfigError::UnknownKey {
                        app,
                        key: key.clone(),
                    })
                }
            }
        }
        let mut required: Vec<&'static str> = vec![
            "yaw_pid_kp",
            "yaw_pid_kd",
            "yaw_pid_ki",
            "yaw_pid_integral_limit",
            "maxrudder",
            "speed_pid_kp",
            "speed_pid_kd",
            "speed_pid_ki",
            "speed_pid_integral_limit",
            "maxthrust",
        ];
        if c.depth_control {
            required.extend([
                "z_to_pitch_pid_kp",
                "z_to_pitch_pid_kd",
                "z_to_pitch_pid_ki",
                "z_to_pitch_pid_integral_limit",
                "maxpitch",
                "pitch_pid_kp",
                "pitch_pid_kd",
                "pitch_pid_ki",
                "pitch_pid_integral_limit",
                "maxelevator",
            ]);
        }
        if let Some(key) = required.into_iter().find(|r| !found.contains(r)) {
            return Err(ConfigError::Missing { app, key });
        }
        if let Some(d) = max_pitch_deg {
            c.max_pitch_rad = d * PI / 180.0;
        }
        Ok(c)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn pairs(s: &[(&str, &str)]) -> Vec<(String, String)> {
        s.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    /// A surface-craft pMarinePIDV22 block (this crate's own test gains).
    pub(crate) fn kayak_block() -> Vec<(String, String)> {
        pairs(&[
            ("AppTick", "10"),
            ("CommsTick", "10"),
            ("verbose", "true"),
            ("depth_control", "false"),
            ("yaw_pid_kp", "0.8"),
            ("yaw_pid_kd", "0.2"),
            ("yaw_pid_ki", "0.25"),
            ("yaw_pid_integral_limit", "0.05"),
            ("speed_pid_kp", "1.0"),
            ("speed_pid_kd", "0.0"),
            ("speed_pid_ki", "0.0"),
            ("speed_pid_integral_limit", "0.07"),
            ("maxrudder", "100"),
            ("maxthrust", "100"),
            ("speed_factor", "20"),
        ])
    }

    #[test]
    fn mission_block_parses() {
        let c = MarinePidConfig::from_pairs(&kayak_block()).unwrap();
        assert_eq!(c.yaw.kp, 0.8);
        assert_eq!(c.yaw.integral_limit, 0.05);
        assert_eq!(c.speed_factor, 20.0);
        assert!(!c.depth_control);
        assert_eq!(c.max_rudder, 100.0);
    }

    #[test]
    fn errors_name_the_key() {
        let mut b = kayak_block();
        b.push(("YAW_PID_KX".into(), "1".into()));
        assert_eq!(
            MarinePidConfig::from_pairs(&b),
            Err(ConfigError::UnknownKey {
                app: "pMarinePIDV22",
                key: "YAW_PID_KX".into()
            })
        );
        let mut b = kayak_block();
        b[4].1 = "fast".into();
        assert!(matches!(
            MarinePidConfig::from_pairs(&b),
            Err(ConfigError::InvalidValue { ref key, .. }) if key == "yaw_pid_kp"
        ));
        let b: Vec<_> = kayak_block()
            .into_iter()
            .filter(|(k, _)| k != "maxthrust")
            .collect();
        assert_eq!(
            MarinePidConfig::from_pairs(&b),
            Err(ConfigError::Missing {
                app: "pMarinePIDV22",
                key: "maxthrust"
            })
        );
        // Depth control (the default) makes the depth gains mandatory.
        let b: Vec<_> = kayak_block()
            .into_iter()
            .filter(|(k, _)| k != "depth_control")
            .collect();
        assert_eq!(
            MarinePidConfig::from_pairs(&b),
            Err(ConfigError::Missing {
                app: "pMarinePIDV22",
                key: "z_to_pitch_pid_kp"
            })
        );
    }

    #[test]
    fn maxpitch_in_degrees() {
        let mut b = kayak_block();
        b.retain(|(k, _)| k != "depth_control");
        for k in [
            "z_to_pitch_pid_kp",
            "z_to_pitch_pid_kd",
            "z_to_pitch_pid_ki",
            "z_to_pitch_pid_integral_limit",
        ] {
            b.push((k.into(), "0.1".into()));
        }
        for k in [
            "pitch_pid_kp",
            "pitch_pid_kd",
            "pitch_pid_ki",
            "pitch_pid_integral_limit",
        ] {
            b.push((k.into(), "0.2".into()));
        }
        b.push(("maxpitch".into(), "30".into()));
        b.push(("maxelevator".into(), "13".into()));
        let c = MarinePidConfig::from_pairs(&b).unwrap();
        assert!((c.max_pitch_rad - PI / 6.0).abs() < 1e-12);
        assert!(c.depth_control);
    }

    proptest::proptest! {
        #[test]
        fn never_panics(pairs in proptest::collection::vec(("[a-zA-Z_]{0,30}", "\\PC{0,20}"), 0..20)) {
            let _ = MarinePidConfig::from_pairs(&pairs);
            let _ = MarinePidConfig::from_engine_pairs("x", &pairs);
        }

        #[test]
        fn never_panics_on_known_keys(vals in proptest::collection::vec("\\PC{0,12}", PID_ENGINE_KEYS.len())) {
            let pairs: Vec<(String, String)> =
                PID_ENGINE_KEYS.iter().zip(vals).map(|(k, v)| (k.to_string(), v)).collect();
            let _ = MarinePidConfig::from_pairs(&pairs);
        }
    }
}
