//! The uField handshake apps (spec §12.10.1–§12.10.3): pHostInfo (the community's host
//! record), uFldNodeBroker (a vehicle pings the shoreside and, once acknowledged, asks its
//! pShare to bridge its variables there) and uFldShoreBroker (the shoreside registers
//! each pinging vehicle, acknowledges it every iteration and asks its pShare to bridge
//! `X_ALL` / `X_<VNAME>` to each vehicle as `X`). All three talk to pShare only through
//! `PSHARE_CMD`, exactly as the reference does, so a real MOOS pShare on the other end
//! could take part.
//!
//! Every message here is loss-tolerant by design of the protocol: pings repeat every 5 s,
//! acks every iteration, bridge requests every few seconds until pShare's summary shows
//! the route; a duplicate or late datagram only refreshes state.
//!
//! Not built: `keyword` on the node side, shadow shores, `try_vnode`, the appcasts, and
//! the mediated NODE_MESSAGE policy's extra bookkeeping (its bridge is made as any other).

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::pshare::HostRecord;

use crate::apps::{post, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;

fn is_local(v: &Var, community: &str) -> bool {
    v.community.is_empty() || v.community == community
}

fn post_str(c: &Client, name: &str, value: impl Into<String>, now: Timestamp) {
    post(c, name, Value::String(value.into()), "", now);
}

/// Time warp as pHostInfo writes it: one decimal, trailing zeros dropped.
pub fn warp_text(w: f64) -> String {
    let s = format!("{w:.1}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `bridge = src=<VAR>[,alias=<VAR>]`.
fn parse_bridge(v: &str) -> Option<(String, String)> {
    let mut src = None;
    let mut alias = None;
    for f in v.split(',') {
        let (k, val) = f.split_once('=')?;
        match k.trim().to_ascii_lowercase().as_str() {
            "src" => src = Some(val.trim().to_string()),
            "alias" => alias = Some(val.trim().to_string()),
            _ => return None,
        }
    }
    let src = src.filter(|s| !s.is_empty() && !s.contains(char::is_whitespace))?;
    let alias = alias
        .filter(|a| !a.is_empty() && !a.contains(char::is_whitespace))
        .unwrap_or_else(|| src.clone());
    Some((src, alias))
}

fn add_bridge(list: &mut Vec<(String, String)>, b: (String, String)) {
    if list.iter().any(|x| x.0 == b.0) && list.iter().any(|x| x.1 == b.1) {
        return;
    }
    list.push(b);
}

fn flag(pairs: &[(String, String)], key: &str, default: bool) -> bool {
    pairs
        .iter()
        .rev()
        .find(|(k, _)| k.eq_ignore_ascii_case(key))
        .map(|(_, v)| v.eq_ignore_ascii_case("true"))
        .unwrap_or(default)
}

/// pHostInfo: posts `PHI_HOST_INFO` from the configured IP, the DB port, the warp and
/// pShare's input summary.
pub struct HostInfoApp {
    io: AppIo,
    record: HostRecord,
    iters: u64,
}

impl HostInfoApp {
    /// `hostip` from the block's `default_hostip_force` (else `default_hostip`, else
    /// `localhost`: a port does not discover IPs, spec §12.10.1).
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        pairs: &[(String, String)],
        port_db: u16,
        warp: f64,
    ) -> Self {
        let get = |k: &str| {
            pairs
                .iter()
                .find(|(x, _)| x.eq_ignore_ascii_case(k))
                .map(|(_, v)| v.clone())
        };
        let hostip = get("default_hostip_force")
            .or_else(|| get("default_hostip"))
            .unwrap_or_else(|| "localhost".into());
        let record = HostRecord {
            community: client.bus().community().to_string(),
            hostip,
            port_db: port_db.to_string(),
            timewarp: warp_text(warp),
            ..Default::default()
        };
        HostInfoApp {
            io: AppIo::new(name, client, period, ["PSHARE_INPUT_SUMMARY"]),
            record,
            iters: 0,
        }
    }
}

impl App for HostInfoApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let mut summary = None;
        for m in self.io.drain() {
            if m.name == "PSHARE_INPUT_SUMMARY" {
                summary = m.value.as_str().map(str::to_string);
            }
        }
        if let Some(s) = summary {
            let routes: Vec<String> = s
                .split(',')
                .filter(|e| !e.is_empty())
                .map(|e| {
                    let parts: Vec<&str> = e.split(':').collect();
                    match parts.as_slice() {
                        [_, _, m] if m.starts_with("multicast_") => m.to_string(),
                        _ => e.to_string(),
                    }
                })
                .map(|r| r.replace("localhost", &self.record.hostip))
                .collect();
            self.record.pshare_iroutes = routes.join("&");
            self.record.port_udp = routes
                .first()
                .and_then(|r| r.rsplit_once(':'))
                .map(|(_, p)| p.to_string())
                .unwrap_or_default();
        }
        if self.iters % 10 == 0 {
            let c = self.io.client();
            post_str(c, "PHI_HOST_INFO", self.record.to_spec(), now);
            post_str(c, "PHI_HOST_IP", self.record.hostip.clone(), now);
            post_str(c, "PHI_HOST_PORT_DB", self.record.port_db.clone(), now);
        }
        self.iters += 1;
    }
}

/// uFldNodeBroker (vehicle side).
pub struct NodeBrokerApp {
    io: AppIo,
    community: String,
    try_hosts: Vec<String>,
    acks: Vec<u32>,
    bridged: Vec<bool>,
    bridges: Vec<(String, String)>,
    own: Option<HostRecord>,
    last_ping: f64,
    last_ack: f64,
    started: bool,
    /// Warnings from the configuration.
    pub warnings: Vec<String>,
}

impl NodeBrokerApp {
    /// From the block's pairs; `shore` (when given) replaces the `try_shore_host` routes.
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        pairs: &[(String, String)],
        shore: &[String],
    ) -> Self {
        let community = client.bus().community().to_string();
        let mut warnings = Vec::new();
        let mut try_hosts: Vec<String> = Vec::new();
        let mut bridges = Vec::new();
        let mut messaging: Option<&str> = None;
        for (k, v) in pairs {
            match k.to_ascii_lowercase().as_str() {
                "try_shore_host" => match v.split_once('=') {
                    Some(("pshare_route", r)) if !r.is_empty() => {
                        if try_hosts.iter().any(|h| h == r) {
                            warnings.push(format!("duplicate try_shore_host {r}"));
                        } else {
                            try_hosts.push(r.to_string());
                        }
                    }
                    _ => warnings.push(format!("bad try_shore_host `{v}`")),
                },
                "bridge" => match parse_bridge(v) {
                    Some(b) => {
                        let policy = match (b.0.as_str(), b.1.as_str()) {
                            ("NODE_MESSAGE_LOCAL", "NODE_MESSAGE") => Some("unmediated"),
                            ("MEDIATED_MESSAGE_LOCAL", "MEDIATED_MESSAGE") => Some("mediated"),
                            _ => None,
                        };
                        if let Some(p) = policy {
                            if messaging.is_some_and(|m| m != p) {
                                warnings
                                    .push(format!("bridge `{v}`: messaging policy already set"));
                                continue;
                            }
                            messaging = Some(p);
                        }
                        add_bridge(&mut bridges, b);
                    }
                    None => warnings.push(format!("bad bridge `{v}`")),
                },
                _ => {}
            }
        }
        if flag(pairs, "auto_bridge_realmcast", true) {
            for v in ["REALMCAST", "WATCHCAST", "REALMCAST_CHANNELS"] {
                add_bridge(&mut bridges, (v.into(), v.into()));
            }
        }
        if flag(pairs, "auto_bridge_appcast", true) {
            add_bridge(&mut bridges, ("APPCAST".into(), "APPCAST".into()));
        }
        if flag(pairs, "auto_bridge_pshare_vars", true) {
            add_bridge(
                &mut bridges,
                ("NODE_PSHARE_VARS".into(), "NODE_PSHARE_VARS".into()),
            );
        }
        // NODE_MESSAGE_LOCAL with another alias is never shared (reference rule).
        bridges.retain(|(s, a)| s != "NODE_MESSAGE_LOCAL" || a == "NODE_MESSAGE");
        if !shore.is_empty() {
            try_hosts = shore.to_vec();
        }
        let n = try_hosts.len();
        for w in &warnings {
            tracing::warn!(community = %community, "uFldNodeBroker: {w}");
        }
        NodeBrokerApp {
            io: AppIo::new(
                name,
                client,
                period,
                ["NODE_BROKER_ACK", "PHI_HOST_INFO", "TRY_SHORE_HOST"],
            ),
            community,
            try_hosts,
            acks: vec![0; n],
            bridged: vec![false; n],
            bridges,
            own: None,
            last_ping: f64::NEG_INFINITY,
            last_ack: f64::NEG_INFINITY,
            started: false,
            warnings,
        }
    }

    fn ping_bridge(&self, k: usize, now: Timestamp) {
        post_str(
            self.io.client(),
            "PSHARE_CMD",
            format!(
                "cmd=output,src_name=NODE_BROKER_PING_{k},dest_name=NODE_BROKER_PING,route={}",
                self.try_hosts[k]
            ),
            now,
        );
    }
}

impl App for NodeBrokerApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        let mail: Vec<Arc<Var>> = self.io.drain().to_vec();
        let client = self.io.client();
        if !self.started {
            self.started = true;
            post(
                client,
                "UFLDNODEBROKER_PID",
                Value::Double(f64::from(std::process::id())),
                "",
                now,
            );
            for k in 0..self.try_hosts.len() {
                self.ping_bridge(k, now);
            }
        }
        for m in &mail {
            let Some(s) = m.value.as_str() else { continue };
            match m.name.as_str() {
                "PHI_HOST_INFO" if is_local(m, &self.community) => match HostRecord::parse(s) {
                    Some(r) => self.own = Some(r),
                    None => tracing::warn!(record = s, "uFldNodeBroker: invalid PHI_HOST_INFO"),
                },
                "TRY_SHORE_HOST" => {
                    if let Some(("pshare_route", r)) = s.split_once('=') {
                        self.try_hosts.push(r.to_string());
                        self.acks.push(0);
                        self.bridged.push(false);
                        self.ping_bridge(self.try_hosts.len() - 1, now);
                    }
                }
                "NODE_BROKER_ACK" if !is_local(m, &self.community) => {
                    let Some(r) = HostRecord::parse(s) else {
                        tracing::warn!(ack = s, "uFldNodeBroker: bad ack");
                        continue;
                    };
                    let Some(k) = r
                        .key
                        .parse::<usize>()
                        .ok()
                        .filter(|k| *k < self.try_hosts.len())
                    else {
                        tracing::warn!(ack = s, "uFldNodeBroker: bad ack key");
                        continue;
                    };
                    self.acks[k] += 1;
                    self.last_ack = t;
                    let aliases: Vec<&str> = self.bridges.iter().map(|b| b.1.as_str()).collect();
                    post_str(client, "NODE_PSHARE_VARS", aliases.join(","), now);
                    for h in 0..self.try_hosts.len() {
                        if self.acks[h] > 0 && !self.bridged[h] {
                            self.bridged[h] = true;
                            for (src, alias) in &self.bridges {
                                post_str(
                                    client,
                                    "PSHARE_CMD",
                                    format!(
                                        "cmd=output,src_name={src},dest_name={alias},route={}",
                                        self.try_hosts[h]
                                    ),
                                    now,
                                );
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        if self.acks.iter().all(|a| *a == 0) {
            for k in 0..self.try_hosts.len() {
                self.ping_bridge(k, now);
            }
        }
        let Some(own) = &self.own else { return };
        if own.pshare_iroutes.is_empty() || own.timewarp.is_empty() {
            return;
        }
        let threshold = if t - self.last_ack <= 5.0 { 20.0 } else { 5.0 };
        for k in 0..self.try_hosts.len() {
            // The reference's shared last-ping time: only index 0 is ever pinged.
            if t - self.last_ping > threshold {
                self.last_ping = t;
                let mut r = own.clone();
                r.time = format!("{t:.2}");
                r.key = k.to_string();
                post_str(client, &format!("NODE_BROKER_PING_{k}"), r.to_spec(), now);
            }
        }
    }
}

struct Node {
    community: String,
    iroutes: String,
    last_ping: f64,
    status: String,
    key: String,
}

/// uFldShoreBroker (shoreside).
pub struct ShoreBrokerApp {
    io: AppIo,
    community: String,
    bridges: Vec<(String, String)>,
    qbridges: BTreeSet<String>,
    keyword: String,
    own: Option<HostRecord>,
    nodes: Vec<Node>,
    shared: BTreeMap<String, BTreeSet<String>>,
    interval: f64,
    last_round: f64,
    ack_id: u64,
    expanded: BTreeSet<String>,
    last_count: Option<(usize, f64)>,
    started: bool,
    /// Warnings from the configuration.
    pub warnings: Vec<String>,
}

impl ShoreBrokerApp {
    /// From the block's pairs.
    pub fn new(name: &str, client: Client, period: Duration, pairs: &[(String, String)]) -> Self {
        let community = client.bus().community().to_string();
        let mut warnings = Vec::new();
        let mut bridges = Vec::new();
        let mut qbridges = BTreeSet::new();
        let mut keyword = String::new();
        let qb = |list: &mut Vec<(String, String)>, set: &mut BTreeSet<String>, v: &str| {
            set.insert(v.to_string());
            add_bridge(list, (format!("{v}_ALL"), v.to_string()));
            add_bridge(list, (format!("{v}_$V"), v.to_string()));
        };
        for (k, v) in pairs {
            match k.to_ascii_lowercase().as_str() {
                "bridge" => match parse_bridge(v) {
                    Some(b) => add_bridge(&mut bridges, b),
                    None => warnings.push(format!("bad bridge `{v}`")),
                },
                "qbridge" => {
                    for e in v.split(',').map(str::trim).filter(|e| !e.is_empty()) {
                        if e.contains('=') {
                            warnings.push(format!("bad qbridge element `{e}`"));
                        } else {
                            qb(&mut bridges, &mut qbridges, e);
                        }
                    }
                }
                "keyword" => keyword.clone_from(v),
                _ => {}
            }
        }
        if flag(pairs, "auto_bridge_realmcast", true) {
            qb(&mut bridges, &mut qbridges, "REALMCAST_REQ");
        }
        if flag(pairs, "auto_bridge_appcast", true) {
            qb(&mut bridges, &mut qbridges, "APPCAST_REQ");
        }
        if flag(pairs, "auto_bridge_mhash", true) {
            add_bridge(&mut bridges, ("MISSION_HASH".into(), "MISSION_HASH".into()));
        }
        ShoreBrokerApp {
            io: AppIo::new(
                name,
                client,
                period,
                ["NODE_BROKER_PING", "PHI_HOST_INFO", "PSHARE_OUTPUT_SUMMARY"],
            ),
            community,
            bridges,
            qbridges,
            keyword,
            own: None,
            nodes: Vec::new(),
            shared: BTreeMap::new(),
            interval: 5.0,
            last_round: f64::NEG_INFINITY,
            ack_id: 0,
            expanded: BTreeSet::new(),
            last_count: None,
            started: false,
            warnings,
        }
    }

    fn expand(src: &str, community: &str, index: usize) -> String {
        if src.contains("$V") {
            src.replace("$V", &community.to_ascii_uppercase())
        } else if src.contains("$v") {
            src.replace("$v", community)
        } else if src.contains("$N") {
            src.replace("$N", &index.to_string())
        } else {
            src.to_string()
        }
    }

    fn on_ping(&mut self, s: &str, t: f64) {
        let Some(mut r) = HostRecord::parse(s) else {
            tracing::warn!(ping = s, "uFldShoreBroker: invalid ping");
            return;
        };
        let shore_warp = self
            .own
            .as_ref()
            .map(|o| o.timewarp.clone())
            .unwrap_or_default();
        let mut status = if !shore_warp.is_empty() && r.timewarp != shore_warp {
            format!("timewarp ({shore_warp}!={})", r.timewarp)
        } else {
            "ok".to_string()
        };
        if !self.keyword.is_empty() && r.keyword != self.keyword {
            status = "keyword_mismatch".into();
        }
        if let Some(o) = &self.own {
            if r.hostip != o.hostip {
                r.pshare_iroutes = r.pshare_iroutes.replace("localhost", &r.hostip);
            }
        }
        if let Some(n) = self.nodes.iter_mut().find(|n| n.community == r.community) {
            n.last_ping = t;
            n.status = status;
            n.key = r.key;
            return;
        }
        tracing::info!(vehicle = %r.community, routes = %r.pshare_iroutes, "uFldShoreBroker: new vehicle");
        self.nodes.push(Node {
            community: r.community,
            iroutes: r.pshare_iroutes,
            last_ping: t,
            status,
            key: r.key,
        });
        add_bridge(
            &mut self.bridges,
            ("NODE_BROKER_ACK_$V".into(), "NODE_BROKER_ACK".into()),
        );
        self.interval = 5.0;
    }
}

impl App for ShoreBrokerApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        if !self.started {
            self.started = true;
            let q: Vec<&str> = self.qbridges.iter().map(String::as_str).collect();
            post_str(self.io.client(), "UFSB_QBRIDGE_VARS", q.join(","), now);
        }
        let mail: Vec<Arc<Var>> = self.io.drain().to_vec();
        for m in &mail {
            let Some(s) = m.value.as_str() else { continue };
            match m.name.as_str() {
                "PHI_HOST_INFO" if is_local(m, &self.community) => {
                    self.own = HostRecord::parse(s);
                }
                "NODE_BROKER_PING" if !is_local(m, &self.community) => self.on_ping(s, t),
                "PSHARE_OUTPUT_SUMMARY" => {
                    self.shared.clear();
                    for e in s.split(", ").filter(|e| !e.is_empty()) {
                        if let Some((src, rs)) = e.split_once("->") {
                            let set = self.shared.entry(src.to_string()).or_default();
                            for r in rs.split(" & ") {
                                set.insert(r.trim().to_string());
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        let client = self.io.client();
        // 1. Bridge requests.
        if t - self.last_round >= self.interval {
            self.last_round = t;
            self.interval += 3.0;
            for (i, n) in self.nodes.iter().enumerate() {
                for (src, alias) in &self.bridges {
                    let src = Self::expand(src, &n.community, i + 1);
                    let want = format!("{alias}:{}", n.iroutes);
                    let have = self.shared.get(&src).is_some_and(|s| s.contains(&want));
                    if self.expanded.insert(src.clone()) {
                        let mut all: BTreeSet<String> =
                            self.bridges.iter().map(|b| b.0.clone()).collect();
                        all.extend(self.expanded.iter().cloned());
                        let v: Vec<&str> = all.iter().map(String::as_str).collect();
                        post_str(client, "UFSB_BRIDGE_VARS", v.join(","), now);
                    }
                    if !have {
                        post_str(
                            client,
                            "PSHARE_CMD",
                            format!(
                                "cmd=output,src_name={src},dest_name={alias},route={}",
                                n.iroutes
                            ),
                            now,
                        );
                    }
                }
            }
        }
        // 2. Acks, every iteration, to each vehicle heard within 10 s.
        if let Some(own) = &self.own {
            for n in &self.nodes {
                if t - n.last_ping > 10.0 {
                    continue;
                }
                let mut r = own.clone();
                r.status.clone_from(&n.status);
                r.key.clone_from(&n.key);
                r.id = self.ack_id.to_string();
                post_str(
                    client,
                    &format!("NODE_BROKER_ACK_{}", n.community.to_ascii_uppercase()),
                    r.to_spec(),
                    now,
                );
                post_str(client, "NODE_BROKER_VACK", n.community.clone(), now);
            }
            self.ack_id += 1;
        }
        // 4. The node count.
        let count = self.nodes.len();
        if self
            .last_count
            .is_none_or(|(c, at)| c != count || t - at > 30.0)
        {
            self.last_count = Some((count, t));
            post(
                client,
                "UFSB_NODE_COUNT",
                Value::Double(count as f64),
                "",
                now,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bridges_and_macros() {
        assert_eq!(
            parse_bridge("src=NODE_REPORT_LOCAL,alias=NODE_REPORT"),
            Some(("NODE_REPORT_LOCAL".into(), "NODE_REPORT".into()))
        );
        assert_eq!(
            parse_bridge("src=VIEW_POLYGON"),
            Some(("VIEW_POLYGON".into(), "VIEW_POLYGON".into()))
        );
        assert_eq!(parse_bridge("src=A,other=B"), None);
        assert_eq!(ShoreBrokerApp::expand("DEPLOY_$V", "abe", 1), "DEPLOY_ABE");
        assert_eq!(
            ShoreBrokerApp::expand("UP_LOITER_$N", "ben", 2),
            "UP_LOITER_2"
        );
        assert_eq!(warp_text(10.0), "10");
        assert_eq!(warp_text(1.25), "1.2");
        assert_eq!(warp_text(2.5), "2.5");
    }
}
