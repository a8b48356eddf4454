//! The helm's own configuration: the `ProcessConfig = pHelmIvP` block turned into a
//! typed [`HelmConfig`] (spec §4.1).
//!
//! Parameter names are case-insensitive. Lines arrive in MOOS delivery order (reversed
//! file order, quirk §14.1), which is why the decision domain is the reverse of the
//! `domain =` lines; [`HelmConfig::from_process_config`] does the reversal itself.
//! Unknown parameters do not fail parsing: they are recorded in
//! [`HelmConfig::warnings`] and make the helm MALCONFIG (§4.2), as in the reference.

use crate::ivp::{DimSpec, Domain};
use crate::mission::ProcessConfig;

/// Parameters handled by the AppCasting base (accepted, ignored).
const APPCAST_PARAMS: &[&str] = &[
    "apptick",
    "commstick",
    "maxapptick",
    "term_report_interval",
    "max_appcast_events",
    "app_logging",
    "deprecated_ok",
];

/// Typed pHelmIvP configuration (§4.1).
#[derive(Debug, Clone, PartialEq)]
pub struct HelmConfig {
    /// Ownship (community) name.
    pub ownship: String,
    /// `.bhv` files, as written.
    pub behavior_files: Vec<String>,
    /// Decision domain, in helm order.
    pub domain: Domain,
    /// Domain variables declared `optional`.
    pub optional_vars: Vec<String>,
    /// `start_engaged` and synonyms: initial `has_control`.
    pub start_engaged: bool,
    /// `allow_park`.
    pub allow_park: bool,
    /// `park_on_allstop`.
    pub park_on_allstop: bool,
    /// `other_override_var`.
    pub other_override_var: Option<String>,
    /// `ok_skew` seconds (`None` = `any`, no skew checks).
    pub ok_skew: Option<f64>,
    /// `goals_mandatory`.
    pub goals_mandatory: bool,
    /// `nav_grace` seconds.
    pub nav_grace: f64,
    /// `helm_alias`.
    pub helm_alias: Option<String>,
    /// `helm_prefix` for normal `DESIRED_*` posts.
    pub helm_prefix: String,
    /// `hold_on_apps`.
    pub hold_on_apps: Vec<String>,
    /// `contact_max_age` seconds.
    pub contact_max_age: f64,
    /// `standby` seconds: a standby helm takes over once the primary's `IVPHELM_STATE`
    /// heartbeat is older than this (§4.3, §4.9).
    pub standby: Option<f64>,
    /// `node_skew` entries (`vname,secs`), recorded as the reference does (unused in
    /// decisions).
    pub node_skews: Vec<(String, f64)>,
    /// The helm's MOOS application name (`pHelmIvP`, or an Antler alias such as
    /// `pHelmIvP_Standby`): `IVPHELM_STATE` mail from another source is another helm's
    /// heartbeat. Not a configuration line: [`HelmConfig::from_process_config`] takes the
    /// block's name.
    pub app_name: String,
    /// Config warnings (each makes the helm MALCONFIG).
    pub warnings: Vec<String>,
}

impl Default for HelmConfig {
    fn default() -> Self {
        HelmConfig {
            ownship: String::new(),
            behavior_files: Vec::new(),
            domain: Domain::new(),
            optional_vars: Vec::new(),
            start_engaged: false,
            allow_park: true,
            park_on_allstop: false,
            other_override_var: None,
            ok_skew: Some(60.0),
            goals_mandatory: false,
            nav_grace: 5.0,
            helm_alias: None,
            helm_prefix: String::new(),
            hold_on_apps: Vec::new(),
            contact_max_age: 45.0,
            standby: None,
            node_skews: Vec::new(),
            app_name: "pHelmIvP".to_string(),
            warnings: Vec::new(),
        }
    }
}

fn truthy(v: &str) -> Option<bool> {
    match v.to_ascii_lowercase().as_str() {
        "true" | "yes" | "1" | "on" => Some(true),
        "false" | "no" | "0" | "off" => Some(false),
        _ => None,
    }
}

impl HelmConfig {
    /// Builds the configuration from `(param, value)` lines **in delivery order**
    /// (reversed file order). Blanks are removed as the MOOS reader does.
    pub fn from_params(ownship: &str, params: &[(String, String)]) -> HelmConfig {
        let mut c = HelmConfig {
            ownship: ownship.to_string(),
            ..HelmConfig::default()
        };
        for (k, v) in params {
            let key: String = k.chars().filter(|c| !c.is_whitespace()).collect();
            let val: String = v.chars().filter(|c| !c.is_whitespace()).collect();
            c.apply(&key.to_ascii_lowercase(), &val);
        }
        c
    }

    /// Builds the configuration from a parsed `.moos` block (file order), reversing it
    /// into delivery order.
    pub fn from_process_config(ownship: &str, pc: &ProcessConfig) -> HelmConfig {
        let params: Vec<(String, String)> = pc
            .params_as_delivered()
            .map(|p| (p.key.clone(), p.value.clone()))
            .collect();
        let mut c = HelmConfig::from_params(ownship, &params);
        // The process reads the block of its own name (a standby helm runs under an
        // alias such as `pHelmIvP_Standby`): its own posts come back from that source.
        if !pc.name.is_empty() {
            c.app_name.clone_from(&pc.name);
        }
        c
    }

    fn warn(&mut self, msg: String) {
        self.warnings.push(msg);
    }

    fn apply(&mut self, key: &str, val: &str) {
        let bool_param =
            |c: &mut HelmConfig, slot: fn(&mut HelmConfig) -> &mut bool| match truthy(val) {
                Some(b) => *slot(c) = b,
                None => c.warn(format!("{key}: expected true/false, got `{val}`")),
            };
        match key {
            "behaviors" | "behavior" => {
                if self.behavior_files.iter().any(|f| f == val) {
                    self.warn(format!("behaviors: duplicate file `{val}`"));
                } else {
                    self.behavior_files.push(val.to_string());
                }
            }
            "domain" => match val.parse::<DimSpec>() {
                Ok(spec) => {
                    let name = spec.dim.name().to_string();
                    if let Err(e) = self.domain.push(spec.dim) {
                        self.warn(format!("domain: {e}"));
                    } else if spec.optional {
                        self.optional_vars.push(name);
                    }
                }
                Err(e) => self.warn(format!("domain: {e}")),
            },
            "start_engaged" | "start_in_drive" | "start_indrive" | "active_start" => {
                bool_param(self, |c| &mut c.start_engaged)
            }
            "allow_park" => bool_param(self, |c| &mut c.allow_park),
            "park_on_allstop" => bool_param(self, |c| &mut c.park_on_allstop),
            "goals_mandatory" => bool_param(self, |c| &mut c.goals_mandatory),
            "seed_random" => {
                // Accepted for compatibility; the helm is deterministic.
                if truthy(val).is_none() {
                    self.warn(format!("{key}: expected true/false, got `{val}`"));
                }
            }
            "other_override_var" => {
                if val.is_empty() {
                    self.warn("other_override_var: empty".into());
                } else {
                    self.other_override_var = Some(val.to_string());
                }
            }
            "ok_skew" => {
                if val.eq_ignore_ascii_case("any") {
                    self.ok_skew = None;
                } else {
                    match val.parse::<f64>() {
                        Ok(s) if s > 0.0 => self.ok_skew = Some(s),
                        _ => self.warn(format!("ok_skew: bad value `{val}`")),
                    }
                }
            }
            "nav_grace" => match val.parse::<f64>() {
                Ok(s) if s >= 0.0 => self.nav_grace = s,
                _ => self.warn(format!("nav_grace: bad value `{val}`")),
            },
            "contact_max_age" => match val.parse::<f64>() {
                Ok(s) if (10.0..=1800.0).contains(&s) => self.contact_max_age = s,
                _ => self.warn(format!("contact_max_age: bad value `{val}`")),
            },
            "helm_alias" => self.helm_alias = Some(val.to_string()),
            "helm_prefix" => self.helm_prefix = val.to_string(),
            "hold_on_app" | "hold_on_apps" => self
                .hold_on_apps
                .extend(val.split(',').filter(|s| !s.is_empty()).map(str::to_string)),
            "standby" => match val.parse::<f64>() {
                Ok(s) if s > 0.0 => self.standby = Some(s),
                _ => self.warn(format!("standby: bad value `{val}` (seconds > 0)")),
            },
            "node_skew" => {
                let parsed = val
                    .split_once(',')
                    .and_then(|(n, s)| Some((n, s.parse::<f64>().ok()?)))
                    .filter(|(n, s)| !n.is_empty() && s.is_finite());
                match parsed {
                    Some((n, s)) if !self.node_skews.iter().any(|(m, _)| m == n) => {
                        self.node_skews.push((n.to_string(), s))
                    }
                    _ => self.warn(format!("node_skew: bad value `{val}` (vname,secs)")),
                }
            }
            "verbose"
            | "pmgen"
            | "ivp_behavior_dir"
            | "ivp_behavior_dirs"
            | "bhv_dir_not_found_ok"
            | "bhv_dirs_not_found_ok" => {}
            k if APPCAST_PARAMS.contains(&k) => {}
            _ => self.warn(format!("unhandled parameter `{key}={val}`")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::parse_moos;

    proptest::proptest! {
        #[test]
        fn config_lines_never_panic(lines in proptest::collection::vec(("[a-zA-Z_ ]{0,20}", "\\PC{0,30}"), 0..10)) {
            let params: Vec<(String, String)> = lines;
            let c = HelmConfig::from_params("x", &params);
            let _ = c.warnings.len();
        }
    }

    #[test]
    fn domain_is_reversed_and_unknown_params_warn() {
        let text = "ProcessConfig = pHelmIvP\n{\n  AppTick = 4\n  behaviors = a.bhv\n  \
                    domain = course:0:359:360\n  domain = speed:0:4:41\n  domain = depth:0:100:101:optional\n  \
                    bogus = 1\n}\n";
        let m = parse_moos(text, "t.moos").unwrap();
        let pc = m.block("pHelmIvP").unwrap();
        let c = HelmConfig::from_process_config("alpha", pc);
        let names: Vec<&str> = c.domain.dims().iter().map(|d| d.name()).collect();
        assert_eq!(names, ["depth", "speed", "course"]);
        assert_eq!(c.optional_vars, ["depth"]);
        assert_eq!(c.behavior_files, ["a.bhv"]);
        assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
        assert!(!c.start_engaged);
    }
}
