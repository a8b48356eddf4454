//! uFldNodeComms (shoreside; spec §12.10.3–§12.10.4): the shore's model of the radio
//! between vehicles. Each vehicle's `NODE_REPORT` reaches the shore; this app re-posts it
//! as `NODE_REPORT_<OTHER>` for every other known vehicle within `comms_range` (or
//! `critical_range`) of the sender, which the shore broker's `NODE_REPORT` qbridge then
//! carries to that vehicle. `NODE_MESSAGE`s go the same way to `NODE_MESSAGE_<DEST>`
//! (`dest_node`, or every other vehicle for `all`), at most one per `min_msg_interval`
//! per sender.
//!
//! Not built: groups (`dest_group`, `groups = true` has no effect), stealth and
//! earange, the comms pulses (`VIEW_COMMS_PULSE`), `max_msg_length`.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use backseat_helm::geometry::NodeReport;

use crate::apps::{post, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::geodesy::Geodesy;

/// Parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeCommsConfig {
    /// Reports and messages reach vehicles within this range, metres.
    pub comms_range: f64,
    /// ... and always within this one.
    pub critical_range: f64,
    /// Seconds between messages from one sender.
    pub min_msg_interval: f64,
}

impl NodeCommsConfig {
    /// From the block's pairs (reference defaults 100 / 30 / 30).
    pub fn from_pairs(pairs: &[(String, String)]) -> Self {
        let get = |k: &str, d: f64| {
            pairs
                .iter()
                .rev()
                .find(|(x, _)| x.eq_ignore_ascii_case(k))
                .and_then(|(_, v)| v.parse::<f64>().ok())
                .unwrap_or(d)
        };
        NodeCommsConfig {
            comms_range: get("comms_range", 100.0),
            critical_range: get("critical_range", 30.0),
            min_msg_interval: get("min_msg_interval", 30.0),
        }
    }
}

/// The app.
pub struct NodeCommsApp {
    io: AppIo,
    cfg: NodeCommsConfig,
    geodesy: Option<Geodesy>,
    /// Last position of each vehicle (upper-case name → (name, x, y)).
    nodes: BTreeMap<String, (String, f64, f64)>,
    last_msg: BTreeMap<String, f64>,
}

impl NodeCommsApp {
    /// On `client`.
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        cfg: NodeCommsConfig,
        geodesy: Option<Geodesy>,
    ) -> Self {
        NodeCommsApp {
            io: AppIo::new(name, client, period, ["NODE_REPORT", "NODE_MESSAGE"]),
            cfg,
            geodesy,
            nodes: BTreeMap::new(),
            last_msg: BTreeMap::new(),
        }
    }

    fn in_range(&self, a: &str, b: &str) -> bool {
        match (self.nodes.get(a), self.nodes.get(b)) {
            (Some(p), Some(q)) => {
                let d = ((p.1 - q.1).powi(2) + (p.2 - q.2).powi(2)).sqrt();
                d <= self.cfg.comms_range || d <= self.cfg.critical_range
            }
            _ => false,
        }
    }

    fn position(&self, r: &NodeReport) -> Option<(f64, f64)> {
        match (r.x, r.y, r.lat, r.lon, &self.geodesy) {
            (Some(x), Some(y), _, _, _) => Some((x, y)),
            (_, _, Some(lat), Some(lon), Some(g)) => Some(g.latlon_to_local(lat, lon)),
            _ => None,
        }
    }
}

fn message_field<'a>(s: &'a str, key: &str) -> Option<&'a str> {
    // Keys of a NODE_MESSAGE; values before any quoted string_val are plain.
    s.split(',').find_map(|f| {
        let (k, v) = f.split_once('=')?;
        k.trim().eq_ignore_ascii_case(key).then_some(v.trim())
    })
}

impl App for NodeCommsApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        let mail: Vec<Arc<Var>> = self.io.drain().to_vec();
        let mut out = Vec::new();
        for m in &mail {
            let Some(s) = m.value.as_str() else { continue };
            match m.name.as_str() {
                "NODE_REPORT" => {
                    let Ok(r) = NodeReport::parse(s) else {
                        continue;
                    };
                    if r.name.is_empty() {
                        continue;
                    }
                    let key = r.name.to_ascii_uppercase();
                    if let Some((x, y)) = self.position(&r) {
                        self.nodes.insert(key.clone(), (r.name.clone(), x, y));
                    }
                    for other in self.nodes.keys() {
                        if *other != key && self.in_range(&key, other) {
                            out.push((format!("NODE_REPORT_{other}"), s.to_string()));
                        }
                    }
                }
                "NODE_MESSAGE" => {
                    let Some(src) = message_field(s, "src_node") else {
                        continue;
                    };
                    let src = src.to_ascii_uppercase();
                    if self
                        .last_msg
                        .get(&src)
                        .is_some_and(|l| t - l < self.cfg.min_msg_interval)
                    {
                        continue;
                    }
                    self.last_msg.insert(src.clone(), t);
                    let dest = message_field(s, "dest_node").unwrap_or_default();
                    let targets: Vec<String> = if dest.eq_ignore_ascii_case("all") {
                        self.nodes.keys().filter(|k| **k != src).cloned().collect()
                    } else {
                        vec![dest.to_ascii_uppercase()]
                    };
                    for d in targets {
                        if !d.is_empty() && self.in_range(&src, &d) {
                            out.push((format!("NODE_MESSAGE_{d}"), s.to_string()));
                        }
                    }
                }
                _ => {}
            }
        }
        for (k, v) in out {
            post(self.io.client(), &k, Value::String(v), "", now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_defaults_and_overrides() {
        let c = NodeCommsConfig::from_pairs(&[
            ("comms_range".into(), "500".into()),
            ("CRITICAL_RANGE".into(), "25".into()),
        ]);
        assert_eq!(c.comms_range, 500.0);
        assert_eq!(c.critical_range, 25.0);
        assert_eq!(c.min_msg_interval, 30.0);
        assert_eq!(
            message_field("src_node=abe,dest_node=all,var_name=X", "DEST_NODE"),
            Some("all")
        );
    }
}
