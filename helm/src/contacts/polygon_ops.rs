//! Polygon operations of obstacle avoidance (spec §8.8): buffer polygons around an
//! obstacle, the distance between a heading ray and a polygon, the bearing extent of a
//! polygon seen from a point, arcs of headings, and the convex hull of sensed points
//! (MOOS-IvP `XYPolyExpander`, `polyRayCPA`, `bearingMinMaxToPolyX`, `polyAft`,
//! `containsAngle`, `ConvexHullGenerator`).
//!
//! Written here rather than taken from a geometry crate: the inputs are small convex
//! polygons and the results must follow the reference's conventions (compass bearings,
//! wrap-aware bearing extents, the rounded-corner buffer with a vertex merge
//! threshold, the degenerate hulls of one or two points), which a general-purpose crate
//! would not give without the same amount of adapter code.

use crate::geometry::angle::{angle180, angle360, project_point, rel_ang};
use crate::geometry::point::dist_point_to_seg;
use crate::geometry::{Vertex, XYPolygon};

/// Twice the signed area (positive = counter-clockwise in x-east/y-north).
fn signed_area2(v: &[Vertex]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| {
            let (a, b) = (&v[i], &v[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum()
}

/// The polygon grown outward by `dist` with rounded corners: each edge moves out along
/// its normal and each corner becomes an arc around the original vertex, approximated
/// by segments of at most `arc_step` degrees (fewer when their vertices would be
/// closer than `merge` metres) that circumscribe the true arc. `None` when the input
/// is not convex or the result is not (the reference's "Failed Expand"). A distance
/// ≤ 0 returns the polygon unchanged.
pub fn expand_polygon(poly: &XYPolygon, dist: f64, arc_step: f64, merge: f64) -> Option<XYPolygon> {
    if !poly.is_convex() {
        return None;
    }
    if dist.is_nan() || dist <= 0.0 {
        return Some(poly.clone());
    }
    let v = poly.vertices();
    let n = v.len();
    let ccw = signed_area2(v) > 0.0;
    // Outward normal (math angle, radians) of edge i → i+1.
    let normal = |i: usize| {
        let (a, b) = (&v[i], &v[(i + 1) % n]);
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let (nx, ny) = if ccw { (dy, -dx) } else { (-dy, dx) };
        ny.atan2(nx)
    };
    let step = arc_step.clamp(1.0, 90.0).to_radians();
    let mut out: Vec<(f64, f64)> = Vec::new();
    for i in 0..n {
        let a1 = normal((i + n - 1) % n);
        let a2 = normal(i);
        // Exterior turn: counter-clockwise for a CCW polygon, clockwise otherwise.
        let mut turn = a2 - a1;
        while turn > std::f64::consts::PI {
            turn -= 2.0 * std::f64::consts::PI;
        }
        while turn <= -std::f64::consts::PI {
            turn += 2.0 * std::f64::consts::PI;
        }
        // The arc is replaced by the polygon circumscribing it (so the buffer never
        // cuts inside the true offset), with fewer segments while its vertices would
        // be closer than `merge`.
        let mut k = (turn.abs() / step).ceil().max(1.0) as usize;
        while k > 1 {
            let seg = turn.abs() / k as f64;
            let r = dist / (seg / 2.0).cos();
            if 2.0 * r * (seg / 2.0).sin() >= merge {
                break;
            }
            k -= 1;
        }
        let seg = turn / k as f64;
        let r = dist / (seg / 2.0).cos();
        let (cx, cy) = (v[i].x, v[i].y);
        // The tangent points at the arc's ends lie on the segments between these
        // vertices (the moved edges), so they are not vertices themselves.
        for j in 0..k {
            let a = a1 + seg * (j as f64 + 0.5);
            out.push((cx + r * a.cos(), cy + r * a.sin()));
        }
    }
    // Drop repeated points (zero-length edges, straight corners).
    let mut merged: Vec<(f64, f64)> = Vec::with_capacity(out.len());
    for p in out {
        match merged.last() {
            Some(q) if (p.0 - q.0).hypot(p.1 - q.1) < 1e-9 => {}
            _ => merged.push(p),
        }
    }
    while merged.len() > 3 {
        let (f, l) = (merged[0], merged[merged.len() - 1]);
        if (f.0 - l.0).hypot(f.1 - l.1) < 1e-9 {
            merged.pop();
        } else {
            break;
        }
    }
    let mut p = XYPolygon::from_points(&merged);
    p.obj = poly.obj.clone();
    p.is_convex().then_some(p)
}

/// Distance from `(px, py)` to the ray from `(x, y)` along compass heading `hdg`.
fn dist_point_to_ray(x: f64, y: f64, hdg: f64, px: f64, py: f64) -> f64 {
    let (ux, uy) = (hdg.to_radians().sin(), hdg.to_radians().cos());
    let t = (px - x) * ux + (py - y) * uy;
    if t <= 0.0 {
        (px - x).hypot(py - y)
    } else {
        (px - (x + t * ux)).hypot(py - (y + t * uy))
    }
}

/// Distance along the ray from `(x, y)` heading `hdg` to segment `a–b`, if it hits.
fn ray_hits_seg(x: f64, y: f64, hdg: f64, a: &Vertex, b: &Vertex) -> Option<f64> {
    let (ux, uy) = (hdg.to_radians().sin(), hdg.to_radians().cos());
    let (sx, sy) = (b.x - a.x, b.y - a.y);
    let denom = ux * sy - uy * sx;
    let (qx, qy) = (a.x - x, a.y - y);
    if denom.abs() < 1e-12 {
        // Parallel: a hit only if collinear and ahead.
        let cross = qx * uy - qy * ux;
        if cross.abs() > 1e-9 {
            return None;
        }
        let ta = qx * ux + qy * uy;
        let tb = (b.x - x) * ux + (b.y - y) * uy;
        let t = ta.min(tb);
        let t = if t < 0.0 { ta.max(tb) } else { t };
        return (t >= 0.0).then_some(t.max(0.0));
    }
    let t = (qx * sy - qy * sx) / denom;
    let s = (qx * uy - qy * ux) / denom;
    (t >= 0.0 && (-1e-12..=1.0 + 1e-12).contains(&s)).then_some(t)
}

/// Distance along the heading ray to the polygon's boundary (0 when the origin is
/// inside), `None` when the ray misses it.
pub fn ray_hit_dist(poly: &XYPolygon, x: f64, y: f64, hdg: f64) -> Option<f64> {
    if poly.contains(x, y) {
        return Some(0.0);
    }
    let v = poly.vertices();
    let n = v.len();
    (0..n)
        .filter_map(|i| ray_hits_seg(x, y, hdg, &v[i], &v[(i + 1) % n]))
        .reduce(f64::min)
}

/// The closest approach of the heading ray to the polygon: 0 when it hits (or starts
/// inside), else the smallest distance between the ray and an edge.
pub fn ray_poly_cpa(poly: &XYPolygon, x: f64, y: f64, hdg: f64) -> f64 {
    let v = poly.vertices();
    let n = v.len();
    if n == 0 {
        return f64::INFINITY;
    }
    if ray_hit_dist(poly, x, y, hdg).is_some() {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (&v[i], &v[(i + 1) % n]);
        best = best
            .min(dist_point_to_ray(x, y, hdg, a.x, a.y))
            .min(dist_point_to_seg(a.x, a.y, b.x, b.y, x, y));
    }
    best
}

/// Distance from `(x, y)` to the polygon's edges *as an open seglist* — without the
/// closing edge from the last vertex to the first (the reference's
/// `XYPolygon::dist_to_point`, inherited from its seglist base).
pub fn dist_to_open_edges(poly: &XYPolygon, x: f64, y: f64) -> f64 {
    let v = poly.vertices();
    match v.len() {
        0 => f64::INFINITY,
        1 => (v[0].x - x).hypot(v[0].y - y),
        n => (0..n - 1)
            .map(|i| dist_point_to_seg(v[i].x, v[i].y, v[i + 1].x, v[i + 1].y, x, y))
            .fold(f64::INFINITY, f64::min),
    }
}

/// The bearing extent of the polygon seen from `(x, y)`: `(bmin, bmax, dmin, dmax)`,
/// the two extreme vertex bearings (clockwise from `bmin` to `bmax`, so `bmin > bmax`
/// when the extent wraps through north) and the distances to those vertices. `None`
/// when the point is inside the polygon or it has no vertices.
pub fn bearing_extent(poly: &XYPolygon, x: f64, y: f64) -> Option<(f64, f64, f64, f64)> {
    let v = poly.vertices();
    if v.is_empty() || poly.contains(x, y) {
        return None;
    }
    let (cx, cy) = bbox_center(poly);
    let c = rel_ang(x, y, cx, cy);
    let mut lo = (f64::INFINITY, 0.0);
    let mut hi = (f64::NEG_INFINITY, 0.0);
    for p in v {
        let d = angle180(rel_ang(x, y, p.x, p.y) - c);
        let r = (p.x - x).hypot(p.y - y);
        if d < lo.0 {
            lo = (d, r);
        }
        if d > hi.0 {
            hi = (d, r);
        }
    }
    Some((angle360(c + lo.0), angle360(c + hi.0), lo.1, hi.1))
}

/// Centre of the polygon's bounding box.
pub fn bbox_center(poly: &XYPolygon) -> (f64, f64) {
    let v = poly.vertices();
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let (mut x0, mut x1, mut y0, mut y1) = (v[0].x, v[0].x, v[0].y, v[0].y);
    for p in v {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
}

/// `h` lies in the clockwise arc from `lo` to `hi` (inclusive; `lo > hi` wraps through
/// north).
pub fn in_arc(h: f64, lo: f64, hi: f64) -> bool {
    let h = angle360(h);
    if lo <= hi {
        h >= lo && h <= hi
    } else {
        h >= lo || h <= hi
    }
}

/// `h` lies in the smaller arc between `a` and `b` (the reference's `containsAngle`).
pub fn in_smaller_arc(a: f64, b: f64, h: f64) -> bool {
    let d = angle180(b - a);
    let e = angle180(h - a);
    if d >= 0.0 {
        e >= 0.0 && e <= d
    } else {
        e <= 0.0 && e >= d
    }
}

/// Every vertex is abaft of ownship's beam by more than `xbng` degrees: relative
/// bearing strictly inside `(90 + xbng, 270 − xbng)` (the reference's `polyAft`).
pub fn poly_aft(poly: &XYPolygon, x: f64, y: f64, hdg: f64, xbng: f64) -> bool {
    !poly.is_empty()
        && poly.vertices().iter().all(|p| {
            let rb = angle360(rel_ang(x, y, p.x, p.y) - hdg);
            rb > 90.0 + xbng && rb < 270.0 - xbng
        })
}

/// The convex hull of `points` as a polygon (Graham scan rooted at the lowest point,
/// ties by lowest x). One distinct point gives a triangle with vertices 0.1 m away at
/// bearings 30/150/270; two (or all collinear) a rectangle around the segment with a
/// half-width of a tenth of its length. `None` without points.
pub fn convex_hull(points: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    pts.dedup();
    let first = *pts.first()?;
    if pts.len() == 1 {
        return Some(
            [30.0, 150.0, 270.0]
                .iter()
                .map(|&b| project_point(b, 0.1, first.0, first.1))
                .collect(),
        );
    }
    let root = *pts.iter().min_by(|a, b| {
        (a.1, a.0)
            .partial_cmp(&(b.1, b.0))
            .unwrap_or(std::cmp::Ordering::Equal)
    })?;
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut rest: Vec<(f64, f64)> = pts.into_iter().filter(|p| *p != root).collect();
    rest.sort_by(|a, b| {
        let aa = (a.1 - root.1).atan2(a.0 - root.0);
        let ab = (b.1 - root.1).atan2(b.0 - root.0);
        aa.partial_cmp(&ab)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then_with(|| {
                let da = (a.0 - root.0).hypot(a.1 - root.1);
                let db = (b.0 - root.0).hypot(b.1 - root.1);
                da.partial_cmp(&db).unwrap_or(std::cmp::Ordering::Equal)
            })
    });
    let mut hull = vec![root];
    for p in rest {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    if hull.len() >= 3 {
        return Some(hull);
    }
    // Two points, or all collinear: the extreme pair, widened.
    let (a, b) = (hull[0], hull[hull.len() - 1]);
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let w = len / 10.0;
    let hdg = rel_ang(a.0, a.1, b.0, b.1);
    let l = |p: (f64, f64), off: f64| project_point(hdg + off, w, p.0, p.1);
    Some(vec![l(a, -90.0), l(b, -90.0), l(b, 90.0), l(a, 90.0)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn square() -> XYPolygon {
        XYPolygon::from_points(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)])
    }

    #[test]
    fn expand_keeps_distance() {
        for pts in [
            vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
            vec![(0.0, 10.0), (10.0, 10.0), (10.0, 0.0), (0.0, 0.0)],
        ] {
            let p = XYPolygon::from_points(&pts);
            let e = expand_polygon(&p, 5.0, 10.0, 0.01).unwrap();
            assert!(e.is_convex());
            let rmax = 5.0 / 5f64.to_radians().cos();
            for v in e.vertices() {
                let d = p.dist_to_poly(v.x, v.y).unwrap();
                assert!(d > 5.0 - 1e-6 && d < rmax + 1e-6, "{d}");
                assert!(!p.contains(v.x, v.y));
            }
            // Edge midpoints of the buffer are 5 m out too.
            assert!((e.dist_to_poly(5.0, 0.0).unwrap() - 5.0).abs() < 1e-6);
            assert!(e.contains(5.0, -4.9) && !e.contains(5.0, -5.1));
        }
        assert_eq!(expand_polygon(&square(), 0.0, 10.0, 1.0).unwrap(), square());
        let concave = XYPolygon::from_points(&[(0.0, 0.0), (10.0, 10.0), (10.0, 0.0), (0.0, 10.0)]);
        assert!(expand_polygon(&concave, 1.0, 10.0, 1.0).is_none());
    }

    #[test]
    fn rays() {
        let p = square();
        assert_eq!(ray_hit_dist(&p, 5.0, -10.0, 0.0), Some(10.0));
        assert_eq!(ray_hit_dist(&p, 5.0, -10.0, 180.0), None);
        assert_eq!(ray_hit_dist(&p, 5.0, 5.0, 33.0), Some(0.0));
        assert_eq!(ray_poly_cpa(&p, 5.0, -10.0, 0.0), 0.0);
        // Heading east from below the square: closest approach is 10 m (to the edge).
        assert!((ray_poly_cpa(&p, 5.0, -10.0, 90.0) - 10.0).abs() < 1e-9);
        // Heading north-east, passing the corner (10,0) at its perpendicular distance.
        let c = ray_poly_cpa(&p, 20.0, -10.0, 0.0);
        assert!((c - 10.0).abs() < 1e-9, "{c}");
        // The open-edge distance ignores the closing edge (0,10)-(0,0).
        assert!((dist_to_open_edges(&p, -3.0, 5.0) - (3.0f64.hypot(5.0))).abs() < 1e-9);
    }

    #[test]
    fn bearing_extents_and_arcs() {
        let p = square();
        let (bmin, bmax, dmin, dmax) = bearing_extent(&p, 5.0, -10.0).unwrap();
        assert!((bmin - 360.0 + 26.56505118).abs() < 1e-6, "{bmin}");
        assert!((bmax - 26.56505118).abs() < 1e-6, "{bmax}");
        assert!(bmin > bmax, "wraps through north");
        assert!((dmin - 5.0f64.hypot(10.0)).abs() < 1e-9 && (dmax - dmin).abs() < 1e-9);
        assert!(in_arc(0.0, bmin, bmax) && !in_arc(90.0, bmin, bmax));
        assert!(bearing_extent(&p, 5.0, 5.0).is_none());
        assert!(in_smaller_arc(350.0, 20.0, 5.0));
        assert!(!in_smaller_arc(350.0, 20.0, 180.0));
        assert!(in_smaller_arc(20.0, 350.0, 0.0));
        assert!(
            poly_aft(&p, 5.0, 20.0, 0.0, 20.0),
            "square due south, heading north"
        );
        assert!(!poly_aft(&p, 5.0, 20.0, 90.0, 20.0));
    }

    #[test]
    fn hulls() {
        let h = convex_hull(&[
            (0.0, 0.0),
            (4.0, 0.0),
            (4.0, 4.0),
            (0.0, 4.0),
            (2.0, 2.0),
            (1.0, 3.0),
        ])
        .unwrap();
        assert_eq!(h.len(), 4);
        assert!(XYPolygon::from_points(&h).is_convex());
        let t = convex_hull(&[(3.0, 3.0), (3.0, 3.0)]).unwrap();
        assert_eq!(t.len(), 3);
        assert!(XYPolygon::from_points(&t).is_convex());
        let r = convex_hull(&[(0.0, 0.0), (10.0, 0.0), (5.0, 0.0)]).unwrap();
        let rp = XYPolygon::from_points(&r);
        assert!(rp.is_convex() && rp.contains(5.0, 0.5) && !rp.contains(5.0, 1.5));
        assert!(convex_hull(&[]).is_none());
    }

    proptest! {
        #[test]
        fn hull_contains_its_points(pts in proptest::collection::vec((-50.0f64..50.0, -50.0f64..50.0), 3..30)) {
            let h = convex_hull(&pts).unwrap();
            let p = XYPolygon::from_points(&h);
            if p.is_convex() {
                for (x, y) in &pts {
                    prop_assert!(p.contains(*x, *y) || p.dist_to_poly(*x, *y).unwrap() < 1e-6);
                }
            }
        }

        #[test]
        fn expansion_contains_the_obstacle(r in 1.0f64..30.0, d in 0.1f64..20.0, n in 3u32..10, cx in -100.0f64..100.0) {
            let pts: Vec<(f64, f64)> = (0..n)
                .map(|k| project_point(360.0 * f64::from(k) / f64::from(n), r, cx, 5.0))
                .collect();
            let p = XYPolygon::from_points(&pts);
            prop_assume!(p.is_convex());
            let e = expand_polygon(&p, d, 10.0, 1.0).unwrap();
            for v in p.vertices() {
                prop_assert!(e.contains(v.x, v.y));
            }
        }
    }
}
