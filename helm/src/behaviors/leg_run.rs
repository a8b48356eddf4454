//! BHV_LegRun: back and forth on a leg p1–p2 with generated reversal turns at both
//! ends (spec §8.19, x1_legs; MOOS-IvP `BHV_LegRun`, `LegRun`, `WaypointEngineX`).
//!
//! **Leg.** `p1`/`vx1`, `p2`/`vx2` (points), or `leg`/`full_leg = x:y:ang:len` or
//! `x=..,y=..,ang=..,len=..` (centre, heading, length: p1 is `len/2` behind the centre
//! along `ang`, p2 ahead); `leg_len`/`leg_length`, `leg_len_mod`, `leg_ang`/`leg_angle`,
//! `leg_ang_mod`, `shift_pt`/`shift_point` (new centre), `id`. **Turns** (one at each
//! end): `turn1_rad`/`turn2_rad`/`turn_rad` (required — the run is invalid until both
//! radii are set; clipped up to `turn_rad_min`, 2), `*_rad_mod`, `turn1_dir`/
//! `turn2_dir`/`turn_dir` (`port` default, `star`), `turn1_bias`/…(−100..100 %),
//! `turn1_ext`/… (straight run-out past the leg end, ≥ 0), `*_bias_mod`, `*_ext_mod`,
//! `turn_pt_gap` (degrees of arc between turn points, default 20, at least 0.5),
//! `adjust_turn`, `lane`. **Engine** (both waypoint engines): `capture_radius`/`radius`
//! (3), `slip_radius` (15), `capture_line`, `lead`, `lead_damper` (the track point
//! leads only with both > 0), `repeat` (legs engine). **Behaviour**: `speed` (0..domain
//! max), `patience` (50, clipped 1..99), `init_leg_mode` (`fixed`: leg1 first;
//! `close_turn`/`far_turn`: toward the nearer/farther end; `resume`), `leg_spds`
//! (`s1,s2,n:s3,…`, `clear`, `reset`, `replace,…`), `leg_spds_repeat`,
//! `leg_spds_onturn`, flags `leg_endflag`, `leg1_endflag`, `leg2_endflag`,
//! `turn_endflag`, `turn1_endflag`, `turn2_endflag`, `mid_leg_flag` (+ `mid_leg_pct`
//! 25), `mid_turn_flag` (+ `mid_turn_pct` 25), `visual_hints` (`vertex_size`,
//! `edge_size`, `*_color`, with `nextpt_`, `legpt_`, `turn_` prefixes).
//!
//! **Modes** `init` → `leg1` (toward p1) → `turn1` (at p1) → `leg2` (toward p2) →
//! `turn2` → `leg1` …, each change posted as `LR_MODE` and `LR_MODE_REPORT =
//! vname=..,mode=..,utc=..`. A leg ends when its waypoint engine hits the end point
//! (leg endflags; the behaviour's `endflag`s when the engine completes its cycles); a
//! turn is a waypoint engine over the [`turn_gen`](super::turn_gen) points and ends
//! with its last point (turn endflags). Going idle in a turn resumes on the following
//! leg. The behaviour is perpetual. An invalid leg posts the warning `Invalid or unset
//! legrun` and yields no function. Objective: ZAIC_SPD(med = the leg speed or
//! `speed`, 0.1, med + 0.4, 70, 20) coupled (patience, 100 − patience) with a course
//! ZAIC_PEAK toward the track point (base 180, wrap); pwt = priority. Posts
//! `LR_NOW_SPD`, `BHV_SETTINGS`, turn previews (`VIEW_SEGLIST <us>_pview1..3`, turn
//! points `<us>_fpt1/2`), the current turn (`<us>_turn`), track/next points, leg end
//! points (`<us>_p1/p2`). Macros `SPEED`, `NI`, `NX`, `CYCLES`, `CYCREM`, `WPTS_HIT`,
//! `MODE`, `DIST_NP`, `DIST_PP`, `PCT_NP`, `LEG_ODO`, `LEG_ID` (` NY` with its
//! leading blank never matches, as in the reference).
//!
//! Not built: the `WRAPS` macro (the reference's wrap detector) and `init_leg_mode =
//! resume` beyond accepting it (it starts like `fixed`).

use super::course_speed::{couple_weighted, course_peak, speed_spd};
use super::turn_gen::{williamson_turn, TurnSpec};
use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::{angle360, project_point, rel_ang};
use crate::geometry::format::parse_point;
use crate::geometry::point::{closest_point_on_seg, dist_point_to_point};
use crate::geometry::{fmt_num, ObjectParams, XYPoint, XYSegList};
use crate::ivp::IvpFunction;
use crate::logic::flags::add_flag_spec;
use crate::logic::{format_double, FlagSpec};
use std::collections::BTreeMap;

/// A waypoint engine state after a step (`WaypointEngineX`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EngState {
    Empty,
    Transit,
    Advanced,
    Cycled,
    Completed,
}

/// The waypoint engine LegRun drives (MOOS-IvP `WaypointEngineX`): capture radius,
/// slip radius, capture line, repeats, and a track point that leads along the segment.
#[derive(Debug, Clone)]
struct Engine {
    pts: Vec<(f64, f64)>,
    ix: usize,
    prev: Option<(f64, f64)>,
    state: EngState,
    cpa: f64,
    capture_radius: f64,
    slip_radius: f64,
    capture_line: bool,
    max_repeats: i64,
    lead: f64,
    lead_damper: f64,
    repeats_sofar: u32,
    hits: u32,
    trackpt: (f64, f64),
}

impl Engine {
    fn new() -> Self {
        Engine {
            pts: Vec::new(),
            ix: 0,
            prev: None,
            state: EngState::Transit,
            cpa: -1.0,
            capture_radius: 3.0,
            slip_radius: 15.0,
            capture_line: false,
            max_repeats: 0,
            lead: 0.0,
            lead_damper: 0.0,
            repeats_sofar: 0,
            hits: 0,
            trackpt: (0.0, 0.0),
        }
    }

    fn set_param(&mut self, param: &str, value: &str) -> bool {
        let v = value.trim();
        let n = parse_num(v);
        match param {
            "repeat" => {
                if v.eq_ignore_ascii_case("forever") {
                    self.max_repeats = -1;
                } else {
                    match n {
                        Some(r) if r >= 0.0 => self.max_repeats = r as i64,
                        _ => return false,
                    }
                }
            }
            "radius" | "capture_radius" => match n {
                Some(r) if r >= 0.0 => self.capture_radius = r,
                _ => return false,
            },
            "nm_radius" | "slip_radius" => match n {
                Some(r) if r >= 0.0 => self.slip_radius = r,
                _ => return false,
            },
            "capture_line" => match v.to_ascii_lowercase().as_str() {
                "true" => self.capture_line = true,
                "false" => self.capture_line = false,
                "absolute" => {
                    self.capture_line = true;
                    self.capture_radius = 0.0;
                    self.slip_radius = 0.0;
                }
                _ => return false,
            },
            "lead" | "lead_damper" => match n {
                Some(x) if x >= 0.0 => {
                    if param == "lead" {
                        self.lead = x;
                    } else {
                        self.lead_damper = x;
                    }
                }
                _ => return false,
            },
            _ => return false,
        }
        true
    }

    /// `setSegList(pts, retain)`.
    fn set_points(&mut self, pts: Vec<(f64, f64)>, retain: bool) {
        self.state = EngState::Transit;
        self.cpa = -1.0;
        self.repeats_sofar = 0;
        self.pts = pts;
        if retain && !self.pts.is_empty() {
            self.ix = self.ix.min(self.pts.len() - 1);
            self.prev = Some(if self.ix == 0 {
                self.pts[self.pts.len() - 1]
            } else {
                self.pts[self.ix - 1]
            });
        } else {
            self.ix = 0;
        }
    }

    /// `resetState()`: everything but the configuration.
    fn reset(&mut self) {
        self.pts.clear();
        self.prev = None;
        self.ix = 0;
        self.state = EngState::Transit;
        self.cpa = -1.0;
        self.repeats_sofar = 0;
        self.hits = 0;
    }

    fn reset_for_new_traversal(&mut self) {
        self.ix = 0;
        self.state = EngState::Transit;
        self.cpa = -1.0;
        self.prev = None;
        self.repeats_sofar = 0;
    }

    fn set_index(&mut self, i: usize) {
        if i < self.pts.len() {
            self.ix = i;
            self.cpa = -1.0;
        }
    }

    fn point(&self) -> (f64, f64) {
        self.pts.get(self.ix).copied().unwrap_or((0.0, 0.0))
    }

    fn step(&mut self, x: f64, y: f64) -> EngState {
        if self.prev.is_none() {
            self.prev = Some((x, y));
        }
        self.state = self.step_aux(x, y);
        self.trackpt = self.point();
        if !matches!(self.state, EngState::Completed | EngState::Empty) {
            self.calc_trackpt(x, y);
        }
        self.state
    }

    fn step_aux(&mut self, x: f64, y: f64) -> EngState {
        let n = self.pts.len();
        if n == 0 {
            return EngState::Empty;
        }
        if self.state == EngState::Completed {
            return EngState::Completed;
        }
        let (cx, cy) = self.point();
        let dist = dist_point_to_point(x, y, cx, cy);
        if self.cpa == -1.0 || dist < self.cpa {
            self.cpa = dist;
        }
        let mut hit = dist < self.capture_radius
            || (self.slip_radius > self.capture_radius
                && dist > self.cpa
                && self.cpa <= self.slip_radius);
        if !hit && self.capture_line {
            if let Some((px, py)) = self.prev {
                let a1 = rel_ang(cx, cy, px, py);
                let a2 = rel_ang(cx, cy, x, y);
                let mut d = (a1 - a2).abs() % 360.0;
                if d > 180.0 {
                    d = 360.0 - d;
                }
                hit = (px, py) != (cx, cy) && d >= 90.0;
            }
        }
        if !hit {
            return EngState::Transit;
        }
        self.hits += 1;
        self.ix += 1;
        self.prev = Some(self.pts[self.ix - 1]);
        if self.ix >= n {
            self.ix = 0;
            self.cpa = -1.0;
            self.repeats_sofar += 1;
            if self.max_repeats >= 0 && i64::from(self.repeats_sofar) > self.max_repeats {
                self.prev = None;
                return EngState::Completed;
            }
            return EngState::Cycled;
        }
        let (nx, ny) = self.point();
        self.cpa = dist_point_to_point(x, y, nx, ny);
        EngState::Advanced
    }

    fn calc_trackpt(&mut self, x: f64, y: f64) {
        if self.lead <= 0.0 || self.lead_damper <= 0.0 {
            return;
        }
        let Some((px, py)) = self.prev else {
            return;
        };
        let (cx, cy) = self.point();
        let (fx, fy) = closest_point_on_seg(px, py, cx, cy, x, y);
        let mut factor = 1.0;
        let to_line = dist_point_to_point(fx, fy, x, y);
        if to_line < self.lead_damper {
            factor += 2.0 * (1.0 - to_line / self.lead_damper);
        }
        let track = self.lead * factor;
        if dist_point_to_point(fx, fy, cx, cy) <= track {
            return;
        }
        self.trackpt = project_point(rel_ang(px, py, cx, cy), track, fx, fy);
    }

    fn advanced(&self) -> bool {
        matches!(
            self.state,
            EngState::Advanced | EngState::Cycled | EngState::Completed
        )
    }

    fn dist_to_next(&self, x: f64, y: f64) -> f64 {
        if self.pts.is_empty() {
            return -1.0;
        }
        let (cx, cy) = self.point();
        dist_point_to_point(x, y, cx, cy)
    }

    fn dist_to_prev(&self, x: f64, y: f64) -> f64 {
        match self.prev {
            Some((px, py)) => dist_point_to_point(x, y, px, py),
            None => -1.0,
        }
    }

    fn pct_to_next(&self, x: f64, y: f64) -> f64 {
        let Some((px, py)) = self.prev else {
            return -1.0;
        };
        let (cx, cy) = self.point();
        let to_next = dist_point_to_point(x, y, cx, cy);
        let to_prev = dist_point_to_point(x, y, px, py);
        let total = to_next + to_prev;
        if total <= 0.0 {
            -1.0
        } else {
            to_prev / total
        }
    }

    /// Share of the whole path already done: from the start to here over the length.
    fn pct_to_end(&self, x: f64, y: f64) -> f64 {
        let total: f64 = self
            .pts
            .windows(2)
            .map(|w| dist_point_to_point(w[0].0, w[0].1, w[1].0, w[1].1))
            .sum();
        if total <= 0.0 || self.pts.is_empty() {
            return -1.0;
        }
        let mut to_end = self.dist_to_next(x, y);
        for w in self.pts.get(self.ix..).unwrap_or(&[]).windows(2) {
            to_end += dist_point_to_point(w[0].0, w[0].1, w[1].0, w[1].1);
        }
        ((total - to_end) / total).max(0.0)
    }
}

/// The leg and its turns (MOOS-IvP `LegRun`).
#[derive(Debug, Clone)]
struct Leg {
    p1: Option<(f64, f64)>,
    p2: Option<(f64, f64)>,
    turn_pt_gap: f64,
    rad: [f64; 2],
    rad_min: f64,
    bias: [f64; 2],
    ext: [f64; 2],
    port: [bool; 2],
    adjust_turn: bool,
    lane: Option<i64>,
    id: String,
    modified: bool,
}

impl Leg {
    fn new() -> Self {
        Leg {
            p1: None,
            p2: None,
            turn_pt_gap: 20.0,
            rad: [-1.0, -1.0],
            rad_min: 2.0,
            bias: [0.0, 0.0],
            ext: [0.0, 0.0],
            port: [true, true],
            adjust_turn: false,
            lane: None,
            id: String::new(),
            modified: true,
        }
    }

    fn valid(&self) -> bool {
        self.rad[0] >= 0.0 && self.rad[1] >= 0.0 && self.p1.is_some() && self.p2.is_some()
    }

    fn len(&self) -> f64 {
        match (self.p1, self.p2) {
            (Some(a), Some(b)) => dist_point_to_point(a.0, a.1, b.0, b.1),
            _ => -1.0,
        }
    }

    fn ang(&self) -> f64 {
        match (self.p1, self.p2) {
            (Some(a), Some(b)) => rel_ang(a.0, a.1, b.0, b.1),
            _ => -1.0,
        }
    }

    fn center(&self) -> (f64, f64) {
        match (self.p1, self.p2) {
            (Some(a), Some(b)) => ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0),
            _ => (0.0, 0.0),
        }
    }

    fn set_by_center(&mut self, cx: f64, cy: f64, ang: f64, len: f64) -> bool {
        if len.is_nan() || len <= 0.0 {
            return false;
        }
        self.p1 = Some(project_point(ang - 180.0, len / 2.0, cx, cy));
        self.p2 = Some(project_point(ang, len / 2.0, cx, cy));
        true
    }

    fn set_leg(&mut self, v: &str) -> bool {
        let nums: Option<Vec<f64>> = if v.contains("x=") {
            let mut m = BTreeMap::new();
            for part in v.to_ascii_lowercase().split(',') {
                let Some((k, x)) = part.split_once('=') else {
                    return false;
                };
                let k = k.trim().to_string();
                if !["x", "y", "ang", "len"].contains(&k.as_str()) {
                    return false;
                }
                m.insert(k, x.trim().to_string());
            }
            ["x", "y", "ang", "len"]
                .iter()
                .map(|k| m.get(*k).and_then(|x| parse_num(x)))
                .collect()
        } else {
            let parts: Vec<&str> = v.split(':').collect();
            if parts.len() != 4 {
                return false;
            }
            parts.iter().map(|x| parse_num(x)).collect()
        };
        match nums.as_deref() {
            Some([x, y, a, l]) => self.set_by_center(*x, *y, *a, *l),
            _ => false,
        }
    }

    fn shift_center(&mut self, v: &str) -> bool {
        if self.p1.is_none() || self.p2.is_none() {
            return false;
        }
        let Ok(p) = parse_point(&v.replace(':', ",")) else {
            return false;
        };
        let (len, ang) = (self.len(), self.ang());
        self.set_by_center(p.x, p.y, ang, len)
    }

    fn set_rad(&mut self, which: &[usize], v: f64) -> bool {
        if v.is_nan() || v <= 0.0 {
            return false;
        }
        for &i in which {
            self.rad[i] = v.max(self.rad_min);
        }
        true
    }

    fn set_param(&mut self, param: &str, value: &str) -> bool {
        self.modified = true;
        let v = value.trim();
        let n = parse_num(v);
        let one = |p: &str| -> &'static [usize] {
            if p.starts_with("turn1") {
                &[0]
            } else if p.starts_with("turn2") {
                &[1]
            } else {
                &[0, 1]
            }
        };
        match (param, n) {
            ("p1" | "vx1", _) => match parse_point(v) {
                Ok(p) => self.p1 = Some((p.x, p.y)),
                Err(_) => return false,
            },
            ("p2" | "vx2", _) => match parse_point(v) {
                Ok(p) => self.p2 = Some((p.x, p.y)),
                Err(_) => return false,
            },
            ("full_leg" | "leg", _) => return self.set_leg(v),
            ("shift_point" | "shift_pt", _) => return self.shift_center(v),
            ("leg_len" | "leg_length", Some(l)) => {
                let (c, a) = (self.center(), self.ang());
                return self.set_by_center(c.0, c.1, a, l);
            }
            ("leg_len_mod" | "leg_length_mod", Some(m)) => {
                let (c, a, l) = (self.center(), self.ang(), self.len());
                return self.set_by_center(c.0, c.1, a, l + m);
            }
            ("leg_ang" | "leg_angle", Some(a)) => {
                let (c, l) = (self.center(), self.len());
                return self.set_by_center(c.0, c.1, a, l);
            }
            ("leg_ang_mod" | "leg_angle_mod", Some(m)) => {
                let (c, a, l) = (self.center(), self.ang(), self.len());
                return self.set_by_center(c.0, c.1, a + m, l);
            }
            ("turn1_rad" | "turn2_rad" | "turn_rad", Some(r)) => {
                return self.set_rad(one(param), r)
            }
            ("turn1_rad_mod" | "turn2_rad_mod" | "turn_rad_mod", Some(m)) => {
                let which = one(param);
                return which.iter().all(|&i| {
                    let r = self.rad[i] + m;
                    self.set_rad(&[i], r)
                });
            }
            ("turn_rad_min", Some(m)) if m > 0.0 => self.rad_min = m,
            ("turn1_ext" | "turn2_ext" | "turn_ext", Some(e)) if e >= 0.0 => {
                for &i in one(param) {
                    self.ext[i] = e;
                }
            }
            ("turn1_ext_mod" | "turn2_ext_mod" | "turn_ext_mod", Some(m)) => {
                for &i in one(param) {
                    if self.ext[i] + m < 0.0 {
                        return false;
                    }
                    self.ext[i] += m;
                }
            }
            ("turn1_bias" | "turn2_bias" | "turn_bias", Some(b)) => {
                for &i in one(param) {
                    self.bias[i] = b.clamp(-100.0, 100.0);
                }
            }
            ("turn1_bias_mod" | "turn2_bias_mod" | "turn_bias_mod", Some(m)) => {
                for &i in one(param) {
                    self.bias[i] = (self.bias[i] + m).clamp(-100.0, 100.0);
                }
            }
            ("turn_pt_gap", Some(g)) => self.turn_pt_gap = g.max(0.5),
            ("adjust_turn", _) => match parse_bool(v) {
                Some(b) => self.adjust_turn = b,
                None => return false,
            },
            ("lane", Some(l)) if l.fract() == 0.0 => self.lane = Some(l as i64),
            ("turn1_dir" | "turn2_dir" | "turn_dir", _) => {
                let port = match v.to_ascii_lowercase().as_str() {
                    "port" => true,
                    "star" | "starboard" => false,
                    _ => return false,
                };
                for &i in one(param) {
                    self.port[i] = port;
                }
            }
            ("id", _) => self.id = v.to_string(),
            _ => return false,
        }
        true
    }

    /// The turn at p1 (`which = 0`) or p2 (`which = 1`).
    fn turn_points(&self, which: usize) -> Vec<(f64, f64)> {
        let (Some(p1), Some(p2)) = (self.p1, self.p2) else {
            return Vec::new();
        };
        let (end, other) = if which == 0 { (p1, p2) } else { (p2, p1) };
        let th = rel_ang(other.0, other.1, end.0, end.1);
        let mut out = Vec::new();
        let mut start = end;
        if self.ext[which] > 0.0 {
            out.push(start);
            start = project_point(th, self.ext[which], start.0, start.1);
        }
        out.extend(williamson_turn(&TurnSpec {
            start: (start.0, start.1, angle360(th)),
            end,
            radius: self.rad[which],
            pt_gap: self.turn_pt_gap,
            bias_pct: self.bias[which],
            port: self.port[which],
        }));
        out
    }
}

/// Leg modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Init,
    Leg1,
    Turn1,
    Leg2,
    Turn2,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Init => "init",
            Mode::Leg1 => "leg1",
            Mode::Turn1 => "turn1",
            Mode::Leg2 => "leg2",
            Mode::Turn2 => "turn2",
        }
    }
    fn next(self) -> Mode {
        match self {
            Mode::Leg1 => Mode::Turn1,
            Mode::Turn1 => Mode::Leg2,
            Mode::Leg2 => Mode::Turn2,
            Mode::Turn2 | Mode::Init => Mode::Leg1,
        }
    }
    fn is_turn(self) -> bool {
        matches!(self, Mode::Turn1 | Mode::Turn2)
    }
}

/// BHV_LegRun.
#[derive(Debug, Clone)]
pub struct LegRun {
    leg: Leg,
    legs: Engine,
    turn: Engine,
    speed: f64,
    patience: f64,
    init_mode: String,
    leg_spds: Vec<f64>,
    leg_spds_ix: usize,
    leg_spds_curr: f64,
    leg_spds_repeat: bool,
    leg_spds_onturn: bool,
    flags: BTreeMap<&'static str, Vec<FlagSpec>>,
    mid_leg_pct: f64,
    mid_turn_pct: f64,
    mid_leg_done: bool,
    mid_turn_done: bool,
    hints: BTreeMap<String, String>,
    mode: Mode,
    mode_pending: Option<Mode>,
    preview_pending: bool,
    leg_count: u32,
    leg_count1: u32,
    leg_count2: u32,
    odometer: f64,
    odo_paused: bool,
    odo_last: Option<(f64, f64)>,
    turn_pt: [Option<(f64, f64)>; 2],
    osx: f64,
    osy: f64,
    trackpt: (f64, f64),
    nextpt: (f64, f64),
}

const FLAG_KINDS: &[&str] = &[
    "leg_endflag",
    "leg1_endflag",
    "leg2_endflag",
    "turn_endflag",
    "turn1_endflag",
    "turn2_endflag",
    "mid_leg_flag",
    "mid_turn_flag",
];

impl LegRun {
    /// Defaults of §8.19.
    pub fn new() -> Self {
        let mut hints = BTreeMap::new();
        for (k, v) in [
            ("vertex_size", "3"),
            ("edge_size", "1"),
            ("vertex_color", "dodger_blue"),
            ("edge_color", "gray60"),
            ("label_color", "off"),
            ("nextpt_vertex_size", "3"),
            ("nextpt_vertex_color", "yellow"),
            ("nextpt_label_color", "aqua"),
            ("legpt_vertex_size", "7"),
            ("legpt_vertex_color", "orange"),
            ("legpt_label_color", "off"),
            ("turn_vertex_size", "2"),
            ("turn_edge_size", "1"),
            ("turn_vertex_color", "gray70"),
            ("turn_edge_color", "gray30"),
            ("turn_label_color", "off"),
        ] {
            hints.insert(k.to_string(), v.to_string());
        }
        LegRun {
            leg: Leg::new(),
            legs: Engine::new(),
            turn: Engine::new(),
            speed: 0.0,
            patience: 50.0,
            init_mode: "fixed".into(),
            leg_spds: Vec::new(),
            leg_spds_ix: 0,
            leg_spds_curr: -1.0,
            leg_spds_repeat: false,
            leg_spds_onturn: false,
            flags: FLAG_KINDS.iter().map(|k| (*k, Vec::new())).collect(),
            mid_leg_pct: 25.0,
            mid_turn_pct: 25.0,
            mid_leg_done: false,
            mid_turn_done: false,
            hints,
            mode: Mode::Init,
            mode_pending: None,
            preview_pending: true,
            leg_count: 0,
            leg_count1: 0,
            leg_count2: 0,
            odometer: 0.0,
            odo_paused: false,
            odo_last: None,
            turn_pt: [None, None],
            osx: 0.0,
            osy: 0.0,
            trackpt: (0.0, 0.0),
            nextpt: (0.0, 0.0),
        }
    }

    fn hint_obj(&self, prefix: &str) -> ObjectParams {
        let get = |k: &str| {
            let key = if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}_{k}")
            };
            self.hints.get(&key).cloned()
        };
        ObjectParams {
            vertex_size: get("vertex_size").and_then(|v| parse_num(&v)),
            edge_size: get("edge_size").and_then(|v| parse_num(&v)),
            vertex_color: get("vertex_color"),
            edge_color: get("edge_color"),
            label_color: get("label_color"),
            ..ObjectParams::default()
        }
    }

    fn set_mode(&mut self, core: &mut BehaviorCore, now: f64, mode: Mode) {
        self.mode = mode;
        core.post("LR_MODE", mode.name());
        core.post(
            "LR_MODE_REPORT",
            format!(
                "vname={},mode={},utc={}",
                core.us,
                mode.name(),
                fmt_num(now, 6)
            ),
        );
    }

    fn post_flags(&self, core: &mut BehaviorCore, ctx: &BhvCtx, kind: &str) {
        if let Some(list) = self.flags.get(kind) {
            core.post_flags(list, true, ctx.info, &|n| self.macro_value(n));
        }
    }

    fn init_leg_mode(&mut self, core: &mut BehaviorCore, now: f64) {
        if self.mode != Mode::Init {
            return;
        }
        let (Some(p1), Some(p2)) = (self.leg.p1, self.leg.p2) else {
            return;
        };
        let d1 = dist_point_to_point(self.osx, self.osy, p1.0, p1.1);
        let d2 = dist_point_to_point(self.osx, self.osy, p2.0, p2.1);
        let to_p1 = match self.init_mode.as_str() {
            "far_turn" => d1 > d2,
            "close_turn" => d1 < d2,
            _ => true,
        };
        if to_p1 {
            self.set_mode(core, now, Mode::Leg1);
            self.legs.set_index(0);
        } else {
            self.set_mode(core, now, Mode::Leg2);
            self.legs.set_index(1);
        }
    }

    fn seglist_spec(&self, pts: &[(f64, f64)], label: &str, prefix: &str) -> String {
        let mut s = XYSegList::from_points(pts);
        s.obj = self.hint_obj(prefix);
        s.obj.label = label.to_string();
        s.spec()
    }

    fn erase_seglist(label: &str) -> String {
        let mut s = XYSegList::default();
        s.obj.label = label.to_string();
        s.spec_inactive()
    }

    fn post_turn_seglist(&self, core: &mut BehaviorCore, active: bool) {
        let label = format!("{}_turn", core.us);
        let spec = if active {
            self.seglist_spec(&self.turn.pts, &label, "turn")
        } else {
            Self::erase_seglist(&label)
        };
        core.post_keyed("VIEW_SEGLIST", spec, "turn");
    }

    fn post_steer_points(&self, core: &mut BehaviorCore, active: bool) {
        let mut np = XYPoint::new(self.nextpt.0, self.nextpt.1);
        np.obj = self.hint_obj("nextpt");
        np.obj.label = format!("{}'s next waypoint", core.us);
        let mut tp = XYPoint::new(self.trackpt.0, self.trackpt.1);
        tp.obj = self.hint_obj("nextpt");
        tp.obj.label = format!("{}'s track-point", core.us);
        let mut np_spec = np.spec_inactive();
        let mut tp_spec = tp.spec_inactive();
        if active {
            np_spec = np.spec();
            let d =
                dist_point_to_point(self.nextpt.0, self.nextpt.1, self.trackpt.0, self.trackpt.1);
            if d > 5.0 {
                tp_spec = tp.spec();
            }
        }
        core.post_keyed("VIEW_POINT", tp_spec, "trk");
        core.post_keyed("VIEW_POINT", np_spec, "wpt");
    }

    /// Reproduced: the leg points are posted with their active spec also when erasing.
    fn post_leg_points(&self, core: &mut BehaviorCore, active: bool) {
        let (Some(p1), Some(p2)) = (self.leg.p1, self.leg.p2) else {
            return;
        };
        for (p, key) in [(p1, "p1"), (p2, "p2")] {
            let mut pt = XYPoint::new(p.0, p.1);
            if active {
                pt.obj = self.hint_obj("legpt");
                if key == "p1" {
                    // Drawn a bit bigger to tell the two apart (integer size × 1.5).
                    pt.obj.vertex_size = pt.obj.vertex_size.map(|s| s.trunc() * 1.5);
                }
            }
            pt.obj.label = format!("{}_{key}", core.us);
            core.post_keyed("VIEW_POINT", pt.spec(), key);
        }
    }

    fn post_turn_preview(&mut self, core: &mut BehaviorCore, active: bool) {
        let labels: Vec<String> = (1..=3).map(|i| format!("{}_pview{i}", core.us)).collect();
        if !active {
            for (i, l) in labels.iter().enumerate() {
                core.post_keyed("VIEW_SEGLIST", Self::erase_seglist(l), &format!("pv{i}"));
            }
            return;
        }
        let t1 = self.leg.turn_points(0);
        let t2 = self.leg.turn_points(1);
        if !t1.is_empty() {
            let s = self.seglist_spec(&t1, &labels[0], "turn");
            core.post_keyed("VIEW_SEGLIST", s, "pv0");
        }
        if !t2.is_empty() {
            let s = self.seglist_spec(&t2, &labels[1], "turn");
            core.post_keyed("VIEW_SEGLIST", s, "pv1");
        }
        if let (Some(p1), Some(p2)) = (self.leg.p1, self.leg.p2) {
            let s = self.seglist_spec(&[p1, p2], &labels[2], "legpt");
            core.post_keyed("VIEW_SEGLIST", s, "pv2");
        }
        // Reproduced: both turn marks are placed at 42 % of the first turn's length.
        let len1 = path_len(&t1);
        let mut changed = false;
        for (i, t) in [&t1, &t2].into_iter().enumerate() {
            if t.len() > 1 {
                let p = dist_point(t, len1 * 0.42);
                let moved =
                    self.turn_pt[i].is_none_or(|q| dist_point_to_point(p.0, p.1, q.0, q.1) > 1.0);
                if moved {
                    self.turn_pt[i] = Some(p);
                    changed = true;
                }
            }
        }
        if changed {
            for (i, p) in self.turn_pt.iter().enumerate() {
                let Some(p) = p else { continue };
                let mut pt = XYPoint::new(p.0, p.1);
                pt.obj.vertex_size = Some(8.0);
                pt.obj.vertex_color = Some("limegreen".into());
                pt.obj.label_color = Some("off".into());
                pt.obj.label = format!("{}_fpt{}", core.us, i + 1);
                pt.obj.duration = Some(600.0);
                core.post("VIEW_POINT", pt.spec());
            }
        }
        self.preview_pending = false;
    }

    fn erase_all(&mut self, core: &mut BehaviorCore) {
        self.post_turn_seglist(core, false);
        self.post_steer_points(core, false);
        self.post_leg_points(core, false);
        self.post_turn_preview(core, false);
        for (i, p) in self.turn_pt.iter().enumerate() {
            let mut pt = XYPoint::new(p.map(|q| q.0).unwrap_or(0.0), 0.0);
            pt.obj.label = format!("{}_fpt{}", core.us, i + 1);
            core.post("VIEW_POINT", pt.spec_inactive());
        }
    }

    fn run_turn_mode(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        self.turn.step(self.osx, self.osy);
        self.trackpt = self.turn.trackpt;
        self.nextpt = self.turn.point();
        if self.turn.state == EngState::Completed {
            self.post_flags(core, ctx, "turn_endflag");
            if self.mode == Mode::Turn1 {
                self.post_flags(core, ctx, "turn1_endflag");
            } else {
                self.post_flags(core, ctx, "turn2_endflag");
            }
            self.mode_pending = Some(self.mode.next());
            self.post_turn_seglist(core, false);
            self.post_steer_points(core, false);
            self.odometer = 0.0;
            self.odo_paused = false;
            return false;
        }
        if self.turn.advanced() {
            self.post_turn_seglist(core, true);
        }
        self.post_steer_points(core, true);
        self.post_leg_points(core, true);
        let pct = 100.0 * self.turn.pct_to_end(self.osx, self.osy);
        if pct > self.mid_turn_pct && !self.mid_turn_done {
            self.post_flags(core, ctx, "mid_turn_flag");
            self.mid_turn_done = true;
        }
        true
    }

    fn run_leg_mode(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> bool {
        if self.legs.pts.is_empty() {
            return false;
        }
        self.legs.step(self.osx, self.osy);
        if self.legs.advanced() {
            self.post_flags(core, ctx, "leg_endflag");
            if self.mode == Mode::Leg1 {
                self.post_flags(core, ctx, "leg1_endflag");
            } else {
                self.post_flags(core, ctx, "leg2_endflag");
            }
            self.mode_pending = Some(self.mode.next());
            self.odo_paused = true;
        }
        if self.legs.state == EngState::Completed {
            let flags = core.params.endflags.clone();
            core.post_flags(&flags, true, ctx.info, &|n| self.macro_value(n));
            if core.perpetual {
                self.legs.reset_for_new_traversal();
            }
            self.post_steer_points(core, false);
            return false;
        }
        self.trackpt = self.legs.trackpt;
        self.nextpt = self.legs.point();
        self.post_steer_points(core, true);
        self.post_leg_points(core, true);
        if self.leg_count > 0 {
            let pct = 100.0 * self.legs.pct_to_next(self.osx, self.osy);
            if pct > self.mid_leg_pct && !self.mid_leg_done {
                self.post_flags(core, ctx, "mid_leg_flag");
                self.mid_leg_done = true;
            }
        }
        true
    }

    fn handle_mode_switch(&mut self, core: &mut BehaviorCore, now: f64) {
        let Some(pending) = self.mode_pending.take() else {
            return;
        };
        if pending == self.mode {
            return;
        }
        self.set_mode(core, now, pending);
        self.mid_leg_done = false;
        self.mid_turn_done = false;
        if self.mode.is_turn() {
            self.leg_count += 1;
            if self.mode == Mode::Turn1 {
                self.leg_count1 += 1;
            } else {
                self.leg_count2 += 1;
            }
            let which = if self.mode == Mode::Turn1 { 0 } else { 1 };
            let pts = self.leg.turn_points(which);
            self.turn.reset();
            self.turn.set_points(pts, false);
            self.post_turn_seglist(core, true);
        }
        // Leg speed schedule.
        if self.mode.is_turn() {
            if !self.leg_spds_onturn {
                self.leg_spds_curr = -1.0;
            }
        } else {
            self.leg_spds_curr = -1.0;
            if !self.leg_spds.is_empty() {
                if self.leg_spds_ix >= self.leg_spds.len() {
                    if self.leg_spds_repeat {
                        self.leg_spds_ix = 0;
                        self.leg_spds_curr = self.leg_spds[0];
                    } else {
                        self.leg_spds.clear();
                    }
                } else {
                    self.leg_spds_curr = self.leg_spds[self.leg_spds_ix];
                    self.leg_spds_ix += 1;
                }
            }
        }
    }

    fn set_leg_spds(&mut self, v: &str, max: f64) -> bool {
        let s: String = v
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect::<String>()
            .to_ascii_lowercase();
        if s == "clear" {
            self.leg_spds.clear();
            self.leg_spds_ix = 0;
            return true;
        }
        if s == "reset" {
            self.leg_spds_ix = 0;
            return true;
        }
        let mut rest = s.as_str();
        let mut replace = false;
        if let Some(r) = s.strip_prefix("replace,") {
            rest = r;
            replace = true;
        }
        let mut new = Vec::new();
        for part in rest.split(',') {
            let (count, spd) = match part.split_once(':') {
                Some((c, x)) => match (parse_num(c), parse_num(x)) {
                    (Some(c), Some(x)) if c >= 1.0 && c.fract() == 0.0 && c <= 10_000.0 => {
                        (c as usize, x)
                    }
                    _ => return false,
                },
                None => match parse_num(part) {
                    Some(x) => (1, x),
                    None => return false,
                },
            };
            if spd < 0.0 || spd > max {
                return false;
            }
            new.extend(std::iter::repeat_n(spd, count));
        }
        if replace {
            self.leg_spds.clear();
            self.leg_spds_ix = 0;
        }
        self.leg_spds.extend(new);
        true
    }

    fn post_settings(&self, core: &mut BehaviorCore) {
        let mut s = format!(
            "type=BHV_LegRun,name={},speed={},currix={},capture_radius={},slip_radius={}",
            core.name,
            fmt_num(self.speed, 1),
            self.legs.ix,
            fmt_num(self.legs.capture_radius, 1),
            fmt_num(self.legs.slip_radius, 1)
        );
        if self.legs.capture_line {
            if self.legs.capture_radius == 0.0 && self.legs.slip_radius == 0.0 {
                s.push_str(",capture_line=absolute");
            } else {
                s.push_str(",capture_line=true");
            }
        }
        s.push_str(&format!(",patience={}", fmt_num(self.patience, 2)));
        core.post_repeatable("BHV_SETTINGS", s);
    }
}

fn path_len(pts: &[(f64, f64)]) -> f64 {
    pts.windows(2)
        .map(|w| dist_point_to_point(w[0].0, w[0].1, w[1].0, w[1].1))
        .sum()
}

/// The point `dist` along the path (the last point if beyond).
fn dist_point(pts: &[(f64, f64)], dist: f64) -> (f64, f64) {
    let mut left = dist;
    for w in pts.windows(2) {
        let l = dist_point_to_point(w[0].0, w[0].1, w[1].0, w[1].1);
        if left <= l && l > 0.0 {
            let f = left / l;
            return (
                w[0].0 + f * (w[1].0 - w[0].0),
                w[0].1 + f * (w[1].1 - w[0].1),
            );
        }
        left -= l;
    }
    pts.last().copied().unwrap_or((0.0, 0.0))
}

impl Default for LegRun {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for LegRun {
    fn kind(&self) -> &'static str {
        "BHV_LegRun"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED"]
    }
    fn init_core(&mut self, core: &mut BehaviorCore) {
        core.perpetual = true;
    }
    fn set_param(&mut self, core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        let max = core
            .domain
            .get("speed")
            .map(|d| d.high())
            .unwrap_or(f64::MAX);
        match param {
            "capture_line" | "lead" | "lead_damper" | "radius" | "capture_radius"
            | "slip_radius" => {
                let a = self.turn.set_param(param, v);
                let b = self.legs.set_param(param, v);
                return a && b;
            }
            "repeat" => return self.legs.set_param(param, v),
            "init_leg_mode" => {
                if !["fixed", "close_turn", "far_turn", "resume"].contains(&v) {
                    return false;
                }
                self.init_mode = v.to_string();
            }
            "leg_spds" => return self.set_leg_spds(v, max),
            "leg_spds_onturn" | "leg_spds_repeat" => match parse_bool(v) {
                Some(b) if param == "leg_spds_onturn" => self.leg_spds_onturn = b,
                Some(b) => self.leg_spds_repeat = b,
                None => return false,
            },
            "leg_endflag" | "leg_end_flag" | "leg1_endflag" | "leg1_end_flag" | "leg2_endflag"
            | "leg2_end_flag" | "turn_endflag" | "turn_end_flag" | "turn1_endflag"
            | "turn1_end_flag" | "turn2_endflag" | "turn2_end_flag" | "midlegflag"
            | "mid_leg_flag" | "midturnflag" | "mid_turn_flag" => {
                let kind = match param {
                    "midlegflag" | "mid_leg_flag" => "mid_leg_flag",
                    "midturnflag" | "mid_turn_flag" => "mid_turn_flag",
                    p => FLAG_KINDS
                        .iter()
                        .find(|k| p.replace("_end_flag", "_endflag") == **k)
                        .copied()
                        .unwrap_or("leg_endflag"),
                };
                let list = self.flags.entry(kind).or_default();
                return add_flag_spec(list, v).is_ok();
            }
            "mid_leg_pct" | "mid_turn_pct" => match parse_num(v) {
                Some(p) if (0.0..=100.0).contains(&p) => {
                    if param == "mid_leg_pct" {
                        self.mid_leg_pct = p;
                    } else {
                        self.mid_turn_pct = p;
                    }
                }
                _ => return false,
            },
            "patience" => match parse_num(v) {
                Some(p) => self.patience = p.clamp(1.0, 99.0),
                None => return false,
            },
            "speed" => match parse_num(v) {
                Some(s) if (0.0..=max).contains(&s) => self.speed = s,
                _ => return false,
            },
            "visual_hints" => {
                for h in v.split(',') {
                    let Some((k, x)) = h.split_once('=') else {
                        return false;
                    };
                    let (k, x) = (k.trim().to_ascii_lowercase(), x.trim());
                    let base = k
                        .strip_prefix("nextpt_")
                        .or_else(|| k.strip_prefix("legpt_"))
                        .or_else(|| k.strip_prefix("turn_"))
                        .unwrap_or(&k);
                    let ok = match base {
                        "vertex_size" | "edge_size" => parse_num(x).is_some_and(|s| s >= 0.0),
                        "vertex_color" | "edge_color" | "label_color" => !x.is_empty(),
                        _ => false,
                    };
                    if !ok {
                        return false;
                    }
                    self.hints.insert(k.clone(), x.to_string());
                }
            }
            _ => {
                self.preview_pending = true;
                return self.leg.set_param(param, v);
            }
        }
        true
    }
    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        if self.legs.max_repeats > 0 {
            core.perpetual = true;
        }
        if !self.leg.valid() {
            core.post_wmessage("Invalid or unset legrun");
        }
        if self.leg.modified {
            if let (Some(p1), Some(p2)) = (self.leg.p1, self.leg.p2) {
                self.legs.set_points(vec![p1, p2], true);
            }
            if self.mode.is_turn() {
                self.post_turn_seglist(core, false);
                self.post_steer_points(core, false);
            }
            self.mode = Mode::Init;
            core.post("LR_MODE", Mode::Init.name());
            self.leg.modified = false;
        }
        self.post_settings(core);
    }
    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.erase_all(core);
        self.legs.cpa = -1.0;
        self.turn.cpa = -1.0;
    }
    fn on_idle_to_run(&mut self, _core: &mut BehaviorCore, _ctx: &BhvCtx) {
        self.preview_pending = true;
        self.mode = match self.mode {
            Mode::Turn1 => Mode::Leg2,
            Mode::Turn2 => Mode::Leg1,
            m => m,
        };
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let (Some(x), Some(y)) = (ctx.info.double_val("NAV_X"), ctx.info.double_val("NAV_Y"))
        else {
            core.post_emessage("No ownship X/Y info in info_buffer.");
            self.erase_all(core);
            return None;
        };
        if ctx.info.double_val("NAV_SPEED").is_none() {
            core.post_wmessage("No ownship speed info in info_buffer");
        }
        if let Some((lx, ly)) = self.odo_last {
            if !self.odo_paused {
                self.odometer += dist_point_to_point(lx, ly, x, y);
            }
        }
        self.odo_last = Some((x, y));
        self.osx = x;
        self.osy = y;
        if !self.leg.valid() {
            return None;
        }
        let now = ctx.info.time();
        if self.mode == Mode::Init {
            self.init_leg_mode(core, now);
        }
        if self.preview_pending {
            self.post_turn_preview(core, true);
        }
        let mut ok = if self.mode.is_turn() {
            self.run_turn_mode(core, ctx)
        } else {
            self.run_leg_mode(core, ctx)
        };
        self.handle_mode_switch(core, now);
        if !ok {
            ok = if self.mode.is_turn() {
                self.run_turn_mode(core, ctx)
            } else {
                self.run_leg_mode(core, ctx)
            };
        }
        if !ok {
            return None;
        }
        let now_speed = if self.leg_spds_curr > 0.0 {
            self.leg_spds_curr
        } else {
            self.speed
        };
        core.post("LR_NOW_SPD", now_speed);
        let spd = speed_spd(core, now_speed, 70.0, 20.0)?;
        let bearing = rel_ang(x, y, self.trackpt.0, self.trackpt.1);
        let crs = course_peak(core, bearing, 0.0, 180.0, 0.0)?;
        couple_weighted(&crs, &spd, self.patience, Some(core.pwt))
    }
    fn macro_value(&self, name: &str) -> Option<String> {
        let (x, y) = (self.osx, self.osy);
        let e = &self.legs;
        Some(match name {
            "SPEED" => format_double(self.speed),
            "NI" => e.ix.to_string(),
            "NX" => format_double(e.point().0),
            "CYCLES" => e.repeats_sofar.to_string(),
            "CYCREM" => {
                let rem = e.max_repeats - i64::from(e.repeats_sofar);
                rem.max(0).to_string()
            }
            "WPTS_HIT" => e.hits.to_string(),
            "MODE" => self.mode.name().to_string(),
            "DIST_NP" => format_double(e.dist_to_next(x, y)),
            "DIST_PP" => format_double(e.dist_to_prev(x, y)),
            "PCT_NP" => format_double(e.pct_to_next(x, y)),
            "LEG_ODO" => format_double(self.odometer),
            "LEG_ID" => (self.leg_count1 + self.leg_count2).to_string(),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{argmax2, bhv, Driver, Nav};
    use super::*;
    use crate::logic::Value;

    const DOM: &str = "course:0:359:360 speed:0:4:41";

    fn lines() -> Vec<(&'static str, &'static str)> {
        vec![
            ("p1", "0,0"),
            ("p2", "0,100"),
            ("turn_rad", "10"),
            ("speed", "2"),
            ("capture_radius", "5"),
            ("slip_radius", "10"),
            ("leg_endflag", "LEGS = $[LEG_ID]"),
            ("turn_endflag", "TURNED = true"),
        ]
    }

    /// Drives the vehicle toward the track point at 2 m per step.
    fn fly(d: &mut Driver, pos: &mut (f64, f64), steps: usize) -> Vec<String> {
        let mut modes = Vec::new();
        let mut t = d.info.time();
        for _ in 0..steps {
            t += 1.0;
            let o = d.step(t, &Nav::at(pos.0, pos.1, 0.0, 2.0));
            if let Some(Value::Str(m)) = o.last("LR_MODE") {
                modes.push(m.clone());
            }
            let Some(f) = o.f else { continue };
            let (c, _) = argmax2(&f);
            *pos = project_point(f64::from(c), 2.0, pos.0, pos.1);
        }
        modes
    }

    #[test]
    fn legs_and_turns_alternate() {
        let mut d = Driver::new("BHV_LegRun", DOM, &lines());
        let mut pos = (0.0, 50.0);
        let modes = fly(&mut d, &mut pos, 400);
        assert!(modes.len() >= 5, "{modes:?}");
        assert_eq!(&modes[..5], ["leg1", "turn1", "leg2", "turn2", "leg1"]);
        // The vehicle stays near the leg line between the turns.
        assert!(
            pos.0.abs() < 40.0 && pos.1 > -60.0 && pos.1 < 160.0,
            "{pos:?}"
        );
    }

    #[test]
    fn first_leg_heads_to_p1_and_flags_post() {
        let mut d = Driver::new("BHV_LegRun", DOM, &lines());
        let o = d.step(0.0, &Nav::at(0.0, 50.0, 0.0, 2.0));
        assert_eq!(o.last("LR_MODE"), Some(&Value::Str("leg1".into())));
        assert!(
            matches!(o.last("LR_MODE_REPORT"), Some(Value::Str(s)) if s == "vname=abe,mode=leg1,utc=0")
        );
        assert_eq!(
            argmax2(o.f.as_ref().unwrap()),
            (180, 20),
            "south to p1 at 2 m/s"
        );
        assert_eq!(o.last("LR_NOW_SPD"), Some(&Value::Double(2.0)));
        // Arrive at p1: leg end, turn starts.
        let o = d.step(1.0, &Nav::at(0.0, 2.0, 180.0, 2.0));
        // LEG_ID counts finished legs; the flag posts before the count goes up.
        assert_eq!(o.last("LEGS"), Some(&Value::Double(0.0)));
        assert_eq!(o.last("LR_MODE"), Some(&Value::Str("turn1".into())));
        assert!(o.f.is_some());
        assert!(matches!(o.last("VIEW_SEGLIST"), Some(Value::Str(s)) if s.contains("abe_turn")));
    }

    #[test]
    fn invalid_without_turn_radius_and_parameter_rules() {
        let mut d = Driver::new("BHV_LegRun", DOM, &[("p1", "0,0"), ("p2", "0,100")]);
        let o = d.step(0.0, &Nav::at(0.0, 50.0, 0.0, 2.0));
        assert!(o.f.is_none());
        assert!(o.posts.iter().any(
            |(v, x)| v == "BHV_WARNING" && matches!(x, Value::Str(s) if s.contains("Invalid"))
        ));
        let (mut b, mut core) = bhv("BHV_LegRun", DOM, &[]);
        assert!(b.set_param(&mut core, "leg", "0:0:90:100"));
        assert!(b.set_param(&mut core, "leg", "x=0,y=0,ang=90,len=100"));
        assert!(!b.set_param(&mut core, "leg", "x=0,y=0,ang=90"));
        assert!(
            !b.set_param(&mut core, "legflag", "A=1"),
            "not a LegRun parameter"
        );
        assert!(!b.set_param(&mut core, "speed", "9"), "above the domain");
        assert!(b.set_param(&mut core, "leg_spds", "1,2:3"));
        assert!(!b.set_param(&mut core, "leg_spds", "5"));
        assert!(b.set_param(
            &mut core,
            "visual_hints",
            "turn_edge_color=red,nextpt_vertex_size=4"
        ));
        assert!(!b.set_param(&mut core, "visual_hints", "bogus=1"));
        assert!(!b.set_param(&mut core, "init_leg_mode", "sideways"));
        assert!(core.perpetual, "always perpetual");
    }

    #[test]
    fn leg_by_center_and_speed_schedule() {
        let mut l = Leg::new();
        assert!(l.set_leg("10:20:90:40"));
        let (p1, p2) = (l.p1.unwrap(), l.p2.unwrap());
        assert!((p1.0 + 10.0).abs() < 1e-9 && (p1.1 - 20.0).abs() < 1e-9);
        assert!((p2.0 - 30.0).abs() < 1e-9 && (p2.1 - 20.0).abs() < 1e-9);
        assert!(l.set_param("shift_pt", "0,0"));
        assert!((l.p2.unwrap().0 - 20.0).abs() < 1e-9);
        let mut lines = lines();
        lines.push(("leg_spds", "1,3"));
        let mut d = Driver::new("BHV_LegRun", DOM, &lines);
        let mut pos = (0.0, 50.0);
        fly(&mut d, &mut pos, 5);
        // The first leg is before any switch: cruise speed; speeds apply from leg2 on.
        assert_eq!(d.slot.bhv.macro_value("MODE").as_deref(), Some("leg1"));
    }
}
