//! `[platform]`, `[[driver]]`, `[mixer]`, `[controller]` and `[sim]` of the vehicle
//! config: what the vehicle side is (platforms spec §1e), the safety core's thresholds
//! (§1c), the drivers and their links, the thrust mixer, and overrides of the mission's
//! pMarinePIDV22 and uSimMarineV22 blocks.
//!
//! ```toml
//! [platform]
//! type = "sim"                  # sim | moos | drivers
//! nav_stale_after = 2.0         # s: older nav is no nav (all-stop, FS_ERROR)
//! command_stale_after = 2.0     # s: older DESIRED_* are no command (stop)
//! require_helm = true
//! helm_running_timeout = 10.0
//! frontseat_connected_timeout = 10.0
//! status_period = 5.0           # s between BACKSEAT_STATUS posts
//! control_rate_hz = 10.0        # setpoints re-issued this often
//! takeover_on_deploy = false    # DEPLOY=true asks drivers to take control (GUIDED+arm)
//! release_on_stop = false       # leaving COMMAND asks drivers to hand back (HOLD)
//!
//! [[driver]]                    # platform type "drivers": any number
//! name = "gps"
//! kind = "nmea"
//! link = "serial:/dev/ttyUSB0:4800"
//! # ... keys of the driver kind
//!
//! [mixer]
//! kind = "differential"         # differential | vectored
//! mode = "normal"               # normal | aggressive | rotate
//! max_rudder = 100.0
//! [[mixer.thruster]]
//! reverse = false
//! deadband = 0.02
//!
//! [controller]                  # pMarinePIDV22 parameters, over the mission's block
//! yaw_pid_kp = 1.2
//!
//! [sim]                         # uSimMarineV22 parameters (platform sim)
//! start_pos = "x=0,y=-20,heading=180"
//! ```

use std::time::Duration;

use serde::Deserialize;

use super::ConfigError;
use crate::platform::mixer::{DifferentialMode, MixerConfig, MixerKind, ThrusterStage};
use crate::platform::safety::SafetyConfig;

/// What the vehicle side is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlatformKind {
    /// The simulated vehicle (the mission's uSimMarineV22 model), in real time.
    Sim,
    /// Other MOOS programs on the bus (NAV_* from them, DESIRED_* to them).
    Moos,
    /// The configured `[[driver]]`s.
    Drivers,
}

impl PlatformKind {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            PlatformKind::Sim => "sim",
            PlatformKind::Moos => "moos",
            PlatformKind::Drivers => "drivers",
        }
    }
}

/// `[platform]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPlatform {
    /// `sim`, `moos` or `drivers`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Seconds.
    pub nav_stale_after: f64,
    /// Seconds.
    pub command_stale_after: f64,
    /// Command only while a helm drives.
    pub require_helm: bool,
    /// Seconds.
    pub helm_running_timeout: f64,
    /// Seconds.
    pub frontseat_connected_timeout: f64,
    /// Seconds.
    pub status_period: f64,
    /// Hz.
    pub control_rate_hz: f64,
    /// Ask drivers to take control on deploy.
    pub takeover_on_deploy: bool,
    /// Ask drivers to hand back control when leaving COMMAND.
    pub release_on_stop: bool,
}

impl Default for RawPlatform {
    fn default() -> Self {
        RawPlatform {
            kind: "sim".into(),
            nav_stale_after: 2.0,
            command_stale_after: 2.0,
            require_helm: true,
            helm_running_timeout: 10.0,
            frontseat_connected_timeout: 10.0,
            status_period: 5.0,
            control_rate_hz: 10.0,
            takeover_on_deploy: false,
            release_on_stop: false,
        }
    }
}

/// One `[[driver]]`: its name and kind, and its whole table for the kind's own config.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverSpec {
    /// Position in the `[[driver]]` list (readings are tagged with it).
    pub index: usize,
    /// Configured name (health variables are named after it).
    pub name: String,
    /// Driver kind (`nmea`, `dronecan`, `mavlink`, ...).
    pub kind: String,
    /// Whether its position, heading, speed, depth and attitude are navigation
    /// (`navigation = false` leaves them out, e.g. an autopilot's estimate on a boat whose
    /// GPS is to be the only source; default true).
    pub navigation: bool,
    /// The table without `name`, `kind` and `navigation`.
    pub table: toml::Table,
}

impl DriverSpec {
    /// The dotted key of one of this driver's keys, for errors (`driver[1].link`).
    pub fn key(&self, k: &str) -> String {
        format!("driver[{}].{k}", self.index)
    }
}

/// Validated platform settings.
#[derive(Debug, Clone)]
pub struct PlatformConfig {
    /// What the vehicle side is.
    pub kind: PlatformKind,
    /// Older nav is no nav.
    pub nav_stale_after: Duration,
    /// Older commands are no command.
    pub command_stale_after: Duration,
    /// The safety core's settings.
    pub safety: SafetyConfig,
    /// Between status posts.
    pub status_period: Duration,
    /// Setpoint refresh rate, Hz.
    pub control_rate_hz: f64,
    /// Ask drivers to take control on deploy.
    pub takeover_on_deploy: bool,
    /// Ask drivers to hand back control when leaving COMMAND.
    pub release_on_stop: bool,
    /// The drivers (platform `drivers`).
    pub drivers: Vec<DriverSpec>,
    /// The mixer.
    pub mixer: MixerConfig,
    /// pMarinePIDV22 parameter overrides, as MOOS pairs.
    pub controller: Vec<(String, String)>,
    /// uSimMarineV22 parameter overrides, as MOOS pairs.
    pub sim: Vec<(String, String)>,
}

/// `[mixer]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawMixer {
    /// `differential` or `vectored`.
    pub kind: String,
    /// `normal`, `aggressive` or `rotate` (differential).
    pub mode: String,
    /// Degrees of DESIRED_RUDDER for a full turn.
    pub max_rudder: f64,
    /// Percent of DESIRED_THRUST for full thrust.
    pub max_thrust: f64,
    /// Reverse fraction (aggressive, rotate).
    pub reverse_factor: f64,
    /// Turn-in-place threshold, percent (rotate).
    pub rotate_below: f64,
    /// Turn-in-place thrust, percent (rotate).
    pub rotate_thrust: f64,
    /// Per-thruster stages.
    pub thruster: Vec<RawThruster>,
}

impl Default for RawMixer {
    fn default() -> Self {
        let d = MixerConfig::default();
        RawMixer {
            kind: "vectored".into(),
            mode: "normal".into(),
            max_rudder: d.max_rudder,
            max_thrust: d.max_thrust,
            reverse_factor: d.reverse_factor,
            rotate_below: d.rotate_below,
            rotate_thrust: d.rotate_thrust,
            thruster: Vec::new(),
        }
    }
}

/// `[[mixer.thruster]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawThruster {
    /// Invert.
    pub reverse: bool,
    /// Deadband (normalised).
    pub deadband: f64,
    /// Lowest command.
    pub min: f64,
    /// Highest command.
    pub max: f64,
    /// Largest change per second.
    pub slew_per_s: f64,
}

impl Default for RawThruster {
    fn default() -> Self {
        let d = ThrusterStage::default();
        RawThruster {
            reverse: d.reverse,
            deadband: d.deadband,
            min: d.min,
            max: d.max,
            slew_per_s: d.slew_per_s,
        }
    }
}

fn secs(key: &str, v: f64) -> Result<Duration, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(Duration::try_from_secs_f64(v).unwrap_or(Duration::MAX))
    } else {
        Err(ConfigError::invalid(key, v, "must be > 0 seconds"))
    }
}

/// A TOML table of MOOS parameters as `(key, value)` pairs (numbers and booleans written
/// as MOOS would read them).
pub fn moos_pairs(section: &str, t: &toml::Table) -> Result<Vec<(String, String)>, ConfigError> {
    t.iter()
        .map(|(k, v)| {
            let s = match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                other => {
                    return Err(ConfigError::invalid(
                        &format!("{section}.{k}"),
                        other,
                        "must be a string, number or boolean",
                    ))
                }
            };
            Ok((k.clone(), s))
        })
        .collect()
}

impl RawMixer {
    /// Validate.
    pub fn validate(self) -> Result<MixerConfig, ConfigError> {
        let kind = match (self.kind.as_str(), self.mode.as_str()) {
            ("vectored", _) => MixerKind::Vectored,
            ("differential", "normal") => MixerKind::Differential(DifferentialMode::Normal),
            ("differential", "aggressive") => MixerKind::Differential(DifferentialMode::Aggressive),
            ("differential", "rotate") => MixerKind::Differential(DifferentialMode::Rotate),
            ("differential", m) => {
                return Err(ConfigError::invalid(
                    "mixer.mode",
                    m,
                    "expected normal, aggressive or rotate",
                ))
            }
            (k, _) => {
                return Err(ConfigError::invalid(
                    "mixer.kind",
                    k,
                    "expected differential or vectored",
                ))
            }
        };
        for (k, v) in [
            ("mixer.max_rudder", self.max_rudder),
            ("mixer.max_thrust", self.max_thrust),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::invalid(k, v, "must be > 0"));
            }
        }
        for (k, v) in [
            ("mixer.reverse_factor", self.reverse_factor),
            ("mixer.rotate_below", self.rotate_below / 100.0),
            ("mixer.rotate_thrust", self.rotate_thrust / 100.0),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(ConfigError::invalid(k, v, "out of range (0…1, or 0…100 %)"));
            }
        }
        let mut thrusters = Vec::new();
        for (i, t) in self.thruster.into_iter().enumerate() {
            let key = |k: &str| format!("mixer.thruster[{i}].{k}");
            if !(t.deadband.is_finite() && (0.0..1.0).contains(&t.deadband)) {
                return Err(ConfigError::invalid(
                    &key("deadband"),
                    t.deadband,
                    "must be in 0…1",
                ));
            }
            if !(t.min.is_finite()
                && t.max.is_finite()
                && -1.0 <= t.min
                && t.min <= t.max
                && t.max <= 1.0)
            {
                return Err(ConfigError::invalid(
                    &key("min"),
                    format!("{}…{}", t.min, t.max),
                    "need -1 <= min <= max <= 1",
                ));
            }
            if !(t.slew_per_s.is_finite() && t.slew_per_s >= 0.0) {
                return Err(ConfigError::invalid(
                    &key("slew_per_s"),
                    t.slew_per_s,
                    "must be >= 0",
                ));
            }
            thrusters.push(ThrusterStage {
                reverse: t.reverse,
                deadband: t.deadband,
                min: t.min,
                max: t.max,
                slew_per_s: t.slew_per_s,
            });
        }
        Ok(MixerConfig {
            kind,
            max_rudder: self.max_rudder,
            max_thrust: self.max_thrust,
            reverse_factor: self.reverse_factor,
            rotate_below: self.rotate_below,
            rotate_thrust: self.rotate_thrust,
            thrusters,
        })
    }
}

fn driver_spec(index: usize, mut table: toml::Table) -> Result<DriverSpec, ConfigError> {
    let key = |k: &str| format!("driver[{index}].{k}");
    let take = |table: &mut toml::Table, k: &str| -> Result<String, ConfigError> {
        match table.remove(k) {
            Some(toml::Value::String(s)) if !s.is_empty() => Ok(s),
            Some(other) => Err(ConfigError::invalid(
                &key(k),
                other,
                "must be a non-empty string",
            )),
            None => Err(ConfigError::invalid(
                &key(k),
                "(missing)",
                "every [[driver]] needs one",
            )),
        }
    };
    let name = take(&mut table, "name")?;
    if name.contains(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-')) {
        return Err(ConfigError::invalid(
            &key("name"),
            format!("{name:?}"),
            "use letters, digits, `_` and `-` (it names the driver's health variables)",
        ));
    }
    let kind = take(&mut table, "kind")?;
    let navigation = match table.remove("navigation") {
        None => true,
        Some(toml::Value::Boolean(b)) => b,
        Some(other) => {
            return Err(ConfigError::invalid(
                &key("navigation"),
                other,
                "must be true or false",
            ))
        }
    };
    Ok(DriverSpec {
        index,
        name,
        kind,
        navigation,
        table,
    })
}

/// Validate the platform sections together.
pub fn validate(
    p: RawPlatform,
    drivers: Vec<toml::Table>,
    mixer: RawMixer,
    controller: &toml::Table,
    sim: &toml::Table,
) -> Result<PlatformConfig, ConfigError> {
    let kind = match p.kind.as_str() {
        "sim" => PlatformKind::Sim,
        "moos" => PlatformKind::Moos,
        "drivers" => PlatformKind::Drivers,
        other => {
            return Err(ConfigError::invalid(
                "platform.type",
                other,
                "expected sim, moos or drivers",
            ))
        }
    };
    let rate = p.control_rate_hz;
    if !(rate.is_finite() && (1.0..=400.0).contains(&rate)) {
        return Err(ConfigError::invalid(
            "platform.control_rate_hz",
            rate,
            "must be 1…400 Hz",
        ));
    }
    let mut specs = Vec::new();
    for (i, t) in drivers.into_iter().enumerate() {
        let s = driver_spec(i, t)?;
        if specs.iter().any(|o: &DriverSpec| o.name == s.name) {
            return Err(ConfigError::invalid(
                &s.key("name"),
                &s.name,
                "another driver has this name",
            ));
        }
        specs.push(s);
    }
    match kind {
        PlatformKind::Drivers if specs.is_empty() => {
            return Err(ConfigError::invalid(
                "platform.type",
                "drivers",
                "no [[driver]] is configured",
            ))
        }
        PlatformKind::Sim | PlatformKind::Moos if !specs.is_empty() => {
            return Err(ConfigError::invalid(
                "platform.type",
                kind.as_str(),
                "[[driver]] entries are only used with type = \"drivers\"",
            ))
        }
        _ => {}
    }
    Ok(PlatformConfig {
        kind,
        nav_stale_after: secs("platform.nav_stale_after", p.nav_stale_after)?,
        command_stale_after: secs("platform.command_stale_after", p.command_stale_after)?,
        safety: SafetyConfig {
            require_helm: p.require_helm,
            helm_running_timeout: secs("platform.helm_running_timeout", p.helm_running_timeout)?,
            frontseat_connected_timeout: secs(
                "platform.frontseat_connected_timeout",
                p.frontseat_connected_timeout,
            )?,
        },
        status_period: secs("platform.status_period", p.status_period)?,
        control_rate_hz: rate,
        takeover_on_deploy: p.takeover_on_deploy,
        release_on_stop: p.release_on_stop,
        drivers: specs,
        mixer: mixer.validate()?,
        controller: moos_pairs("controller", controller)?,
        sim: moos_pairs("sim", sim)?,
    })
}

#[cfg(test)]
mod tests {
    use super::super::RawConfig;
    use super::*;

    #[test]
    fn drivers_and_mixer() {
        let c = RawConfig::from_toml(
            "[platform]\ntype = \"drivers\"\nnav_stale_after = 1.5\n\
             [[driver]]\nname = \"gps\"\nkind = \"nmea\"\nlink = \"serial:/dev/ttyUSB0:4800\"\n\
             [[driver]]\nname = \"escs\"\nkind = \"dronecan\"\nrate_hz = 50\nnavigation = false\n\
             [mixer]\nkind = \"differential\"\nmode = \"aggressive\"\n[[mixer.thruster]]\nreverse = true\n\
             [controller]\nyaw_pid_kp = 1.2\nactive_start = true\n",
        )
        .unwrap()
        .validate()
        .unwrap();
        let p = &c.platform;
        assert_eq!(p.kind, PlatformKind::Drivers);
        assert_eq!(p.nav_stale_after, Duration::from_millis(1500));
        assert_eq!(p.drivers[1].name, "escs");
        assert_eq!(p.drivers[1].kind, "dronecan");
        assert_eq!(
            p.drivers[1]
                .table
                .get("rate_hz")
                .and_then(|v| v.as_integer()),
            Some(50)
        );
        assert!(!p.drivers[0].table.contains_key("name"));
        assert!(p.drivers[0].navigation);
        assert!(!p.drivers[1].navigation);
        assert!(!p.drivers[1].table.contains_key("navigation"));
        assert_eq!(
            p.mixer.kind,
            MixerKind::Differential(DifferentialMode::Aggressive)
        );
        assert!(p.mixer.thrusters[0].reverse);
        assert!(p.controller.contains(&("yaw_pid_kp".into(), "1.2".into())));
        assert!(p
            .controller
            .contains(&("active_start".into(), "true".into())));
    }

    #[test]
    fn bad_values_name_their_key() {
        for (toml, key) in [
            ("[platform]\ntype = \"boat\"\n", "platform.type"),
            ("[platform]\ntype = \"drivers\"\n", "platform.type"),
            ("[platform]\nnav_stale_after = 0\n", "platform.nav_stale_after"),
            ("[platform]\ncontrol_rate_hz = 1000\n", "platform.control_rate_hz"),
            ("[platform]\ntype = \"drivers\"\n[[driver]]\nkind = \"nmea\"\n", "driver[0].name"),
            ("[platform]\ntype = \"drivers\"\n[[driver]]\nname = \"g\"\n", "driver[0].kind"),
            ("[platform]\ntype = \"drivers\"\n[[driver]]\nname = \"g\"\nkind = \"nmea\"\nnavigation = \"no\"\n", "driver[0].navigation"),
            ("[platform]\ntype = \"drivers\"\n[[driver]]\nname = \"a b\"\nkind = \"x\"\n", "driver[0].name"),
            (
                "[platform]\ntype = \"drivers\"\n[[driver]]\nname = \"g\"\nkind = \"x\"\n[[driver]]\nname = \"g\"\nkind = \"y\"\n",
                "driver[1].name",
            ),
            ("[[driver]]\nname = \"g\"\nkind = \"x\"\n", "platform.type"),
            ("[mixer]\nkind = \"tank\"\n", "mixer.kind"),
            ("[mixer]\nkind = \"differential\"\nmode = \"fast\"\n", "mixer.mode"),
            ("[[mixer.thruster]]\nmin = 0.5\nmax = 0.2\n", "mixer.thruster[0].min"),
            ("[controller]\nx = [1]\n", "controller.x"),
        ] {
            let e = RawConfig::from_toml(toml).unwrap().validate().unwrap_err();
            assert_eq!(e.key(), Some(key), "{toml}: {e}");
        }
    }
}
