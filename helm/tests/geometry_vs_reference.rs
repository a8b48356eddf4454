//! Golden check of the geometry formats (spec §9) against the reference helm's own posts:
//! every `VIEW_POINT`, `VIEW_SEGLIST` and `VIEW_POLYGON` the real pHelmIvP posted, and every
//! `NODE_REPORT`/`NODE_REPORT_LOCAL` pNodeReporter produced, in the shared reference traces
//! (`shared/fixtures/traces/*.trace`, plus the m2 `.moved.gz` files when `zcat` exists),
//! must parse, and those in the printed forms (`pts={..}`, `x=..`, reports) must
//! re-serialise to exactly the same string. Skips when absent.

use std::path::PathBuf;

use backseat_helm::geometry::format::{parse_point, parse_polygon, parse_seglist};
use backseat_helm::geometry::NodeReport;

mod common;
use common::shared_path as shared;

fn trace_texts() -> Vec<(String, String)> {
    let dir = shared().join("fixtures/traces");
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return out;
    };
    let mut paths: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        if name.ends_with(".trace") {
            if let Ok(t) = std::fs::read_to_string(&p) {
                out.push((name, t));
            }
        } else if name.ends_with(".moved.gz") {
            if let Ok(o) = std::process::Command::new("zcat").arg(&p).output() {
                if o.status.success() {
                    out.push((name, String::from_utf8_lossy(&o.stdout).to_string()));
                }
            }
        }
    }
    out
}

#[test]
fn reference_posts_round_trip_exactly() {
    let texts = trace_texts();
    if texts.is_empty() {
        println!(
            "skipping: reference traces not found under {}",
            shared().display()
        );
        return;
    }
    let mut counts = [0usize; 4];
    let mut failures = Vec::new();
    for (file, text) in &texts {
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            let mut it = line.splitn(4, ' ');
            let (Some(_t), Some(_kind), Some(var), Some(val)) =
                (it.next(), it.next(), it.next(), it.next())
            else {
                continue;
            };
            let (idx, back) = match var {
                "VIEW_POINT" => (0, parse_point(val).map(|p| p.spec())),
                "VIEW_SEGLIST" => (1, parse_seglist(val).map(|s| s.spec())),
                "VIEW_POLYGON" => (2, parse_polygon(val).map(|p| p.spec())),
                "NODE_REPORT" | "NODE_REPORT_LOCAL" => {
                    (3, NodeReport::parse(val).map(|r| r.spec(false)))
                }
                _ => continue,
            };
            counts[idx] += 1;
            // Posts in a builder form (e.g. StationKeep's `radial:: x=..` polygons) only
            // have to parse; the printed `pts={..}`/`x=..`/report forms must round-trip.
            let canonical = val.starts_with("pts=") || val.starts_with("x=") || idx == 3;
            match back {
                Ok(s) if s == val || !canonical => {}
                other => failures.push(format!("{file}: {var} {val}\n  -> {other:?}")),
            }
        }
    }
    println!(
        "round-tripped {} VIEW_POINT, {} VIEW_SEGLIST, {} VIEW_POLYGON, {} NODE_REPORT*",
        counts[0], counts[1], counts[2], counts[3]
    );
    assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
    assert!(
        failures.is_empty(),
        "{} failures, first: {}",
        failures.len(),
        failures[..failures.len().min(40)].join("\n")
    );
}

/// Every `polygon =` and `points =` parameter of the shared example missions' `.bhv` files
/// parses (m2_berta's nsplug macros expanded with abe's values from the fixture README).
#[test]
fn mission_shapes_parse() {
    let dir = shared().join("fixtures/missions");
    let Ok(missions) = std::fs::read_dir(&dir) else {
        println!("skipping: missions not found under {}", dir.display());
        return;
    };
    let mut n = 0;
    for m in missions.filter_map(|e| e.ok()) {
        let Ok(files) = std::fs::read_dir(m.path()) else {
            continue;
        };
        for f in files.filter_map(|e| e.ok()) {
            let p = f.path();
            if p.extension().and_then(|e| e.to_str()) != Some("bhv") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            for line in text.lines() {
                let Some((k, v)) = line.split_once('=') else {
                    continue;
                };
                let v = v
                    .trim()
                    .replace("$(LOITER_POS)", "x=0,y=-75")
                    .replace("$(VNAME)", "abe");
                match k.trim() {
                    "polygon" => {
                        let poly = parse_polygon(&v)
                            .unwrap_or_else(|e| panic!("{}: {v}: {e}", p.display()));
                        assert!(poly.is_convex(), "{}: {v}", p.display());
                    }
                    "points" => {
                        parse_seglist(&v).unwrap_or_else(|e| panic!("{}: {v}: {e}", p.display()));
                    }
                    _ => continue,
                }
                n += 1;
            }
        }
    }
    println!("parsed {n} mission shapes");
    assert!(n >= 4, "{n}");
}
