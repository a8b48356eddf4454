//! BHV_HSLine: a visual aid without objective (spec §8.11): each running iteration it
//! draws `VIEW_SEGLIST` from the vehicle along `DESIRED_HEADING`, `time_on_leg`
//! (default 60 s) long at a speed scaled to dramatise the desired speed: the current
//! `DESIRED_SPEED` times its ratio to the largest desired speed seen so far. Missing
//! inputs post warnings and read as 0. Label `<us>_<name>`.

use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::project_point;
use crate::geometry::XYSegList;
use crate::ivp::IvpFunction;

/// BHV_HSLine.
#[derive(Debug, Clone)]
pub struct HsLine {
    time_on_leg: f64,
    max_des_speed: f64,
}

impl HsLine {
    /// Defaults of §8.11.
    pub fn new() -> Self {
        HsLine {
            time_on_leg: 60.0,
            max_des_speed: -1.0,
        }
    }
}

impl Default for HsLine {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for HsLine {
    fn kind(&self) -> &'static str {
        "BHV_HSLine"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &[]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y", "DESIRED_HEADING", "DESIRED_SPEED"]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        match (param, parse_num(value)) {
            ("time_on_leg", Some(t)) if t > 0.0 => self.time_on_leg = t,
            _ => return false,
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let mut get = |var: &str| match ctx.info.double_val(var) {
            Some(v) => v,
            None => {
                core.post_wmessage(&format!("No {var} info in the info_buffer"));
                0.0
            }
        };
        let hdg = get("DESIRED_HEADING");
        let mut spd = get("DESIRED_SPEED");
        let x = get("NAV_X");
        let y = get("NAV_Y");
        if spd > self.max_des_speed {
            self.max_des_speed = spd;
        }
        if self.max_des_speed > 0.0 {
            spd *= spd / self.max_des_speed;
        }
        let (x2, y2) = project_point(hdg, spd * self.time_on_leg, x, y);
        let mut s = XYSegList::from_points(&[(x, y), (x2, y2)]);
        s.obj.label = format!("{}_{}", core.us, core.name);
        core.post("VIEW_SEGLIST", s.spec());
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, run_once, Nav};
    use crate::logic::Value;

    #[test]
    fn line_follows_desired_heading_and_speed() {
        let (mut b, mut core) = bhv("BHV_HSLine", "course:0:359:360 speed:0:4:41", &[]);
        let nav = Nav::at(10.0, 20.0, 0.0, 1.0)
            .var("DESIRED_HEADING", 90.0)
            .var("DESIRED_SPEED", 2.0);
        let (f, posts) = run_once(&mut b, &mut core, &nav);
        assert!(f.is_none());
        assert_eq!(
            posts,
            [(
                "VIEW_SEGLIST".to_string(),
                Value::Str("pts={10,20:130,20},label=abe_b".into())
            )]
        );
        // Half the largest speed seen: a quarter of the length.
        let nav = Nav::at(10.0, 20.0, 0.0, 1.0)
            .var("DESIRED_HEADING", 0.0)
            .var("DESIRED_SPEED", 1.0);
        let (_, posts) = run_once(&mut b, &mut core, &nav);
        assert_eq!(
            posts[0].1,
            Value::Str("pts={10,20:10,50},label=abe_b".into())
        );
        assert!(!b.set_param(&mut core, "time_on_leg", "0"));
    }
}
