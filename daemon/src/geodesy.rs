//! Local x/y ↔ latitude/longitude as MOOS's `CMOOSGeodesy` does it with `USE_UTM` (the
//! build default that uSimMarineV22 uses; core-moos `Core/libMOOS/Utils/MOOSGeodesy.cpp`).
//!
//! * The datum (`LatOrigin`, `LongOrigin`) is converted to UTM on the WGS-84 ellipsoid
//!   (USGS Bulletin 1532 series, zone from the point's own longitude, Norway/Svalbard
//!   exceptions).
//! * lat/lon → local: the point's UTM easting/northing minus the datum's
//!   (`LatLong2LocalUTM`).
//! * local → lat/lon (`UTM2LatLong`): start from the flat-earth `LocalGrid2LatLong`
//!   estimate, convert it to local UTM, correct by the error and repeat. The reference stops
//!   once the error is ≤ 1 m (and applies one more correction); this implementation iterates
//!   to [`Geodesy::tolerance_m`] (default 1e-7 m, so conversions round-trip to < 1e-6 m).
//!   [`REFERENCE_TOLERANCE_M`] reproduces the reference's stopping rule; the two differ by
//!   a few millimetres within a few km of the datum.
//!
//! Both flat-earth conversions (`LocalGrid2LatLong`, `LatLong2LocalGrid`, semi-axes
//! 6378137 / 6356752 m) are also exposed.

use std::f64::consts::PI;

/// The reference's stopping tolerance for `UTM2LatLong` (metres).
pub const REFERENCE_TOLERANCE_M: f64 = 1.0;

const D2R: f64 = PI / 180.0;
const WGS84_A: f64 = 6_378_137.0;
const WGS84_E2: f64 = 0.006_694_38;
const K0: f64 = 0.9996;
const GRID_A: f64 = 6_378_137.0;
const GRID_B: f64 = 6_356_752.0;
const MAX_ITER: usize = 60;

/// An invalid datum.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeodesyError {
    /// Latitude outside [-90, 90] or not finite, or longitude not finite.
    #[error("invalid datum lat={lat} lon={lon}")]
    InvalidDatum {
        /// Latitude given.
        lat: f64,
        /// Longitude given.
        lon: f64,
    },
}

/// UTM coordinates of a point: (northing, easting, zone number).
pub fn ll_to_utm(lat: f64, lon: f64) -> (f64, f64, i32) {
    let lon_t = (lon + 180.0) - ((lon + 180.0) / 360.0).trunc() * 360.0 - 180.0;
    let lat_r = lat * D2R;
    let lon_r = lon_t * D2R;
    let mut zone = ((lon_t + 180.0) / 6.0) as i32 + 1;
    if (56.0..64.0).contains(&lat) && (3.0..12.0).contains(&lon_t) {
        zone = 32;
    }
    if (72.0..84.0).contains(&lat) {
        if (0.0..9.0).contains(&lon_t) {
            zone = 31;
        } else if (9.0..21.0).contains(&lon_t) {
            zone = 33;
        } else if (21.0..33.0).contains(&lon_t) {
            zone = 35;
        } else if (33.0..42.0).contains(&lon_t) {
            zone = 37;
        }
    }
    let lon0_r = f64::from((zone - 1) * 6 - 180 + 3) * D2R;
    let e2 = WGS84_E2;
    let ep2 = e2 / (1.0 - e2);
    let n = WGS84_A / (1.0 - e2 * lat_r.sin() * lat_r.sin()).sqrt();
    let t = lat_r.tan() * lat_r.tan();
    let c = ep2 * lat_r.cos() * lat_r.cos();
    let a = lat_r.cos() * (lon_r - lon0_r);
    let m = WGS84_A
        * ((1.0 - e2 / 4.0 - 3.0 * e2 * e2 / 64.0 - 5.0 * e2 * e2 * e2 / 256.0) * lat_r
            - (3.0 * e2 / 8.0 + 3.0 * e2 * e2 / 32.0 + 45.0 * e2 * e2 * e2 / 1024.0)
                * (2.0 * lat_r).sin()
            + (15.0 * e2 * e2 / 256.0 + 45.0 * e2 * e2 * e2 / 1024.0) * (4.0 * lat_r).sin()
            - (35.0 * e2 * e2 * e2 / 3072.0) * (6.0 * lat_r).sin());
    let easting = K0
        * n
        * (a + (1.0 - t + c) * a.powi(3) / 6.0
            + (5.0 - 18.0 * t + t * t + 72.0 * c - 58.0 * ep2) * a.powi(5) / 120.0)
        + 500_000.0;
    let mut northing = K0
        * (m + n
            * lat_r.tan()
            * (a * a / 2.0
                + (5.0 - t + 9.0 * c + 4.0 * c * c) * a.powi(4) / 24.0
                + (61.0 - 58.0 * t + t * t + 600.0 * c - 330.0 * ep2) * a.powi(6) / 720.0));
    if lat < 0.0 {
        northing += 10_000_000.0;
    }
    (northing, easting, zone)
}

/// A local frame anchored at a datum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodesy {
    lat0: f64,
    lon0: f64,
    north0: f64,
    east0: f64,
    tolerance: f64,
}

impl Geodesy {
    /// A frame at (`lat_origin`, `lon_origin`) in degrees.
    pub fn new(lat_origin: f64, lon_origin: f64) -> Result<Geodesy, GeodesyError> {
        if !lat_origin.is_finite() || !lon_origin.is_finite() || lat_origin.abs() > 90.0 {
            return Err(GeodesyError::InvalidDatum {
                lat: lat_origin,
                lon: lon_origin,
            });
        }
        let (north0, east0, _) = ll_to_utm(lat_origin, lon_origin);
        Ok(Geodesy {
            lat0: lat_origin,
            lon0: lon_origin,
            north0,
            east0,
            tolerance: 1e-7,
        })
    }

    /// The same frame with another stopping tolerance for [`Geodesy::local_to_latlon`]
    /// (clamped to at least 1e-9 m).
    pub fn with_tolerance(mut self, tolerance_m: f64) -> Geodesy {
        self.tolerance = if tolerance_m.is_finite() {
            tolerance_m.max(1e-9)
        } else {
            1e-7
        };
        self
    }

    /// The stopping tolerance in metres.
    pub fn tolerance_m(&self) -> f64 {
        self.tolerance
    }

    /// The datum latitude.
    pub fn lat_origin(&self) -> f64 {
        self.lat0
    }

    /// The datum longitude.
    pub fn lon_origin(&self) -> f64 {
        self.lon0
    }

    /// lat/lon → local `(x, y)` metres via UTM (`LatLong2LocalUTM`).
    pub fn latlon_to_local(&self, lat: f64, lon: f64) -> (f64, f64) {
        let (n, e, _) = ll_to_utm(lat, lon);
        (e - self.east0, n - self.north0)
    }

    /// Local `(x, y)` → lat/lon via the iterated flat-earth estimate (`UTM2LatLong`).
    pub fn local_to_latlon(&self, x: f64, y: f64) -> (f64, f64) {
        if !x.is_finite() || !y.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        let (mut gx, mut gy) = (x, y);
        for _ in 0..MAX_ITER {
            let (lat, lon) = self.local_grid_to_latlon(gx, gy);
            let (nx, ny) = self.latlon_to_local(lat, lon);
            let (dx, dy) = (nx - x, ny - y);
            gx -= dx;
            gy -= dy;
            if dx.hypot(dy) <= self.tolerance || !dx.is_finite() {
                break;
            }
        }
        self.local_grid_to_latlon(gx, gy)
    }

    fn grid_radius(lat: f64) -> f64 {
        let t2 = (lat * D2R).tan().powi(2);
        GRID_B * (1.0 + t2).sqrt() / ((GRID_B * GRID_B) / (GRID_A * GRID_A) + t2).sqrt()
    }

    /// Flat-earth local `(x, y)` → lat/lon (`LocalGrid2LatLong`).
    pub fn local_grid_to_latlon(&self, x: f64, y: f64) -> (f64, f64) {
        let r = Self::grid_radius(self.lat0);
        let lat = (y / r).clamp(-1.0, 1.0).asin() / D2R + self.lat0;
        let lon = (x / (r * (self.lat0 * D2R).cos())).clamp(-1.0, 1.0).asin() / D2R + self.lon0;
        (lat, lon)
    }

    /// Flat-earth lat/lon → local `(x, y)` (`LatLong2LocalGrid`).
    pub fn latlon_to_local_grid(&self, lat: f64, lon: f64) -> (f64, f64) {
        let r = Self::grid_radius(lat);
        let x = r * ((lon - self.lon0) * D2R).sin() * (lat * D2R).cos();
        let y = r * ((lat - self.lat0) * D2R).sin();
        (x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn datum() -> Geodesy {
        Geodesy::new(43.8253, -70.3304).unwrap()
    }

    #[test]
    fn origin_maps_to_origin() {
        let g = datum();
        let (la, lo) = g.local_to_latlon(0.0, 0.0);
        assert!((la - 43.8253).abs() < 1e-12 && (lo + 70.3304).abs() < 1e-12);
        let (x, y) = g.latlon_to_local(43.8253, -70.3304);
        assert!(x.abs() < 1e-9 && y.abs() < 1e-9);
        // 100 m north is about 0.0009 deg of latitude.
        let (la, lo) = g.local_to_latlon(0.0, 100.0);
        assert!((la - 43.8253 - 0.0009).abs() < 2e-5 && (lo + 70.3304).abs() < 2e-5);
        assert!(Geodesy::new(91.0, 0.0).is_err());
        assert!(g.local_to_latlon(f64::NAN, 0.0).0.is_nan());
    }

    #[test]
    fn hand_computed_utm_value() {
        // On a zone's central meridian (69 W is zone 19's) the easting is 500 km and the
        // northing is k0 times the meridian arc: the WGS-84 arc from the equator to 45 N is
        // 4 984 944.4 m, so N = 0.9996 * 4 984 944.4 = 4 982 950.4 m.
        let (n, e, z) = ll_to_utm(45.0, -69.0);
        assert_eq!(z, 19);
        assert!((e - 500_000.0).abs() < 1e-6, "{e}");
        assert!((n - 4_982_950.4).abs() < 0.2, "{n}");
        let (n, e, _) = ll_to_utm(0.0, -69.0);
        assert!(n.abs() < 1e-6 && (e - 500_000.0).abs() < 1e-6);
        // Southern hemisphere false northing.
        let (n, _, _) = ll_to_utm(-45.0, -69.0);
        assert!((n - (10_000_000.0 - 4_982_950.4)).abs() < 0.2, "{n}");
        // One degree of latitude north is about 111.1 km in the local frame.
        let (x, y) = datum().latlon_to_local(44.8253, -70.3304);
        assert!((y - 111_100.0).abs() < 150.0, "{y}");
        assert!(x.abs() < 2_000.0, "{x}");
    }

    #[test]
    fn reference_tolerance_is_close() {
        let g = datum();
        let r = g.with_tolerance(REFERENCE_TOLERANCE_M);
        let (a, b) = g.local_to_latlon(1000.0, 2000.0);
        let (c, d) = r.local_to_latlon(1000.0, 2000.0);
        let (x1, y1) = g.latlon_to_local(a, b);
        let (x2, y2) = g.latlon_to_local(c, d);
        assert!((x1 - x2).hypot(y1 - y2) < 0.05);
    }

    proptest! {
        #[test]
        fn round_trip_local(x in -20_000.0f64..20_000.0, y in -20_000.0f64..20_000.0) {
            let g = datum();
            let (lat, lon) = g.local_to_latlon(x, y);
            let (bx, by) = g.latlon_to_local(lat, lon);
            prop_assert!((bx - x).abs() < 1e-6 && (by - y).abs() < 1e-6, "{} {}", bx - x, by - y);
        }

        #[test]
        fn round_trip_latlon(dlat in -0.1f64..0.1, dlon in -0.1f64..0.1) {
            let g = datum();
            let (lat, lon) = (43.8253 + dlat, -70.3304 + dlon);
            let (x, y) = g.latlon_to_local(lat, lon);
            let (bl, bo) = g.local_to_latlon(x, y);
            // 1e-11 deg is ~1e-6 m.
            prop_assert!((bl - lat).abs() < 1e-11 && (bo - lon).abs() < 1e-11);
        }
    }
}
