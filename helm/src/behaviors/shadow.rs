//! BHV_Shadow: match a contact's heading and speed (spec §8.14, quirk §14.15; MOOS-IvP
//! `BHV_Shadow`).
//!
//! A contact behaviour over course and speed. Relevance is 1, or 0 at or beyond
//! `pwt_outer_dist` when that is non-zero. Objective: a course ZAIC_PEAK at the
//! contact's heading (wrapping; `heading_peakwidth` 20, `heading_basewidth` 160, summit
//! delta 50, utilities 0..100) coupled 50/50 with a speed ZAIC_PEAK at its speed
//! (`speed_peakwidth` 0.1, `speed_basewidth` 2, summit delta 10), normalised; weight =
//! relevance × priority. Quirk §14.15, reproduced: the reference sets the speed ZAIC's
//! utility range (0..25) on the heading ZAIC after the heading function was extracted,
//! so it has no effect and the speed ZAIC keeps 0..100.
//!
//! Posts `SHADOW_CONTACT_X/Y/SPEED/HEADING` and `SHADOW_RELEVANCE`, each rounded to a
//! whole number as the reference's `postIntMessage` does.

use super::contact_base::{post_int, ContactBase};
use super::{parse_num, Behavior, BehaviorCore, BhvCtx, RunState};
use crate::build::{couple, ZaicPeak};
use crate::ivp::IvpFunction;

/// BHV_Shadow.
#[derive(Debug, Clone)]
pub struct Shadow {
    /// The contact state.
    pub base: ContactBase,
    pwt_outer_dist: f64,
    hdg_peakwidth: f64,
    hdg_basewidth: f64,
    spd_peakwidth: f64,
    spd_basewidth: f64,
}

impl Default for Shadow {
    fn default() -> Self {
        Self::new()
    }
}

impl Shadow {
    /// Defaults of §8.14.
    pub fn new() -> Self {
        Shadow {
            base: ContactBase::new(60.0),
            pwt_outer_dist: 0.0,
            hdg_peakwidth: 20.0,
            hdg_basewidth: 160.0,
            spd_peakwidth: 0.1,
            spd_basewidth: 2.0,
        }
    }

    /// Relevance at `range`.
    pub fn relevance_at(&self, range: f64) -> f64 {
        if self.pwt_outer_dist == 0.0 || range < self.pwt_outer_dist {
            1.0
        } else {
            0.0
        }
    }

    /// The objective for a contact on heading `cnh` at `cnv`.
    pub fn objective(&self, core: &mut BehaviorCore, cnh: f64, cnv: f64) -> Option<IvpFunction> {
        let mut hz = ZaicPeak::new(&core.domain, "course").ok()?;
        hz.set_value_wrap(true);
        let h = hz
            .set_params(
                cnh,
                self.hdg_peakwidth,
                self.hdg_basewidth,
                50.0,
                0.0,
                100.0,
                0,
            )
            .ok()
            .and_then(|_| hz.extract(true).ok());
        let Some(h) = h else {
            core.post_emessage("Unable to generate hdg component of IvP function");
            return None;
        };
        let mut sz = ZaicPeak::new(&core.domain, "speed").ok()?;
        let s = sz
            .set_params(
                cnv,
                self.spd_peakwidth,
                self.spd_basewidth,
                10.0,
                0.0,
                100.0,
                0,
            )
            .ok()
            .and_then(|_| sz.extract(true).ok());
        let Some(s) = s else {
            core.post_emessage("Unable to generate spd component of IvP function");
            return None;
        };
        match couple(&h, &s, 50.0, 50.0) {
            Ok(mut f) => {
                f.normalize(0.0, 100.0);
                Some(f)
            }
            Err(_) => {
                core.post_emessage("Unable to generate coupled IvP function");
                None
            }
        }
    }
}

impl Behavior for Shadow {
    fn kind(&self) -> &'static str {
        "BHV_Shadow"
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
        let slot = match param {
            "pwt_outer_dist" | "max_range" => &mut self.pwt_outer_dist,
            "heading_peakwidth" | "hdg_peakwidth" => &mut self.hdg_peakwidth,
            "heading_basewidth" | "hdg_basewidth" => &mut self.hdg_basewidth,
            "speed_peakwidth" | "spd_peakwidth" => &mut self.spd_peakwidth,
            "speed_basewidth" | "spd_basewidth" => &mut self.spd_basewidth,
            _ => return false,
        };
        match parse_num(v) {
            Some(d) if d >= 0.0 => {
                *slot = d;
                true
            }
            _ => false,
        }
    }

    fn on_set_param_complete(&mut self, core: &mut BehaviorCore) {
        self.base.on_set_param_complete(core);
    }

    fn on_every_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx, state: RunState) {
        self.base.update(core, ctx);
        if state == RunState::Running {
            let b = &self.base;
            b.post_contact_flags(core, ctx, &|n| b.macro_value(n));
        }
    }

    fn on_run_state(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) -> Option<IvpFunction> {
        if !self.base.update_ok {
            return None;
        }
        let relevance = self.relevance_at(self.base.range);
        self.base.relevance = relevance;
        let cn = self.base.cn.clone();
        post_int(core, "SHADOW_CONTACT_X", cn.x);
        post_int(core, "SHADOW_CONTACT_Y", cn.y);
        post_int(core, "SHADOW_CONTACT_SPEED", cn.v);
        post_int(core, "SHADOW_CONTACT_HEADING", cn.h);
        post_int(core, "SHADOW_RELEVANCE", relevance);
        if relevance <= 0.0 {
            return None;
        }
        let mut f = self.objective(core, cn.h, cn.v)?;
        f.set_pwt(relevance * core.pwt);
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
    use crate::logic::{InfoBuffer, Value};

    fn dom() -> Domain {
        "course:0:359:360 speed:0:4:21".parse().unwrap()
    }

    fn run(b: &mut Shadow, c: &mut BehaviorCore, cn: &str) -> Option<IvpFunction> {
        let mut info = InfoBuffer::new(1.0);
        for (v, x) in [
            ("NAV_X", 0.0),
            ("NAV_Y", 0.0),
            ("NAV_HEADING", 0.0),
            ("NAV_SPEED", 1.0),
        ] {
            info.set_double(v, x, 1.0);
        }
        let mut led = ContactLedger::new();
        led.process(cn, "abe", 1.0).unwrap();
        let d = dom();
        let ctx = BhvCtx {
            info: &info,
            helm_domain: &d,
            now: 1.0,
            iteration: 1,
            contacts: &led,
        };
        c.posts.clear();
        b.on_every_state(c, &ctx, RunState::Running);
        b.on_run_state(c, &ctx)
    }

    #[test]
    fn matches_heading_and_speed() {
        let mut b = Shadow::new();
        let mut c = BehaviorCore::new("BHV_Shadow", &dom(), &["course", "speed"]);
        c.name = "sh".into();
        assert!(b.set_param(&mut c, "contact", "ben"));
        assert!(b.set_param(&mut c, "pwt_outer_dist", "200"));
        assert!(!b.set_param(&mut c, "hdg_peakwidth", "-1"));
        let f = run(
            &mut b,
            &mut c,
            "NAME=ben,X=50,Y=50,HDG=350.4,SPD=1.6,TIME=1",
        )
        .unwrap();
        assert_eq!(f.pwt(), 100.0);
        // Peak at (350, 1.6 m/s = index 8): full utility; wrap-around neighbours high.
        let top = f.eval(&[350, 8]).unwrap();
        assert!((top - 100.0).abs() < 1e-6, "{top}");
        assert!(f.eval(&[5, 8]).unwrap() > f.eval(&[300, 8]).unwrap());
        assert!(f.eval(&[350, 8]).unwrap() > f.eval(&[350, 14]).unwrap());
        // Far from both summits: 0 (quirk §14.15 leaves the speed ZAIC at 0..100; the
        // coupler rescales both parts to their weights anyway).
        assert!(f.eval(&[170, 20]).unwrap() < 1e-6);
        let get = |v: &str| c.posts.iter().find(|p| p.var == v).map(|p| p.value.clone());
        assert_eq!(get("SHADOW_CONTACT_HEADING"), Some(Value::Double(350.0)));
        assert_eq!(get("SHADOW_CONTACT_SPEED"), Some(Value::Double(2.0)));
        assert_eq!(get("SHADOW_RELEVANCE"), Some(Value::Double(1.0)));
        assert!(run(&mut b, &mut c, "NAME=ben,X=500,Y=50,HDG=0,SPD=1,TIME=1").is_none());
    }
}
