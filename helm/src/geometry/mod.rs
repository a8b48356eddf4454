//! Geometry of the helm: angles, points, segment lists, polygons, circles, their MOOS-IvP
//! string formats (parsed from `.bhv` parameters and posted as `VIEW_*` variables) and the
//! `NODE_REPORT` record.
//!
//! Implements spec §9 (geometry string formats, VIEW_* posts, NODE_REPORT) and the angle
//! "Conventions" at the top of the spec. Pure: no IO, no clock.
//!
//! The object parameters every drawable shares (`label`, colours, `active`, ..., spec §9.5)
//! live here in [`ObjectParams`], together with the number formatting the reference uses
//! for every spec string ([`fmt_num`], MOOS `doubleToStringX`) and the one error type of
//! the module, [`GeomError`].

pub mod angle;
pub mod circle;
pub mod format;
pub mod node_report;
pub mod point;
pub mod polygon;
pub mod seglist;

pub use circle::XYCircle;
pub use node_report::NodeReport;
pub use point::XYPoint;
pub use polygon::XYPolygon;
pub use seglist::{Vertex, XYSegList};

/// Errors of the geometry parsers. Every variant names what was being parsed, the field at
/// fault and its byte position in the input string.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeomError {
    /// A field is malformed, out of range or not allowed in this format.
    #[error("{what}: field `{field}` at byte {pos}: {reason}")]
    Field {
        /// The kind of object being parsed (`polygon`, `seglist`, `point`, ...).
        what: &'static str,
        /// The field (parameter name, or the raw text when it has no name).
        field: String,
        /// Byte offset of the field in the input.
        pos: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A mandatory field is absent.
    #[error("{what}: missing mandatory field `{field}`")]
    Missing {
        /// The kind of object being parsed.
        what: &'static str,
        /// The missing field.
        field: &'static str,
    },
    /// The vertices parsed but do not form a convex polygon (the reference then yields an
    /// inactive null polygon carrying the label).
    #[error("polygon `{label}` is not convex")]
    NotConvex {
        /// The label given in the spec, possibly empty.
        label: String,
    },
    /// The string uses a format of the reference that this implementation does not build.
    #[error("{what}: format `{format}` is not supported")]
    Unsupported {
        /// The kind of object being parsed.
        what: &'static str,
        /// The format name.
        format: String,
    },
    /// The input is empty (or only blanks).
    #[error("{what}: empty specification")]
    Empty {
        /// The kind of object being parsed.
        what: &'static str,
    },
}

/// Format a number as the reference's `doubleToStringX(val, prec)`: fixed notation with at
/// most `prec` decimals, trailing zeros (and a trailing dot) removed, `-0` printed as `0`.
pub fn fmt_num(val: f64, prec: usize) -> String {
    if !val.is_finite() {
        return format!("{val}");
    }
    let mut s = format!("{val:.prec$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Parse a decimal number as the reference's `isNumber` + `atof` accept it: optional sign,
/// digits with at most one dot, optional exponent; blanks around it allowed. `inf`/`nan`
/// and hexadecimal forms are rejected.
pub fn parse_num(s: &str) -> Option<f64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    let ok = t
        .chars()
        .all(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'));
    if !ok || !t.chars().any(|c| c.is_ascii_digit()) {
        return None;
    }
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Round `val` to the nearest multiple of `step` (the reference's `snapToStep`); a
/// non-positive step leaves the value unchanged.
pub fn snap_to_step(val: f64, step: f64) -> f64 {
    if step <= 0.0 || !step.is_finite() {
        return val;
    }
    let snapped = (val / step).round() * step;
    // Keep the representation short: e.g. 0.1*3 -> 0.30000000000000004.
    let decimals = (-step.log10()).ceil().max(0.0) as i32 + 1;
    let scale = 10f64.powi(decimals.min(12));
    (snapped * scale).round() / scale
}

/// Split `s` on `sep`, ignoring separators inside `{...}` braces or `"..."` quotes (the
/// reference's `parseStringQ`). Returns each piece with its byte offset in `s`.
pub fn split_top(s: &str, sep: char) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut depth: usize = 0;
    let mut quoted = false;
    let mut start = 0;
    for (i, c) in s.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '{' if !quoted => depth += 1,
            '}' if !quoted => depth = depth.saturating_sub(1),
            c if c == sep && !quoted && depth == 0 => {
                out.push((start, &s[start..i]));
                start = i + c.len_utf8();
            }
            _ => {}
        }
    }
    out.push((start, &s[start..]));
    out
}

/// Split `field` at the first `=` into a trimmed `(key, value)`; `value` is `None` when the
/// field has no `=`.
pub fn key_value(field: &str) -> (&str, Option<&str>) {
    match field.find('=') {
        Some(i) => (field[..i].trim(), Some(field[i + 1..].trim())),
        None => (field.trim(), None),
    }
}

/// True for the reference's boolean words (`true`/`false`, any case).
pub fn is_boolean(s: &str) -> bool {
    s.eq_ignore_ascii_case("true") || s.eq_ignore_ascii_case("false")
}

/// The drawing parameters common to every XY object (spec §9.5, `XYObject`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectParams {
    /// `label=`: viewers match drawings by label.
    pub label: String,
    /// `msg=`.
    pub msg: String,
    /// `source=`.
    pub source: String,
    /// `vsource=`.
    pub vsource: String,
    /// `id=`.
    pub id: String,
    /// `type=` (deprecated; kept, never printed).
    pub kind: String,
    /// `active=`: `Some(false)` erases a drawing; `Some(true)` is an explicit
    /// `active=true` (printed, as the reference prints it when a caller asks for it);
    /// `None` means unspecified (active, not printed).
    pub active: Option<bool>,
    /// `time=` (seconds).
    pub time: Option<f64>,
    /// `duration=`/`dur=` (seconds, -1 = forever).
    pub duration: Option<f64>,
    /// `vertex_size=` (≥ 0).
    pub vertex_size: Option<f64>,
    /// `edge_size=` (≥ 0).
    pub edge_size: Option<f64>,
    /// `label_color=`.
    pub label_color: Option<String>,
    /// `edge_color=`.
    pub edge_color: Option<String>,
    /// `vertex_color=`.
    pub vertex_color: Option<String>,
    /// `fill_color=`.
    pub fill_color: Option<String>,
    /// `fill_transparency=` (clipped to `[0, 1]`).
    pub fill_transparency: Option<f64>,
}

impl ObjectParams {
    /// Whether the object is active (drawn).
    pub fn active(&self) -> bool {
        self.active != Some(false)
    }

    /// Apply one `param=value` pair as the reference's `XYObject::set_param` does.
    /// Returns `Ok(false)` when `param` is not an object parameter, and an error message
    /// when it is one but the value is unusable.
    pub fn set_param(&mut self, param: &str, value: &str) -> Result<bool, String> {
        let num = |v: &str| parse_num(v).ok_or_else(|| format!("`{v}` is not a number"));
        let color = |v: &str| {
            let v = v.trim();
            if v.is_empty() {
                Err("empty colour".to_string())
            } else {
                Ok(Some(v.to_string()))
            }
        };
        match param {
            "label" => self.label = value.to_string(),
            "msg" => self.msg = value.to_string(),
            "source" => self.source = value.to_string(),
            "vsource" => self.vsource = value.to_string(),
            "id" => self.id = value.to_string(),
            "type" => self.kind = value.to_string(),
            "active" => {
                if !is_boolean(value) {
                    return Err(format!("`{value}` is not true/false"));
                }
                self.active = Some(value.eq_ignore_ascii_case("true"));
            }
            "time" => self.time = Some(num(value)?),
            "duration" | "dur" => {
                let d = num(value)?;
                self.duration = Some(if d < 0.0 { -1.0 } else { d });
            }
            "vertex_size" => {
                let v = num(value)?;
                if v >= 0.0 {
                    self.vertex_size = Some(v);
                }
            }
            "edge_size" => {
                let v = num(value)?;
                if v >= 0.0 {
                    self.edge_size = Some(v);
                }
            }
            "vertex_color" => self.vertex_color = color(value)?,
            "edge_color" => self.edge_color = color(value)?,
            "label_color" => self.label_color = color(value)?,
            "fill_color" => self.fill_color = color(value)?,
            "fill_transparency" => self.fill_transparency = Some(num(value)?.clamp(0.0, 1.0)),
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// The object part of a spec string in the reference's order: `active=` (the forced
    /// state, else the stored one), `label`, `msg`, `source`, `vsource`, `id`, colours (label, edge,
    /// vertex, fill), `time`, `duration`, `vertex_size`, `edge_size`, `fill_transparency`.
    pub fn spec(&self, force_active: Option<bool>) -> String {
        let mut parts: Vec<String> = Vec::new();
        match force_active {
            Some(true) => parts.push("active=true".into()),
            Some(false) => parts.push("active=false".into()),
            None => match self.active {
                Some(true) => parts.push("active=true".into()),
                Some(false) => parts.push("active=false".into()),
                None => {}
            },
        }
        let mut push_str = |k: &str, v: &str| {
            if !v.is_empty() {
                parts.push(format!("{k}={v}"));
            }
        };
        push_str("label", &self.label);
        push_str("msg", &self.msg);
        push_str("source", &self.source);
        push_str("vsource", &self.vsource);
        push_str("id", &self.id);
        for (k, v) in [
            ("label_color", &self.label_color),
            ("edge_color", &self.edge_color),
            ("vertex_color", &self.vertex_color),
            ("fill_color", &self.fill_color),
        ] {
            if let Some(c) = v {
                parts.push(format!("{k}={}", c.replace(',', ":")));
            }
        }
        if let Some(t) = self.time {
            parts.push(format!("time={}", fmt_num(t, 2)));
        }
        if let Some(d) = self.duration {
            parts.push(format!("duration={}", fmt_num(d, 2)));
        }
        if let Some(v) = self.vertex_size {
            parts.push(format!("vertex_size={}", fmt_num(v, 1)));
        }
        if let Some(v) = self.edge_size {
            parts.push(format!("edge_size={}", fmt_num(v, 1)));
        }
        if let Some(v) = self.fill_transparency {
            parts.push(format!("fill_transparency={}", fmt_num(v, 2)));
        }
        parts.join(",")
    }
}

/// Join a geometry part and an object-params part with a comma, skipping empty parts.
pub(crate) fn join_spec(geom: String, obj: String) -> String {
    match (geom.is_empty(), obj.is_empty()) {
        (_, true) => geom,
        (true, false) => obj,
        (false, false) => format!("{geom},{obj}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_format_matches_reference() {
        assert_eq!(fmt_num(1.0, 2), "1");
        assert_eq!(fmt_num(-15.894, 2), "-15.89");
        assert_eq!(fmt_num(-0.001, 2), "0");
        assert_eq!(fmt_num(103.25, 1), "103.2");
        assert_eq!(fmt_num(100.0, 0), "100");
        assert_eq!(fmt_num(43.82446498, 8), "43.82446498");
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_num(" -3.5 "), Some(-3.5));
        assert_eq!(parse_num("1e3"), Some(1000.0));
        assert_eq!(parse_num("inf"), None);
        assert_eq!(parse_num("abc"), None);
        assert_eq!(parse_num(""), None);
        assert_eq!(parse_num("."), None);
        assert_eq!(snap_to_step(12.34, 0.5), 12.5);
        assert_eq!(snap_to_step(0.30000000001, 0.1), 0.3);
    }

    #[test]
    fn splitting() {
        let v = split_top("pts={1,2:3,4},label=a", ',');
        assert_eq!(v, vec![(0, "pts={1,2:3,4}"), (14, "label=a")]);
        let v = split_top("a=\"x,y\",b", ',');
        assert_eq!(v.len(), 2);
    }

    #[test]
    fn object_spec_order() {
        let mut o = ObjectParams::default();
        for (k, v) in [
            ("vertex_size", "3"),
            ("vertex_color", "dodger_blue"),
            ("edge_size", "1"),
            ("edge_color", "white"),
            ("label_color", "white"),
            ("label", "v1_path"),
        ] {
            assert_eq!(o.set_param(k, v), Ok(true));
        }
        assert_eq!(
            o.spec(None),
            "label=v1_path,label_color=white,edge_color=white,\
             vertex_color=dodger_blue,vertex_size=3,edge_size=1"
        );
        assert_eq!(o.set_param("bogus", "1"), Ok(false));
        assert!(o.set_param("active", "maybe").is_err());
        o.set_param("active", "FALSE").unwrap();
        assert!(o.spec(None).starts_with("active=false,label="));
    }
}
