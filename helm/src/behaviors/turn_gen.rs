//! The Williamson-style reversal turn BHV_LegRun follows at each end of its leg
//! (spec §8.19, MOOS-IvP `TurnGenWilliamson`): from a start pose to an end point
//! behind it, a turn of radius `r` made of points every `pt_gap` degrees of arc.
//!
//! Geometry, with `h` the start heading and `d` the lane gap (the end point's distance
//! from the line through the start along `h`):
//! * `2r > d` (the usual case; LegRun's lane gap is 0): the vehicle first turns away
//!   from the turn side by `θ1` (60° for `d = 0`) on a circle beside the start, then
//!   around a far circle centred `be` ahead (360° − `w` of arc), then back by `θ2` onto
//!   the end lane; a `bias` (± % of `r − 0.05`) shifts the far circle sideways and
//!   grows `be` when needed.
//! * `2r ≤ d`: two quarter circles joined across the lane gap.
//! * The end point's along-track offset (the *natural extent*) moves the whole figure
//!   ahead when the end is ahead; when it is behind (a leg run-out, `turn_ext`) the end
//!   point itself is appended.
//!
//! Angles step by `pt_gap` degrees from 0 up to and including each arc's limit, as the
//! reference's loops do.

use crate::geometry::angle::{angle180, angle360, project_point, rel_ang};

/// Inputs of one turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnSpec {
    /// Start position and heading.
    pub start: (f64, f64, f64),
    /// End point.
    pub end: (f64, f64),
    /// Turn radius (m, > 0).
    pub radius: f64,
    /// Degrees of arc between generated points (> 0).
    pub pt_gap: f64,
    /// Bias, −100..100 % of the largest lateral shift.
    pub bias_pct: f64,
    /// Turn to port (else starboard).
    pub port: bool,
}

/// Distance from `(x, y)` to the infinite line through `(x1, y1)`, `(x2, y2)`.
fn dist_to_line(x: f64, y: f64, x1: f64, y1: f64, x2: f64, y2: f64) -> f64 {
    let (dx, dy) = (x2 - x1, y2 - y1);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return (x - x1).hypot(y - y1);
    }
    ((x - x1) * dy - (y - y1) * dx).abs() / len
}

/// Points on the circle of radius `r` around `c` at angles `start ± delta` for
/// `delta = 0, gap, 2·gap, … ≤ limit`.
fn arc(
    out: &mut Vec<(f64, f64)>,
    c: (f64, f64),
    r: f64,
    start: f64,
    sign: f64,
    limit: f64,
    gap: f64,
) {
    if gap.is_nan() || gap <= 0.0 || !limit.is_finite() {
        return;
    }
    let mut delta = 0.0;
    // At most a full circle's worth of points at the smallest gap in use (0.5°).
    let mut guard = 0;
    while delta <= limit && guard < 2000 {
        out.push(project_point(angle360(start + sign * delta), r, c.0, c.1));
        delta += gap;
        guard += 1;
    }
}

/// The turn's points, in order.
pub fn williamson_turn(t: &TurnSpec) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    let (sx, sy, sh) = t.start;
    let h = angle360(sh);
    let r = t.radius;
    if r.is_nan() || r <= 0.0 || t.pt_gap.is_nan() || t.pt_gap <= 0.0 {
        return pts;
    }
    // Bias limit as LegRun sets it up: radius first (lane gap 0), then lane gap 0.1.
    let max_bias = r - 0.1 / 2.0;
    let bias = (t.bias_pct.clamp(-100.0, 100.0) / 100.0 * max_bias).clamp(-max_bias, max_bias);
    let (ex, ey) = t.end;
    let angle_diff = angle180(rel_ang(sx, sy, ex, ey) - h);
    let (px, py) = project_point(h, 20.0, sx, sy);
    let d = dist_to_line(ex, ey, sx, sy, px, py);
    let fore = angle_diff < 90.0 && angle_diff > -90.0;
    let (qx, qy) = project_point(angle360(h + 90.0), 20.0, sx, sy);
    let along = dist_to_line(ex, ey, sx, sy, qx, qy);
    let natural = if fore { along } else { -along };
    let port_angle = angle360(h - 90.0);
    let star_angle = angle360(h + 90.0);
    let shift = |p: (f64, f64)| {
        if natural > 0.0 {
            project_point(h, natural, p.0, p.1)
        } else {
            p
        }
    };
    if natural > 0.0 {
        pts.push((sx, sy));
    }
    if 2.0 * r > d {
        // Lane switch 1.
        let v = (r + d / 2.0) / (2.0 * r);
        let theta = v.acos().to_degrees();
        let mut ang_w = (90.0 - theta) * 2.0;
        let dist_b = theta.to_radians().sin() * 2.0 * r;
        let mut be = dist_b;
        let k1 = r + d / 2.0 - bias;
        let k2 = r + d / 2.0 + bias;
        if bias != 0.0 {
            let m1 = (4.0 * r * r - k1 * k1).sqrt();
            let m2 = (4.0 * r * r - k2 * k2).sqrt();
            if be < m1 {
                be = m1 + 1.0;
            }
            if be < m2 {
                be = m2 + 1.0;
            }
        }
        let side = if t.port { port_angle } else { star_angle };
        let c0 = project_point(side, d / 2.0 - bias, sx, sy);
        let (c1, c2) = if t.port {
            (
                project_point(star_angle, r, sx, sy),
                project_point(port_angle, r + d, sx, sy),
            )
        } else {
            (
                project_point(star_angle, r + d, sx, sy),
                project_point(port_angle, r, sx, sy),
            )
        };
        let c3 = project_point(h, be, c0.0, c0.1);
        let (c1, c2, c3) = (shift(c1), shift(c2), shift(c3));
        let mut theta1 = theta;
        let mut theta2 = (180.0 - ang_w) / 2.0;
        if be > dist_b {
            let m1 = (be / k1).atan().to_degrees();
            let m2 = (be / k2).atan().to_degrees();
            let h1 = (be * be + k1 * k1).sqrt() / 2.0;
            let h2 = (be * be + k2 * k2).sqrt() / 2.0;
            theta1 = m1 - (r / h1).acos().to_degrees();
            theta2 = m2 - (r / h2).acos().to_degrees();
            ang_w = 180.0 - (theta1 + theta2);
        }
        let gap = t.pt_gap;
        // Initial turn away.
        if t.port {
            arc(&mut pts, c1, r, port_angle, 1.0, theta1, gap);
        } else {
            arc(&mut pts, c2, r, star_angle, -1.0, theta1, gap);
        }
        // Main turn around the far circle.
        if t.port {
            arc(
                &mut pts,
                c3,
                r,
                angle360(h + 90.0 + theta1),
                -1.0,
                360.0 - ang_w,
                gap,
            );
        } else {
            arc(
                &mut pts,
                c3,
                r,
                angle360(h - 90.0 - theta1),
                1.0,
                360.0 - ang_w,
                gap,
            );
        }
        // Final turn onto the lane.
        if t.port {
            arc(
                &mut pts,
                c2,
                r,
                angle360(star_angle - theta2),
                1.0,
                theta2,
                gap,
            );
        } else {
            arc(
                &mut pts,
                c1,
                r,
                angle360(port_angle + theta2),
                -1.0,
                theta2,
                gap,
            );
        }
    } else {
        // Lane switch 2.
        let k = d / 2.0 - r;
        let side = if t.port { port_angle } else { star_angle };
        let c0 = project_point(side, d / 2.0, sx, sy);
        let c3 = c0;
        let c1 = shift(project_point(star_angle, k, c3.0, c3.1));
        let c2 = shift(project_point(port_angle, k, c3.0, c3.1));
        if t.port {
            arc(&mut pts, c1, r, angle360(h + 90.0), -1.0, 90.0, t.pt_gap);
            arc(&mut pts, c2, r, h, -1.0, 90.0, t.pt_gap);
        } else {
            arc(&mut pts, c2, r, angle360(h - 90.0), 1.0, 90.0, t.pt_gap);
            arc(&mut pts, c1, r, h, 1.0, 90.0, t.pt_gap);
        }
    }
    if natural < 0.0 {
        pts.push((ex, ey));
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(port: bool) -> TurnSpec {
        TurnSpec {
            start: (0.0, 0.0, 0.0),
            end: (0.0, 0.0),
            radius: 10.0,
            pt_gap: 20.0,
            bias_pct: 0.0,
            port,
        }
    }

    #[test]
    fn reversal_turn_starts_and_ends_at_the_start_point() {
        for port in [true, false] {
            let p = williamson_turn(&spec(port));
            assert!(p.len() > 10, "{p:?}");
            let (fx, fy) = p[0];
            assert!(fx.hypot(fy) < 1e-6, "starts at the start: {p:?}");
            let (lx, ly) = *p.last().unwrap();
            assert!(lx.hypot(ly) < 1e-6, "ends back on the lane: {:?}", (lx, ly));
            // The far circle lies ahead (north), about 2r·sin 60 + r.
            let max_y = p.iter().map(|q| q.1).fold(f64::MIN, f64::max);
            assert!((max_y - (20.0 * 60f64.to_radians().sin() + 10.0)).abs() < 1.0);
            // A Williamson turn first swings away from the turn side.
            assert!(if port { p[1].0 > 0.0 } else { p[1].0 < 0.0 }, "{p:?}");
        }
    }

    #[test]
    fn run_out_behind_appends_the_end_point_and_bias_shifts() {
        let mut s = spec(false);
        s.start = (0.0, 15.0, 0.0);
        let p = williamson_turn(&s);
        assert_eq!(*p.last().unwrap(), (0.0, 0.0));
        let mut b = spec(false);
        b.bias_pct = 50.0;
        let q = williamson_turn(&b);
        assert!(!q.is_empty());
        assert_ne!(q, williamson_turn(&spec(false)));
        // Wide lane: the two-quarter-circle form.
        let mut w = spec(false);
        w.end = (30.0, -5.0);
        let p = williamson_turn(&w);
        assert!(p.len() >= 10);
        assert!(williamson_turn(&TurnSpec {
            radius: 0.0,
            ..spec(true)
        })
        .is_empty());
    }
}
