//! Geodesy check against the reference (spec §11.2): in the m2_berta reference run every
//! `NODE_REPORT` carries the vehicle's local X/Y (printed to 0.01 m) and the LAT/LON the
//! real uSimMarineV22 computed from them with MOOS's geodesy (8 decimals). Converting the
//! X/Y with [`Geodesy`] at the mission's datum must give the same LAT/LON to within the
//! X/Y rounding. Skips when the fixtures are absent.

use backseat::geodesy::Geodesy;
use backseat_helm::geometry::NodeReport;

mod common;
use common::shared;

fn global(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|l| {
        let l = l.split("//").next()?.trim();
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().parse().ok())?
    })
}

#[test]
fn node_report_lat_lon_match_reference() {
    let root = shared().join("fixtures");
    let (Ok(plugs), Ok(trace)) = (
        std::fs::read_to_string(root.join("missions/m2_berta/plugs.moos")),
        std::fs::read_to_string(root.join("traces/m2_berta_abe.trace")),
    ) else {
        println!(
            "skipping: m2_berta fixtures not found under {}",
            root.display()
        );
        return;
    };
    let g = Geodesy::new(
        global(&plugs, "LatOrigin").unwrap(),
        global(&plugs, "LongOrigin").unwrap(),
    )
    .unwrap();
    let mut n = 0;
    let mut worst: f64 = 0.0;
    for line in trace.lines().filter(|l| l.contains(" IN NODE_REPORT ")) {
        let Some((_, val)) = line.split_once(" IN NODE_REPORT ") else {
            continue;
        };
        let r = NodeReport::parse(val).unwrap();
        let (Some(x), Some(y), Some(lat), Some(lon)) = (r.x, r.y, r.lat, r.lon) else {
            continue;
        };
        let (la, lo) = g.local_to_latlon(x, y);
        // Distance in metres between ours and the reference's lat/lon.
        let (ex, ey) = g.latlon_to_local(la, lo);
        let (rx, ry) = g.latlon_to_local(lat, lon);
        let d = (ex - rx).hypot(ey - ry);
        worst = worst.max(d);
        n += 1;
    }
    println!("checked {n} NODE_REPORTs: worst lat/lon disagreement {worst:.4} m");
    assert!(n > 1000, "{n}");
    // X/Y are rounded to 0.005 m (0.007 m diagonally) and LAT/LON to 1e-8 deg (~1 mm).
    assert!(worst < 0.02, "{worst}");
}
