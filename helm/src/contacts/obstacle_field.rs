//! A fixed obstacle field for simulations (the subset of uFldObstacleSim that
//! `backseat sim` needs, spec §8.8.5): convex polygons read from an obstacle file,
//! posted as `GIVEN_OBSTACLE` (what the shoreside bridges to the vehicles),
//! `KNOWN_OBSTACLE` and `VIEW_POLYGON`.
//!
//! The obstacle file has `poly = <polygon spec with label>` lines (a spec without a
//! label gets `ob_<n>`), an optional `region = <spec>` drawn when `draw_region` is on,
//! and the generator lines of uFldObstacleSim (`min_range`, `min_size`, ...), which a
//! fixed field ignores; `//` and `#` start comments.
//!
//! The posts go out at the first tick, whenever `OBM_CONNECT` or `PMV_CONNECT` arrives
//! and every `refresh_interval` seconds (default 10). Durations: with
//! `min_duration`/`max_duration` each obstacle gets a duration drawn between them (a
//! seeded generator; both equal for a fixed one); without them the posts carry
//! `duration=<3 × refresh_interval>` — a choice of ours, so that an obstacle manager
//! with its default `given_max_duration` (60 s, which refuses given obstacles without a
//! duration) accepts them, and they never expire while the field keeps posting.
//! Not built: `post_points` (sensed boundary points), resets and regeneration.

use crate::build::SplitMix64;
use crate::engine::Post;
use crate::geometry::format::parse_polygon;
use crate::geometry::{fmt_num, XYPolygon};

/// Why an obstacle file or configuration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// A polygon line does not parse or is not convex.
    #[error("line {line}: {msg}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

/// The obstacle field (see the module doc).
#[derive(Debug, Clone)]
pub struct ObstacleField {
    obstacles: Vec<XYPolygon>,
    durations: Vec<Option<f64>>,
    region: Option<XYPolygon>,
    refresh_interval: f64,
    min_duration: Option<f64>,
    max_duration: Option<f64>,
    draw_region: bool,
    poly_color: (String, String, String),
    last_post: Option<f64>,
    pending: bool,
    seed: u64,
}

impl ObstacleField {
    /// A field from an obstacle file's text.
    pub fn parse(text: &str) -> Result<ObstacleField, FieldError> {
        let mut f = ObstacleField {
            obstacles: Vec::new(),
            durations: Vec::new(),
            region: None,
            refresh_interval: 10.0,
            min_duration: None,
            max_duration: None,
            draw_region: true,
            poly_color: ("gray50".into(), "white".into(), "gray40".into()),
            last_post: None,
            pending: true,
            seed: 1,
        };
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split("//").next().unwrap_or("").trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |msg: String| FieldError::Line { line: i + 1, msg };
            let (key, value) = match line.split_once('=') {
                Some((k, v)) if !k.contains(['{', ':', ',']) && k.trim() != "pts" => {
                    (k.trim().to_lowercase(), v.trim())
                }
                _ => ("poly".to_string(), line),
            };
            match key.as_str() {
                "poly" | "polygon" | "obstacle" => {
                    let mut p = parse_polygon(value).map_err(|e| bad(e.to_string()))?;
                    if !p.is_convex() {
                        return Err(bad("the obstacle is not convex".into()));
                    }
                    if p.obj.label.is_empty() {
                        p.obj.label = format!("ob_{}", f.obstacles.len());
                    }
                    f.obstacles.push(p);
                }
                "region" => {
                    let p = parse_polygon(value).map_err(|e| bad(e.to_string()))?;
                    f.region = Some(p);
                }
                _ => {}
            }
        }
        f.durations = vec![None; f.obstacles.len()];
        Ok(f)
    }

    /// Applies the uFldObstacleSim configuration lines; returns warnings for lines it
    /// does not take (`obstacle_file` is the caller's to read).
    pub fn configure(&mut self, lines: &[(String, String)], seed: u64) -> Vec<String> {
        let mut w = Vec::new();
        self.seed = seed;
        for (k, v) in lines {
            let v = v.trim();
            let num = crate::behaviors::parse_num(v);
            match k.to_lowercase().as_str() {
                "obstacle_file" | "apptick" | "commstick" | "app_logging" => {}
                "refresh_interval" => match num {
                    Some(d) if d > 0.0 => self.refresh_interval = d,
                    _ => w.push(format!("{k}={v}: expected a positive number")),
                },
                "min_duration" => self.min_duration = num.filter(|d| *d >= 0.0),
                "max_duration" => self.max_duration = num.filter(|d| *d >= 0.0),
                "draw_region" => self.draw_region = crate::behaviors::parse_bool(v).unwrap_or(true),
                "poly_edge_color" => self.poly_color.0 = v.to_string(),
                "poly_vert_color" | "poly_vertex_color" => self.poly_color.1 = v.to_string(),
                "poly_fill_color" => self.poly_color.2 = v.to_string(),
                "post_points" if crate::behaviors::parse_bool(v) == Some(true) => {
                    w.push("post_points (sensed points) is not simulated; posting polygons".into())
                }
                other => w.push(format!("{other}: not simulated")),
            }
        }
        let mut rng = SplitMix64::new(self.seed);
        self.durations = (0..self.obstacles.len())
            .map(|_| match (self.min_duration, self.max_duration) {
                (Some(a), Some(b)) if b >= a => Some(a + rng.u01() * (b - a)),
                (Some(a), None) | (None, Some(a)) => Some(a),
                _ => None,
            })
            .collect();
        w
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[XYPolygon] {
        &self.obstacles
    }

    /// Mail: `OBM_CONNECT` / `PMV_CONNECT` ask for a fresh post.
    pub fn on_mail(&mut self, var: &str) {
        if var == "OBM_CONNECT" || var == "PMV_CONNECT" {
            self.pending = true;
        }
    }

    fn spec(&self, p: &XYPolygon, duration: Option<f64>) -> String {
        let pts: Vec<String> = p
            .vertices()
            .iter()
            .map(|v| format!("{},{}", fmt_num(v.x, 2), fmt_num(v.y, 2)))
            .collect();
        let d = duration.unwrap_or(3.0 * self.refresh_interval);
        format!(
            "pts={{{}}},label={},duration={}",
            pts.join(":"),
            p.obj.label,
            fmt_num(d, 2)
        )
    }

    /// One tick at `now`: the field's posts when due.
    pub fn tick(&mut self, now: f64) -> Vec<Post> {
        let due = self.pending
            || self
                .last_post
                .is_none_or(|t| now - t >= self.refresh_interval);
        if !due {
            return Vec::new();
        }
        self.pending = false;
        self.last_post = Some(now);
        let mut out = Vec::new();
        if let (true, Some(r)) = (self.draw_region, &self.region) {
            let mut r = r.clone();
            if r.obj.label.is_empty() {
                r.obj.label = "obstacle_region".into();
            }
            r.obj.edge_color.get_or_insert_with(|| "gray40".into());
            out.push(Post::new("VIEW_POLYGON", r.spec()));
        }
        for (p, d) in self.obstacles.iter().zip(&self.durations) {
            let mut v = p.clone();
            v.obj.edge_color = Some(self.poly_color.0.clone());
            v.obj.vertex_color = Some(self.poly_color.1.clone());
            v.obj.fill_color = Some(self.poly_color.2.clone());
            v.obj.fill_transparency = Some(0.3);
            out.push(Post::new("VIEW_POLYGON", v.spec()));
            let s = self.spec(p, *d);
            out.push(Post::new("KNOWN_OBSTACLE", s.clone()));
            out.push(Post::new("GIVEN_OBSTACLE", s));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::Value;

    const FILE: &str =
        "// obstacles\nregion = pts={-50,-40:180,-40:180,-150:-50,-150}\nmin_range = 2\n\
        poly = pts={50,-100:50,-120:80,-120:80,-100},label=one\npts={100,-60:110,-60:110,-70}\n";

    #[test]
    fn loads_and_posts() {
        let mut f = ObstacleField::parse(FILE).unwrap();
        assert_eq!(f.obstacles().len(), 2);
        assert_eq!(f.obstacles()[1].obj.label, "ob_1");
        let w = f.configure(
            &[
                ("refresh_interval".into(), "5".into()),
                ("bogus".into(), "1".into()),
            ],
            3,
        );
        assert_eq!(w.len(), 1);
        let o = f.tick(0.0);
        let given: Vec<&Value> = o
            .iter()
            .filter(|p| p.var == "GIVEN_OBSTACLE")
            .map(|p| &p.value)
            .collect();
        assert_eq!(
            given[0],
            &Value::Str("pts={50,-100:50,-120:80,-120:80,-100},label=one,duration=15".into())
        );
        assert_eq!(o.iter().filter(|p| p.var == "VIEW_POLYGON").count(), 3);
        assert!(f.tick(4.0).is_empty());
        f.on_mail("OBM_CONNECT");
        assert!(!f.tick(4.5).is_empty());
        assert!(!f.tick(9.5).is_empty());
        let mut g = ObstacleField::parse(FILE).unwrap();
        g.configure(
            &[
                ("min_duration".into(), "20".into()),
                ("max_duration".into(), "40".into()),
            ],
            3,
        );
        let o = g.tick(0.0);
        let Some(Value::Str(s)) = o
            .iter()
            .find(|p| p.var == "KNOWN_OBSTACLE")
            .map(|p| &p.value)
        else {
            panic!()
        };
        let d: f64 = s.rsplit("duration=").next().unwrap().parse().unwrap();
        assert!((20.0..=40.0).contains(&d));
    }

    #[test]
    fn bad_files() {
        assert!(matches!(
            ObstacleField::parse("poly = pts={0,0:10,10:10,0:0,10}"),
            Err(FieldError::Line { line: 1, .. })
        ));
        assert!(ObstacleField::parse("poly = nonsense").is_err());
    }
}
