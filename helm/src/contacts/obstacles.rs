//! The obstacle manager (pObstacleMgr semantics, spec §8.8.1): a pure core that turns
//! given polygons (`given_obstacle` lines, `GIVEN_OBSTACLE` mail) and clusters of
//! sensed points (`TRACKED_FEATURE`) into convex obstacles, and, once the helm has sent
//! an `OBM_ALERT_REQUEST`, posts a spawn string for each obstacle that comes within the
//! alert range — so the helm spawns one avoidance behaviour per obstacle — and
//! `OBM_RESOLVED = <key>` when an obstacle is forgotten.
//!
//! [`ObstacleManager::new`] reads the configuration lines (in the order given: the
//! reference processes them in the order its config reader delivers them);
//! [`ObstacleManager::on_mail`] takes mail; [`ObstacleManager::iterate`] runs one
//! AppTick at `now` in the order of §8.8.1: memory (stale points, expired or erased
//! obstacles), hulls, ranges, alerts. [`ObstacleManager::startup`] is the `OBM_CONNECT`
//! post.

use std::collections::{BTreeMap, VecDeque};

use super::polygon_ops::convex_hull;
use crate::behaviors::{parse_bool, parse_num};
use crate::engine::Post;
use crate::geometry::angle::project_point;
use crate::geometry::format::parse_polygon;
use crate::geometry::{fmt_num, XYPolygon};
use crate::logic::{FlagSpec, Value};

/// One obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Key (label).
    pub key: String,
    /// The convex polygon (empty until a point obstacle has points).
    pub poly: XYPolygon,
    /// Given as a polygon (not sensed points).
    pub given: bool,
    /// Seconds a given obstacle lives after its last post (−1: forever).
    pub duration: f64,
    /// Time of its last post or point.
    pub tstamp: f64,
    /// Source vehicle of sensed points.
    pub vsource: String,
    points: VecDeque<(f64, f64, f64)>,
    changed: bool,
    range: Option<f64>,
}

impl Obstacle {
    fn new(key: &str, given: bool, now: f64) -> Self {
        Obstacle {
            key: key.to_string(),
            poly: XYPolygon::default(),
            given,
            duration: -1.0,
            tstamp: now,
            vsource: String::new(),
            points: VecDeque::new(),
            changed: true,
            range: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct ObAlert {
    name: String,
    update_var: String,
    range: f64,
}

fn parse_alert(text: &str, default_name: Option<&str>) -> Option<ObAlert> {
    let (mut name, mut var, mut range) = (default_name.map(str::to_string), None, None);
    for part in text.split(',') {
        let (k, v) = part.split_once('=')?;
        let v = v.trim();
        match k.trim().to_lowercase().as_str() {
            "name" => name = Some(v.to_string()),
            "update_var" => var = Some(v.to_string()),
            "alert_range" => range = parse_num(v).filter(|r| *r > 0.0),
            _ => return None,
        }
    }
    let name = name.filter(|n| !n.is_empty())?;
    Some(ObAlert {
        name,
        update_var: var.filter(|v| !v.is_empty())?,
        range: range?,
    })
}

/// How `OBM_DIST_TO_OBJ` is posted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DistPolicy {
    Always,
    Never,
    Close,
}

/// The obstacle manager core (see the module doc).
#[derive(Debug, Clone)]
pub struct ObstacleManager {
    point_var: String,
    alert_range: f64,
    ignore_range: Option<f64>,
    max_pts_per_cluster: usize,
    max_age_per_point: f64,
    post_dist: DistPolicy,
    post_view_polys: bool,
    color: String,
    label_thresh: usize,
    shade_thresh: usize,
    vertex_thresh: usize,
    given_max_duration: Option<f64>,
    general_alert: Option<ObAlert>,
    new_obs_flags: Vec<FlagSpec>,
    mail_flags: Vec<FlagSpec>,
    disable_var: String,
    enable_var: String,
    expunge_var: String,
    lasso: bool,
    lasso_points: u32,
    lasso_radius: f64,
    alert: Option<ObAlert>,
    obstacles: BTreeMap<String, Obstacle>,
    os: Option<(f64, f64)>,
    min_dist_ever: Option<f64>,
    vis_level: (bool, bool, bool),
    pending: Vec<Post>,
    warnings: Vec<String>,
    now: f64,
}

impl ObstacleManager {
    /// A manager from its configuration lines; the warnings name lines it refused.
    pub fn new(lines: &[(String, String)]) -> (ObstacleManager, Vec<String>) {
        let mut m = ObstacleManager {
            point_var: "TRACKED_FEATURE".into(),
            alert_range: 20.0,
            ignore_range: None,
            max_pts_per_cluster: 20,
            max_age_per_point: 20.0,
            post_dist: DistPolicy::Close,
            post_view_polys: true,
            color: "blue".into(),
            label_thresh: 25,
            shade_thresh: 100,
            vertex_thresh: 150,
            given_max_duration: Some(60.0),
            general_alert: None,
            new_obs_flags: Vec::new(),
            mail_flags: Vec::new(),
            disable_var: String::new(),
            enable_var: String::new(),
            expunge_var: String::new(),
            lasso: false,
            lasso_points: 6,
            lasso_radius: 5.0,
            alert: None,
            obstacles: BTreeMap::new(),
            os: None,
            min_dist_ever: None,
            vis_level: (false, false, false),
            pending: Vec::new(),
            warnings: Vec::new(),
            now: 0.0,
        };
        let mut warnings = Vec::new();
        for (k, v) in lines {
            if let Err(e) = m.config_line(&k.to_lowercase(), v.trim()) {
                warnings.push(format!("{k}={v}: {e}"));
            }
        }
        (m, warnings)
    }

    fn config_line(&mut self, key: &str, v: &str) -> Result<(), String> {
        let bad = |w: &str| Err(w.to_string());
        let num = |pred: fn(f64) -> bool| parse_num(v).filter(|d| pred(*d));
        match key {
            "point_var" if !v.is_empty() => self.point_var = v.to_string(),
            "given_obstacle" | "given_obstable" => {
                self.given(v, None, true)?;
            }
            "alert_range" => self.alert_range = num(|d| d > 0.0).ok_or("expected > 0")?,
            "ignore_range" => {
                self.ignore_range = if v.eq_ignore_ascii_case("off") {
                    None
                } else {
                    Some(num(|d| d > 0.0).ok_or("expected > 0 or off")?)
                }
            }
            "max_pts_per_cluster" => {
                self.max_pts_per_cluster = v.parse().map_err(|_| "expected a count")?
            }
            "max_age_per_point" => {
                self.max_age_per_point = num(|d| d > 0.0).ok_or("expected > 0")?
            }
            "post_dist_to_polys" => {
                self.post_dist = match v.to_lowercase().as_str() {
                    "true" => DistPolicy::Always,
                    "false" => DistPolicy::Never,
                    "close" => DistPolicy::Close,
                    _ => return bad("expected true, false or close"),
                }
            }
            "post_view_polys" => {
                self.post_view_polys = parse_bool(v).ok_or("expected true or false")?
            }
            "obstacles_color" => self.color = v.to_string(),
            "poly_label_thresh" => self.label_thresh = v.parse().map_err(|_| "expected a count")?,
            "poly_shade_thresh" => self.shade_thresh = v.parse().map_err(|_| "expected a count")?,
            "poly_vertex_thresh" => {
                self.vertex_thresh = v.parse().map_err(|_| "expected a count")?
            }
            "given_max_duration" => {
                self.given_max_duration = if v.eq_ignore_ascii_case("off") {
                    None
                } else {
                    Some(num(|d| d >= 0.0).ok_or("expected a duration or off")?)
                }
            }
            "general_alert" => {
                let mut a = parse_alert(v, Some("gen_alert")).ok_or("bad general alert")?;
                if !a.name.ends_with('_') {
                    a.name.push('_');
                }
                self.general_alert = Some(a);
            }
            "new_obs_flag" => self
                .new_obs_flags
                .push(FlagSpec::parse(v).map_err(|e| e.to_string())?),
            "mailflag" => self
                .mail_flags
                .push(FlagSpec::parse(v).map_err(|e| e.to_string())?),
            "disable_var" => self.disable_var = v.to_string(),
            "enable_var" => self.enable_var = v.to_string(),
            "expunge_var" => self.expunge_var = v.to_string(),
            "lasso" => self.lasso = parse_bool(v).ok_or("expected true or false")?,
            "lasso_points" => {
                self.lasso_points = v.parse().ok().filter(|n| *n >= 3).ok_or("expected ≥ 3")?
            }
            "lasso_radius" => self.lasso_radius = num(|d| d > 0.0).ok_or("expected > 0")?,
            "apptick"
            | "commstick"
            | "maxapptick"
            | "app_logging"
            | "term_report_interval"
            | "max_appcast_events"
            | "deprecated_ok" => {}
            _ => return bad("unknown parameter"),
        }
        Ok(())
    }

    /// The posts at startup (`OBM_CONNECT = true`).
    pub fn startup(&self) -> Vec<Post> {
        vec![Post::new("OBM_CONNECT", "true")]
    }

    /// The variables the manager subscribes to.
    pub fn subscriptions(&self) -> Vec<String> {
        let mut v = vec![
            "NAV_X".to_string(),
            "NAV_Y".to_string(),
            self.point_var.clone(),
            "GIVEN_OBSTACLE".into(),
            "OBM_ALERT_REQUEST".into(),
        ];
        for x in [&self.disable_var, &self.enable_var, &self.expunge_var] {
            if !x.is_empty() {
                v.push(x.clone());
            }
        }
        v
    }

    /// The obstacles by key.
    pub fn obstacles(&self) -> &BTreeMap<String, Obstacle> {
        &self.obstacles
    }

    /// Run warnings since the last call.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    fn given(&mut self, spec: &str, now: Option<f64>, config: bool) -> Result<(), String> {
        let p = parse_polygon(spec).map_err(|e| e.to_string())?;
        let key = p.obj.label.clone();
        if key.is_empty() {
            return Err("obstacle without a label".into());
        }
        let inactive = p.obj.active == Some(false);
        if !p.is_convex() && !inactive {
            return Err(format!("obstacle {key} is not convex"));
        }
        let duration = match (config, self.given_max_duration, p.obj.duration) {
            (true, _, _) => -1.0,
            (false, Some(max), Some(d)) if max > 0.0 && d > max => {
                return Err(format!("obstacle {key}: duration {d} exceeds {max}"))
            }
            (false, Some(max), None) if max > 0.0 => {
                return Err(format!("obstacle {key}: a duration is needed"))
            }
            (false, _, Some(d)) => d,
            (false, _, None) => -1.0,
        };
        let now = now.unwrap_or(self.now);
        if let Some(o) = self.obstacles.get(&key) {
            if !o.given {
                return Err(format!("key {key} is used by a point obstacle"));
            }
        }
        let new = !self.obstacles.contains_key(&key);
        let o = self
            .obstacles
            .entry(key.clone())
            .or_insert_with(|| Obstacle::new(&key, true, now));
        if o.poly != p {
            o.changed = true;
        }
        o.poly = p;
        o.duration = duration;
        o.tstamp = now;
        if new && !config {
            let mut m: BTreeMap<String, String> = BTreeMap::new();
            m.insert("KEY".into(), key);
            for f in &self.new_obs_flags {
                self.pending.push(Post::new(&f.var, f.render(&mut m)));
            }
        }
        Ok(())
    }

    fn tracked(&mut self, text: &str) -> Result<(), String> {
        let (mut x, mut y, mut key, mut vsource) = (None, None, None, String::new());
        for part in text.split(',') {
            let (k, v) = part.split_once('=').ok_or("expected key=value")?;
            let v = v.trim();
            match k.trim().to_lowercase().as_str() {
                "x" => x = parse_num(v),
                "y" => y = parse_num(v),
                "key" | "label" => key = Some(if v.is_empty() { "generic" } else { v }.to_string()),
                "vsource" => {
                    if v.contains(char::is_whitespace) {
                        return Err("vsource with white space".into());
                    }
                    vsource = v.to_string();
                }
                _ => {}
            }
        }
        let (Some(x), Some(y), Some(key)) = (x, y, key) else {
            return Err("x, y and key are needed".into());
        };
        if let (Some(r), Some((ox, oy))) = (self.ignore_range, self.os) {
            if (x - ox).hypot(y - oy) > r {
                return Ok(());
            }
        }
        let now = self.now;
        let o = self
            .obstacles
            .entry(key.clone())
            .or_insert_with(|| Obstacle::new(&key, false, now));
        if o.given {
            return Err(format!("key {key} is a given obstacle"));
        }
        o.points.push_back((x, y, now));
        while o.points.len() > self.max_pts_per_cluster.max(1) {
            o.points.pop_front();
        }
        o.vsource = vsource;
        o.tstamp = now;
        o.changed = true;
        Ok(())
    }

    /// Handles one piece of mail.
    pub fn on_mail(&mut self, var: &str, value: &Value) {
        let s = match value {
            Value::Str(s) => Some(s.as_str()),
            Value::Double(_) => None,
        };
        let d = match value {
            Value::Double(d) => Some(*d),
            Value::Str(s) => parse_num(s),
        };
        match var {
            "NAV_X" => {
                if let Some(x) = d {
                    self.os = Some((x, self.os.map(|o| o.1).unwrap_or(0.0)));
                }
            }
            "NAV_Y" => {
                if let Some(y) = d {
                    self.os = Some((self.os.map(|o| o.0).unwrap_or(0.0), y));
                }
            }
            "GIVEN_OBSTACLE" => {
                if let Some(s) = s {
                    if let Err(e) = self.given(s, None, false) {
                        self.warnings.push(format!("GIVEN_OBSTACLE: {e}"));
                    }
                    let mut m: BTreeMap<String, String> = BTreeMap::new();
                    for f in &self.mail_flags {
                        self.pending.push(Post::new(&f.var, f.render(&mut m)));
                    }
                }
            }
            "OBM_ALERT_REQUEST" => match s.and_then(|s| parse_alert(s, None)) {
                Some(a) => {
                    self.alert = Some(a);
                    for o in self.obstacles.values_mut() {
                        o.changed = true;
                    }
                }
                None => self
                    .warnings
                    .push(format!("bad OBM_ALERT_REQUEST `{}`", s.unwrap_or(""))),
            },
            v if v == self.point_var => {
                if let Some(s) = s {
                    if let Err(e) = self.tracked(s) {
                        self.warnings.push(format!("{v}: {e}"));
                    }
                }
            }
            v => {
                let action = if v == self.disable_var {
                    "disable"
                } else if v == self.enable_var {
                    "enable"
                } else if v == self.expunge_var {
                    "expunge"
                } else {
                    return;
                };
                let Some(s) = s else {
                    return;
                };
                let t = s.trim();
                let filter = if let Some(src) = t.strip_prefix("vsource=") {
                    format!("vsource={src},action={action}")
                } else {
                    let id = t.strip_prefix("obstacle_id=").unwrap_or(t);
                    if action == "expunge" {
                        self.obstacles.remove(id);
                    }
                    format!("obstacle_id={id},action={action}")
                };
                self.pending.push(Post::new("BHV_ABLE_FILTER", filter));
            }
        }
    }

    fn hull(&self, o: &Obstacle) -> Option<XYPolygon> {
        let pts: Vec<(f64, f64)> = o.points.iter().map(|(x, y, _)| (*x, *y)).collect();
        if pts.is_empty() {
            return None;
        }
        let n = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
        let radial = |r: f64, k: u32| {
            let v: Vec<(f64, f64)> = (0..k)
                .map(|i| {
                    let (x, y) = project_point(360.0 * f64::from(i) / f64::from(k), r, mx, my);
                    ((x * 100.0).round() / 100.0, (y * 100.0).round() / 100.0)
                })
                .collect();
            XYPolygon::from_points(&v)
        };
        let mut p = if self.lasso {
            radial(self.lasso_radius, self.lasso_points)
        } else {
            let h = XYPolygon::from_points(&convex_hull(&pts)?);
            if h.is_convex() {
                h
            } else {
                let r = pts
                    .iter()
                    .map(|p| (p.0 - mx).hypot(p.1 - my))
                    .fold(0.5, f64::max);
                radial(r, 8)
            }
        };
        p.obj.label = format!("obmgr_{}", o.key);
        Some(p)
    }

    fn view(&self, o: &Obstacle) -> String {
        let mut p = o.poly.clone();
        if !p.obj.label.starts_with("obmgr_") && !o.given {
            p.obj.label = format!("obmgr_{}", o.key);
        }
        p.obj.edge_color = Some(self.color.clone());
        p.obj.vertex_color = Some(self.color.clone());
        p.obj.fill_color = Some(self.color.clone());
        p.obj.fill_transparency = Some(0.15);
        p.obj.vertex_size = Some(3.0);
        let (no_label, no_fill, no_vertex) = self.vis_level;
        if no_label {
            p.obj.label_color = Some("invisible".into());
        }
        if no_fill {
            p.obj.fill_color = None;
        }
        if no_vertex {
            p.obj.vertex_size = Some(0.0);
        }
        p.spec()
    }

    /// One AppTick at `now` (see the module doc).
    pub fn iterate(&mut self, now: f64) -> Vec<Post> {
        self.now = now;
        let mut out = std::mem::take(&mut self.pending);
        // 1. Memory.
        let max_age = self.max_age_per_point;
        let mut gone: Vec<String> = Vec::new();
        for (k, o) in &mut self.obstacles {
            if !o.given {
                let before = o.points.len();
                o.points.retain(|(_, _, t)| now - t <= max_age);
                if o.points.len() != before {
                    o.changed = true;
                }
            }
            let expired = o.given && o.duration >= 0.0 && now - o.tstamp > o.duration;
            let empty = !o.given && o.points.is_empty();
            let inactive = o.poly.obj.active == Some(false);
            if expired || empty || inactive {
                gone.push(k.clone());
            }
        }
        for k in gone {
            if let Some(o) = self.obstacles.remove(&k) {
                if self.post_view_polys {
                    let mut p = o.poly.clone();
                    if p.obj.label.is_empty() {
                        p.obj.label = format!("obmgr_{k}");
                    }
                    out.push(Post::new("VIEW_POLYGON", p.spec_inactive()));
                }
                out.push(Post::new("OBM_RESOLVED", k));
            }
        }
        // 2. Hulls and visuals.
        let n = self.obstacles.len();
        let level = (
            n > self.label_thresh,
            n > self.shade_thresh,
            n > self.vertex_thresh,
        );
        let redraw_all = level != self.vis_level;
        self.vis_level = level;
        let keys: Vec<String> = self.obstacles.keys().cloned().collect();
        for k in keys {
            let Some(o) = self.obstacles.get(&k) else {
                continue;
            };
            let mut draw = redraw_all || o.changed;
            if !o.given && (o.changed || redraw_all) {
                if let Some(h) = self.hull(o) {
                    let same = h.spec_prec(1) == o.poly.spec_prec(1);
                    if let Some(o) = self.obstacles.get_mut(&k) {
                        if same && !redraw_all {
                            o.changed = false;
                            draw = false;
                        }
                        o.poly = h;
                    }
                }
            }
            if draw && self.post_view_polys {
                if let Some(o) = self.obstacles.get(&k) {
                    out.push(Post::new("VIEW_POLYGON", self.view(o)));
                }
            }
        }
        // 3. Ranges.
        if let Some((x, y)) = self.os {
            let alert_range = self
                .alert
                .as_ref()
                .map(|a| a.range)
                .unwrap_or(self.alert_range);
            for o in self.obstacles.values_mut() {
                if !o.poly.is_convex() {
                    continue;
                }
                let r = if o.poly.contains(x, y) {
                    0.0
                } else {
                    o.poly.dist_to_poly(x, y).unwrap_or(f64::INFINITY)
                };
                if self.min_dist_ever.is_none_or(|m| r < m) {
                    self.min_dist_ever = Some(r);
                    out.push(Post::new("OBM_MIN_DIST_EVER", r));
                }
                if o.range.is_some_and(|p| p > alert_range) && r <= alert_range {
                    o.changed = true;
                }
                o.range = Some(r);
            }
        }
        // 4. Alerts.
        let Some(alert) = self.alert.clone() else {
            return out;
        };
        for o in self.obstacles.values_mut() {
            let Some(r) = o.range.filter(|_| o.poly.is_convex()) else {
                continue;
            };
            let close = r <= alert.range;
            if self.post_dist == DistPolicy::Always
                || (self.post_dist == DistPolicy::Close && close)
            {
                out.push(Post::new(
                    "OBM_DIST_TO_OBJ",
                    format!("{},{}", o.key.to_uppercase(), fmt_num(r, 1)),
                ));
            }
            if !o.changed {
                continue;
            }
            o.changed = false;
            let mut body = format!("poly={},label={}", o.poly.spec_pts_only(5), o.key);
            if !o.vsource.is_empty() {
                body.push_str(&format!(",vsource={}", o.vsource));
            }
            if close {
                out.push(Post::new(
                    &alert.update_var,
                    format!("name={}{}#{body}#id={}", alert.name, o.key, o.key),
                ));
            }
            if let Some(g) = &self.general_alert {
                if r <= g.range {
                    out.push(Post::new(
                        &g.update_var,
                        format!("name={}{}#{body}#id={}", g.name, o.key, o.key),
                    ));
                }
            }
        }
        out
    }
}

/// The `pts={...}` part of a polygon spec.
trait PtsOnly {
    fn spec_pts_only(&self, prec: usize) -> String;
}

impl PtsOnly for XYPolygon {
    fn spec_pts_only(&self, prec: usize) -> String {
        let pts: Vec<String> = self
            .vertices()
            .iter()
            .map(|v| format!("{},{}", fmt_num(v.x, prec), fmt_num(v.y, prec)))
            .collect();
        format!("pts={{{}}}", pts.join(":"))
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

    fn vars<'a>(posts: &'a [Post], var: &str) -> Vec<&'a Value> {
        posts
            .iter()
            .filter(|p| p.var == var)
            .map(|p| &p.value)
            .collect()
    }

    fn s(v: &str) -> Value {
        Value::Str(v.into())
    }

    #[test]
    fn s1_alpha_obsavoid_alert() {
        let (mut m, w) = ObstacleManager::new(&lines(&[(
            "given_obstacle",
            "pts={50,-100:50,-120:80,-120:80,-100},label=one",
        )]));
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(m.startup()[0].var, "OBM_CONNECT");
        m.on_mail("NAV_X", &Value::Double(0.0));
        m.on_mail("NAV_Y", &Value::Double(-110.0));
        let o = m.iterate(1.0);
        assert!(vars(&o, "OBSTACLE_ALERT").is_empty(), "no request yet");
        assert_eq!(vars(&o, "OBM_MIN_DIST_EVER"), [&Value::Double(50.0)]);
        m.on_mail(
            "OBM_ALERT_REQUEST",
            &s("name=avd_obs,update_var=OBSTACLE_ALERT,alert_range=40"),
        );
        let o = m.iterate(2.0);
        assert!(vars(&o, "OBSTACLE_ALERT").is_empty(), "50 m > 40 m");
        m.on_mail("NAV_X", &Value::Double(15.0));
        let o = m.iterate(3.0);
        assert_eq!(
            vars(&o, "OBSTACLE_ALERT"),
            [&s(
                "name=avd_obsone#poly=pts={50,-100:50,-120:80,-120:80,-100},label=one#id=one"
            )]
        );
        assert_eq!(vars(&o, "OBM_DIST_TO_OBJ"), [&s("ONE,35")]);
        assert!(
            vars(&m.iterate(4.0), "OBSTACLE_ALERT").is_empty(),
            "once per entry"
        );
    }

    #[test]
    fn given_mail_durations_and_resolution() {
        let (mut m, _) = ObstacleManager::new(&lines(&[("new_obs_flag", "NEW=$[KEY]")]));
        m.on_mail("GIVEN_OBSTACLE", &s("pts={0,0:10,0:10,10:0,10},label=a"));
        assert_eq!(m.take_warnings().len(), 1, "duration needed from mail");
        m.on_mail(
            "GIVEN_OBSTACLE",
            &s("pts={0,0:10,0:10,10:0,10},label=a,duration=30"),
        );
        let o = m.iterate(1.0);
        assert_eq!(vars(&o, "NEW"), [&s("a")]);
        assert!(vars(&o, "VIEW_POLYGON").len() == 1);
        let o = m.iterate(40.0);
        assert_eq!(vars(&o, "OBM_RESOLVED"), [&s("a")], "expired");
        m.on_mail(
            "GIVEN_OBSTACLE",
            &s("pts={0,0:10,0:10,10:0,10},label=b,duration=30"),
        );
        m.iterate(41.0);
        m.on_mail(
            "GIVEN_OBSTACLE",
            &s("pts={0,0:9,0:0,9},active=false,label=b,duration=0"),
        );
        assert_eq!(vars(&m.iterate(42.0), "OBM_RESOLVED"), [&s("b")], "erased");
    }

    #[test]
    fn tracked_points_make_hulls() {
        let (mut m, _) = ObstacleManager::new(&lines(&[("max_age_per_point", "5")]));
        for (x, y) in [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (2.0, 2.0)] {
            m.on_mail(
                "TRACKED_FEATURE",
                &s(&format!("x={x},y={y},key=rock,vsource=abe")),
            );
        }
        m.on_mail("TRACKED_FEATURE", &s("x=1,key=rock"));
        assert_eq!(m.take_warnings().len(), 1);
        m.on_mail("NAV_X", &Value::Double(10.0));
        m.on_mail("NAV_Y", &Value::Double(2.0));
        m.on_mail(
            "OBM_ALERT_REQUEST",
            &s("name=avd_,update_var=OBS,alert_range=10"),
        );
        let o = m.iterate(1.0);
        let p = &m.obstacles()["rock"].poly;
        assert_eq!(p.len(), 4);
        assert_eq!(p.obj.label, "obmgr_rock");
        let a = vars(&o, "OBS");
        assert!(
            matches!(a[0], Value::Str(t) if t.starts_with("name=avd_rock#poly=pts={") && t.ends_with(",label=rock,vsource=abe#id=rock")),
            "{a:?}"
        );
        let o = m.iterate(7.0);
        assert_eq!(vars(&o, "OBM_RESOLVED"), [&s("rock")], "points aged out");
    }

    proptest::proptest! {
        #[test]
        fn mail_and_config_never_panic(
            k in "[a-z_]{1,20}",
            v in "\\PC{0,60}",
            mail in proptest::collection::vec("\\PC{0,80}", 0..8),
        ) {
            let (mut m, _) = ObstacleManager::new(&[(k, v)]);
            for val in &mail {
                for var in ["GIVEN_OBSTACLE", "TRACKED_FEATURE", "OBM_ALERT_REQUEST", "NAV_Y"] {
                    m.on_mail(var, &Value::Str(val.clone()));
                }
            }
            let _ = m.iterate(1.0);
            let _ = m.iterate(100.0);
            let _ = crate::contacts::ObstacleField::parse(&mail.join("\n"));
        }
    }
}
