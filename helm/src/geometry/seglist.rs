//! `XYSegList`: an ordered list of vertices with object params (spec §9.2), the shape of
//! waypoint paths and `VIEW_SEGLIST` posts. Parsing lives in [`super::format`].

use super::point::{dist_point_to_point, dist_point_to_seg, inactive_spec};
use super::{join_spec, push_num, snap_to_step, ObjectParams};

/// One vertex: `x,y[,z[,property]]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Vertex {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Extra coordinate, printed when non-zero (or when a property follows).
    pub z: f64,
    /// Free-form property text, printed after `z` when non-empty.
    pub prop: String,
}

impl Vertex {
    /// A vertex with `z = 0` and no property.
    pub fn new(x: f64, y: f64) -> Self {
        Vertex {
            x,
            y,
            ..Default::default()
        }
    }
}

/// An ordered vertex list with object params.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XYSegList {
    /// The vertices in order.
    pub verts: Vec<Vertex>,
    /// Label, colours, `active`, ...
    pub obj: ObjectParams,
}

impl XYSegList {
    /// A seglist through the given `(x, y)` points.
    pub fn from_points(pts: &[(f64, f64)]) -> Self {
        XYSegList {
            verts: pts.iter().map(|&(x, y)| Vertex::new(x, y)).collect(),
            obj: ObjectParams::default(),
        }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.verts.len()
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.verts.is_empty()
    }

    /// Append a vertex.
    pub fn add_vertex(&mut self, x: f64, y: f64) {
        self.verts.push(Vertex::new(x, y));
    }

    /// Total length of the path.
    pub fn length(&self) -> f64 {
        self.verts
            .windows(2)
            .map(|w| dist_point_to_point(w[0].x, w[0].y, w[1].x, w[1].y))
            .sum()
    }

    /// Index of the vertex closest to `(x, y)` (`None` when empty).
    pub fn closest_vertex(&self, x: f64, y: f64) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, v) in self.verts.iter().enumerate() {
            let d = dist_point_to_point(v.x, v.y, x, y);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best.map(|(i, _)| i)
    }

    /// Distance from `(x, y)` to the path (open: no closing edge); `None` when empty.
    pub fn dist_to_point(&self, x: f64, y: f64) -> Option<f64> {
        match self.verts.len() {
            0 => None,
            1 => Some(dist_point_to_point(self.verts[0].x, self.verts[0].y, x, y)),
            _ => self
                .verts
                .windows(2)
                .map(|w| dist_point_to_seg(w[0].x, w[0].y, w[1].x, w[1].y, x, y))
                .reduce(f64::min),
        }
    }

    /// Mean of the vertices (the reference's `get_centroid`-style center used by radial
    /// shapes); `(0,0)` when empty.
    pub fn center(&self) -> (f64, f64) {
        if self.verts.is_empty() {
            return (0.0, 0.0);
        }
        let n = self.verts.len() as f64;
        let sx: f64 = self.verts.iter().map(|v| v.x).sum();
        let sy: f64 = self.verts.iter().map(|v| v.y).sum();
        (sx / n, sy / n)
    }

    /// Round every coordinate to a multiple of `snap` (no-op for `snap <= 0`).
    pub fn apply_snap(&mut self, snap: f64) {
        for v in &mut self.verts {
            v.x = snap_to_step(v.x, snap);
            v.y = snap_to_step(v.y, snap);
        }
    }

    /// Reverse the vertex order.
    pub fn reverse(&mut self) {
        self.verts.reverse();
    }

    /// `pts={x,y:x,y:...}` with `prec` decimals (clipped to 6); z and property appended when
    /// non-zero/non-empty. Empty when there are no vertices.
    pub fn spec_pts(&self, prec: usize) -> String {
        pts_spec(&self.verts, prec)
    }

    /// The `VIEW_SEGLIST` spec with the default precision of 1 decimal.
    pub fn spec(&self) -> String {
        self.spec_prec(1)
    }

    /// The spec with `prec` decimals: points, then object params.
    pub fn spec_prec(&self, prec: usize) -> String {
        join_spec(self.spec_pts(prec), self.obj.spec(None))
    }

    /// The erase spec `pts={0,0:9,0:0,9},active=false,label=<label>`.
    pub fn spec_inactive(&self) -> String {
        inactive_spec("pts={0,0:9,0:0,9}", &self.obj.label)
    }
}

pub(crate) fn pts_spec(verts: &[Vertex], prec: usize) -> String {
    if verts.is_empty() {
        return String::new();
    }
    let prec = prec.min(6);
    let mut s = String::with_capacity(8 + verts.len() * 16);
    s.push_str("pts={");
    for (i, v) in verts.iter().enumerate() {
        if i > 0 {
            s.push(':');
        }
        push_num(&mut s, v.x, prec);
        s.push(',');
        push_num(&mut s, v.y, prec);
        if v.z != 0.0 || !v.prop.is_empty() {
            s.push(',');
            push_num(&mut s, v.z, prec);
        }
        if !v.prop.is_empty() {
            s.push(',');
            s.push_str(&v.prop);
        }
    }
    s.push('}');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_matches_trace_format() {
        let mut s = XYSegList::from_points(&[(12.27, -8.33), (-5.9, 48.86)]);
        s.obj.label = "v1_v2".into();
        s.obj.label_color = Some("white".into());
        s.obj.edge_color = Some("white".into());
        s.obj.time = Some(1234567.891);
        s.obj.duration = Some(100.0);
        assert_eq!(
            s.spec(),
            "pts={12.3,-8.3:-5.9,48.9},label=v1_v2,label_color=white,\
             edge_color=white,time=1234567.89,duration=100"
        );
        assert_eq!(
            s.spec_inactive(),
            "pts={0,0:9,0:0,9},active=false,label=v1_v2"
        );
    }

    #[test]
    fn measures() {
        let s = XYSegList::from_points(&[(0.0, 0.0), (3.0, 4.0), (3.0, 10.0)]);
        assert_eq!(s.length(), 11.0);
        assert_eq!(s.closest_vertex(3.0, 9.0), Some(2));
        assert_eq!(s.dist_to_point(0.0, 10.0), Some(3.0));
        assert_eq!(XYSegList::default().dist_to_point(0.0, 0.0), None);
        let mut v = s.clone();
        v.verts[0].z = 2.0;
        v.verts[1].prop = "p".into();
        assert_eq!(v.spec_pts(1), "pts={0,0,2:3,4,0,p:3,10}");
    }
}
