//! The twins of every driver kind at once, over their real transports, hosted by the test
//! process for a `backseat run` daemon started by the [rig](super::rig) (issue 17;
//! platforms spec §1c, §6):
//!
//! | device | transport | twin | the daemon's driver |
//! |---|---|---|---|
//! | GPS | a pty (`<dir>/gps`) | NMEA sentences from the simulated vehicle | `nmea`, the only navigation source |
//! | ESC and rudder | an SLCAN adapter on a pty (`<dir>/slcan`), a CAN bus behind it | DroneCAN ESC node (index 0) and servo (actuator 0) | `dronecan` over `slcan:` |
//! | autopilot | UDP on 127.0.0.1 | ArduPilot Rover (GUIDED, armed) | `mavlink`, `navigation = false` |
//! | vendor front seat | TCP on 127.0.0.1 | Clearpath Heron | `heron`, `navigation = false` |
//! | vendor front seat | UDP on 127.0.0.1 | BlueBoat | `blueboat`, `navigation = false` |
//! | vendor front seat | TCP on 127.0.0.1 | Bluefin Huxley (the one protocol that acknowledges commands) | `bluefin`, `navigation = false` |
//!
//! One simulated vehicle ([`SimWorld`], the embedded mission's model on the wall clock)
//! is moved by the ESC twin alone: the mixer's thrust reaches it as DroneCAN frames
//! through the SLCAN bytes. The autopilot and front-seat twins read the same vehicle
//! but their commands are only counted ([`Observer`]): a real boat has one set of
//! actuators, and this one is driven over CAN. The GPS is the only navigation source
//! (the other drivers' own estimates are switched off with `navigation = false`), so a
//! GPS fault is a navigation fault.
//!
//! Every twin can be made to misbehave on cue: the GPS and the SLCAN adapter unplugged
//! (their ptys closed and the paths gone) and plugged back, the GPS silent or spraying
//! garbage, the ESC silent, the CAN bus down, the autopilot's heartbeat lost or its mode
//! switched by the pilot, a front seat revoking control or ignoring commands.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use backseat::clock::Clock;
use backseat::platform::sim::{run_physics, SimWorld};
use backseat_drivers::can::bus::CanBus;
use backseat_drivers::can::dronecan_twin::{self, EscTwinConfig, EscTwinControl};
use backseat_drivers::can::{slcan_twin, CanLink};
use backseat_drivers::frontseat::blueboat_twin::{BlueBoatTwin, BlueBoatTwinConfig};
use backseat_drivers::frontseat::bluefin_twin::{BluefinTwin, BluefinTwinConfig};
use backseat_drivers::frontseat::control::TwinControl;
use backseat_drivers::frontseat::heron_twin::{HeronTwin, HeronTwinConfig};
use backseat_drivers::gps::{NmeaTwin, NmeaTwinConfig};
use backseat_drivers::mavlink::{RoverTwin, TwinConfig, TwinHandle};
use backseat_drivers::pty::{PtyPair, SlaveGuard};
use backseat_drivers::twin::{SimVehicle, VehicleState};
use backseat_protocols::dronecan::types::esc::RawCommand;
use backseat_protocols::dronecan::DataType;
use backseat_protocols::mavlink::mode;
use backseat_protocols::msg::{CourseCommand, ThrustCommand};
use tokio::io::AsyncWriteExt;
use tokio::sync::watch;
use tokio::task::JoinHandle;

/// A twin that reads the vehicle but does not move it: its commands are counted.
pub struct Observer {
    world: Arc<SimWorld>,
    /// Thrust commands received.
    pub thrust: AtomicU64,
    /// Course commands received (a stop included).
    pub course: AtomicU64,
}

impl SimVehicle for Observer {
    fn state(&self) -> VehicleState {
        self.world.state()
    }
    fn set_thrust(&self, _cmd: &ThrustCommand) {
        self.thrust.fetch_add(1, Ordering::Relaxed);
    }
    fn set_course(&self, _cmd: Option<CourseCommand>) {
        self.course.fetch_add(1, Ordering::Relaxed);
    }
}

/// What the GPS twin writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum GpsMode {
    /// Its sentences.
    Normal = 0,
    /// Nothing (the port stays open: a receiver that lost its antenna and says nothing).
    Silent = 1,
    /// Random bytes instead of sentences.
    Garbage = 2,
}

/// A pty-backed twin that can be unplugged: its task and the guard of its slave side.
struct Plug {
    task: JoinHandle<()>,
    _guard: SlaveGuard,
}

impl Drop for Plug {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Every twin, and the handles that make them misbehave.
pub struct TwinHost {
    /// Where the ptys' paths are.
    pub dir: PathBuf,
    /// The vehicle.
    pub world: Arc<SimWorld>,
    /// The vehicle as the autopilot and front-seat twins see it.
    pub observer: Arc<Observer>,
    gps_mode: Arc<AtomicU8>,
    gps: Option<Plug>,
    slcan: Option<Plug>,
    /// The CAN bus behind the SLCAN adapter.
    pub can: CanBus,
    /// The ESC twin's faults.
    pub esc: EscTwinControl,
    /// Every `esc.RawCommand` seen on the CAN bus: when, and ESC 0's setpoint.
    pub raw_commands: Arc<Mutex<Vec<(Instant, i16)>>>,
    /// The Rover twin.
    pub rover: TwinHandle,
    /// The Heron twin's flags.
    pub heron: TwinControl,
    /// The BlueBoat twin's flags.
    pub blueboat: TwinControl,
    /// The Bluefin twin's flags.
    pub bluefin: TwinControl,
    rover_addr: std::net::SocketAddr,
    heron_addr: std::net::SocketAddr,
    blueboat_addr: std::net::SocketAddr,
    bluefin_addr: std::net::SocketAddr,
    stop: watch::Sender<bool>,
    tasks: Vec<JoinHandle<()>>,
}

impl Drop for TwinHost {
    fn drop(&mut self) {
        let _ = self.stop.send(true);
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// The embedded default mission's vehicle model, datum and controller, as `backseat run`
/// with no `[mission]` loads them.
fn world_now() -> Arc<SimWorld> {
    use backseat::config::ConfigFile;
    use backseat::service::daemon::{datum, load_mission, sim_config};
    let config = ConfigFile::embedded()
        .validate()
        .expect("the embedded config");
    let mission = load_mission(&config).expect("the embedded mission");
    let sim = sim_config(&config, &mission).expect("its simulator block");
    let now = Clock::wall().now().as_secs_f64();
    SimWorld::new(&sim, datum(&config, &mission), None, 100.0, now)
}

impl TwinHost {
    /// Start every twin; pty paths go in `dir`.
    pub async fn start(dir: &Path) -> TwinHost {
        let (stop, stop_rx) = watch::channel(false);
        let world = world_now();
        let observer = Arc::new(Observer {
            world: world.clone(),
            thrust: AtomicU64::new(0),
            course: AtomicU64::new(0),
        });
        let mut tasks = vec![tokio::spawn(run_physics(
            world.clone(),
            Clock::wall(),
            Duration::from_millis(50),
            stop_rx.clone(),
        ))];
        // CAN: the ESC and servo nodes on a bus of this host's own.
        let can = CanBus::named(&format!("twin-host:{}", dir.display()));
        let esc = EscTwinControl::default();
        let raw_commands: Arc<Mutex<Vec<(Instant, i16)>>> = Arc::default();
        {
            let mut node = can.node();
            let log = raw_commands.clone();
            let mut stop = stop_rx.clone();
            tasks.push(tokio::spawn(async move {
                let id = u32::from(RawCommand::TYPE_ID) << 8;
                loop {
                    let f = tokio::select! {
                        _ = stop.changed() => return,
                        f = node.receive() => f,
                    };
                    let Ok(f) = f else { continue };
                    let d = f.data();
                    if f.id().as_raw() & 0x00FF_FF80 != id || d.is_empty() {
                        continue;
                    }
                    if let Ok(c) = RawCommand::decode(&d[..d.len() - 1]) {
                        if let Some(v) = c.cmd.first() {
                            log.lock().unwrap().push((Instant::now(), *v));
                        }
                    }
                }
            }));
        }
        tasks.push(tokio::spawn(dronecan_twin::run(
            can.node(),
            EscTwinConfig::new(&[0], &[0]),
            world.clone(),
            esc.clone(),
            stop_rx.clone(),
        )));
        // The autopilot, handed over in GUIDED and armed as a pilot would.
        let view: Arc<dyn SimVehicle> = observer.clone();
        let (rover_twin, rover) = RoverTwin::bind(
            TwinConfig {
                start_mode: mode::GUIDED,
                start_armed: true,
                ..TwinConfig::default()
            },
            view.clone(),
        )
        .await
        .expect("the Rover twin binds");
        let rover_addr = rover.addr();
        tasks.push(tokio::spawn(rover_twin.run(stop_rx.clone())));
        let heron = TwinControl::default();
        let heron_twin = HeronTwin::bind(view.clone(), heron.clone(), HeronTwinConfig::default())
            .expect("the Heron twin listens");
        let heron_addr = heron_twin.local_addr();
        tasks.push(tokio::spawn(heron_twin.run(stop_rx.clone())));
        let blueboat = TwinControl::default();
        let bluefin = TwinControl::default();
        let bf = BluefinTwin::bind(view.clone(), bluefin.clone(), BluefinTwinConfig::default())
            .expect("the Bluefin twin listens");
        let bluefin_addr = bf.local_addr();
        tasks.push(tokio::spawn(bf.run(stop_rx.clone())));
        let bb = BlueBoatTwin::bind(view, blueboat.clone(), BlueBoatTwinConfig::default())
            .await
            .expect("the BlueBoat twin binds");
        let blueboat_addr = bb.local_addr();
        tasks.push(tokio::spawn(bb.run(stop_rx.clone())));
        let mut host = TwinHost {
            dir: dir.to_path_buf(),
            world,
            observer,
            gps_mode: Arc::new(AtomicU8::new(GpsMode::Normal as u8)),
            gps: None,
            slcan: None,
            can,
            esc,
            raw_commands,
            rover,
            heron,
            blueboat,
            bluefin,
            rover_addr,
            heron_addr,
            blueboat_addr,
            bluefin_addr,
            stop,
            tasks,
        };
        host.plug_gps();
        host.plug_slcan();
        host
    }

    fn gps_path(&self) -> PathBuf {
        self.dir.join("gps")
    }

    fn slcan_path(&self) -> PathBuf {
        self.dir.join("slcan")
    }

    /// The `[platform]`, `[[driver]]` and `[moos]` sections of a daemon using every twin.
    pub fn config(&self) -> String {
        format!(
            "[platform]\ntype = \"drivers\"\nnav_stale_after = 2.0\ncommand_stale_after = 2.0\n\
             control_rate_hz = 10\n\
             [moos]\nport = 0\n\
             [[driver]]\nname = \"gps\"\nkind = \"nmea\"\nlink = \"serial:{gps}:4800\"\n\
             [[driver]]\nname = \"escs\"\nkind = \"dronecan\"\nlink = \"slcan:{slcan}:115200\"\n\
             esc_indices = [0]\nactuator_ids = [0]\nrate_hz = 50\n\
             [[driver]]\nname = \"autopilot\"\nkind = \"mavlink\"\nconnection = \"udpout:{rover}\"\n\
             rate_hz = 10\nnavigation = false\n\
             [[driver]]\nname = \"heron\"\nkind = \"heron\"\nlink = \"tcp:{heron}\"\nnavigation = false\n\
             [[driver]]\nname = \"blueboat\"\nkind = \"blueboat\"\n\
             link = \"udp:127.0.0.1:0>{blueboat}\"\nnavigation = false\n\
             [[driver]]\nname = \"bluefin\"\nkind = \"bluefin\"\nlink = \"tcp:{bluefin}\"\n\
             extra_bplog = [\"RBS\"]\nnavigation = false\n\
             resend_after = 1.0\nresend_attempts = 1\nallowed_demerits = 1\n",
            gps = self.gps_path().display(),
            slcan = self.slcan_path().display(),
            rover = self.rover_addr,
            heron = self.heron_addr,
            blueboat = self.blueboat_addr,
            bluefin = self.bluefin_addr,
        )
    }

    /// Plug the GPS in: a fresh pty at its path, the twin writing to it.
    pub fn plug_gps(&mut self) {
        let (mut master, guard) = PtyPair::open(Some(&self.gps_path()))
            .expect("a pty for the GPS")
            .into_parts();
        let mut twin = NmeaTwin::new(&NmeaTwinConfig::default()).expect("the NMEA twin");
        let poll = Duration::from_secs_f64(twin.poll_period());
        let world = self.world.clone();
        let mode = self.gps_mode.clone();
        let mut stop = self.stop.subscribe();
        let task = tokio::spawn(async move {
            let mut iv = tokio::time::interval(poll);
            let mut seed = 0x9e37_79b9_7f4a_7c15u64;
            loop {
                tokio::select! {
                    _ = stop.changed() => return,
                    _ = iv.tick() => {}
                }
                let s = world.state();
                let bytes: Vec<u8> = match mode.load(Ordering::Relaxed) {
                    m if m == GpsMode::Silent as u8 => {
                        // Keep the twin's schedule going, say nothing.
                        let _ = twin.step(&s);
                        continue;
                    }
                    m if m == GpsMode::Garbage as u8 => {
                        let _ = twin.step(&s);
                        (0..400)
                            .map(|_| {
                                seed ^= seed << 13;
                                seed ^= seed >> 7;
                                seed ^= seed << 17;
                                (seed >> 24) as u8
                            })
                            .collect()
                    }
                    _ => twin.step(&s).to_vec(),
                };
                if master.write_all(&bytes).await.is_err() {
                    return;
                }
            }
        });
        self.gps = Some(Plug {
            task,
            _guard: guard,
        });
    }

    /// Unplug the GPS: its pty closed, its path gone.
    pub fn unplug_gps(&mut self) {
        self.gps = None;
    }

    /// What the GPS twin writes from now on.
    pub fn gps_mode(&self, m: GpsMode) {
        self.gps_mode.store(m as u8, Ordering::Relaxed);
    }

    /// Plug the SLCAN adapter in: a fresh pty at its path, the adapter twin on the bus.
    pub fn plug_slcan(&mut self) {
        let (master, guard) = PtyPair::open(Some(&self.slcan_path()))
            .expect("a pty for the SLCAN adapter")
            .into_parts();
        let node = self.can.node();
        let stop = self.stop.subscribe();
        let task = tokio::spawn(async move {
            let _ = slcan_twin::run(master, node, stop).await;
        });
        self.slcan = Some(Plug {
            task,
            _guard: guard,
        });
    }

    /// Unplug the SLCAN adapter.
    pub fn unplug_slcan(&mut self) {
        self.slcan = None;
    }

    /// The pilot switches the autopilot to `custom_mode`.
    pub fn pilot_mode(&self, custom_mode: u32) {
        self.rover.pilot_mode(custom_mode);
    }

    /// Commands the autopilot and front-seat twins have received.
    pub fn observed(&self) -> (u64, u64) {
        (
            self.observer.thrust.load(Ordering::Relaxed),
            self.observer.course.load(Ordering::Relaxed),
        )
    }

    /// ESC 0's setpoints on the bus since `t`.
    pub fn raw_commands_since(&self, t: Instant) -> Vec<(Instant, i16)> {
        self.raw_commands
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, _)| *at >= t)
            .copied()
            .collect()
    }

    /// Stop every twin.
    pub fn stop(&self) {
        let _ = self.stop.send(true);
    }
}
