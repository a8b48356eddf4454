//! `[vehicle]`, `[mission]` and `[helm]` of the vehicle config: the vehicle's name, type,
//! length and datum (LatOrigin/LongOrigin, spec §5.9), its mission (a `.moos` with its
//! `.bhv` files, nsplug macros, or the bundled mission), and overrides of the mission's
//! pHelmIvP block (its tick and its decision domain, spec §4.1).
//!
//! ```toml
//! [vehicle]
//! name = "abe"          # community and NODE_REPORT name (default: the mission's Community)
//! type = "kayak"        # NODE_REPORT type (default: pNodeReporter's platform_type)
//! length = 4.0          # metres
//! lat_origin = 43.8253  # the datum (default: the mission's LatOrigin/LongOrigin)
//! lon_origin = -70.3304
//!
//! [mission]
//! moos = "alpha.moos"   # relative to this file; absent = the bundled mission
//! bhv = []              # behaviour files to use instead of the pHelmIvP block's
//! macros = { VNAME = "abe" }
//!
//! [helm]
//! tick_hz = 4.0         # pHelmIvP's AppTick
//! domain = ["course:0:359:360", "speed:0:4:21"]
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::ConfigError;
use crate::mission::MissionSource;

/// `[vehicle]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    /// Name.
    pub name: Option<String>,
    /// Type.
    #[serde(rename = "type")]
    pub kind: Option<String>,
    /// Length, m.
    pub length: Option<f64>,
    /// Datum latitude.
    pub lat_origin: Option<f64>,
    /// Datum longitude.
    pub lon_origin: Option<f64>,
}

/// Validated `[vehicle]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VehicleConfig {
    /// Name (else the mission's Community).
    pub name: Option<String>,
    /// Type (else pNodeReporter's).
    pub kind: Option<String>,
    /// Length, m.
    pub length: Option<f64>,
    /// The datum (else the mission's).
    pub datum: Option<(f64, f64)>,
}

fn word(key: &str, s: &str) -> Result<String, ConfigError> {
    if s.is_empty() || s.contains(|c: char| c.is_whitespace() || c == ',' || c == '=') {
        return Err(ConfigError::invalid(
            key,
            format!("{s:?}"),
            "must be one word (no spaces, commas or `=`)",
        ));
    }
    Ok(s.to_string())
}

impl RawVehicle {
    /// Validate.
    pub fn validate(self) -> Result<VehicleConfig, ConfigError> {
        let name = self.name.map(|n| word("vehicle.name", &n)).transpose()?;
        let kind = self.kind.map(|n| word("vehicle.type", &n)).transpose()?;
        if let Some(l) = self.length {
            if !(l.is_finite() && l > 0.0) {
                return Err(ConfigError::invalid(
                    "vehicle.length",
                    l,
                    "must be > 0 metres",
                ));
            }
        }
        let datum = match (self.lat_origin, self.lon_origin) {
            (None, None) => None,
            (Some(lat), Some(lon)) => {
                if !(lat.is_finite() && (-80.0..=84.0).contains(&lat)) {
                    return Err(ConfigError::invalid(
                        "vehicle.lat_origin",
                        lat,
                        "must be a latitude the UTM projection covers (-80…84)",
                    ));
                }
                if !(lon.is_finite() && (-180.0..=180.0).contains(&lon)) {
                    return Err(ConfigError::invalid(
                        "vehicle.lon_origin",
                        lon,
                        "must be a longitude (-180…180)",
                    ));
                }
                Some((lat, lon))
            }
            (Some(_), None) => {
                return Err(ConfigError::invalid(
                    "vehicle.lon_origin",
                    "(missing)",
                    "lat_origin is given, so lon_origin must be too",
                ))
            }
            (None, Some(_)) => {
                return Err(ConfigError::invalid(
                    "vehicle.lat_origin",
                    "(missing)",
                    "lon_origin is given, so lat_origin must be too",
                ))
            }
        };
        Ok(VehicleConfig {
            name,
            kind,
            length: self.length,
            datum,
        })
    }
}

/// `[mission]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMission {
    /// The `.moos` file.
    pub moos: Option<PathBuf>,
    /// Behaviour files instead of the pHelmIvP block's `behaviors`.
    #[serde(default)]
    pub bhv: Vec<PathBuf>,
    /// nsplug macros.
    #[serde(default)]
    pub macros: BTreeMap<String, toml::Value>,
}

/// Validated `[mission]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionConfig {
    /// Where the mission comes from.
    pub source: MissionSource,
    /// Behaviour files (absolute or relative to the config file's directory).
    pub bhv: Vec<PathBuf>,
    /// nsplug macros.
    pub macros: Vec<(String, String)>,
}

fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl RawMission {
    /// Validate (files are checked when the mission is loaded, which names them).
    pub fn validate(self, base: &Path) -> Result<MissionConfig, ConfigError> {
        let source = match self.moos {
            Some(p) => {
                if p.extension().is_none_or(|e| e != "moos") {
                    return Err(ConfigError::invalid(
                        "mission.moos",
                        p.display(),
                        "expected a .moos file",
                    ));
                }
                MissionSource::File(resolve(base, &p))
            }
            None => MissionSource::Bundled,
        };
        let mut macros = Vec::new();
        for (k, v) in self.macros {
            let text = match v {
                toml::Value::String(s) => s,
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                other => {
                    return Err(ConfigError::invalid(
                        &format!("mission.macros.{k}"),
                        other,
                        "must be a string, number or boolean",
                    ))
                }
            };
            macros.push((k, text));
        }
        Ok(MissionConfig {
            source,
            bhv: self.bhv.iter().map(|p| resolve(base, p)).collect(),
            macros,
        })
    }
}

/// `[helm]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHelm {
    /// pHelmIvP's AppTick, Hz.
    pub tick_hz: Option<f64>,
    /// Decision domain lines (`course:0:359:360`), replacing the block's `domain`s.
    #[serde(default)]
    pub domain: Vec<String>,
}

/// Validated `[helm]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HelmOverrides {
    /// pHelmIvP's AppTick, Hz.
    pub tick_hz: Option<f64>,
    /// Domain lines.
    pub domain: Vec<String>,
}

impl RawHelm {
    /// Validate.
    pub fn validate(self) -> Result<HelmOverrides, ConfigError> {
        if let Some(t) = self.tick_hz {
            if !(t.is_finite() && t > 0.0 && t <= 100.0) {
                return Err(ConfigError::invalid(
                    "helm.tick_hz",
                    t,
                    "must be in (0, 100] Hz",
                ));
            }
        }
        for (i, d) in self.domain.iter().enumerate() {
            let parts: Vec<&str> = d.split(':').collect();
            let ok = parts.len() >= 4
                && !parts[0].trim().is_empty()
                && parts[1..4].iter().all(|p| p.trim().parse::<f64>().is_ok());
            if !ok {
                return Err(ConfigError::invalid(
                    &format!("helm.domain[{i}]"),
                    format!("{d:?}"),
                    "expected NAME:LOW:HIGH:POINTS[:optional]",
                ));
            }
        }
        Ok(HelmOverrides {
            tick_hz: self.tick_hz,
            domain: self.domain,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::RawConfig;
    use super::*;

    #[test]
    fn sections_parse_and_validate() {
        let c = RawConfig::from_toml(
            "[vehicle]\nname = \"abe\"\ntype = \"kayak\"\nlength = 4\nlat_origin = 43.8\nlon_origin = -70.3\n\
             [mission]\nmoos = \"m/alpha.moos\"\nbhv = [\"x.bhv\"]\nmacros = { VNAME = \"abe\", WARP = 10 }\n\
             [helm]\ntick_hz = 4\ndomain = [\"course:0:359:360\", \"speed:0:4:21\"]\n",
        )
        .unwrap()
        .validate_in(Path::new("/etc/backseat"))
        .unwrap();
        assert_eq!(c.vehicle.name.as_deref(), Some("abe"));
        assert_eq!(c.vehicle.datum, Some((43.8, -70.3)));
        assert_eq!(
            c.mission.source,
            MissionSource::File("/etc/backseat/m/alpha.moos".into())
        );
        assert_eq!(c.mission.bhv, [PathBuf::from("/etc/backseat/x.bhv")]);
        assert!(c.mission.macros.contains(&("WARP".into(), "10".into())));
        assert_eq!(c.helm.domain.len(), 2);
    }

    #[test]
    fn bad_values_name_their_key() {
        for (toml, key) in [
            ("[vehicle]\nname = \"a b\"\n", "vehicle.name"),
            ("[vehicle]\nlength = -1\n", "vehicle.length"),
            (
                "[vehicle]\nlat_origin = 95\nlon_origin = 0\n",
                "vehicle.lat_origin",
            ),
            ("[vehicle]\nlat_origin = 40\n", "vehicle.lon_origin"),
            ("[mission]\nmoos = \"x.bhv\"\n", "mission.moos"),
            ("[mission]\nmacros = { A = [1] }\n", "mission.macros.A"),
            ("[helm]\ntick_hz = 0\n", "helm.tick_hz"),
            ("[helm]\ndomain = [\"course:0:x:360\"]\n", "helm.domain[0]"),
        ] {
            let e = RawConfig::from_toml(toml).unwrap().validate().unwrap_err();
            assert_eq!(e.key(), Some(key), "{toml}: {e}");
        }
        assert!(RawConfig::from_toml("[vehicle]\ncolour = 1\n").is_err());
    }
}
