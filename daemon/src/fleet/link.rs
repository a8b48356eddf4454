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
//! Multicast (`multicast_N` routes): an input joins the group and binds `group:port` with
//! `SO_REUSEADDR`, so several communities on one host (or LAN) listen on one channel;
//! every member gets its own copy of each datagram. Sent datagrams go out with
//! `IP_MULTICAST_LOOP` on (members on the sending host hear them). The interface is the
//! system's default, as in the reference, unless [`UdpLink::with_multicast_interface`]
//! names one: on the loopback interface (127.0.0.1, what the tests use) both the group
//! membership and the outgoing interface are loopback and the TTL is 0, so no datagram can
//! leave the host; on any other interface the TTL is pShare's 1 (one LAN hop). On the
//! simulated network a multicast datagram is delivered to every link that joined the
//! group and port, each copy lost or delayed on its own draw.
//!
//! Deliberate difference: the reference binds an input socket to `0.0.0.0:port` whatever
//! host the route names; [`UdpLink`] binds to the route's host (`localhost` = 127.0.0.1),
//! so a daemon listening on loopback is not reachable from other machines unless its
//! route names an outside address.

use std::collections::{BTreeMap, BTreeSet};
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
    /// A multicast route whose group is not a multicast address.
    #[error("{0} is not an IPv4 multicast group address")]
    NotMulticast(Ipv4Addr),
}

/// pShare's send buffer (SO_SNDBUF, §12.9.5).
const SEND_BUF: usize = 262_144;
/// pShare's receive buffer (SO_RCVBUF, §12.9.5: 28 × 64 KiB).
const RECV_SOCK_BUF: usize = 1_835_008;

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
    /// Join multicast `group` and listen on its `port` (shared with other members); the
    /// port listened on.
    fn listen_multicast(&mut self, group: Ipv4Addr, port: u16) -> Result<u16, LinkError>;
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
    multicast_if: Ipv4Addr,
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
            multicast_if: Ipv4Addr::UNSPECIFIED,
            faults,
            rng: SplitMix64::new(faults.seed),
            held: Vec::new(),
            buf: vec![0; RECV_BUF_LEN],
        }
    }

    /// Join groups and send multicast on the interface with this address (unspecified:
    /// the system's default); 127.0.0.1 keeps multicast on the host (TTL 0).
    pub fn with_multicast_interface(mut self, ip: Ipv4Addr) -> Self {
        self.multicast_if = ip;
        self
    }

    /// The multicast TTL: 0 on loopback (never leaves the host), else pShare's 1.
    fn multicast_ttl(&self) -> u32 {
        if self.multicast_if.is_loopback() {
            0
        } else {
            1
        }
    }

    fn socket(&mut self) -> Option<&UdpSocket> {
        if self.out.is_none() {
            let iface = self.multicast_if;
            let ttl = self.multicast_ttl();
            match UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).and_then(|s| {
                s.set_nonblocking(true)?;
                let r = socket2::SockRef::from(&s);
                // A smaller buffer than asked for is no reason to fail.
                let _ = r.set_send_buffer_size(SEND_BUF);
                r.set_multicast_loop_v4(true)?;
                r.set_multicast_ttl_v4(ttl)?;
                if !iface.is_unspecified() {
                    r.set_multicast_if_v4(&iface)?;
                }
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

    fn listen_multicast(&mut self, group: Ipv4Addr, port: u16) -> Result<u16, LinkError> {
        if !group.is_multicast() {
            return Err(LinkError::NotMulticast(group));
        }
        let addr = SocketAddrV4::new(group, port);
        let iface = self.multicast_if;
        let open = || -> std::io::Result<(u16, UdpSocket)> {
            use socket2::{Domain, Protocol, Socket, Type};
            let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
            s.set_reuse_address(true)?;
            let _ = s.set_recv_buffer_size(RECV_SOCK_BUF);
            s.bind(&addr.into())?;
            s.join_multicast_v4(&group, &iface)?;
            s.set_nonblocking(true)?;
            let s: UdpSocket = s.into();
            Ok((s.local_addr()?.port(), s))
        };
        let (bound, s) = open().map_err(|source| LinkError::Bind {
            addr: format!("multicast group {addr} on interface {iface}"),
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

/// (due, sequence, port, the member a multicast copy is for, bytes).
type Queued = (Timestamp, u64, u16, Option<u64>, Vec<u8>);

struct NetState {
    clock: Clock,
    faults: LinkFaults,
    rng: SplitMix64,
    bound: BTreeSet<u16>,
    next_port: u16,
    /// The links that joined each (group, port).
    groups: BTreeMap<(Ipv4Addr, u16), BTreeSet<u64>>,
    next_link: u64,
    /// (due, sequence, port, the member it is for (multicast), bytes).
    queue: Vec<Queued>,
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
                groups: BTreeMap::new(),
                next_link: 0,
                queue: Vec::new(),
                seq: 0,
                sent: 0,
                dropped: 0,
            })),
        }
    }

    /// A link on this network.
    pub fn link(&self) -> SimLink {
        let id = {
            let mut s = self.lock();
            s.next_link += 1;
            s.next_link
        };
        SimLink {
            net: self.clone(),
            id,
            ports: Vec::new(),
            groups: Vec::new(),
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
    id: u64,
    ports: Vec<u16>,
    groups: Vec<(Ipv4Addr, u16)>,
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

    fn listen_multicast(&mut self, group: Ipv4Addr, port: u16) -> Result<u16, LinkError> {
        if !group.is_multicast() {
            return Err(LinkError::NotMulticast(group));
        }
        let mut s = self.net.lock();
        if s.groups.entry((group, port)).or_default().insert(self.id) {
            self.groups.push((group, port));
        }
        Ok(port)
    }

    fn send(&mut self, to: SocketAddrV4, data: &[u8]) {
        let mut s = self.net.lock();
        let now = s.clock.now();
        let faults = s.faults;
        // A unicast datagram goes to whoever bound the port; a multicast one to every
        // member of the group, each copy with its own fault draw.
        let members: Vec<Option<u64>> = if to.ip().is_multicast() {
            s.groups
                .get(&(*to.ip(), to.port()))
                .map(|m| m.iter().copied().map(Some).collect())
                .unwrap_or_default()
        } else {
            vec![None]
        };
        for member in members {
            s.sent += 1;
            let copies = faults.draw(&mut s.rng);
            if copies.is_empty() {
                s.dropped += 1;
            }
            for d in copies {
                s.seq += 1;
                let seq = s.seq;
                s.queue
                    .push((now + d, seq, to.port(), member, data.to_vec()));
            }
        }
    }

    fn recv(&mut self, out: &mut Vec<(u16, Vec<u8>)>) {
        let mut s = self.net.lock();
        let now = s.clock.now();
        let mut due: Vec<Queued> = Vec::new();
        let mut keep = Vec::with_capacity(s.queue.len());
        for item in std::mem::take(&mut s.queue) {
            let mine = match item.3 {
                Some(member) => member == self.id,
                None => self.ports.contains(&item.2),
            };
            if item.0 <= now && mine {
                due.push(item);
            } else {
                keep.push(item);
            }
        }
        s.queue = keep;
        due.sort_by_key(|a| (a.0, a.1));
        out.extend(due.into_iter().map(|(_, _, p, _, d)| (p, d)));
    }
}

impl Drop for SimLink {
    fn drop(&mut self) {
        let mut s = self.net.lock();
        for p in &self.ports {
            s.bound.remove(p);
        }
        for g in &self.groups {
            if let Some(m) = s.groups.get_mut(g) {
                m.remove(&self.id);
            }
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
    fn sim_net_multicast_reaches_every_member_until_it_leaves() {
        let (clock, _mock) = Clock::mock(Timestamp::from_secs_f64(100.0));
        let net = SimNet::new(clock, LinkFaults::default());
        let g = Ipv4Addr::new(224, 1, 1, 11);
        let mut a = net.link();
        let mut b = net.link();
        let mut c = net.link();
        let mut tx = net.link();
        assert_eq!(a.listen_multicast(g, 24460).unwrap(), 24460);
        assert_eq!(b.listen_multicast(g, 24460).unwrap(), 24460);
        c.listen_multicast(g, 24461).unwrap();
        assert!(matches!(
            a.listen_multicast(Ipv4Addr::LOCALHOST, 1),
            Err(LinkError::NotMulticast(_))
        ));
        tx.send(SocketAddrV4::new(g, 24460), b"x");
        let (mut ga, mut gb, mut gc) = (Vec::new(), Vec::new(), Vec::new());
        a.recv(&mut ga);
        b.recv(&mut gb);
        c.recv(&mut gc);
        assert_eq!(ga, vec![(24460, b"x".to_vec())]);
        assert_eq!(gb, ga);
        assert!(gc.is_empty(), "another channel");
        drop(b);
        tx.send(SocketAddrV4::new(g, 24460), b"y");
        ga.clear();
        a.recv(&mut ga);
        assert_eq!(ga, vec![(24460, b"y".to_vec())]);
        assert_eq!(net.counts(), (3, 0));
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
