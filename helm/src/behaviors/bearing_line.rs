//! BHV_BearingLine: a visual aid without objective (spec §8.11), MOOS-IvP's test of
//! dynamic spawning (s5_echo clones one per `BEARING_POINT`). Each running iteration it
//! draws `VIEW_SEGLIST` from the vehicle toward `bearing_point`, `line_pct` percent
//! (0..100, default 50) of the way, labelled `<us>_<name>`, and `VIEW_POINT` of the
//! bearing point (label `x,y` rounded to metres), active while `show_pt` (default
//! true). Missing `NAV_X`/`NAV_Y` post warnings and read as 0.

use super::{parse_bool, parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::angle::{project_point, rel_ang};
use crate::geometry::format::parse_point;
use crate::geometry::point::dist_point_to_point;
use crate::geometry::{XYPoint, XYSegList};
use crate::ivp::IvpFunction;

/// BHV_BearingLine.
#[derive(Debug, Clone)]
pub struct BearingLine {
    point: XYPoint,
    line_pct: f64,
    show_pt: bool,
}

impl BearingLine {
    /// Defaults of §8.11: bearing point (0,0), 50 %, point shown.
    pub fn new() -> Self {
        BearingLine {
            point: XYPoint::new(0.0, 0.0),
            line_pct: 50.0,
            show_pt: true,
        }
    }
}

impl Default for BearingLine {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for BearingLine {
    fn kind(&self) -> &'static str {
        "BHV_BearingLine"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &[]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &["NAV_X", "NAV_Y"]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        match param {
            "bearing_point" => match parse_point(value.trim()) {
                Ok(p) => {
                    let mut pt = XYPoint::new(p.x, p.y);
                    pt.obj.label = format!("{:.0},{:.0}", p.x, p.y);
                    self.point = pt;
                }
                Err(_) => return false,
            },
            "line_pct" => match parse_num(value) {
                Some(v) => self.line_pct = v.clamp(0.0, 100.0),
                None => return false,
            },
            "show_pt" => match parse_bool(value) {
                Some(b) => self.show_pt = b,
                None => return false,
            },
            _ => return false,
        }
        true
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let x = ctx.info.double_val("NAV_X").unwrap_or_else(|| {
            core.post_wmessage("No NAV_X info in the info_buffer");
            0.0
        });
        let y = ctx.info.double_val("NAV_Y").unwrap_or_else(|| {
            core.post_wmessage("No NAV_Y info in the info_buffer");
            0.0
        });
        let (bx, by) = (self.point.x, self.point.y);
        let len = self.line_pct / 100.0 * dist_point_to_point(x, y, bx, by);
        let end = project_point(rel_ang(x, y, bx, by), len, x, y);
        let mut s = XYSegList::from_points(&[(x, y), end]);
        s.obj.label = format!("{}_{}", core.us, core.name);
        s.obj.active = Some(true);
        core.post("VIEW_SEGLIST", s.spec());
        let mut p = self.point.clone();
        p.obj.active = Some(self.show_pt);
        core.post("VIEW_POINT", p.spec());
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{bhv, run_once, Nav};
    use crate::logic::Value;

    #[test]
    fn line_reaches_the_configured_share_of_the_way() {
        let (mut b, mut core) = bhv(
            "BHV_BearingLine",
            "course:0:359:360 speed:0:4:41",
            &[("bearing_point", "100,-100"), ("line_pct", "50")],
        );
        let (f, posts) = run_once(&mut b, &mut core, &Nav::at(0.0, 0.0, 0.0, 0.0));
        assert!(f.is_none());
        let v = |n: &str| {
            posts
                .iter()
                .find(|(k, _)| k == n)
                .map(|(_, v)| v.clone())
                .unwrap()
        };
        assert_eq!(
            v("VIEW_SEGLIST"),
            Value::Str("pts={0,0:50,-50},active=true,label=abe_b".into())
        );
        assert_eq!(
            v("VIEW_POINT"),
            Value::Str("x=100,y=-100,active=true,label=100,-100".into())
        );
        assert!(b.set_param(&mut core, "show_pt", "false"));
        assert!(b.set_param(&mut core, "line_pct", "250"), "clipped to 100");
        let (_, posts) = run_once(&mut b, &mut core, &Nav::at(0.0, 0.0, 0.0, 0.0));
        assert!(matches!(&posts[0].1, Value::Str(s) if s.starts_with("pts={0,0:100,-100}")));
        assert!(matches!(&posts[1].1, Value::Str(s) if s.contains("active=false")));
        assert!(!b.set_param(&mut core, "bearing_point", "nowhere"));
        assert!(!b.set_param(&mut core, "line_pct", "lots"));
    }
}
