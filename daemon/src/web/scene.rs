//! The map's state, as the server keeps it for every browser: the vehicles (latest node
//! report and a track trail each), the drawings by vehicle, kind and label, and the latest
//! value of every variable (spec §9, §12.10.5). The live feed ([`super::feed`]) and the log
//! replay ([`super::replay`]) both feed writes into a [`Scene`]; a browser is sent
//! [`Scene::frame`]s of what changed since the frame before, so a slow browser simply
//! gets fewer, fuller frames (latest value per variable, per drawing, per vehicle) and
//! never misses a trail point or an erasure.
//!
//! Every change takes the next sequence number; a frame holds everything whose number is
//! above the browser's last one. Memory is bounded: one entry per variable, per labelled
//! drawing (erasures are kept as tombstones so late browsers learn of them), at most
//! [`MAX_UNLABELLED`] unlabelled drawings per vehicle and kind, and [`MAX_TRAIL`] trail
//! points per vehicle.

use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};

use serde::Serialize;

use super::shapes::{self, Kind, Node, Shape};
use crate::geodesy::Geodesy;

/// Unlabelled drawings kept per vehicle and kind (they accumulate, as in pMarineViewer).
pub const MAX_UNLABELLED: usize = 200;
/// Trail points kept per vehicle.
pub const MAX_TRAIL: usize = 20_000;
/// A trail point is added once the vehicle has moved this far (metres) or after
/// [`TRAIL_MIN_DT`] seconds.
pub const TRAIL_MIN_STEP: f64 = 0.3;
/// See [`TRAIL_MIN_STEP`].
pub const TRAIL_MIN_DT: f64 = 5.0;

/// The variables every browser gets whether it watches them or not: what the vehicle list
/// shows (helm state, mode, behaviours, all-stop, deploy, the backseat's own state).
pub const STATUS_VARS: &[&str] = &[
    "IVPHELM_STATE",
    "IVPHELM_BHV_ACTIVE",
    "IVPHELM_ALLSTOP",
    "MODE",
    "DEPLOY",
    "RETURN",
    "MOOS_MANUAL_OVERRIDE",
    "BACKSEAT_STATE",
];

/// A variable's value as the page shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Val {
    /// A double.
    Num(f64),
    /// A string (a binary value is described, not sent).
    Str(String),
}

#[derive(Debug)]
struct VarEntry {
    seq: u64,
    veh: String,
    name: String,
    val: Val,
    source: String,
    time: f64,
}

#[derive(Debug)]
struct ShapeEntry {
    seq: u64,
    veh: String,
    /// `None`: erased (a tombstone).
    shape: Option<Shape>,
    expires: Option<f64>,
}

#[derive(Debug, Default)]
struct Trail {
    /// `(seq, t, x, y)`, seq increasing.
    pts: VecDeque<(u64, f64, f64, f64)>,
}

/// Which variables a browser watches (besides [`STATUS_VARS`]).
#[derive(Debug, Clone, Default)]
pub struct Watch {
    /// Variable names.
    pub vars: HashSet<String>,
}

impl Watch {
    fn wants(&self, name: &str) -> bool {
        STATUS_VARS.contains(&name) || self.vars.contains(name)
    }
}

/// The state of the map.
#[derive(Debug)]
pub struct Scene {
    seq: u64,
    time: f64,
    datum: Option<Geodesy>,
    vars: HashMap<(String, String), VarEntry>,
    names: Vec<(u64, String, String)>,
    shapes: HashMap<String, ShapeEntry>,
    unlabelled: HashMap<(String, Kind), VecDeque<String>>,
    unlabelled_count: u64,
    nodes: HashMap<String, (u64, String, Node)>,
    trails: HashMap<String, Trail>,
    /// Writes that did not parse (drawings, node reports).
    pub rejected: u64,
    /// The last parse error, for the page's status line.
    pub last_error: Option<String>,
}

/// One frame for one browser (serialized as the `frame` message of the feed).
#[derive(Debug, Serialize)]
pub struct Frame<'a> {
    #[serde(rename = "type")]
    ty: &'static str,
    /// Scene time (MOOS seconds).
    pub time: f64,
    /// The last change included.
    pub seq: u64,
    /// The page must drop what it holds first (a first frame, a replay seek).
    pub reset: bool,
    nodes: Vec<NodeOut<'a>>,
    shapes: Vec<ShapeOut<'a>>,
    erase: Vec<&'a str>,
    vars: Vec<VarOut<'a>>,
    names: Vec<[&'a str; 2]>,
    trails: BTreeMap<&'a str, Vec<[f64; 2]>>,
    /// Replay only: playing, speed, start and end of the logs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayState>,
}

impl Frame<'_> {
    /// Whether it carries anything besides the time.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
            && self.shapes.is_empty()
            && self.erase.is_empty()
            && self.vars.is_empty()
            && self.names.is_empty()
            && self.trails.is_empty()
    }

    /// How many drawings it carries (tests, benchmarks).
    pub fn shape_count(&self) -> usize {
        self.shapes.len()
    }

    /// How many vehicles it carries.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

/// The replay controls' state, sent with each replay frame.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReplayState {
    /// Playing or paused.
    pub playing: bool,
    /// Log seconds per wall second.
    pub speed: f64,
    /// First record's time.
    pub start: f64,
    /// Last record's time.
    pub end: f64,
}

#[derive(Debug, Serialize)]
struct NodeOut<'a> {
    veh: &'a str,
    #[serde(flatten)]
    node: &'a Node,
}

#[derive(Debug, Serialize)]
struct ShapeOut<'a> {
    key: &'a str,
    veh: &'a str,
    #[serde(flatten)]
    shape: &'a Shape,
}

#[derive(Debug, Serialize)]
struct VarOut<'a> {
    veh: &'a str,
    name: &'a str,
    val: &'a Val,
    src: &'a str,
    time: f64,
}

impl Scene {
    /// An empty scene; `datum` places node reports that carry only LAT/LON.
    pub fn new(datum: Option<Geodesy>) -> Scene {
        Scene {
            seq: 0,
            time: 0.0,
            datum,
            vars: HashMap::new(),
            names: Vec::new(),
            shapes: HashMap::new(),
            unlabelled: HashMap::new(),
            unlabelled_count: 0,
            nodes: HashMap::new(),
            trails: HashMap::new(),
            rejected: 0,
            last_error: None,
        }
    }

    /// The last change's number.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// The latest write's time (MOOS seconds).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Move the scene's clock (replay: the play head), expiring drawings.
    pub fn set_time(&mut self, t: f64) {
        if t > self.time {
            self.time = t;
        }
        self.expire();
    }

    fn next(&mut self) -> u64 {
        self.seq += 1;
        self.seq
    }

    /// The latest value of `name` on vehicle `veh`.
    pub fn var(&self, veh: &str, name: &str) -> Option<&Val> {
        self.vars
            .get(&(veh.to_string(), name.to_string()))
            .map(|e| &e.val)
    }

    /// The drawn (not erased) drawings, as `(vehicle, shape)`.
    pub fn shapes(&self) -> impl Iterator<Item = (&str, &Shape)> {
        self.shapes
            .values()
            .filter_map(|e| e.shape.as_ref().map(|s| (e.veh.as_str(), s)))
    }

    /// The vehicles' latest reports.
    pub fn nodes(&self) -> impl Iterator<Item = &Node> {
        self.nodes.values().map(|(_, _, n)| n)
    }

    /// Take one write of `name` = `val` by `source` at `time` on vehicle `veh`'s bus.
    pub fn apply(&mut self, veh: &str, name: &str, val: Val, source: &str, time: f64) {
        if time > self.time {
            self.time = time;
        }
        if let (Some(kind), Val::Str(text)) = (Kind::of_var(name), &val) {
            match shapes::parse(kind, text) {
                Ok(s) => self.put_shape(veh, s, time),
                Err(e) => self.reject(e.to_string()),
            }
        } else if let ("NODE_REPORT" | "NODE_REPORT_LOCAL", Val::Str(text)) = (name, &val) {
            match shapes::parse_node(text, self.datum.as_ref()) {
                Ok(n) => self.put_node(veh, n, time),
                Err(e) => self.reject(e.to_string()),
            }
        }
        let seq = self.next();
        let key = (veh.to_string(), name.to_string());
        match self.vars.get_mut(&key) {
            Some(e) => {
                e.seq = seq;
                e.val = val;
                if e.source != source {
                    e.source = source.to_string();
                }
                e.time = time;
            }
            None => {
                self.names.push((seq, veh.to_string(), name.to_string()));
                self.vars.insert(
                    key,
                    VarEntry {
                        seq,
                        veh: veh.to_string(),
                        name: name.to_string(),
                        val,
                        source: source.to_string(),
                        time,
                    },
                );
            }
        }
    }

    fn reject(&mut self, e: String) {
        self.rejected += 1;
        self.last_error = Some(e);
    }

    fn put_shape(&mut self, veh: &str, s: Shape, time: f64) {
        let key = if s.style.label.is_empty() {
            if !s.active {
                return;
            }
            self.unlabelled_count += 1;
            let key = format!("{veh}|{}|#{}", s.kind.as_str(), self.unlabelled_count);
            let q = self
                .unlabelled
                .entry((veh.to_string(), s.kind))
                .or_default();
            q.push_back(key.clone());
            if q.len() > MAX_UNLABELLED {
                if let Some(old) = q.pop_front() {
                    let seq = self.next();
                    if let Some(e) = self.shapes.get_mut(&old) {
                        e.seq = seq;
                        e.shape = None;
                        e.expires = None;
                    }
                }
            }
            key
        } else {
            format!("{veh}|{}|{}", s.kind.as_str(), s.style.label)
        };
        let seq = self.next();
        let expires = s.expires_at(time);
        let shape = s.active.then_some(s);
        if shape.is_none() && !self.shapes.contains_key(&key) {
            return;
        }
        self.shapes.insert(
            key,
            ShapeEntry {
                seq,
                veh: veh.to_string(),
                shape,
                expires,
            },
        );
    }

    fn expire(&mut self) {
        let now = self.time;
        let due: Vec<String> = self
            .shapes
            .iter()
            .filter(|(_, e)| e.shape.is_some() && e.expires.is_some_and(|t| t < now))
            .map(|(k, _)| k.clone())
            .collect();
        for k in due {
            let seq = self.next();
            if let Some(e) = self.shapes.get_mut(&k) {
                e.seq = seq;
                e.shape = None;
                e.expires = None;
            }
        }
    }

    fn put_node(&mut self, veh: &str, n: Node, time: f64) {
        let seq = self.next();
        let trail = self.trails.entry(n.name.clone()).or_default();
        let add = match trail.pts.back() {
            Some(&(_, t, x, y)) => {
                (n.x - x).hypot(n.y - y) >= TRAIL_MIN_STEP || time - t >= TRAIL_MIN_DT
            }
            None => true,
        };
        if add {
            trail.pts.push_back((seq, time, n.x, n.y));
            if trail.pts.len() > MAX_TRAIL {
                trail.pts.pop_front();
            }
        }
        self.nodes.insert(n.name.clone(), (seq, veh.to_string(), n));
    }

    /// What changed after `since` (everything, as a reset, when `since` is 0), with the
    /// variables `watch` asks for. Expires drawings first.
    pub fn frame(&mut self, since: u64, watch: &Watch) -> Frame<'_> {
        self.expire();
        let reset = since == 0;
        let mut nodes: Vec<NodeOut<'_>> = self
            .nodes
            .values()
            .filter(|(s, _, _)| *s > since)
            .map(|(_, veh, node)| NodeOut { veh, node })
            .collect();
        nodes.sort_by(|a, b| a.node.name.cmp(&b.node.name));
        let mut shapes = Vec::new();
        let mut erase = Vec::new();
        for (k, e) in &self.shapes {
            if e.seq <= since {
                continue;
            }
            match &e.shape {
                Some(shape) => shapes.push(ShapeOut {
                    key: k,
                    veh: &e.veh,
                    shape,
                }),
                None if !reset => erase.push(k.as_str()),
                None => {}
            }
        }
        shapes.sort_by(|a, b| a.key.cmp(b.key));
        erase.sort_unstable();
        let mut vars: Vec<VarOut<'_>> = self
            .vars
            .values()
            .filter(|e| e.seq > since && watch.wants(&e.name))
            .map(|e| VarOut {
                veh: &e.veh,
                name: &e.name,
                val: &e.val,
                src: &e.source,
                time: e.time,
            })
            .collect();
        vars.sort_by(|a, b| (a.veh, a.name).cmp(&(b.veh, b.name)));
        let first = self.names.partition_point(|(s, _, _)| *s <= since);
        let names = self.names[first..]
            .iter()
            .map(|(_, v, n)| [v.as_str(), n.as_str()])
            .collect();
        let mut trails = BTreeMap::new();
        for (name, t) in &self.trails {
            let first = t.pts.partition_point(|p| p.0 <= since);
            if first < t.pts.len() {
                trails.insert(
                    name.as_str(),
                    t.pts.range(first..).map(|p| [p.2, p.3]).collect(),
                );
            }
        }
        Frame {
            ty: "frame",
            time: self.time,
            seq: self.seq,
            reset,
            nodes,
            shapes,
            erase,
            vars,
            names,
            trails,
            replay: None,
        }
    }

    /// The values of a set of variables (for the variables panel's first fill, tests).
    pub fn values<'a>(&'a self, name: &'a str) -> impl Iterator<Item = (&'a str, &'a Val)> + 'a {
        self.vars
            .values()
            .filter(move |e| e.name == name)
            .map(|e| (e.veh.as_str(), &e.val))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: &str) -> Val {
        Val::Str(x.into())
    }

    #[test]
    fn labels_replace_and_erase_and_expire() {
        let mut sc = Scene::new(None);
        let w = Watch::default();
        sc.apply("a", "VIEW_POINT", s("x=1,y=2,label=p"), "h", 10.0);
        sc.apply("a", "VIEW_POINT", s("x=3,y=4,label=p"), "h", 11.0);
        sc.apply("b", "VIEW_POINT", s("x=5,y=6,label=p"), "h", 11.0);
        let f = serde_json::to_value(sc.frame(0, &w)).unwrap();
        assert_eq!(f["reset"], true);
        assert_eq!(f["shapes"].as_array().unwrap().len(), 2, "{f}");
        assert_eq!(f["shapes"][0]["key"], "a|point|p");
        assert_eq!(f["shapes"][0]["x"], 3.0);
        let seq = sc.seq();
        sc.apply(
            "a",
            "VIEW_POINT",
            s("x=0,y=0,active=false,label=p"),
            "h",
            12.0,
        );
        sc.apply(
            "a",
            "VIEW_CIRCLE",
            s("x=0,y=0,radius=5,label=c,duration=2"),
            "h",
            12.0,
        );
        let f = serde_json::to_value(sc.frame(seq, &w)).unwrap();
        assert_eq!(f["erase"], serde_json::json!(["a|point|p"]));
        assert_eq!(f["shapes"][0]["key"], "a|circle|c");
        assert_eq!(f["reset"], false);
        let seq = sc.seq();
        sc.set_time(14.5);
        let f = serde_json::to_value(sc.frame(seq, &w)).unwrap();
        assert_eq!(f["erase"], serde_json::json!(["a|circle|c"]));
        // A late browser gets what is drawn, not the tombstones.
        let f = serde_json::to_value(sc.frame(0, &w)).unwrap();
        assert_eq!(f["shapes"].as_array().unwrap().len(), 1, "{f}");
        assert_eq!(f["erase"].as_array().unwrap().len(), 0);
        assert_eq!(sc.shapes().count(), 1);
    }

    #[test]
    fn unlabelled_accumulate_within_a_bound() {
        let mut sc = Scene::new(None);
        for i in 0..(MAX_UNLABELLED + 10) {
            sc.apply("a", "VIEW_POINT", s(&format!("x={i},y=0")), "h", i as f64);
        }
        assert_eq!(sc.shapes().count(), MAX_UNLABELLED);
        assert_eq!(sc.shapes.len(), MAX_UNLABELLED + 10, "tombstones kept");
    }

    #[test]
    fn nodes_trails_vars_and_watch() {
        let mut sc = Scene::new(None);
        let mut w = Watch::default();
        for i in 0..10 {
            let x = f64::from(i);
            sc.apply(
                "alpha",
                "NODE_REPORT_LOCAL",
                s(&format!("NAME=alpha,X={x},Y=0,HDG=90,SPD=1,TYPE=kayak")),
                "pNodeReporter",
                100.0 + x,
            );
        }
        sc.apply("alpha", "IVPHELM_STATE", s("DRIVE"), "pHelmIvP", 110.0);
        sc.apply("alpha", "NAV_SPEED", Val::Num(1.5), "uSimMarine", 110.0);
        sc.apply("alpha", "VIEW_POINT", s("garbage"), "x", 110.0);
        assert_eq!(sc.rejected, 1);
        let f = serde_json::to_value(sc.frame(0, &w)).unwrap();
        assert_eq!(f["nodes"][0]["x"], 9.0);
        assert_eq!(f["nodes"][0]["veh"], "alpha");
        assert_eq!(f["trails"]["alpha"].as_array().unwrap().len(), 10);
        let vars: Vec<&str> = f["vars"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v["name"].as_str().unwrap())
            .collect();
        assert_eq!(vars, ["IVPHELM_STATE"], "status variables only");
        assert_eq!(f["names"].as_array().unwrap().len(), 4);
        let seq = sc.seq();
        w.vars.insert("NAV_SPEED".into());
        sc.apply("alpha", "NAV_SPEED", Val::Num(1.7), "uSimMarine", 111.0);
        sc.apply(
            "alpha",
            "NODE_REPORT_LOCAL",
            s("NAME=alpha,X=20,Y=0"),
            "pNodeReporter",
            111.0,
        );
        let f = serde_json::to_value(sc.frame(seq, &w)).unwrap();
        assert_eq!(f["vars"][0]["val"], 1.7);
        assert_eq!(f["trails"]["alpha"], serde_json::json!([[20.0, 0.0]]));
        assert_eq!(f["names"].as_array().unwrap().len(), 0);
        let seq = sc.seq();
        assert!(sc.frame(seq, &w).is_empty());
    }
}
