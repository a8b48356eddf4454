//! The contact manager (pContactMgrV20 semantics, spec §10): a pure core that keeps a
//! ledger of the other vehicles heard through `NODE_REPORT`, and for every (contact,
//! alert) pair posts the alert's on-flags when the pair starts to satisfy the alert and
//! its off-flags when it stops — the on-flags being, typically, the spawn strings of
//! contact behaviours (`CONTACT_INFO = name=ben # contact=ben`).
//!
//! [`ContactManager::new`] reads the `ProcessConfig = pContactMgrV20` lines (in file
//! order; unknown lines are warnings only). [`ContactManager::on_mail`] takes each
//! piece of mail; [`ContactManager::iterate`] runs one AppTick at time `now` and returns
//! the posts, in the order of §10.4: ranges (actual, extrapolated with the decay policy,
//! CPA and rate of closure over 36000 s on ownship's heading and speed), early
//! warnings, alerts (contacts then alert ids, alphabetically), the radius display,
//! retirement (stale, far, filtered, culled), range reports, then the summaries
//! (`CONTACTS_LIST`, `CONTACTS_ALERTED`, `CONTACTS_COUNT`, `CONTACTS_RETIRED`,
//! `CONTACTS_RECAP`, `CONTACT_CLOSEST*`, `CONTACT_RANGES`).
//!
//! Time is the caller's (the report `TIME`s must be on the same clock); reports that
//! carry only LAT/LON are placed with the [`LatLonToLocal`] the caller provides (the
//! mission datum). A contact's age is `now` minus its report `TIME`.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use super::alert::{apply_request, parse_request, render_flag, Alert, AlertRequest, FlagContext};
use super::cpa_engine::rel_bearing;
use super::filter::{ExFilterSet, FilterKind};
use super::{CpaEngine, LinearExtrapolator};
use crate::behaviors::{parse_bool, parse_num};
use crate::engine::ledger::{default_length, normal_type};
use crate::engine::Post;
use crate::geometry::{fmt_num, NodeReport, XYCircle};
use crate::logic::{FlagSpec, Value};

/// Converts latitude/longitude to local x/y (metres east/north of the datum).
pub type LatLonToLocal = Box<dyn Fn(f64, f64) -> (f64, f64) + Send>;

/// One contact as the manager keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Name as reported.
    pub name: String,
    /// East.
    pub x: f64,
    /// North.
    pub y: f64,
    /// Heading.
    pub hdg: f64,
    /// Speed.
    pub spd: f64,
    /// Depth.
    pub dep: f64,
    /// Latitude (0 if not reported or converted).
    pub lat: f64,
    /// Longitude.
    pub lon: f64,
    /// Report time.
    pub utc: f64,
    /// Group.
    pub group: String,
    /// Normalised type.
    pub vtype: String,
    /// Source.
    pub vsource: String,
    /// Length.
    pub length: f64,
}

/// Ranges of one contact at the last iteration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Ranges {
    /// Range to the reported position.
    pub actual: f64,
    /// Range to the extrapolated position.
    pub extrap: f64,
    /// CPA of ownship's current heading and speed against the extrapolated contact.
    pub cpa: f64,
    /// Rate of closure.
    pub roc: f64,
}

#[derive(Debug, Clone)]
struct ReportRequest {
    range: f64,
    group: String,
    vtype: String,
    refresh: bool,
    time: f64,
    last: Option<String>,
}

/// The configuration of §10.1.
#[derive(Debug, Clone)]
pub struct ContactMgrConfig {
    filter: ExFilterSet,
    contact_max_age: f64,
    decay: (f64, f64),
    reject_range: Option<f64>,
    max_contacts: usize,
    max_retired_history: usize,
    recap_interval: Option<f64>,
    range_report_timeout: f64,
    range_report_maxsize: usize,
    post_closest_range: bool,
    post_closest_relbng: bool,
    post_all_ranges: bool,
    display_radii: bool,
    alert_range_color: String,
    alert_verbose: bool,
    hold_alerts_for_helm: bool,
    disable_var: String,
    enable_var: String,
    expunge_var: String,
    able_flags: Vec<FlagSpec>,
    disable_flags: Vec<FlagSpec>,
    enable_flags: Vec<FlagSpec>,
    early_warning_time: f64,
    early_warning_flags: Vec<FlagSpec>,
    cease_warning_flags: Vec<FlagSpec>,
    early_warning_radii: bool,
    ewarn_radii_color: String,
    retire_flags: Vec<FlagSpec>,
}

impl Default for ContactMgrConfig {
    fn default() -> Self {
        ContactMgrConfig {
            filter: ExFilterSet::new(),
            contact_max_age: 60.0,
            decay: (15.0, 30.0),
            reject_range: Some(2000.0),
            max_contacts: 500,
            max_retired_history: 5,
            recap_interval: Some(1.0),
            range_report_timeout: 10.0,
            range_report_maxsize: 20,
            post_closest_range: false,
            post_closest_relbng: false,
            post_all_ranges: false,
            display_radii: false,
            alert_range_color: "gray65".into(),
            alert_verbose: false,
            hold_alerts_for_helm: false,
            disable_var: String::new(),
            enable_var: String::new(),
            expunge_var: String::new(),
            able_flags: Vec::new(),
            disable_flags: Vec::new(),
            enable_flags: Vec::new(),
            early_warning_time: -1.0,
            early_warning_flags: Vec::new(),
            cease_warning_flags: Vec::new(),
            early_warning_radii: false,
            ewarn_radii_color: "green".into(),
            retire_flags: Vec::new(),
        }
    }
}

/// The contact manager core (see the module doc).
pub struct ContactManager {
    ownship: String,
    cfg: ContactMgrConfig,
    to_local: Option<LatLonToLocal>,
    os: (f64, f64, f64, f64),
    contacts: BTreeMap<String, Contact>,
    ranges: BTreeMap<String, Ranges>,
    alerts: BTreeMap<String, Alert>,
    disabled_alerts: BTreeSet<String>,
    alerted: BTreeSet<(String, String)>,
    filtered: BTreeSet<String>,
    retired: VecDeque<String>,
    warned: BTreeMap<String, f64>,
    report_requests: BTreeMap<String, ReportRequest>,
    recent_disabled: VecDeque<String>,
    recent_enabled: VecDeque<String>,
    helm_driving: bool,
    display_radii: bool,
    now: f64,
    last_list: Option<String>,
    last_alerted: Option<String>,
    last_count: Option<usize>,
    last_retired: Option<String>,
    last_recap: Option<f64>,
    last_closest: Option<String>,
    last_closest_range: Option<i64>,
    last_closest_relbng: Option<i64>,
    pending: Vec<Post>,
    warnings: Vec<String>,
}

impl std::fmt::Debug for ContactManager {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactManager")
            .field("ownship", &self.ownship)
            .field("contacts", &self.contacts.keys().collect::<Vec<_>>())
            .field("alerts", &self.alerts.keys().collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

fn flag(list: &mut Vec<FlagSpec>, v: &str) -> bool {
    match FlagSpec::parse(v) {
        Ok(f) => {
            list.push(f);
            true
        }
        Err(_) => false,
    }
}

impl ContactManager {
    /// A manager for `ownship` from its configuration lines (in file order). Returns
    /// the configuration warnings alongside (unknown or bad lines; none is fatal).
    pub fn new(ownship: &str, lines: &[(String, String)]) -> (ContactManager, Vec<String>) {
        let mut m = ContactManager {
            ownship: ownship.to_string(),
            cfg: ContactMgrConfig::default(),
            to_local: None,
            os: (0.0, 0.0, 0.0, 0.0),
            contacts: BTreeMap::new(),
            ranges: BTreeMap::new(),
            alerts: BTreeMap::new(),
            disabled_alerts: BTreeSet::new(),
            alerted: BTreeSet::new(),
            filtered: BTreeSet::new(),
            retired: VecDeque::new(),
            warned: BTreeMap::new(),
            report_requests: BTreeMap::new(),
            recent_disabled: VecDeque::new(),
            recent_enabled: VecDeque::new(),
            helm_driving: false,
            display_radii: false,
            now: 0.0,
            last_list: None,
            last_alerted: None,
            last_count: None,
            last_retired: None,
            last_recap: None,
            last_closest: None,
            last_closest_range: None,
            last_closest_relbng: None,
            pending: Vec::new(),
            warnings: Vec::new(),
        };
        let mut warnings = Vec::new();
        for (k, v) in lines {
            let key = k.to_lowercase();
            if let Err(e) = m.config_line(&key, v.trim()) {
                warnings.push(format!("{k}={v}: {e}"));
            }
        }
        m.cfg.filter.add_ignore(FilterKind::Name, ownship);
        m.display_radii = m.cfg.display_radii;
        (m, warnings)
    }

    /// Sets the lat/lon → local conversion for reports without X/Y.
    pub fn set_geodesy(&mut self, f: LatLonToLocal) {
        self.to_local = Some(f);
    }

    fn config_line(&mut self, key: &str, v: &str) -> Result<(), String> {
        let c = &mut self.cfg;
        let bad = || Err("bad value".to_string());
        let boolean = |slot: &mut bool| match parse_bool(v) {
            Some(b) => {
                *slot = b;
                Ok(())
            }
            None => Err("expected true or false".to_string()),
        };
        let pos = |slot: &mut f64| match parse_num(v) {
            Some(d) if d > 0.0 => {
                *slot = d;
                Ok(())
            }
            _ => Err("expected a positive number".to_string()),
        };
        match key {
            "alert" => return self.alert_request(v, ""),
            "ignore_name" | "match_name" | "ignore_group" | "match_group" | "ignore_type"
            | "match_type" | "ignore_region" | "match_region" | "strict_ignore" => {
                if c.filter.set_param(key, v) != Some(true) {
                    return bad();
                }
            }
            "ownship_group" => c.filter.ownship_group = v.to_string(),
            "ownship_type" => c.filter.ownship_type = v.to_string(),
            "contact_max_age" => pos(&mut c.contact_max_age)?,
            "decay" => {
                let (a, b) = v.split_once(',').ok_or("expected start,end")?;
                match (parse_num(a), parse_num(b)) {
                    (Some(a), Some(b)) if a >= 0.0 && a <= b => c.decay = (a, b),
                    _ => return bad(),
                }
            }
            "reject_range" => {
                if v.eq_ignore_ascii_case("off") {
                    c.reject_range = None;
                } else {
                    let mut r = 0.0;
                    pos(&mut r)?;
                    c.reject_range = Some(r);
                }
            }
            "max_contacts" => match v.parse::<usize>() {
                Ok(n) => c.max_contacts = n,
                Err(_) => return bad(),
            },
            "max_retired_history" => match v.parse::<i64>() {
                Ok(n) => {
                    let cl = n.clamp(1, 50);
                    c.max_retired_history = cl as usize;
                    if cl != n {
                        return Err(format!("clamped to {cl}"));
                    }
                }
                Err(_) => return bad(),
            },
            "recap_interval" | "contacts_recap_interval" => {
                if v.eq_ignore_ascii_case("off") {
                    c.recap_interval = None;
                } else {
                    let mut r = 0.0;
                    pos(&mut r)?;
                    c.recap_interval = Some(r);
                }
            }
            "range_report_timeout" => pos(&mut c.range_report_timeout)?,
            "range_report_maxsize" => match v.parse::<usize>() {
                Ok(n) => c.range_report_maxsize = n,
                Err(_) => return bad(),
            },
            "post_closest_range" => boolean(&mut c.post_closest_range)?,
            "post_closest_relbng" => boolean(&mut c.post_closest_relbng)?,
            "post_all_ranges" => boolean(&mut c.post_all_ranges)?,
            "display_radii" => boolean(&mut c.display_radii)?,
            "alert_range_color" | "default_alert_range_color" => {
                c.alert_range_color = v.to_string()
            }
            "alert_verbose" => boolean(&mut c.alert_verbose)?,
            "hold_alerts_for_helm" => boolean(&mut c.hold_alerts_for_helm)?,
            "disable_var" => c.disable_var = v.to_string(),
            "enable_var" => c.enable_var = v.to_string(),
            "expunge_var" => c.expunge_var = v.to_string(),
            "able_flag" => {
                if !flag(&mut c.able_flags, v) {
                    return bad();
                }
            }
            "disable_flag" => {
                if !flag(&mut c.disable_flags, v) {
                    return bad();
                }
            }
            "enable_flag" => {
                if !flag(&mut c.enable_flags, v) {
                    return bad();
                }
            }
            "early_warning_time" => match parse_num(v) {
                Some(t) => c.early_warning_time = t,
                None => return bad(),
            },
            "early_warning_flag" => {
                if !flag(&mut c.early_warning_flags, v) {
                    return bad();
                }
            }
            "cease_warning_flag" => {
                if !flag(&mut c.cease_warning_flags, v) {
                    return bad();
                }
            }
            "early_warning_radii" => boolean(&mut c.early_warning_radii)?,
            "ewarn_radii_color" => c.ewarn_radii_color = v.to_string(),
            "retire_flag" => {
                if !flag(&mut c.retire_flags, v) {
                    return bad();
                }
            }
            "contact_local_coords" | "display_radii_id" | "cpa_range_color" => {}
            "alert_range" | "alert_cpa_range" => return Err("deprecated, ignored".into()),
            // Handled by the application base, not the manager.
            "apptick"
            | "commstick"
            | "maxapptick"
            | "app_logging"
            | "term_report_interval"
            | "max_appcast_events"
            | "deprecated_ok" => {}
            _ => return Err("unknown parameter".into()),
        }
        Ok(())
    }

    fn alert_request(&mut self, text: &str, source: &str) -> Result<(), String> {
        match parse_request(text) {
            AlertRequest::Disable(id) => {
                self.disabled_alerts.insert(id);
                Ok(())
            }
            AlertRequest::Enable(id) => {
                self.disabled_alerts.remove(&id);
                Ok(())
            }
            AlertRequest::Update { id, parts } => {
                let a = self.alerts.entry(id.clone()).or_insert_with(|| Alert {
                    id,
                    ..Default::default()
                });
                if !source.is_empty() {
                    a.source = source.to_string();
                }
                apply_request(a, &parts).map_err(|bad| format!("bad alert component `{bad}`"))
            }
        }
    }

    /// The alerts by id.
    pub fn alerts(&self) -> &BTreeMap<String, Alert> {
        &self.alerts
    }

    /// The ledger by name.
    pub fn contacts(&self) -> &BTreeMap<String, Contact> {
        &self.contacts
    }

    /// The ranges of a contact at the last iteration.
    pub fn ranges(&self, name: &str) -> Option<Ranges> {
        self.ranges.get(name).copied()
    }

    /// The (contact lower-case, alert id) pairs currently alerted.
    pub fn alerted(&self) -> &BTreeSet<(String, String)> {
        &self.alerted
    }

    /// Run warnings since the last call (bad mail and the like).
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// The variables the manager subscribes to.
    pub fn subscriptions(&self) -> Vec<String> {
        let mut v: Vec<String> = [
            "NAV_X",
            "NAV_Y",
            "NAV_HEADING",
            "NAV_SPEED",
            "NODE_REPORT",
            "BCM_ALERT_REQUEST",
            "BCM_REPORT_REQUEST",
            "BCM_DISPLAY_RADII",
            "IVPHELM_STATE",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for x in [
            &self.cfg.disable_var,
            &self.cfg.enable_var,
            &self.cfg.expunge_var,
        ] {
            if !x.is_empty() {
                v.push(x.clone());
            }
        }
        v
    }

    /// Handles one piece of mail (`src` the posting application).
    pub fn on_mail(&mut self, var: &str, value: &Value, src: &str) {
        let s = match value {
            Value::Str(s) => Some(s.as_str()),
            Value::Double(_) => None,
        };
        let d = match value {
            Value::Double(d) => Some(*d),
            Value::Str(s) => parse_num(s),
        };
        match var {
            "NAV_X" => self.os.0 = d.unwrap_or(self.os.0),
            "NAV_Y" => self.os.1 = d.unwrap_or(self.os.1),
            "NAV_HEADING" => self.os.2 = d.unwrap_or(self.os.2),
            "NAV_SPEED" => self.os.3 = d.unwrap_or(self.os.3),
            "NODE_REPORT" => {
                if let Some(s) = s {
                    self.node_report(s);
                }
            }
            "BCM_ALERT_REQUEST" => {
                if let Some(s) = s {
                    if let Err(e) = self.alert_request(s, src) {
                        self.warnings.push(format!("BCM_ALERT_REQUEST: {e}"));
                    }
                }
            }
            "BCM_REPORT_REQUEST" => {
                if let Some(s) = s {
                    self.report_request(s);
                }
            }
            "BCM_DISPLAY_RADII" => {
                if let Some(b) = s.and_then(parse_bool) {
                    self.display_radii = b;
                }
            }
            "IVPHELM_STATE" => {
                if s.is_some_and(|s| s.trim().eq_ignore_ascii_case("DRIVE")) {
                    self.helm_driving = true;
                }
            }
            _ => {
                if let Some(s) = s {
                    let v = var.to_string();
                    if v == self.cfg.disable_var {
                        self.able(s, "disable");
                    } else if v == self.cfg.enable_var {
                        self.able(s, "enable");
                    } else if v == self.cfg.expunge_var {
                        self.able(s, "expunge");
                    }
                }
            }
        }
    }

    fn node_report(&mut self, text: &str) {
        let Ok(r) = NodeReport::parse(text) else {
            self.warnings
                .push("Bad Mail: NODE_REPORT: unparsable".into());
            return;
        };
        if r.name.is_empty() {
            self.warnings
                .push("Bad Mail: NODE_REPORT:Empty vname".into());
            return;
        }
        if r.name.eq_ignore_ascii_case(&self.ownship) {
            return;
        }
        // Global filters see the raw report (X/Y 0 when only LAT/LON came).
        let f = &self.cfg.filter;
        if !f.check_all(
            &r.name,
            &r.group,
            &r.vtype,
            r.x.unwrap_or(0.0),
            r.y.unwrap_or(0.0),
        ) {
            self.filtered.insert(r.name.clone());
            return;
        }
        let Some(utc) = r.time else {
            self.warnings
                .push(format!("Bad Mail: NODE_REPORT: {} has no TIME", r.name));
            return;
        };
        let (x, y) = match (r.x, r.y, r.lat, r.lon, &self.to_local) {
            (Some(x), Some(y), ..) => (x, y),
            (_, _, Some(lat), Some(lon), Some(conv)) => conv(lat, lon),
            _ => {
                self.warnings
                    .push(format!("Bad Mail: NODE_REPORT: {} has no position", r.name));
                return;
            }
        };
        let vtype = normal_type(&r.vtype);
        if (vtype == "auv" || vtype == "glider") && r.dep.is_none() {
            self.warnings.push(format!(
                "Bad Mail: NODE_REPORT: {} ({vtype}) has no depth",
                r.name
            ));
            return;
        }
        let new = !self.contacts.contains_key(&r.name);
        let c = Contact {
            name: r.name.clone(),
            x,
            y,
            hdg: r.hdg.unwrap_or(0.0),
            spd: r.spd.unwrap_or(0.0),
            dep: r.dep.unwrap_or(0.0),
            lat: r.lat.unwrap_or(0.0),
            lon: r.lon.unwrap_or(0.0),
            utc,
            group: r.group.clone(),
            length: r.length.unwrap_or_else(|| default_length(&vtype)),
            vtype,
            vsource: r.vsource.clone(),
        };
        self.contacts.insert(r.name.clone(), c);
        if new {
            self.ranges.insert(r.name.clone(), Ranges::default());
            if self.cfg.alert_verbose {
                self.pending.push(Post::new(
                    "ALERT_VERBOSE",
                    format!("new_contact={}", r.name),
                ));
            }
            self.retired.retain(|n| n != &r.name);
        }
    }

    fn report_request(&mut self, text: &str) {
        let (mut var, mut range, mut group, mut vtype, mut refresh) =
            (None, None, String::new(), String::new(), false);
        for part in text.split(',') {
            let Some((k, v)) = part.split_once('=') else {
                return;
            };
            let v = v.trim();
            match k.trim().to_lowercase().as_str() {
                "var" if !v.is_empty() && !v.contains(char::is_whitespace) => {
                    var = Some(v.to_string())
                }
                "range" => range = parse_num(v).filter(|r| *r >= 0.0),
                "group" => group = v.to_string(),
                "type" => vtype = v.to_string(),
                "refresh" => refresh = parse_bool(v).unwrap_or(false),
                "reason" => {}
                _ => return,
            }
        }
        let (Some(var), Some(range)) = (var, range) else {
            return;
        };
        let now = self.now;
        match self.report_requests.get_mut(&var) {
            Some(r) if r.range == range => {
                r.refresh = refresh;
                r.time = now;
            }
            _ => {
                self.report_requests.insert(
                    var,
                    ReportRequest {
                        range,
                        group,
                        vtype,
                        refresh,
                        time: now,
                        last: None,
                    },
                );
            }
        }
    }

    fn able(&mut self, text: &str, action: &str) {
        let t = text.trim();
        let (filter, contact) = if let Some(id) = t.strip_prefix("contact=") {
            (
                format!("contact={id},action={action}"),
                Some(id.to_string()),
            )
        } else if let Some(s) = t.strip_prefix("vsource=") {
            (format!("vsource={s},action={action}"), None)
        } else if !t.contains(['=', ',']) && !t.is_empty() {
            (format!("contact={t},action={action}"), None)
        } else {
            self.warnings.push(format!("bad {action} request `{t}`"));
            return;
        };
        self.pending.push(Post::new("BHV_ABLE_FILTER", filter));
        let Some(c) = contact else {
            return;
        };
        let flags = match action {
            "disable" => {
                self.recent_disabled.push_front(c.clone());
                self.recent_disabled.truncate(25);
                self.cfg.disable_flags.clone()
            }
            "enable" => {
                self.recent_enabled.push_front(c.clone());
                self.recent_enabled.truncate(250);
                self.cfg.enable_flags.clone()
            }
            _ => Vec::new(),
        };
        let mut m: BTreeMap<String, String> = BTreeMap::new();
        m.insert(
            "RECENT_DISABLED".into(),
            self.recent_disabled.front().cloned().unwrap_or_default(),
        );
        m.insert(
            "RECENT_ENABLED".into(),
            self.recent_enabled.front().cloned().unwrap_or_default(),
        );
        m.insert(
            "TOTAL_DISABLED".into(),
            self.recent_disabled.len().to_string(),
        );
        m.insert(
            "ALL_DISABLED".into(),
            self.recent_disabled
                .iter()
                .cloned()
                .collect::<Vec<_>>()
                .join(","),
        );
        let all: Vec<FlagSpec> = self.cfg.able_flags.iter().cloned().chain(flags).collect();
        for f in &all {
            let v = f.render(&mut m);
            self.pending.push(Post::new(&f.var, v));
        }
    }

    fn flag_context(c: &Contact) -> FlagContext {
        FlagContext {
            name: c.name.clone(),
            vtype: c.vtype.clone(),
            group: c.group.clone(),
            x: c.x,
            y: c.y,
            lat: c.lat,
            lon: c.lon,
            hdg: c.hdg,
            dep: c.dep,
            utc: c.utc,
        }
    }

    /// One AppTick at time `now`: the posts of §10.4–§10.6, in order.
    pub fn iterate(&mut self, now: f64) -> Vec<Post> {
        self.now = now;
        let mut out = std::mem::take(&mut self.pending);
        let (osx, osy, osh, osv) = self.os;
        // Step 2: ranges.
        for (name, c) in &self.contacts {
            let actual = (osx - c.x).hypot(osy - c.y);
            let mut ex = LinearExtrapolator::with_decay(self.cfg.decay.0, self.cfg.decay.1);
            ex.set_position(c.x, c.y, c.spd, c.hdg, c.utc);
            let (px, py) = match ex.position(now) {
                Ok(p) => p,
                Err((p, _)) => p,
            };
            let extrap = (osx - px).hypot(osy - py);
            let e = CpaEngine::new(osx, osy, px, py, c.hdg, c.spd);
            let r = Ranges {
                actual,
                extrap,
                cpa: e.eval_cpa(osh, osv, 36000.0),
                roc: e.eval_roc(osh, osv),
            };
            self.ranges.insert(name.clone(), r);
        }
        // Step 3: early warnings.
        if self.cfg.early_warning_time > 0.0 {
            self.early_warnings(now, &mut out);
        }
        // Step 4: alerts.
        if !self.cfg.hold_alerts_for_helm || self.helm_driving {
            self.check_alerts(now, &mut out);
        }
        // Step 5: radius display.
        if self.display_radii && !self.alerts.is_empty() {
            let r = self
                .alerts
                .values()
                .filter(|a| !self.disabled_alerts.contains(&a.id))
                .map(|a| a.cpa_range)
                .fold(0.0, f64::max);
            let mut circ = XYCircle::new(osx, osy, r);
            circ.obj.label = format!("alert_{}", self.ownship);
            circ.obj.edge_color = Some(self.cfg.alert_range_color.clone());
            circ.obj.vertex_size = Some(0.0);
            circ.obj.edge_size = Some(1.0);
            circ.obj.duration = Some(3.0);
            circ.obj.time = Some(now);
            let col = self.cfg.alert_range_color.to_lowercase();
            let spec = if r <= 0.0 || col.is_empty() || col == "invisible" {
                circ.spec_inactive()
            } else {
                circ.spec()
            };
            out.push(Post::new("VIEW_CIRCLE", spec));
        }
        // Step 6: retirement.
        self.retire(now, &mut out);
        // Step 7: range reports, then summaries.
        self.range_reports(now, &mut out);
        self.summaries(now, &mut out);
        out
    }

    fn early_warnings(&mut self, now: f64, out: &mut Vec<Post>) {
        let rm = self
            .alerts
            .values()
            .filter(|a| !self.disabled_alerts.contains(&a.id))
            .map(|a| a.alert_range())
            .fold(0.0, f64::max);
        if rm <= 0.0 {
            return;
        }
        let names: Vec<String> = self.contacts.keys().cloned().collect();
        for name in names {
            let Some(r) = self.ranges.get(&name).copied() else {
                continue;
            };
            let mut m: BTreeMap<String, String> = BTreeMap::new();
            m.insert("CONTACT".into(), name.clone());
            m.insert("RNG_EXT".into(), fmt_num(r.extrap, 1));
            m.insert("RNG".into(), fmt_num(r.actual, 1));
            m.insert("CPA".into(), fmt_num(r.cpa, 1));
            m.insert("ROC".into(), fmt_num(r.roc, 2));
            m.insert("UTC".into(), fmt_num(now, 2));
            match self.warned.get(&name).copied() {
                None if r.roc > 0.0 => {
                    let warn = rm + r.roc * self.cfg.early_warning_time;
                    if r.extrap < warn {
                        self.warned.insert(name.clone(), r.extrap);
                        for f in &self.cfg.early_warning_flags {
                            out.push(Post::new(&f.var, f.render(&mut m)));
                        }
                    }
                }
                Some(w) if r.extrap > 1.05 * w => {
                    self.warned.remove(&name);
                    for f in &self.cfg.cease_warning_flags {
                        out.push(Post::new(&f.var, f.render(&mut m)));
                    }
                }
                _ => {}
            }
            if self.cfg.early_warning_radii {
                if let Some(c) = self.contacts.get(&name) {
                    let mut circ = XYCircle::new(c.x, c.y, rm);
                    circ.obj.label = format!("xewarn_{name}");
                    circ.obj.edge_color = Some(self.cfg.ewarn_radii_color.clone());
                    let spec = if self.warned.contains_key(&name) {
                        circ.spec()
                    } else {
                        circ.spec_inactive()
                    };
                    out.push(Post::new("VIEW_CIRCLE", spec));
                }
            }
        }
    }

    fn check_alerts(&mut self, now: f64, out: &mut Vec<Post>) {
        let names: Vec<String> = self.contacts.keys().cloned().collect();
        for name in names {
            let Some(c) = self.contacts.get(&name) else {
                continue;
            };
            let r = self.ranges.get(&name).copied().unwrap_or_default();
            let age = now - c.utc;
            let ctx = Self::flag_context(c);
            let low = name.to_lowercase();
            for (id, a) in &self.alerts {
                if self.disabled_alerts.contains(id) {
                    continue;
                }
                let mut applies = a.valid()
                    && age <= self.cfg.contact_max_age
                    && a.filter.check_all(&c.name, &c.group, &c.vtype, c.x, c.y);
                let ar = a.alert_range();
                if applies && ar > 0.0 {
                    applies = r.actual <= a.cpa_range && (r.actual <= ar || r.cpa <= ar);
                }
                let key = (low.clone(), id.clone());
                let was = self.alerted.contains(&key);
                if applies == was {
                    continue;
                }
                if applies {
                    for (_, f) in &a.on_flags {
                        let (var, v) = render_flag(f, &ctx);
                        out.push(Post::new(&var, v));
                    }
                    self.alerted.insert(key);
                } else {
                    for f in &a.off_flags {
                        let (var, v) = render_flag(f, &ctx);
                        out.push(Post::new(&var, v));
                    }
                    self.alerted.remove(&key);
                }
                if self.cfg.alert_verbose {
                    let mut s = format!(
                        "contact={name},alert_id={id},{},alert_range={},alert_range_cpa={},range_actual={:.1}",
                        if applies { "off-->alerted" } else { "alerted-->off" },
                        fmt_num(ar, 1),
                        fmt_num(a.cpa_range, 1),
                        r.actual
                    );
                    if applies {
                        s.push_str(&format!(",range_cpa={:.1}", r.cpa));
                    }
                    out.push(Post::new("ALERT_VERBOSE", s));
                }
            }
        }
    }

    fn retire(&mut self, now: f64, out: &mut Vec<Post>) {
        let mut set: BTreeSet<String> = std::mem::take(&mut self.filtered);
        for (name, c) in &self.contacts {
            let age = now - c.utc;
            if age > self.cfg.contact_max_age {
                set.insert(name.clone());
            } else if let (Some(rr), Some(r)) = (self.cfg.reject_range, self.ranges.get(name)) {
                if r.actual > 1.05 * rr {
                    set.insert(name.clone());
                }
            }
        }
        let remaining = self.contacts.len()
            - set
                .iter()
                .filter(|n| self.contacts.contains_key(*n))
                .count();
        if remaining > self.cfg.max_contacts {
            let mut extra = remaining - self.cfg.max_contacts;
            let half = self.cfg.contact_max_age / 2.0;
            let mut by_age: Vec<(&String, f64)> = self
                .contacts
                .iter()
                .filter(|(n, _)| !set.contains(*n))
                .map(|(n, c)| (n, now - c.utc))
                .collect();
            by_age.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap_or(std::cmp::Ordering::Equal));
            let mut cull: Vec<String> = Vec::new();
            for (n, age) in &by_age {
                if extra == 0 || *age <= half {
                    break;
                }
                cull.push((*n).clone());
                extra -= 1;
            }
            if extra > 0 {
                let mut by_range: Vec<(String, f64)> = self
                    .contacts
                    .keys()
                    .filter(|n| !set.contains(*n) && !cull.contains(n))
                    .map(|n| {
                        (
                            n.clone(),
                            self.ranges.get(n).map(|r| r.actual).unwrap_or(0.0),
                        )
                    })
                    .collect();
                by_range.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap_or(std::cmp::Ordering::Equal));
                cull.extend(by_range.into_iter().take(extra).map(|(n, _)| n));
            }
            set.extend(cull);
        }
        for name in &set {
            if self.contacts.remove(name).is_some() {
                self.retired.retain(|n| n != name);
                self.retired.push_front(name.clone());
            }
            self.ranges.remove(name);
            self.warned.remove(name);
            let low = name.to_lowercase();
            self.alerted.retain(|(n, _)| *n != low);
            let mut m: BTreeMap<String, String> = BTreeMap::new();
            m.insert("CONTACT".into(), name.clone());
            m.insert("UTC".into(), fmt_num(now, 2));
            for f in &self.cfg.retire_flags {
                out.push(Post::new(&f.var, f.render(&mut m)));
            }
        }
    }

    fn range_reports(&mut self, now: f64, out: &mut Vec<Post>) {
        if self.report_requests.len() > self.cfg.range_report_maxsize {
            let oldest = self
                .report_requests
                .iter()
                .filter(|(_, r)| now - r.time >= self.cfg.range_report_timeout)
                .min_by(|a, b| {
                    a.1.time
                        .partial_cmp(&b.1.time)
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
                .map(|(k, _)| k.clone());
            if let Some(k) = oldest {
                self.report_requests.remove(&k);
            }
        }
        for (var, req) in &mut self.report_requests {
            let list: Vec<&str> = self
                .contacts
                .values()
                .filter(|c| {
                    self.ranges
                        .get(&c.name)
                        .is_some_and(|r| r.extrap < req.range)
                        && (req.group.is_empty() || c.group.eq_ignore_ascii_case(&req.group))
                        && (req.vtype.is_empty() || c.vtype.eq_ignore_ascii_case(&req.vtype))
                })
                .map(|c| c.name.as_str())
                .collect();
            let text = list.join(",");
            if req.last.as_deref() != Some(text.as_str()) || req.refresh {
                out.push(Post::new(var, text.clone()));
                req.last = Some(text);
                req.refresh = false;
            }
        }
    }

    fn summaries(&mut self, now: f64, out: &mut Vec<Post>) {
        let list = self.contacts.keys().cloned().collect::<Vec<_>>().join(",");
        if self.last_list.as_deref() != Some(list.as_str()) {
            out.push(Post::new("CONTACTS_LIST", list.clone()));
            self.last_list = Some(list);
        }
        let alerted: String = self
            .alerted
            .iter()
            .map(|(n, id)| format!("({n},{id})"))
            .collect();
        if self.last_alerted.as_deref() != Some(alerted.as_str()) {
            out.push(Post::new("CONTACTS_ALERTED", alerted.clone()));
            self.last_alerted = Some(alerted);
        }
        if self.last_count != Some(self.alerted.len()) {
            out.push(Post::new("CONTACTS_COUNT", self.alerted.len() as f64));
            self.last_count = Some(self.alerted.len());
        }
        let retired = self.retired.iter().cloned().collect::<Vec<_>>().join(",");
        if self.last_retired.as_deref() != Some(retired.as_str()) {
            out.push(Post::new("CONTACTS_RETIRED", retired.clone()));
            self.last_retired = Some(retired);
            self.retired.truncate(self.cfg.max_retired_history);
        }
        if let Some(iv) = self.cfg.recap_interval {
            if self.last_recap.is_none_or(|t| now - t > iv) {
                let recap: Vec<String> = self
                    .contacts
                    .values()
                    .map(|c| {
                        let r = self.ranges.get(&c.name).map(|r| r.actual).unwrap_or(0.0);
                        format!("vname={},range={r:.2},age={:.2}", c.name, now - c.utc)
                    })
                    .collect();
                out.push(Post::new("CONTACTS_RECAP", recap.join(" # ")));
                self.last_recap = Some(now);
            }
        }
        let closest = self
            .ranges
            .iter()
            .min_by(|a, b| {
                a.1.actual
                    .partial_cmp(&b.1.actual)
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|(n, r)| (n.clone(), r.actual));
        if let Some((name, range)) = closest {
            if self.last_closest.as_deref() != Some(name.as_str()) {
                out.push(Post::new("CONTACT_CLOSEST", name.clone()));
                out.push(Post::new("CONTACT_CLOSEST_TIME", now));
                self.last_closest = Some(name.clone());
            }
            if self.cfg.post_closest_range {
                let r = range.trunc() as i64;
                if self.last_closest_range != Some(r) {
                    out.push(Post::new("CONTACT_CLOSEST_RANGE", r as f64));
                    self.last_closest_range = Some(r);
                }
            }
            if self.cfg.post_closest_relbng {
                if let Some(c) = self.contacts.get(&name) {
                    let (x, y, h, _) = self.os;
                    let b = rel_bearing(x, y, h, c.x, c.y).trunc() as i64;
                    if self.last_closest_relbng != Some(b) {
                        out.push(Post::new("CONTACT_CLOSEST_RELBNG", b as f64));
                        self.last_closest_relbng = Some(b);
                    }
                }
            }
        }
        if self.cfg.post_all_ranges {
            let mut rs: Vec<f64> = self.ranges.values().map(|r| r.actual).collect();
            rs.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
            let s: Vec<String> = rs.iter().map(|r| fmt_num(*r, 1)).collect();
            out.push(Post::new("CONTACT_RANGES", s.join(",")));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(l: &[(&str, &str)]) -> Vec<(String, String)> {
        l.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    fn report(name: &str, x: f64, y: f64, hdg: f64, spd: f64, t: f64) -> Value {
        Value::Str(format!(
            "NAME={name},X={x},Y={y},HDG={hdg},SPD={spd},TIME={t},TYPE=kayak"
        ))
    }

    fn vars<'a>(posts: &'a [Post], var: &str) -> Vec<&'a Value> {
        posts
            .iter()
            .filter(|p| p.var == var)
            .map(|p| &p.value)
            .collect()
    }

    fn berta() -> ContactManager {
        let (mut m, w) = ContactManager::new(
            "abe",
            &lines(&[
                ("AppTick", "2"),
                ("decay", "30,60"),
                ("alert_verbose", "true"),
                ("contact_max_age", "35"),
                ("display_radii", "true"),
                ("alert_range_color", "gray70"),
                (
                    "alert",
                    "id=avdcol_,var=CONTACT_INFO,val=\"name=$[VNAME]#contact=$[VNAME]\"",
                ),
                ("alert", "id=avdcol_,alert_range=15,cpa_range=5"),
                ("post_closest_range", "true"),
                ("hold_alerts_for_helm", "true"),
            ]),
        );
        assert!(w.is_empty(), "{w:?}");
        m.on_mail(
            "BCM_ALERT_REQUEST",
            &Value::Str(
                "id=avdcol_, on_flag=CONTACT_INFO=name=$[VNAME] # contact=$[VNAME],alert_range=80, cpa_range=85"
                    .into(),
            ),
            "pHelmIvP",
        );
        m
    }

    #[test]
    fn alerts_fire_once_per_episode_and_held_for_the_helm() {
        let mut m = berta();
        for (v, x) in [
            ("NAV_X", 0.0),
            ("NAV_Y", 0.0),
            ("NAV_HEADING", 90.0),
            ("NAV_SPEED", 2.0),
        ] {
            m.on_mail(v, &Value::Double(x), "sim");
        }
        // 100 m east, closing head-on at 2 m/s.
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 100.0, 0.0, 270.0, 2.0, 10.0),
            "pShare",
        );
        let o = m.iterate(10.0);
        assert!(
            vars(&o, "CONTACT_INFO").is_empty(),
            "held until the helm drives"
        );
        assert_eq!(vars(&o, "CONTACTS_LIST"), [&Value::Str("ben".into())]);
        assert_eq!(
            vars(&o, "ALERT_VERBOSE"),
            [&Value::Str("new_contact=ben".into())]
        );
        assert_eq!(vars(&o, "CONTACT_CLOSEST_RANGE"), [&Value::Double(100.0)]);
        m.on_mail("IVPHELM_STATE", &Value::Str("DRIVE".into()), "pHelmIvP");
        let o = m.iterate(10.5);
        assert!(
            vars(&o, "CONTACT_INFO").is_empty(),
            "range 100 > cpa range 85"
        );
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 84.0, 0.0, 270.0, 2.0, 11.0),
            "pShare",
        );
        let o = m.iterate(11.0);
        assert_eq!(
            vars(&o, "CONTACT_INFO"),
            [
                &Value::Str("name=ben#contact=ben".into()),
                &Value::Str("name=ben # contact=ben".into())
            ],
            "both on-flags, config first"
        );
        assert_eq!(
            vars(&o, "CONTACTS_ALERTED"),
            [&Value::Str("(ben,avdcol_)".into())]
        );
        assert_eq!(vars(&o, "CONTACTS_COUNT"), [&Value::Double(1.0)]);
        let v = vars(&o, "ALERT_VERBOSE");
        assert!(
            matches!(v[0], Value::Str(s) if s.starts_with("contact=ben,alert_id=avdcol_,off-->alerted,alert_range=80,alert_range_cpa=85,range_actual=84.0,range_cpa=")),
            "{v:?}"
        );
        assert!(vars(&o, "VIEW_CIRCLE").iter().any(|c| matches!(c, Value::Str(s) if s.contains("radius=85") && s.contains("label=alert_abe"))));
        // Still applying: nothing more.
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 60.0, 0.0, 270.0, 2.0, 12.0),
            "pShare",
        );
        assert!(vars(&m.iterate(12.0), "CONTACT_INFO").is_empty());
        // Passed and opening beyond 80 with CPA = range: the episode ends.
        m.on_mail("NAV_X", &Value::Double(200.0), "sim");
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 118.0, 0.0, 270.0, 2.0, 13.0),
            "pShare",
        );
        let o = m.iterate(13.0);
        assert_eq!(vars(&o, "CONTACTS_ALERTED"), [&Value::Str("".into())]);
        assert!(vars(&o, "ALERT_VERBOSE")
            .iter()
            .any(|v| matches!(v, Value::Str(s) if s.contains("alerted-->off"))));
        // Approaching again: re-fires.
        m.on_mail("NAV_X", &Value::Double(0.0), "sim");
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 50.0, 0.0, 270.0, 2.0, 14.0),
            "pShare",
        );
        assert_eq!(vars(&m.iterate(14.0), "CONTACT_INFO").len(), 2);
    }

    #[test]
    fn retirement_filters_and_reports() {
        let (mut m, w) = ContactManager::new(
            "abe",
            &lines(&[
                ("match_type", "kayak"),
                ("contact_max_age", "10"),
                ("retire_flag", "GONE=$[CONTACT]"),
                ("post_all_ranges", "true"),
                ("bogus", "1"),
            ]),
        );
        assert_eq!(w.len(), 1, "{w:?}");
        m.on_mail(
            "NODE_REPORT",
            &report("ben", 30.0, 40.0, 0.0, 0.0, 0.0),
            "x",
        );
        m.on_mail("NODE_REPORT", &report("cal", 3.0, 4.0, 0.0, 0.0, 0.0), "x");
        m.on_mail(
            "NODE_REPORT",
            &Value::Str("NAME=dan,X=1,Y=1,TIME=0,TYPE=ship".into()),
            "x",
        );
        m.on_mail(
            "NODE_REPORT",
            &Value::Str("NAME=ABE,X=1,Y=1,TIME=0".into()),
            "x",
        );
        m.on_mail("NODE_REPORT", &Value::Str("X=1,Y=1,TIME=0".into()), "x");
        assert_eq!(m.take_warnings().len(), 1, "empty vname");
        m.on_mail(
            "BCM_REPORT_REQUEST",
            &Value::Str("var=NEAR_ME,range=10".into()),
            "x",
        );
        let o = m.iterate(1.0);
        assert_eq!(
            vars(&o, "CONTACTS_LIST"),
            [&Value::Str("ben,cal".into())],
            "dan filtered, abe is us"
        );
        assert_eq!(
            vars(&o, "GONE"),
            [&Value::Str("dan".into())],
            "filtered reports retire"
        );
        assert_eq!(vars(&o, "NEAR_ME"), [&Value::Str("cal".into())]);
        assert_eq!(vars(&o, "CONTACT_CLOSEST"), [&Value::Str("cal".into())]);
        assert_eq!(vars(&o, "CONTACT_RANGES"), [&Value::Str("5,50".into())]);
        assert_eq!(
            vars(&o, "CONTACTS_RECAP"),
            [&Value::Str(
                "vname=ben,range=50.00,age=1.00 # vname=cal,range=5.00,age=1.00".into()
            )]
        );
        let o = m.iterate(11.0);
        assert_eq!(
            vars(&o, "CONTACTS_LIST"),
            [&Value::Str("".into())],
            "aged out"
        );
        assert_eq!(
            vars(&o, "CONTACTS_RETIRED"),
            [&Value::Str("cal,ben".into())]
        );
        assert_eq!(vars(&o, "GONE").len(), 2);
    }

    #[test]
    fn lat_lon_reports_and_able_filters() {
        let (mut m, _) = ContactManager::new(
            "abe",
            &lines(&[
                ("disable_var", "XYZ_DISABLE"),
                ("disable_flag", "DIS=$[RECENT_DISABLED]"),
            ]),
        );
        assert!(m.subscriptions().contains(&"XYZ_DISABLE".to_string()));
        m.on_mail(
            "NODE_REPORT",
            &Value::Str("NAME=ben,LAT=1,LON=2,TIME=0".into()),
            "x",
        );
        assert!(m.contacts().is_empty(), "no datum to place it");
        m.set_geodesy(Box::new(|lat, lon| (lon * 10.0, lat * 10.0)));
        m.on_mail(
            "NODE_REPORT",
            &Value::Str("NAME=ben,LAT=1,LON=2,TIME=0".into()),
            "x",
        );
        let c = &m.contacts()["ben"];
        assert_eq!((c.x, c.y), (20.0, 10.0));
        m.on_mail("XYZ_DISABLE", &Value::Str("contact=ben".into()), "x");
        m.on_mail("XYZ_DISABLE", &Value::Str("cal".into()), "x");
        let o = m.iterate(1.0);
        assert_eq!(
            vars(&o, "BHV_ABLE_FILTER"),
            [
                &Value::Str("contact=ben,action=disable".into()),
                &Value::Str("contact=cal,action=disable".into())
            ]
        );
        assert_eq!(
            vars(&o, "DIS"),
            [&Value::Str("ben".into())],
            "bare ids post no flags"
        );
    }

    proptest::proptest! {
        #[test]
        fn mail_and_config_never_panic(
            k in "[a-z_]{1,20}",
            v in "\\PC{0,60}",
            mail in proptest::collection::vec(("[A-Z_]{1,18}", "\\PC{0,80}"), 0..8),
        ) {
            let (mut m, _) = ContactManager::new("abe", &[(k, v.clone())]);
            for (var, val) in &mail {
                m.on_mail(var, &Value::Str(val.clone()), "p");
                m.on_mail("NODE_REPORT", &Value::Str(val.clone()), "p");
                m.on_mail("BCM_ALERT_REQUEST", &Value::Str(val.clone()), "p");
                m.on_mail("BCM_REPORT_REQUEST", &Value::Str(val.clone()), "p");
            }
            m.on_mail("NAV_X", &Value::Double(f64::NAN), "p");
            let _ = m.iterate(1.0);
            let _ = m.iterate(f64::NAN);
        }
    }
}
