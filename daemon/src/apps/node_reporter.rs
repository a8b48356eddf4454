//! pNodeReporter as a pure state machine (spec §9.6): it collects the ownship's nav and
//! helm state from mail and, once per app tick, produces the `NODE_REPORT_LOCAL` string
//! in the reference format (`NAME=..,X=..,Y=..,SPD=..,HDG=..,DEP=..,LAT=..,LON=..,
//! TYPE=..,COLOR=..,GROUP=..,MODE=..,ALLSTOP=..,INDEX=..,TIME=..,LENGTH=..`, printed
//! by [`backseat_helm::geometry::NodeReport::spec`]).
//!
//! * The report is made once `NAV_X`/`NAV_Y` (or `NAV_LAT`/`NAV_LONG`) have been received;
//!   missing x/y or lat/lon are cross-filled with the mission's geodesy when known.
//! * `MODE` is the helm state from `IVPHELM_STATE` (`PARK`, `DRIVE`, ...); in DRIVE it is
//!   the mode summary of `IVPHELM_SUMMARY` (`modes=MODE@ACTIVE:LOITERING`) when the helm
//!   reports one. `ALLSTOP` comes from `IVPHELM_ALLSTOP`. Without any helm mail the mode
//!   is `NOHELM`.
//! * `alt_nav_prefix` (e.g. `NAV_GT`) adds a second report of that nav, named
//!   `<name><alt_nav_name>` (default suffix `_GT`) with group `alt_nav_group`.
//!
//! Not built: platform reports (`PLATFORM_REPORT`), blackout intervals, rider variables,
//! AIS input and the JSON output form.

use backseat_helm::geometry::NodeReport;

use std::time::Duration;

use super::{mail_value, post, App, AppIo};
use crate::bus::{Client, Value};
use crate::clock::Timestamp;
use crate::control::MailValue;
use crate::geodesy::Geodesy;

/// Errors building the reporter configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeReporterError {
    /// A numeric parameter did not parse.
    #[error("pNodeReporter: parameter `{key}` has invalid value `{value}`")]
    InvalidValue {
        /// Key as written.
        key: String,
        /// Value as written.
        value: String,
    },
}

/// Configuration (the `ProcessConfig = pNodeReporter` block).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeReporterConfig {
    /// Vehicle name (the community).
    pub name: String,
    /// `platform_type` (default `kayak`; lower-cased as the reference does).
    pub platform_type: String,
    /// `platform_color`.
    pub platform_color: String,
    /// `platform_length`, metres.
    pub platform_length: Option<f64>,
    /// `platform_beam`, metres.
    pub platform_beam: Option<f64>,
    /// `platform_group` / `group`.
    pub group: String,
    /// `alt_nav_prefix` (e.g. `NAV_GT`): second report from that nav.
    pub alt_nav_prefix: Option<String>,
    /// `alt_nav_name` (a leading `_` appends to the name; default `_GT`).
    pub alt_nav_name: String,
    /// `alt_nav_group`.
    pub alt_nav_group: String,
    /// `coord_policy_global`: omit X/Y.
    pub coord_policy_global: bool,
    /// Output variable (`node_report_output`, default `NODE_REPORT_LOCAL`).
    pub output_var: String,
    /// Keys accepted but not simulated (for a warning).
    pub ignored: Vec<String>,
}

impl NodeReporterConfig {
    /// Defaults for vehicle `name`.
    pub fn new(name: &str) -> Self {
        NodeReporterConfig {
            name: name.to_string(),
            platform_type: "kayak".into(),
            platform_color: String::new(),
            platform_length: None,
            platform_beam: None,
            group: String::new(),
            alt_nav_prefix: None,
            alt_nav_name: "_GT".into(),
            alt_nav_group: String::new(),
            coord_policy_global: false,
            output_var: "NODE_REPORT_LOCAL".into(),
            ignored: Vec::new(),
        }
    }

    /// Build from the block's (key, value) pairs in file order.
    pub fn from_pairs(name: &str, pairs: &[(String, String)]) -> Result<Self, NodeReporterError> {
        let mut c = NodeReporterConfig::new(name);
        for (k, v) in pairs {
            let key = k.trim().to_ascii_lowercase();
            let val = v.trim();
            let num = || {
                val.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .ok_or_else(|| NodeReporterError::InvalidValue {
                        key: k.clone(),
                        value: v.clone(),
                    })
            };
            match key.as_str() {
                "platform_type" | "vessel_type" => c.platform_type = val.to_ascii_lowercase(),
                "platform_color" => c.platform_color = val.to_string(),
                "platform_length" => c.platform_length = Some(num()?),
                "platform_beam" => c.platform_beam = Some(num()?),
                "platform_group" | "group" => c.group = val.to_string(),
                "alt_nav_prefix" => {
                    let p = val.trim_end_matches('_').to_string();
                    c.alt_nav_prefix = (!p.is_empty()).then_some(p);
                }
                "alt_nav_name" => c.alt_nav_name = val.to_string(),
                "alt_nav_group" => c.alt_nav_group = val.to_string(),
                "coord_policy_global" => c.coord_policy_global = val.eq_ignore_ascii_case("true"),
                "node_report_output" => c.output_var = val.to_string(),
                "apptick" | "commstick" | "maxapptick" | "app_logging" => {}
                _ => c.ignored.push(k.clone()),
            }
        }
        Ok(c)
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
struct NavSet {
    x: Option<f64>,
    y: Option<f64>,
    lat: Option<f64>,
    lon: Option<f64>,
    spd: Option<f64>,
    hdg: Option<f64>,
    dep: Option<f64>,
    yaw: Option<f64>,
}

impl NavSet {
    fn set(&mut self, suffix: &str, v: f64) -> bool {
        let slot = match suffix {
            "X" => &mut self.x,
            "Y" => &mut self.y,
            "LAT" => &mut self.lat,
            "LONG" => &mut self.lon,
            "SPEED" => &mut self.spd,
            "HEADING" => &mut self.hdg,
            "DEPTH" => &mut self.dep,
            "YAW" => &mut self.yaw,
            _ => return false,
        };
        *slot = Some(v);
        true
    }

    fn has_position(&self) -> bool {
        (self.x.is_some() && self.y.is_some()) || (self.lat.is_some() && self.lon.is_some())
    }
}

/// The reporter.
#[derive(Debug, Clone)]
pub struct NodeReporter {
    cfg: NodeReporterConfig,
    geodesy: Option<Geodesy>,
    nav: NavSet,
    alt: NavSet,
    helm_state: Option<String>,
    helm_modes: Option<String>,
    allstop: String,
    index: i64,
}

const NAV_SUFFIXES: [&str; 8] = ["X", "Y", "LAT", "LONG", "SPEED", "HEADING", "DEPTH", "YAW"];

impl NodeReporter {
    /// A reporter; `geodesy` cross-fills x/y ↔ lat/lon.
    pub fn new(cfg: NodeReporterConfig, geodesy: Option<Geodesy>) -> Self {
        NodeReporter {
            cfg,
            geodesy,
            nav: NavSet::default(),
            alt: NavSet::default(),
            helm_state: None,
            helm_modes: None,
            allstop: String::new(),
            index: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &NodeReporterConfig {
        &self.cfg
    }

    /// Variables to subscribe to.
    pub fn subscriptions(&self) -> Vec<String> {
        let mut v: Vec<String> = NAV_SUFFIXES.iter().map(|s| format!("NAV_{s}")).collect();
        if let Some(p) = &self.cfg.alt_nav_prefix {
            v.extend(NAV_SUFFIXES.iter().map(|s| format!("{p}_{s}")));
        }
        v.extend(
            ["IVPHELM_STATE", "IVPHELM_SUMMARY", "IVPHELM_ALLSTOP"]
                .iter()
                .map(|s| s.to_string()),
        );
        v
    }

    /// Handle one message; returns whether it was used.
    pub fn on_mail(&mut self, name: &str, value: MailValue<'_>) -> bool {
        match value {
            MailValue::Num(v) => {
                if let Some(p) = &self.cfg.alt_nav_prefix {
                    if let Some(s) = name
                        .strip_prefix(p.as_str())
                        .and_then(|s| s.strip_prefix('_'))
                    {
                        return self.alt.set(s, v);
                    }
                }
                match name.strip_prefix("NAV_") {
                    Some(s) => self.nav.set(s, v),
                    None => false,
                }
            }
            MailValue::Str(s) => match name {
                "IVPHELM_STATE" => {
                    self.helm_state = Some(s.trim_end_matches('+').to_string());
                    true
                }
                "IVPHELM_ALLSTOP" => {
                    self.allstop = s.to_string();
                    true
                }
                "IVPHELM_SUMMARY" => {
                    for field in s.split(',') {
                        if let Some(m) = field.strip_prefix("modes=") {
                            self.helm_modes = (m != "none" && !m.is_empty()).then(|| m.into());
                        }
                    }
                    true
                }
                _ => false,
            },
        }
    }

    fn mode(&self) -> String {
        match self.helm_state.as_deref() {
            None => "NOHELM".into(),
            Some("DRIVE") => self.helm_modes.clone().unwrap_or_else(|| "DRIVE".into()),
            Some(s) => s.to_string(),
        }
    }

    fn record(&self, nav: &NavSet, name: String, group: &str, now: f64) -> Option<NodeReport> {
        if !nav.has_position() {
            return None;
        }
        let (mut x, mut y, mut lat, mut lon) = (nav.x, nav.y, nav.lat, nav.lon);
        if let Some(g) = &self.geodesy {
            match (x, y, lat, lon) {
                (Some(xx), Some(yy), None, _) | (Some(xx), Some(yy), _, None) => {
                    let (la, lo) = g.local_to_latlon(xx, yy);
                    lat = Some(la);
                    lon = Some(lo);
                }
                (None, _, Some(la), Some(lo)) | (_, None, Some(la), Some(lo)) => {
                    let (xx, yy) = g.latlon_to_local(la, lo);
                    x = Some(xx);
                    y = Some(yy);
                }
                _ => {}
            }
        }
        Some(NodeReport {
            name,
            x,
            y,
            spd: Some(nav.spd.unwrap_or(0.0)),
            hdg: Some(nav.hdg.unwrap_or(0.0)),
            dep: Some(nav.dep.unwrap_or(0.0)),
            lat,
            lon,
            vtype: self.cfg.platform_type.clone(),
            color: self.cfg.platform_color.clone(),
            group: group.to_string(),
            mode: self.mode(),
            allstop: self.allstop.clone(),
            index: Some(self.index),
            yaw: nav.yaw,
            time: Some(now),
            length: self.cfg.platform_length,
            beam: self.cfg.platform_beam,
            ..Default::default()
        })
    }

    /// One iteration at `now` (MOOS seconds): the reports to post, as
    /// `(variable, report string)` (empty until a position is known).
    pub fn iterate(&mut self, now: f64) -> Vec<(String, String)> {
        let mut out = Vec::new();
        let global = self.cfg.coord_policy_global;
        if let Some(r) = self.record(&self.nav, self.cfg.name.clone(), &self.cfg.group, now) {
            out.push((self.cfg.output_var.clone(), r.spec(global)));
        }
        if self.cfg.alt_nav_prefix.is_some() {
            let n = &self.cfg.alt_nav_name;
            let name = if n.starts_with('_') {
                format!("{}{n}", self.cfg.name)
            } else {
                n.clone()
            };
            if let Some(r) = self.record(&self.alt, name, &self.cfg.alt_nav_group, now) {
                out.push((self.cfg.output_var.clone(), r.spec(global)));
            }
        }
        if !out.is_empty() {
            self.index += 1;
        }
        out
    }
}

/// The node reporter app.
pub struct NodeReporterApp {
    io: AppIo,
    core: NodeReporter,
}

impl NodeReporterApp {
    /// A reporter app over `core`.
    pub fn new(name: &str, client: Client, core: NodeReporter, period: Duration) -> Self {
        NodeReporterApp {
            io: AppIo::new(name, client, period, core.subscriptions()),
            core,
        }
    }
}

impl App for NodeReporterApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        for m in self.io.drain() {
            if let Some(v) = mail_value(&m.value) {
                self.core.on_mail(&m.name, v);
            }
        }
        for (var, report) in self.core.iterate(now.as_secs_f64()) {
            post(&self.io.client, &var, Value::String(report), "", now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn config_and_mail_never_panic(k in "\\PC{0,20}", v in "\\PC{0,30}", s in "\\PC{0,60}") {
            let _ = NodeReporterConfig::from_pairs("a", &[(k.clone(), v)]);
            let mut r = NodeReporter::new(NodeReporterConfig::new("a"), None);
            r.on_mail("IVPHELM_SUMMARY", MailValue::Str(&s));
            r.on_mail(&k, MailValue::Str(&s));
            r.on_mail(&k, MailValue::Num(1.0));
            let _ = r.iterate(1.0);
        }
    }

    fn pairs(p: &[(&str, &str)]) -> Vec<(String, String)> {
        p.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn reports_in_reference_format() {
        let cfg = NodeReporterConfig::from_pairs(
            "alpha",
            &pairs(&[
                ("platform_type", "KAYAK"),
                ("platform_color", "yellow"),
                ("platform_length", "4"),
                ("AppTick", "2"),
                ("blackout_interval", "0"),
            ]),
        )
        .unwrap();
        assert_eq!(cfg.ignored, vec!["blackout_interval".to_string()]);
        let g = Geodesy::new(43.8253, -70.3304).unwrap();
        let mut r = NodeReporter::new(cfg, Some(g));
        assert!(r.iterate(10.0).is_empty(), "no position yet");
        r.on_mail("NAV_X", MailValue::Num(51.714));
        r.on_mail("NAV_Y", MailValue::Num(-35.5));
        r.on_mail("NAV_SPEED", MailValue::Num(2.0));
        r.on_mail("NAV_HEADING", MailValue::Num(118.8));
        r.on_mail("IVPHELM_STATE", MailValue::Str("DRIVE"));
        r.on_mail(
            "IVPHELM_SUMMARY",
            MailValue::Str("iter=3,utc_time=1.00,modes=MODE@ACTIVE:LOITERING,x=1"),
        );
        r.on_mail("IVPHELM_ALLSTOP", MailValue::Str("clear"));
        let out = r.iterate(1252348077.59);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].0, "NODE_REPORT_LOCAL");
        let s = &out[0].1;
        assert!(
            s.starts_with("NAME=alpha,X=51.71,Y=-35.5,SPD=2,HDG=118.8,DEP=0,LAT=43.82"),
            "{s}"
        );
        assert!(
            s.ends_with(
                "TYPE=kayak,COLOR=yellow,MODE=MODE@ACTIVE:LOITERING,ALLSTOP=clear,INDEX=0,TIME=1252348077.59,LENGTH=4"
            ),
            "{s}"
        );
        let back = NodeReport::parse(s).unwrap();
        assert_eq!(back.name, "alpha");
        assert!((back.lat.unwrap() - 43.8253).abs() < 0.001);
        let out = r.iterate(1.0);
        assert!(out[0].1.contains("INDEX=1"));
    }

    #[test]
    fn alt_nav_report_and_modes() {
        let cfg = NodeReporterConfig::from_pairs(
            "charlie",
            &pairs(&[("alt_nav_prefix", "NAV_GT"), ("alt_nav_group", "gnd_truth")]),
        )
        .unwrap();
        let mut r = NodeReporter::new(cfg, None);
        assert!(r.subscriptions().contains(&"NAV_GT_X".to_string()));
        for (n, v) in [
            ("NAV_X", 1.0),
            ("NAV_Y", 2.0),
            ("NAV_GT_X", 3.0),
            ("NAV_GT_Y", 4.0),
        ] {
            assert!(r.on_mail(n, MailValue::Num(v)));
        }
        assert!(!r.on_mail("FOO", MailValue::Num(1.0)));
        let out = r.iterate(5.0);
        assert_eq!(out.len(), 2);
        assert!(out[0].1.contains("MODE=NOHELM"));
        assert!(
            out[1].1.starts_with("NAME=charlie_GT,X=3,Y=4"),
            "{}",
            out[1].1
        );
        assert!(out[1].1.contains("GROUP=gnd_truth"));
        r.on_mail("IVPHELM_STATE", MailValue::Str("PARK"));
        assert!(r.iterate(6.0)[0].1.contains("MODE=PARK"));
        r.on_mail("IVPHELM_STATE", MailValue::Str("DRIVE"));
        assert!(r.iterate(7.0)[0].1.contains("MODE=DRIVE"));
        assert!(NodeReporterConfig::from_pairs("a", &pairs(&[("platform_length", "x")])).is_err());
    }
}
