//! BHV_Convoy: follow a contact along its breadcrumb trail (spec §8.21; MOOS-IvP
//! `BHV_Convoy`).
//!
//! A contact behaviour over course and speed. Each running iteration:
//! 1. the contact's speed joins a 5-s history (averages over 2 s and 5 s: `AVG2`,
//!    `AVG5`);
//! 2. a mark is dropped at the contact's position when it is more than
//!    `inter_mark_range` (10 m) from the newest mark (the first one unconditionally);
//!    the trail length (sum of the legs between marks) is kept, and while it exceeds
//!    `max_mark_range` (150 m) the oldest mark is removed — one per iteration, as in the
//!    reference;
//! 3. marks within `radius` (5 m) of ownship are consumed oldest first; with none left
//!    there is no function;
//! 4. the set speed: 0 within `rng_estop` of the contact; `cruise_speed` if set;
//!    beyond `rng_lagging` the 2-s average × `spd_faster`; beyond `rng_tgating` the
//!    average; closer, × `spd_slower`;
//! 5. the objective: speed ZAIC_PEAK at the set speed (peak set/2, base 1.6, delta 20)
//!    coupled 50/50 with a course ZAIC_PEAK toward the oldest mark (peak 0, base 180,
//!    delta 50) *summed* with a small preference for the current heading (peak 30, base
//!    180, delta 5, max 20).
//!
//! **The function's weight is never set** (spec §8.21, reproduced): it keeps the
//! reference's IvPFunction default of 10 whatever `pwt` says. `rng_safety` style
//! adjustments run after configuration: `rng_estop ≥ 5`, `rng_tgating ≥ estop + 10`,
//! `rng_lagging ≥ tgating + 10` and `cruise_speed ≤ spd_max`, each with a warning.
//! Posts `TLEN`, `QLEN`, `MXRNG`, `AVG2`, `AVG5`, `WPTX`, `WPTY`, `RANG` and a
//! `VIEW_POINT` per mark (label `<us>_<contact>_<id>`, erased when consumed).

use std::collections::VecDeque;

use super::contact_base::ContactBase;
use super::{parse_num, Behavior, BehaviorCore, BhvCtx, RunState};
use crate::build::{couple, ZaicPeak};
use crate::geometry::angle::rel_ang;
use crate::geometry::XYPoint;
use crate::ivp::IvpFunction;

/// The weight a reference IvPFunction has until it is set.
pub const DEFAULT_FUNCTION_PWT: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Mark {
    x: f64,
    y: f64,
    id: u32,
}

/// BHV_Convoy.
#[derive(Debug, Clone)]
pub struct Convoy {
    /// The contact state.
    pub base: ContactBase,
    radius: f64,
    nm_radius: f64,
    inter_mark_range: f64,
    max_mark_range: f64,
    cruise_speed: f64,
    spd_max: f64,
    spd_slower: f64,
    spd_faster: f64,
    rng_estop: f64,
    rng_tgating: f64,
    rng_lagging: f64,
    marks_up_bound: u32,
    // Newest mark at the front.
    marks: VecDeque<Mark>,
    total_length: f64,
    next_id: u32,
    speeds: VecDeque<(f64, f64)>,
    avg2: f64,
    avg5: f64,
    set_speed: f64,
    wpt: (f64, f64),
}

impl Default for Convoy {
    fn default() -> Self {
        Self::new()
    }
}

impl Convoy {
    /// Defaults of §8.21.
    pub fn new() -> Self {
        Convoy {
            base: ContactBase::new(60.0),
            radius: 5.0,
            nm_radius: 20.0,
            inter_mark_range: 10.0,
            max_mark_range: 150.0,
            cruise_speed: -1.0,
            spd_max: 2.0,
            spd_slower: 0.5,
            spd_faster: 1.5,
            rng_estop: 15.0,
            rng_tgating: 30.0,
            rng_lagging: 70.0,
            marks_up_bound: 200,
            marks: VecDeque::new(),
            total_length: 0.0,
            next_id: 0,
            speeds: VecDeque::new(),
            avg2: 0.0,
            avg5: 0.0,
            set_speed: 0.0,
            wpt: (0.0, 0.0),
        }
    }

    /// The speed of the last objective.
    pub fn set_speed(&self) -> f64 {
        self.set_speed
    }

    /// Number of marks in the trail.
    pub fn marks(&self) -> usize {
        self.marks.len()
    }

    /// The trail length (sum of the legs between marks).
    pub fn trail_length(&self) -> f64 {
        self.total_length
    }

    fn label(&self, core: &BehaviorCore, id: u32) -> String {
        format!("{}_{}_{id}", core.us, self.base.contact)
    }

    fn push_mark(&mut self, core: &mut BehaviorCore, x: f64, y: f64) {
        if let Some(n) = self.marks.front() {
            self.total_length += (x - n.x).hypot(y - n.y);
        }
        let id = self.next_id;
        self.marks.push_front(Mark { x, y, id });
        let mut p = XYPoint::new(x, y);
        p.obj.label = self.label(core, id);
        p.obj.label_color = Some("invisible".into());
        p.obj.vertex_color = Some("white".into());
        core.post("VIEW_POINT", p.spec());
        self.next_id += 1;
        if self.next_id > self.marks_up_bound {
            self.next_id = 0;
        }
    }

    fn erase(&self, core: &mut BehaviorCore, id: u32) {
        let mut p = XYPoint::new(0.0, 0.0);
        p.obj.label = self.label(core, id);
        p.obj.active = Some(false);
        core.post("VIEW_POINT", p.spec());
    }

    fn pop_mark(&mut self, core: &mut BehaviorCore) {
        let Some(old) = self.marks.pop_back() else {
            return;
        };
        self.erase(core, old.id);
        if let Some(o) = self.marks.back() {
            self.total_length -= (o.x - old.x).hypot(o.y - old.y);
        }
    }

    fn note_speed(&mut self, now: f64, v: f64) {
        self.speeds.push_front((now, v));
        while self.speeds.back().is_some_and(|&(t, _)| now - t > 5.0) {
            self.speeds.pop_back();
        }
        let avg = |max_age: f64| {
            let (sum, n) = self
                .speeds
                .iter()
                .filter(|(t, _)| now - t <= max_age)
                .fold((0.0, 0u32), |(s, n), (_, v)| (s + v, n + 1));
            (n > 0).then(|| sum / f64::from(n))
        };
        if let Some(a) = avg(5.0) {
            self.avg5 = a;
        }
        if let Some(a) = avg(2.0) {
            self.avg2 = a;
        }
    }

    fn update_set_speed(&mut self) {
        let r = self.base.range;
        self.set_speed = if r < self.rng_estop {
            0.0
        } else if self.cruise_speed > 0.0 {
            self.cruise_speed
        } else if r > self.rng_lagging {
            self.avg2 * self.spd_faster
        } else if r > self.rng_tgating {
            self.avg2
        } else {
            self.avg2 * self.spd_slower
        };
    }

    fn objective(&self, core: &mut BehaviorCore) -> Option<IvpFunction> {
        let mut sz = ZaicPeak::new(&core.domain, "speed").ok()?;
        let s = self.set_speed;
        let spd = sz
            .set_params(s, s / 2.0, 1.6, 20.0, 0.0, 100.0, 0)
            .ok()
            .and_then(|_| sz.extract(true).ok());
        if spd.is_none() {
            core.post_wmessage("Failure on the SPD ZAIC via ZAIC_PEAK utility");
        }
        let os = self.base.os;
        let bng = rel_ang(os.x, os.y, self.wpt.0, self.wpt.1);
        core.post("RANG", bng);
        let mut cz = ZaicPeak::new(&core.domain, "course").ok()?;
        cz.set_value_wrap(true);
        let ok = cz.set_params(bng, 0.0, 180.0, 50.0, 0.0, 100.0, 0).is_ok() && {
            let ix = cz.add_component();
            cz.set_params(os.h, 30.0, 180.0, 5.0, 0.0, 20.0, ix).is_ok()
        };
        let crs = if ok { cz.extract(false).ok() } else { None };
        if crs.is_none() {
            core.post_wmessage("Failure on the CRS ZAIC");
        }
        let f = couple(&crs?, &spd?, 0.5, 0.5).ok();
        if f.is_none() {
            core.post_wmessage("Failure on the CRS_SPD COUPLER");
        }
        f
    }
}

impl Behavior for Convoy {
    fn kind(&self) -> &'static str {
        "BHV_Convoy"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "NAV_SPEED", "NAV_HEADING"]
    }

    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        if let Some(ok) = self.base.set_param(param, v) {
            return ok;
        }
        let n = parse_num(v);
        let (slot, ok) = match param {
            "nm_radius" => (&mut self.nm_radius, n.is_some_and(|d| d >= 0.0)),
            "radius" => (&mut self.radius, n.is_some_and(|d| d >= 0.0)),
            "max_mark_range" => (&mut self.max_mark_range, n.is_some_and(|d| d > 0.0)),
            "inter_mark_range" => (&mut self.inter_mark_range, n.is_some_and(|d| d > 0.0)),
            "cruise_speed" => (&mut self.cruise_speed, n.is_some_and(|d| d > 0.0)),
            "spd_max" => (&mut self.spd_max, n.is_some_and(|d| d > 0.0)),
            "spd_slower" => (&mut self.spd_slower, n.is_some_and(|d| d > 0.0 && d <= 1.0)),
            "spd_faster" => (
                &mut self.spd_faster,
                n.is_some_and(|d| (1.0..=3.0).contains(&d)),
            ),
            "rng_estop" => (&mut self.rng_estop, n.is_some_and(|d| d > 0.0)),
            "rng_tgating" => (&mut self.rng_tgating, n.is_some_and(|d| d > 0.0)),
            "rng_lagging" => (&mut self.rng_lagging, n.is_some_and(|d| d > 0.0)),
            _ => return false,
        };
        if ok {
            *slot = n.unwrap_or(*slot);
        }
        ok
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        self.base.on_set_param_complete(core);
        if self.inter_mark_range > 0.0 {
            self.marks_up_bound = (self.max_mark_range / self.inter_mark_range + 1.0) as u32;
        }
        let mut adjusted = false;
        if self.rng_estop < 5.0 {
            self.rng_estop = 5.0;
            adjusted = true;
        }
        if self.rng_tgating < self.rng_estop + 10.0 {
            self.rng_tgating = self.rng_estop + 10.0;
            adjusted = true;
        }
        if self.rng_lagging < self.rng_tgating + 10.0 {
            self.rng_lagging = self.rng_tgating + 10.0;
            adjusted = true;
        }
        if adjusted {
            core.post_wmessage("Safety ranges were auto-adusted bigger.");
        }
        if self.cruise_speed > self.spd_max {
            self.cruise_speed = self.spd_max;
            core.post_wmessage("Cruise speed auto-capped at max speed.");
        }
    }

    fn on_every_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, state: RunState) {
        self.base.update(core, ctx);
        if state == RunState::Running {
            let b = &self.base;
            b.post_contact_flags(core, ctx, &|n| b.macro_value(n));
        }
    }

    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let ids: Vec<u32> = self.marks.iter().map(|m| m.id).collect();
        for id in ids {
            self.erase(core, id);
        }
        self.marks.clear();
        self.total_length = 0.0;
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        if !self.base.update_ok {
            return None;
        }
        core.post("TLEN", self.total_length);
        core.post("QLEN", self.marks.len() as f64);
        core.post("MXRNG", self.max_mark_range);
        let (cx, cy, cv) = (self.base.cn.x, self.base.cn.y, self.base.cn.v);
        self.note_speed(ctx.now, cv);
        core.post("AVG2", self.avg2);
        core.post("AVG5", self.avg5);
        let far = self
            .marks
            .front()
            .is_none_or(|n| (cx - n.x).hypot(cy - n.y) > self.inter_mark_range);
        if far {
            self.push_mark(core, cx, cy);
        }
        if !self.marks.is_empty() && self.total_length > self.max_mark_range {
            self.pop_mark(core);
        }
        let os = self.base.os;
        let mut active = false;
        while let Some(m) = self.marks.back().copied() {
            self.wpt = (m.x, m.y);
            if (os.x - m.x).hypot(os.y - m.y) < self.radius {
                self.pop_mark(core);
            } else {
                active = true;
                break;
            }
        }
        core.post("WPTX", self.wpt.0);
        core.post("WPTY", self.wpt.1);
        if !active {
            return None;
        }
        self.update_set_speed();
        let mut f = self.objective(core)?;
        f.set_pwt(DEFAULT_FUNCTION_PWT);
        Some(f)
    }

    fn contact_name(&self) -> Option<&str> {
        (!self.base.contact.is_empty()).then_some(self.base.contact.as_str())
    }

    fn can_disable(&self) -> bool {
        self.base.can_disable
    }

    fn post_mortem(&self) -> String {
        self.base.post_mortem()
    }

    fn macro_value(&self, name: &str) -> Option<String> {
        self.base.macro_value(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ContactLedger;
    use crate::ivp::Domain;
    use crate::logic::InfoBuffer;

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    fn run(
        b: &mut Convoy,
        c: &mut BehaviorCore,
        now: f64,
        os: (f64, f64),
        cn: (f64, f64),
    ) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(now);
        for (v, x) in [
            ("NAV_X", os.0),
            ("NAV_Y", os.1),
            ("NAV_HEADING", 0.0),
            ("NAV_SPEED", 1.0),
        ] {
            info.set_double(v, x, now);
        }
        let mut led = ContactLedger::new();
        led.process(
            &format!("NAME=ben,X={},Y={},HDG=0,SPD=1.2,TIME={now}", cn.0, cn.1),
            "abe",
            now,
        )
        .unwrap();
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now,
            iteration: 1,
            contacts: &led,
        };
        c.posts.clear();
        b.on_every_state(c, &ctx, RunState::Running);
        b.on_run_state(c, &ctx)
    }

    fn build() -> (Convoy, BehaviorCore) {
        let mut b = Convoy::new();
        let mut c = BehaviorCore::new("BHV_Convoy", &dom(), &["course", "speed"]);
        c.name = "convoy".into();
        c.us = "abe".into();
        assert!(b.set_param(&mut c, "contact", "ben"));
        assert!(b.set_param(&mut c, "max_mark_range", "50"));
        assert!(!b.set_param(&mut c, "spd_faster", "4"));
        b.on_set_param_complete(&mut c);
        (b, c)
    }

    #[test]
    fn breadcrumbs_speed_and_weight() {
        let (mut b, mut c) = build();
        // The contact drives north from y=0; ownship stays 80 m behind at first.
        let mut f = None;
        for k in 0..8 {
            let t = f64::from(k);
            f = run(&mut b, &mut c, t, (0.0, -80.0), (0.0, 12.0 * t));
        }
        let f = f.unwrap();
        assert!(b.trail_length() <= 50.0 + 12.0, "{}", b.trail_length());
        assert!(b.marks() >= 4);
        // Lagging (range > 70): faster than the contact.
        assert!((b.set_speed() - 1.2 * 1.5).abs() < 1e-9);
        assert_eq!(f.pwt(), DEFAULT_FUNCTION_PWT, "the weight is never set");
        // Heading toward the oldest mark (due north of ownship).
        assert!(f.eval(&[0, 9]).unwrap() > f.eval(&[90, 9]).unwrap());
        // Within the estop range: speed 0.
        run(&mut b, &mut c, 8.0, (0.0, 90.0), (0.0, 96.0)).unwrap();
        assert_eq!(b.set_speed(), 0.0);
        assert!(c.posts.iter().any(|p| p.var == "VIEW_POINT"));
    }

    #[test]
    fn no_function_when_all_marks_consumed() {
        let (mut b, mut c) = build();
        assert!(
            run(&mut b, &mut c, 0.0, (0.0, 0.0), (0.0, 2.0)).is_none(),
            "the only mark is within radius"
        );
        assert_eq!(b.marks(), 0);
    }
}
