//! Contact-manager alerts: the `alert = ...` configuration lines and `BCM_ALERT_REQUEST`
//! mail they share, and the flags an alert posts (spec §10.2, §10.5; MOOS-IvP
//! `CMAlert`, `ContactMgrV20::handleConfigAlert`).
//!
//! An alert request is a list of comma-separated, quote-aware `key=value` components:
//! `id`, `on_flag`/`onflag` (`VAR=VALUE`, one flag per component; the value may hold
//! `=` and `#`), `off_flag`/`offflag` (the value split on `#` into several flags), the
//! legacy `var=` + `val=`/`pattern=` pair, `alert_range`, `cpa_range` and per-alert
//! filters. Requests with the same id merge into one alert. The flag values expand the
//! contact's macros when posted ([`expand_alert_macros`]).

use super::filter::ExFilterSet;
use crate::behaviors::parse_num;
use crate::geometry::fmt_num;
use crate::logic::{strip_quotes, Value};

/// One `VAR=VALUE` flag of an alert, as given.
#[derive(Debug, Clone, PartialEq)]
pub struct AlertFlag {
    /// Variable (may contain macros).
    pub var: String,
    /// Value text (may contain macros).
    pub value: String,
}

impl AlertFlag {
    /// Splits `VAR=VALUE` at the first `=`; `None` without a variable or value.
    pub fn parse(text: &str) -> Option<AlertFlag> {
        let (var, value) = text.split_once('=')?;
        let (var, value) = (var.trim(), value.trim());
        if var.is_empty() || value.is_empty() {
            return None;
        }
        Some(AlertFlag {
            var: var.to_string(),
            value: strip_quotes(value).to_string(),
        })
    }
}

/// One alert (an id of the alert matrix).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Alert {
    /// The alert id.
    pub id: String,
    /// Alert range (m), if ever set.
    pub range: Option<f64>,
    /// CPA range (m).
    pub cpa_range: f64,
    /// On-flags, in order, with the raw strings they came from.
    pub on_flags: Vec<(String, AlertFlag)>,
    /// Off-flags.
    pub off_flags: Vec<AlertFlag>,
    /// The alert's own filters.
    pub filter: ExFilterSet,
    /// Who asked for it (`<src>[:<aux>]`, empty for configuration).
    pub source: String,
}

impl Alert {
    /// Valid: a range was set and there is at least one flag.
    pub fn valid(&self) -> bool {
        self.range.is_some() && !(self.on_flags.is_empty() && self.off_flags.is_empty())
    }

    /// The alert range (0 if never set).
    pub fn alert_range(&self) -> f64 {
        self.range.unwrap_or(0.0)
    }

    fn set_range(&mut self, r: f64) {
        self.range = Some(r);
        if self.cpa_range < r {
            self.cpa_range = r;
        }
    }

    fn set_cpa_range(&mut self, r: f64) {
        self.cpa_range = r;
        if self.range.is_some_and(|a| a > r) {
            self.range = Some(r);
        }
    }

    fn add_on_flag(&mut self, raw: &str) -> bool {
        if self.on_flags.iter().any(|(r, _)| r == raw) {
            return true;
        }
        match AlertFlag::parse(raw) {
            Some(f) => {
                self.on_flags.push((raw.to_string(), f));
                true
            }
            None => false,
        }
    }
}

/// What an alert request asked for.
#[derive(Debug, Clone, PartialEq)]
pub enum AlertRequest {
    /// `action=disable`: the id stops alerting.
    Disable(String),
    /// `action=enable`: the id alerts again.
    Enable(String),
    /// Settings for alert `id` (to merge into the alert of that id).
    Update {
        /// The id.
        id: String,
        /// Components in order (`key`, `value`).
        parts: Vec<(String, String)>,
    },
}

/// Splits at commas outside double quotes and braces.
fn split_components(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut quoted, mut start) = (0i32, false, 0usize);
    for (i, c) in s.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '{' if !quoted => depth += 1,
            '}' if !quoted => depth -= 1,
            ',' if !quoted && depth <= 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Parses an alert request (§10.2).
pub fn parse_request(text: &str) -> AlertRequest {
    let parts: Vec<(String, String)> = split_components(text)
        .into_iter()
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(|c| match c.split_once('=') {
            Some((k, v)) => (k.trim().to_lowercase(), v.trim().to_string()),
            None => (c.to_lowercase(), String::new()),
        })
        .collect();
    let id = parts
        .iter()
        .find(|(k, _)| k == "id")
        .map(|(_, v)| v.clone())
        .unwrap_or_else(|| "no_id".into());
    let low = text.to_lowercase().replace(' ', "");
    if low.contains("action=disable") {
        return AlertRequest::Disable(id);
    }
    if low.contains("action=enable") {
        return AlertRequest::Enable(id);
    }
    AlertRequest::Update { id, parts }
}

/// Applies the components of a request to `alert`. Stops at the first bad component
/// (those before it stay applied) and returns its text.
pub fn apply_request(alert: &mut Alert, parts: &[(String, String)]) -> Result<(), String> {
    let (mut legacy_var, mut legacy_val) = (None::<String>, None::<String>);
    for (k, v) in parts {
        let bad = || Err(format!("{k}={v}"));
        match k.as_str() {
            "id" => {}
            "on_flag" | "onflag" => {
                if !alert.add_on_flag(v) {
                    return bad();
                }
            }
            "off_flag" | "offflag" => {
                for f in v.split('#') {
                    match AlertFlag::parse(f) {
                        Some(f) if !alert.off_flags.contains(&f) => alert.off_flags.push(f),
                        Some(_) => {}
                        None => return bad(),
                    }
                }
            }
            "var" => legacy_var = Some(v.clone()),
            "val" | "pattern" => legacy_val = Some(strip_quotes(v).to_string()),
            "alert_range" => match parse_num(v) {
                Some(r) if r >= 0.0 => alert.set_range(r),
                _ => return bad(),
            },
            "cpa_range" => match parse_num(v) {
                Some(r) if r >= 0.0 => alert.set_cpa_range(r),
                _ => return bad(),
            },
            _ => match alert.filter.set_param(k, v) {
                Some(true) => {}
                _ => return bad(),
            },
        }
    }
    if let (Some(var), Some(val)) = (legacy_var, legacy_val) {
        alert.add_on_flag(&format!("{var}={val}"));
    }
    Ok(())
}

/// The contact fields an alert flag can name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlagContext {
    /// Name as reported.
    pub name: String,
    /// Type.
    pub vtype: String,
    /// Group.
    pub group: String,
    /// East.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Latitude.
    pub lat: f64,
    /// Longitude.
    pub lon: f64,
    /// Heading.
    pub hdg: f64,
    /// Depth.
    pub dep: f64,
    /// Report time.
    pub utc: f64,
}

/// Expands an alert flag's macros: `$[X]`, `$[Y]`, `$[LAT]`, `$[LON]`, `$[HDG]`,
/// `$[DEP]`, `$[VNAME]`, `$[VTYPE]`, `$[UTIME]`, `%[VNAME]`, `%[VTYPE]` (lower-case)
/// everywhere; `$[GROUP]`, `%[GROUP]` in values; `$[UTC]` in variable names. The
/// reference writes speed as `$[SPD}` (sic), which never matches; it is left out.
pub fn expand_alert_macros(text: &str, c: &FlagContext, in_value: bool) -> String {
    let mut s = text.to_string();
    let reps: [(&str, String); 11] = [
        ("$[X]", fmt_num(c.x, 2)),
        ("$[Y]", fmt_num(c.y, 2)),
        ("$[LAT]", fmt_num(c.lat, 8)),
        ("$[LON]", fmt_num(c.lon, 8)),
        ("$[HDG]", fmt_num(c.hdg, 2)),
        ("$[DEP]", fmt_num(c.dep, 2)),
        ("$[VNAME]", c.name.clone()),
        ("$[VTYPE]", c.vtype.clone()),
        ("$[UTIME]", fmt_num(c.utc, 2)),
        ("%[VNAME]", c.name.to_lowercase()),
        ("%[VTYPE]", c.vtype.to_lowercase()),
    ];
    for (k, v) in &reps {
        if s.contains(k) {
            s = s.replace(k, v);
        }
    }
    if in_value {
        s = s
            .replace("$[GROUP]", &c.group)
            .replace("%[GROUP]", &c.group.to_lowercase());
    } else {
        s = s.replace("$[UTC]", &fmt_num(c.utc, 2));
    }
    s
}

/// The post of one alert flag for contact `c`: a number posts as a double.
pub fn render_flag(f: &AlertFlag, c: &FlagContext) -> (String, Value) {
    let var = expand_alert_macros(&f.var, c, false);
    let val = expand_alert_macros(&f.value, c, true);
    let value = match parse_num(&val) {
        Some(d) => Value::Double(d),
        None => Value::Str(val),
    };
    (var, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn m2_berta_alert_lines_merge() {
        let mut a = Alert::default();
        let AlertRequest::Update { id, parts } =
            parse_request("id=avdcol_,var=CONTACT_INFO,val=\"name=$[VNAME]#contact=$[VNAME]\"")
        else {
            panic!()
        };
        assert_eq!(id, "avdcol_");
        apply_request(&mut a, &parts).unwrap();
        assert!(!a.valid(), "no range yet");
        let AlertRequest::Update { parts, .. } =
            parse_request("id=avdcol_,alert_range=15,cpa_range=5")
        else {
            panic!()
        };
        apply_request(&mut a, &parts).unwrap();
        assert_eq!(
            (a.range, a.cpa_range),
            (Some(5.0), 5.0),
            "cpa_range lowers the range"
        );
        let AlertRequest::Update { parts, .. } = parse_request(
            "id=avdcol_, on_flag=CONTACT_INFO=name=$[VNAME] # contact=$[VNAME],alert_range=80, cpa_range=85",
        ) else {
            panic!()
        };
        apply_request(&mut a, &parts).unwrap();
        assert_eq!((a.range, a.cpa_range), (Some(80.0), 85.0));
        assert!(a.valid());
        assert_eq!(a.on_flags.len(), 2, "a different raw string adds a flag");
        let c = FlagContext {
            name: "Ben".into(),
            ..Default::default()
        };
        let (v0, x0) = render_flag(&a.on_flags[0].1, &c);
        assert_eq!(
            (v0.as_str(), x0),
            ("CONTACT_INFO", Value::Str("name=Ben#contact=Ben".into()))
        );
        let (_, x1) = render_flag(&a.on_flags[1].1, &c);
        assert_eq!(x1, Value::Str("name=Ben # contact=Ben".into()));
    }

    #[test]
    fn actions_filters_and_errors() {
        assert_eq!(
            parse_request("id=a, action=disable"),
            AlertRequest::Disable("a".into())
        );
        assert_eq!(
            parse_request("action = enable"),
            AlertRequest::Enable("no_id".into())
        );
        let mut a = Alert::default();
        let AlertRequest::Update { parts, .. } = parse_request(
            "id=a,off_flag=GONE=$[VNAME]#LEFT=1,match_type=kayak,alert_range=x,on_flag=A=1",
        ) else {
            panic!()
        };
        assert_eq!(apply_request(&mut a, &parts), Err("alert_range=x".into()));
        assert_eq!(a.off_flags.len(), 2);
        assert!(a.on_flags.is_empty(), "parse stopped before it");
        assert!(!a.filter.check_type("ship"));
        let c = FlagContext {
            name: "ben".into(),
            group: "Red".into(),
            utc: 12.5,
            ..Default::default()
        };
        assert_eq!(
            expand_alert_macros("$[VNAME]_$[UTC]:%[GROUP]", &c, true),
            "ben_$[UTC]:red"
        );
        assert_eq!(expand_alert_macros("X_$[UTC]", &c, false), "X_12.5");
        assert_eq!(
            render_flag(&AlertFlag::parse("N=3").unwrap(), &c).1,
            Value::Double(3.0)
        );
        assert_eq!(
            split_components("a=1,b=\"x,y\",c={1,2}"),
            ["a=1", "b=\"x,y\"", "c={1,2}"]
        );
    }
}
