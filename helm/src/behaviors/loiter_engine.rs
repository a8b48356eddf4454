//! The loiter engine (spec §8.2, MOOS-IvP `LoiterEngine`): the convex polygon a
//! BHV_Loiter circles, kept in the travel direction (clockwise or not), and the choice
//! of the vertex through which the vehicle enters it ("vertex acquisition").
//!
//! * Outside the polygon, among the vertices visible from the vehicle (the sight line
//!   touches the polygon only at that vertex), the one whose entry turn
//!   (`segment_angle(vehicle, vertex, next vertex)`) is the largest (clockwise) or the
//!   smallest (counter-clockwise) wins.
//! * Inside, the absolute entry turn of every vertex is ranked, the vertex nearest the
//!   current heading gets a bonus (`spiral_factor`, default −2), and the lowest wins.
//! * `clockwise = best` chooses the direction whose acquired vertex needs the smaller
//!   heading change.
//!
//! The geometry helpers the reference keeps on `XYPolygon` / `GeomUtils`
//! (`segmentAngle`, `vertex_is_viewable`, `is_clockwise`) are written here from their
//! documented semantics.

use crate::geometry::angle::{angle180, angle360, rel_ang};
use crate::geometry::point::segments_cross;
use crate::geometry::XYPolygon;

/// Change of heading (degrees, `(-180, 180]`) when travelling `p1 → p2` and turning at
/// `p2` toward `p3`; 0 when a segment is degenerate (the reference's `segmentAngle`).
pub fn segment_angle(x1: f64, y1: f64, x2: f64, y2: f64, x3: f64, y3: f64) -> f64 {
    if (x1 == x2 && y1 == y2) || (x2 == x3 && y2 == y3) {
        return 0.0;
    }
    let a1 = angle180(rel_ang(x1, y1, x2, y2));
    let a2 = angle180(rel_ang(x2, y2, x3, y3));
    let mut r = a2 - a1;
    if r > 180.0 {
        r -= 360.0;
    }
    if r <= -180.0 {
        r += 360.0;
    }
    r
}

/// True when the vertices of `poly` run clockwise (x east, y north): negative signed
/// area.
pub fn is_clockwise(poly: &XYPolygon) -> bool {
    let v = poly.vertices();
    let n = v.len();
    if n < 3 {
        return false;
    }
    let mut a = 0.0;
    for i in 0..n {
        let j = (i + 1) % n;
        a += v[i].x * v[j].y - v[j].x * v[i].y;
    }
    a < 0.0
}

/// True if the sight line from `(x, y)` to vertex `ix` meets the polygon only at that
/// vertex (the reference's `vertex_is_viewable`); false from inside the polygon.
pub fn vertex_is_viewable(poly: &XYPolygon, ix: usize, x: f64, y: f64) -> bool {
    let v = poly.vertices();
    let n = v.len();
    let Some(t) = v.get(ix) else {
        return false;
    };
    if n == 1 || (t.x == x && t.y == y) {
        return true;
    }
    if poly.contains(x, y) {
        return false;
    }
    if n == 2 {
        // One edge: hidden only when the other vertex lies between us and the target.
        let o = &v[1 - ix.min(1)];
        return !segments_cross(x, y, t.x, t.y, o.x, o.y, o.x, o.y);
    }
    let mut count = 0;
    for i in 0..n {
        let a = &v[i];
        let b = &v[(i + 1) % n];
        if segments_cross(x, y, t.x, t.y, a.x, a.y, b.x, b.y) {
            count += 1;
        }
    }
    // The two edges meeting at the vertex always touch the sight line.
    count <= 2
}

/// Polygon, direction and spiral factor of a loiter.
#[derive(Debug, Clone)]
pub struct LoiterEngine {
    poly: XYPolygon,
    clockwise: bool,
    spiral_factor: f64,
}

impl Default for LoiterEngine {
    fn default() -> Self {
        LoiterEngine {
            poly: XYPolygon::default(),
            clockwise: true,
            spiral_factor: -2.0,
        }
    }
}

impl LoiterEngine {
    /// Installs a polygon and orders it for the current direction.
    pub fn set_poly(&mut self, poly: XYPolygon) {
        self.poly = poly;
        let cw = self.clockwise;
        self.set_clockwise(cw);
    }

    /// The polygon, vertices in travel order.
    pub fn polygon(&self) -> &XYPolygon {
        &self.poly
    }

    /// Travel direction.
    pub fn clockwise(&self) -> bool {
        self.clockwise
    }

    /// Sets the direction, reversing the vertex order if needed.
    pub fn set_clockwise(&mut self, cw: bool) {
        self.clockwise = cw;
        if self.poly.len() >= 3 && is_clockwise(&self.poly) != cw {
            let mut verts = self.poly.vertices().to_vec();
            verts.reverse();
            self.poly = XYPolygon::new(verts, self.poly.obj.clone());
        }
    }

    /// `spiral_factor`: 0..100 mapped linearly onto a bonus of −75..−1.
    pub fn set_spiral_factor(&mut self, val: f64) {
        let pct = val.clamp(0.0, 100.0) / 100.0;
        self.spiral_factor = -75.0 + pct * 74.0;
    }

    /// The current spiral bonus.
    pub fn spiral_factor(&self) -> f64 {
        self.spiral_factor
    }

    /// Centre of the polygon (vertex mean).
    pub fn center(&self) -> (f64, f64) {
        self.poly.center()
    }

    /// Moves the polygon so that its centre is `(x, y)`.
    pub fn set_center(&mut self, x: f64, y: f64) {
        if self.poly.is_empty() || !x.is_finite() || !y.is_finite() {
            return;
        }
        let (cx, cy) = self.center();
        let (dx, dy) = (x - cx, y - cy);
        self.map_vertices(|vx, vy| (vx + dx, vy + dy));
    }

    /// Grows (or shrinks) every vertex's distance to the centre by `delta`, keeping a
    /// radius of at least 5 m (`mod_poly_rad`).
    pub fn modify_radius(&mut self, delta: f64) {
        if self.poly.is_empty() || !delta.is_finite() {
            return;
        }
        let (cx, cy) = self.center();
        self.map_vertices(|vx, vy| {
            let r = ((vx - cx).powi(2) + (vy - cy).powi(2)).sqrt();
            if r <= 0.0 {
                return (vx, vy);
            }
            let nr = (r + delta).max(5.0);
            (cx + (vx - cx) * nr / r, cy + (vy - cy) * nr / r)
        });
    }

    fn map_vertices(&mut self, f: impl Fn(f64, f64) -> (f64, f64)) {
        let mut verts = self.poly.vertices().to_vec();
        for v in &mut verts {
            let (x, y) = f(v.x, v.y);
            v.x = x;
            v.y = y;
        }
        self.poly = XYPolygon::new(verts, self.poly.obj.clone());
    }

    /// The vertex to enter the polygon by (`acquireVertex`); `None` if not convex.
    pub fn acquire_vertex(&self, hdg: f64, x: f64, y: f64) -> Option<usize> {
        if !self.poly.is_convex() {
            return None;
        }
        if self.poly.contains(x, y) {
            Some(self.acquire_vertex_in(hdg, x, y))
        } else {
            Some(self.acquire_vertex_out(x, y, self.clockwise))
        }
    }

    /// Entry vertex from outside for direction `cw`.
    pub fn acquire_vertex_out(&self, x: f64, y: f64, cw: bool) -> usize {
        if !self.poly.is_convex() || self.poly.contains(x, y) {
            return 0;
        }
        let v = self.poly.vertices();
        let n = v.len();
        let mut best: Option<(usize, f64)> = None;
        for i in 0..n {
            if !vertex_is_viewable(&self.poly, i, x, y) {
                continue;
            }
            let j = (i + 1) % n;
            let a = segment_angle(x, y, v[i].x, v[i].y, v[j].x, v[j].y);
            let better = match best {
                None => true,
                Some((_, b)) => (cw && a > b) || (!cw && a < b),
            };
            if better {
                best = Some((i, a));
            }
        }
        best.map(|(i, _)| i).unwrap_or(0)
    }

    /// Entry vertex from inside.
    pub fn acquire_vertex_in(&self, hdg: f64, x: f64, y: f64) -> usize {
        if !self.poly.is_convex() || !self.poly.contains(x, y) {
            return 0;
        }
        let hdg = angle360(hdg);
        let v = self.poly.vertices();
        let n = v.len();
        let mut nearest = 0;
        let mut smallest = 360.0;
        for (i, p) in v.iter().enumerate() {
            // Plain difference of compass values, as the reference compares them.
            let d = (hdg - rel_ang(x, y, p.x, p.y)).abs();
            if d < smallest {
                smallest = d;
                nearest = i;
            }
        }
        let mut score: Vec<f64> = (0..n)
            .map(|i| {
                let j = (i + 1) % n;
                segment_angle(x, y, v[i].x, v[i].y, v[j].x, v[j].y).abs()
            })
            .collect();
        if let Some(s) = score.get_mut(nearest) {
            *s += self.spiral_factor;
        }
        let mut low = 0;
        for i in 1..n {
            if score[i] < score[low] {
                low = i;
            }
        }
        low
    }

    /// `clockwise = best`: from outside, picks the direction whose entry vertex needs
    /// the smaller heading change from `hdg`, and reorders the polygon.
    pub fn reset_clockwise_best(&mut self, hdg: f64, x: f64, y: f64) {
        if !self.poly.is_convex() || self.poly.contains(x, y) {
            return;
        }
        let v = self.poly.vertices();
        let vc = &v[self.acquire_vertex_out(x, y, true)];
        let vcc = &v[self.acquire_vertex_out(x, y, false)];
        let dc = angle180(hdg - rel_ang(x, y, vc.x, vc.y)).abs();
        let dcc = angle180(hdg - rel_ang(x, y, vcc.x, vcc.y)).abs();
        self.set_clockwise(dc < dcc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Square 0..10 x 0..10, counter-clockwise.
    fn square() -> XYPolygon {
        XYPolygon::from_points(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)])
    }

    #[test]
    fn segment_angle_signs() {
        // North then east: +90 (right turn).
        assert_eq!(segment_angle(0.0, 0.0, 0.0, 1.0, 1.0, 1.0), 90.0);
        assert_eq!(segment_angle(0.0, 0.0, 0.0, 1.0, -1.0, 1.0), -90.0);
        assert_eq!(segment_angle(0.0, 0.0, 0.0, 1.0, 0.0, 2.0), 0.0);
        assert_eq!(segment_angle(0.0, 0.0, 0.0, 0.0, 0.0, 2.0), 0.0);
    }

    #[test]
    fn direction_reorders() {
        let mut e = LoiterEngine::default();
        e.set_poly(square());
        assert!(is_clockwise(e.polygon()));
        e.set_clockwise(false);
        assert!(!is_clockwise(e.polygon()));
        assert_eq!(e.polygon().vertices()[0].x, 0.0);
    }

    #[test]
    fn viewable_vertices_from_outside() {
        let p = square();
        // From far south: the two bottom vertices are visible, the top ones are not.
        assert!(vertex_is_viewable(&p, 0, 5.0, -20.0));
        assert!(vertex_is_viewable(&p, 1, 5.0, -20.0));
        assert!(!vertex_is_viewable(&p, 2, 5.0, -20.0));
        assert!(!vertex_is_viewable(&p, 3, 5.0, -20.0));
        assert!(!vertex_is_viewable(&p, 0, 5.0, 5.0));
    }

    #[test]
    fn acquisition_outside_depends_on_direction() {
        let mut e = LoiterEngine::default();
        e.set_poly(square());
        // Clockwise order (0,0),(0,10),(10,10),(10,0). From the south (5,-20) the
        // gentlest entry: clockwise at the south-west corner (then north, +14° turn),
        // counter-clockwise at the south-east corner (then north, -14°).
        let i = e.acquire_vertex(0.0, 5.0, -20.0).unwrap();
        let v = &e.polygon().vertices()[i];
        assert_eq!((v.x, v.y), (0.0, 0.0));
        e.set_clockwise(false);
        let i = e.acquire_vertex(0.0, 5.0, -20.0).unwrap();
        let v = &e.polygon().vertices()[i];
        assert_eq!((v.x, v.y), (10.0, 0.0));
    }

    #[test]
    fn acquisition_inside_prefers_heading() {
        let mut e = LoiterEngine::default();
        e.set_poly(XYPolygon::from_points(
            &crate::geometry::format::radial_vertices(0.0, 0.0, 50.0, 8)
                .iter()
                .map(|v| (v.x, v.y))
                .collect::<Vec<_>>(),
        ));
        // From the centre every entry turn is equal: the vertex nearest the heading wins.
        for hdg in [22.5, 112.5, 202.5, 292.5] {
            let i = e.acquire_vertex(hdg, 0.0, 0.0).unwrap();
            let v = &e.polygon().vertices()[i];
            let b = rel_ang(0.0, 0.0, v.x, v.y);
            assert!(angle180(b - hdg).abs() < 1.0, "hdg {hdg} -> {b}");
        }
        // Without the bonus the choice is no longer steered by heading.
        let mut e2 = e.clone();
        e2.set_spiral_factor(100.0);
        assert!(e2.spiral_factor() > -2.0);
    }

    #[test]
    fn best_direction_minimises_turn() {
        let mut e = LoiterEngine::default();
        e.set_poly(square());
        // South of the square: the clockwise entry (south-west corner, bearing 346°)
        // suits a vehicle heading 300°, the counter-clockwise one (south-east corner,
        // bearing 14°) a vehicle heading 60°.
        e.reset_clockwise_best(300.0, 5.0, -20.0);
        assert!(e.clockwise());
        e.reset_clockwise_best(60.0, 5.0, -20.0);
        assert!(!e.clockwise());
    }

    #[test]
    fn centre_and_radius() {
        let mut e = LoiterEngine::default();
        e.set_poly(square());
        e.set_center(100.0, 100.0);
        assert_eq!(e.center(), (100.0, 100.0));
        e.modify_radius(-100.0);
        for v in e.polygon().vertices() {
            let r = ((v.x - 100.0).powi(2) + (v.y - 100.0).powi(2)).sqrt();
            assert!((r - 5.0).abs() < 1e-9);
        }
    }
}
