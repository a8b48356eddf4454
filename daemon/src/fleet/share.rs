//! pShare (spec §12.9): the app that bridges variables between communities over UDP.
//!
//! * Configuration ([`ShareConfig`]): `output` lines in long form (`src_name=…,route=…`)
//!   or short form (`SRC->[DEST:]host:port[@FREQ] & …`, `SRC->[DEST:]multicast_N[@FREQ]`),
//!   `input` lines in long form with an optional `white_list`, and the block keys
//!   `multicast_address`, `multicast_base_port`, `verbose` (§12.9.1); `PSHARE_CMD` adds
//!   routes while running (the brokers' way, §12.9.4).
//! * Routes ([`Route`]): `host:port` (unicast) or `multicast_N`, which means the block's
//!   group address at port `multicast_base_port + N` (default `224.1.1.11`, 24460 + N), for
//!   outputs and inputs alike, so a fleet on one LAN needs no per-host addresses.
//! * Output: every notification of a routed variable is sent as one datagram
//!   ([`backseat_protocols::pshare`]) to each route, subject to the route's frequency,
//!   duration and share count (§12.9.3), keeping the writer's source, time and community.
//! * Wildcard outputs (§12.9.2): a `src_name` with `*`, `?` or `:` is `VARPAT[:APPPAT]`,
//!   matched with the MOOS glob against the variable name and its writer; pShare
//!   registers the pattern with the bus, and the first notification of a matching
//!   variable that has no concrete route yet creates one for it (renamed as
//!   [`wildcard_dest`] says) and is sent. Where several wildcard directives match a
//!   variable, each of them makes its routes (in directive order); the new routes'
//!   duration counts from that first notification.
//! * Input: every datagram on a listened port or joined group that passes the white list
//!   and the loop guard (a variable this pShare itself exports is never imported) is
//!   posted with the sender's source, time and community.
//! * `PSHARE_OUTPUT_SUMMARY` / `PSHARE_INPUT_SUMMARY` about once a second (multicast
//!   entries as `DEST:GROUP:PORT:multicast_N` and `GROUP:PORT:multicast_N`).
//! * `verbose = true` logs every datagram sent and posted at `info` (else at `debug`).
//!
//! Errors: a `multicast_address` that is not an IPv4 multicast address stops start-up
//! ([`ShareError::Key`]) rather than sharing on another group than the one written; a
//! `multicast_base_port` outside 0–65535 is reported and the default kept, as the
//! reference does. The app ticks at pShare's fixed 40 Hz whatever the block's AppTick
//! says, as the reference does.

use std::collections::{BTreeMap, BTreeSet};
use std::net::{Ipv4Addr, SocketAddrV4};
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
    /// A route that is neither `host:port` nor `multicast_N`.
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
    /// A block key whose value cannot work.
    #[error("pShare {key} = `{value}`: {reason}")]
    Key {
        /// The key.
        key: &'static str,
        /// Its value as written.
        value: String,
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

/// The default multicast group of every channel.
pub const DEFAULT_MULTICAST_ADDRESS: Ipv4Addr = Ipv4Addr::new(224, 1, 1, 11);
/// The default UDP port of multicast channel 0.
pub const DEFAULT_MULTICAST_BASE_PORT: u16 = 24_460;

/// Where `multicast_N` goes: the group address, and channel N's port `base_port + N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MulticastGroup {
    /// The group address used by every channel.
    pub address: Ipv4Addr,
    /// The port of channel 0.
    pub base_port: u16,
}

impl Default for MulticastGroup {
    fn default() -> Self {
        MulticastGroup {
            address: DEFAULT_MULTICAST_ADDRESS,
            base_port: DEFAULT_MULTICAST_BASE_PORT,
        }
    }
}

impl MulticastGroup {
    /// The group and port of channel `n`.
    pub fn channel(&self, n: u32) -> Result<SocketAddrV4, ShareError> {
        let port = u32::from(self.base_port)
            .checked_add(n)
            .and_then(|p| u16::try_from(p).ok())
            .ok_or_else(|| {
                route_err(
                    &format!("multicast_{n}"),
                    format!(
                        "port {} + {n} is beyond 65535 (multicast_base_port)",
                        self.base_port
                    ),
                )
            })?;
        Ok(SocketAddrV4::new(self.address, port))
    }
}

/// A route: `host:port` or `multicast_N`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Route {
    /// Unicast UDP to (or, for an input, on) `host:port`.
    Unicast {
        /// Host as written.
        host: String,
        /// Port.
        port: u16,
    },
    /// Multicast channel N: the group address at `multicast_base_port + N`.
    Multicast(u32),
}

impl std::fmt::Display for Route {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Route::Unicast { host, port } => write!(f, "{host}:{port}"),
            Route::Multicast(n) => write!(f, "multicast_{n}"),
        }
    }
}

impl Route {
    /// Parse `host:port` or `multicast_N` (N decimal).
    pub fn parse(s: &str) -> Result<Route, ShareError> {
        let s = s.trim();
        if let Some(n) = s.strip_prefix("multicast_") {
            let n = n
                .parse::<u32>()
                .map_err(|_| route_err(s, "multicast_N needs a decimal channel number N"))?;
            return Ok(Route::Multicast(n));
        }
        let (h, p) = s
            .rsplit_once(':')
            .ok_or_else(|| route_err(s, "not host:port or multicast_N"))?;
        let port = p
            .trim()
            .parse::<u16>()
            .map_err(|_| route_err(s, "bad port"))?;
        if h.trim().is_empty() {
            return Err(route_err(s, "no host"));
        }
        Ok(Route::Unicast {
            host: h.trim().to_string(),
            port,
        })
    }

    /// A unicast route.
    pub fn unicast(host: &str, port: u16) -> Route {
        Route::Unicast {
            host: host.to_string(),
            port,
        }
    }

    /// The socket address it names (`group` resolves multicast channels).
    pub fn addr(&self, group: &MulticastGroup) -> Result<SocketAddrV4, ShareError> {
        match self {
            Route::Unicast { host, port } => resolve_host(host)
                .map(|ip| SocketAddrV4::new(ip, *port))
                .map_err(|e| route_err(&self.to_string(), e.to_string())),
            Route::Multicast(n) => group.channel(*n),
        }
    }

    /// True for `multicast_N`.
    pub fn is_multicast(&self) -> bool {
        matches!(self, Route::Multicast(_))
    }
}

/// True when `src_name` is a wildcard share (`*`, `?` or `:` in it, §12.9.2).
pub fn is_wildcard(src_name: &str) -> bool {
    src_name.contains(['*', '?', ':'])
}

/// Split a wildcard `src_name` into (VARPAT, APPPAT); APPPAT defaults to `*`.
pub fn wildcard_patterns(src_name: &str) -> (&str, &str) {
    match src_name.split_once(':') {
        Some((v, a)) => (v, a),
        None => (src_name, "*"),
    }
}

/// The name a variable `var` matched by the wildcard `var_pat` arrives under, given the
/// directive's `dest` (§12.9.2): unchanged when `dest` has `*` or `?`; with `dest` exactly
/// `^` and one `*` at the start or end of `var_pat`, the part the `*` matched; otherwise
/// `dest` prefixed to `var`.
pub fn wildcard_dest(var_pat: &str, dest: &str, var: &str) -> String {
    if dest.contains(['*', '?']) {
        return var.to_string();
    }
    if dest == "^" && var_pat.matches('*').count() == 1 {
        // The glob matched, so the pattern's other characters (`?` included) cover
        // exactly as many characters of `var`; the `*` took the rest.
        let fixed = var_pat.chars().count() - 1;
        let chars: Vec<char> = var.chars().collect();
        if let Some(keep) = chars.len().checked_sub(fixed) {
            if var_pat.starts_with('*') {
                return chars[..keep].iter().collect();
            }
            if var_pat.ends_with('*') {
                return chars[fixed..].iter().collect();
            }
        }
    }
    format!("{dest}{var}")
}

/// An output directive.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Variable shared, or a wildcard pattern `VARPAT[:APPPAT]`.
    pub src: String,
    /// Name on arrival (for a wildcard: the renaming rule of [`wildcard_dest`]).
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

/// Parse a short-form output directive: `SRC->R1 & R2`, each `[DEST:]host:port[@FREQ]`
/// or `[DEST:]multicast_N[@FREQ]`.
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
        let multicast = parts
            .last()
            .is_some_and(|p| p.trim().starts_with("multicast_"));
        let (dest, route) = match (multicast, parts.len()) {
            (true, 1) | (false, 2) => (src.clone(), Route::parse(r)?),
            (true, 2) | (false, 3) => (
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
    /// `multicast_address` and `multicast_base_port`.
    pub multicast: MulticastGroup,
    /// `multicast_address` as written when it is not a multicast address (start-up
    /// fails with [`ShareError::Key`]).
    pub bad_multicast_address: Option<String>,
    /// `verbose`.
    pub verbose: bool,
    /// Problems (directives skipped).
    pub warnings: Vec<String>,
}

fn is_true(v: &str) -> bool {
    matches!(
        v.trim().to_ascii_lowercase().as_str(),
        "true" | "1" | "yes" | "on"
    )
}

impl ShareConfig {
    /// From the block's pairs. A long-form error stops the rest of the block, as in the
    /// reference; a short-form error skips that directive.
    pub fn from_pairs(pairs: &[(String, String)]) -> ShareConfig {
        let mut c = ShareConfig::default();
        let mut outs = Vec::new();
        let mut ins = Vec::new();
        let mut address = None;
        let mut base = None;
        let mut verbose = None;
        for (k, v) in pairs {
            match k.to_ascii_lowercase().as_str() {
                "output" => outs.push(v.clone()),
                "input" => ins.push(v.clone()),
                "multicast_address" => address = Some(v.trim().to_string()),
                "multicast_base_port" => base = Some(v.trim().to_string()),
                "verbose" => verbose = Some(v.clone()),
                // CMOOSApp's own keys.
                "apptick" | "commstick" | "maxapptick" | "iteratemode" | "maxiterateinterval"
                | "quiet" | "debug" => {}
                other => c.warnings.push(format!(
                    "`{other}` is not a pShare key (output, input, multicast_address, \
                     multicast_base_port, verbose); ignored"
                )),
            }
        }
        // As the reference: a base port out of range keeps the default and leaves
        // `multicast_address` and `verbose` unread.
        let mut read_rest = true;
        if let Some(b) = base {
            match b.parse::<i64>().ok().and_then(|p| u16::try_from(p).ok()) {
                Some(p) => c.multicast.base_port = p,
                None => {
                    read_rest = false;
                    c.warnings.push(format!(
                        "multicast_base_port `{b}` is not a port in 0..65535: the default \
                         {DEFAULT_MULTICAST_BASE_PORT} is kept and multicast_address and \
                         verbose are not read"
                    ));
                }
            }
        }
        if read_rest {
            if let Some(a) = address {
                match a.parse::<Ipv4Addr>() {
                    Ok(ip) if ip.is_multicast() => c.multicast.address = ip,
                    _ => c.bad_multicast_address = Some(a),
                }
            }
            c.verbose = verbose.as_deref().is_some_and(is_true);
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
    /// Replaces the block's `multicast_address`.
    pub multicast_address: Option<Ipv4Addr>,
    /// Replaces the block's `multicast_base_port`.
    pub multicast_base_port: Option<u16>,
    /// Called after every tick (the shoreside's systemd watchdog heartbeat).
    pub heartbeat: Option<Heartbeat>,
}

/// A callback run after each of pShare's ticks.
#[derive(Clone)]
pub struct Heartbeat(pub Arc<dyn Fn() + Send + Sync>);

impl std::fmt::Debug for Heartbeat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Heartbeat")
    }
}

struct OutRoute {
    dest: String,
    route: Route,
    addr: SocketAddrV4,
    frequency: f64,
    duration: f64,
    max_shares: u32,
    created: f64,
    shares: u32,
    last_sent: f64,
}

impl OutRoute {
    /// `DEST:HOST:PORT`, or `DEST:GROUP:PORT:multicast_N`.
    fn summary(&self) -> String {
        match &self.route {
            Route::Unicast { host, port } => format!("{}:{host}:{port}", self.dest),
            Route::Multicast(n) => format!(
                "{}:{}:{}:multicast_{n}",
                self.dest,
                self.addr.ip(),
                self.addr.port()
            ),
        }
    }
}

struct Listen {
    route: Route,
    /// Host as written, or the group address.
    host: String,
    port: u16,
    white_list: Vec<String>,
}

impl Listen {
    /// `HOST:PORT`, or `GROUP:PORT:multicast_N`.
    fn summary(&self) -> String {
        match self.route {
            Route::Unicast { .. } => format!("{}:{}", self.host, self.port),
            Route::Multicast(n) => format!("{}:{}:multicast_{n}", self.host, self.port),
        }
    }
}

/// A wildcard output directive waiting for variables to match.
struct WildcardOut {
    var_pat: String,
    app_pat: String,
    out: Output,
}

/// The pShare app.
pub struct ShareApp {
    io: crate::apps::AppIo,
    community: String,
    cmd_var: String,
    link: Box<dyn Link>,
    group: MulticastGroup,
    routes: BTreeMap<String, Vec<OutRoute>>,
    wildcards: Vec<WildcardOut>,
    registered: BTreeSet<String>,
    inputs: Vec<Listen>,
    ignore_white_list: bool,
    verbose: bool,
    heartbeat: Option<Heartbeat>,
    start: Option<f64>,
    last_summary: Option<f64>,
    pending: Vec<Output>,
    rx: Vec<(u16, Vec<u8>)>,
    /// Datagrams sent, received, rejected (bad or white-listed out).
    pub counts: (u64, u64, u64),
}

/// Listen on `route` (a multicast channel joins `group`).
fn open_input(
    link: &mut dyn Link,
    group: &MulticastGroup,
    route: &Route,
    white_list: &[String],
) -> Result<Listen, ShareError> {
    let (host, port) = match route {
        Route::Unicast { host, port } => (host.clone(), link.listen(host, *port)?),
        Route::Multicast(_) => {
            let a = route.addr(group)?;
            (
                a.ip().to_string(),
                link.listen_multicast(*a.ip(), a.port())?,
            )
        }
    };
    Ok(Listen {
        route: route.clone(),
        host,
        port,
        white_list: white_list.to_vec(),
    })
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
        if let Some(a) = &cfg.bad_multicast_address {
            return Err(ShareError::Key {
                key: "multicast_address",
                value: a.clone(),
                reason: "not an IPv4 multicast address (224.0.0.0 to 239.255.255.255)".into(),
            });
        }
        let mut group = cfg.multicast;
        if let Some(a) = opts.multicast_address {
            group.address = a;
        }
        if let Some(p) = opts.multicast_base_port {
            group.base_port = p;
        }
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
        let mut inputs: Vec<Listen> = Vec::new();
        for i in &inputs_cfg {
            for r in &i.routes {
                if inputs.iter().any(|l| l.route == *r) {
                    break;
                }
                let l = open_input(link.as_mut(), &group, r, &i.white_list)?;
                tracing::info!(community = %community, host = %l.host, port = l.port, route = %r, "pShare listening");
                inputs.push(l);
            }
        }
        Ok(ShareApp {
            io,
            community,
            cmd_var,
            link,
            group,
            routes: BTreeMap::new(),
            wildcards: Vec::new(),
            registered: BTreeSet::new(),
            inputs,
            ignore_white_list: opts.ignore_white_list,
            verbose: cfg.verbose,
            heartbeat: opts.heartbeat.clone(),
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

    /// The group and base port `multicast_N` routes use.
    pub fn multicast_group(&self) -> MulticastGroup {
        self.group
    }

    fn add_output(&mut self, o: &Output, now: f64) {
        if is_wildcard(&o.src) {
            self.add_wildcard(o);
        } else {
            self.add_concrete(o, now, true);
        }
    }

    fn add_wildcard(&mut self, o: &Output) {
        if let Some(w) = self
            .wildcards
            .iter_mut()
            .find(|w| w.out.src == o.src && w.out.dest == o.dest && w.out.routes == o.routes)
        {
            w.out = o.clone();
            return;
        }
        let (var_pat, app_pat) = wildcard_patterns(&o.src);
        self.io
            .client()
            .subscribe_pattern(app_pat, var_pat, Duration::ZERO);
        self.wildcards.push(WildcardOut {
            var_pat: var_pat.to_string(),
            app_pat: app_pat.to_string(),
            out: o.clone(),
        });
    }

    /// Make the concrete routes of every wildcard directive matching `var` (which has
    /// none yet).
    fn route_wildcards(&mut self, var: &Var, now: f64) {
        let made: Vec<Output> = self
            .wildcards
            .iter()
            .filter(|w| glob_match(&w.var_pat, &var.name) && glob_match(&w.app_pat, &var.source))
            .map(|w| Output {
                src: var.name.clone(),
                dest: wildcard_dest(&w.var_pat, &w.out.dest, &var.name),
                ..w.out.clone()
            })
            .collect();
        for o in &made {
            // The pattern registration already delivers every write of the variable; an
            // exact one would only make the bus resend the value being sent now.
            self.add_concrete(o, now, false);
        }
    }

    fn add_concrete(&mut self, o: &Output, now: f64, subscribe: bool) {
        for r in &o.routes {
            let addr = match r.addr(&self.group) {
                Ok(a) => a,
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
        if self.registered.insert(o.src.clone()) && subscribe {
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
                        if self.inputs.iter().any(|l| l.route == *r) {
                            break;
                        }
                        match open_input(self.link.as_mut(), &self.group, r, &i.white_list) {
                            Ok(l) => self.inputs.push(l),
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
        if !self.routes.contains_key(&var.name) && !self.wildcards.is_empty() {
            self.route_wildcards(var, now);
        }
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
            self.link.send(r.addr, &d);
            self.counts.0 += 1;
            if self.verbose {
                tracing::info!(var = %var.name, dest = %r.dest, to = %r.addr, route = %r.route, "pShare: sent");
            } else {
                tracing::debug!(var = %var.name, dest = %r.dest, to = %r.addr, "pShare: sent");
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
            if self.verbose {
                tracing::info!(var = %m.key, from = %m.community, port, "pShare: posted");
            } else {
                tracing::debug!(var = %m.key, from = %m.community, port, "pShare: posted");
            }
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
                let r: Vec<String> = rs.iter().map(OutRoute::summary).collect();
                format!("{src}->{}", r.join(" & "))
            })
            .collect();
        let mut ins: Vec<&Listen> = self.inputs.iter().collect();
        ins.sort_by(|a, b| (a.host.as_str(), a.port).cmp(&(b.host.as_str(), b.port)));
        let ins: Vec<String> = ins.iter().map(|l| l.summary()).collect();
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
        if let Some(h) = &self.heartbeat {
            (h.0)();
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
        assert_eq!(s[1].routes[0], Route::unicast("localhost", 9022));
        let i = parse_input(
            "route =  localhost:9201, white_list=DEPLOY & MOOS_MANUAL_OVERRIDE & NODE_BROKER_ACK",
        )
        .unwrap();
        assert_eq!(i.routes[0], Route::unicast("localhost", 9201));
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
        assert_eq!(Route::parse("multicast_7").unwrap(), Route::Multicast(7));
        assert!(Route::parse("multicast_x").is_err());
        assert!(Route::parse("multicast_-1").is_err());
    }

    #[test]
    fn multicast_directives_and_block_keys() {
        // Short form: [DEST:]multicast_N[@FREQ]; more than two colon parts is rejected.
        let s = parse_output_short("X->Y:multicast_8@2 & multicast_9").unwrap();
        assert_eq!(s[0].dest, "Y");
        assert_eq!(s[0].routes, [Route::Multicast(8)]);
        assert_eq!(s[0].frequency, 2.0);
        assert_eq!(s[1].dest, "X");
        assert_eq!(s[1].routes, [Route::Multicast(9)]);
        assert!(parse_output_short("X->A:B:multicast_8").is_err());
        let o = parse_output_long("src_name=A,route=multicast_3&localhost:9000").unwrap();
        assert_eq!(
            o.routes,
            [Route::Multicast(3), Route::unicast("localhost", 9000)]
        );
        // The channel's address: the group, base + N.
        let g = MulticastGroup::default();
        assert_eq!(
            Route::Multicast(8).addr(&g).unwrap(),
            "224.1.1.11:24468".parse().unwrap()
        );
        assert!(Route::Multicast(65_535).addr(&g).is_err());
        // Block keys.
        let pairs = |v: &[(&str, &str)]| -> Vec<(String, String)> {
            v.iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        };
        let c = ShareConfig::from_pairs(&pairs(&[
            ("multicast_address", "239.1.2.3"),
            ("MULTICAST_BASE_PORT", "30000"),
            ("verbose", "true"),
        ]));
        assert_eq!(
            c.multicast,
            MulticastGroup {
                address: Ipv4Addr::new(239, 1, 2, 3),
                base_port: 30000
            }
        );
        assert!(c.verbose);
        assert!(c.warnings.is_empty());
        // A base port out of range: the default is kept, address and verbose unread.
        let c = ShareConfig::from_pairs(&pairs(&[
            ("multicast_address", "239.1.2.3"),
            ("multicast_base_port", "70000"),
            ("verbose", "true"),
        ]));
        assert_eq!(c.multicast, MulticastGroup::default());
        assert!(!c.verbose);
        assert_eq!(c.warnings.len(), 1);
        assert!(c.warnings[0].contains("multicast_base_port"), "{c:?}");
        // An address that is not a multicast group stops start-up, naming the key.
        let c = ShareConfig::from_pairs(&pairs(&[("multicast_address", "10.0.0.1")]));
        let (clock, _mock) = Clock::mock(Timestamp::from_secs_f64(1.0));
        let net = SimNet::new(clock.clone(), LinkFaults::default());
        let bus = community("abe", &clock);
        let e = ShareApp::new(
            "pShare",
            bus.connect("pShare", Default::default()).unwrap(),
            Box::new(net.link()),
            &c,
            &ShareOptions::default(),
        )
        .err()
        .expect("a bad multicast_address is an error");
        assert!(e.to_string().contains("multicast_address"), "{e}");
    }

    /// Frequency per route, max_shares and duration (§12.9.3), over the simulated network.
    #[test]
    fn rate_control_per_route() {
        let mut p = Pair::new(
            &[
                // Two routes at 2 Hz each, and a third (short form) at 4 Hz.
                (
                    "output",
                    "src_name=X,route=localhost:9200&localhost:9201,frequency=2",
                ),
                ("output", "X->XF:localhost:9200@4"),
                ("output", "src_name=Y,route=localhost:9200,max_shares=3"),
                ("output", "src_name=Z,route=localhost:9200,duration=0.5"),
                ("duplex", "true"),
            ],
            &[
                ("input", "route=localhost:9200"),
                ("input", "route=localhost:9201"),
            ],
        );
        let w = p.shore.connect("watch", Default::default()).unwrap();
        for v in ["X", "XF", "Y", "Z"] {
            w.subscribe(v, Duration::ZERO);
        }
        let src = p.abe.connect("uSrc", Default::default()).unwrap();
        p.step(1);
        // Every variable written on every tick for 1.5 s (60 ticks).
        for i in 0..60 {
            for v in ["X", "Y", "Z"] {
                src.publish_double(v, f64::from(i)).unwrap();
            }
            p.step(1);
        }
        p.step(2);
        let mut got = Vec::new();
        w.try_recv_many(&mut got, usize::MAX);
        let count = |n: &str| got.iter().filter(|m| m.name == n).count();
        // X reaches the shore on two routes at 2 Hz each: 3 or 4 sends in 1.5 s per route.
        assert!((6..=8).contains(&count("X")), "X {}", count("X"));
        assert!((6..=7).contains(&count("XF")), "XF {}", count("XF"));
        assert_eq!(count("Y"), 3);
        // Z: 0.5 s of a route's life, every notification (about 20 ticks).
        assert!((18..=22).contains(&count("Z")), "Z {}", count("Z"));
    }

    #[test]
    fn unknown_block_keys_are_reported() {
        let c = ShareConfig::from_pairs(&[
            ("AppTick".into(), "2".into()),
            ("CommsTick".into(), "2".into()),
            ("duplex".into(), "true".into()),
            ("input".into(), "route=localhost:9200".into()),
        ]);
        assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
        assert!(c.warnings[0].contains("`duplex`"));
        assert_eq!(c.inputs.len(), 1);
    }

    /// The spec's renaming examples (§12.9.2).
    #[test]
    fn wildcard_renaming() {
        // dest with `*` or `?` (the default dest = src_name included): unchanged.
        assert_eq!(wildcard_dest("NAV_*", "NAV_*", "NAV_X"), "NAV_X");
        assert_eq!(wildcard_dest("NAV_*", "A?", "NAV_X"), "NAV_X");
        // `^` with one `*` at the start or end: the part the `*` matched.
        assert_eq!(wildcard_dest("*_X", "^", "A_X"), "A");
        assert_eq!(wildcard_dest("A_*", "^", "A_X"), "X");
        assert_eq!(wildcard_dest("N?_*", "^", "NB_REPORT"), "REPORT");
        assert_eq!(wildcard_dest("*", "^", "DEPLOY"), "DEPLOY");
        // `^` otherwise (a `*` in the middle, two of them, none): a prefix like any other.
        assert_eq!(wildcard_dest("A*B", "^", "AxB"), "^AxB");
        assert_eq!(wildcard_dest("*A*", "^", "xAy"), "^xAy");
        assert_eq!(wildcard_dest("A?", "^", "AB"), "^AB");
        // Any other dest is a prefix: `T` turns `X` into `TX`.
        assert_eq!(wildcard_dest("X*", "T", "X"), "TX");
        assert_eq!(
            wildcard_dest("NODE_*", "SHORE_", "NODE_REPORT"),
            "SHORE_NODE_REPORT"
        );
        // A src with only `:` keeps its default dest `VAR:APP`, which has no `*`/`?`: a
        // prefix (the rule as the spec gives it).
        assert_eq!(
            wildcard_dest("NAV_X", "NAV_X:uSim", "NAV_X"),
            "NAV_X:uSimNAV_X"
        );
        assert!(is_wildcard("NAV_*") && is_wildcard("A?") && is_wildcard("X:pApp"));
        assert!(!is_wildcard("NAV_X"));
        assert_eq!(wildcard_patterns("NAV_*:pSim*"), ("NAV_*", "pSim*"));
        assert_eq!(wildcard_patterns("NAV_*"), ("NAV_*", "*"));
    }

    /// Two communities on a simulated network, `abe` exporting by wildcards to `shore`.
    struct Pair {
        mock: crate::clock::MockClock,
        t: f64,
        abe: Bus,
        shore: Bus,
        a: ShareApp,
        s: ShareApp,
    }

    impl Pair {
        fn new(abe_pairs: &[(&str, &str)], shore_pairs: &[(&str, &str)]) -> Pair {
            let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1000.0));
            let net = SimNet::new(clock.clone(), LinkFaults::default());
            let abe = community("abe", &clock);
            let shore = community("shoreside", &clock);
            let p = |v: &[(&str, &str)]| -> Vec<(String, String)> {
                v.iter()
                    .map(|(a, b)| (a.to_string(), b.to_string()))
                    .collect()
            };
            let a = ShareApp::new(
                "pShare",
                abe.connect("pShare", Default::default()).unwrap(),
                Box::new(net.link()),
                &ShareConfig::from_pairs(&p(abe_pairs)),
                &ShareOptions::default(),
            )
            .unwrap();
            let s = ShareApp::new(
                "pShare",
                shore.connect("pShare", Default::default()).unwrap(),
                Box::new(net.link()),
                &ShareConfig::from_pairs(&p(shore_pairs)),
                &ShareOptions::default(),
            )
            .unwrap();
            Pair {
                mock,
                t: 1000.0,
                abe,
                shore,
                a,
                s,
            }
        }

        fn step(&mut self, n: usize) {
            for _ in 0..n {
                self.t += 0.025;
                let now = Timestamp::from_secs_f64(self.t);
                self.mock.set(now);
                self.a.tick(now);
                self.s.tick(now);
            }
        }
    }

    fn names(got: &[Arc<Var>]) -> Vec<String> {
        let mut v: Vec<String> = got.iter().map(|m| m.name.clone()).collect();
        v.sort();
        v
    }

    #[test]
    fn wildcard_outputs() {
        let mut p = Pair::new(
            &[
                // A concrete route: NAV_X goes only this way.
                ("output", "NAV_X->NAV_X_ABE:localhost:9200"),
                // Default dest: names unchanged.
                ("output", "src_name=NAV_*,route=localhost:9200"),
                // `^`: NODE_REPORT_LOCAL arrives as NODE_REPORT.
                (
                    "output",
                    "src_name=*_LOCAL,dest_name=^,route=localhost:9200",
                ),
                // An app pattern and a prefix.
                (
                    "output",
                    "src_name=VIEW_*:pMarine*,dest_name=ABE_,route=localhost:9200",
                ),
            ],
            &[("input", "route=localhost:9200")],
        );
        let watch = p.shore.connect("watch", Default::default()).unwrap();
        watch.subscribe_pattern("*", "*", Duration::ZERO);
        let sim = p.abe.connect("uSimMarine", Default::default()).unwrap();
        let rep = p.abe.connect("pNodeReporter", Default::default()).unwrap();
        let viewer = p.abe.connect("pMarineViewer", Default::default()).unwrap();
        let other = p.abe.connect("uOther", Default::default()).unwrap();
        p.step(1);
        sim.publish_double("NAV_X", 1.0).unwrap();
        sim.publish_double("NAV_Y", 2.0).unwrap();
        rep.publish_string("NODE_REPORT_LOCAL", "NAME=abe").unwrap();
        viewer.publish_string("VIEW_POINT", "x=1,y=2").unwrap();
        other
            .publish_string("VIEW_CIRCLE", "x=1,y=2,radius=3")
            .unwrap();
        p.step(4);
        let mut got = Vec::new();
        watch.try_recv_many(&mut got, usize::MAX);
        let got: Vec<Arc<Var>> = got
            .into_iter()
            .filter(|m| m.source != "watch" && !m.name.starts_with("DB_"))
            .collect();
        assert_eq!(
            names(&got),
            ["ABE_VIEW_POINT", "NAV_X_ABE", "NAV_Y", "NODE_REPORT"],
            "{got:?}"
        );
        let nr = got.iter().find(|m| m.name == "NODE_REPORT").unwrap();
        assert_eq!(nr.community, "abe");
        assert_eq!(nr.source, "pNodeReporter");
        // A second write of a matched variable goes by the concrete route made for it.
        sim.publish_double("NAV_Y", 3.0).unwrap();
        p.step(2);
        assert_eq!(p.shore.get("NAV_Y").unwrap().value, Value::Double(3.0));
        watch.try_recv_many(&mut Vec::new(), usize::MAX);
        // A wildcard added later by command does not apply to an already-routed variable,
        // but does to a new one.
        rep.publish_string(
            "PSHARE_CMD",
            "cmd=output,src_name=NAV_*,dest_name=LATE_,route=localhost:9200",
        )
        .unwrap();
        p.step(1);
        sim.publish_double("NAV_Y", 4.0).unwrap();
        sim.publish_double("NAV_Z", 5.0).unwrap();
        p.step(4);
        let mut got = Vec::new();
        watch.try_recv_many(&mut got, usize::MAX);
        let got: Vec<Arc<Var>> = got
            .into_iter()
            .filter(|m| m.source != "watch" && !m.name.starts_with("DB_"))
            .collect();
        // NAV_Y only under its first route; NAV_Z matched by both wildcards. The new
        // pattern registration makes the bus replay NAV_X and NAV_Y's current values to
        // pShare (§12.6), and their existing routes forward them, as with a MOOSDB.
        assert_eq!(
            names(&got),
            ["LATE_NAV_Z", "NAV_X_ABE", "NAV_Y", "NAV_Y", "NAV_Z"],
            "{got:?}"
        );
        let ys: Vec<&Value> = got
            .iter()
            .filter(|m| m.name == "NAV_Y")
            .map(|m| &m.value)
            .collect();
        assert_eq!(ys, [&Value::Double(3.0), &Value::Double(4.0)]);
        // The summary lists the concrete routes, in name order, not the patterns.
        p.step(50);
        assert_eq!(
            p.abe.get("PSHARE_OUTPUT_SUMMARY").unwrap().value.as_str(),
            Some(
                "NAV_X->NAV_X_ABE:localhost:9200, NAV_Y->NAV_Y:localhost:9200, \
                 NAV_Z->NAV_Z:localhost:9200 & LATE_NAV_Z:localhost:9200, \
                 NODE_REPORT_LOCAL->NODE_REPORT:localhost:9200, \
                 VIEW_POINT->ABE_VIEW_POINT:localhost:9200"
            )
        );
        // The loop guard covers wildcard-made routes: a datagram named NAV_Y is not imported
        // by abe (it exports NAV_Y).
        assert_eq!(p.a.counts.1, 0);
    }

    #[test]
    fn multicast_on_the_simulated_network() {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1000.0));
        let net = SimNet::new(clock.clone(), LinkFaults::default());
        let shore = community("shoreside", &clock);
        let mut apps = Vec::new();
        let mut buses = Vec::new();
        let cfg_shore = ShareConfig::from_pairs(&[
            ("input".into(), "route=multicast_0".into()),
            ("output".into(), "DEPLOY_ALL->DEPLOY:multicast_2".into()),
        ]);
        apps.push(
            ShareApp::new(
                "pShare",
                shore.connect("pShare", Default::default()).unwrap(),
                Box::new(net.link()),
                &cfg_shore,
                &ShareOptions::default(),
            )
            .unwrap(),
        );
        // Two vehicles on one channel; they report to the shore's channel.
        for v in ["abe", "ben"] {
            let b = community(v, &clock);
            let cfg = ShareConfig::from_pairs(&[
                ("input".into(), "route=multicast_2".into()),
                (
                    "output".into(),
                    "src_name=NODE_REPORT_LOCAL,dest_name=NODE_REPORT,route=multicast_0".into(),
                ),
            ]);
            apps.push(
                ShareApp::new(
                    "pShare",
                    b.connect("pShare", Default::default()).unwrap(),
                    Box::new(net.link()),
                    &cfg,
                    &ShareOptions::default(),
                )
                .unwrap(),
            );
            buses.push(b);
        }
        let mut t = 1000.0;
        let mut step = |apps: &mut Vec<ShareApp>, n: usize| {
            for _ in 0..n {
                t += 0.025;
                mock.set(Timestamp::from_secs_f64(t));
                for a in apps.iter_mut() {
                    a.tick(Timestamp::from_secs_f64(t));
                }
            }
        };
        step(&mut apps, 1);
        let poke = shore.connect("uPokeDB", Default::default()).unwrap();
        poke.publish_string("DEPLOY_ALL", "true").unwrap();
        let watch = shore.connect("watch", Default::default()).unwrap();
        watch.subscribe("NODE_REPORT", Duration::ZERO);
        for (i, b) in buses.iter().enumerate() {
            let c = b.connect("pNodeReporter", Default::default()).unwrap();
            c.publish_string("NODE_REPORT_LOCAL", format!("NAME=v{i}"))
                .unwrap();
        }
        step(&mut apps, 4);
        for b in &buses {
            let d = b.get("DEPLOY").expect("DEPLOY reached every member");
            assert_eq!(d.value.as_str(), Some("true"));
            assert_eq!(d.community, "shoreside");
        }
        let mut got = Vec::new();
        watch.try_recv_many(&mut got, usize::MAX);
        let mut from: Vec<&str> = got.iter().map(|m| m.community.as_str()).collect();
        from.sort();
        assert_eq!(from, ["abe", "ben"]);
        step(&mut apps, 50);
        assert_eq!(
            shore.get("PSHARE_OUTPUT_SUMMARY").unwrap().value.as_str(),
            Some("DEPLOY_ALL->DEPLOY:224.1.1.11:24462:multicast_2")
        );
        assert_eq!(
            buses[0].get("PSHARE_INPUT_SUMMARY").unwrap().value.as_str(),
            Some("224.1.1.11:24462:multicast_2")
        );
        // A vehicle's own report comes back to it on no channel (it is not on multicast_0),
        // and the shore does not hear its own DEPLOY (not on multicast_2).
        assert!(shore.get("DEPLOY").is_none());
        assert!(buses[0].get("NODE_REPORT").is_none());
    }

    proptest::proptest! {
        #[test]
        fn parsers_never_panic(s in "\\PC{0,60}") {
            let _ = Route::parse(&s);
            let _ = parse_output_long(&s);
            let _ = parse_output_short(&s);
            let _ = parse_input(&s);
            let _ = ShareConfig::from_pairs(&[("output".into(), s.clone()), ("multicast_base_port".into(), s.clone())]);
        }

        #[test]
        fn caret_gives_what_the_star_matched(head in "[A-Z_]{0,8}", tail in "[A-Z_?]{0,8}") {
            let var = format!("{head}{}", tail.replace('?', "Q"));
            let pat = format!("*{tail}");
            proptest::prop_assert!(glob_match(&pat, &var));
            proptest::prop_assert_eq!(wildcard_dest(&pat, "^", &var), head.clone());
            let var2 = format!("{}{head}", tail.replace('?', "Q"));
            let pat2 = format!("{tail}*");
            proptest::prop_assert!(glob_match(&pat2, &var2));
            proptest::prop_assert_eq!(wildcard_dest(&pat2, "^", &var2), head);
        }
    }
}
