//! String parsers for the MOOS-IvP geometry formats of spec §9.1–§9.5, as used in `.bhv`
//! parameters (`points = ...`, `polygon = ...`) and `VIEW_*` posts. The serialisers are the
//! `spec()` methods of the shapes; every parser accepts what they print.
//!
//! Supported (reference `XYFormatUtilsPoly.cpp`, `XYFormatUtilsSegl.cpp`,
//! `XYFormatUtilsPoint.cpp`):
//! * polygon: standard `pts={x,y:...},<params>` (must be convex), `format=radial|ellipse`
//!   with key=value params, `radial::`/`ellipse::`/`ellipse:` prefixes, short positional
//!   `radial: x,y,radius,pts[,snap[,label]]`, and abbreviated `x,y:x,y:label,foo` (no
//!   convexity check).
//! * seglist: standard `pts={x,y:...}` (also `pts={x=1,y=2:...}`), `zigzag:` positional,
//!   `format=lawnmower` / `lawnmower:` and abbreviated `[pts:|points:]x,y:x,y:label,foo`.
//! * point: `x,y`, `x:y`, `x=..,y=..[,z=..][,shiftx=..][,shifty=..],<params>`, abbreviated
//!   `x,y:label,foo`.
//! * circle: `x=..,y=..,radius=..[,vertices=..],<params>`.
//!
//! * polygon builders `format=wedge|piewedge|rangewedge|pylon` and the `wedge:`,
//!   `piewedge:`, `rangewedge:`, `pylon:` prefixes.
//!
//! * seglist `format=bowtie`.
//!
//! The lawnmower follows the reference's `XYPatternBlock` lane layout and entry rule
//! (see [`lawnmower`]).
//!
//! Not built: polygon `oval` ([`GeomError::Unsupported`]).

use super::angle::project_point;
use super::{
    key_value, parse_num, split_top, GeomError, ObjectParams, Vertex, XYCircle, XYPoint, XYPolygon,
    XYSegList,
};

fn field_err(what: &'static str, field: &str, pos: usize, reason: impl Into<String>) -> GeomError {
    GeomError::Field {
        what,
        field: field.to_string(),
        pos,
        reason: reason.into(),
    }
}

/// Byte offset of `sub` (a slice of `whole`) within `whole`.
fn offset_in(whole: &str, sub: &str) -> usize {
    (sub.as_ptr() as usize).saturating_sub(whole.as_ptr() as usize)
}

fn strip_prefix_ci<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    if s.len() >= prefix.len()
        && s.is_char_boundary(prefix.len())
        && s[..prefix.len()].eq_ignore_ascii_case(prefix)
    {
        Some(&s[prefix.len()..])
    } else {
        None
    }
}

/// Parse the vertex list inside `pts={...}` (without the braces). `base` is the byte
/// offset of `body` in the original input, for error positions.
fn parse_pts_body(what: &'static str, body: &str, base: usize) -> Result<Vec<Vertex>, GeomError> {
    let mut out = Vec::new();
    let mut off = 0;
    for chunk in body.split(':') {
        let pos = base + off;
        off += chunk.len() + 1;
        let c = chunk.trim();
        if c.is_empty() {
            continue;
        }
        if c.contains('=') {
            // pts={x=1,y=2:...}
            let mut x = None;
            let mut y = None;
            let mut z = 0.0;
            for part in c.split(',') {
                let (k, v) = key_value(part);
                let v = v.unwrap_or("");
                let n = parse_num(v)
                    .ok_or_else(|| field_err(what, part.trim(), pos, "not a number"))?;
                match k.to_ascii_lowercase().as_str() {
                    "x" => x = Some(n),
                    "y" => y = Some(n),
                    "z" => z = n,
                    _ => return Err(field_err(what, k, pos, "unknown vertex field")),
                }
            }
            match (x, y) {
                (Some(x), Some(y)) => out.push(Vertex {
                    x,
                    y,
                    z,
                    prop: String::new(),
                }),
                _ => return Err(field_err(what, c, pos, "vertex needs x and y")),
            }
            continue;
        }
        let parts: Vec<&str> = c.splitn(4, ',').map(str::trim).collect();
        if parts.len() < 2 {
            return Err(field_err(what, c, pos, "vertex needs x,y"));
        }
        let x = parse_num(parts[0])
            .ok_or_else(|| field_err(what, parts[0], pos, "x is not a number"))?;
        let y = parse_num(parts[1])
            .ok_or_else(|| field_err(what, parts[1], pos, "y is not a number"))?;
        let mut z = 0.0;
        let mut prop = String::new();
        if let Some(zs) = parts.get(2) {
            match parse_num(zs) {
                Some(v) => z = v,
                None => prop = zs.to_string(),
            }
        }
        if let Some(ps) = parts.get(3) {
            if !prop.is_empty() {
                prop.push(',');
            }
            prop.push_str(ps);
        }
        out.push(Vertex { x, y, z, prop });
    }
    Ok(out)
}

/// Standard form shared by polygons and seglists: `pts={...}` plus object params (and
/// `snap=` for polygons). Returns the vertices, params and snap.
fn parse_standard(
    what: &'static str,
    s: &str,
) -> Result<(Vec<Vertex>, ObjectParams, Option<f64>), GeomError> {
    let mut verts = None;
    let mut obj = ObjectParams::default();
    let mut snap = None;
    for (pos, field) in split_top(s, ',') {
        if field.trim().is_empty() {
            continue;
        }
        let (k, v) = key_value(field);
        let key = k.to_ascii_lowercase();
        let Some(v) = v else {
            return Err(field_err(what, k, pos, "expected key=value"));
        };
        match key.as_str() {
            "pts" | "points" => {
                let body = v
                    .strip_prefix('{')
                    .and_then(|b| b.strip_suffix('}'))
                    .ok_or_else(|| field_err(what, "pts", pos, "points must be inside {...}"))?;
                let base = offset_in(s, body);
                if verts.is_some() {
                    return Err(field_err(what, "pts", pos, "given twice"));
                }
                verts = Some(parse_pts_body(what, body, base)?);
            }
            "snap" => {
                let n = parse_num(v).ok_or_else(|| field_err(what, "snap", pos, "not a number"))?;
                if n < 0.0 {
                    return Err(field_err(what, "snap", pos, "must be >= 0"));
                }
                snap = Some(n);
            }
            "format" if v.eq_ignore_ascii_case("default") => {}
            // Edge tags of seglists and transparency hints are accepted but not kept.
            "tags" | "transparency" => {}
            _ => match obj.set_param(&key, v) {
                Ok(true) => {}
                Ok(false) => return Err(field_err(what, k, pos, "unknown parameter")),
                Err(e) => return Err(field_err(what, k, pos, e)),
            },
        }
    }
    let verts = verts.ok_or(GeomError::Missing { what, field: "pts" })?;
    if verts.is_empty() {
        return Err(GeomError::Missing { what, field: "pts" });
    }
    Ok((verts, obj, snap))
}

/// Abbreviated form: `x,y[,z]:x,y:label,foo:active,false` (chunks separated by `:`).
fn parse_abbreviated(
    what: &'static str,
    s: &str,
) -> Result<(Vec<Vertex>, ObjectParams), GeomError> {
    let mut verts = Vec::new();
    let mut obj = ObjectParams::default();
    let mut off = 0;
    for chunk in s.split(':') {
        let pos = off;
        off += chunk.len() + 1;
        let c = chunk.trim();
        if c.is_empty() {
            continue;
        }
        let (left, rest) = match c.find(',') {
            Some(i) => (c[..i].trim(), c[i + 1..].trim()),
            None => return Err(field_err(what, c, pos, "expected x,y or param,value")),
        };
        if parse_num(left).is_none() {
            let key = left.to_ascii_lowercase();
            match obj.set_param(&key, rest) {
                Ok(true) => continue,
                Ok(false) => return Err(field_err(what, left, pos, "x is not a number")),
                Err(e) => return Err(field_err(what, left, pos, e)),
            }
        }
        let mut it = rest.splitn(2, ',');
        let ys = it.next().unwrap_or("").trim();
        let zs = it.next().map(str::trim);
        let x = parse_num(left).unwrap_or(0.0);
        let y = parse_num(ys).ok_or_else(|| field_err(what, ys, pos, "y is not a number"))?;
        let z = match zs {
            Some(z) => parse_num(z).ok_or_else(|| field_err(what, z, pos, "z is not a number"))?,
            None => 0.0,
        };
        verts.push(Vertex {
            x,
            y,
            z,
            prop: String::new(),
        });
    }
    if verts.is_empty() {
        return Err(GeomError::Missing { what, field: "pts" });
    }
    Ok((verts, obj))
}

/// Key=value shape parameters collected for the radial/ellipse/lawnmower builders.
struct Params<'a> {
    what: &'static str,
    fields: Vec<(usize, String, &'a str)>,
}

impl<'a> Params<'a> {
    fn new(what: &'static str, s: &'a str) -> Result<Self, GeomError> {
        let mut fields = Vec::new();
        for (pos, f) in split_top(s, ',') {
            if f.trim().is_empty() {
                continue;
            }
            let (k, v) = key_value(f);
            let v = v.ok_or_else(|| field_err(what, k, pos, "expected key=value"))?;
            fields.push((pos, k.to_ascii_lowercase(), v));
        }
        Ok(Params { what, fields })
    }

    fn num(&self, key: &str) -> Result<Option<f64>, GeomError> {
        match self.fields.iter().rev().find(|(_, k, _)| k == key) {
            Some((pos, _, v)) => parse_num(v)
                .map(Some)
                .ok_or_else(|| field_err(self.what, key, *pos, format!("`{v}` is not a number"))),
            None => Ok(None),
        }
    }

    fn req(&self, key: &'static str) -> Result<f64, GeomError> {
        self.num(key)?.ok_or(GeomError::Missing {
            what: self.what,
            field: key,
        })
    }

    fn pos(&self, key: &str) -> usize {
        self.fields
            .iter()
            .find(|(_, k, _)| k == key)
            .map(|f| f.0)
            .unwrap_or(0)
    }

    fn str(&self, key: &str) -> Option<&'a str> {
        self.fields
            .iter()
            .rev()
            .find(|(_, k, _)| k == key)
            .map(|f| f.2)
    }

    /// Apply every field not in `known` as an object parameter.
    fn object(&self, known: &[&str]) -> Result<ObjectParams, GeomError> {
        let mut obj = ObjectParams::default();
        for (pos, k, v) in &self.fields {
            if known.contains(&k.as_str()) {
                continue;
            }
            match obj.set_param(k, v) {
                Ok(true) => {}
                Ok(false) => return Err(field_err(self.what, k, *pos, "unknown parameter")),
                Err(e) => return Err(field_err(self.what, k, *pos, e)),
            }
        }
        Ok(obj)
    }
}

fn finish_poly(mut p: XYPolygon, snap: Option<f64>) -> Result<XYPolygon, GeomError> {
    if let Some(s) = snap {
        p.apply_snap(s);
    }
    if p.is_convex() {
        Ok(p)
    } else {
        Err(GeomError::NotConvex {
            label: p.obj.label.clone(),
        })
    }
}

/// Vertices of a radial polygon: `pts` points at bearings δ/2, 3δ/2, ... (δ = 360/pts)
/// at `radius` from `(x, y)`.
pub fn radial_vertices(x: f64, y: f64, radius: f64, pts: u32) -> Vec<Vertex> {
    let delta = 360.0 / f64::from(pts.max(1));
    (0..pts)
        .map(|k| {
            let (vx, vy) = project_point(delta / 2.0 + f64::from(k) * delta, radius, x, y);
            Vertex::new(vx, vy)
        })
        .collect()
}

fn pts_count(p: &Params, min: u32) -> Result<u32, GeomError> {
    let n = p.req("pts")?;
    if n.fract() != 0.0 || n < f64::from(min) || n > 10_000.0 {
        return Err(field_err(
            p.what,
            "pts",
            p.pos("pts"),
            format!("must be an integer in {min}..=10000"),
        ));
    }
    Ok(n as u32)
}

fn radial(s: &str) -> Result<XYPolygon, GeomError> {
    let p = Params::new("polygon", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let z = p.num("z")?.unwrap_or(0.0);
    let radius = p.req("radius")?;
    if radius <= 0.0 {
        return Err(field_err(
            "polygon",
            "radius",
            p.pos("radius"),
            "must be > 0",
        ));
    }
    let n = pts_count(&p, 3)?;
    let sx = p.num("shiftx")?.unwrap_or(0.0);
    let sy = p.num("shifty")?.unwrap_or(0.0);
    let snap = p.num("snap")?.filter(|v| *v > 0.0);
    let obj = p.object(&[
        "format", "x", "y", "z", "radius", "pts", "snap", "shiftx", "shifty",
    ])?;
    let mut verts = radial_vertices(x + sx, y + sy, radius, n);
    for v in &mut verts {
        v.z = z;
    }
    finish_poly(XYPolygon::new(verts, obj), snap)
}

fn ellipse(s: &str) -> Result<XYPolygon, GeomError> {
    let p = Params::new("polygon", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let z = p.num("z")?.unwrap_or(0.0);
    let major = p.req("major")?;
    let minor = p.req("minor")?;
    if major <= 0.0 {
        return Err(field_err("polygon", "major", p.pos("major"), "must be > 0"));
    }
    if minor <= 0.0 {
        return Err(field_err("polygon", "minor", p.pos("minor"), "must be > 0"));
    }
    let n = pts_count(&p, 4)?;
    let rads = match (p.num("rads")?, p.num("degs")?) {
        (Some(r), _) => r,
        (None, Some(d)) => d.to_radians(),
        (None, None) => {
            return Err(GeomError::Missing {
                what: "polygon",
                field: "degs",
            })
        }
    };
    let snap = p.num("snap")?.filter(|v| *v > 0.0);
    let obj = p.object(&[
        "format", "x", "y", "z", "major", "minor", "pts", "rads", "degs", "snap",
    ])?;
    let delta = 2.0 * std::f64::consts::PI / f64::from(n);
    let verts = (0..n)
        .map(|k| {
            let a = -std::f64::consts::PI + f64::from(k) * delta;
            Vertex {
                x: x + major / 2.0 * a.cos() * rads.cos() - minor / 2.0 * a.sin() * rads.sin(),
                y: y + minor / 2.0 * a.sin() * rads.cos() + major / 2.0 * a.cos() * rads.sin(),
                z,
                prop: String::new(),
            }
        })
        .collect();
    finish_poly(XYPolygon::new(verts, obj), snap)
}

/// `radial: x, y, radius, pts[, snap[, label]]`.
fn short_radial(s: &str) -> Result<XYPolygon, GeomError> {
    let parts: Vec<(usize, &str)> = split_top(s, ',');
    if parts.len() < 4 || parts.len() > 6 {
        return Err(field_err(
            "polygon",
            "radial",
            0,
            "expected x,y,radius,pts[,snap[,label]]",
        ));
    }
    let names = ["x", "y", "radius", "pts", "snap"];
    let mut vals = [0.0; 5];
    for (i, (pos, f)) in parts.iter().enumerate().take(5) {
        vals[i] =
            parse_num(f).ok_or_else(|| field_err("polygon", names[i], *pos, "not a number"))?;
    }
    let [x, y, radius, pts, snap] = vals;
    if radius <= 0.0 {
        return Err(field_err("polygon", "radius", parts[2].0, "must be > 0"));
    }
    if pts.fract() != 0.0 || !(3.0..=10_000.0).contains(&pts) {
        return Err(field_err(
            "polygon",
            "pts",
            parts[3].0,
            "must be an integer in 3..=10000",
        ));
    }
    let mut obj = ObjectParams::default();
    if let Some((_, l)) = parts.get(5) {
        obj.label = l.trim().to_string();
    }
    let snap = (snap > 0.0).then_some(snap);
    finish_poly(
        XYPolygon::new(radial_vertices(x, y, radius, pts as u32), obj),
        snap,
    )
}

/// Arc points from `lang` to `rang` (compass degrees, clockwise) at `range`, stepping by
/// `(rang - lang) / pts` exactly as the reference accumulates the angle.
fn arc(x: f64, y: f64, lang: f64, rang: f64, pts: u32, range: f64, reverse: bool) -> Vec<Vertex> {
    let delta = if rang > lang {
        (rang - lang) / f64::from(pts)
    } else {
        0.0
    };
    let mut out = Vec::new();
    let mut push = |a: f64| {
        let (px, py) = project_point(a, range, x, y);
        out.push(Vertex::new(px, py));
    };
    if !reverse {
        let mut a = lang;
        push(a);
        while a < rang && delta > 0.0 {
            a = (a + delta).min(rang);
            push(a);
        }
    } else {
        let mut a = rang;
        push(a);
        while a > lang && delta > 0.0 {
            a = (a - delta).max(lang);
            push(a);
        }
    }
    out
}

fn wedge_angles(p: &Params) -> Result<(f64, f64, u32), GeomError> {
    let lang = super::angle::angle360(p.req("lang")?);
    let mut rang = super::angle::angle360(p.req("rang")?);
    if rang < lang {
        rang += 360.0;
    }
    let pts = p.num("pts")?.unwrap_or(0.0);
    if pts.fract() != 0.0 || !(1.0..=10_000.0).contains(&pts) {
        // The reference loops forever on pts=0; this implementation rejects it.
        return Err(field_err(
            p.what,
            "pts",
            p.pos("pts"),
            "must be an integer in 1..=10000",
        ));
    }
    Ok((lang, rang, pts as u32))
}

fn snap_of(p: &Params) -> Result<Option<f64>, GeomError> {
    Ok(match p.num("snap")? {
        Some(v) => Some(v),
        None => p.num("snap_value")?,
    }
    .filter(|v| *v > 0.0))
}

/// `format=wedge|piewedge, x, y, lang, rang, range, pts[, snap]`: the centre plus an arc.
fn pie_wedge(s: &str) -> Result<XYPolygon, GeomError> {
    let p = Params::new("polygon", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let range = p.req("range")?;
    let (lang, rang, pts) = wedge_angles(&p)?;
    let snap = snap_of(&p)?;
    let obj = p.object(&[
        "format",
        "x",
        "y",
        "lang",
        "rang",
        "range",
        "pts",
        "snap",
        "snap_value",
    ])?;
    let mut verts = vec![Vertex::new(x, y)];
    verts.extend(arc(x, y, lang, rang, pts, range, false));
    finish_poly(XYPolygon::new(verts, obj), snap)
}

/// `format=rangewedge, x, y, lang, rang, range_min, range_max, pts[, snap]`: an outer arc
/// clockwise, then the inner arc back.
fn range_wedge(s: &str) -> Result<XYPolygon, GeomError> {
    let p = Params::new("polygon", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let rmin = p.num("range_min")?.unwrap_or(0.0);
    let rmax = p.req("range_max")?;
    if rmin >= rmax {
        return Err(field_err(
            "polygon",
            "range_min",
            p.pos("range_min"),
            "must be below range_max",
        ));
    }
    let (lang, rang, pts) = wedge_angles(&p)?;
    let snap = snap_of(&p)?;
    let obj = p.object(&[
        "format",
        "x",
        "y",
        "lang",
        "rang",
        "range_min",
        "range_max",
        "pts",
        "snap",
        "snap_value",
    ])?;
    let mut verts = arc(x, y, lang, rang, pts, rmax, false);
    verts.extend(arc(x, y, lang, rang, pts, rmin, true));
    finish_poly(XYPolygon::new(verts, obj), snap)
}

/// `format=pylon, x1, y1, x2, y2, axis_pad, perp_pad[, z][, snap]`: the rectangle around
/// the segment (x1,y1)-(x2,y2), padded along and across it.
fn pylon(s: &str) -> Result<XYPolygon, GeomError> {
    let p = Params::new("polygon", s)?;
    let (x1, y1, x2, y2) = (p.req("x1")?, p.req("y1")?, p.req("x2")?, p.req("y2")?);
    let z = p.num("z")?.unwrap_or(0.0);
    let axis = p.req("axis_pad")?;
    let perp = p.req("perp_pad")?;
    for (k, v) in [("axis_pad", axis), ("perp_pad", perp)] {
        if v < 0.0 {
            return Err(field_err("polygon", k, p.pos(k), "must be >= 0"));
        }
    }
    let snap = snap_of(&p)?;
    let obj = p.object(&[
        "format",
        "x1",
        "y1",
        "x2",
        "y2",
        "z",
        "axis_pad",
        "perp_pad",
        "snap",
        "snap_value",
    ])?;
    let a = super::angle::rel_ang(x1, y1, x2, y2);
    let corner = |bx: f64, by: f64, along: f64, side: f64| {
        let (px, py) = project_point(along, axis, bx, by);
        let (qx, qy) = project_point(side, perp, px, py);
        Vertex {
            x: qx,
            y: qy,
            z,
            prop: String::new(),
        }
    };
    let verts = vec![
        corner(x1, y1, a - 180.0, a - 90.0),
        corner(x1, y1, a - 180.0, a + 90.0),
        corner(x2, y2, a, a + 90.0),
        corner(x2, y2, a, a - 90.0),
    ];
    finish_poly(XYPolygon::new(verts, obj), snap)
}

fn format_of(s: &str) -> Option<String> {
    split_top(s, ',').into_iter().find_map(|(_, f)| {
        let (k, v) = key_value(f);
        (k.eq_ignore_ascii_case("format") && v.is_some_and(|v| !v.is_empty()))
            .then(|| v.unwrap_or_default().to_ascii_lowercase())
    })
}

/// Parse a polygon in any supported §9.1 form. The standard `pts={...}` and the radial and
/// ellipse forms must be convex ([`GeomError::NotConvex`] otherwise); the abbreviated
/// form is not checked, as in the reference.
pub fn parse_polygon(input: &str) -> Result<XYPolygon, GeomError> {
    let s = input.trim();
    if s.is_empty() {
        return Err(GeomError::Empty { what: "polygon" });
    }
    let s = s
        .replacen("radial::", "format=radial,", 1)
        .replacen("ellipse::", "format=ellipse,", 1);
    if let Some(rest) = strip_prefix_ci(&s, "radial:") {
        return short_radial(rest);
    }
    if let Some(rest) = strip_prefix_ci(&s, "ellipse:") {
        return ellipse(&format!("format=ellipse,{rest}"));
    }
    if let Some(rest) = strip_prefix_ci(&s, "wedge:").or_else(|| strip_prefix_ci(&s, "piewedge:")) {
        return pie_wedge(rest);
    }
    if let Some(rest) = strip_prefix_ci(&s, "rangewedge:") {
        return range_wedge(rest);
    }
    if let Some(rest) = strip_prefix_ci(&s, "pylon:") {
        return pylon(rest);
    }
    if strip_prefix_ci(&s, "oval:").is_some() {
        return Err(GeomError::Unsupported {
            what: "polygon",
            format: "oval".to_string(),
        });
    }
    match format_of(&s).as_deref() {
        Some("radial") => return radial(&s).or_else(|e| erase_or(&s, false, e)),
        Some("ellipse") => return ellipse(&s).or_else(|e| erase_or(&s, false, e)),
        Some("wedge" | "piewedge") => return pie_wedge(&s),
        Some("rangewedge") => return range_wedge(&s),
        Some("pylon") => return pylon(&s),
        Some("default") | None => {}
        Some(other) => {
            return Err(GeomError::Unsupported {
                what: "polygon",
                format: other.to_string(),
            })
        }
    }
    let lower = s.to_ascii_lowercase();
    if lower.contains("pts=") || lower.contains("points=") {
        let (verts, obj, snap) = parse_standard("polygon", &s)?;
        return finish_poly(XYPolygon::new(verts, obj), snap).or_else(|e| erase_or(&s, true, e));
    }
    if let Ok(p) = erase_or(&s, true, GeomError::Empty { what: "polygon" }) {
        return Ok(p);
    }
    let (verts, obj) = parse_abbreviated("polygon", &s)?;
    Ok(XYPolygon::new(verts, obj))
}

/// The reference's erase forms: a string carrying `active=false` whose shape is unusable
/// (no points, not convex, bad radial/ellipse parameters) yields an empty inactive polygon
/// — keeping the label for the standard form (e.g. `label=foo,active=false`), without it
/// for the radial/ellipse builders, as the reference. Otherwise `err` is returned.
fn erase_or(s: &str, keep_label: bool, err: GeomError) -> Result<XYPolygon, GeomError> {
    let mut inactive = false;
    let mut label = String::new();
    for (_, f) in split_top(s, ',') {
        let (k, v) = key_value(f);
        match (k.to_ascii_lowercase().as_str(), v) {
            ("active", Some(v)) if v.eq_ignore_ascii_case("false") => inactive = true,
            ("label", Some(v)) => label = v.to_string(),
            _ => {}
        }
    }
    if !inactive {
        return Err(err);
    }
    let mut obj = ObjectParams {
        active: Some(false),
        ..Default::default()
    };
    if keep_label {
        obj.label = label;
    }
    Ok(XYPolygon::new(Vec::new(), obj))
}

/// `zigzag: startx, starty, angle, length, period, amplitude[, snap]`.
fn zigzag(s: &str) -> Result<XYSegList, GeomError> {
    let parts = split_top(s, ',');
    if parts.len() < 6 || parts.len() > 7 {
        return Err(field_err(
            "seglist",
            "zigzag",
            0,
            "expected startx,starty,angle,length,period,amplitude[,snap]",
        ));
    }
    let names = [
        "startx",
        "starty",
        "angle",
        "length",
        "period",
        "amplitude",
        "snap",
    ];
    let mut v = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0001];
    for (i, (pos, f)) in parts.iter().enumerate() {
        v[i] = parse_num(f).ok_or_else(|| field_err("seglist", names[i], *pos, "not a number"))?;
    }
    let [sx, sy, angle, length, period, amp, snap] = v;
    for (i, val) in [(3, length), (4, period), (5, amp)] {
        if val <= 0.0 {
            return Err(field_err("seglist", names[i], parts[i].0, "must be > 0"));
        }
    }
    if snap < 0.0 {
        return Err(field_err("seglist", "snap", parts[6].0, "must be >= 0"));
    }
    if length / period > 100_000.0 {
        return Err(field_err(
            "seglist",
            "period",
            parts[4].0,
            "too many vertices",
        ));
    }
    let mut out = XYSegList::default();
    out.add_vertex(sx, sy);
    let mut side = -90.0;
    let mut d = period / 4.0;
    while d < length {
        let (ax, ay) = project_point(angle, d, sx, sy);
        let (px, py) = project_point(angle + side, amp, ax, ay);
        out.add_vertex(px, py);
        side = -side;
        d += period / 2.0;
    }
    if snap > 0.0 {
        out.apply_snap(snap);
    }
    Ok(out)
}

/// A boustrophedon ("lawnmower") path as the reference's `XYPatternBlock` builds it:
/// lanes of length `block_len` along compass `angle`, `swath` apart across a block of
/// width `block_wid` centred at `(x, y)` (⌈wid/swath⌉ + 1 lanes, the outer ones on the
/// block edges), entered at the lane end nearest `start` and walked alternately.
pub fn lawnmower(
    x: f64,
    y: f64,
    block_wid: f64,
    block_len: f64,
    swath: f64,
    angle: f64,
    start: (f64, f64),
) -> Vec<(f64, f64)> {
    use super::angle::angle360;
    let across1 = angle360(angle - 90.0);
    let across2 = angle360(angle + 90.0);
    let count = ((block_wid / swath + 1.0 + 0.99999).trunc().max(1.0) as usize).min(100_000);
    let lanes: Vec<[(f64, f64); 2]> = (0..count)
        .map(|i| {
            let d = block_wid / 2.0 - i as f64 * swath;
            let mid = if d == 0.0 {
                (x, y)
            } else if d < 0.0 {
                project_point(across2, -d, x, y)
            } else {
                project_point(across1, d, x, y)
            };
            [
                project_point(angle360(angle), block_len / 2.0, mid.0, mid.1),
                project_point(angle360(angle - 180.0), block_len / 2.0, mid.0, mid.1),
            ]
        })
        .collect();
    let dist = |p: (f64, f64)| (p.0 - start.0).hypot(p.1 - start.1);
    let last = lanes.len() - 1;
    // Entry candidates in the reference's order; a later one wins only if strictly nearer.
    let cands = [
        (false, true, lanes[0][0]),
        (false, false, lanes[0][1]),
        (true, true, lanes[last][0]),
        (true, false, lanes[last][1]),
    ];
    let mut best = cands[0];
    for c in &cands[1..] {
        if dist(c.2) < dist(best.2) {
            best = *c;
        }
    }
    let (from_last, mut zeroth, _) = best;
    let ordered: Vec<&[(f64, f64); 2]> = if from_last {
        lanes.iter().rev().collect()
    } else {
        lanes.iter().collect()
    };
    let mut pts = Vec::with_capacity(count * 2);
    for l in ordered {
        if zeroth {
            pts.extend([l[0], l[1]]);
        } else {
            pts.extend([l[1], l[0]]);
        }
        zeroth = !zeroth;
    }
    pts
}

fn lawnmower_spec(s: &str) -> Result<XYSegList, GeomError> {
    let p = Params::new("seglist", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let width = p.req("width")?;
    let height = p.req("height")?;
    let lane = match (p.num("lane_width")?, p.num("swath")?) {
        (Some(l), _) | (None, Some(l)) => l,
        (None, None) => {
            return Err(GeomError::Missing {
                what: "seglist",
                field: "lane_width",
            })
        }
    };
    for (k, v) in [("width", width), ("height", height)] {
        if v <= 0.0 {
            return Err(field_err("seglist", k, p.pos(k), "must be > 0"));
        }
    }
    if lane <= 0.0 {
        return Err(field_err(
            "seglist",
            "lane_width",
            p.pos("lane_width").max(p.pos("swath")),
            "must be > 0",
        ));
    }
    let degs = p.num("degs")?.unwrap_or(0.0);
    let rows_ew = match p.str("rows").map(str::to_ascii_lowercase).as_deref() {
        None | Some("ew") | Some("east-west") => true,
        Some("ns") | Some("north-south") => false,
        Some(other) => {
            return Err(field_err(
                "seglist",
                "rows",
                p.pos("rows"),
                format!("`{other}` is not ew/ns"),
            ))
        }
    };
    let start = (
        p.num("startx")?.unwrap_or(0.0),
        p.num("starty")?.unwrap_or(0.0),
    );
    let snap = p.num("snap")?.unwrap_or(0.00001);
    let obj = p.object(&[
        "format",
        "x",
        "y",
        "width",
        "height",
        "lane_width",
        "swath",
        "degs",
        "rows",
        "startx",
        "starty",
        "snap",
        "start",
    ])?;
    // Rows east-west swap the block's sides and turn the lanes by 90 degrees. As the
    // reference, an angle below 1 degree is ignored (the block keeps angle 0).
    let (wid, len, mut angle) = if rows_ew {
        (height, width, degs + 90.0)
    } else {
        (width, height, degs)
    };
    if angle < 1.0 {
        angle = 0.0;
    }
    let mut out = XYSegList::from_points(&lawnmower(x, y, wid, len, lane, angle, start));
    out.obj = obj;
    if snap > 0.0 {
        out.apply_snap(snap);
    }
    Ok(out)
}

/// `format=bowtie, x, y, height, wid1, wid2, wid3[, startx, starty]`: a figure-eight of
/// ten vertices around `(x, y)`, entered from the quadrant (relative to the centre) of the
/// start point (north-east when no start is given).
fn bowtie(s: &str) -> Result<XYSegList, GeomError> {
    let p = Params::new("seglist", s)?;
    let (x, y, h) = (p.req("x")?, p.req("y")?, p.req("height")?);
    let (w1, w2, w3) = (p.req("wid1")?, p.req("wid2")?, p.req("wid3")?);
    let start = match (p.num("startx")?, p.num("starty")?) {
        (Some(sx), Some(sy)) => Some((sx, sy)),
        _ => None,
    };
    let obj = p.object(&[
        "format", "x", "y", "height", "wid1", "wid2", "wid3", "startx", "starty",
    ])?;
    let top = y + h / 2.0;
    let bot = y - h / 2.0;
    // p1..p10 of the reference's layout (index 0 unused).
    let pts = [
        (0.0, 0.0),
        (x - w2, top),
        (x - w1, top),
        (x + w1, top),
        (x + w2, top),
        (x - w3, y),
        (x + w3, y),
        (x - w2, bot),
        (x - w1, bot),
        (x + w1, bot),
        (x + w2, bot),
    ];
    let order: [usize; 10] = match start.map(|(sx, sy)| super::angle::rel_ang(x, y, sx, sy)) {
        Some(a) if (90.0..180.0).contains(&a) => [2, 1, 5, 7, 8, 3, 4, 6, 10, 9],
        Some(a) if (180.0..270.0).contains(&a) => [3, 4, 6, 10, 9, 2, 1, 5, 7, 8],
        Some(a) if a >= 270.0 => [9, 10, 6, 4, 3, 8, 7, 5, 1, 2],
        _ => [8, 7, 5, 1, 2, 9, 10, 6, 4, 3],
    };
    let mut out = XYSegList::from_points(&order.map(|i| pts[i]));
    out.obj = obj;
    Ok(out)
}

/// Parse a seglist in any supported §9.2 form.
pub fn parse_seglist(input: &str) -> Result<XYSegList, GeomError> {
    let s = input.trim();
    if s.is_empty() {
        return Err(GeomError::Empty { what: "seglist" });
    }
    if let Some(rest) = strip_prefix_ci(s, "zigzag:") {
        return zigzag(rest);
    }
    if let Some(rest) = strip_prefix_ci(s, "lawnmower:") {
        return lawnmower_spec(rest);
    }
    match format_of(s).as_deref() {
        Some("lawnmower") => return lawnmower_spec(s),
        Some("bowtie") => return bowtie(s),
        Some("default") | None => {}
        Some(other) => {
            return Err(GeomError::Unsupported {
                what: "seglist",
                format: other.to_string(),
            })
        }
    }
    let lower = s.to_ascii_lowercase();
    if lower.contains("pts=") || lower.contains("points=") {
        let (verts, obj, snap) = parse_standard("seglist", s)?;
        let mut out = XYSegList { verts, obj };
        if let Some(sn) = snap {
            out.apply_snap(sn);
        }
        return Ok(out);
    }
    let body = strip_prefix_ci(s, "pts:")
        .or_else(|| strip_prefix_ci(s, "points:"))
        .unwrap_or(s);
    let (verts, obj) = parse_abbreviated("seglist", body)?;
    Ok(XYSegList { verts, obj })
}

/// Parse a point in any supported §9.3 form.
pub fn parse_point(input: &str) -> Result<XYPoint, GeomError> {
    let s = input.trim();
    if s.is_empty() {
        return Err(GeomError::Empty { what: "point" });
    }
    if s.contains('=') {
        let p = Params::new("point", s)?;
        let x = p.req("x")?;
        let y = p.req("y")?;
        let z = p.num("z")?.unwrap_or(0.0);
        let sx = p.num("shiftx")?.unwrap_or(0.0);
        let sy = p.num("shifty")?.unwrap_or(0.0);
        let _heading = p.num("heading")?;
        let trans = p.num("trans")?.unwrap_or(0.0).clamp(0.0, 1.0);
        let obj = p.object(&[
            "x", "y", "z", "shiftx", "shifty", "heading", "trans", "format",
        ])?;
        return Ok(XYPoint {
            x: x + sx,
            y: y + sy,
            z,
            trans,
            obj,
        });
    }
    // `x:y` with bare numbers on each side.
    if let Some((a, b)) = s.split_once(':') {
        if let (Some(x), Some(y)) = (parse_num(a), parse_num(b)) {
            if !a.contains(',') && !b.contains(',') {
                return Ok(XYPoint::new(x, y));
            }
        }
    }
    let (verts, obj) = parse_abbreviated("point", s)?;
    if verts.len() != 1 {
        return Err(field_err("point", s, 0, "expected exactly one x,y pair"));
    }
    let v = &verts[0];
    Ok(XYPoint {
        x: v.x,
        y: v.y,
        z: v.z,
        trans: 0.0,
        obj,
    })
}

/// Parse a circle: `x=..,y=..,radius=..[,vertices=..],<object params>`.
pub fn parse_circle(input: &str) -> Result<XYCircle, GeomError> {
    let s = input.trim();
    if s.is_empty() {
        return Err(GeomError::Empty { what: "circle" });
    }
    let p = Params::new("circle", s)?;
    let x = p.req("x")?;
    let y = p.req("y")?;
    let radius = match (p.num("radius")?, p.num("rad")?) {
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => {
            return Err(GeomError::Missing {
                what: "circle",
                field: "radius",
            })
        }
    };
    if radius < 0.0 {
        return Err(field_err(
            "circle",
            "radius",
            p.pos("radius"),
            "must be >= 0",
        ));
    }
    let vertices = match p.num("vertices")? {
        Some(n) if n.fract() == 0.0 && (0.0..=1e6).contains(&n) => Some(n as u32),
        Some(_) => {
            return Err(field_err(
                "circle",
                "vertices",
                p.pos("vertices"),
                "must be a non-negative integer",
            ))
        }
        None => None,
    };
    let obj = p.object(&["x", "y", "radius", "rad", "vertices", "format"])?;
    Ok(XYCircle {
        x,
        y,
        radius,
        vertices,
        obj,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn standard_polygon() {
        let p = parse_polygon("pts={-10,-30:-30,-65:-10,-100:30,-100:50,-65:30,-30},label=area_a")
            .unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(p.obj.label, "area_a");
        assert!(p.is_convex());
        let e = parse_polygon("pts={0,0:5,2:10,0:5,10},label=dart").unwrap_err();
        assert_eq!(
            e,
            GeomError::NotConvex {
                label: "dart".into()
            }
        );
    }

    #[test]
    fn radial_polygon_all_forms() {
        let a =
            parse_polygon("format=radial, x=10, y=-50, radius=20, pts=8, snap=1, label=v1_loiter")
                .unwrap();
        let b = parse_polygon("radial:: x=10, y=-50, radius=20, pts=8, snap=1, label=v1_loiter")
            .unwrap();
        let c = parse_polygon("radial: 10, -50, 20, 8, 1, v1_loiter").unwrap();
        assert_eq!(a, b);
        assert_eq!(a.vertices(), c.vertices());
        assert_eq!(a.len(), 8);
        // First vertex at bearing 22.5 deg: (10 + 20 sin 22.5, -50 + 20 cos 22.5) =
        // (17.65, -31.52), snapped to 1.
        assert_eq!((a.vertices()[0].x, a.vertices()[0].y), (18.0, -32.0));
        let e = parse_polygon("format=radial, x=0, y=0, radius=-1, pts=8").unwrap_err();
        assert!(
            matches!(e, GeomError::Field { ref field, .. } if field == "radius"),
            "{e}"
        );
        let e = parse_polygon("format=radial, y=0, radius=5, pts=8").unwrap_err();
        assert_eq!(
            e,
            GeomError::Missing {
                what: "polygon",
                field: "x"
            }
        );
    }

    #[test]
    fn wedges_and_pylons() {
        // Quarter pie from north to east, 3 arc steps: centre + 4 arc points.
        let w = parse_polygon("format=wedge, x=0, y=0, lang=0, rang=90, range=10, pts=3").unwrap();
        assert_eq!(w.len(), 5);
        assert_eq!((w.vertices()[0].x, w.vertices()[0].y), (0.0, 0.0));
        let last = &w.vertices()[4];
        assert!((last.x - 10.0).abs() < 1e-9 && last.y.abs() < 1e-9);
        assert!(w.contains(3.0, 3.0) && !w.contains(-1.0, 3.0));
        let w2 = parse_polygon("piewedge: x=0, y=0, lang=0, rang=90, range=10, pts=3").unwrap();
        assert_eq!(w, w2);
        // With more than one step the inner arc is concave, so (as in the reference) only a
        // one-step range wedge is a valid (convex) polygon.
        assert!(matches!(
            parse_polygon(
                "format=rangewedge, x=0, y=0, lang=350, rang=10, range_min=5, range_max=10, pts=2"
            ),
            Err(GeomError::NotConvex { .. })
        ));
        let r = parse_polygon(
            "rangewedge: x=0, y=0, lang=350, rang=10, range_min=5, range_max=10, pts=1",
        )
        .unwrap();
        assert_eq!(r.len(), 4);
        assert!(r.contains(0.0, 7.0) && !r.contains(0.0, 3.0));
        assert!(parse_polygon("format=wedge, x=0, y=0, lang=0, rang=90, range=10, pts=0").is_err());
        let p =
            parse_polygon("format=pylon, x1=0, y1=0, x2=0, y2=10, axis_pad=2, perp_pad=1").unwrap();
        let v: Vec<(f64, f64)> = p
            .vertices()
            .iter()
            .map(|v| ((v.x * 1e9).round() / 1e9, (v.y * 1e9).round() / 1e9))
            .collect();
        assert_eq!(
            v,
            vec![(-1.0, -2.0), (1.0, -2.0), (1.0, 12.0), (-1.0, 12.0)]
        );
    }

    #[test]
    fn erase_forms() {
        let p = parse_polygon("label=zone_a,active=false").unwrap();
        assert!(p.is_empty() && !p.obj.active());
        assert_eq!(p.obj.label, "zone_a");
        let p = parse_polygon("pts={0,0:5,2:10,0:5,10},label=dart,active=false").unwrap();
        assert!(p.is_empty() && p.obj.label == "dart");
        let p = parse_polygon("radial:: x=1,y=2,pts=8,radius=-1.0,label=k,active=false").unwrap();
        assert!(p.is_empty() && !p.obj.active() && p.obj.label.is_empty());
        assert!(parse_polygon("label=zone_a").is_err());
    }

    #[test]
    fn ellipse_polygon() {
        let p =
            parse_polygon("format=ellipse, x=0, y=0, major=100, minor=50, degs=0, pts=8").unwrap();
        assert_eq!(p.len(), 8);
        // k = 0: angle -pi -> (-50, 0).
        assert!((p.vertices()[0].x + 50.0).abs() < 1e-9 && p.vertices()[0].y.abs() < 1e-9);
        assert!(p.is_convex());
        assert!(parse_polygon("ellipse:: x=0, y=0, major=100, minor=50, degs=30, pts=12").is_ok());
        assert!(parse_polygon("format=ellipse, x=0, y=0, major=100, minor=50, pts=8").is_err());
    }

    #[test]
    fn abbreviated_polygon_and_errors() {
        let p = parse_polygon("0,0 : 10,0 : 10,10 : label,box").unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p.obj.label, "box");
        let e = parse_polygon("pts={0,0:1,b:2,2}").unwrap_err();
        match e {
            GeomError::Field { field, pos, .. } => {
                assert_eq!(field, "b");
                assert_eq!(pos, 9);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            parse_polygon("format=oval, x=0"),
            Err(GeomError::Unsupported { .. })
        ));
    }

    #[test]
    fn seglists() {
        let s =
            parse_seglist("pts={60,-40:60,-160:150,-160:180,-100:150,-40},label=survey").unwrap();
        assert_eq!(s.len(), 5);
        let s2 = parse_seglist("pts={x=1,y=2:x=3,y=4}").unwrap();
        assert_eq!(s2.verts[1], Vertex::new(3.0, 4.0));
        let s3 = parse_seglist("10,-20 : 10,-120 : label,foo").unwrap();
        assert_eq!(s3.len(), 2);
        assert_eq!(s3.obj.label, "foo");
        let s4 = parse_seglist("points: 1,2:3,4").unwrap();
        assert_eq!(s4.len(), 2);
        let z = parse_seglist("zigzag: 0,0,90,100,20,10").unwrap();
        // Start plus vertices at 5, 15, ..., 95 m along the axis.
        assert_eq!(z.len(), 11);
        assert_eq!((z.verts[1].x, z.verts[1].y), (5.0, 10.0));
        assert_eq!((z.verts[2].x, z.verts[2].y), (15.0, -10.0));
    }

    #[test]
    fn bowtie_order() {
        let b =
            parse_seglist("format=bowtie, x=0, y=0, height=20, wid1=5, wid2=10, wid3=15, label=bt")
                .unwrap();
        assert_eq!(b.len(), 10);
        // North-east entry (default): p8 = (-5, -10) first, p3 = (5, 10) last.
        assert_eq!((b.verts[0].x, b.verts[0].y), (-5.0, -10.0));
        assert_eq!((b.verts[9].x, b.verts[9].y), (5.0, 10.0));
        let sw = parse_seglist(
            "format=bowtie, x=0, y=0, height=20, wid1=5, wid2=10, wid3=15, startx=-50, starty=-50",
        )
        .unwrap();
        assert_eq!((sw.verts[0].x, sw.verts[0].y), (5.0, 10.0));
        assert!(parse_seglist("format=bowtie, x=0, y=0, height=20, wid1=5").is_err());
    }

    #[test]
    fn lawnmower_covers_block() {
        let s = parse_seglist(
            "format=lawnmower, x=0, y=0, width=100, height=60, lane_width=20, rows=ns, startx=-100, starty=-100",
        )
        .unwrap();
        // 100/20 + 1 = 6 north-south lanes on x = -50..50, entered at the south-west end.
        assert_eq!(s.len(), 12);
        let v: Vec<(f64, f64)> = s.verts.iter().map(|v| (v.x, v.y)).collect();
        assert_eq!(
            &v[..4],
            &[(-50.0, -30.0), (-50.0, 30.0), (-30.0, 30.0), (-30.0, -30.0)]
        );
        assert_eq!(v[11], (50.0, -30.0));
        for (x, y) in &v {
            assert!(x.abs() <= 50.0 && y.abs() <= 30.0);
        }
        // Rows east-west (the default): 60/20 + 1 = 4 lanes on y = 30..-30.
        let ew = parse_seglist(
            "lawnmower: x=0, y=0, width=100, height=60, swath=20, startx=100, starty=100",
        )
        .unwrap();
        let v: Vec<(f64, f64)> = ew.verts.iter().map(|v| (v.x, v.y)).collect();
        assert_eq!(v.len(), 8);
        assert_eq!(
            &v[..4],
            &[(50.0, 30.0), (-50.0, 30.0), (-50.0, 10.0), (50.0, 10.0)]
        );
    }

    #[test]
    fn points_and_circles() {
        assert_eq!(parse_point("3,4").unwrap(), XYPoint::new(3.0, 4.0));
        assert_eq!(parse_point("3:4").unwrap(), XYPoint::new(3.0, 4.0));
        let p = parse_point("x=1,y=2,shiftx=10,label=foo,vertex_size=5").unwrap();
        assert_eq!((p.x, p.y, p.obj.label.as_str()), (11.0, 2.0, "foo"));
        let p = parse_point("x=1,y=2,z=3,trans=0.5").unwrap();
        assert_eq!((p.z, p.trans), (3.0, 0.5));
        assert_eq!(p.spec(), "x=1,y=2,z=3,trans=0.5");
        let p = parse_point("5,6:label,bar").unwrap();
        assert_eq!((p.x, p.y, p.obj.label.as_str()), (5.0, 6.0, "bar"));
        let e = parse_point("x=1,y=zz").unwrap_err();
        assert!(
            matches!(e, GeomError::Field { ref field, pos: 4, .. } if field == "y"),
            "{e:?}"
        );
        let c = parse_circle("x=1,y=2,radius=30,label=c,edge_color=red").unwrap();
        assert_eq!((c.x, c.y, c.radius), (1.0, 2.0, 30.0));
        assert!(parse_circle("x=1,y=2").is_err());
    }

    #[test]
    fn printed_forms_parse_back() {
        for s in [
            "pts={5,-10},active=false,label=v1_return",
            "pts={12.3,-8.3:-5.9,48.9},label=v1_v2,label_color=white,edge_color=white,time=1234567.89,duration=100",
            "pts={0,0:9,0:0,9},active=false,label=v1_v2",
        ] {
            let sl = parse_seglist(s).unwrap();
            assert_eq!(sl.spec(), s);
        }
        let s = "pts={-3.8,-43.5:-13.8,-53.5:-13.8,-69.5:-3.8,-79.5:12.2,-79.5:22.2,-69.5:22.2,-53.5:12.2,-43.5},label=v1_loiter,edge_color=orange,vertex_color=white,vertex_size=2,edge_size=1";
        assert_eq!(parse_polygon(s).unwrap().spec(), s);
        let s = "x=-12.34,y=40.13,active=true,label=v1_wpt,label_color=khaki,vertex_color=white,vertex_size=5";
        assert_eq!(parse_point(s).unwrap().spec(), s);
    }

    fn arb_obj() -> impl Strategy<Value = ObjectParams> {
        (
            "[a-z][a-z0-9_]{0,8}",
            proptest::option::of("[a-z]{1,8}"),
            proptest::option::of(0u32..20),
            any::<bool>(),
        )
            .prop_map(|(label, color, vsize, active)| ObjectParams {
                label,
                edge_color: color,
                vertex_size: vsize.map(f64::from),
                active: active.then_some(false),
                ..Default::default()
            })
    }

    proptest! {
        #[test]
        fn parsers_never_panic(s in "\\PC{0,80}") {
            let _ = parse_polygon(&s);
            let _ = parse_seglist(&s);
            let _ = parse_point(&s);
            let _ = parse_circle(&s);
        }

        #[test]
        fn parsers_never_panic_on_shaped_input(s in "(pts=\\{|radial:|zigzag:|wedge:|pylon:|rangewedge:|format=(radial|ellipse|lawnmower|wedge|pylon),|[-0-9.,:=xy{}a-z ]){0,12}") {
            let _ = parse_polygon(&s);
            let _ = parse_seglist(&s);
            let _ = parse_point(&s);
            let _ = parse_circle(&s);
        }

        #[test]
        fn seglist_round_trip(pts in proptest::collection::vec((-1e4f64..1e4, -1e4f64..1e4), 1..20), obj in arb_obj()) {
            let mut s = XYSegList::from_points(&pts);
            s.apply_snap(0.1);
            s.obj = obj;
            let spec = s.spec();
            let back = parse_seglist(&spec).unwrap();
            prop_assert_eq!(back.spec(), spec);
            prop_assert_eq!(back.len(), s.len());
        }

        #[test]
        fn radial_round_trip(x in -1e3f64..1e3, y in -1e3f64..1e3, r in 1.0f64..500.0, n in 3u32..40, obj in arb_obj()) {
            let p = XYPolygon::new(radial_vertices(x, y, r, n), obj);
            prop_assert!(p.is_convex());
            let spec = p.spec_prec(6);
            let back = parse_polygon(&spec).unwrap();
            prop_assert_eq!(back.spec_prec(6), spec);
        }

        #[test]
        fn point_round_trip(x in -1e5f64..1e5, y in -1e5f64..1e5, obj in arb_obj()) {
            let mut p = XYPoint::new((x * 100.0).round() / 100.0, (y * 100.0).round() / 100.0);
            p.obj = obj;
            let back = parse_point(&p.spec()).unwrap();
            prop_assert_eq!(back, p);
        }

        #[test]
        fn circle_round_trip(x in -1e5f64..1e5, r in 0.0f64..1e3, obj in arb_obj()) {
            let mut c = XYCircle::new((x * 100.0).round() / 100.0, 1.5, (r * 100.0).round() / 100.0);
            c.obj = obj;
            let back = parse_circle(&c.spec()).unwrap();
            prop_assert_eq!(back, c);
        }
    }
}
