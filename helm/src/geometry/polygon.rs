//! `XYPolygon` (spec §9.1): a seglist closed into a polygon, with convexity as the
//! reference defines it (`XYPolygon::determine_convexity`: every edge has all other
//! vertices strictly on one side, at least 3 vertices), containment, distance to the
//! boundary and the closest boundary point. Parsing lives in [`super::format`].

use super::point::{closest_point_on_seg, dist_point_to_point, inactive_spec};
use super::seglist::{pts_spec, Vertex, XYSegList};
use super::{join_spec, ObjectParams};

/// A polygon: vertices in order (the closing edge is implicit), object params, and the
/// per-edge side bookkeeping the reference uses for convexity and containment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XYPolygon {
    verts: Vec<Vertex>,
    /// Label, colours, `active`, ...
    pub obj: ObjectParams,
    /// For edge i (vertex i → i+1): which side (0/1) all other vertices lie on, or -1.
    side: Vec<i8>,
    convex: bool,
}

/// Which side of the line through `(x1,y1)-(x2,y2)` the point `(x3,y3)` is on, as the
/// reference's `XYPolygon::side`: 0 below (right of a vertical line), 1 above (left),
/// 2 on the line (also when the line is a point).
fn side(x1: f64, y1: f64, x2: f64, y2: f64, x3: f64, y3: f64) -> i8 {
    if x1 == x2 {
        if y1 == y2 {
            return 2;
        }
        return if x3 > x1 {
            0
        } else if x3 < x1 {
            1
        } else {
            2
        };
    }
    let m = (y2 - y1) / (x2 - x1);
    let b = y2 - m * x2;
    let y = m * x3 + b;
    if y > y3 {
        0
    } else if y < y3 {
        1
    } else {
        2
    }
}

impl XYPolygon {
    /// A polygon from vertices; convexity is determined immediately.
    pub fn new(verts: Vec<Vertex>, obj: ObjectParams) -> Self {
        let mut p = XYPolygon {
            verts,
            obj,
            side: Vec::new(),
            convex: false,
        };
        p.determine_convexity();
        p
    }

    /// A polygon through the given `(x, y)` points with default object params.
    pub fn from_points(pts: &[(f64, f64)]) -> Self {
        XYPolygon::new(
            pts.iter().map(|&(x, y)| Vertex::new(x, y)).collect(),
            ObjectParams::default(),
        )
    }

    /// The vertices in order.
    pub fn vertices(&self) -> &[Vertex] {
        &self.verts
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.verts.len()
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.verts.is_empty()
    }

    /// True if the polygon is convex by the reference's definition.
    pub fn is_convex(&self) -> bool {
        self.convex
    }

    fn edge(&self, i: usize) -> (f64, f64, f64, f64) {
        let a = &self.verts[i];
        let b = &self.verts[(i + 1) % self.verts.len()];
        (a.x, a.y, b.x, b.y)
    }

    fn determine_convexity(&mut self) {
        let n = self.verts.len();
        self.side = vec![-1; n];
        if n >= 3 {
            for i in 0..n {
                let (x1, y1, x2, y2) = self.edge(i);
                let j_next = (i + 1) % n;
                let mut s: i8 = -1;
                let mut fresh = true;
                for (j, v) in self.verts.iter().enumerate() {
                    if j == i || j == j_next {
                        continue;
                    }
                    let vs = side(x1, y1, x2, y2, v.x, v.y);
                    if vs == 2 {
                        continue;
                    }
                    if fresh {
                        s = vs;
                        fresh = false;
                    } else if vs != s {
                        s = -1;
                    }
                }
                self.side[i] = s;
            }
        }
        self.convex = n >= 3 && self.side.iter().all(|&s| s != -1);
    }

    /// True if `(x, y)` is inside or on the boundary. Always false for a non-convex
    /// polygon, as in the reference.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        if !self.convex {
            return false;
        }
        (0..self.verts.len()).all(|i| {
            let (x1, y1, x2, y2) = self.edge(i);
            let vs = side(x1, y1, x2, y2, x, y);
            vs == 2 || vs == self.side[i]
        })
    }

    /// Distance from `(x, y)` to the nearest edge (the reference's `dist_to_poly`), 0 on
    /// the boundary, positive inside too; `None` when empty.
    pub fn dist_to_poly(&self, x: f64, y: f64) -> Option<f64> {
        self.closest_point(x, y)
            .map(|(cx, cy)| dist_point_to_point(cx, cy, x, y))
    }

    /// The boundary point closest to `(x, y)`; `None` when empty.
    pub fn closest_point(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let n = self.verts.len();
        match n {
            0 => None,
            1 => Some((self.verts[0].x, self.verts[0].y)),
            _ => {
                let edges = if n == 2 { 1 } else { n };
                let mut best: Option<((f64, f64), f64)> = None;
                for i in 0..edges {
                    let (x1, y1, x2, y2) = self.edge(i);
                    let c = closest_point_on_seg(x1, y1, x2, y2, x, y);
                    let d = dist_point_to_point(c.0, c.1, x, y);
                    if best.is_none_or(|(_, bd)| d < bd) {
                        best = Some((c, d));
                    }
                }
                best.map(|(c, _)| c)
            }
        }
    }

    /// The vertex mean (center used for radial shapes).
    pub fn center(&self) -> (f64, f64) {
        self.to_seglist().center()
    }

    /// Snap every coordinate to a multiple of `snap`, refusing (and returning false) if a
    /// convex polygon would become non-convex, as the reference's `apply_snap`.
    pub fn apply_snap(&mut self, snap: f64) -> bool {
        let before = self.clone();
        let mut sl = self.to_seglist();
        sl.apply_snap(snap);
        self.verts = sl.verts;
        self.determine_convexity();
        if self.convex || !before.convex {
            true
        } else {
            *self = before;
            false
        }
    }

    /// The vertices as an open seglist (same order, same object params).
    pub fn to_seglist(&self) -> XYSegList {
        XYSegList {
            verts: self.verts.clone(),
            obj: self.obj.clone(),
        }
    }

    /// A seglist starting at the vertex closest to `(x, y)` and walking the polygon in
    /// order (the reference's `exportSegList`).
    pub fn export_seglist(&self, x: f64, y: f64) -> XYSegList {
        let n = self.verts.len();
        let start = self.to_seglist().closest_vertex(x, y).unwrap_or(0);
        let mut out = XYSegList::default();
        for k in 0..n {
            let v = &self.verts[(start + k) % n];
            out.add_vertex(v.x, v.y);
        }
        out
    }

    /// The `VIEW_POLYGON` spec with the default precision of 1 decimal.
    pub fn spec(&self) -> String {
        self.spec_prec(1)
    }

    /// The spec with `prec` decimals: `pts={...}` then object params.
    pub fn spec_prec(&self, prec: usize) -> String {
        join_spec(pts_spec(&self.verts, prec), self.obj.spec(None))
    }

    /// The erase spec `pts={0,0:9,0:0,9},active=false,label=<label>`.
    pub fn spec_inactive(&self) -> String {
        inactive_spec("pts={0,0:9,0:0,9}", &self.obj.label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hexagon() -> XYPolygon {
        XYPolygon::from_points(&[
            (-10.0, -30.0),
            (-30.0, -65.0),
            (-10.0, -100.0),
            (30.0, -100.0),
            (50.0, -65.0),
            (30.0, -30.0),
        ])
    }

    #[test]
    fn convexity() {
        assert!(hexagon().is_convex());
        // A dart (non-convex quadrilateral).
        let dart = XYPolygon::from_points(&[(0.0, 0.0), (5.0, 2.0), (10.0, 0.0), (5.0, 10.0)]);
        assert!(!dart.is_convex());
        // Fewer than three vertices is never convex; collinear vertices are not either.
        assert!(!XYPolygon::from_points(&[(0.0, 0.0), (1.0, 1.0)]).is_convex());
        assert!(!XYPolygon::from_points(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).is_convex());
        // Either winding is convex.
        let mut pts = vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)];
        assert!(XYPolygon::from_points(&pts).is_convex());
        pts.reverse();
        assert!(XYPolygon::from_points(&pts).is_convex());
    }

    #[test]
    fn containment_and_distance() {
        let h = hexagon();
        assert!(h.contains(10.0, -65.0));
        assert!(h.contains(-10.0, -30.0));
        assert!(!h.contains(10.0, 10.0));
        assert_eq!(h.dist_to_poly(10.0, -20.0), Some(10.0));
        assert_eq!(h.closest_point(10.0, -20.0), Some((10.0, -30.0)));
        assert_eq!(h.dist_to_poly(10.0, -35.0), Some(5.0));
        let dart = XYPolygon::from_points(&[(0.0, 0.0), (5.0, 2.0), (10.0, 0.0), (5.0, 10.0)]);
        assert!(!dart.contains(5.0, 5.0));
        assert_eq!(XYPolygon::default().dist_to_poly(0.0, 0.0), None);
    }

    #[test]
    fn spec_matches_trace_format() {
        let mut h = hexagon();
        h.obj.label = "area_a".into();
        h.obj.edge_color = Some("white".into());
        h.obj.vertex_color = Some("invisible".into());
        h.obj.vertex_size = Some(0.0);
        h.obj.edge_size = Some(1.0);
        assert_eq!(
            h.spec(),
            "pts={-10,-30:-30,-65:-10,-100:30,-100:50,-65:30,-30},label=area_a,\
             edge_color=white,vertex_color=invisible,vertex_size=0,edge_size=1"
        );
        let e = h.export_seglist(40.0, -100.0);
        assert_eq!((e.verts[0].x, e.verts[0].y), (30.0, -100.0));
        assert_eq!(e.len(), 6);
    }

    #[test]
    fn snap_keeps_convexity() {
        let mut p = XYPolygon::from_points(&[(0.1, 0.1), (10.2, 0.3), (5.4, 8.6)]);
        assert!(p.apply_snap(1.0));
        assert_eq!(p.vertices()[1].x, 10.0);
        // Snapping that would collapse the triangle is refused.
        let mut thin = XYPolygon::from_points(&[(0.0, 0.0), (10.0, 0.0), (5.0, 0.2)]);
        assert!(thin.is_convex());
        assert!(!thin.apply_snap(1.0));
        assert!(thin.is_convex());
    }
}
