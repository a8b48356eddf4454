//! Angle conventions of the helm: compass degrees (0 = north = +y, clockwise), their
//! normalisation, bearings and point projection.
//!
//! Implements the "Conventions" block at the top of the spec (`angle360`, `angle180`,
//! `relAng`, `projectPoint`) as MOOS-IvP's `AngleUtils.cpp` / `GeomUtils.cpp` define them.
//! Every function is total: non-finite inputs give non-finite (or zero) outputs, never a
//! panic or an endless loop.

use std::f64::consts::PI;

/// Degrees to radians.
pub fn deg_to_rad(deg: f64) -> f64 {
    deg * PI / 180.0
}

/// Radians to degrees.
pub fn rad_to_deg(rad: f64) -> f64 {
    rad * 180.0 / PI
}

/// Normalise an angle in degrees to `[0, 360)`.
pub fn angle360(deg: f64) -> f64 {
    if !deg.is_finite() {
        return deg;
    }
    if (0.0..360.0).contains(&deg) {
        return deg;
    }
    let r = deg.rem_euclid(360.0);
    // rem_euclid of a tiny negative value rounds to exactly 360.0.
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// Normalise an angle in degrees to `(-180, 180]`.
pub fn angle180(deg: f64) -> f64 {
    if !deg.is_finite() {
        return deg;
    }
    let a = angle360(deg);
    if a > 180.0 {
        a - 360.0
    } else {
        a
    }
}

/// Compass bearing (degrees, `[0,360)`) from `(x1,y1)` to `(x2,y2)`; 0 when the points are
/// equal (the reference's `relAng`).
pub fn rel_ang(x1: f64, y1: f64, x2: f64, y2: f64) -> f64 {
    let dx = x2 - x1;
    let dy = y2 - y1;
    if dx == 0.0 && dy == 0.0 {
        return 0.0;
    }
    angle360(rad_to_deg(dx.atan2(dy)))
}

/// The point at distance `dist` from `(x, y)` along compass heading `heading_deg`:
/// `(x + d·sin h, y + d·cos h)` (the reference's `projectPoint`).
pub fn project_point(heading_deg: f64, dist: f64, x: f64, y: f64) -> (f64, f64) {
    let r = deg_to_rad(heading_deg);
    (x + dist * r.sin(), y + dist * r.cos())
}

/// Absolute difference of two headings, in `[0, 180]` (the reference's `angleDiff`).
pub fn angle_diff(a: f64, b: f64) -> f64 {
    angle180(a - b).abs()
}

/// Signed smallest rotation from `from` to `to` in `(-180, 180]` (positive = clockwise).
pub fn heading_delta(from: f64, to: f64) -> f64 {
    angle180(to - from)
}

/// True if turning from heading `h1` to `h2` the short way is a turn to port
/// (counter-clockwise), as the reference's `portTurn`.
pub fn port_turn(h1: f64, h2: f64) -> bool {
    heading_delta(h1, h2) < 0.0
}

/// A compass heading (degrees) as a mathematical angle in radians (0 = +x, counter-clockwise),
/// the reference's `headingToRadians`.
pub fn heading_to_radians(heading_deg: f64) -> f64 {
    deg_to_rad(angle360(90.0 - heading_deg))
}

/// A mathematical angle in radians (0 = +x, counter-clockwise) as a compass heading in
/// `[0,360)`, the reference's `radToHeading`.
pub fn radians_to_heading(rad: f64) -> f64 {
    angle360(90.0 - rad_to_deg(rad))
}

/// Vector mean of two headings (degrees), as the simulator averages the previous and new
/// heading: `atan2(sin a + sin b, cos a + cos b)` expressed as a compass heading.
pub fn heading_mean(a: f64, b: f64) -> f64 {
    let s = deg_to_rad(a).sin() + deg_to_rad(b).sin();
    let c = deg_to_rad(a).cos() + deg_to_rad(b).cos();
    angle360(rad_to_deg(s.atan2(c)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn normalisation() {
        assert_eq!(angle360(-90.0), 270.0);
        assert_eq!(angle360(360.0), 0.0);
        assert_eq!(angle360(725.0), 5.0);
        assert_eq!(angle360(-1e-20), 0.0);
        assert_eq!(angle180(180.0), 180.0);
        assert_eq!(angle180(-180.0), 180.0);
        assert_eq!(angle180(190.0), -170.0);
        assert_eq!(angle180(-190.0), 170.0);
        assert!(angle360(f64::NAN).is_nan());
    }

    #[test]
    fn bearings_and_projection() {
        assert_eq!(rel_ang(0.0, 0.0, 0.0, 10.0), 0.0);
        assert!((rel_ang(0.0, 0.0, 10.0, 0.0) - 90.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, 0.0, -10.0) - 180.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, -10.0, 0.0) - 270.0).abs() < 1e-12);
        assert!((rel_ang(0.0, 0.0, 1.0, 1.0) - 45.0).abs() < 1e-12);
        let (x, y) = project_point(90.0, 10.0, 1.0, 2.0);
        assert!((x - 11.0).abs() < 1e-12 && (y - 2.0).abs() < 1e-12);
        let (x, y) = project_point(180.0, 5.0, 0.0, 0.0);
        assert!(x.abs() < 1e-12 && (y + 5.0).abs() < 1e-12);
    }

    #[test]
    fn diffs() {
        assert_eq!(angle_diff(350.0, 10.0), 20.0);
        assert_eq!(angle_diff(10.0, 350.0), 20.0);
        assert_eq!(heading_delta(350.0, 10.0), 20.0);
        assert!(port_turn(10.0, 350.0));
        assert!(!port_turn(350.0, 10.0));
        assert!((heading_to_radians(90.0)).abs() < 1e-12);
        assert!((heading_to_radians(0.0) - PI / 2.0).abs() < 1e-12);
        assert!((radians_to_heading(0.0) - 90.0).abs() < 1e-12);
        assert!(
            (heading_mean(350.0, 10.0)).abs() < 1e-9
                || (heading_mean(350.0, 10.0) - 360.0).abs() < 1e-9
        );
    }

    proptest! {
        #[test]
        fn ranges(a in -1e6f64..1e6) {
            let n = angle360(a);
            prop_assert!((0.0..360.0).contains(&n));
            let m = angle180(a);
            prop_assert!(m > -180.0 && m <= 180.0);
        }

        #[test]
        fn project_then_bearing(h in 0.0f64..360.0, d in 0.1f64..1e4) {
            let (x, y) = project_point(h, d, 3.0, -4.0);
            let b = rel_ang(3.0, -4.0, x, y);
            prop_assert!(angle_diff(b, h) < 1e-6);
        }
    }
}
