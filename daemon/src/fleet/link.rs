//! Where pShare's datagrams travel (spec §12.9.5): real UDP sockets ([`UdpLink`], for
//! `backseat run`) or an in-process network on the simulated clock ([`SimNet`], for a
//! multi-vehicle `backseat sim`), behind one [`Link`] interface so the pShare app is the
//! same code in both.
//!
//! Nothing blocks: sockets are non-blocking, a send that fails is a lost datagram (as UDP
//! loss is silent in pShare), receiving takes what has arrived. Both links can inject
//! faults ([`LinkFaults`]): seeded loss and duplication, and on the simulated network a
//! delay with jitter (so datagrams arrive late and out of order). On UDP, a delay holds the
//! datagram in a queue sent from later ticks.
//!
//! Deliberate difference: the reference binds an input socket to `0.0.0.0:port` whatever
//! host the route names; [`UdpLink`] binds to the route's host (`localhost` = 127.0.0.1),
//! so a daemon listening on loopback is not reachable from other machines unless its
//! route names an outside address.

use std::collections::BTreeSet;
use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use backseat_helm::build::SplitMix64;
use backseat_protocols::pshare::RECV_BUF_LEN;

use crate::clock::{Clock, Timestamp};

/// Errors of a link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A host that is not `localhost` or a dotted quad.
    #[error("host `{0}`: only localhost and dotted IPv4 addresses are supported")]
    Host(String),
    /// Binding failed.
    #[error("listening on {addr}: {source}")]
    Bind {
        /// The address.
        addr: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The port is already listened on (simulated network).
    #[error("port {0} is already listened on")]
    InUse(u16),
}

/// Resolve a pShare host: `localhost` (any case) or a dotted quad.
pub fn resolve_host(host: &str) -> Result<Ipv4Addr, LinkError> {
    if host.eq_ignore_ascii_case("localhost") {
        return Ok(Ipv4Addr::LOCALHOST);
    }
    host.parse::<Ipv4Addr>()
        .map_err(|_| LinkError::Host(host.to_string()))
}

/// Injected faults (tests and the simulated network).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinkFaults {
    /// Probability a datagram is dropped.
    pub loss: f64,
    /// Probability a datagram is sent twice.
    pub duplicate: f64,
    /// Delay before a datagram arrives.
    pub delay: Duration,
    /// Extra random delay, uniform in `0..jitter` (reorders datagrams).
    pub jitter: Duration,
    /// Seed of the fault draws.
    pub seed: u64,
}

impl LinkFaults {
    /// True when no fault is injected.
    pub fn is_none(&self) -> bool {
        self.loss <= 0.0 && self.duplicate <= 0.0 && self.delay.is_zero() && self.jitter.is_zero()
    }

    /// How many copies of a datagram go out (0, 1 or 2) and after what delay each.
    fn draw(&self, rng: &mut SplitMix64) -> Vec<Duration> {
        if self.loss > 0.0 && rng.u01() < self.loss {
            return Vec::new();
        }
        let n = if self.duplicate > 0.0 && rng.u01() < self.duplicate {
            2
        } else {
            1
        };
        (0..n)
            .map(|_| self.delay + self.jitter.mul_f64(rng.u01()))
            .collect()
    }
}

/// What pShare sends and receives through.
pub trait Link: Send {
    /// Listen on `host:port` (port 0: any free port); the port listened on.
    fn listen(&mut self, host: &str, port: u16) -> Result<u16, LinkError>;
    /// Send one datagram (never blocks; a failure is a lost datagram).
    fn send(&mut self, to: SocketAddrV4, data: &[u8]);
    /// Move the datagrams that have arrived into `out`, with the port each came in on.
    fn recv(&mut self, out: &mut Vec<(u16, Vec<u8>)>);
}

/// Makes a link for each pShare instance (a rebuilt app gets a new one).
pub type LinkFactory = Arc<dyn Fn() -> Box<dyn Link> + Send + Sync>;

/// Real UDP sockets.
pub struct UdpLink {
    inputs: Vec<(u16, UdpSocket)>,
    out: Option<UdpSocket>,
    faults: LinkFaults,
    rng: SplitMix64,
    held: Vec<(Instant, SocketAddrV4, Vec<u8>)>,
    buf: Vec<u8>,
}

impl UdpLink {
    /// A link with `faults` injected on the sending side.
    pub fn new(faults: LinkFaults) -> Self {
        UdpLink {
            inputs: Vec::new(),
            out: None,
            faults,
            rng: SplitMix64::new(faults.seed),
            held: Vec::new(),
            buf: vec![0; RECV_BUF_LEN],
        }
    }

    fn socket(&mut self) -> Option<&UdpSocket> {
        if self.out.is_none() {
            match UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).and_then(|s| {
                s.set_nonblocking(true)?;
                Ok(s)
            }) {
                Ok(s) => self.out = Some(s),
                Err(e) => {
                    tracing::warn!(error = %e, "pShare: no sending socket");
                    return None;
                }
            }
        }
        self.out.as_ref()
    }

    fn flush_held(&mut self) {
        if self.held.is_empty() {
            return;
        }
        let now = Instant::now();
        let due: Vec<_> = {
            let (due, keep): (Vec<_>, Vec<_>) = std::mem::take(&mut self.held)
                .into_iter()
                .partition(|h| h.0 <= now);
            self.held = keep;
            due
        };
        for (_, to, d) in due {
            if let Some(s) = self.socket() {
                let _ = s.send_to(&d, to);
            }
        }
    }
}

impl Link for UdpLink {
    fn listen(&mut self, host: &str, port: u16) -> Result<u16, LinkError> {
        let ip = resolve_host(host)?;
        let addr = SocketAddrV4::new(ip, port);
        let bind = || -> std::io::Result<(u16, UdpSocket)> {
            let s = UdpSocket::bind(addr)?;
            s.set_nonblocking(true)?;
            Ok((s.local_addr()?.port(), s))
        };
        let (bound, s) = bind().map_err(|source| LinkError::Bind {
            addr: addr.to_string(),
            source,
        })?;
        self.inputs.push((bound, s));
        Ok(bound)
    }

    fn send(&mut self, to: SocketAddrV4, data: &[u8]) {
        self.flush_held();
        if self.faults.is_none() {
            if let Some(s) = self.socket() {
                let _ = s.send_to(data, to);
            }
            return;
        }
        for d in self.faults.draw(&mut self.rng) {
            if d.is_zero() {
                if let Some(s) = self.socket() {
                    let _ = s.send_to(data, to);
                }
            } else {
                self.held.push((Instant::now() + d, to, data.to_vec()));
            }
        }
    }

    fn recv(&mut self, out: &mut Vec<(u16, Vec<u8>)>) {
        self.flush_held();
        for (port, s) in &self.inputs {
            // A bounded number per call, so a flood cannot hold the tick.
            for _ in 0..1024 {
                match s.recv_from(&mut self.buf) {
                    Ok((n, _)) => out.push((*port, self.buf[..n].to_vec())),
                    Err(_) => break,
                }
            }
        }
    }
}

/// The in-process network of a multi-vehicle sim: datagrams are delivered on the
/// simulated clock, after the injected delay, with the injected loss.
#[derive(Clone)]
pub struct SimNet {
    inner: Arc<Mutex<NetState>>,
}

struct NetState {
    clock: Clock,
    faults: LinkFaults,
    rng: SplitMix64,
    bound: BTreeSet<u16>,
    next_port: u16,
    /// (due, sequence, port, bytes).
    queue: Vec<(Timestamp, u64, u16, Vec<u8>)>,
    seq: u64,
    sent: u64,
    dropped: u64,
}

impl SimNet {
    /// A network on `clock` with `faults`.
    pub fn new(clock: Clock, faults: LinkFaults) -> Self {
        SimNet {
            inner: Arc::new(Mutex::new(NetState {
                clock,
                faults,
                rng: SplitMix64::new(faults.seed),
                bound: BTreeSet::new(),
                next_port: 40_000,
                queue: Vec::new(),
                seq: 0,
                sent: 0,
                dropped: 0,
            })),
        }
    }

    /// A link on this network.
    pub fn link(&self) -> SimLink {
        SimLink {
            net: self.clone(),
            ports: Vec::new(),
        }
    }

    /// A factory of links on this network.
    pub fn factory(&self) -> LinkFactory {
        let net = self.clone();
        Arc::new(move || Box::new(net.link()) as Box<dyn Link>)
    }

    /// Datagrams sent and dropped so far.
    pub fn counts(&self) -> (u64, u64) {
        let s = self.lock();
        (s.sent, s.dropped)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, NetState> {
        // A panic while holding this lock leaves the queue consistent (every update is a
        // single push or retain), so a poisoned lock is still usable.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// One pShare's view of a [`SimNet`].
pub struct SimLink {
    net: SimNet,
    ports: Vec<u16>,
}

impl Link for SimLink {
    fn listen(&mut self, host: &str, port: u16) -> Result<u16, LinkError> {
        resolve_host(host)?;
        let mut s = self.net.lock();
        let port = if port == 0 {
            while s.bound.contains(&s.next_port) {
                s.next_port = s.next_port.wrapping_add(1).max(1024);
            }
            s.next_port
        } else {
            port
        };
        if !s.bound.insert(port) {
            return Err(LinkError::InUse(port));
        }
        self.ports.push(port);
        Ok(port)
    }

    fn send(&mut self, to: SocketAddrV4, data: &[u8]) {
        let mut s = self.net.lock();
        let now = s.clock.now();
        s.sent += 1;
        let faults = s.faults;
        let copies = faults.draw(&mut s.rng);
        if copies.is_empty() {
            s.dropped += 1;
        }
        for d in copies {
            s.seq += 1;
            let seq = s.seq;
            s.queue.push((now + d, seq, to.port(), data.to_vec()));
        }
    }

    fn recv(&mut self, out: &mut Vec<(u16, Vec<u8>)>) {
        let mut s = self.net.lock();
        let now = s.clock.now();
        let mut due: Vec<(Timestamp, u64, u16, Vec<u8>)> = Vec::new();
        let ports = &self.ports;
        let mut keep = Vec::with_capacity(s.queue.len());
        for item in std::mem::take(&mut s.queue) {
            if item.0 <= now && ports.contains(&item.2) {
                due.push(item);
            } else {
                keep.push(item);
            }
        }
        s.queue = keep;
        due.sort_by_key(|a| (a.0, a.1));
        out.extend(due.into_iter().map(|(_, _, p, d)| (p, d)));
    }
}

impl Drop for SimLink {
    fn drop(&mut self) {
        let mut s = self.net.lock();
        for p in &self.ports {
            s.bound.remove(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_net_delivers_on_time_with_seeded_loss() {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(100.0));
        let net = SimNet::new(
            clock,
            LinkFaults {
                loss: 0.5,
                delay: Duration::from_millis(500),
                seed: 7,
                ..Default::default()
            },
        );
        let mut a = net.link();
        let mut b = net.link();
        assert_eq!(b.listen("localhost", 9201).unwrap(), 9201);
        assert!(matches!(
            a.listen("localhost", 9201),
            Err(LinkError::InUse(9201))
        ));
        let to = SocketAddrV4::new(Ipv4Addr::LOCALHOST, 9201);
        for i in 0..200u8 {
            a.send(to, &[i]);
        }
        let mut got = Vec::new();
        b.recv(&mut got);
        assert!(got.is_empty(), "nothing before the delay");
        mock.set(Timestamp::from_secs_f64(100.5));
        b.recv(&mut got);
        let (sent, dropped) = net.counts();
        assert_eq!(sent, 200);
        assert_eq!(got.len() as u64, 200 - dropped);
        assert!((60..140).contains(&dropped), "{dropped}");
        // In order without jitter.
        assert!(got.windows(2).all(|w| w[0].1[0] < w[1].1[0]));
    }

    #[test]
    fn udp_link_on_loopback() {
        let mut a = UdpLink::new(LinkFaults::default());
        let mut b = UdpLink::new(LinkFaults::default());
        let port = b.listen("127.0.0.1", 0).unwrap();
        assert_ne!(port, 0);
        a.send(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port), b"hello");
        let mut got = Vec::new();
        let t0 = Instant::now();
        while got.is_empty() && t0.elapsed() < Duration::from_secs(5) {
            b.recv(&mut got);
            std::thread::yield_now();
        }
        assert_eq!(got, vec![(port, b"hello".to_vec())]);
        assert!(matches!(
            resolve_host("example.org"),
            Err(LinkError::Host(_))
        ));
    }
}
