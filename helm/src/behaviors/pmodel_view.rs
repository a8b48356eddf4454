//! BHV_PModelView: draws the helm platform model's turn path toward the desired heading
//! (spec §8.26), no objective.
//!
//! Each running iteration with `DESIRED_SPEED ≠ 0` it posts `VIEW_SEGLR` (label
//! `<us>_seglr`, ray length 20, head size 1, vertex size 2, vertex colour lime_green);
//! on run → idle it posts the same seglr with `active=false`. `edge_color`,
//! `vertex_color` and `vertex_size` are accepted and stored but, as in the reference,
//! not applied to the drawing.
//!
//! The path comes from the platform model, which the reference builds from the helm's
//! `pmgen` settings. This helm has no platform-model generator, so the model has no
//! turn spokes and the path is what the reference draws for such a model: the
//! holonomic turn, a single vertex at ownship with the ray toward `DESIRED_HEADING`.
//! `DESIRED_HEADING`/`DESIRED_SPEED` are the helm's own previous decision, read from
//! the InfoBuffer (0 when unknown).

use super::nav::OwnNav;
use super::{parse_num, Behavior, BehaviorCore, BhvCtx};
use crate::geometry::{join_spec, push_num};
use crate::ivp::IvpFunction;

/// BHV_PModelView.
#[derive(Debug, Clone)]
pub struct PModelView {
    edge_color: String,
    vertex_color: String,
    vertex_size: f64,
    des_hdg: f64,
    osx: f64,
    osy: f64,
}

impl PModelView {
    /// Defaults of §8.26.
    pub fn new() -> Self {
        PModelView {
            edge_color: "white".into(),
            vertex_color: "white".into(),
            vertex_size: 3.0,
            des_hdg: 0.0,
            osx: 0.0,
            osy: 0.0,
        }
    }

    /// The turn seglr spec: `pts={x,y},ray=<hdg>,<object params>,ray_len=..,head_size=..`.
    fn seglr_spec(&self, core: &BehaviorCore, active: bool) -> String {
        let mut g = String::from("pts={");
        push_num(&mut g, self.osx, 2);
        g.push(',');
        push_num(&mut g, self.osy, 2);
        g.push_str("},ray=");
        push_num(&mut g, self.des_hdg, 2);
        let mut obj = crate::geometry::ObjectParams {
            label: format!("{}_seglr", core.us),
            ..Default::default()
        };
        if active {
            obj.vertex_color = Some("lime_green".into());
            obj.vertex_size = Some(2.0);
        } else {
            obj.active = Some(false);
        }
        let mut s = join_spec(g, obj.spec(None));
        s.push_str(",ray_len=20,head_size=1");
        s
    }
}

impl Default for PModelView {
    fn default() -> Self {
        Self::new()
    }
}

impl Behavior for PModelView {
    fn kind(&self) -> &'static str {
        "BHV_PModelView"
    }
    fn sub_domain_vars(&self) -> &'static [&'static str] {
        &["course", "speed"]
    }
    fn info_vars(&self) -> &'static [&'static str] {
        &[
            "NAV_X",
            "NAV_Y",
            "NAV_HEADING",
            "NAV_SPEED",
            "DESIRED_HEADING",
            "DESIRED_SPEED",
        ]
    }
    fn set_param(&mut self, _core: &mut BehaviorCore, param: &str, value: &str) -> bool {
        let v = value.trim();
        match param {
            "edge_color" | "vertex_color" if !v.is_empty() && !v.contains(char::is_whitespace) => {
                if param == "edge_color" {
                    self.edge_color = v.to_string();
                } else {
                    self.vertex_color = v.to_string();
                }
            }
            "vertex_size" => match parse_num(v) {
                Some(s) if s >= 0.0 => self.vertex_size = s,
                _ => return false,
            },
            _ => return false,
        }
        true
    }
    fn on_run_to_idle(&mut self, core: &mut BehaviorCore, _ctx: &BhvCtx) {
        let spec = self.seglr_spec(core, false);
        core.post("VIEW_SEGLR", spec);
    }
    fn on_run_state(&mut self, core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<IvpFunction> {
        let nav = OwnNav::read(core, ctx)?;
        self.osx = nav.x;
        self.osy = nav.y;
        self.des_hdg = ctx.info.double_val("DESIRED_HEADING").unwrap_or(0.0);
        let des_spd = ctx.info.double_val("DESIRED_SPEED").unwrap_or(0.0);
        if des_spd != 0.0 {
            let spec = self.seglr_spec(core, true);
            core.post("VIEW_SEGLR", spec);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{Driver, Nav};
    use crate::logic::Value;

    #[test]
    fn draws_while_moving_and_erases_on_idle() {
        let mut d = Driver::new(
            "BHV_PModelView",
            "course:0:359:360 speed:0:4:41",
            &[("condition", "GO = true"), ("vertex_size", "4")],
        );
        let nav = |go: &str, spd: f64| {
            Nav::at(5.0, -3.5, 10.0, 1.0)
                .var("GO", go)
                .var("DESIRED_HEADING", 45.0)
                .var("DESIRED_SPEED", spd)
        };
        let o = d.step(0.0, &nav("true", 0.0));
        assert_eq!(o.count("VIEW_SEGLR"), 0, "no path at zero speed");
        let o = d.step(1.0, &nav("true", 1.5));
        assert_eq!(
            o.last("VIEW_SEGLR"),
            Some(&Value::Str(
                "pts={5,-3.5},ray=45,label=abe_seglr,vertex_color=lime_green,vertex_size=2,\
                 ray_len=20,head_size=1"
                    .into()
            ))
        );
        let o = d.step(2.0, &nav("false", 1.5));
        assert!(
            matches!(o.last("VIEW_SEGLR"), Some(Value::Str(s)) if s.contains("active=false")),
            "{:?}",
            o.posts
        );
    }
}
