//! The ownship/obstacle model shared by the obstacle behaviours (spec §8.8.2, §8.8.3;
//! MOOS-IvP `ObShipModel`, `ObShipModelV24`), and the flag and visual bookkeeping both
//! behaviours share.
//!
//! Configuration: the obstacle ("gut") polygon, `allowable_ttc` (20 s),
//! `min_util_cpa_dist` (8), `max_util_cpa_dist` (16), `pwt_inner_dist` (10),
//! `pwt_outer_dist` (50), `completed_dist` (50). The orderings inner ≤ outer ≤
//! completed and min ≤ max are kept by moving the other value, and are configuration
//! errors only when the other value was itself set explicitly. The objective functions
//! refuse to initialise unless `min_util_cpa_dist`, `max_util_cpa_dist` and
//! `allowable_ttc` were set explicitly ([`ObstacleModel::explicit`]).
//!
//! [`ObstacleModel::update`] takes ownship's pose and derives: the range (0 inside the
//! obstacle, else the distance to its edges); the "flex" distances (the util distances,
//! shrunk to `range − 1` when ownship is that close); the two buffer polygons (the
//! obstacle grown by the flex distances, with corner arcs every `arc_step` degrees);
//! the bearing extents of the obstacle and of the outer buffer; the obstacle centre
//! (bounding-box centre), its bearing and relative bearing; the passing side (`star`
//! when the centre is on ownship's starboard bow or quarter, `port` on the other side)
//! and the basin boundary headings θ_w, θ_b of the V21 objective.

use std::collections::{BTreeMap, BTreeSet};

use super::{parse_num, BehaviorCore};
use crate::contacts::polygon_ops::{
    bbox_center, bearing_extent, dist_to_open_edges, expand_polygon, in_arc, in_smaller_arc,
    poly_aft,
};
use crate::geometry::angle::{angle360, rel_ang};
use crate::geometry::format::parse_polygon;
use crate::geometry::XYPolygon;
use crate::logic::{FlagSpec, InfoBuffer};

/// Which side of the obstacle ownship passes (where the obstacle centre is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    /// Obstacle centre on ownship's port side.
    Port,
    /// Obstacle centre on ownship's starboard side.
    Star,
    /// Dead ahead or astern.
    #[default]
    None,
}

impl Side {
    /// `port`, `star` or `n/a`.
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Port => "port",
            Side::Star => "star",
            Side::None => "n/a",
        }
    }
}

/// The ownship/obstacle model (see the module doc).
#[derive(Debug, Clone)]
pub struct ObstacleModel {
    gut: XYPolygon,
    /// Seconds ownship may be from hitting the outer buffer before it matters.
    pub allowable_ttc: f64,
    /// CPA distance of zero utility.
    pub min_util_cpa: f64,
    /// CPA distance of full utility.
    pub max_util_cpa: f64,
    /// Range of full relevance.
    pub pwt_inner_dist: f64,
    /// Range of zero relevance.
    pub pwt_outer_dist: f64,
    /// Range beyond which the obstacle is resolved.
    pub completed_dist: f64,
    set: BTreeSet<&'static str>,
    arc_step: f64,
    pose: Option<(f64, f64, f64)>,
    range: f64,
    min_flex: f64,
    max_flex: f64,
    buff_min: XYPolygon,
    buff_max: XYPolygon,
    gut_ext: Option<(f64, f64, f64, f64)>,
    buff_ext: Option<(f64, f64, f64, f64)>,
    obcent_bng: f64,
    obcent_relbng: f64,
    side: Side,
    theta_b: f64,
    expand_failed: bool,
}

impl ObstacleModel {
    /// Defaults, with buffer corner arcs every `arc_step` degrees.
    pub fn new(arc_step: f64) -> Self {
        ObstacleModel {
            gut: XYPolygon::default(),
            allowable_ttc: 20.0,
            min_util_cpa: 8.0,
            max_util_cpa: 16.0,
            pwt_inner_dist: 10.0,
            pwt_outer_dist: 50.0,
            completed_dist: 50.0,
            set: BTreeSet::new(),
            arc_step,
            pose: None,
            range: -1.0,
            min_flex: 8.0,
            max_flex: 16.0,
            buff_min: XYPolygon::default(),
            buff_max: XYPolygon::default(),
            gut_ext: None,
            buff_ext: None,
            obcent_bng: -1.0,
            obcent_relbng: -1.0,
            side: Side::None,
            theta_b: -1.0,
            expand_failed: false,
        }
    }

    /// Sets the obstacle polygon from its spec; it must be convex.
    pub fn set_gut(&mut self, spec: &str) -> Result<(), String> {
        let p = parse_polygon(spec).map_err(|e| e.to_string())?;
        if !p.is_convex() {
            return Err("obstacle is not convex".into());
        }
        self.gut = p;
        self.set.insert("gut_poly");
        Ok(())
    }

    /// The obstacle polygon.
    pub fn gut(&self) -> &XYPolygon {
        &self.gut
    }

    /// The inner buffer (obstacle grown by the flex min util distance).
    pub fn buff_min(&self) -> &XYPolygon {
        &self.buff_min
    }

    /// The outer buffer (obstacle grown by the flex max util distance).
    pub fn buff_max(&self) -> &XYPolygon {
        &self.buff_max
    }

    /// The obstacle's label (its id when spawned by the obstacle manager).
    pub fn label(&self) -> &str {
        &self.gut.obj.label
    }

    /// Applies one model parameter; `None` if `param` is not one, `Some(Err)` on a bad
    /// value or a conflict with an explicitly set value.
    pub fn set_param(&mut self, param: &str, value: &str) -> Option<Result<(), String>> {
        let v = value.trim();
        let num = || {
            parse_num(v)
                .filter(|d| *d >= 0.0)
                .ok_or_else(|| format!("{param} must be a non-negative number"))
        };
        Some(match param {
            "polygon" | "poly" => self.set_gut(v),
            "allowable_ttc" => num().map(|d| {
                self.allowable_ttc = d;
                self.set.insert("allowable_ttc");
            }),
            "min_util_cpa_dist" => num().and_then(|d| self.set_min_util(d)),
            "max_util_cpa_dist" => num().and_then(|d| self.set_max_util(d)),
            "pwt_inner_dist" => num().and_then(|d| self.set_inner(d)),
            "pwt_outer_dist" => num().and_then(|d| self.set_outer(d)),
            "completed_dist" => num().and_then(|d| self.set_completed(d)),
            _ => return None,
        })
    }

    fn conflict(&self, other: &str, msg: &str) -> Result<(), String> {
        if self.set.contains(other) {
            Err(msg.to_string())
        } else {
            Ok(())
        }
    }

    fn set_min_util(&mut self, d: f64) -> Result<(), String> {
        self.min_util_cpa = d;
        self.set.insert("min_util_cpa");
        if self.max_util_cpa < d {
            self.max_util_cpa = d;
            return self.conflict("max_util_cpa", "min_util_cpa must be <= max_util_cpa");
        }
        Ok(())
    }

    fn set_max_util(&mut self, d: f64) -> Result<(), String> {
        self.max_util_cpa = d;
        self.set.insert("max_util_cpa");
        if self.min_util_cpa > d {
            self.min_util_cpa = d;
            return self.conflict("min_util_cpa", "max_util_cpa must be >= min_util_cpa");
        }
        Ok(())
    }

    fn set_inner(&mut self, d: f64) -> Result<(), String> {
        self.pwt_inner_dist = d;
        self.set.insert("pwt_inner_dist");
        if self.pwt_outer_dist < d {
            self.pwt_outer_dist = d;
            self.conflict("pwt_outer_dist", "pwt_inner_dist must be <= pwt_outer_dist")?;
        }
        if self.completed_dist < d {
            self.completed_dist = d;
            self.conflict("completed_dist", "pwt_inner_dist must be <= completed_dist")?;
        }
        Ok(())
    }

    fn set_outer(&mut self, d: f64) -> Result<(), String> {
        self.pwt_outer_dist = d;
        self.set.insert("pwt_outer_dist");
        if self.pwt_inner_dist > d {
            self.pwt_inner_dist = d;
            self.conflict("pwt_inner_dist", "pwt_outer_dist must be >= pwt_inner_dist")?;
        }
        if self.completed_dist < d {
            self.completed_dist = d;
            self.conflict("completed_dist", "pwt_outer_dist must be <= completed_dist")?;
        }
        Ok(())
    }

    fn set_completed(&mut self, d: f64) -> Result<(), String> {
        self.completed_dist = d;
        self.set.insert("completed_dist");
        if self.pwt_inner_dist > d {
            self.pwt_inner_dist = d;
            self.conflict("pwt_inner_dist", "completed_dist must be >= pwt_inner_dist")?;
        }
        if self.pwt_outer_dist > d {
            self.pwt_outer_dist = d;
            self.conflict("pwt_outer_dist", "completed_dist must be >= pwt_outer_dist")?;
        }
        Ok(())
    }

    /// The util distances and `allowable_ttc` were all set explicitly (else the
    /// objective refuses to initialise). Returns the first missing one.
    pub fn explicit(&self) -> Result<(), &'static str> {
        for (k, name) in [
            ("min_util_cpa", "min_util_cpa is not set"),
            ("max_util_cpa", "max_util_cpa is not set"),
            ("allowable_ttc", "allowable_ttc is not set"),
        ] {
            if !self.set.contains(k) {
                return Err(name);
            }
        }
        Ok(())
    }

    /// Refreshes the dynamic state for ownship at `(x, y)` heading `h`. False if there
    /// is no convex obstacle or a buffer could not be built.
    pub fn update(&mut self, x: f64, y: f64, h: f64) -> bool {
        self.pose = Some((x, y, angle360(h)));
        if !self.gut.is_convex() {
            return false;
        }
        self.range = if self.gut.contains(x, y) {
            0.0
        } else {
            self.gut.dist_to_poly(x, y).unwrap_or(0.0)
        };
        let flex = |d: f64, r: f64| if r < d + 1.0 { (r - 1.0).max(0.0) } else { d };
        self.min_flex = flex(self.min_util_cpa, self.range);
        self.max_flex = flex(self.max_util_cpa, self.range);
        let label = self.gut.obj.label.clone();
        let grow = |d: f64| expand_polygon(&self.gut, d, self.arc_step, 1.0);
        match (grow(self.min_flex), grow(self.max_flex)) {
            (Some(mut a), Some(mut b)) => {
                a.obj.label = format!("{label}_buff_min");
                b.obj.label = format!("{label}_buff_max");
                self.buff_min = a;
                self.buff_max = b;
                self.expand_failed = false;
            }
            _ => {
                self.expand_failed = true;
                return false;
            }
        }
        if let Some(e) = bearing_extent(&self.gut, x, y) {
            self.gut_ext = Some(e);
        }
        if let Some(e) = bearing_extent(&self.buff_max, x, y) {
            self.buff_ext = Some(e);
        }
        let (cx, cy) = bbox_center(&self.gut);
        let h = angle360(h);
        self.obcent_bng = rel_ang(x, y, cx, cy);
        self.obcent_relbng = angle360(self.obcent_bng - h);
        self.side = if self.obcent_relbng > 0.0 && self.obcent_relbng < 180.0 {
            Side::Star
        } else if self.obcent_relbng > 180.0 {
            Side::Port
        } else {
            Side::None
        };
        let h180 = angle360(h + 180.0);
        self.theta_b = match self.side {
            Side::None => -1.0,
            s => {
                let w = angle360(if s == Side::Port {
                    self.obcent_bng - 90.0
                } else {
                    self.obcent_bng + 90.0
                });
                if in_smaller_arc(self.obcent_bng, w, h180) {
                    w
                } else {
                    h180
                }
            }
        };
        true
    }

    /// A buffer polygon could not be built at the last update ("Failed Expand").
    pub fn expand_failed(&self) -> bool {
        self.expand_failed
    }

    /// The model is consistent and has a pose.
    pub fn is_valid(&self) -> bool {
        self.pwt_outer_dist >= self.pwt_inner_dist
            && self.completed_dist >= self.pwt_outer_dist
            && self.max_util_cpa >= self.min_util_cpa
            && self.gut.is_convex()
            && self.buff_min.is_convex()
            && self.buff_max.is_convex()
            && self.pose.is_some()
            && !self.expand_failed
    }

    /// Ownship's pose at the last update.
    pub fn pose(&self) -> (f64, f64, f64) {
        self.pose.unwrap_or_default()
    }

    /// Range to the obstacle (0 inside).
    pub fn range(&self) -> f64 {
        self.range
    }

    /// The flex min/max util distances.
    pub fn flex(&self) -> (f64, f64) {
        (self.min_flex, self.max_flex)
    }

    /// Ownship is inside the obstacle.
    pub fn ownship_in_obstacle(&self) -> bool {
        let (x, y, _) = self.pose();
        self.gut.contains(x, y)
    }

    /// Bearing from ownship to the obstacle centre.
    pub fn obcent_bng(&self) -> f64 {
        self.obcent_bng
    }

    /// Relative bearing of the obstacle centre.
    pub fn obcent_relbng(&self) -> f64 {
        self.obcent_relbng
    }

    /// The passing side.
    pub fn side(&self) -> Side {
        self.side
    }

    /// The obstacle's bearing extent `(bmin, bmax, dmin, dmax)`.
    pub fn gut_extent(&self) -> Option<(f64, f64, f64, f64)> {
        self.gut_ext
    }

    /// 0 beyond the outer distance, 1 inside the inner one, linear between.
    pub fn range_relevance(&self) -> f64 {
        if self.pwt_outer_dist < self.pwt_inner_dist || self.range >= self.pwt_outer_dist {
            return 0.0;
        }
        if self.range <= self.pwt_inner_dist {
            return 1.0;
        }
        let d = self.pwt_outer_dist - self.pwt_inner_dist;
        if d <= 0.0 {
            0.0
        } else {
            (self.pwt_outer_dist - self.range) / d
        }
    }

    /// Every obstacle vertex is more than 20° abaft ownship's beam.
    pub fn obstacle_aft(&self) -> bool {
        let (x, y, h) = self.pose();
        poly_aft(&self.gut, x, y, h, 20.0)
    }

    /// Heading `h` turns across to the far side of the obstacle (the V21 "basin
    /// major" arc from θ_b to the centre bearing, or the reverse for a starboard pass).
    pub fn in_basin_major(&self, h: f64) -> bool {
        match self.side {
            Side::Port => in_arc(h, self.theta_b, self.obcent_bng),
            Side::Star => in_arc(h, self.obcent_bng, self.theta_b),
            Side::None => false,
        }
    }

    /// Heading `h` is outside the outer buffer's bearing extent.
    pub fn in_plat_major(&self, h: f64) -> bool {
        match self.buff_ext {
            Some((lo, hi, _, _)) => !in_arc(h, lo, hi),
            None => false,
        }
    }

    /// Fast enough to reach the obstacle within `allowable_ttc` and aimed inside its
    /// bearing extent.
    pub fn in_basin_minor(&self, h: f64, v: f64) -> bool {
        if self.allowable_ttc <= 0.0 {
            return false;
        }
        let Some((lo, hi, d1, d2)) = self.gut_ext else {
            return false;
        };
        v > d1.max(d2) / self.allowable_ttc && in_arc(h, lo, hi)
    }

    /// Too slow to reach the outer buffer within `allowable_ttc` (distance measured to
    /// the buffer's edges without its closing edge, as the reference does).
    pub fn in_plat_minor(&self, v: f64) -> bool {
        let (x, y, _) = self.pose();
        v < dist_to_open_edges(&self.buff_max, x, y) / self.allowable_ttc
    }
}

/// Range flags (`rng_flag = [<N ]VAR=VAL`) and CPA flags with the CPA event detector
/// shared by the obstacle behaviours.
#[derive(Debug, Clone, Default)]
pub struct ObstacleFlags {
    rng: Vec<(f64, FlagSpec)>,
    cpa: Vec<FlagSpec>,
    cpa_sofar: f64,
    fpa_sofar: f64,
    closing: bool,
    cpa_ever: f64,
    /// The value of the `CPA` macro: this encounter's minimum while posting CPA flags,
    /// else the minimum range ever.
    pub cpa_reported: f64,
    started: bool,
}

impl ObstacleFlags {
    /// Adds a `rng_flag`; the threshold (`<N `) is optional.
    pub fn add_range_flag(&mut self, text: &str) -> bool {
        let t = text.trim();
        let (thresh, rest) = match t.strip_prefix('<') {
            Some(r) => {
                let (n, rest) = r.split_once(' ').unwrap_or((r, ""));
                match parse_num(n) {
                    Some(v) => (v, rest),
                    None => return false,
                }
            }
            None => (-1.0, t),
        };
        match FlagSpec::parse(rest) {
            Ok(f) => {
                self.rng.push((thresh, f));
                true
            }
            Err(_) => false,
        }
    }

    /// Adds a `cpa_flag`.
    pub fn add_cpa_flag(&mut self, text: &str) -> bool {
        match FlagSpec::parse(text) {
            Ok(f) => {
                self.cpa.push(f);
                true
            }
            Err(_) => false,
        }
    }

    /// Tracks the range and posts the range flags (every iteration while in range) and
    /// the CPA flags (when a closing range rises more than 1 m above its minimum, within
    /// `pwt_outer`).
    pub fn handle(
        &mut self,
        core: &mut BehaviorCore,
        info: &InfoBuffer,
        range: f64,
        pwt_outer: f64,
        macros: &dyn Fn(&str, f64) -> Option<String>,
    ) {
        if !self.started || range < self.cpa_ever {
            self.cpa_ever = range;
        }
        self.cpa_reported = self.cpa_ever;
        let due: Vec<FlagSpec> = self
            .rng
            .iter()
            .filter(|(t, _)| *t <= 0.0 || range < *t)
            .map(|(_, f)| f.clone())
            .collect();
        let cpa_ever = self.cpa_ever;
        core.post_flags(&due, false, info, &|n| macros(n, cpa_ever));
        if !self.started {
            self.cpa_sofar = range;
            self.fpa_sofar = range;
            self.started = true;
        }
        let mut event = false;
        if self.closing {
            self.cpa_sofar = self.cpa_sofar.min(range);
            if range > self.cpa_sofar + 1.0 {
                self.closing = false;
                event = true;
                self.fpa_sofar = range;
            }
        } else {
            self.fpa_sofar = self.fpa_sofar.max(range);
            if range < self.fpa_sofar - 1.0 {
                self.closing = true;
                self.cpa_sofar = range;
            }
        }
        if event && range < pwt_outer {
            let c = self.cpa_sofar;
            core.post_flags(&self.cpa, true, info, &|n| macros(n, c));
        }
    }
}

/// `visual_hints = key=value, ...`, kept by key and applied to drawings by prefix.
#[derive(Debug, Clone, Default)]
pub struct Hints(BTreeMap<String, String>);

impl Hints {
    /// Defaults given as `(key, value)` pairs.
    pub fn with(defaults: &[(&str, &str)]) -> Self {
        Hints(
            defaults
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        )
    }

    /// Parses `k=v, k=v`; false if an entry is not `k=v`.
    pub fn set(&mut self, text: &str) -> bool {
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((k, v)) = part.split_once('=') else {
                return false;
            };
            self.0.insert(k.trim().to_lowercase(), v.trim().to_string());
        }
        true
    }

    /// Sets one hint.
    pub fn put(&mut self, key: &str, value: &str) {
        self.0.insert(key.to_string(), value.to_string());
    }

    /// Applies the hints named `<prefix><object param>` to `poly` (colours, sizes,
    /// transparency; `off` colours are left out).
    pub fn apply(&self, poly: &mut XYPolygon, prefix: &str) {
        for (k, v) in &self.0 {
            let Some(param) = k.strip_prefix(prefix) else {
                continue;
            };
            if v.eq_ignore_ascii_case("off") {
                continue;
            }
            let _ = poly.obj.set_param(param, v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> ObstacleModel {
        let mut m = ObstacleModel::new(10.0);
        m.set_gut("pts={50,-100:50,-120:80,-120:80,-100},label=one")
            .unwrap();
        for (p, v) in [
            ("min_util_cpa_dist", "8"),
            ("max_util_cpa_dist", "16"),
            ("allowable_ttc", "20"),
            ("pwt_outer_dist", "40"),
            ("pwt_inner_dist", "10"),
            ("completed_dist", "60"),
        ] {
            m.set_param(p, v).unwrap().unwrap();
        }
        m
    }

    #[test]
    fn ordering_rules() {
        let mut m = ObstacleModel::new(10.0);
        assert!(
            m.set_param("pwt_inner_dist", "70").unwrap().is_ok(),
            "outer not set: moved"
        );
        assert_eq!((m.pwt_outer_dist, m.completed_dist), (70.0, 70.0));
        assert!(
            m.set_param("pwt_outer_dist", "20").unwrap().is_err(),
            "inner was set"
        );
        assert!(m.explicit().is_err());
        assert!(m
            .set_param("polygon", "pts={0,0:10,10:10,0:0,10}")
            .unwrap()
            .is_err());
        assert!(m.set_param("bogus", "1").is_none());
    }

    #[test]
    fn dynamic_state() {
        let mut m = model();
        assert!(m.explicit().is_ok());
        // Ownship west of the obstacle heading east, centre (65,-110) dead ahead-ish.
        assert!(m.update(0.0, -105.0, 90.0));
        assert!(m.is_valid());
        assert!((m.range() - 50.0).abs() < 1e-9);
        assert_eq!(m.flex(), (8.0, 16.0));
        assert_eq!(m.side(), Side::Star, "centre slightly to starboard");
        assert_eq!(m.range_relevance(), 0.0);
        assert!(m.update(25.0, -105.0, 90.0));
        assert!((m.range_relevance() - 0.5).abs() < 1e-9);
        // Straight at it: inside the extent; far off to the north: outside.
        assert!(!m.in_plat_major(90.0));
        assert!(m.in_plat_major(0.0));
        assert!(m.in_basin_minor(90.0, 5.0));
        assert!(!m.in_basin_minor(90.0, 0.1));
        // Close in, the flex distances shrink.
        assert!(m.update(45.0, -110.0, 90.0));
        assert_eq!(m.flex(), (4.0, 4.0));
        assert!(m.buff_max().contains(47.0, -110.0));
        assert!(!m.obstacle_aft());
        assert!(m.update(100.0, -110.0, 90.0));
        assert!(m.obstacle_aft());
    }

    #[test]
    fn flags() {
        let mut f = ObstacleFlags::default();
        assert!(f.add_range_flag("<20 NEAR = $[RNG]"));
        assert!(f.add_range_flag("ALWAYS = 1"));
        assert!(!f.add_range_flag("<x NEAR = 1"));
        assert!(f.add_cpa_flag("CPA = $[CPA]"));
        let d: crate::ivp::Domain = "course:0:359:360 speed:0:4:21".parse().unwrap();
        let mut core = BehaviorCore::new("BHV_AvoidObstacleV21", &d, &["course", "speed"]);
        let info = InfoBuffer::new(0.0);
        let mut cpa = None;
        for r in [30.0, 25.0, 18.0, 12.0, 10.0, 13.0] {
            core.posts.clear();
            f.handle(&mut core, &info, r, 40.0, &|n, c| match n {
                "RNG" => Some(r.to_string()),
                "CPA" => Some(c.to_string()),
                _ => None,
            });
            if let Some(p) = core.posts.iter().find(|p| p.var == "CPA") {
                cpa = Some(p.value.clone());
            }
        }
        assert_eq!(cpa, Some(crate::logic::Value::Double(10.0)));
        assert!(core.posts.iter().any(|p| p.var == "NEAR"));
    }
}
