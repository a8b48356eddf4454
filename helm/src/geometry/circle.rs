//! `XYCircle` (spec §9.4): centre, radius and object params, as posted in `VIEW_CIRCLE`.

use super::point::dist_point_to_point;
use super::{fmt_num, join_spec, ObjectParams};

/// A drawable circle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XYCircle {
    /// Centre east, metres.
    pub x: f64,
    /// Centre north, metres.
    pub y: f64,
    /// Radius, metres (≥ 0).
    pub radius: f64,
    /// Number of vertices a viewer should draw with, when given.
    pub vertices: Option<u32>,
    /// Label, colours, `active`, ...
    pub obj: ObjectParams,
}

impl XYCircle {
    /// A circle with default object params.
    pub fn new(x: f64, y: f64, radius: f64) -> Self {
        XYCircle {
            x,
            y,
            radius,
            ..Default::default()
        }
    }

    /// True if `(px, py)` is inside or on the circle.
    pub fn contains(&self, px: f64, py: f64) -> bool {
        dist_point_to_point(self.x, self.y, px, py) <= self.radius
    }

    /// The `VIEW_CIRCLE` spec: `x=<x>,y=<y>,radius=<r>[,vertices=<n>],<object params>`.
    pub fn spec(&self) -> String {
        let mut g = format!(
            "x={},y={},radius={}",
            fmt_num(self.x, 2),
            fmt_num(self.y, 2),
            fmt_num(self.radius, 2)
        );
        if let Some(n) = self.vertices {
            g.push_str(&format!(",vertices={n}"));
        }
        join_spec(g, self.obj.spec(None))
    }

    /// The erase spec: the circle with `active=false` and its label.
    pub fn spec_inactive(&self) -> String {
        let mut c = XYCircle::new(self.x, self.y, self.radius);
        c.obj.label = self.obj.label.clone();
        let g = format!(
            "x={},y={},radius={}",
            fmt_num(c.x, 2),
            fmt_num(c.y, 2),
            fmt_num(c.radius, 2)
        );
        join_spec(g, c.obj.spec(Some(false)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_and_contains() {
        let mut c = XYCircle::new(10.0, -5.5, 25.0);
        c.obj.label = "c1".into();
        c.obj.edge_color = Some("red".into());
        assert_eq!(c.spec(), "x=10,y=-5.5,radius=25,label=c1,edge_color=red");
        assert_eq!(
            c.spec_inactive(),
            "x=10,y=-5.5,radius=25,active=false,label=c1"
        );
        assert!(c.contains(10.0, 19.5));
        assert!(!c.contains(10.0, 19.6));
        c.vertices = Some(36);
        assert!(c.spec().starts_with("x=10,y=-5.5,radius=25,vertices=36,"));
    }
}
