//! pShare's `multicast_N` routes over real UDP (spec §12.9.1, §12.9.5, §12.9.6), kept on
//! the loopback interface: every socket here joins the group on 127.0.0.1
//! (`IP_ADD_MEMBERSHIP` with interface 127.0.0.1) and sends with `IP_MULTICAST_IF`
//! 127.0.0.1, `IP_MULTICAST_LOOP` on and TTL 0, so no datagram can leave the host; the only
//! destination ever sent to is the test's own group (an organisation-local 239.255.x.y
//! picked from the process id) at ports the OS reported free. Where the machine's loopback
//! cannot carry multicast, each test prints why and passes without running.
//!
//! * In process: three pShares on one channel and a "foreign pShare" (a plain socket):
//!   what ours sends is one §12.9.6 datagram a real pShare would read, what the foreign
//!   one sends is posted with its community, and every member hears every datagram.
//! * Across processes: a `backseat run --shoreside` and a vehicle daemon that know no
//!   address of each other, only channels (`listen = "multicast_1"`, `shore =
//!   ["multicast_0"]`), complete the uField broker handshake: the vehicle's NODE_REPORT
//!   reaches the shoreside and the shoreside's DEPLOY_ALL reaches the vehicle as DEPLOY.

mod common;

use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use backseat::apps::App;
use backseat::bus::{Bus, BusConfig, Value};
use backseat::clock::{Clock, Timestamp};
use backseat::fleet::link::{Link, LinkFaults, UdpLink};
use backseat::fleet::share::{ShareApp, ShareConfig, ShareOptions};
use backseat::moos::tools::{poke, Assignment};
use backseat_protocols::moos::Message;
use backseat_protocols::pshare::{decode_datagram, encode_datagram};
use common::daemon::Daemon;
use common::watch::watch_for;
use socket2::{Domain, Protocol, Socket, Type};

/// The test's group: 239.255.a.b from the process id and the test's `salt` (never a real
/// pShare's 224.1.1.11; the two tests of this file on groups of their own).
fn group(salt: u8) -> Ipv4Addr {
    let pid = std::process::id();
    Ipv4Addr::new(
        239,
        255,
        ((pid >> 8) % 250) as u8 + 1,
        (pid % 120) as u8 * 2 + 1 + salt,
    )
}

/// A base port such that base and base + 1 were free a moment ago.
fn base_port() -> u16 {
    for _ in 0..50 {
        let a = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let p = a.local_addr().unwrap().port();
        if p < u16::MAX && UdpSocket::bind((Ipv4Addr::LOCALHOST, p + 1)).is_ok() {
            return p;
        }
    }
    panic!("no two consecutive free UDP ports");
}

/// A plain member of `group:port` on the loopback interface.
fn member(group: Ipv4Addr, port: u16) -> std::io::Result<UdpSocket> {
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
    s.set_reuse_address(true)?;
    s.bind(&SocketAddrV4::new(group, port).into())?;
    s.join_multicast_v4(&group, &Ipv4Addr::LOCALHOST)?;
    s.set_read_timeout(Some(Duration::from_millis(50)))?;
    Ok(s.into())
}

/// A plain sender that keeps multicast on loopback (TTL 0).
fn sender() -> std::io::Result<UdpSocket> {
    let s = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))?;
    let r = socket2::SockRef::from(&s);
    r.set_multicast_if_v4(&Ipv4Addr::LOCALHOST)?;
    r.set_multicast_loop_v4(true)?;
    r.set_multicast_ttl_v4(0)?;
    Ok(s)
}

/// Whether multicast works on this machine's loopback: a datagram to the group arrives.
fn loopback_multicast(group: Ipv4Addr, port: u16) -> Result<(), String> {
    let rx = member(group, port).map_err(|e| format!("joining {group} on lo: {e}"))?;
    let tx = sender().map_err(|e| format!("multicast sender on lo: {e}"))?;
    let end = Instant::now() + Duration::from_secs(2);
    let mut buf = [0u8; 64];
    while Instant::now() < end {
        tx.send_to(b"probe", SocketAddrV4::new(group, port))
            .map_err(|e| format!("sending to {group}:{port} on lo: {e}"))?;
        if let Ok(n) = rx.recv(&mut buf) {
            if &buf[..n] == b"probe" {
                return Ok(());
            }
        }
    }
    Err(format!("nothing sent to {group}:{port} arrived on lo"))
}

fn udp() -> Box<dyn Link> {
    Box::new(UdpLink::new(LinkFaults::default()).with_multicast_interface(Ipv4Addr::LOCALHOST))
}

fn pairs(v: &[(&str, String)]) -> Vec<(String, String)> {
    v.iter().map(|(a, b)| (a.to_string(), b.clone())).collect()
}

#[test]
fn pshare_multicast_on_loopback_speaks_the_pshare_wire_format() {
    let (g, base) = (group(0), base_port());
    if let Err(why) = loopback_multicast(g, base) {
        eprintln!("pshare_multicast skipped: loopback multicast is unavailable here: {why}");
        return;
    }
    let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1000.0));
    let bus = |c: &str| {
        Bus::new(
            clock.clone(),
            BusConfig {
                community: c.into(),
            },
        )
    };
    let (shore, abe, ben) = (bus("shoreside"), bus("abe"), bus("ben"));
    let group_keys = [
        ("multicast_address", g.to_string()),
        ("multicast_base_port", base.to_string()),
    ];
    let mk = |b: &Bus, extra: &[(&str, String)]| {
        let mut p = group_keys.to_vec();
        p.extend_from_slice(extra);
        ShareApp::new(
            "pShare",
            b.connect("pShare", Default::default()).unwrap(),
            udp(),
            &ShareConfig::from_pairs(&pairs(&p)),
            &ShareOptions::default(),
        )
        .unwrap()
    };
    // The shore and ben listen on channel 0; abe sends its reports there.
    let mut apps = [
        mk(&shore, &[("input", "route=multicast_0".into())]),
        mk(&ben, &[("input", "route=multicast_0".into())]),
        mk(
            &abe,
            &[(
                "output",
                "src_name=NODE_REPORT_LOCAL,dest_name=NODE_REPORT,route=multicast_0".into(),
            )],
        ),
    ];
    // The foreign pShare: a plain member of channel 0 and a plain sender.
    let foreign = member(g, base).unwrap();
    let foreign_tx = sender().unwrap();
    let mut t = 1000.0;
    let mut tick = |apps: &mut [ShareApp]| {
        t += 0.025;
        mock.set(Timestamp::from_secs_f64(t));
        for a in apps.iter_mut() {
            a.tick(Timestamp::from_secs_f64(t));
        }
    };
    tick(&mut apps);
    abe.connect("pNodeReporter", Default::default())
        .unwrap()
        .publish_string("NODE_REPORT_LOCAL", "NAME=abe,X=1,Y=2")
        .unwrap();
    let end = Instant::now() + Duration::from_secs(10);
    while (shore.get("NODE_REPORT").is_none() || ben.get("NODE_REPORT").is_none())
        && Instant::now() < end
    {
        tick(&mut apps);
        std::thread::sleep(Duration::from_millis(2));
    }
    for b in [&shore, &ben] {
        let r = b
            .get("NODE_REPORT")
            .expect("every member hears abe's report");
        assert_eq!(r.value.as_str(), Some("NAME=abe,X=1,Y=2"));
        assert_eq!(r.community, "abe");
        assert_eq!(r.source, "pNodeReporter");
    }
    // What went on the wire is one pShare datagram (§12.9.6): length field = datagram
    // length, a notify, the writer as source, the origin community, the renamed key.
    let mut buf = vec![0u8; 131_072];
    let n = foreign
        .recv(&mut buf)
        .expect("the foreign member hears it too");
    let m = decode_datagram(&buf[..n]).expect("a pShare datagram");
    assert_eq!(i32::from_le_bytes(buf[..4].try_into().unwrap()) as usize, n);
    assert_eq!(m.key, "NODE_REPORT");
    assert_eq!(m.source, "pNodeReporter");
    assert_eq!(m.community, "abe");
    assert_eq!(m.sval.as_ref(), b"NAME=abe,X=1,Y=2");
    // A datagram a MOOS pShare sends to the channel is posted by ours as it came.
    let mut d = Message::notify_string("DEPLOY", "true", 1234.5);
    d.source = "uPokeDB".into();
    d.community = "moos_shore".into();
    foreign_tx
        .send_to(&encode_datagram(&d).unwrap(), SocketAddrV4::new(g, base))
        .unwrap();
    let end = Instant::now() + Duration::from_secs(10);
    while (shore.get("DEPLOY").is_none() || ben.get("DEPLOY").is_none()) && Instant::now() < end {
        tick(&mut apps);
        std::thread::sleep(Duration::from_millis(2));
    }
    for b in [&shore, &ben] {
        let v = b.get("DEPLOY").expect("the foreign datagram is posted");
        assert_eq!(v.value, Value::String("true".into()));
        assert_eq!(v.community, "moos_shore");
        assert_eq!(v.source, "uPokeDB");
        assert_eq!(v.time.as_secs_f64(), 1234.5);
    }
    // abe is not a member of channel 0: it heard nothing.
    assert!(abe.get("DEPLOY").is_none());
    // The summaries name the channel with its group and port.
    for _ in 0..60 {
        tick(&mut apps);
    }
    assert_eq!(
        shore.get("PSHARE_INPUT_SUMMARY").unwrap().value.as_str(),
        Some(format!("{g}:{base}:multicast_0").as_str())
    );
    assert_eq!(
        abe.get("PSHARE_OUTPUT_SUMMARY").unwrap().value.as_str(),
        Some(format!("NODE_REPORT_LOCAL->NODE_REPORT:{g}:{base}:multicast_0").as_str())
    );
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-mcast-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shoreside_and_a_vehicle_find_each_other_by_multicast_channels_only() {
    let (g, base) = (group(1), base_port());
    if let Err(why) = loopback_multicast(g, base) {
        eprintln!("pshare_multicast skipped: loopback multicast is unavailable here: {why}");
        return;
    }
    let dir = scratch();
    // The shoreside: pShare and the brokers, no helm; its input is channel 0.
    std::fs::write(
        dir.join("shore.moos"),
        "ServerHost = localhost\nServerPort = 9000\nCommunity = shoreside\n\
         MOOSTimeWarp = 10\n\n\
         ProcessConfig = ANTLER\n{\n  Run = MOOSDB @ NewConsole = false\n  \
         Run = pShare @ NewConsole = false\n  Run = pHostInfo @ NewConsole = false\n  \
         Run = uFldShoreBroker @ NewConsole = false\n}\n\n\
         ProcessConfig = pShare\n{\n  input = route = multicast_0\n}\n\n\
         ProcessConfig = uFldShoreBroker\n{\n  AppTick = 1\n  qbridge = DEPLOY, NODE_REPORT\n}\n",
    )
    .unwrap();
    let share = format!(
        "multicast_address = \"{g}\"\nmulticast_base_port = {base}\n\
         multicast_interface = \"127.0.0.1\"\n"
    );
    let shore_cfg = dir.join("shore.toml");
    std::fs::write(
        &shore_cfg,
        format!(
            "[mission]\nmoos = \"{}\"\n\
             [moos]\nhost = \"127.0.0.1\"\nport = 0\ntime_warp = 10\n\
             [share]\n{share}\
             [logging]\ndir = \"\"\n",
            dir.join("shore.moos").display()
        ),
    )
    .unwrap();
    // The vehicle: the bundled mission, listening on channel 1, pinging channel 0.
    let abe_cfg = dir.join("abe.toml");
    std::fs::write(
        &abe_cfg,
        format!(
            "[vehicle]\nname = \"abe\"\n\
             [platform]\ntype = \"sim\"\n\
             [moos]\nhost = \"127.0.0.1\"\nport = 0\ntime_warp = 10\n\
             [share]\nenabled = true\nlisten = \"multicast_1\"\nshore = [\"multicast_0\"]\n{share}\
             [logging]\ndir = \"\"\n"
        ),
    )
    .unwrap();
    let shore = Daemon::run(&shore_cfg, &["--shoreside"], None);
    let abe = Daemon::run(&abe_cfg, &[], None);
    // The vehicle's report reaches the shoreside (the handshake completed: ping on
    // channel 0, the shore's ack and bridges on channel 1, the node bridges back).
    assert!(
        watch_for(
            &shore.moos,
            &["NODE_REPORT"],
            Duration::from_secs(60),
            |k, v| k == "NODE_REPORT" && v.contains("NAME=abe")
        )
        .await,
        "no NODE_REPORT from abe on the shoreside"
    );
    // The shoreside's DEPLOY_ALL reaches the vehicle as DEPLOY (qbridge DEPLOY).
    let watcher = tokio::spawn({
        let moos = abe.moos.clone();
        async move {
            watch_for(&moos, &["DEPLOY"], Duration::from_secs(60), |k, v| {
                k == "DEPLOY" && v == "true"
            })
            .await
        }
    });
    let a = [Assignment::parse("DEPLOY_ALL=true").unwrap()];
    let r = poke(&shore.moos, &a, Duration::from_secs(5))
        .await
        .expect("poke");
    assert!(r.iter().all(|r| r.accepted), "{r:?}");
    assert!(
        watcher.await.unwrap(),
        "DEPLOY_ALL on the shore did not reach abe"
    );
    drop((abe, shore));
    let _ = std::fs::remove_dir_all(&dir);
}
