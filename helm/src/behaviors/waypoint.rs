//! BHV_Waypoint: traverse a list of waypoints (spec §8.1, MOOS-IvP `BHV_Waypoint` and
//! `WaypointEngine`).
//!
//! [`WaypointEngine`] holds the list and the capture logic (capture radius, slip radius,
//! capture line, order, repeats). [`Waypoint`] reads nav, steps the engine, computes the
//! track point (lead, lead damper, lead-to-start), posts the reports (`WPT_STAT`,
//! `WPT_INDEX`, `CYCLE_INDEX`, `WPT_ODO`, wpt/cycle flags, `VIEW_*`) and builds the
//! objective: a course ZAIC (bearing to the track point, plus a small keep-your-heading
//! bonus, components summed) coupled 50/50 (by default) with a speed ZAIC.
//!
//! Also built: `ipf_type = zaic_spd` (speed by ZAIC_SPD), `end_spd` (slow down over the
//! last stretch of the path), `greedy_tour` (nearest-neighbour reordering from the
//! current position at the next run), `lead_condition`, `reset_on_idle`,
//! `wpt_dist_to_prev` / `wpt_dist_to_next`.
//!
//! Cost: the `VIEW_SEGLIST` / `VIEW_POINT` specs repeat the same text for many
//! iterations, so each is kept with the inputs it was made from (`SpecCache`) and
//! rebuilt only when one of them changes; the speed ZAIC is kept while the cruise speed
//! is unchanged; and the course ZAIC's pieces are coupled straight from the fitted
//! segments, in reused buffers, without making a course function first. The posts
//! are the same as rebuilding everything every iteration.
//!
//! `efficiency_measure = all` posts, at every waypoint hit after the first, the
//! leg's and the whole run's efficiency (`WPT_EFF_SUMM_LEG`, `WPT_EFF_SUMM_ALL`,
//! `WPT_EFF_DIST_ALL`, `WPT_EFF_TIME_ALL`, `WPT_EFF_DIST_LEG`, `WPT_EFF_TIME_LEG`): the
//! straight-line distance over the distance travelled, and the straight-line time at
//! the configured `speed` over the time taken. A leg interrupted by idling is not
//! measured.
//!
//! Not built: `ipf_type = roc` (the Reflector variant; accepted, builds the `zaic`
//! function), `eager_prev_index_flag`, `draw_path_loop` (accepted, no effect).

use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::build::ZaicSpd;
use crate::build::{CouplePartner, FlatPieces, Segment, ZaicPeak};
use crate::geometry::angle::{project_point, rel_ang};
use crate::geometry::format::{parse_point, parse_polygon, parse_seglist};
use crate::geometry::point::{closest_point_on_seg, dist_point_to_point};
use crate::geometry::{fmt_num, push_fixed, push_uint, XYPoint, XYSegList};
use crate::ivp::IvpFunction;
use crate::logic::{format_double, Condition, FlagSpec};
use std::borrow::Cow;

/// Outcome of one engine step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// No points.
    Empty,
    /// All points (and repeats) done.
    Completed,
    /// Wrapped around to the first point.
    Cycled,
    /// Moved on to the next point.
    Advanced,
    /// Still heading to the current point.
    InTransit,
}

/// The waypoint engine (spec §8.1).
#[derive(Debug, Clone)]
pub struct WaypointEngine {
    /// Points in traversal order (reversed when `reverse`).
    pub points: Vec<(f64, f64)>,
    /// Index of the current target.
    pub index: usize,
    /// Capture radius (m).
    pub capture_radius: f64,
    /// Slip radius (m).
    pub slip_radius: f64,
    /// Capture line on.
    pub capture_line: bool,
    /// Reverse order.
    pub reverse: bool,
    /// Repeats requested.
    pub repeats: u32,
    /// Repeat forever.
    pub endless: bool,
    /// Perpetual behaviour (set by the behaviour each run).
    pub perpetual: bool,
    /// Completed cycles.
    pub cycles: u32,
    /// Repeats done so far.
    pub repeats_sofar: u32,
    /// Hits by capture radius.
    pub capture_hits: u32,
    /// All hits.
    pub total_hits: u32,
    /// Closest approach to the current point (−1 unknown).
    pub cpa: f64,
    /// Completed.
    pub completed: bool,
    /// Previous point for the capture line.
    pub prev: Option<(f64, f64)>,
}

impl Default for WaypointEngine {
    fn default() -> Self {
        WaypointEngine {
            points: Vec::new(),
            index: 0,
            capture_radius: 3.0,
            slip_radius: 15.0,
            capture_line: false,
            reverse: false,
            repeats: 0,
            endless: false,
            perpetual: false,
            cycles: 0,
            repeats_sofar: 0,
            capture_hits: 0,
            total_hits: 0,
            cpa: -1.0,
            completed: false,
            prev: None,
        }
    }
}

impl WaypointEngine {
    /// Replaces the point list (index and cycles reset).
    pub fn set_points(&mut self, pts: Vec<(f64, f64)>) {
        let mut pts = pts;
        if self.reverse {
            pts.reverse();
        }
        self.points = pts;
        self.index = 0;
        self.cycles = 0;
        self.repeats_sofar = 0;
        self.cpa = -1.0;
        self.completed = false;
    }

    /// Current target point.
    pub fn point(&self) -> Option<(f64, f64)> {
        self.points.get(self.index).copied()
    }

    /// Resets for a new traversal (perpetual completion).
    pub fn reset_for_new_traversal(&mut self) {
        self.index = 0;
        self.completed = false;
        self.repeats_sofar = 0;
        self.cpa = -1.0;
    }

    /// One step from ownship position `(x, y)` (`setNextWaypoint`).
    pub fn step(&mut self, x: f64, y: f64) -> Step {
        if self.points.is_empty() {
            return Step::Empty;
        }
        if self.completed {
            return Step::Completed;
        }
        let Some((px, py)) = self.point() else {
            return Step::Empty;
        };
        let dist = dist_point_to_point(x, y, px, py);
        if self.cpa < 0.0 || dist < self.cpa {
            self.cpa = dist;
        }
        let mut hit = false;
        if dist < self.capture_radius {
            hit = true;
            self.capture_hits += 1;
        } else if self.slip_radius > self.capture_radius
            && dist > self.cpa
            && self.cpa <= self.slip_radius
        {
            hit = true;
        }
        if !hit && self.capture_line {
            if let Some((qx, qy)) = self.prev {
                if (qx, qy) != (px, py) {
                    // Angle at P between Q and the vehicle.
                    let a1 = rel_ang(px, py, qx, qy);
                    let a2 = rel_ang(px, py, x, y);
                    let mut d = (a1 - a2).abs() % 360.0;
                    if d > 180.0 {
                        d = 360.0 - d;
                    }
                    if d >= 90.0 {
                        hit = true;
                    }
                }
            }
        }
        if !hit {
            return Step::InTransit;
        }
        self.total_hits += 1;
        self.prev = Some((px, py));
        self.cpa = -1.0;
        self.index += 1;
        if self.index < self.points.len() {
            return Step::Advanced;
        }
        self.cycles += 1;
        self.index = 0;
        if self.perpetual && (self.endless || self.repeats > 0) {
            self.repeats_sofar += 1;
            if !self.endless && self.repeats_sofar > self.repeats {
                self.completed = true;
                return Step::Completed;
            }
            return Step::Cycled;
        }
        self.completed = true;
        Step::Completed
    }
}

/// BHV_Waypoint.
#[derive(Debug, Clone)]
pub struct Waypoint {
    engine: WaypointEngine,
    speed: f64,
    speed_alt: f64,
    use_alt_speed: bool,
    lead: f64,
    lead_damper: f64,
    lead_to_start: bool,
    mark: Option<(f64, f64)>,
    crs_pct: f64,
    wpt_flags: Vec<FlagSpec>,
    cycle_flags: Vec<FlagSpec>,
    wptflag_on_start: bool,
    var_report: String,
    var_index: String,
    var_cyindex: String,
    var_suffix: String,
    osx: f64,
    osy: f64,
    osv: f64,
    osh: f64,
    odometer: f64,
    odo_last: Option<(f64, f64)>,
    nextpt: (f64, f64),
    trackpt: (f64, f64),
    prevpt: (f64, f64),
    first_run_done: bool,
    hint_vertex_color: Option<String>,
    hint_edge_color: Option<String>,
    hint_vertex_size: Option<f64>,
    hint_edge_size: Option<f64>,
    nextpt_color: String,
    nextpt_lcolor: String,
    nextpt_vsize: f64,
    /// The speed ZAIC depends only on the cruise speed: kept between builds.
    spd_cache: Option<(f64, IvpFunction)>,
    /// The speed ZAIC prepared for coupling with weight `100 − crs_pct`, for that
    /// `crs_pct`; dropped with `spd_cache`.
    partner: Option<(f64, CouplePartner)>,
    /// Buffers the course ZAIC is built in, reused between iterations.
    scratch: CourseScratch,
    zaic_spd: bool,
    end_spd: Option<(f64, f64)>,
    greedy_pending: bool,
    lead_conditions: Vec<Condition>,
    reset_on_idle: bool,
    var_dist_prev: Option<String>,
    var_dist_next: Option<String>,
    /// The last `VIEW_SEGLIST`, `VIEW_POINT` (next point) and `VIEW_POINT` (track
    /// point) specs, with their inputs. Cleared by every parameter change.
    seglist_view: SpecCache,
    nextpt_view: SpecCache,
    trackpt_view: SpecCache,
    /// `efficiency_measure = all`.
    efficiency: bool,
    eff: Efficiency,
}

/// The efficiency measure's state (the reference's `markOdoLeg`/`updateOdoDistance`).
#[derive(Debug, Clone, Default)]
struct Efficiency {
    /// Distance travelled since the leg's mark.
    leg_odo: f64,
    /// The previous position for the odometer; `None` right after idle → run.
    last: Option<(f64, f64)>,
    /// The leg's start (position, time), once marked.
    mark: Option<(f64, f64, f64)>,
    /// The leg in progress must not be measured (it started before an idle period).
    disqualified: bool,
    total_linear: f64,
    total_odo: f64,
    total_time_linear: f64,
    total_time_odo: f64,
}

/// Scratch space of the course ZAIC: sampled values, fitted segments, flat pieces.
#[derive(Debug, Clone, Default)]
struct CourseScratch {
    vals: Vec<f64>,
    segs: Vec<Segment>,
    course: FlatPieces,
}

/// A spec string kept with what it was made from: the owner's `us` and behaviour name,
/// the points drawn, and whether it was the active or the erase spec. The drawing
/// parameters (hints, colours) are not part of the key: the cache is cleared whenever
/// a parameter is set.
#[derive(Debug, Clone, Default)]
struct SpecCache {
    made_from: Option<SpecKey>,
    text: String,
}

/// What a cached spec was made from (see [`SpecCache`]).
#[derive(Debug, Clone)]
struct SpecKey {
    us: String,
    name: String,
    pts: Vec<(f64, f64)>,
    active: bool,
}

impl SpecCache {
    /// The spec for these inputs: the kept text if it was made from them, otherwise
    /// `build()` (then kept). Points compare with `==`, so `-0.0` matches `0.0`,
    /// which prints the same; a NaN never matches and is always rebuilt.
    fn get(
        &mut self,
        core: &BehaviorCore,
        pts: &[(f64, f64)],
        active: bool,
        build: impl FnOnce() -> String,
    ) -> String {
        let fresh = matches!(
            &self.made_from,
            Some(k) if k.us == core.us && k.name == core.name
                && k.pts.as_slice() == pts && k.active == active
        );
        if !fresh {
            self.text = build();
            self.made_from = Some(SpecKey {
                us: core.us.clone(),
                name: core.name.clone(),
                pts: pts.to_vec(),
                active,
            });
        }
        self.text.clone()
    }
}

impl Waypoint {
    /// Defaults of §8.1.
    pub fn new() -> Self {
        Waypoint {
            engine: WaypointEngine::default(),
            speed: 0.0,
            speed_alt: -1.0,
            use_alt_speed: false,
            lead: -1.0,
            lead_damper: -1.0,
            lead_to_start: false,
            mark: None,
            crs_pct: 50.0,
            wpt_flags: Vec::new(),
            cycle_flags: Vec::new(),
            wptflag_on_start: false,
            var_report: "WPT_STAT".into(),
            var_index: "WPT_INDEX".into(),
            var_cyindex: "CYCLE_INDEX".into(),
            var_suffix: String::new(),
            osx: 0.0,
            osy: 0.0,
            osv: 0.0,
            osh: 0.0,
            odometer: 0.0,
            odo_last: None,
            nextpt: (0.0, 0.0),
            trackpt: (0.0, 0.0),
            prevpt: (0.0, 0.0),
            first_run_done: false,
            hint_vertex_color: None,
            hint_edge_color: None,
            hint_vertex_size: None,
            hint_edge_size: None,
            nextpt_color: "yellow".into(),
            nextpt_lcolor: "aqua".into(),
            nextpt_vsize: 5.0,
            spd_cache: None,
            partner: None,
            scratch: CourseScratch::default(),
            zaic_spd: false,
            end_spd: None,
            greedy_pending: false,
            lead_conditions: Vec::new(),
            reset_on_idle: false,
            var_dist_prev: None,
            var_dist_next: None,
            seglist_view: SpecCache::default(),
            nextpt_view: SpecCache::default(),
            trackpt_view: SpecCache::default(),
            efficiency: false,
            eff: Efficiency::default(),
        }
    }

    /// `markOdoLeg`: at a waypoint hit, reports the leg that ended and starts the next.
    fn mark_odo_leg(&mut self, core: &mut BehaviorCore, now: f64) {
        if !self.efficiency {
            return;
        }
        let (x, y) = (self.osx, self.osy);
        let e = &mut self.eff;
        let Some((mx, my, mt)) = e.mark.filter(|_| !e.disqualified) else {
            e.mark = Some((x, y, now));
            e.leg_odo = 0.0;
            e.disqualified = false;
            return;
        };
        let lin = dist_point_to_point(x, y, mx, my);
        e.total_linear += lin;
        let mut lin_time = 0.0;
        if self.speed > 0.0 {
            lin_time = lin / self.speed;
            e.total_time_linear += lin_time;
        }
        let odo = e.leg_odo;
        e.total_odo += odo;
        let odo_time = now - mt;
        e.total_time_odo += odo_time;
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        let leg_dist = ratio(lin, odo);
        let leg_time = ratio(lin_time, odo_time);
        let all_dist = ratio(e.total_linear, e.total_odo);
        let all_time = ratio(e.total_time_linear, e.total_time_odo);
        let summ = |lin: f64, odo: f64, eff_d: f64, lt: f64, ot: f64, eff_t: f64| {
            format!(
                "vname={}, bhv_name={}, linear_dist={}, odo_dist={}, efficiency_dist={}, \
                 linear_time={}, odo_time={}, efficiency_time={}",
                core.us,
                core.name,
                fmt_num(lin, 1),
                fmt_num(odo, 1),
                fmt_num(eff_d, 3),
                fmt_num(lt, 1),
                fmt_num(ot, 1),
                fmt_num(eff_t, 3)
            )
        };
        let leg = summ(lin, odo, leg_dist, lin_time, odo_time, leg_time);
        let all = summ(
            e.total_linear,
            e.total_odo,
            all_dist,
            e.total_time_linear,
            e.total_time_odo,
            all_time,
        );
        e.mark = Some((x, y, now));
        e.leg_odo = 0.0;
        let sfx = self.var_suffix.clone();
        core.post(&format!("WPT_EFF_SUMM_LEG{sfx}"), leg);
        core.post(&format!("WPT_EFF_SUMM_ALL{sfx}"), all);
        core.post(&format!("WPT_EFF_DIST_ALL{sfx}"), all_dist);
        core.post(&format!("WPT_EFF_TIME_ALL{sfx}"), all_time);
        core.post(&format!("WPT_EFF_DIST_LEG{sfx}"), leg_dist);
        core.post(&format!("WPT_EFF_TIME_LEG{sfx}"), leg_time);
    }

    /// The waypoint engine (read-only).
    pub fn engine(&self) -> &WaypointEngine {
        &self.engine
    }

    fn cruise_speed(&self) -> f64 {
        if self.use_alt_speed && self.speed_alt >= 0.0 {
            self.speed_alt
        } else {
            self.speed
        }
    }

    fn parse_points(&self, v: &str) -> Option<Vec<(f64, f64)>> {
        if let Ok(s) = parse_seglist(v) {
            if !s.is_empty() {
                return Some(seg_pts(&s));
            }
        }
        let poly = parse_polygon(v).ok()?;
        let s = poly.export_seglist(self.osx, self.osy);
        (!s.is_empty()).then(|| seg_pts(&s))
    }

    /// The variable `base` is posted as (`base` plus the post suffix), or `None` for
    /// `silent`.
    fn out_var<'a>(&self, base: &'a str) -> Option<Cow<'a, str>> {
        if base == "silent" {
            None
        } else if self.var_suffix.is_empty() {
            Some(Cow::Borrowed(base))
        } else {
            Some(Cow::Owned(format!("{base}{}", self.var_suffix)))
        }
    }

    /// Path distance left: to the next point, then along the remaining legs.
    fn remaining_path(&self) -> f64 {
        let e = &self.engine;
        let mut d = dist_point_to_point(self.osx, self.osy, self.nextpt.0, self.nextpt.1);
        for w in e.points.get(e.index..).unwrap_or(&[]).windows(2) {
            d += dist_point_to_point(w[0].0, w[0].1, w[1].0, w[1].1);
        }
        d
    }

    fn previous_point(&self) -> (f64, f64) {
        let e = &self.engine;
        if e.index > 0 {
            e.points.get(e.index - 1).copied().unwrap_or(self.nextpt)
        } else if e.cycles > 0 {
            e.points.last().copied().unwrap_or(self.nextpt)
        } else {
            e.point().unwrap_or(self.nextpt)
        }
    }

    /// The `VIEW_SEGLIST` spec of the path (cached, see [`SpecCache`]).
    fn seglist_spec(&mut self, core: &BehaviorCore, active: bool) -> String {
        let mut cache = std::mem::take(&mut self.seglist_view);
        let text = cache.get(core, &self.engine.points, active, || {
            self.make_seglist_spec(core, active)
        });
        self.seglist_view = cache;
        text
    }

    /// The `VIEW_POINT` spec of the next point (cached).
    fn nextpt_spec(&mut self, core: &BehaviorCore, active: bool) -> String {
        // The erase spec does not show the point.
        let pt = [self.nextpt];
        let pts: &[(f64, f64)] = if active { &pt } else { &[] };
        let mut cache = std::mem::take(&mut self.nextpt_view);
        let text = cache.get(core, pts, active, || self.make_nextpt_spec(core, active));
        self.nextpt_view = cache;
        text
    }

    /// The `VIEW_POINT` spec of the track point (cached).
    fn trackpt_spec(&mut self, core: &BehaviorCore, active: bool) -> String {
        // The erase spec does not show the point.
        let pt = [self.trackpt];
        let pts: &[(f64, f64)] = if active { &pt } else { &[] };
        let mut cache = std::mem::take(&mut self.trackpt_view);
        let text = cache.get(core, pts, active, || self.make_trackpt_spec(core, active));
        self.trackpt_view = cache;
        text
    }

    fn make_seglist_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut s = XYSegList::from_points(&self.engine.points);
        s.obj.label = format!("{}_{}", core.us, core.name);
        if !active {
            s.obj.active = Some(false);
            return s.spec();
        }
        s.obj.label_color = Some("white".into());
        s.obj.edge_color = Some(self.hint_edge_color.clone().unwrap_or("white".into()));
        s.obj.vertex_color = Some(
            self.hint_vertex_color
                .clone()
                .unwrap_or("dodger_blue".into()),
        );
        s.obj.vertex_size = Some(self.hint_vertex_size.unwrap_or(3.0));
        s.obj.edge_size = Some(self.hint_edge_size.unwrap_or(1.0));
        s.spec()
    }

    fn make_nextpt_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut p = XYPoint::new(self.nextpt.0, self.nextpt.1);
        p.obj.label = format!("{}'s nextpt", core.us);
        if !active {
            return p.spec_inactive();
        }
        p.obj.active = Some(true);
        p.obj.label_color = Some(self.nextpt_lcolor.clone());
        p.obj.vertex_color = Some(self.nextpt_color.clone());
        p.obj.vertex_size = Some(self.nextpt_vsize);
        p.spec()
    }

    fn make_trackpt_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut p = XYPoint::new(self.trackpt.0, self.trackpt.1);
        p.obj.label = format!("{}'s trackpt", core.us);
        if !active {
            return p.spec_inactive();
        }
        p.obj.label_color = Some("yellow".into());
        p.obj.vertex_color = Some(self.nextpt_color.clone());
        p.obj.vertex_size = Some(4.0);
        p.spec()
    }

    fn handle_visual_hint(&mut self, hint: &str) -> bool {
        let Some((k, v)) = hint.split_once('=') else {
            return false;
        };
        let (k, v) = (k.trim().to_ascii_lowercase(), v.trim().to_string());
        match k.as_str() {
            "nextpt_color" => self.nextpt_color = v,
            "nextpt_lcolor" => self.nextpt_lcolor = v,
            "nextpt_vertex_size" => match parse_num(&v) {
                Some(n) if n >= 0.0 => self.nextpt_vsize = n,
                _ => return false,
            },
            "vertex_color" => self.hint_vertex_color = Some(v),
            "edge_color" => self.hint_edge_color = Some(v),
            "vertex_size" => match parse_num(&v) {
                Some(n) if n >= 0.0 => self.hint_vertex_size = Some(n),
                _ => return false,
            },
            "edge_size" => match parse_num(&v) {
                Some(n) if n >= 0.0 => self.hint_edge_size = Some(n),
                _ => return false,
            },
            _ => {}
        }
        true
    }

    fn compute_trackpt(&mut self, lead_ok: bool) {
        self.trackpt = self.nextpt;
        if self.lead < 0.0 || !lead_ok {
            return;
        }
        let e = &self.engine;
        let anchor = if e.index > 0 {
            e.points.get(e.index - 1).copied()
        } else if e.cycles > 0 {
            e.points.last().copied()
        } else if self.lead_to_start {
            if self.mark.is_none() {
                self.mark = Some((self.osx, self.osy));
            }
            self.mark
        } else {
            None
        };
        let Some((tx, ty)) = anchor else {
            return;
        };
        let (nx, ny) = self.nextpt;
        let (fx, fy) = closest_point_on_seg(tx, ty, nx, ny, self.osx, self.osy);
        let mut factor = 1.0;
        if self.lead_damper > 0.0 {
            let d = dist_point_to_point(fx, fy, self.osx, self.osy);
            if d < self.lead_damper {
                factor += 2.0 * (1.0 - d / self.lead_damper);
            }
        }
        let angle = rel_ang(tx, ty, nx, ny);
        let dist = dist_point_to_point(fx, fy, nx, ny).min(self.lead * factor);
        self.trackpt = project_point(angle, dist, fx, fy);
    }

    fn post_wpt_flags(&self, core: &mut BehaviorCore, ctx: &BhvCtx) {
        core.post_flags(&self.wpt_flags, false, ctx.info, &|n| self.macro_value(n));
    }

    fn build_of(&mut self, core: &BehaviorCore) -> Option<IvpFunction> {
        let max = core
            .domain
            .get("speed")
            .map(|d| d.high())
            .unwrap_or(f64::MAX);
        let mut speed = self.cruise_speed().min(max);
        if let Some((slow, stop)) = self.end_spd {
            let rem = self.remaining_path();
            if rem <= stop {
                speed = 0.0;
            } else if rem < slow && slow > stop {
                speed *= (rem - stop) / (slow - stop);
            }
        }
        let cached = matches!(&self.spd_cache, Some((s, _)) if *s == speed);
        if !cached {
            self.partner = None;
            let f = if self.zaic_spd {
                let mut z = ZaicSpd::new(&core.domain, "speed").ok()?;
                z.set_params(speed, 0.1, speed + 0.4, 70.0, 20.0, 0.0, 0.0, 100.0)
                    .ok()?;
                z.extract().ok()?
            } else {
                let mut sz = ZaicPeak::new(&core.domain, "speed").ok()?;
                sz.set_params(speed, speed / 2.0, 1.6, 20.0, 0.0, 100.0, 0)
                    .ok()?;
                sz.extract(true).ok()?
            };
            self.spd_cache = Some((speed, f));
        }
        let bearing = rel_ang(self.osx, self.osy, self.trackpt.0, self.trackpt.1);
        let mut cz = ZaicPeak::new(&core.domain, "course").ok()?;
        cz.set_value_wrap(true);
        cz.set_params(bearing, 0.0, 180.0, 0.0, 0.0, 100.0, 0)
            .ok()?;
        let k = cz.add_component();
        cz.set_params(self.osh, 30.0, 180.0, 5.0, 0.0, 20.0, k)
            .ok()?;
        // `couple(cz.extract(false), speed function, crs_pct, 100 − crs_pct)`, with the
        // course pieces never made into a function and the speed side prepared once.
        let s = &mut self.scratch;
        cz.extract_flat(false, &mut s.vals, &mut s.segs, &mut s.course)
            .ok()?;
        if !matches!(&self.partner, Some((pct, _)) if *pct == self.crs_pct) {
            let (_, spd) = self.spd_cache.as_ref()?;
            let p =
                CouplePartner::new(cz.domain(), spd, self.crs_pct, 100.0 - self.crs_pct).ok()?;
            self.partner = Some((self.crs_pct, p));
        }
        let (_, partner) = self.partner.as_ref()?;
        let mut f = partner.couple(&mut self.scratch.course).ok()?;
        f.set_pwt(core.pwt);
        Some(f)
    }
}

/// Nearest-neighbour tour of `pts` starting from `(x, y)`.
fn greedy_path(pts: &[(f64, f64)], x: f64, y: f64) -> Vec<(f64, f64)> {
    let mut left: Vec<(f64, f64)> = pts.to_vec();
    let mut out = Vec::with_capacity(left.len());
    let (mut cx, mut cy) = (x, y);
    while !left.is_empty() {
        let mut best = 0;
        let mut best_d = f64::INFINITY;
        for (i, p) in left.iter().enumerate() {
            let d = dist_point_to_point(cx, cy, p.0, p.1);
            if d < best_d {
                best_d = d;
                best = i;
            }
        }
        let p = left.remove(best);
        (cx, cy) = p;
        out.push(p);
    }
    out
}

fn seg_pts(s: &XYSegList) -> Vec<(f64, f64)> {
    s.verts.iter().map(|v| (v.x, v.y)).collect()
}

impl Default for Waypoint {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for Waypoint {
    fn kind(&self) -> &'static str {
        "BHV_Waypoint"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        // As the reference's constructor (NAV_HEADING is a standard registration).
        &["NAV_X", "NAV_Y", "NAV_SPEED"]
    }
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        // Any parameter may change what the specs draw (hints, colours, points).
        self.seglist_view = SpecCache::default();
        self.nextpt_view = SpecCache::default();
        self.trackpt_view = SpecCache::default();
        let v = value.trim();
        let n = parse_num(v);
        match param {
            "points" | "polygon" => {
                if v == "empty" || v == "start" {
                    self.engine.set_points(Vec::new());
                    return true;
                }
                match self.parse_points(v) {
                    Some(p) => {
                        self.engine.set_points(p);
                        self.mark = None;
                    }
                    None => return false,
                }
            }
            "xpoints" => match self.parse_points(v) {
                Some(p) if p.len() == self.engine.points.len() => self.engine.points = p,
                _ => return false,
            },
            "point" => match parse_point(v) {
                Ok(p) => {
                    self.engine.set_points(vec![(p.x, p.y)]);
                    self.mark = None;
                }
                Err(_) => return false,
            },
            "newpt" => match parse_point(v) {
                Ok(p) => {
                    if !self.engine.reverse {
                        self.engine.points.push((p.x, p.y));
                    }
                }
                Err(_) => return false,
            },
            "speed" => match n {
                Some(s) if s >= 0.0 => self.speed = s,
                _ => return false,
            },
            "speed_alt" => match n {
                Some(s) => self.speed_alt = s,
                None => return false,
            },
            "use_alt_speed" | "use_speed_alt" => match parse_bool(v) {
                Some(b) => self.use_alt_speed = b,
                None => return false,
            },
            "capture_radius" | "radius" => match n {
                Some(r) if r > 0.0 => self.engine.capture_radius = r,
                _ => return false,
            },
            "slip_radius" | "nm_radius" => match n {
                Some(r) if r >= 0.0 => self.engine.slip_radius = r,
                _ => return false,
            },
            "capture_line" => match v.to_ascii_lowercase().as_str() {
                "absolute" => {
                    self.engine.capture_line = true;
                    self.engine.capture_radius = 0.0;
                    self.engine.slip_radius = 0.0;
                }
                other => match parse_bool(other) {
                    Some(b) => self.engine.capture_line = b,
                    None => return false,
                },
            },
            "lead" => match n {
                Some(l) => self.lead = if l > 0.0 { l } else { -1.0 },
                None => return false,
            },
            "lead_damper" => match n {
                Some(l) if l > 0.0 => self.lead_damper = l,
                _ => return false,
            },
            "lead_to_start" => match parse_bool(v) {
                Some(b) => self.lead_to_start = b,
                None => return false,
            },
            "order" => match v {
                "normal" | "reverse" | "reversed" => {
                    let rev = v != "normal";
                    if rev != self.engine.reverse {
                        self.engine.points.reverse();
                        self.engine.reverse = rev;
                    }
                }
                "toggle" => {
                    self.engine.points.reverse();
                    self.engine.reverse = !self.engine.reverse;
                    self.engine.index = 0;
                }
                _ => return false,
            },
            "repeat" => {
                if v.eq_ignore_ascii_case("forever") {
                    self.engine.endless = true;
                    core.perpetual = true;
                    core.params.perpetual = Some(true);
                } else {
                    match n {
                        Some(r) if r >= 0.0 && r.fract() == 0.0 => {
                            self.engine.repeats = r as u32;
                            self.engine.endless = false;
                            if r > 0.0 {
                                core.perpetual = true;
                                core.params.perpetual = Some(true);
                            }
                        }
                        _ => return false,
                    }
                }
            }
            "currix" => match n {
                Some(i) if i >= 0.0 && (i as usize) < self.engine.points.len().max(1) => {
                    self.engine.index = i as usize;
                    self.engine.cpa = -1.0;
                }
                _ => return false,
            },
            "crs_spd_zaic_ratio" | "patience" => match n {
                Some(r) if (1.0..=99.0).contains(&r) => self.crs_pct = r,
                _ => return false,
            },
            "ipf_type" | "ipf-type" => {
                let l = v.to_ascii_lowercase();
                if !matches!(l.as_str(), "zaic" | "zaic_spd" | "roc" | "rate_of_closure") {
                    return false;
                }
                self.zaic_spd = l == "zaic_spd";
                self.spd_cache = None;
                self.partner = None;
            }
            "wptflag" | "wpt_flag" => {
                if crate::logic::flags::add_flag_spec(&mut self.wpt_flags, v).is_err() {
                    return false;
                }
            }
            "cycleflag" | "cycle_flag" => {
                if crate::logic::flags::add_flag_spec(&mut self.cycle_flags, v).is_err() {
                    return false;
                }
            }
            "wptflag_on_start" => match parse_bool(v) {
                Some(b) => self.wptflag_on_start = b,
                None => return false,
            },
            "wpt_status" | "wpt_status_var" | "wpt_index" | "wpt_index_var" | "cycle_index_var" => {
                if v.is_empty() || v.contains(char::is_whitespace) {
                    return false;
                }
                let val = if v.eq_ignore_ascii_case("silent") {
                    "silent".to_string()
                } else {
                    v.to_string()
                };
                match param {
                    "wpt_status" | "wpt_status_var" => self.var_report = val,
                    "wpt_index" | "wpt_index_var" => self.var_index = val,
                    _ => self.var_cyindex = val,
                }
            }
            "post_suffix" => {
                if v.contains(char::is_whitespace) {
                    return false;
                }
                self.var_suffix = if !v.is_empty() && !v.starts_with('_') {
                    format!("_{v}")
                } else {
                    v.to_string()
                };
            }
            "visual_hints" => {
                for h in v.split(',') {
                    if !self.handle_visual_hint(h) {
                        return false;
                    }
                }
            }
            "efficiency_measure" => match v.to_ascii_lowercase().as_str() {
                "all" => self.efficiency = true,
                "off" => self.efficiency = false,
                _ => return false,
            },
            "greedy_tour" | "shortest_tour" => match parse_bool(v) {
                Some(b) => self.greedy_pending = b,
                None => return false,
            },
            "reset_on_idle" => match parse_bool(v) {
                Some(b) => self.reset_on_idle = b,
                None => return false,
            },
            "eager_prev_index_flag" | "draw_path_loop" => {
                if parse_bool(v).is_none() {
                    return false;
                }
            }
            "lead_condition" => match Condition::parse(v) {
                Ok(c) => self.lead_conditions.push(c),
                Err(_) => return false,
            },
            "end_spd" => {
                let mut slow = None;
                let mut stop = None;
                for part in v.split(',') {
                    let (k, x) = part.split_once('=').unwrap_or((part, ""));
                    match (k.trim(), parse_num(x)) {
                        ("slow_dist", Some(d)) if d >= 0.0 => slow = Some(d),
                        ("stop_dist", Some(d)) if d >= 0.0 => stop = Some(d),
                        _ => return false,
                    }
                }
                match (slow, stop) {
                    (Some(a), Some(b)) if b <= a => self.end_spd = Some((a, b)),
                    _ => return false,
                }
            }
            "wpt_dist_to_prev" | "wpt_dist_to_next" => {
                if v.contains(char::is_whitespace) {
                    return false;
                }
                let var = (!v.is_empty()).then(|| v.to_string());
                if param == "wpt_dist_to_prev" {
                    self.var_dist_prev = var;
                } else {
                    self.var_dist_next = var;
                }
            }
            _ => return false,
        }
        true
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        let _ = core;
    }

    fn on_helm_start(&mut self, core: &mut BehaviorCore) {
        // Reproduced: the reference's constructor warns before any parameter is set, so
        // every waypoint behaviour posts this at its first iteration (s1_alpha trace).
        core.post_wmessage("No waypts given. Set val to empty if intentional");
    }

    fn on_idle_to_run(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.eff.disqualified = true;
        self.eff.last = None;
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.eff.mark = None;
        self.eff.disqualified = true;
        let seg = self.seglist_spec(core, false);
        core.post("VIEW_SEGLIST", seg);
        let np = self.nextpt_spec(core, false);
        core.post_keyed("VIEW_POINT", np, "wpt");
        self.engine.cpa = -1.0;
        if self.reset_on_idle {
            self.engine.index = 0;
        }
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        self.engine.perpetual = core.perpetual;
        let (Some(x), Some(y)) = (ctx.info.double_val("NAV_X"), ctx.info.double_val("NAV_Y"))
        else {
            core.post_emessage("No ownship X/Y info in info_buffer.");
            return None;
        };
        self.osx = x;
        self.osy = y;
        self.osh = ctx.info.double_val("NAV_HEADING").unwrap_or(0.0);
        match ctx.info.double_val("NAV_SPEED") {
            Some(v) => self.osv = v,
            None => core.post_wmessage("No ownship speed info in info_buffer"),
        }
        if let Some((lx, ly)) = self.odo_last {
            self.odometer += dist_point_to_point(lx, ly, x, y);
        }
        self.odo_last = Some((x, y));
        if let Some((lx, ly)) = self.eff.last {
            self.eff.leg_odo += dist_point_to_point(lx, ly, x, y);
        }
        self.eff.last = Some((x, y));
        if self.engine.points.is_empty() {
            return None;
        }
        if self.greedy_pending {
            self.greedy_pending = false;
            self.engine.points = greedy_path(&self.engine.points, x, y);
            self.engine.index = 0;
        }
        let before_index = self.engine.index;
        let before = self.nextpt;
        let step = self.engine.step(x, y);
        if step != Step::InTransit {
            self.mark_odo_leg(core, ctx.info.time());
        }
        if self.engine.index != before_index {
            self.odometer = 0.0;
        }
        core.post("WPT_ODO", self.odometer);
        if matches!(step, Step::Completed | Step::Cycled) {
            if let Some(var) = self.out_var(&self.var_report) {
                core.post(
                    &var,
                    format!("behavior-name={},{}", core.name, step_name(step)),
                );
            }
            core.post_flags(&self.cycle_flags, true, ctx.info, &|n| self.macro_value(n));
        }
        if step == Step::Completed {
            self.prevpt = self.previous_point();
            core.set_complete(ctx.info, &|n| self.macro_value(n));
            self.mark = None;
            if core.perpetual {
                self.engine.reset_for_new_traversal();
            }
            self.post_wpt_flags(core, ctx);
            if let Some(var) = self.out_var(&self.var_cyindex) {
                core.post(&var, f64::from(self.engine.cycles));
            }
            let np = self.nextpt_spec(core, false);
            core.post_keyed("VIEW_POINT", np, "wpt");
            return None;
        }
        if let Some(p) = self.engine.point() {
            self.nextpt = p;
        }
        self.prevpt = self.previous_point();
        let lead_ok = self.lead_conditions.iter().all(|c| c.eval(ctx.info));
        self.compute_trackpt(lead_ok);
        let changed = self.nextpt != before || !self.first_run_done;
        let start = !self.first_run_done;
        self.first_run_done = true;
        if (changed && !start) || (start && self.wptflag_on_start) {
            self.post_wpt_flags(core, ctx);
        }
        if step == Step::Cycled {
            if let Some(var) = self.out_var(&self.var_cyindex) {
                core.post(&var, f64::from(self.engine.cycles));
            }
        }
        // Status report.
        let dist = dist_point_to_point(x, y, self.nextpt.0, self.nextpt.1);
        let eta = dist / self.osv;
        if let Some(var) = self.out_var(&self.var_report) {
            // `vname=<us>,behavior-name=<n>,index=<i>,hits=<c>/<t>,cycles=<k>,
            // dist=<d:.0>,eta=<e:.0 | nan | inf>`, built in one buffer.
            let e = &self.engine;
            let mut stat = String::with_capacity(96 + core.us.len() + core.name.len());
            stat.push_str("vname=");
            stat.push_str(&core.us);
            stat.push_str(",behavior-name=");
            stat.push_str(&core.name);
            stat.push_str(",index=");
            push_uint(&mut stat, e.index as u64);
            stat.push_str(",hits=");
            push_uint(&mut stat, u64::from(e.capture_hits));
            stat.push('/');
            push_uint(&mut stat, u64::from(e.total_hits));
            stat.push_str(",cycles=");
            push_uint(&mut stat, u64::from(e.cycles));
            stat.push_str(",dist=");
            push_fixed(&mut stat, dist, 0);
            stat.push_str(",eta=");
            if eta.is_finite() {
                push_fixed(&mut stat, eta, 0);
            } else if eta.is_nan() {
                stat.push_str("nan");
            } else {
                stat.push_str("inf");
            }
            core.post(&var, stat);
        }
        if let Some(var) = self.out_var(&self.var_index) {
            core.post(&var, self.engine.index as f64);
        }
        if let Some(var) = self.var_dist_next.clone() {
            core.post(&var, dist);
        }
        if let Some(var) = self.var_dist_prev.clone() {
            let d = dist_point_to_point(x, y, self.prevpt.0, self.prevpt.1);
            core.post(&var, d);
        }
        let seg = self.seglist_spec(core, true);
        core.post("VIEW_SEGLIST", seg);
        let np = self.nextpt_spec(core, true);
        core.post_keyed("VIEW_POINT", np, "wpt");
        let d = dist_point_to_point(self.nextpt.0, self.nextpt.1, self.trackpt.0, self.trackpt.1);
        let tp = self.trackpt_spec(core, d > 5.0);
        core.post_keyed("VIEW_POINT", tp, "trk");
        self.build_of(core)
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        let e = &self.engine;
        let f = format_double;
        Some(match name {
            "SPEED" => f(self.speed),
            "SPEED_ALT" => f(self.speed_alt),
            "USE_SPEED_ALT" => self.use_alt_speed.to_string(),
            "IPF_TYPE" => "zaic".into(),
            "WPT_FLAG_ON_START" => self.wptflag_on_start.to_string(),
            "LEAD_TO_START" => self.lead_to_start.to_string(),
            "LEAD_DAMPER" => f(self.lead_damper),
            "ORDER" => if e.reverse { "reverse" } else { "normal" }.into(),
            "NI" | "IX" => e.index.to_string(),
            "NX" => f(self.nextpt.0),
            "NY" => f(self.nextpt.1),
            "PI" => e.index.saturating_sub(1).to_string(),
            "PX" | "X" => f(self.prevpt.0),
            "PY" | "Y" => f(self.prevpt.1),
            "CYCLES" => e.cycles.to_string(),
            "CYCREM" => e.repeats.saturating_sub(e.repeats_sofar).to_string(),
            "WPTS_HIT" => e.total_hits.to_string(),
            "WPTS_REM" => e.points.len().saturating_sub(e.index).to_string(),
            "WPTS" => e.points.len().to_string(),
            "POINTS" => XYSegList::from_points(&e.points).spec_pts(1),
            _ => return None,
        })
    }
}

fn step_name(s: Step) -> &'static str {
    match s {
        Step::Completed => "completed",
        Step::Cycled => "cycled",
        Step::Advanced => "advanced",
        Step::InTransit => "in-transit",
        Step::Empty => "empty_seglist",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_captures_and_completes() {
        let mut e = WaypointEngine::default();
        e.set_points(vec![(0.0, 10.0), (0.0, 20.0)]);
        assert_eq!(e.step(0.0, 0.0), Step::InTransit);
        assert_eq!(e.step(0.0, 8.0), Step::Advanced);
        assert_eq!(e.index, 1);
        assert_eq!(e.step(0.0, 19.0), Step::Completed);
        assert_eq!(e.capture_hits, 2);
        assert!(e.completed);
    }

    #[test]
    fn slip_radius_hit_when_moving_away() {
        let mut e = WaypointEngine::default();
        e.set_points(vec![(0.0, 10.0), (0.0, 100.0)]);
        assert_eq!(e.step(5.0, 10.0), Step::InTransit); // 5 m, inside slip 15
        assert_eq!(e.step(6.0, 12.0), Step::Advanced); // moving away
        assert_eq!(e.capture_hits, 0);
        assert_eq!(e.total_hits, 1);
    }

    #[test]
    fn greedy_tour_orders_by_nearest() {
        let p = greedy_path(&[(10.0, 0.0), (1.0, 0.0), (5.0, 0.0)], 0.0, 0.0);
        assert_eq!(p, [(1.0, 0.0), (5.0, 0.0), (10.0, 0.0)]);
    }

    #[test]
    fn end_spd_parses_and_rejects() {
        let mut w = Waypoint::new();
        let d: crate::ivp::Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let mut core = BehaviorCore::new("BHV_Waypoint", &d, &["course", "speed"]);
        assert!(w.set_param(&mut core, "end_spd", "slow_dist=20,stop_dist=5"));
        assert_eq!(w.end_spd, Some((20.0, 5.0)));
        assert!(!w.set_param(&mut core, "end_spd", "slow_dist=5,stop_dist=20"));
        assert!(!w.set_param(&mut core, "end_spd", "bogus=1"));
        w.engine.set_points(vec![(0.0, 10.0)]);
        w.nextpt = (0.0, 10.0);
        assert_eq!(w.remaining_path(), 10.0);
    }

    #[test]
    fn cached_specs_follow_their_inputs() {
        let mut w = Waypoint::new();
        let d: crate::ivp::Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        let mut core = BehaviorCore::new("BHV_Waypoint", &d, &["course", "speed"]);
        core.us = "abe".into();
        core.name = "wpt".into();
        assert!(w.set_param(&mut core, "points", "0,10:20,30"));
        let first = w.seglist_spec(&core, true);
        assert_eq!(first, w.make_seglist_spec(&core, true));
        assert_eq!(w.seglist_spec(&core, true), first);
        // A hint, the points, the active flag and the label each change the text.
        assert!(w.set_param(&mut core, "visual_hints", "edge_color=red"));
        let hinted = w.seglist_spec(&core, true);
        assert!(hinted.contains("edge_color=red"), "{hinted}");
        assert!(w.set_param(&mut core, "points", "1,2:3,4"));
        assert!(w.seglist_spec(&core, true).starts_with("pts={1,2:3,4}"));
        assert_eq!(
            w.seglist_spec(&core, false),
            w.make_seglist_spec(&core, false)
        );
        core.name = "other".into();
        assert!(w.seglist_spec(&core, true).contains("label=abe_other"));
        // Points: each move is drawn; the erase spec ignores the point.
        for (x, y) in [
            (1.0, 2.0),
            (1.0, 2.0),
            (-0.0, 3.25),
            (0.0, 3.25),
            (5.0, 6.0),
        ] {
            w.nextpt = (x, y);
            w.trackpt = (y, x);
            for active in [true, false] {
                assert_eq!(
                    w.nextpt_spec(&core, active),
                    w.make_nextpt_spec(&core, active)
                );
                assert_eq!(
                    w.trackpt_spec(&core, active),
                    w.make_trackpt_spec(&core, active)
                );
            }
        }
        assert!(w.set_param(&mut core, "visual_hints", "nextpt_color=pink"));
        assert!(w.nextpt_spec(&core, true).contains("vertex_color=pink"));
    }

    #[test]
    fn repeats_cycle_then_complete() {
        let mut e = WaypointEngine {
            perpetual: true,
            repeats: 1,
            ..Default::default()
        };
        e.set_points(vec![(0.0, 0.0)]);
        assert_eq!(e.step(0.0, 1.0), Step::Cycled);
        assert_eq!(e.step(0.0, 1.0), Step::Completed);
    }
}
