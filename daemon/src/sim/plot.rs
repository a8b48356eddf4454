//! An SVG plot of a `backseat sim` run: each vehicle's track, with the polygons, seglists,
//! points and circles the behaviours posted as `VIEW_*` (spec §9.1–§9.5 formats, parsed
//! with [`backseat_helm::geometry::format`]), on a metre grid. x east, y north.
//!
//! The output depends only on the records (fixed precision, fixed ordering), so it is as
//! reproducible as the log.

use std::fmt::Write as _;

use backseat_helm::geometry::format::{parse_circle, parse_point, parse_polygon, parse_seglist};
use backseat_helm::geometry::{fmt_num, ObjectParams};

use super::summary::VehicleRecord;

const PALETTE: [&str; 6] = [
    "#d9480f", "#1971c2", "#2f9e44", "#9c36b5", "#e8590c", "#0c8599",
];
const SIZE: f64 = 760.0;
const MARGIN: f64 = 40.0;

enum Shape {
    Poly(Vec<(f64, f64)>, bool),
    Point(f64, f64),
    Circle(f64, f64, f64),
}

struct Drawn {
    shape: Shape,
    label: String,
    color: String,
}

fn color(obj: &ObjectParams, fallback: &str) -> String {
    let named = obj.edge_color.as_deref().or(obj.vertex_color.as_deref());
    match named {
        Some(c) => {
            let c: String = c.chars().filter(|ch| *ch != '_').collect();
            if !c.is_empty() && c.chars().all(|ch| ch.is_ascii_alphabetic()) && c != "invisible" {
                c.to_ascii_lowercase()
            } else {
                fallback.to_string()
            }
        }
        None => fallback.to_string(),
    }
}

fn shapes(records: &[VehicleRecord]) -> Vec<Drawn> {
    let mut out = Vec::new();
    for r in records {
        for ((var, _), spec) in &r.views {
            let d = match var.as_str() {
                "VIEW_POLYGON" => parse_polygon(spec).ok().map(|p| Drawn {
                    shape: Shape::Poly(p.vertices().iter().map(|v| (v.x, v.y)).collect(), true),
                    label: p.obj.label.clone(),
                    color: color(&p.obj, "#ced4da"),
                }),
                "VIEW_SEGLIST" => parse_seglist(spec).ok().map(|s| Drawn {
                    shape: Shape::Poly(s.verts.iter().map(|v| (v.x, v.y)).collect(), false),
                    label: s.obj.label.clone(),
                    color: color(&s.obj, "#ced4da"),
                }),
                "VIEW_POINT" => parse_point(spec).ok().map(|p| Drawn {
                    shape: Shape::Point(p.x, p.y),
                    label: p.obj.label.clone(),
                    color: color(&p.obj, "#f1f3f5"),
                }),
                "VIEW_CIRCLE" => parse_circle(spec).ok().map(|c| Drawn {
                    shape: Shape::Circle(c.x, c.y, c.radius),
                    label: c.obj.label.clone(),
                    color: color(&c.obj, "#ced4da"),
                }),
                _ => None,
            };
            out.extend(d);
        }
    }
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn nice_step(extent: f64) -> f64 {
    let raw = extent / 8.0;
    let mag = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * mag >= raw {
            return m * mag;
        }
    }
    10.0 * mag
}

/// Render the run as an SVG document.
pub fn render(title: &str, records: &[VehicleRecord]) -> String {
    let drawn = shapes(records);
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for r in records {
        for (_, x, y) in &r.track {
            xs.push(*x);
            ys.push(*y);
        }
    }
    for d in &drawn {
        match &d.shape {
            Shape::Poly(pts, _) => pts.iter().for_each(|(x, y)| {
                xs.push(*x);
                ys.push(*y);
            }),
            Shape::Point(x, y) => {
                xs.push(*x);
                ys.push(*y);
            }
            Shape::Circle(x, y, r) => {
                xs.extend([x - r, x + r]);
                ys.extend([y - r, y + r]);
            }
        }
    }
    let finite = |v: &Vec<f64>| {
        v.iter()
            .copied()
            .filter(|f| f.is_finite())
            .collect::<Vec<_>>()
    };
    let (xs, ys) = (finite(&xs), finite(&ys));
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (mut x0, mut x1, mut y0, mut y1) = if xs.is_empty() {
        (-50.0, 50.0, -50.0, 50.0)
    } else {
        (lo(&xs), hi(&xs), lo(&ys), hi(&ys))
    };
    let ext = (x1 - x0).max(y1 - y0).max(20.0);
    let pad = ext * 0.06;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let half_w = ((x1 - x0).max(20.0)) / 2.0 + pad;
    let half_h = ((y1 - y0).max(20.0)) / 2.0 + pad;
    x0 = cx - half_w;
    x1 = cx + half_w;
    y0 = cy - half_h;
    y1 = cy + half_h;
    let scale = SIZE / (x1 - x0).max(y1 - y0);
    let w = (x1 - x0) * scale + 2.0 * MARGIN;
    let h = (y1 - y0) * scale + 2.0 * MARGIN + 20.0;
    let px = |x: f64| MARGIN + (x - x0) * scale;
    let py = |y: f64| MARGIN + 20.0 + (y1 - y) * scale;

    let mut s = String::with_capacity(64 * 1024);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r##"<rect width="100%" height="100%" fill="#14213d"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="{MARGIN}" y="22" font-size="14" fill="#e9ecef">{} — x east, y north (m)</text>"##,
        escape(title)
    );
    // Grid.
    let step = nice_step((x1 - x0).max(y1 - y0));
    let mut gx = (x0 / step).ceil() * step;
    while gx <= x1 {
        let _ = writeln!(
            s,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#2b3a55"/><text x="{0:.1}" y="{3:.1}" fill="#adb5bd" text-anchor="middle">{4}</text>"##,
            px(gx),
            py(y1),
            py(y0),
            py(y0) + 14.0,
            fmt_num(gx, 1)
        );
        gx += step;
    }
    let mut gy = (y0 / step).ceil() * step;
    while gy <= y1 {
        let _ = writeln!(
            s,
            r##"<line x1="{1:.1}" y1="{0:.1}" x2="{2:.1}" y2="{0:.1}" stroke="#2b3a55"/><text x="{3:.1}" y="{0:.1}" fill="#adb5bd" text-anchor="end">{4}</text>"##,
            py(gy),
            px(x0),
            px(x1),
            px(x0) - 4.0,
            fmt_num(gy, 1)
        );
        gy += step;
    }
    // Behaviour drawings.
    for d in &drawn {
        let c = &d.color;
        match &d.shape {
            Shape::Poly(pts, closed) => {
                let p: Vec<String> = pts
                    .iter()
                    .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
                    .collect();
                let tag = if *closed { "polygon" } else { "polyline" };
                let _ = writeln!(
                    s,
                    r#"<{tag} points="{}" fill="none" stroke="{c}" stroke-dasharray="4 3"/>"#,
                    p.join(" ")
                );
                for (x, y) in pts {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{c}"/>"#,
                        px(*x),
                        py(*y)
                    );
                }
                if let (Some((x, y)), false) = (pts.first(), d.label.is_empty()) {
                    let _ = writeln!(
                        s,
                        r#"<text x="{:.1}" y="{:.1}" fill="{c}">{}</text>"#,
                        px(*x) + 4.0,
                        py(*y) - 4.0,
                        escape(&d.label)
                    );
                }
            }
            Shape::Point(x, y) => {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="{c}"/><text x="{:.1}" y="{:.1}" fill="{c}">{}</text>"#,
                    px(*x),
                    py(*y),
                    px(*x) + 5.0,
                    py(*y) - 5.0,
                    escape(&d.label)
                );
            }
            Shape::Circle(x, y, r) => {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="{c}"/>"#,
                    px(*x),
                    py(*y),
                    r * scale
                );
            }
        }
    }
    // Tracks, start (circle) and end (square) markers, legend.
    for (i, r) in records.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let pts: Vec<String> = r
            .track
            .iter()
            .map(|(_, x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
            .collect();
        if !pts.is_empty() {
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="2"/>"#,
                pts.join(" ")
            );
        }
        if let (Some((_, sx, sy)), Some((_, ex, ey))) = (r.track.first(), r.track.last()) {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="none" stroke="{c}" stroke-width="2"/><rect x="{:.1}" y="{:.1}" width="8" height="8" fill="{c}"/>"#,
                px(*sx),
                py(*sy),
                px(*ex) - 4.0,
                py(*ey) - 4.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="22" fill="{c}" text-anchor="end">{} ({:.0} m)</text>"#,
            w - MARGIN - 120.0 * i as f64,
            escape(&r.name),
            r.distance
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::{Value, Var};
    use crate::clock::Timestamp;

    #[test]
    fn draws_tracks_and_views() {
        let mut r = VehicleRecord::new("alpha");
        let v = |n: &str, val: Value| Var::new(n, val, "x", Timestamp::ZERO);
        for (x, y) in [(0.0, 0.0), (10.0, -5.0), (20.0, -20.0)] {
            r.observe(0.0, &v("NAV_X", Value::Double(x)));
            r.observe(0.0, &v("NAV_Y", Value::Double(y)));
        }
        r.observe(
            0.0,
            &v(
                "VIEW_SEGLIST",
                Value::String("pts={60,-40:60,-160},label=survey<1>,edge_color=dodger_blue".into()),
            ),
        );
        r.observe(
            0.0,
            &v("VIEW_POINT", Value::String("x=5,y=5,label=next".into())),
        );
        r.observe(0.0, &v("VIEW_POLYGON", Value::String("garbage".into())));
        let svg = render("demo & test", &[r]);
        assert!(svg.starts_with("<svg "));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("demo &amp; test"));
        assert!(svg.contains("survey&lt;1&gt;"));
        assert!(svg.contains(r#"stroke="dodgerblue""#));
        assert_eq!(svg.matches("<polyline").count(), 2, "seglist + track");
        assert!(svg.contains("alpha (29 m)"), "{svg}");
        // Deterministic.
        assert_eq!(
            svg,
            render(
                "demo & test",
                &[{
                    let mut r2 = VehicleRecord::new("alpha");
                    for (x, y) in [(0.0, 0.0), (10.0, -5.0), (20.0, -20.0)] {
                        r2.observe(0.0, &v("NAV_X", Value::Double(x)));
                        r2.observe(0.0, &v("NAV_Y", Value::Double(y)));
                    }
                    r2.observe(
                        0.0,
                        &v(
                            "VIEW_SEGLIST",
                            Value::String(
                                "pts={60,-40:60,-160},label=survey<1>,edge_color=dodger_blue"
                                    .into(),
                            ),
                        ),
                    );
                    r2.observe(
                        0.0,
                        &v("VIEW_POINT", Value::String("x=5,y=5,label=next".into())),
                    );
                    r2
                }]
            )
        );
        assert!(render("empty", &[]).contains("</svg>"));
    }
}
