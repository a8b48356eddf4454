//! What the map draws, parsed on the server from the bus's text (spec §9): the `VIEW_*`
//! geometry posts and `NODE_REPORT(_LOCAL)`, turned into the small JSON objects the page
//! renders (so the page holds no copy of the MOOS-IvP string formats).
//!
//! Polygons, segment lists, points and circles use the helm's own parsers
//! ([`backseat_helm::geometry::format`], §9.1–§9.4) and node reports
//! [`NodeReport::parse`] (§9.6). The helm posts no markers or arrows, so their two formats
//! (pMarineViewer's `XYMarker`: `x=,y=,type=,color=,width=,...` and `XYArrow`:
//! `ctrx=,ctry=,ang=,bwid=,blen=,hwid=,hlen=,...`) are parsed here, over the helm's
//! field splitter and object parameters (§9.5). Every parser returns an error, never
//! panics (proptests below).
//!
//! Semantics kept from pMarineViewer: drawings are matched by label per vehicle and kind
//! (a new post with the label replaces the old one, `active=false` erases it); unlabelled
//! drawings accumulate; a drawing with `duration` > 0 expires `duration` seconds after its
//! `time` (the post's time when it carries none). A polygon that is not convex is drawn
//! by nobody: the reference makes it an inactive polygon with its label, so it erases.

use backseat_helm::geometry::format::{parse_circle, parse_point, parse_polygon, parse_seglist};
use backseat_helm::geometry::{
    key_value, parse_num, split_top, GeomError, NodeReport, ObjectParams,
};
use serde::Serialize;

/// Errors of the drawing parsers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// A helm geometry parser refused the text.
    #[error("{var}: {source}")]
    Geom {
        /// The variable (`VIEW_POLYGON`, ...).
        var: &'static str,
        /// Why.
        source: GeomError,
    },
    /// A marker or arrow field.
    #[error("{var}: field `{field}`: {reason}")]
    Field {
        /// The variable.
        var: &'static str,
        /// The field as written.
        field: String,
        /// Why.
        reason: String,
    },
}

/// The kinds of drawing, one per `VIEW_*` variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// `VIEW_POLYGON`.
    Polygon,
    /// `VIEW_SEGLIST`.
    Seglist,
    /// `VIEW_POINT`.
    Point,
    /// `VIEW_CIRCLE`.
    Circle,
    /// `VIEW_MARKER`.
    Marker,
    /// `VIEW_ARROW`.
    Arrow,
}

impl Kind {
    /// The kind drawn from variable `name`, if it is a `VIEW_*` we draw.
    pub fn of_var(name: &str) -> Option<Kind> {
        Some(match name {
            "VIEW_POLYGON" => Kind::Polygon,
            "VIEW_SEGLIST" => Kind::Seglist,
            "VIEW_POINT" => Kind::Point,
            "VIEW_CIRCLE" => Kind::Circle,
            "VIEW_MARKER" => Kind::Marker,
            "VIEW_ARROW" => Kind::Arrow,
            _ => return None,
        })
    }

    /// Its variable.
    pub fn var(self) -> &'static str {
        match self {
            Kind::Polygon => "VIEW_POLYGON",
            Kind::Seglist => "VIEW_SEGLIST",
            Kind::Point => "VIEW_POINT",
            Kind::Circle => "VIEW_CIRCLE",
            Kind::Marker => "VIEW_MARKER",
            Kind::Arrow => "VIEW_ARROW",
        }
    }

    /// Its name in the feed (`polygon`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Polygon => "polygon",
            Kind::Seglist => "seglist",
            Kind::Point => "point",
            Kind::Circle => "circle",
            Kind::Marker => "marker",
            Kind::Arrow => "arrow",
        }
    }
}

/// The geometry of a drawing, in local metres (x east, y north).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Geometry {
    /// Polygon or segment list vertices.
    Path {
        /// `[x, y]` vertices.
        pts: Vec<[f64; 2]>,
    },
    /// A point.
    Point {
        /// x.
        x: f64,
        /// y.
        y: f64,
    },
    /// A circle.
    Circle {
        /// Centre x.
        x: f64,
        /// Centre y.
        y: f64,
        /// Radius, metres.
        r: f64,
    },
    /// A marker.
    Marker {
        /// x.
        x: f64,
        /// y.
        y: f64,
        /// `type` (circle, square, diamond, triangle, efield, gateway, ...).
        mtype: String,
        /// `width`/`scale`, metres.
        width: f64,
        /// `color`/`primary_color`.
        color: Option<String>,
        /// `secondary_color`.
        color2: Option<String>,
    },
    /// An arrow: base centre, angle (degrees clockwise from north) and sizes (metres).
    Arrow {
        /// Base centre x.
        x: f64,
        /// Base centre y.
        y: f64,
        /// Heading of the arrow.
        ang: f64,
        /// Base width.
        bwid: f64,
        /// Base length.
        blen: f64,
        /// Head width.
        hwid: f64,
        /// Head length.
        hlen: f64,
    },
}

/// The drawing parameters the page uses (spec §9.5).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Style {
    /// `label`.
    pub label: String,
    /// `msg` (drawn instead of the label when set).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub msg: String,
    /// `edge_color`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_color: Option<String>,
    /// `vertex_color`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertex_color: Option<String>,
    /// `label_color`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label_color: Option<String>,
    /// `fill_color`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fill_color: Option<String>,
    /// `fill_transparency` (0..1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fill_transparency: Option<f64>,
    /// `vertex_size`, pixels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertex_size: Option<f64>,
    /// `edge_size`, pixels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_size: Option<f64>,
}

/// A parsed drawing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shape {
    /// Its kind.
    pub kind: Kind,
    /// Where.
    #[serde(flatten)]
    pub geom: Geometry,
    /// How.
    #[serde(flatten)]
    pub style: Style,
    /// Drawn (`false`: erases the drawing with its label).
    #[serde(skip)]
    pub active: bool,
    /// `time=`, seconds (MOOS time), if given.
    #[serde(skip)]
    pub time: Option<f64>,
    /// `duration=`, seconds (≤ 0 or absent: forever).
    #[serde(skip)]
    pub duration: Option<f64>,
}

impl Shape {
    /// When the drawing expires, for a post made at `posted` (MOOS seconds).
    pub fn expires_at(&self, posted: f64) -> Option<f64> {
        match self.duration {
            Some(d) if d > 0.0 => Some(self.time.unwrap_or(posted) + d),
            _ => None,
        }
    }
}

fn style(o: &ObjectParams) -> Style {
    Style {
        label: o.label.clone(),
        msg: o.msg.clone(),
        edge_color: o.edge_color.clone(),
        vertex_color: o.vertex_color.clone(),
        label_color: o.label_color.clone(),
        fill_color: o.fill_color.clone(),
        fill_transparency: o.fill_transparency,
        vertex_size: o.vertex_size,
        edge_size: o.edge_size,
    }
}

fn shape(kind: Kind, geom: Geometry, o: &ObjectParams) -> Shape {
    Shape {
        kind,
        geom,
        style: style(o),
        active: o.active(),
        time: o.time,
        duration: o.duration,
    }
}

/// Parse the value of a `VIEW_*` variable of kind `kind`.
pub fn parse(kind: Kind, text: &str) -> Result<Shape, ShapeError> {
    let geom = |source| ShapeError::Geom {
        var: kind.var(),
        source,
    };
    match kind {
        Kind::Polygon => match parse_polygon(text) {
            Ok(p) => {
                let pts = p.vertices().iter().map(|v| [v.x, v.y]).collect();
                Ok(shape(kind, Geometry::Path { pts }, &p.obj))
            }
            // The reference's inactive polygon with the label: it erases.
            Err(GeomError::NotConvex { label }) => Ok(Shape {
                kind,
                geom: Geometry::Path { pts: Vec::new() },
                style: Style {
                    label,
                    ..Style::default()
                },
                active: false,
                time: None,
                duration: None,
            }),
            Err(e) => Err(geom(e)),
        },
        Kind::Seglist => {
            let s = parse_seglist(text).map_err(geom)?;
            let pts = s.verts.iter().map(|v| [v.x, v.y]).collect();
            Ok(shape(kind, Geometry::Path { pts }, &s.obj))
        }
        Kind::Point => {
            let p = parse_point(text).map_err(geom)?;
            Ok(shape(kind, Geometry::Point { x: p.x, y: p.y }, &p.obj))
        }
        Kind::Circle => {
            let c = parse_circle(text).map_err(geom)?;
            Ok(shape(
                kind,
                Geometry::Circle {
                    x: c.x,
                    y: c.y,
                    r: c.radius,
                },
                &c.obj,
            ))
        }
        Kind::Marker => parse_marker(text),
        Kind::Arrow => parse_arrow(text),
    }
}

fn field_err(var: &'static str, field: &str, reason: impl Into<String>) -> ShapeError {
    ShapeError::Field {
        var,
        field: field.to_string(),
        reason: reason.into(),
    }
}

fn number(var: &'static str, field: &str, v: &str) -> Result<f64, ShapeError> {
    parse_num(v)
        .filter(|x| x.is_finite())
        .ok_or_else(|| field_err(var, field, format!("`{v}` is not a number")))
}

/// `VIEW_MARKER`: `x=4,y=2,type=square,label=base,color=white,width=5`.
fn parse_marker(text: &str) -> Result<Shape, ShapeError> {
    const V: &str = "VIEW_MARKER";
    let (mut x, mut y) = (None, None);
    let mut width = 5.0;
    let mut mtype = String::from("circle");
    let (mut color, mut color2) = (None, None);
    let mut obj = ObjectParams::default();
    for (_, f) in split_top(text.trim(), ',') {
        let f = f.trim();
        if f.is_empty() {
            continue;
        }
        let (k, v) = key_value(f);
        let k = k.trim().to_ascii_lowercase();
        let v = v.unwrap_or("").trim();
        match k.as_str() {
            "x" | "xpos" => x = Some(number(V, f, v)?),
            "y" | "ypos" => y = Some(number(V, f, v)?),
            "width" | "scale" => width = number(V, f, v)?.max(0.0),
            "range" => {
                number(V, f, v)?;
            }
            "type" => mtype = v.to_string(),
            "color" | "primary_color" => color = Some(v.to_string()),
            "secondary_color" => color2 = Some(v.to_string()),
            "colors" => {
                let (a, b) = v.split_once(':').unwrap_or((v, ""));
                color = Some(a.to_string()).filter(|s| !s.is_empty());
                color2 = Some(b.to_string()).filter(|s| !s.is_empty());
            }
            _ => match obj.set_param(&k, v) {
                Ok(true) => {}
                // The reference ignores parameters it does not know.
                Ok(false) => {}
                Err(reason) => return Err(field_err(V, f, reason)),
            },
        }
    }
    let (Some(x), Some(y)) = (x, y) else {
        return Err(field_err(V, text, "needs x and y"));
    };
    Ok(shape(
        Kind::Marker,
        Geometry::Marker {
            x,
            y,
            mtype,
            width,
            color,
            color2,
        },
        &obj,
    ))
}

/// `VIEW_ARROW`: `ctrx=,ctry=,ang=,bwid=,blen=,hwid=,hlen=` plus object parameters; an
/// unknown parameter or a non-positive size makes the reference's null arrow (an error).
fn parse_arrow(text: &str) -> Result<Shape, ShapeError> {
    const V: &str = "VIEW_ARROW";
    let (mut x, mut y, mut ang) = (0.0, 0.0, 0.0);
    let (mut bwid, mut blen, mut hwid, mut hlen) = (5.0, 20.0, 10.0, 10.0);
    let mut obj = ObjectParams {
        fill_color: Some("yellow".into()),
        fill_transparency: Some(0.2),
        ..ObjectParams::default()
    };
    for (_, f) in split_top(text.trim(), ',') {
        let f = f.trim();
        if f.is_empty() {
            continue;
        }
        let (k, v) = key_value(f);
        let k = k.trim().to_ascii_lowercase();
        let v = v.unwrap_or("").trim();
        let positive = |n: f64| {
            if n > 0.0 {
                Ok(n)
            } else {
                Err(field_err(V, f, "must be > 0"))
            }
        };
        match k.as_str() {
            "ctrx" => x = number(V, f, v)?,
            "ctry" => y = number(V, f, v)?,
            "ang" => ang = number(V, f, v)?.rem_euclid(360.0),
            "bwid" => bwid = positive(number(V, f, v)?)?,
            "blen" => blen = positive(number(V, f, v)?)?,
            "hwid" => hwid = positive(number(V, f, v)?)?,
            "hlen" => hlen = positive(number(V, f, v)?)?,
            _ => match obj.set_param(&k, v) {
                Ok(true) => {}
                Ok(false) => return Err(field_err(V, f, "unknown parameter")),
                Err(reason) => return Err(field_err(V, f, reason)),
            },
        }
    }
    Ok(shape(
        Kind::Arrow,
        Geometry::Arrow {
            x,
            y,
            ang,
            bwid,
            blen,
            hwid,
            hlen,
        },
        &obj,
    ))
}

/// A vehicle as the page draws it, from a node report (spec §9.6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Node {
    /// `NAME`.
    pub name: String,
    /// x, metres east.
    pub x: f64,
    /// y, metres north.
    pub y: f64,
    /// `HDG`, degrees.
    pub hdg: f64,
    /// `SPD`, m/s.
    pub spd: f64,
    /// `DEP`, metres.
    pub dep: f64,
    /// `TYPE`.
    #[serde(rename = "type")]
    pub vtype: String,
    /// `COLOR`.
    pub color: String,
    /// `MODE` (helm state or mode summary).
    pub mode: String,
    /// `ALLSTOP`.
    pub allstop: String,
    /// `LENGTH`, metres.
    pub length: f64,
    /// `TIME`.
    pub time: f64,
}

/// A node report that can be drawn: it must have NAME and X/Y (or LAT/LON and a datum
/// to place them with).
pub fn parse_node(text: &str, datum: Option<&crate::geodesy::Geodesy>) -> Result<Node, ShapeError> {
    let r = NodeReport::parse(text).map_err(|source| ShapeError::Geom {
        var: "NODE_REPORT",
        source,
    })?;
    let missing = |what: &str| field_err("NODE_REPORT", text, format!("no {what}"));
    if r.name.is_empty() {
        return Err(missing("NAME"));
    }
    let (x, y) = match (r.x, r.y, r.lat, r.lon, datum) {
        (Some(x), Some(y), ..) => (x, y),
        (_, _, Some(lat), Some(lon), Some(g)) => g.latlon_to_local(lat, lon),
        _ => return Err(missing("X/Y")),
    };
    if !(x.is_finite() && y.is_finite()) {
        return Err(missing("finite X/Y"));
    }
    Ok(Node {
        name: r.name,
        x,
        y,
        hdg: r.hdg.unwrap_or(0.0),
        spd: r.spd.unwrap_or(0.0),
        dep: r.dep.unwrap_or(0.0),
        vtype: if r.vtype.is_empty() {
            "ship".into()
        } else {
            r.vtype
        },
        color: r.color,
        mode: r.mode,
        allstop: r.allstop,
        length: r.length.unwrap_or(4.0),
        time: r.time.unwrap_or(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn helm_posts_parse() {
        let s = parse(
            Kind::Seglist,
            "pts={60,-40:60,-160:150,-160:180,-100:150,-40},label=alpha_waypt_survey,vertex_color=dodger_blue,edge_color=white",
        )
        .unwrap();
        assert_eq!(s.style.label, "alpha_waypt_survey");
        assert!(s.active);
        assert_eq!(
            s.geom,
            Geometry::Path {
                pts: vec![
                    [60.0, -40.0],
                    [60.0, -160.0],
                    [150.0, -160.0],
                    [180.0, -100.0],
                    [150.0, -40.0]
                ]
            }
        );
        let j = serde_json::to_value(&s).unwrap();
        assert_eq!(j["kind"], "seglist");
        assert_eq!(j["edge_color"], "white");
        assert_eq!(j["pts"][4][0], 150.0);
        let p = parse(Kind::Point, "x=0,y=0,active=false,label=wpt").unwrap();
        assert!(!p.active);
        let c = parse(
            Kind::Circle,
            "x=5,y=6,radius=10,label=c,duration=3,time=100",
        )
        .unwrap();
        assert_eq!(c.expires_at(50.0), Some(103.0));
        assert_eq!(
            c.geom,
            Geometry::Circle {
                x: 5.0,
                y: 6.0,
                r: 10.0
            }
        );
        let p = parse(
            Kind::Polygon,
            "pts={0,0:10,0:10,10:0,10},label=box,duration=5",
        )
        .unwrap();
        assert_eq!(p.expires_at(7.0), Some(12.0));
        // Not convex: erases the label, as the reference's null polygon does.
        let n = parse(Kind::Polygon, "pts={0,0:10,0:5,1:10,10:0,10},label=bad").unwrap();
        assert!(!n.active);
        assert_eq!(n.style.label, "bad");
        assert!(parse(Kind::Point, "nonsense").is_err());
    }

    #[test]
    fn markers_and_arrows() {
        let m = parse(
            Kind::Marker,
            "x=4,y=2,type=square,label=base,color=white,secondary_color=blue,width=8",
        )
        .unwrap();
        assert_eq!(
            m.geom,
            Geometry::Marker {
                x: 4.0,
                y: 2.0,
                mtype: "square".into(),
                width: 8.0,
                color: Some("white".into()),
                color2: Some("blue".into())
            }
        );
        assert_eq!(m.style.label, "base");
        assert!(parse(Kind::Marker, "y=2,type=square").is_err());
        assert!(parse(Kind::Marker, "x=a,y=2").is_err());
        let m = parse(Kind::Marker, "xpos=1,ypos=2,colors=red:green,active=false").unwrap();
        assert!(!m.active);
        let a = parse(
            Kind::Arrow,
            "ctrx=10,ctry=-5,ang=450,bwid=2,blen=8,hwid=4,hlen=3,label=wind",
        )
        .unwrap();
        assert_eq!(
            a.geom,
            Geometry::Arrow {
                x: 10.0,
                y: -5.0,
                ang: 90.0,
                bwid: 2.0,
                blen: 8.0,
                hwid: 4.0,
                hlen: 3.0
            }
        );
        assert_eq!(a.style.fill_color.as_deref(), Some("yellow"));
        assert!(parse(Kind::Arrow, "ctrx=1,bogus=2").is_err());
        assert!(parse(Kind::Arrow, "bwid=0").is_err());
    }

    #[test]
    fn node_reports() {
        let n = parse_node(
            "NAME=alpha,X=51.71,Y=-35.5,SPD=2,HDG=118.8,DEP=0,LAT=43.8,LON=-70.3,TYPE=kayak,COLOR=yellow,MODE=MODE@ACTIVE:SURVEYING,ALLSTOP=clear,LENGTH=4,TIME=1252348077.59",
            None,
        )
        .unwrap();
        assert_eq!((n.x, n.y, n.hdg, n.spd), (51.71, -35.5, 118.8, 2.0));
        assert_eq!(n.mode, "MODE@ACTIVE:SURVEYING");
        assert_eq!(n.vtype, "kayak");
        assert!(parse_node("X=1,Y=2", None).is_err());
        assert!(parse_node("NAME=a,LAT=43.8,LON=-70.3", None).is_err());
        let g = crate::geodesy::Geodesy::new(43.8253, -70.3304).unwrap();
        let n = parse_node("NAME=a,LAT=43.8253,LON=-70.3304", Some(&g)).unwrap();
        assert!(n.x.abs() < 0.01 && n.y.abs() < 0.01, "{n:?}");
    }

    fn kinds() -> impl Strategy<Value = Kind> {
        prop_oneof![
            Just(Kind::Polygon),
            Just(Kind::Seglist),
            Just(Kind::Point),
            Just(Kind::Circle),
            Just(Kind::Marker),
            Just(Kind::Arrow),
        ]
    }

    proptest! {
        /// Garbage never panics, in any kind.
        #[test]
        fn garbage_never_panics(k in kinds(), s in "\\PC{0,80}") {
            let _ = parse(k, &s);
            let _ = parse_node(&s, None);
        }

        /// Field-shaped garbage (the parsers' own alphabet) never panics either.
        #[test]
        fn near_misses_never_panic(k in kinds(), s in "[a-z_=,:{}0-9.\\- ]{0,80}") {
            let _ = parse(k, &s);
            let _ = parse_node(&s, None);
        }

        /// A marker and an arrow written from numbers parse back to them.
        #[test]
        fn marker_and_arrow_round_trip(x in -1e5..1e5f64, y in -1e5..1e5f64,
                                       w in 0.1..100.0f64, ang in 0.0..359.0f64) {
            let m = parse(Kind::Marker, &format!("x={x},y={y},width={w},type=diamond,label=m")).unwrap();
            prop_assert_eq!(m.geom, Geometry::Marker { x, y, mtype: "diamond".into(), width: w, color: None, color2: None });
            let a = parse(Kind::Arrow, &format!("ctrx={x},ctry={y},ang={ang},blen={w}")).unwrap();
            prop_assert_eq!(a.geom, Geometry::Arrow { x, y, ang, bwid: 5.0, blen: w, hwid: 10.0, hlen: 10.0 });
        }
    }
}
