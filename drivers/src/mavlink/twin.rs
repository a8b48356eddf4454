//! A simulated ArduPilot Rover boat speaking MAVLink (platforms spec §1d, §4), for
//! `backseat sim --platform mavlink` and the driver's tests: it answers on a UDP socket
//! on 127.0.0.1 (like `udpin`: to whoever last sent to it, in the version that peer
//! used, as ArduPilot does) and behaves like Rover for the messages the back seat uses:
//!
//! * HEARTBEAT (and SYSTEM_TIME) at 1 Hz: MAV_TYPE_SURFACE_BOAT, MAV_AUTOPILOT_ARDUPILOTMEGA, the custom
//!   mode (Rover's numbers) and the armed flag (base_mode bit 128);
//! * COMMAND_LONG with a COMMAND_ACK: MAV_CMD_DO_SET_MODE (any Rover mode),
//!   MAV_CMD_COMPONENT_ARM_DISARM (or DENIED, when told to refuse),
//!   MAV_CMD_SET_MESSAGE_INTERVAL (−1 off, 0 default, else µs), anything else
//!   UNSUPPORTED;
//! * SET_POSITION_TARGET_LOCAL_NED, only in GUIDED and armed and only velocity-only
//!   (type_mask 0x0DE7): heading atan2(vy, vx) and speed |v| (clamped to `wp_speed`) go
//!   to the simulated vehicle's own loops ([`SimVehicle::set_course`]); with no new
//!   target for `guid_timeout` (GUID_TIMEOUT, 3 s) the vehicle stops, as do leaving
//!   GUIDED and disarming;
//! * telemetry from [`SimVehicle::state`] at the requested intervals:
//!   GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, GPS_RAW_INT, SYS_STATUS, BATTERY_STATUS,
//!   EKF_STATUS_REPORT. Streams start at `default_rate_hz` (0 by default: nothing but
//!   the heartbeat until asked, so a driver that does not ask sees no navigation).
//!
//! The twin keeps its own time: wall time × `warp` (the simulated clock runs at the
//! warp in `sim --platform`), so intervals and GUID_TIMEOUT are in vehicle seconds.
//! [`TwinHandle`] lets tests play the pilot (change mode, disarm), refuse arming,
//! silence the vehicle (heartbeat loss) and reboot it, and read what it received.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use backseat_protocols::mavlink::{
    self as glue, decode_datagram, encode, ids, mode, raw_bytes, rover_mode_name, Frame, MavHeader,
    MavMessage, MavlinkVersion, ARMED_FLAG, CUSTOM_MODE_FLAG,
};
use backseat_protocols::msg::{CourseCommand, ThrustCommand};
use mavlink::dialects::ardupilotmega as apm;
use tokio::net::UdpSocket;
use tokio::sync::watch;
use tokio::time::Instant;

use crate::twin::{SimVehicle, VehicleState};

/// How the twin behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct TwinConfig {
    /// The vehicle's system id.
    pub system_id: u8,
    /// Its autopilot's component id.
    pub component_id: u8,
    /// The mode at start (and after a reboot).
    pub start_mode: u32,
    /// Armed at start.
    pub start_armed: bool,
    /// GUID_TIMEOUT, in vehicle seconds.
    pub guid_timeout: Duration,
    /// WP_SPEED: the fastest target it follows, m/s.
    pub wp_speed: f64,
    /// Vehicle seconds per wall second.
    pub warp: f64,
    /// Streams' rate before any request (Hz; 0 = off).
    pub default_rate_hz: f64,
    /// Speak this version whatever the peer uses (`None`: answer in the peer's).
    pub speak: Option<MavlinkVersion>,
}

impl Default for TwinConfig {
    fn default() -> Self {
        TwinConfig {
            system_id: 1,
            component_id: 1,
            start_mode: mode::MANUAL,
            start_armed: false,
            guid_timeout: Duration::from_secs(3),
            wp_speed: 5.0,
            warp: 1.0,
            default_rate_hz: 0.0,
            speak: None,
        }
    }
}

/// The streams the twin can send, by message id.
const STREAMS: [u32; 7] = [
    ids::GLOBAL_POSITION_INT,
    ids::ATTITUDE,
    ids::VFR_HUD,
    ids::GPS_RAW_INT,
    ids::SYS_STATUS,
    ids::BATTERY_STATUS,
    ids::EKF_STATUS_REPORT,
];

/// What the twin has seen and does, for tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TwinStatus {
    /// Current mode.
    pub mode: u32,
    /// Armed.
    pub armed: bool,
    /// Velocity targets followed.
    pub targets: u64,
    /// Targets ignored (not GUIDED and armed, or not velocity-only).
    pub targets_ignored: u64,
    /// The last target followed (heading deg, speed m/s).
    pub last_target: Option<(f64, f64)>,
    /// Times GUID_TIMEOUT stopped the vehicle.
    pub guided_timeouts: u64,
    /// Stream intervals now in force (message id → µs; absent = off).
    pub intervals: BTreeMap<u32, i64>,
    /// COMMAND_LONGs received (command id, result sent).
    pub commands: Vec<(u32, String)>,
    /// Heartbeats received from the back seat.
    pub peer_heartbeats: u64,
    /// The version the peer last used.
    pub peer_version: Option<MavlinkVersion>,
    /// Frames received that did not decode.
    pub rejected: u64,
    /// Datagrams sent.
    pub sent: u64,
}

#[derive(Debug)]
struct Shared {
    status: TwinStatus,
    refuse_arm: bool,
    silent: bool,
    reboot: bool,
    pilot_mode: Option<u32>,
    pilot_armed: Option<bool>,
}

/// A handle on a running twin.
#[derive(Debug, Clone)]
pub struct TwinHandle {
    shared: Arc<Mutex<Shared>>,
    addr: SocketAddr,
}

impl TwinHandle {
    fn lock(&self) -> MutexGuard<'_, Shared> {
        // Short sections that leave the state consistent.
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Where the twin listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// What the twin has seen.
    pub fn status(&self) -> TwinStatus {
        self.lock().status.clone()
    }

    /// The pilot switches the mode (from the RC or a GCS).
    pub fn pilot_mode(&self, custom_mode: u32) {
        self.lock().pilot_mode = Some(custom_mode);
    }

    /// The pilot arms or disarms.
    pub fn pilot_arm(&self, armed: bool) {
        self.lock().pilot_armed = Some(armed);
    }

    /// Refuse arming (pre-arm checks failing).
    pub fn refuse_arm(&self, refuse: bool) {
        self.lock().refuse_arm = refuse;
    }

    /// Stop (or resume) sending and answering anything: the link is cut.
    pub fn silence(&self, silent: bool) {
        self.lock().silent = silent;
    }

    /// Reboot the autopilot: its boot clock restarts, streams go back to their
    /// defaults, it comes up disarmed in its start mode.
    pub fn reboot(&self) {
        self.lock().reboot = true;
    }
}

/// The twin.
pub struct RoverTwin {
    socket: UdpSocket,
    cfg: TwinConfig,
    world: Arc<dyn SimVehicle>,
    shared: Arc<Mutex<Shared>>,
    // Vehicle state.
    start: Instant,
    boot_at: f64,
    mode: u32,
    armed: bool,
    last_target_at: Option<f64>,
    intervals: BTreeMap<u32, f64>,
    next_due: BTreeMap<u32, f64>,
    next_heartbeat: f64,
    peer: Option<SocketAddr>,
    peer_version: MavlinkVersion,
    seq: u8,
}

impl std::fmt::Debug for RoverTwin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RoverTwin")
            .field("cfg", &self.cfg)
            .field("mode", &self.mode)
            .field("armed", &self.armed)
            .finish_non_exhaustive()
    }
}

impl RoverTwin {
    /// A twin on a fresh UDP socket on 127.0.0.1 (port chosen by the system).
    pub async fn bind(
        cfg: TwinConfig,
        world: Arc<dyn SimVehicle>,
    ) -> std::io::Result<(RoverTwin, TwinHandle)> {
        let socket = UdpSocket::bind("127.0.0.1:0").await?;
        Self::on_socket(socket, cfg, world)
    }

    /// A twin on a bound std socket (from synchronous set-up code inside a runtime).
    pub fn from_std(
        socket: std::net::UdpSocket,
        cfg: TwinConfig,
        world: Arc<dyn SimVehicle>,
    ) -> std::io::Result<(RoverTwin, TwinHandle)> {
        socket.set_nonblocking(true)?;
        Self::on_socket(UdpSocket::from_std(socket)?, cfg, world)
    }

    fn on_socket(
        socket: UdpSocket,
        cfg: TwinConfig,
        world: Arc<dyn SimVehicle>,
    ) -> std::io::Result<(RoverTwin, TwinHandle)> {
        let addr = socket.local_addr()?;
        let shared = Arc::new(Mutex::new(Shared {
            status: TwinStatus::default(),
            refuse_arm: false,
            silent: false,
            reboot: false,
            pilot_mode: None,
            pilot_armed: None,
        }));
        let mut t = RoverTwin {
            socket,
            world,
            shared: shared.clone(),
            start: Instant::now(),
            boot_at: 0.0,
            mode: cfg.start_mode,
            armed: cfg.start_armed,
            last_target_at: None,
            intervals: BTreeMap::new(),
            next_due: BTreeMap::new(),
            next_heartbeat: 0.0,
            peer: None,
            peer_version: MavlinkVersion::V2,
            seq: 0,
            cfg,
        };
        t.reset_streams();
        t.publish();
        Ok((t, TwinHandle { shared, addr }))
    }

    fn lock(&self) -> MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn warp(&self) -> f64 {
        if self.cfg.warp.is_finite() && self.cfg.warp > 0.0 {
            self.cfg.warp
        } else {
            1.0
        }
    }

    /// Vehicle seconds since the twin started.
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.warp()
    }

    fn wall(&self, t: f64) -> Instant {
        self.start + Duration::from_secs_f64((t / self.warp()).max(0.0))
    }

    fn reset_streams(&mut self) {
        self.intervals.clear();
        self.next_due.clear();
        if self.cfg.default_rate_hz > 0.0 {
            for id in STREAMS {
                self.intervals.insert(id, 1.0 / self.cfg.default_rate_hz);
            }
        }
    }

    fn publish(&self) {
        let intervals = self
            .intervals
            .iter()
            .map(|(id, s)| (*id, (s * 1e6).round() as i64))
            .collect();
        let mut g = self.lock();
        g.status.mode = self.mode;
        g.status.armed = self.armed;
        g.status.intervals = intervals;
    }

    /// Run until `shutdown`.
    pub async fn run(mut self, mut shutdown: watch::Receiver<bool>) {
        let mut buf = vec![0u8; 2048];
        loop {
            let now = self.now();
            let next = self
                .next_due
                .values()
                .copied()
                .chain(std::iter::once(self.next_heartbeat))
                .chain(
                    self.last_target_at
                        .map(|t| t + self.cfg.guid_timeout.as_secs_f64()),
                )
                .fold(now + 0.5 * self.warp(), f64::min);
            // Pilot actions and faults are looked at at least every 50 ms of wall time.
            let wake = self
                .wall(next)
                .min(Instant::now() + Duration::from_millis(50));
            tokio::select! {
                r = self.socket.recv_from(&mut buf) => {
                    if let Ok((n, from)) = r {
                        let bytes = buf.get(..n).unwrap_or_default().to_vec();
                        self.on_datagram(&bytes, from).await;
                    }
                }
                _ = tokio::time::sleep_until(wake) => self.on_time().await,
                r = shutdown.changed() => {
                    if r.is_err() || *shutdown.borrow() {
                        self.world.set_course(None);
                        return;
                    }
                }
            }
        }
    }

    async fn on_datagram(&mut self, bytes: &[u8], from: SocketAddr) {
        if self.lock().silent {
            return;
        }
        let d = decode_datagram(bytes);
        self.lock().status.rejected += d.rejected.len() as u64;
        if d.frames.is_empty() {
            return;
        }
        self.peer = Some(from);
        for f in d.frames {
            self.peer_version = f.version;
            self.lock().status.peer_version = Some(f.version);
            self.on_frame(f).await;
        }
        self.publish();
    }

    fn for_us(&self, system: u8) -> bool {
        system == 0 || system == self.cfg.system_id
    }

    async fn on_frame(&mut self, f: Frame) {
        match f.msg {
            MavMessage::HEARTBEAT(_) => self.lock().status.peer_heartbeats += 1,
            MavMessage::COMMAND_LONG(c) if self.for_us(c.target_system) => {
                let result = self.command(&c);
                self.lock()
                    .status
                    .commands
                    .push((c.command as u32, glue::result_name(result).to_string()));
                let ack = MavMessage::COMMAND_ACK(apm::COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                });
                self.send(&ack).await;
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) if self.for_us(t.target_system) => {
                let now = self.now();
                let follow = (self.mode == mode::GUIDED && self.armed)
                    .then(|| glue::read_velocity_target(&t))
                    .flatten();
                match follow {
                    Some((heading, speed)) => {
                        let speed = speed.min(self.cfg.wp_speed);
                        self.world.set_course(Some(CourseCommand {
                            heading_deg: heading,
                            speed_mps: speed,
                            depth_m: None,
                        }));
                        self.last_target_at = Some(now);
                        let mut g = self.lock();
                        g.status.targets += 1;
                        g.status.last_target = Some((heading, speed));
                    }
                    None => self.lock().status.targets_ignored += 1,
                }
            }
            _ => {}
        }
    }

    fn set_mode(&mut self, m: u32) {
        if m != self.mode {
            self.mode = m;
            self.last_target_at = None;
            // Entering or leaving GUIDED: no target until one arrives.
            self.world.set_course(None);
        }
    }

    fn command(&mut self, c: &apm::COMMAND_LONG_DATA) -> apm::MavResult {
        use apm::MavResult as R;
        match c.command {
            apm::MavCmd::MAV_CMD_DO_SET_MODE => {
                let m = c.param2;
                let valid = m.is_finite()
                    && m >= 0.0
                    && m.fract() == 0.0
                    && !rover_mode_name(m as u32).starts_with("MODE_")
                    && m as u32 != mode::INITIALISING;
                if c.param1 as u32 & 1 == 0 || !valid {
                    return R::MAV_RESULT_DENIED;
                }
                self.set_mode(m as u32);
                R::MAV_RESULT_ACCEPTED
            }
            apm::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                if c.param1 == 1.0 {
                    if self.lock().refuse_arm {
                        return R::MAV_RESULT_DENIED;
                    }
                    self.armed = true;
                    R::MAV_RESULT_ACCEPTED
                } else if c.param1 == 0.0 {
                    self.armed = false;
                    self.last_target_at = None;
                    self.world.set_course(None);
                    R::MAV_RESULT_ACCEPTED
                } else {
                    R::MAV_RESULT_DENIED
                }
            }
            apm::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let id = c.param1;
                if !(id.is_finite() && id >= 0.0 && STREAMS.contains(&(id as u32))) {
                    return R::MAV_RESULT_DENIED;
                }
                let id = id as u32;
                let us = c.param2;
                if us == -1.0 {
                    self.intervals.remove(&id);
                } else if us == 0.0 {
                    if self.cfg.default_rate_hz > 0.0 {
                        self.intervals.insert(id, 1.0 / self.cfg.default_rate_hz);
                    } else {
                        self.intervals.remove(&id);
                    }
                } else if us.is_finite() && us > 0.0 {
                    // ArduPilot sends no faster than its scheduler; 400 Hz is plenty here.
                    self.intervals.insert(id, (f64::from(us) / 1e6).max(0.0025));
                } else {
                    return R::MAV_RESULT_DENIED;
                }
                self.next_due.remove(&id);
                R::MAV_RESULT_ACCEPTED
            }
            _ => R::MAV_RESULT_UNSUPPORTED,
        }
    }

    async fn on_time(&mut self) {
        let (silent, reboot, pilot_mode, pilot_armed) = {
            let mut g = self.lock();
            (
                g.silent,
                std::mem::take(&mut g.reboot),
                g.pilot_mode.take(),
                g.pilot_armed.take(),
            )
        };
        let now = self.now();
        if reboot {
            self.boot_at = now;
            self.armed = false;
            self.set_mode(self.cfg.start_mode);
            self.world.set_course(None);
            self.reset_streams();
        }
        if let Some(m) = pilot_mode {
            self.set_mode(m);
        }
        if let Some(a) = pilot_armed {
            self.armed = a;
            if !a {
                self.last_target_at = None;
                self.world.set_course(None);
            }
        }
        // GUID_TIMEOUT: no new target in time stops the vehicle.
        if let Some(t) = self.last_target_at {
            if now - t >= self.cfg.guid_timeout.as_secs_f64() {
                self.last_target_at = None;
                self.world.set_course(None);
                self.lock().status.guided_timeouts += 1;
            }
        }
        self.publish();
        if silent {
            return;
        }
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + 1.0;
            let hb = self.heartbeat();
            self.send(&hb).await;
            // SYSTEM_TIME with it, as ArduPilot sends it unasked (its boot clock shows
            // a reboot even before any stream is set up again).
            let t = MavMessage::SYSTEM_TIME(apm::SYSTEM_TIME_DATA {
                time_unix_usec: 0,
                time_boot_ms: ((now - self.boot_at).max(0.0) * 1000.0) as u32,
            });
            self.send(&t).await;
        }
        let due: Vec<u32> = self
            .intervals
            .keys()
            .copied()
            .filter(|id| self.next_due.get(id).is_none_or(|t| now >= *t))
            .collect();
        if due.is_empty() {
            return;
        }
        let s = self.world.state();
        for id in due {
            let iv = self.intervals.get(&id).copied().unwrap_or(1.0);
            // Keep the schedule (no drift), but never a burst to catch up.
            let next = self.next_due.get(&id).map_or(now, |t| t + iv);
            self.next_due
                .insert(id, if next <= now { now + iv } else { next });
            if let Some(m) = self.telemetry(id, &s, now) {
                self.send(&m).await;
            }
        }
    }

    fn heartbeat(&self) -> MavMessage {
        MavMessage::HEARTBEAT(apm::HEARTBEAT_DATA {
            custom_mode: self.mode,
            mavtype: apm::MavType::MAV_TYPE_SURFACE_BOAT,
            autopilot: apm::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: apm::MavModeFlag::from_bits_retain(
                CUSTOM_MODE_FLAG | if self.armed { ARMED_FLAG } else { 0 },
            ),
            system_status: if self.armed {
                apm::MavState::MAV_STATE_ACTIVE
            } else {
                apm::MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        })
    }

    fn telemetry(&self, id: u32, s: &VehicleState, now: f64) -> Option<MavMessage> {
        let boot_ms = ((now - self.boot_at).max(0.0) * 1000.0) as u32;
        let cog = s.cog_deg.to_radians();
        let (vn, ve) = (s.sog_mps * cog.cos(), s.sog_mps * cog.sin());
        let cm = |v: f64| (v * 100.0).round().clamp(-32767.0, 32767.0) as i16;
        let e7 = |d: f64| (d * 1e7).round() as i32;
        let cdeg = |d: f64| ((d.rem_euclid(360.0) * 100.0).round() as u16) % 36000;
        let volts = s.battery_v.max(0.0);
        Some(match id {
            ids::GLOBAL_POSITION_INT => {
                MavMessage::GLOBAL_POSITION_INT(apm::GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: boot_ms,
                    lat: e7(s.lat_deg),
                    lon: e7(s.lon_deg),
                    alt: 0,
                    relative_alt: 0,
                    vx: cm(vn),
                    vy: cm(ve),
                    vz: 0,
                    hdg: cdeg(s.heading_deg),
                })
            }
            ids::ATTITUDE => {
                let yaw = (s.heading_deg.rem_euclid(360.0) + 180.0).rem_euclid(360.0) - 180.0;
                MavMessage::ATTITUDE(apm::ATTITUDE_DATA {
                    time_boot_ms: boot_ms,
                    roll: 0.0,
                    pitch: 0.0,
                    yaw: yaw.to_radians() as f32,
                    rollspeed: 0.0,
                    pitchspeed: 0.0,
                    yawspeed: s.yaw_rate_dps.to_radians() as f32,
                })
            }
            ids::VFR_HUD => MavMessage::VFR_HUD(apm::VFR_HUD_DATA {
                airspeed: s.speed_mps as f32,
                groundspeed: s.sog_mps as f32,
                alt: 0.0,
                climb: 0.0,
                heading: (s.heading_deg.rem_euclid(360.0).round() as i16) % 360,
                throttle: ((s.speed_mps / self.cfg.wp_speed.max(0.1)) * 100.0).clamp(0.0, 100.0)
                    as u16,
            }),
            ids::GPS_RAW_INT => MavMessage::GPS_RAW_INT(apm::GPS_RAW_INT_DATA {
                time_usec: u64::from(boot_ms) * 1000,
                lat: e7(s.lat_deg),
                lon: e7(s.lon_deg),
                alt: 0,
                eph: 80,
                epv: 120,
                vel: (s.sog_mps * 100.0).round().clamp(0.0, 65534.0) as u16,
                cog: cdeg(s.cog_deg),
                fix_type: apm::GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 12,
            }),
            ids::SYS_STATUS => {
                let sensors = apm::MavSysStatusSensor::from_bits_retain(0x0020_fc2f);
                MavMessage::SYS_STATUS(apm::SYS_STATUS_DATA {
                    onboard_control_sensors_present: sensors,
                    onboard_control_sensors_enabled: sensors,
                    onboard_control_sensors_health: sensors,
                    load: 200,
                    voltage_battery: (volts * 1000.0).round().min(65534.0) as u16,
                    current_battery: -1,
                    drop_rate_comm: 0,
                    errors_comm: 0,
                    errors_count1: 0,
                    errors_count2: 0,
                    errors_count3: 0,
                    errors_count4: 0,
                    battery_remaining: -1,
                })
            }
            ids::BATTERY_STATUS => {
                let mut voltages = [u16::MAX; 10];
                voltages[0] = (volts * 1000.0).round().min(65534.0) as u16;
                MavMessage::BATTERY_STATUS(apm::BATTERY_STATUS_DATA {
                    current_consumed: -1,
                    energy_consumed: -1,
                    temperature: i16::MAX,
                    voltages,
                    current_battery: -1,
                    id: 0,
                    battery_function: apm::MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                    mavtype: apm::MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                    battery_remaining: -1,
                })
            }
            ids::EKF_STATUS_REPORT => MavMessage::EKF_STATUS_REPORT(apm::EKF_STATUS_REPORT_DATA {
                velocity_variance: 0.05,
                pos_horiz_variance: 0.04,
                pos_vert_variance: 0.1,
                compass_variance: 0.02,
                terrain_alt_variance: 0.0,
                flags: apm::EkfStatusFlags::from_bits_retain(0x037f),
            }),
            _ => return None,
        })
    }

    async fn send(&mut self, msg: &MavMessage) {
        let Some(peer) = self.peer else {
            return;
        };
        let version = self.cfg.speak.unwrap_or(self.peer_version);
        let header = MavHeader {
            system_id: u32::from(self.cfg.system_id),
            component_id: self.cfg.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        if let Ok(raw) = encode(version, header, msg) {
            if self.socket.send_to(raw_bytes(&raw), peer).await.is_ok() {
                self.lock().status.sent += 1;
            }
        }
    }
}

/// A small kinematic boat for tests and benchmarks without the daemon's world: speed
/// and heading approach the commanded course at fixed rates, position integrates the
/// velocity (flat earth around `origin`), time is the tokio clock.
#[derive(Debug)]
pub struct KinematicBoat {
    inner: Mutex<Kin>,
}

#[derive(Debug)]
struct Kin {
    origin: (f64, f64),
    t: Instant,
    x: f64,
    y: f64,
    heading: f64,
    speed: f64,
    yaw_rate: f64,
    course: Option<CourseCommand>,
}

/// Metres per degree of latitude (spherical earth, as MOOS's flat projection).
const M_PER_DEG: f64 = 111_194.9;

impl KinematicBoat {
    /// A boat at rest at `origin` (lat, lon), heading north.
    pub fn new(origin: (f64, f64)) -> KinematicBoat {
        KinematicBoat {
            inner: Mutex::new(Kin {
                origin,
                t: Instant::now(),
                x: 0.0,
                y: 0.0,
                heading: 0.0,
                speed: 0.0,
                yaw_rate: 0.0,
                course: None,
            }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Kin> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The course it is holding.
    pub fn course(&self) -> Option<CourseCommand> {
        self.lock().course
    }

    fn advance(k: &mut Kin) {
        let now = Instant::now();
        let dt = now.saturating_duration_since(k.t).as_secs_f64();
        k.t = now;
        if dt <= 0.0 {
            return;
        }
        let (want_h, want_s) = k
            .course
            .map_or((k.heading, 0.0), |c| (c.heading_deg, c.speed_mps));
        let err = (want_h - k.heading + 540.0).rem_euclid(360.0) - 180.0;
        let turn = err.clamp(-30.0 * dt, 30.0 * dt);
        k.heading = (k.heading + turn).rem_euclid(360.0);
        k.yaw_rate = turn / dt;
        let ds = (want_s - k.speed).clamp(-0.5 * dt, 0.5 * dt);
        k.speed += ds;
        let h = k.heading.to_radians();
        k.x += k.speed * h.sin() * dt;
        k.y += k.speed * h.cos() * dt;
    }
}

impl SimVehicle for KinematicBoat {
    fn state(&self) -> VehicleState {
        let mut k = self.lock();
        Self::advance(&mut k);
        let lat = k.origin.0 + k.y / M_PER_DEG;
        let lon = k.origin.1 + k.x / (M_PER_DEG * k.origin.0.to_radians().cos());
        VehicleState {
            time_s: 0.0,
            lat_deg: lat,
            lon_deg: lon,
            x_m: k.x,
            y_m: k.y,
            heading_deg: k.heading,
            speed_mps: k.speed,
            cog_deg: k.heading,
            sog_mps: k.speed,
            depth_m: 0.0,
            yaw_rate_dps: k.yaw_rate,
            battery_v: 15.9,
        }
    }

    fn set_thrust(&self, _cmd: &ThrustCommand) {}

    fn set_course(&self, cmd: Option<CourseCommand>) {
        let mut k = self.lock();
        Self::advance(&mut k);
        k.course = cmd;
    }
}
