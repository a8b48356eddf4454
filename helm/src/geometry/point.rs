//! `XYPoint` (spec §9.3) and the point/segment primitives of MOOS-IvP's `GeomUtils.cpp`
//! that the other shapes are built on (distances, closest points, segment crossing).

use super::{join_spec, push_num, ObjectParams};

/// A drawable point with object params, as posted in `VIEW_POINT`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XYPoint {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Depth/height field carried by the reference (`z=`), printed when non-zero.
    pub z: f64,
    /// Point transparency (`trans=`, clipped to `[0, 1]`), printed when non-zero.
    pub trans: f64,
    /// Label, colours, `active`, ...
    pub obj: ObjectParams,
}

impl XYPoint {
    /// A point with default object params.
    pub fn new(x: f64, y: f64) -> Self {
        XYPoint {
            x,
            y,
            ..Default::default()
        }
    }

    /// The `VIEW_POINT` spec: `x=<x>,y=<y>[,z=<z>][,trans=<t>],<object params>`
    /// (2 decimals).
    pub fn spec(&self) -> String {
        self.spec_prec(2)
    }

    /// As [`XYPoint::spec`] with an explicit coordinate precision.
    pub fn spec_prec(&self, prec: usize) -> String {
        let mut g = String::with_capacity(64);
        g.push_str("x=");
        push_num(&mut g, self.x, prec);
        g.push_str(",y=");
        push_num(&mut g, self.y, prec);
        if self.z != 0.0 {
            g.push_str(",z=");
            push_num(&mut g, self.z, prec);
        }
        if self.trans != 0.0 {
            g.push_str(",trans=");
            push_num(&mut g, self.trans, 2);
        }
        join_spec(g, self.obj.spec(None))
    }

    /// The erase spec `x=0,y=0,active=false,label=<label>` (reference `get_spec_inactive`).
    pub fn spec_inactive(&self) -> String {
        inactive_spec("x=0,y=0", &self.obj.label)
    }
}

pub(crate) fn inactive_spec(geom: &str, label: &str) -> String {
    if label.is_empty() {
        format!("{geom},active=false")
    } else {
        format!("{geom},active=false,label={label}")
    }
}

/// Euclidean distance between two points.
pub fn dist_point_to_point(x1: f64, y1: f64, x2: f64, y2: f64) -> f64 {
    (x2 - x1).hypot(y2 - y1)
}

/// The point of segment `(x1,y1)-(x2,y2)` closest to `(px,py)`.
pub fn closest_point_on_seg(x1: f64, y1: f64, x2: f64, y2: f64, px: f64, py: f64) -> (f64, f64) {
    let dx = x2 - x1;
    let dy = y2 - y1;
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 || !len2.is_finite() {
        return (x1, y1);
    }
    let t = (((px - x1) * dx + (py - y1) * dy) / len2).clamp(0.0, 1.0);
    (x1 + t * dx, y1 + t * dy)
}

/// Distance from `(px,py)` to the segment `(x1,y1)-(x2,y2)`.
pub fn dist_point_to_seg(x1: f64, y1: f64, x2: f64, y2: f64, px: f64, py: f64) -> f64 {
    let (cx, cy) = closest_point_on_seg(x1, y1, x2, y2, px, py);
    dist_point_to_point(cx, cy, px, py)
}

fn orient(ax: f64, ay: f64, bx: f64, by: f64, cx: f64, cy: f64) -> f64 {
    (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
}

fn on_seg(ax: f64, ay: f64, bx: f64, by: f64, px: f64, py: f64) -> bool {
    px >= ax.min(bx) && px <= ax.max(bx) && py >= ay.min(by) && py <= ay.max(by)
}

/// True if segments `(x1,y1)-(x2,y2)` and `(x3,y3)-(x4,y4)` touch or cross (a degenerate
/// segment is a point), as the reference's `segmentsCross`.
#[allow(clippy::too_many_arguments)]
pub fn segments_cross(
    x1: f64,
    y1: f64,
    x2: f64,
    y2: f64,
    x3: f64,
    y3: f64,
    x4: f64,
    y4: f64,
) -> bool {
    let d1 = orient(x3, y3, x4, y4, x1, y1);
    let d2 = orient(x3, y3, x4, y4, x2, y2);
    let d3 = orient(x1, y1, x2, y2, x3, y3);
    let d4 = orient(x1, y1, x2, y2, x4, y4);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_seg(x3, y3, x4, y4, x1, y1))
        || (d2 == 0.0 && on_seg(x3, y3, x4, y4, x2, y2))
        || (d3 == 0.0 && on_seg(x1, y1, x2, y2, x3, y3))
        || (d4 == 0.0 && on_seg(x1, y1, x2, y2, x4, y4))
}

/// Distance between two segments (0 if they cross).
#[allow(clippy::too_many_arguments)]
pub fn dist_seg_to_seg(
    x1: f64,
    y1: f64,
    x2: f64,
    y2: f64,
    x3: f64,
    y3: f64,
    x4: f64,
    y4: f64,
) -> f64 {
    if segments_cross(x1, y1, x2, y2, x3, y3, x4, y4) {
        return 0.0;
    }
    dist_point_to_seg(x1, y1, x2, y2, x3, y3)
        .min(dist_point_to_seg(x1, y1, x2, y2, x4, y4))
        .min(dist_point_to_seg(x3, y3, x4, y4, x1, y1))
        .min(dist_point_to_seg(x3, y3, x4, y4, x2, y2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_spec_matches_trace_format() {
        let mut p = XYPoint::new(-12.344, 40.126);
        p.obj.label = "v1_wpt".into();
        p.obj.label_color = Some("khaki".into());
        p.obj.vertex_color = Some("white".into());
        p.obj.vertex_size = Some(5.0);
        assert_eq!(
            p.spec(),
            "x=-12.34,y=40.13,label=v1_wpt,label_color=khaki,vertex_color=white,vertex_size=5"
        );
        assert_eq!(p.spec_inactive(), "x=0,y=0,active=false,label=v1_wpt");
    }

    #[test]
    fn segment_primitives() {
        assert_eq!(dist_point_to_seg(0.0, 0.0, 10.0, 0.0, 5.0, 3.0), 3.0);
        assert_eq!(dist_point_to_seg(0.0, 0.0, 10.0, 0.0, -4.0, 3.0), 5.0);
        assert_eq!(dist_point_to_seg(1.0, 1.0, 1.0, 1.0, 4.0, 5.0), 5.0);
        assert!(segments_cross(0.0, 0.0, 10.0, 10.0, 0.0, 10.0, 10.0, 0.0));
        assert!(!segments_cross(0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 2.0));
        assert!(segments_cross(0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 1.0, 0.0));
        assert_eq!(dist_seg_to_seg(0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 1.0, 2.0), 2.0);
    }
}
