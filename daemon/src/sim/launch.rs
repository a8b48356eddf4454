//! Launch descriptions (`backseat sim --launch FILE.toml`): what a mission's `launch.sh`
//! does for a multi-vehicle uField mission (spec §13, §5.8), as data: the meta files, the
//! nsplug macros of every vehicle and of the shoreside, the deploy pokes (made on the
//! shoreside, which its brokers relay to the vehicles), and the simulated radio between
//! the communities (delay, jitter, loss, duplication, range; seeded).
//!
//! ```toml
//! dir = "../../shared/fixtures/missions/m2_berta"   # relative to this file; --fixtures overrides
//! vehicle_moos = "meta_vehicle.moos"
//! vehicle_bhv = ["meta_vehicle.bhv"]
//! ignore_white_list = true
//! deploy = ["DEPLOY_ALL=true", "MOOS_MANUAL_OVERRIDE_ALL=false"]
//! [macros]                      # every community
//! WARP = 10
//! [[vehicle]]
//! name = "abe"
//! macros = { START_POS = "x=0,y=0,heading=180", MOOS_PORT = 9001 }
//! [shoreside]
//! moos = "meta_shoreside.moos"
//! macros = { VNAMES = "abe:ben" }
//! [comms]
//! delay = 0.1    # seconds
//! loss = 0.05    # probability per datagram
//! range = 500    # metres, uFldNodeComms' comms_range
//! seed = 1
//! ```
//! Macro values may be strings or numbers. Paths are relative to `dir`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;

use crate::mission::VehicleSpec;

/// Errors of a launch file.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Reading it.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key, a wrong type (with line and column).
    #[error("{path}: {source}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: Box<toml::de::Error>,
    },
    /// A value that cannot work.
    #[error("{path}: `{key}`: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLaunch {
    dir: Option<PathBuf>,
    vehicle_moos: PathBuf,
    #[serde(default)]
    vehicle_bhv: Vec<PathBuf>,
    #[serde(default)]
    macros: BTreeMap<String, toml::Value>,
    #[serde(default)]
    vehicle: Vec<RawVehicle>,
    shoreside: Option<RawShore>,
    deploy: Option<Vec<String>>,
    #[serde(default)]
    ignore_white_list: bool,
    #[serde(default)]
    comms: RawComms,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    name: String,
    #[serde(default)]
    macros: BTreeMap<String, toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShore {
    moos: PathBuf,
    #[serde(default = "shoreside_name")]
    name: String,
    #[serde(default)]
    macros: BTreeMap<String, toml::Value>,
}

fn shoreside_name() -> String {
    "shoreside".into()
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawComms {
    delay: Option<f64>,
    jitter: Option<f64>,
    loss: Option<f64>,
    duplicate: Option<f64>,
    range: Option<f64>,
    seed: Option<u64>,
}

/// The shoreside of a launch.
#[derive(Debug, Clone, PartialEq)]
pub struct Shoreside {
    /// Its `.moos` file.
    pub moos: PathBuf,
    /// Its community name.
    pub name: String,
    /// Its macros (after the global ones).
    pub macros: Vec<(String, String)>,
}

/// The simulated radio between the communities.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Comms {
    /// Fixed delay per datagram.
    pub delay: Duration,
    /// Extra random delay up to this (reorders).
    pub jitter: Duration,
    /// Loss probability.
    pub loss: f64,
    /// Duplication probability.
    pub duplicate: f64,
    /// uFldNodeComms' comms_range override, metres.
    pub range: Option<f64>,
    /// Seed of the draws (`None`: the run's seed).
    pub seed: Option<u64>,
    /// Ignore pShare white lists.
    pub ignore_white_list: bool,
}

/// A launch, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Launch {
    /// The vehicles' `.moos`.
    pub vehicle_moos: PathBuf,
    /// The vehicles' behaviour files.
    pub vehicle_bhv: Vec<PathBuf>,
    /// Global macros.
    pub macros: Vec<(String, String)>,
    /// The vehicles.
    pub vehicles: Vec<VehicleSpec>,
    /// The shoreside.
    pub shoreside: Option<Shoreside>,
    /// Deploy pokes, made on the shoreside (on every vehicle without one).
    pub deploy: Option<Vec<String>>,
    /// The radio.
    pub comms: Comms,
}

fn macro_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => f.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

fn macros(m: &BTreeMap<String, toml::Value>) -> Vec<(String, String)> {
    m.iter().map(|(k, v)| (k.clone(), macro_text(v))).collect()
}

impl Launch {
    /// Read `path`; `fixtures` replaces the file's `dir`.
    pub fn load(path: &Path, fixtures: Option<&Path>) -> Result<Launch, LaunchError> {
        let text = std::fs::read_to_string(path).map_err(|source| LaunchError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Launch::parse(&text, path, fixtures)
    }

    /// Parse `text`, the contents of `path`.
    pub fn parse(text: &str, path: &Path, fixtures: Option<&Path>) -> Result<Launch, LaunchError> {
        let raw: RawLaunch = toml::from_str(text).map_err(|e| LaunchError::Toml {
            path: path.to_path_buf(),
            source: Box::new(e),
        })?;
        let invalid = |key: &str, reason: String| LaunchError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            reason,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let dir = match (fixtures, &raw.dir) {
            (Some(f), _) => f.to_path_buf(),
            (None, Some(d)) if d.is_relative() => base.join(d),
            (None, Some(d)) => d.clone(),
            (None, None) => base.to_path_buf(),
        };
        let at = |p: &Path| {
            if p.is_relative() {
                dir.join(p)
            } else {
                p.to_path_buf()
            }
        };
        if raw.vehicle.is_empty() {
            return Err(invalid("vehicle", "no [[vehicle]] given".into()));
        }
        let mut vehicles = Vec::new();
        for (i, v) in raw.vehicle.iter().enumerate() {
            if v.name.is_empty()
                || v.name
                    .contains(|c: char| !c.is_ascii_alphanumeric() && c != '_' && c != '-')
            {
                return Err(invalid(
                    &format!("vehicle[{i}].name"),
                    format!("`{}` is not a vehicle name", v.name),
                ));
            }
            if vehicles.iter().any(|x: &VehicleSpec| x.name == v.name) {
                return Err(invalid(
                    &format!("vehicle[{i}].name"),
                    format!("{} given twice", v.name),
                ));
            }
            let mut m = vec![("VNAME".to_string(), v.name.clone())];
            m.extend(macros(&v.macros));
            vehicles.push(VehicleSpec {
                name: v.name.clone(),
                macros: m,
            });
        }
        let prob = |k: &str, p: Option<f64>| -> Result<f64, LaunchError> {
            match p {
                Some(x) if !(0.0..=1.0).contains(&x) => {
                    Err(invalid(k, format!("{x} is not a probability (0..1)")))
                }
                Some(x) => Ok(x),
                None => Ok(0.0),
            }
        };
        let secs = |k: &str, p: Option<f64>| -> Result<Duration, LaunchError> {
            match p {
                Some(x) if !(x.is_finite() && x >= 0.0) => {
                    Err(invalid(k, format!("{x} is not a duration in seconds")))
                }
                Some(x) => Ok(Duration::from_secs_f64(x)),
                None => Ok(Duration::ZERO),
            }
        };
        let c = &raw.comms;
        if let Some(r) = c.range {
            if !(r.is_finite() && r > 0.0) {
                return Err(invalid(
                    "comms.range",
                    format!("{r} is not a range in metres"),
                ));
            }
        }
        let comms = Comms {
            delay: secs("comms.delay", c.delay)?,
            jitter: secs("comms.jitter", c.jitter)?,
            loss: prob("comms.loss", c.loss)?,
            duplicate: prob("comms.duplicate", c.duplicate)?,
            range: c.range,
            seed: c.seed,
            ignore_white_list: raw.ignore_white_list,
        };
        Ok(Launch {
            vehicle_moos: at(&raw.vehicle_moos),
            vehicle_bhv: raw.vehicle_bhv.iter().map(|p| at(p)).collect(),
            macros: macros(&raw.macros),
            vehicles,
            shoreside: raw.shoreside.map(|s| Shoreside {
                moos: at(&s.moos),
                macros: {
                    let mut m = vec![("VNAME".to_string(), s.name.clone())];
                    m.extend(macros(&s.macros));
                    m
                },
                name: s.name,
            }),
            deploy: raw.deploy,
            comms,
        })
    }

    /// The launch's directory of meta files (where the vehicle `.moos` is).
    pub fn dir(&self) -> Option<&Path> {
        self.vehicle_moos.parent()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
dir = "fx"
vehicle_moos = "meta_vehicle.moos"
vehicle_bhv = ["meta_vehicle.bhv"]
ignore_white_list = true
deploy = ["DEPLOY_ALL=true"]
[macros]
WARP = 10
XMODE = "SIM"
[[vehicle]]
name = "abe"
macros = { START_POS = "x=0,y=0,heading=180", MOOS_PORT = 9001 }
[[vehicle]]
name = "ben"
[shoreside]
moos = "meta_shoreside.moos"
macros = { VNAMES = "abe:ben" }
[comms]
delay = 0.5
loss = 0.05
range = 500
"#;

    #[test]
    fn parses_and_resolves_paths() {
        let l = Launch::parse(EXAMPLE, Path::new("missions/x.toml"), None).unwrap();
        assert_eq!(l.vehicle_moos, Path::new("missions/fx/meta_vehicle.moos"));
        assert_eq!(
            l.vehicle_bhv,
            [PathBuf::from("missions/fx/meta_vehicle.bhv")]
        );
        assert!(l.macros.contains(&("WARP".into(), "10".into())));
        assert_eq!(l.vehicles[0].name, "abe");
        assert!(l.vehicles[0]
            .macros
            .contains(&("MOOS_PORT".into(), "9001".into())));
        assert_eq!(l.vehicles[1].macros, [("VNAME".into(), "ben".into())]);
        let s = l.shoreside.clone().unwrap();
        assert_eq!(s.name, "shoreside");
        assert_eq!(s.moos, Path::new("missions/fx/meta_shoreside.moos"));
        assert_eq!(l.comms.delay, Duration::from_millis(500));
        assert_eq!(l.comms.range, Some(500.0));
        assert!(l.comms.ignore_white_list);
        let f =
            Launch::parse(EXAMPLE, Path::new("missions/x.toml"), Some(Path::new("/f"))).unwrap();
        assert_eq!(f.vehicle_moos, Path::new("/f/meta_vehicle.moos"));
    }

    #[test]
    fn errors_name_the_key() {
        let e = Launch::parse(
            &EXAMPLE.replace("loss = 0.05", "loss = 5"),
            Path::new("l.toml"),
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("comms.loss"), "{e}");
        let e = Launch::parse(
            &EXAMPLE.replace("name = \"ben\"", "name = \"abe\""),
            Path::new("l.toml"),
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("given twice"), "{e}");
        let e = Launch::parse("vehicle_moos = 1", Path::new("l.toml"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("l.toml"), "{e}");
        let e = Launch::parse(&format!("{EXAMPLE}\nbogus = 1"), Path::new("l.toml"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus"), "{e}");
    }
}
