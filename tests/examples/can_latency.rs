//! Benchmark (issue 12, BENCHMARKS.md "CAN drivers" and "CAN latency in the VM"): latency
//! from a `DESIRED_THRUST` write on the daemon's bus to the RawCommand frame carrying it on
//! the CAN link, through the real path: bus → platform adapter (safety core in COMMAND,
//! mixer) → setpoint → `dronecan` driver → link → an observer socket on the same bus.
//!
//! ```text
//! cargo run --release -p backseat-e2e --example can_latency [-- --link bus|socketcan:vcan0]
//!     [--n 2000] [--rt multi|current] [--publisher task|main] [--hops] [--floor]
//! ```
//!
//! Each sample writes a new thrust value and waits for the first frame whose RawCommand
//! carries it (the driver also refreshes at 50 Hz, with the old value), timing with the
//! monotonic clock on both ends in this one process. On SocketCAN (inside
//! `../shared/tools/vcan-vm`) the observer is a second raw socket on the interface: the
//! table gives the time to the kernel's receive timestamp of the frame (`SO_TIMESTAMPNS`,
//! taken when the driver's write queued it: the frame is on vcan0) and the time until the
//! observer task has it (adds the reader's wake-up). Prints median, p90, p99 and max.
//!
//! * `--publisher`: the measuring loop (which writes DESIRED_THRUST and reads the frames)
//!   runs as a spawned task (`task`, the default, like the daemon's own writers) or on
//!   the thread of `block_on` (`main`, how the first version of this benchmark ran).
//! * `--rt` picks the tokio runtime: `multi` (the default, what the daemon's
//!   `#[tokio::main]` runs) or `current` (one thread).
//! * `--hops` splits each sample into its hops. The driver's session then runs on a link
//!   wrapper that stamps each transmit (the time the driver's `transmit` was entered and
//!   left, and the adapter's issue time of the setpoint it carries); on SocketCAN the
//!   observer also asks the kernel for the frame's arrival time (`SO_TIMESTAMPNS`), which
//!   for vcan is the moment the sender's write queued it.
//! * `--floor` (SocketCAN only) measures what the machine costs without any of our code:
//!   a clock read, a frame written on one raw socket and read on another in one thread,
//!   across two threads, and through a tokio runtime (the observer's own path), with and
//!   without one task wake-up in front of the write (the shape of setpoint → driver).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use backseat::bus::{Bus, BusConfig, ClientOptions, Value, Var};
use backseat::clock::Clock;
use backseat::config::PlatformKind;
use backseat::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo};
use backseat::platform::mixer::MixerConfig;
use backseat::platform::safety::SafetyConfig;
use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_esc::{DroneCanConfig, DroneCanEsc, EscSession};
use backseat_drivers::can::{open, AnyCanLink, CanError, CanLink, CanLinkConfig};
use backseat_drivers::driver::{readings_channel, readings_for, setpoint_channel, SetpointRx};
use backseat_drivers::{Accepts, Driver, DriverId, DriverIo};
use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::types::RawCommand;
use backseat_protocols::dronecan::DataType;
use backseat_protocols::msg::{FixQuality, LinkHealth, LinkState, NavFix, Reading};
use socketcan::{EmbeddedFrame, Socket, SocketOptions};
use tokio::sync::{mpsc, watch};

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// One table row: median, p90, p99, max of `v` (µs).
fn row(label: &str, v: &mut [f64]) {
    v.sort_by(f64::total_cmp);
    println!(
        "| {label} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
        v.len(),
        pct(v, 0.5),
        pct(v, 0.9),
        pct(v, 0.99),
        v.last().copied().unwrap_or(f64::NAN)
    );
}

fn header(first: &str) {
    println!("| {first} | samples | median µs | p90 µs | p99 µs | max µs |");
    println!("|---|---|---|---|---|---|");
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// `b − a` in µs, negative when `b` is earlier.
fn sys_us(a: SystemTime, b: SystemTime) -> f64 {
    match b.duration_since(a) {
        Ok(d) => us(d),
        Err(e) => -us(e.duration()),
    }
}

/// The first ESC command of a RawCommand frame (one-frame transfer, ESC 0 only).
fn raw_of(id: u32, data: &[u8]) -> Option<i16> {
    if data.len() == 3 && id & 0x00FF_FF80 == u32::from(RawCommand::TYPE_ID) << 8 {
        RawCommand::decode(&data[..2]).ok()?.cmd.first().copied()
    } else {
        None
    }
}

/// The pause between samples, so that they land at all phases of the 50 Hz refresh.
fn pause(i: usize) -> Duration {
    Duration::from_micros(1000 + (i as u64 * 7919) % 9000)
}

#[derive(Debug, Clone)]
struct Args {
    link: String,
    n: usize,
    rt: String,
    hops: bool,
    floor: bool,
    publisher_main: bool,
}

fn main() {
    let mut a = Args {
        link: "bus".into(),
        n: 2000,
        rt: "multi".into(),
        hops: false,
        floor: false,
        publisher_main: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(x) = args.next() {
        match x.as_str() {
            "--link" => a.link = args.next().expect("--link VALUE"),
            "--n" => a.n = args.next().and_then(|v| v.parse().ok()).expect("--n N"),
            "--rt" => a.rt = args.next().expect("--rt multi|current"),
            "--hops" => a.hops = true,
            "--floor" => a.floor = true,
            "--publisher" => {
                a.publisher_main = match args.next().as_deref() {
                    Some("main") => true,
                    Some("task") => false,
                    _ => panic!("--publisher task|main"),
                }
            }
            other => panic!("unknown argument {other}"),
        }
    }
    let rt = match a.rt.as_str() {
        "multi" => tokio::runtime::Builder::new_multi_thread(),
        "current" => tokio::runtime::Builder::new_current_thread(),
        other => panic!("--rt multi|current, not {other}"),
    }
    .enable_all()
    .build()
    .expect("a tokio runtime");
    if a.floor {
        let iface = a
            .link
            .strip_prefix("socketcan:")
            .expect("--floor needs --link socketcan:IFACE")
            .to_string();
        floor(&iface, a.n, &rt);
    } else {
        rt.block_on(bench(a));
    }
}

/// When one RawCommand value was transmitted by the driver.
#[derive(Debug, Clone, Copy)]
struct Stamp {
    raw: i16,
    /// The adapter's issue time of the setpoint being sent.
    issued: Instant,
    /// `transmit` entered (the driver woke and encoded).
    enter: Instant,
    /// `transmit` returned (the socket write is done).
    exit: Instant,
}

/// A link that stamps each new RawCommand value it transmits.
struct TimedLink<L> {
    inner: L,
    setpoint: SetpointRx,
    stamps: Arc<Mutex<Vec<Stamp>>>,
    last: Option<i16>,
}

impl<L: CanLink> CanLink for TimedLink<L> {
    async fn transmit(&mut self, frame: &CanFrame) -> Result<(), CanError> {
        let enter = Instant::now();
        let r = self.inner.transmit(frame).await;
        let exit = Instant::now();
        if let Some(raw) = raw_of(frame.id().as_raw(), frame.data()) {
            if self.last != Some(raw) {
                self.last = Some(raw);
                let issued = self.setpoint.latest().issued.into_std();
                let s = Stamp {
                    raw,
                    issued,
                    enter,
                    exit,
                };
                self.stamps.lock().expect("stamps").push(s);
            }
        }
        r
    }

    async fn receive(&mut self) -> Result<CanFrame, CanError> {
        self.inner.receive().await
    }

    fn take_rx_errors(&mut self) -> u64 {
        self.inner.take_rx_errors()
    }
}

/// The observer: a node of the in-process bus, or a raw socket with the kernel's
/// receive timestamps (`SO_TIMESTAMPNS`).
enum Observer {
    Bus(Box<AnyCanLink>),
    Socket(socketcan::tokio::CanSocket),
}

impl Observer {
    /// The next frame: raw id, data, and the kernel's arrival time if asked for.
    async fn next(&mut self) -> (u32, Vec<u8>, Option<SystemTime>) {
        match self {
            Observer::Bus(l) => {
                let f = l.receive().await.expect("the observer link");
                (f.id().as_raw(), f.data().to_vec(), None)
            }
            Observer::Socket(s) => {
                let (f, t) = s.read_frame_with_timestamp().await.expect("observer");
                (raw_id(&f), f.data().to_vec(), Some(t))
            }
        }
    }
}

fn raw_id(f: &socketcan::CanFrame) -> u32 {
    match f.id() {
        socketcan::Id::Standard(s) => u32::from(s.as_raw()),
        socketcan::Id::Extended(e) => e.as_raw(),
    }
}

/// One measured sample.
struct Sample {
    t0: Instant,
    t0_sys: SystemTime,
    seen: Instant,
    kernel: Option<SystemTime>,
    raw: i16,
}

async fn bench(a: Args) {
    let link = a.link.clone();
    let (driver_link, observer) = if link == "bus" {
        let bus = CanBus::named("latency-bench");
        (
            CanLinkConfig::Bus("latency-bench".into()),
            Observer::Bus(Box::new(AnyCanLink::Bus(bus.node()))),
        )
    } else {
        let cfg: CanLinkConfig = link.parse().expect("a CAN link");
        let CanLinkConfig::SocketCan(iface) = &cfg else {
            panic!("--link bus or socketcan:IFACE");
        };
        let obs = socketcan::tokio::CanSocket::open(iface).expect("observer socket");
        obs.set_recv_timestamp(true).expect("SO_TIMESTAMPNS");
        (cfg.clone(), Observer::Socket(obs))
    };

    let bus = Bus::new(
        Clock::wall(),
        BusConfig {
            community: "bench".into(),
        },
    );
    let (stop_tx, stop) = watch::channel(false);
    let (rtx, rrx) = readings_channel(4096);
    let (sp0, sp0_rx) = setpoint_channel();
    let (sp1, _sp1_rx) = setpoint_channel();
    let (rq0, rq0_rx) = mpsc::channel(4);
    let (rq1, _rq1_rx) = mpsc::channel(4);
    let mut cfg = DroneCanConfig::new(driver_link.clone());
    cfg.esc_indices = vec![0];
    cfg.stop_on_silent = false;
    let stamps = Arc::new(Mutex::new(Vec::new()));
    let mut io = DriverIo {
        name: "escs".into(),
        readings: readings_for(&rtx, DriverId(0)),
        setpoint: sp0_rx.clone(),
        requests: rq0_rx,
        shutdown: stop.clone(),
    };
    let task = if a.hops {
        // The driver's own session on an opened link, wrapped to stamp the transmits
        // (what `start` runs, less the reconnect loop around it).
        let inner = open(&driver_link, cfg.bitrate).await.expect("the link");
        let timed = TimedLink {
            inner,
            setpoint: sp0_rx.clone(),
            stamps: stamps.clone(),
            last: None,
        };
        let cfg = Arc::new(cfg);
        tokio::spawn(async move {
            let mut s = EscSession::new(cfg, "escs");
            let mut health = LinkHealth {
                state: LinkState::Up,
                rx_ok: 0,
                rx_errors: 0,
                tx: 0,
                reconnects: 0,
                detail: String::new(),
            };
            s.run_on(timed, &mut io, &mut health).await;
            Ok(())
        })
    } else {
        tokio::spawn(DroneCanEsc::new(cfg).start(io))
    };
    // A navigation source, so that the safety core may command.
    let nav = readings_for(&rtx, DriverId(1));
    let mut nav_stop = stop.clone();
    tokio::spawn(async move {
        let mut t = tokio::time::interval(Duration::from_millis(100));
        loop {
            tokio::select! {
                _ = t.tick() => {
                    let fix = NavFix { lat_deg: 43.8, lon_deg: -70.3, quality: FixQuality::Gps, ..NavFix::default() };
                    if nav.send(Reading::Fix(fix)).await.is_err() { break; }
                }
                _ = nav_stop.changed() => break,
            }
        }
    });
    let acfg = AdapterConfig {
        kind: PlatformKind::Drivers,
        nav_stale_after: Duration::from_secs(2),
        command_stale_after: Duration::from_secs(60),
        status_period: Duration::from_secs(5),
        control_rate_hz: 10.0,
        safety: SafetyConfig {
            require_helm: false,
            ..SafetyConfig::default()
        },
        mixer: MixerConfig::default(),
        geodesy: None,
        takeover_on_deploy: false,
        release_on_stop: false,
        drivers: vec![
            DriverInfo {
                name: "escs".into(),
                accepts: Accepts::Thrust,
                navigation: true,
            },
            DriverInfo {
                name: "nav".into(),
                accepts: Accepts::Nothing,
                navigation: true,
            },
        ],
    };
    let adapter_task = tokio::spawn(adapter::run(
        bus.clone(),
        acfg,
        AdapterIo {
            readings: rrx,
            setpoints: vec![Arc::new(sp0), Arc::new(sp1)],
            requests: vec![rq0, rq1],
            shutdown: stop.clone(),
        },
        None,
    ));
    let writer = bus
        .connect("bench_writer", ClientOptions::default())
        .expect("bus client");
    let state = bus
        .connect("bench_state", ClientOptions::default())
        .expect("bus client");
    state.subscribe("BACKSEAT_STATE", Duration::ZERO);
    // Wait for COMMAND.
    let mut mail = Vec::new();
    tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            state.recv_many(&mut mail, 16).await;
            if mail.iter().any(|v| v.value.as_str() == Some("COMMAND")) {
                return;
            }
            mail.clear();
        }
    })
    .await
    .expect("the safety core reaches COMMAND");

    // The loop runs as a task of the runtime, as the daemon's writers of DESIRED_THRUST
    // do (the helm, the PID, a MOOS client's connection); `--publisher main` keeps it on
    // the thread of `block_on`, as the first version of this benchmark did, which adds
    // two wake-ups across threads that the daemon does not have (publisher → adapter and
    // the observer's socket → this thread).
    let n = a.n;
    let samples = if a.publisher_main {
        measure(writer, bus.clone(), observer, n).await
    } else {
        tokio::spawn(measure(writer, bus.clone(), observer, n))
            .await
            .expect("the measuring task")
    };
    stop_tx.send(true).expect("the tasks listen");
    let _ = task.await;
    let _ = adapter_task.await;
    let mut total: Vec<f64> = samples.iter().map(|s| us(s.seen - s.t0)).collect();
    let mut kernel: Vec<f64> = samples
        .iter()
        .filter_map(|s| Some(sys_us(s.t0_sys, s.kernel?)))
        .collect();
    println!(
        "link {link}, runtime {}, publisher {}, {}",
        a.rt,
        if a.publisher_main { "main" } else { "task" },
        if a.hops { "hops" } else { "plain" }
    );
    header("DESIRED_THRUST written → ...");
    row(&format!("observer has the frame ({link})"), &mut total);
    if !kernel.is_empty() {
        row("frame on the interface (kernel timestamp)", &mut kernel);
    }
    if a.hops {
        print_hops(&samples, &stamps.lock().expect("stamps"));
    }
}

/// Write `n` new thrust values and time each to the first frame carrying it.
async fn measure(
    writer: backseat::bus::Client,
    bus: Bus,
    mut observer: Observer,
    n: usize,
) -> Vec<Sample> {
    let mut samples = Vec::with_capacity(n);
    let mut last_raw = i16::MIN;
    for i in 0..n {
        let v = 0.1 + 0.8 * ((i * 37 % 101) as f64 / 101.0);
        let raw = (v * 8191.0).round() as i16;
        if raw == last_raw {
            continue;
        }
        last_raw = raw;
        let t0_sys = SystemTime::now();
        let t0 = Instant::now();
        writer
            .publish(Var::new(
                "DESIRED_THRUST",
                Value::Double(v * 100.0),
                "",
                bus.now(),
            ))
            .expect("publish");
        loop {
            let (id, d, kernel) = tokio::time::timeout(Duration::from_secs(2), observer.next())
                .await
                .expect("a frame within 2 s");
            if raw_of(id, &d) == Some(raw) {
                samples.push(Sample {
                    t0,
                    t0_sys,
                    seen: Instant::now(),
                    kernel,
                    raw,
                });
                break;
            }
        }
        tokio::time::sleep(pause(i)).await;
    }
    samples
}

/// The hop table of a `--hops` run.
fn print_hops(samples: &[Sample], stamps: &[Stamp]) {
    let mut issue = Vec::new();
    let mut wake = Vec::new();
    let mut write = Vec::new();
    let mut deliver = Vec::new();
    let mut queued = Vec::new();
    let mut reader = Vec::new();
    for s in samples {
        // The first transmit of this value after it was published.
        let Some(st) = stamps.iter().find(|st| st.raw == s.raw && st.enter >= s.t0) else {
            continue;
        };
        issue.push(us(st.issued.saturating_duration_since(s.t0)));
        wake.push(us(st.enter.saturating_duration_since(st.issued)));
        write.push(us(st.exit - st.enter));
        deliver.push(us(s.seen.saturating_duration_since(st.exit)));
        if let Some(k) = s.kernel {
            // The kernel's arrival time on the monotonic scale of this sample.
            let k_us = sys_us(s.t0_sys, k);
            let enter_us = us(st.enter - s.t0);
            queued.push(k_us - enter_us);
            reader.push(us(s.seen - s.t0) - k_us);
        }
    }
    println!();
    header("hop");
    row("bus write → adapter issues the setpoint", &mut issue);
    row(
        "setpoint issued → driver's transmit entered (wake + encode)",
        &mut wake,
    );
    row("transmit (socket write)", &mut write);
    row("transmit returned → observer has the frame", &mut deliver);
    if !queued.is_empty() {
        row("transmit entered → kernel timestamp", &mut queued);
        row("kernel timestamp → observer has the frame", &mut reader);
    }
}

/// `--floor`: the machine's own costs, none of our code.
fn floor(iface: &str, n: usize, rt: &tokio::runtime::Runtime) {
    let frame = |i: usize| {
        let id = socketcan::ExtendedId::new(0x1000 + (i as u32 & 0xFF)).expect("an id");
        socketcan::CanFrame::new(id, &(i as u32).to_le_bytes()).expect("a frame")
    };
    println!("floor on {iface}, {n} samples each");
    // A clock read (what std::time::Instant and tokio's timer cost here).
    let reps = 100_000u32;
    let t = Instant::now();
    let mut sink = t;
    for _ in 0..reps {
        sink = sink.max(Instant::now());
    }
    let each = us(t.elapsed()) / f64::from(reps);
    std::hint::black_box(sink);
    println!("clock read (Instant::now): {each:.2} µs each (over {reps})");
    header("floor");

    // One thread: write on A, read the frame on B.
    let a = socketcan::CanSocket::open(iface).expect("socket A");
    let b = socketcan::CanSocket::open(iface).expect("socket B");
    let mut v = Vec::new();
    for i in 0..n {
        let t0 = Instant::now();
        a.write_frame(&frame(i)).expect("write");
        let _ = b.read_frame().expect("read");
        v.push(us(t0.elapsed()));
        std::thread::sleep(pause(i));
    }
    row(
        "write on A, read on B, one thread (kernel path only)",
        &mut v,
    );

    // Two threads: B blocked in read, woken by the frame A writes.
    let (tx, rx) = std::sync::mpsc::channel::<Instant>();
    let reader = std::thread::spawn(move || {
        for _ in 0..n {
            let _ = b.read_frame().expect("read");
            if tx.send(Instant::now()).is_err() {
                break;
            }
        }
    });
    let mut v = Vec::new();
    for i in 0..n {
        let t0 = Instant::now();
        a.write_frame(&frame(i)).expect("write");
        let seen = rx.recv().expect("the reader");
        v.push(us(seen.saturating_duration_since(t0)));
        std::thread::sleep(pause(i));
    }
    reader.join().expect("the reader thread");
    row("write on A, blocked reader thread on B wakes", &mut v);
    drop(a);

    // Through tokio, as the benchmark's observer: write, then await the read.
    rt.block_on(async {
        let a = socketcan::tokio::CanSocket::open(iface).expect("socket A");
        let b = socketcan::tokio::CanSocket::open(iface).expect("socket B");
        let mut v = Vec::new();
        for i in 0..n {
            let t0 = Instant::now();
            a.write_frame(frame(i)).await.expect("write");
            let _ = b.read_frame().await.expect("read");
            v.push(us(t0.elapsed()));
            tokio::time::sleep(pause(i)).await;
        }
        row("tokio: write on A, await the read on B", &mut v);

        // One task wake-up before the write (a watch, as setpoint → driver), then the
        // write and the read.
        let (wtx, mut wrx) = watch::channel(0usize);
        let writer = tokio::spawn(async move {
            while wrx.changed().await.is_ok() {
                let i = *wrx.borrow_and_update();
                if a.write_frame(frame(i)).await.is_err() {
                    break;
                }
            }
        });
        let mut v = Vec::new();
        for i in 0..n {
            let t0 = Instant::now();
            wtx.send(i).expect("the writer");
            let _ = b.read_frame().await.expect("read");
            v.push(us(t0.elapsed()));
            tokio::time::sleep(pause(i)).await;
        }
        drop(wtx);
        let _ = writer.await;
        row(
            "tokio: wake a writer task (watch), it writes on A, await the read on B",
            &mut v,
        );
    });
}
