//! pShare (spec §12.9): the app that bridges variables between communities over UDP.
//!
//! * Configuration ([`ShareConfig`]): `output` lines in long form (`src_name=…,route=…`)
//!   or short form (`SRC->[DEST:]host:port[@FREQ] & …`), `input` lines in long form with
//!   an optional `white_list`; `PSHARE_CMD` adds routes while running (the brokers' way).
//! * Output: every notification of a routed variable is sent as one datagram
//!   ([`backseat_protocols::pshare`]) to each route, subject to the route's frequency,
//!   duration and share count (§12.9.3), keeping the writer's source, time and community.
//! * Input: every datagram on a listened port that passes the white list and the loop
//!   guard (a variable this pShare itself exports is never imported) is posted with the
//!   sender's source, time and community.
//! * `PSHARE_OUTPUT_SUMMARY` / `PSHARE_INPUT_SUMMARY` about once a second.
//!
//! Not built: multicast routes and wildcard outputs (`src_name` with `*`, `?`, `:`); they
//! are reported as configuration warnings and skipped. The app ticks at pShare's fixed
//! 40 Hz whatever the block's AppTick says, as the reference does.

use std::collections::{BTreeMap, BTreeSet};
use std::net::SocketAddrV4;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::moos::{glob_match, DataType, Message, MsgType};
use backseat_protocols::pshare::{decode_datagram, encode_datagram};

use super::link::{resolve_host, Link, LinkError};
use crate::apps::App;
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;

/// Errors of pShare's configuration and start-up.
#[derive(Debug, thiserror::Error)]
pub enum ShareError {
    /// A route that is not `host:port`.
    #[error("route `{route}`: {reason}")]
    Route {
        /// The route as written.
        route: String,
        /// What is wrong.
        reason: String,
    },
    /// A directive that cannot work.
    #[error("{kind} `{directive}`: {reason}")]
    Directive {
        /// `output` or `input`.
        kind: &'static str,
        /// The directive as written.
        directive: String,
        /// What is wrong.
        reason: String,
    },
    /// An input cannot be listened on.
    #[error(transparent)]
    Listen(#[from] LinkError),
}

fn route_err(route: &str, reason: impl Into<String>) -> ShareError {
    ShareError::Route {
        route: route.to_string(),
        reason: reason.into(),
    }
}

fn dir_err(kind: &'static str, directive: &str, reason: impl Into<String>) -> ShareError {
    ShareError::Directive {
        kind,
        directive: directive.to_string(),
        reason: reason.into(),
    }
}

/// pShare's fixed tick.
pub const SHARE_PERIOD: Duration = Duration::from_millis(25);

/// A route: `host:port`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Route {
    /// Host as written.
    pub host: String,
    /// Port.
    pub port: u16,
}

impl Route {
    /// Parse `host:port` (multicast routes are refused).
    pub fn parse(s: &str) -> Result<Route, ShareError> {
        let s = s.trim();
        if s.starts_with("multicast_") {
            return Err(route_err(s, "multicast routes are not supported"));
        }
        let (h, p) = s
            .rsplit_once(':')
            .ok_or_else(|| route_err(s, "not host:port"))?;
        let port = p
            .trim()
            .parse::<u16>()
            .map_err(|_| route_err(s, "bad port"))?;
        if h.trim().is_empty() {
            return Err(route_err(s, "no host"));
        }
        Ok(Route {
            host: h.trim().to_string(),
            port,
        })
    }

    fn addr(&self) -> Result<SocketAddrV4, LinkError> {
        resolve_host(&self.host).map(|ip| SocketAddrV4::new(ip, self.port))
    }
}

/// An output directive.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Variable shared.
    pub src: String,
    /// Name on arrival.
    pub dest: String,
    /// Where to.
    pub routes: Vec<Route>,
    /// Max sends per second per route (0: every notification).
    pub frequency: f64,
    /// Seconds active after creation (negative: forever).
    pub duration: f64,
    /// Max datagrams per route (`None`: unlimited).
    pub max_shares: Option<u32>,
}

/// An input directive.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Where to listen.
    pub routes: Vec<Route>,
    /// Glob patterns of the names accepted (empty: all).
    pub white_list: Vec<String>,
}

fn tokens(s: &str) -> BTreeMap<String, String> {
    let s: String = s.chars().filter(|c| *c != ' ').collect();
    let mut t = BTreeMap::new();
    for f in s.split(',') {
        if let Some((k, v)) = f.split_once('=') {
            t.entry(k.to_string()).or_insert_with(|| v.to_string());
        }
    }
    t
}

fn routes(s: &str) -> Result<Vec<Route>, ShareError> {
    s.split('&').map(Route::parse).collect()
}

/// Parse a long-form output directive.
pub fn parse_output_long(s: &str) -> Result<Output, ShareError> {
    let t = tokens(s);
    let src = t
        .get("src_name")
        .filter(|v| !v.is_empty())
        .ok_or_else(|| dir_err("output", s, "no src_name"))?
        .clone();
    if src.contains(['*', '?', ':']) {
        return Err(dir_err("output", s, "wildcard outputs are not supported"));
    }
    let route = t
        .get("route")
        .filter(|v| !v.is_empty())
        .ok_or_else(|| dir_err("output", s, "no route"))?;
    let num = |k: &str, d: f64| -> Result<f64, ShareError> {
        match t.get(k) {
            Some(v) => v
                .parse::<f64>()
                .map_err(|_| dir_err("output", s, format!("{k} `{v}` is not a number"))),
            None => Ok(d),
        }
    };
    let max = num("max_shares", -1.0)?;
    Ok(Output {
        dest: t
            .get("dest_name")
            .filter(|v| !v.is_empty())
            .cloned()
            .unwrap_or_else(|| src.clone()),
        src,
        routes: routes(route)?,
        frequency: num("frequency", 0.0)?,
        duration: num("duration", -1.0)?,
        max_shares: (max >= 0.0).then_some(max as u32),
    })
}

/// Parse a short-form output directive: `SRC->R1 & R2`, each `[DEST:]host:port[@FREQ]`.
pub fn parse_output_short(s: &str) -> Result<Vec<Output>, ShareError> {
    let (src, rest) = s
        .split_once("->")
        .ok_or_else(|| dir_err("output", s, "no `->`"))?;
    let src = src.trim().to_string();
    let mut out = Vec::new();
    for r in rest.split('&') {
        let r = r.trim();
        let (r, freq) = match r.split_once('@') {
            Some((a, f)) => (a, f.trim().parse::<f64>().unwrap_or(0.0)),
            None => (r, 0.0),
        };
        let parts: Vec<&str> = r.split(':').collect();
        let (dest, route) = match parts.len() {
            2 => (src.clone(), Route::parse(r)?),
            3 => (
                parts[0].trim().to_string(),
                Route::parse(&parts[1..].join(":"))?,
            ),
            _ => return Err(dir_err("output", s, format!("bad route `{r}`"))),
        };
        out.push(Output {
            src: src.clone(),
            dest,
            routes: vec![route],
            frequency: freq,
            duration: -1.0,
            max_shares: None,
        });
    }
    Ok(out)
}

/// Parse a long-form input directive.
pub fn parse_input(s: &str) -> Result<Input, ShareError> {
    let t = tokens(s);
    let route = t
        .get("route")
        .filter(|v| !v.is_empty())
        .ok_or_else(|| dir_err("input", s, "no route"))?;
    let white_list = t
        .get("white_list")
        .map(|w| {
            w.split('&')
                .filter(|p| !p.is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    Ok(Input {
        routes: routes(route)?,
        white_list,
    })
}

/// The `ProcessConfig = pShare` block, parsed.
#[derive(Debug, Clone, Default)]
pub struct ShareConfig {
    /// Outputs.
    pub outputs: Vec<Output>,
    /// Inputs.
    pub inputs: Vec<Input>,
    /// Problems (directives skipped).
    pub warnings: Vec<String>,
}

impl ShareConfig {
    /// From the block's pairs. A long-form error stops the rest of the block, as in the
    /// reference; a short-form error skips that directive.
    pub fn from_pairs(pairs: &[(String, String)]) -> ShareConfig {
        let mut c = ShareConfig::default();
        let mut outs = Vec::new();
        let mut ins = Vec::new();
        for (k, v) in pairs {
            match k.to_ascii_lowercase().as_str() {
                "output" => outs.push(v.clone()),
                "input" => ins.push(v.clone()),
                _ => {}
            }
        }
        for v in outs {
            if v.contains("route") || v.contains("Route") {
                match parse_output_long(&v) {
                    Ok(o) => c.outputs.push(o),
                    Err(e) => {
                        c.warnings
                            .push(format!("{e}; the rest of the block is skipped"));
                        return c;
                    }
                }
            } else {
                match parse_output_short(&v) {
                    Ok(o) => c.outputs.extend(o),
                    Err(e) => c.warnings.push(e.to_string()),
                }
            }
        }
        for v in ins {
            match parse_input(&v) {
                Ok(i) => c.inputs.push(i),
                Err(e) => {
                    c.warnings
                        .push(format!("{e}; the rest of the block is skipped"));
                    return c;
                }
            }
        }
        c
    }
}

/// Options the deployment gives pShare over its block.
#[derive(Debug, Clone, Default)]
pub struct ShareOptions {
    /// Accept every name whatever the white lists say (m2_berta's reference traces were
    /// recorded with its white list deleted, spec §12.9.7).
    pub ignore_white_list: bool,
    /// Listen here instead of the first input route (port 0: any free port); with no
    /// input in the block, an input on this address is added.
    pub listen: Option<Route>,
}

struct OutRoute {
    dest: String,
    route: Route,
    addr: Option<SocketAddrV4>,
    frequency: f64,
    duration: f64,
    max_shares: u32,
    created: f64,
    shares: u32,
    last_sent: f64,
}

struct Listen {
    host: String,
    port: u16,
    white_list: Vec<String>,
}

/// The pShare app.
pub struct ShareApp {
    io: crate::apps::AppIo,
    community: String,
    cmd_var: String,
    link: Box<dyn Link>,
    routes: BTreeMap<String, Vec<OutRoute>>,
    registered: BTreeSet<String>,
    inputs: Vec<Listen>,
    ignore_white_list: bool,
    start: Option<f64>,
    last_summary: Option<f64>,
    pending: Vec<Output>,
    rx: Vec<(u16, Vec<u8>)>,
    /// Datagrams sent, received, rejected (bad or white-listed out).
    pub counts: (u64, u64, u64),
}

impl ShareApp {
    /// A pShare named `name` on `client` over `link`; binding errors are returned.
    pub fn new(
        name: &str,
        client: Client,
        mut link: Box<dyn Link>,
        cfg: &ShareConfig,
        opts: &ShareOptions,
    ) -> Result<ShareApp, ShareError> {
        let community = client.bus().community().to_string();
        let cmd_var = format!("{}_CMD", name.to_ascii_uppercase());
        let io = crate::apps::AppIo::new(name, client, SHARE_PERIOD, [cmd_var.as_str()]);
        let mut inputs_cfg = cfg.inputs.clone();
        if let Some(l) = &opts.listen {
            match inputs_cfg.first_mut() {
                Some(i) if !i.routes.is_empty() => i.routes[0] = l.clone(),
                _ => inputs_cfg.insert(
                    0,
                    Input {
                        routes: vec![l.clone()],
                        white_list: Vec::new(),
                    },
                ),
            }
        }
        let mut inputs = Vec::new();
        for i in &inputs_cfg {
            for r in &i.routes {
                if inputs
                    .iter()
                    .any(|l: &Listen| l.host == r.host && l.port == r.port)
                {
                    break;
                }
                let port = link.listen(&r.host, r.port)?;
                tracing::info!(community = %community, host = %r.host, port, "pShare listening");
                inputs.push(Listen {
                    host: r.host.clone(),
                    port,
                    white_list: i.white_list.clone(),
                });
            }
        }
        Ok(ShareApp {
            io,
            community,
            cmd_var,
            link,
            routes: BTreeMap::new(),
            registered: BTreeSet::new(),
            inputs,
            ignore_white_list: opts.ignore_white_list,
            start: None,
            last_summary: None,
            pending: cfg.outputs.clone(),
            rx: Vec::new(),
            counts: (0, 0, 0),
        })
    }

    /// The ports listened on.
    pub fn ports(&self) -> Vec<u16> {
        self.inputs.iter().map(|l| l.port).collect()
    }

    fn add_output(&mut self, o: &Output, now: f64) {
        for r in &o.routes {
            let addr = match r.addr() {
                Ok(a) => Some(a),
                Err(e) => {
                    tracing::warn!(error = %e, "pShare: route skipped");
                    continue;
                }
            };
            let list = self.routes.entry(o.src.clone()).or_default();
            let restated = list.iter_mut().find(|x| x.dest == o.dest && x.route == *r);
            match restated {
                Some(x) => {
                    x.frequency = o.frequency;
                    x.created = now;
                    x.shares = 0;
                    x.last_sent = f64::NEG_INFINITY;
                    if o.duration == 0.0 {
                        x.duration = -1.0;
                        x.max_shares = 1;
                        self.io.client().unsubscribe(&o.src);
                        self.io.client().subscribe(&o.src, Duration::ZERO);
                    } else {
                        x.duration = o.duration;
                        x.max_shares = o.max_shares.unwrap_or(u32::MAX);
                    }
                }
                None => list.push(OutRoute {
                    dest: o.dest.clone(),
                    route: r.clone(),
                    addr,
                    frequency: o.frequency,
                    duration: o.duration,
                    max_shares: o.max_shares.unwrap_or(u32::MAX),
                    created: now,
                    shares: 0,
                    last_sent: f64::NEG_INFINITY,
                }),
            }
        }
        if self.registered.insert(o.src.clone()) {
            self.io.client().subscribe(&o.src, Duration::ZERO);
        }
    }

    fn command(&mut self, s: &str, now: f64) {
        let t = tokens(s);
        let cmd = t.get("cmd").map(|c| c.to_ascii_lowercase());
        let rest: String = s
            .split(',')
            .filter(|f| !f.trim_start().starts_with("cmd="))
            .collect::<Vec<_>>()
            .join(",");
        match cmd.as_deref() {
            Some("output") => match parse_output_long(&rest) {
                Ok(o) => self.add_output(&o, now),
                Err(e) => tracing::warn!(cmd = s, error = %e, "pShare: bad command"),
            },
            Some("input") => match parse_input(&rest) {
                Ok(i) => {
                    for r in &i.routes {
                        if self
                            .inputs
                            .iter()
                            .any(|l| l.host == r.host && l.port == r.port)
                        {
                            break;
                        }
                        match self.link.listen(&r.host, r.port) {
                            Ok(port) => self.inputs.push(Listen {
                                host: r.host.clone(),
                                port,
                                white_list: i.white_list.clone(),
                            }),
                            Err(e) => tracing::warn!(error = %e, "pShare: input not added"),
                        }
                    }
                }
                Err(e) => tracing::warn!(cmd = s, error = %e, "pShare: bad command"),
            },
            _ => tracing::warn!(cmd = s, "pShare: unknown command"),
        }
    }

    fn send(&mut self, var: &Var, now: f64) {
        let Some(list) = self.routes.get_mut(&var.name) else {
            return;
        };
        let mut m = Message::new(MsgType::Notify, "");
        m.source.clone_from(&var.source);
        m.source_aux.clone_from(&var.source_aux);
        m.community = if var.community.is_empty() {
            self.community.clone()
        } else {
            var.community.clone()
        };
        m.time = var.time.as_secs_f64();
        match &var.value {
            Value::Double(d) => {
                m.data_type = DataType::Double;
                m.dval = *d;
            }
            Value::String(s) => {
                m.data_type = DataType::String;
                m.sval = s.clone().into_bytes().into();
            }
            Value::Binary(b) => {
                m.data_type = DataType::Binary;
                m.sval = b.clone();
            }
        }
        for r in list.iter_mut() {
            // §12.9.3's rules, in order.
            let expired = r.duration >= 0.0 && now - r.created > r.duration;
            let ok = if r.duration == 0.0 && r.shares < r.max_shares {
                true
            } else if expired || r.shares >= r.max_shares {
                false
            } else {
                !(r.frequency > 0.0 && now - r.last_sent < 1.0 / r.frequency)
            };
            if !ok {
                continue;
            }
            m.key.clone_from(&r.dest);
            let d = match encode_datagram(&m) {
                Ok(d) => d,
                Err(e) => {
                    tracing::warn!(error = %e, "pShare: not sent");
                    return;
                }
            };
            if let Some(a) = r.addr {
                self.link.send(a, &d);
                self.counts.0 += 1;
            }
            r.shares = r.shares.saturating_add(1);
            r.last_sent = now;
        }
    }

    fn receive(&mut self, now: Timestamp) {
        self.rx.clear();
        self.link.recv(&mut self.rx);
        let rx = std::mem::take(&mut self.rx);
        let mut posts = Vec::new();
        for (port, d) in &rx {
            let m = match decode_datagram(d) {
                Ok(m) => m,
                Err(e) => {
                    self.counts.2 += 1;
                    tracing::debug!(error = %e, "pShare: datagram dropped");
                    continue;
                }
            };
            let wl = self
                .inputs
                .iter()
                .find(|l| l.port == *port)
                .map(|l| l.white_list.as_slice())
                .unwrap_or(&[]);
            if !self.ignore_white_list
                && !wl.is_empty()
                && !wl.iter().any(|p| glob_match(p, &m.key))
            {
                self.counts.2 += 1;
                continue;
            }
            if self.registered.contains(&m.key) || m.key == self.cmd_var {
                continue;
            }
            let value = match m.data_type {
                DataType::Double => Value::Double(m.dval),
                DataType::Binary => Value::Binary(m.sval.clone()),
                _ => Value::String(String::from_utf8_lossy(&m.sval).into_owned()),
            };
            self.counts.1 += 1;
            let time = if m.time.is_finite() {
                Timestamp::from_secs_f64(m.time)
            } else {
                now
            };
            let mut v = Var::new(m.key, value, m.source, time);
            v.source_aux = m.source_aux;
            v.community = if m.community == self.community {
                String::new()
            } else {
                m.community
            };
            if v.source.is_empty() {
                v.source = "pShare".into();
            }
            posts.push(v);
        }
        self.rx = rx;
        crate::apps::post_many(self.io.client(), posts);
    }

    fn summaries(&self, now: Timestamp) {
        let outs: Vec<String> = self
            .routes
            .iter()
            .map(|(src, rs)| {
                let r: Vec<String> = rs
                    .iter()
                    .map(|r| format!("{}:{}:{}", r.dest, r.route.host, r.route.port))
                    .collect();
                format!("{src}->{}", r.join(" & "))
            })
            .collect();
        let mut ins: Vec<(&str, u16)> = self
            .inputs
            .iter()
            .map(|l| (l.host.as_str(), l.port))
            .collect();
        ins.sort();
        let ins: Vec<String> = ins.iter().map(|(h, p)| format!("{h}:{p}")).collect();
        crate::apps::post(
            self.io.client(),
            "PSHARE_OUTPUT_SUMMARY",
            Value::String(outs.join(", ")),
            "",
            now,
        );
        crate::apps::post(
            self.io.client(),
            "PSHARE_INPUT_SUMMARY",
            Value::String(ins.join(",")),
            "",
            now,
        );
    }
}

impl App for ShareApp {
    fn name(&self) -> &str {
        self.io.name()
    }

    fn period(&self) -> Duration {
        SHARE_PERIOD
    }

    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        let start = *self.start.get_or_insert(t);
        if !self.pending.is_empty() {
            for o in std::mem::take(&mut self.pending) {
                self.add_output(&o, t);
            }
        }
        let mail: Vec<Arc<Var>> = self.io.drain().to_vec();
        for m in &mail {
            if m.name == self.cmd_var {
                if m.time.as_secs_f64() >= start {
                    if let Some(s) = m.value.as_str() {
                        let s = s.to_string();
                        self.command(&s, t);
                    }
                }
                continue;
            }
            self.send(m, t);
        }
        self.receive(now);
        if self.last_summary.is_none_or(|l| t - l >= 1.0) && t - start >= 1.0 {
            self.last_summary = Some(t);
            self.summaries(now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::{Bus, BusConfig};
    use crate::clock::Clock;
    use crate::fleet::link::{LinkFaults, SimNet};

    fn community(name: &str, clock: &Clock) -> Bus {
        Bus::new(
            clock.clone(),
            BusConfig {
                community: name.into(),
            },
        )
    }

    #[test]
    fn routes_white_lists_loop_guard_and_commands() {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1000.0));
        let net = SimNet::new(clock.clone(), LinkFaults::default());
        let abe = community("abe", &clock);
        let shore = community("shoreside", &clock);
        let cfg_abe = ShareConfig::from_pairs(&[(
            "input".into(),
            "route=localhost:9201,white_list=DEPLOY".into(),
        )]);
        let cfg_shore = ShareConfig::from_pairs(&[
            ("input".into(), "route=localhost:9200".into()),
            (
                "output".into(),
                "src_name=DEPLOY_ALL,dest_name=DEPLOY,route=localhost:9201".into(),
            ),
            ("output".into(), "UP_LOITER->localhost:9201".into()),
        ]);
        let mut a = ShareApp::new(
            "pShare",
            abe.connect("pShare", Default::default()).unwrap(),
            Box::new(net.link()),
            &cfg_abe,
            &ShareOptions::default(),
        )
        .unwrap();
        let mut s = ShareApp::new(
            "pShare",
            shore.connect("pShare", Default::default()).unwrap(),
            Box::new(net.link()),
            &cfg_shore,
            &ShareOptions::default(),
        )
        .unwrap();
        let watch = abe.connect("watch", Default::default()).unwrap();
        watch.subscribe("DEPLOY", Duration::ZERO);
        watch.subscribe("UP_LOITER", Duration::ZERO);
        let shore_watch = shore.connect("watch", Default::default()).unwrap();
        shore_watch.subscribe("NODE_REPORT", Duration::ZERO);
        let poker = shore.connect("uPokeDB", Default::default()).unwrap();
        let abe_poker = abe.connect("pNodeReporter", Default::default()).unwrap();
        let mut t = 1000.0;
        let mut step = |a: &mut ShareApp, s: &mut ShareApp| {
            t += 0.025;
            mock.set(Timestamp::from_secs_f64(t));
            s.tick(Timestamp::from_secs_f64(t));
            a.tick(Timestamp::from_secs_f64(t));
        };
        step(&mut a, &mut s);
        poker.publish_string("DEPLOY_ALL", "true").unwrap();
        poker.publish_string("UP_LOITER", "speed=2").unwrap();
        // abe asks, by command, to share its reports with the shore.
        abe_poker
            .publish_string(
                "PSHARE_CMD",
                "cmd=output,src_name=NODE_REPORT_LOCAL,dest_name=NODE_REPORT,route=localhost:9200",
            )
            .unwrap();
        step(&mut a, &mut s);
        abe_poker
            .publish_string("NODE_REPORT_LOCAL", "NAME=abe,X=1,Y=2")
            .unwrap();
        for _ in 0..4 {
            step(&mut a, &mut s);
        }
        let mut got = Vec::new();
        watch.try_recv_many(&mut got, usize::MAX);
        let names: Vec<&str> = got.iter().map(|m| m.name.as_str()).collect();
        // DEPLOY passes abe's white list, UP_LOITER does not.
        assert_eq!(names, ["DEPLOY"], "{got:?}");
        assert_eq!(got[0].community, "shoreside");
        assert_eq!(got[0].source, "uPokeDB");
        let mut rep = Vec::new();
        shore_watch.try_recv_many(&mut rep, usize::MAX);
        assert_eq!(rep.len(), 1, "{rep:?}");
        assert_eq!(rep[0].community, "abe");
        assert_eq!(rep[0].value.as_str(), Some("NAME=abe,X=1,Y=2"));
        // The loop guard: a datagram named like a variable the shore exports is dropped.
        let mut m = Message::notify_string("DEPLOY_ALL", "false", 1.0);
        m.community = "abe".into();
        let mut l = net.link();
        l.send(
            SocketAddrV4::new(std::net::Ipv4Addr::LOCALHOST, 9200),
            &encode_datagram(&m).unwrap(),
        );
        step(&mut a, &mut s);
        assert_eq!(
            shore.get("DEPLOY_ALL").unwrap().value.as_str(),
            Some("true")
        );
        // Garbage is counted and dropped.
        l.send(
            SocketAddrV4::new(std::net::Ipv4Addr::LOCALHOST, 9200),
            b"junk",
        );
        step(&mut a, &mut s);
        assert!(s.counts.2 >= 1);
        // Summaries after a second.
        for _ in 0..50 {
            step(&mut a, &mut s);
        }
        let out = shore.get("PSHARE_OUTPUT_SUMMARY").unwrap();
        assert_eq!(
            out.value.as_str(),
            Some("DEPLOY_ALL->DEPLOY:localhost:9201, UP_LOITER->UP_LOITER:localhost:9201")
        );
        assert_eq!(
            abe.get("PSHARE_INPUT_SUMMARY").unwrap().value.as_str(),
            Some("localhost:9201")
        );
    }

    #[test]
    fn directives() {
        let o = parse_output_long(
            "src_name = NODE_REPORT_LOCAL, dest_name=NODE_REPORT, route=localhost:9200 & 10.0.0.2:9201, frequency=2",
        )
        .unwrap();
        assert_eq!(o.src, "NODE_REPORT_LOCAL");
        assert_eq!(o.dest, "NODE_REPORT");
        assert_eq!(o.routes.len(), 2);
        assert_eq!(o.frequency, 2.0);
        assert_eq!(o.max_shares, None);
        assert!(parse_output_long("dest_name=X,route=localhost:9000").is_err());
        assert!(parse_output_long("src_name=X,route=localhost").is_err());
        let s = parse_output_short("X->Y:localhost:9021@1 & localhost:9022").unwrap();
        assert_eq!(s[0].dest, "Y");
        assert_eq!(s[0].frequency, 1.0);
        assert_eq!(s[1].dest, "X");
        assert_eq!(s[1].routes[0].port, 9022);
        let i = parse_input(
            "route =  localhost:9201, white_list=DEPLOY & MOOS_MANUAL_OVERRIDE & NODE_BROKER_ACK",
        )
        .unwrap();
        assert_eq!(i.routes[0].port, 9201);
        assert_eq!(
            i.white_list,
            ["DEPLOY", "MOOS_MANUAL_OVERRIDE", "NODE_BROKER_ACK"]
        );
        // A long-form error stops the rest of the block.
        let c = ShareConfig::from_pairs(&[
            ("output".into(), "src_name=A,route=localhost:1".into()),
            ("Output".into(), "route=localhost:2".into()),
            ("input".into(), "route=localhost:3".into()),
        ]);
        assert_eq!(c.outputs.len(), 1);
        assert!(c.inputs.is_empty());
        assert_eq!(c.warnings.len(), 1);
        assert!(Route::parse("multicast_7").is_err());
    }
}
