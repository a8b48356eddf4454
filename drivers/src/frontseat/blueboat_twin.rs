//! The BlueBoat's twin (platforms spec §1d): a simulated pavlab BlueBoat front seat on
//! UDP 127.0.0.1, trading broker v2 frames with the back seat, driven by the simulated
//! vehicle.
//!
//! * It sends a frame at `frame_hz` (10 Hz of vehicle time) to the address the last
//!   back-seat frame came from: `NAV_LAT/LONG/SPEED/COG_DGNSS`, `GPS_SATS_DGNSS`,
//!   `GPS_HDOP_DGNSS`, `NAV_HEADING/ROLL/PITCH_AHRS`, `GYRO_Z_LVL_IMU`,
//!   `NAVIGATOR_VOLTAGE/CURRENT`, `RC_CONNECTED`, `RC_CH6` and its
//!   `FS_BROKER_TX_COUNT`/`FS_BROKER_RX_COUNT`.
//! * It reads `DESIRED_THRUST_L/R` (percent) into the vehicle's two thrusters; `ALL_STOP`
//!   = 1 zeroes them, and so does a thrust older than `command_timeout` (2 s, the front
//!   seat's own safety).
//! * Its [`TwinControl`]: `link` off drops every frame both ways; `control` off selects
//!   RC mixing (`RC_CH6 = 2`; back-seat thrust ignored, the vehicle held); `nav` off sends
//!   frames without the nav keys; `acting` off ignores commands. Every frame received is
//!   recorded (as text).

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::frontseat::broker::Frame;
use backseat_protocols::msg::ThrustCommand;
use tokio::net::UdpSocket;
use tokio::sync::watch;
use tokio::time::Instant;

use super::control::TwinControl;
use super::twin_util::period;
use crate::driver::shutdown_signalled;
use crate::twin::SimVehicle;

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct BlueBoatTwinConfig {
    /// Frames per second of vehicle time.
    pub frame_hz: f64,
    /// Thrust older than this (vehicle time) is zeroed.
    pub command_timeout: Duration,
    /// Vehicle seconds per wall second.
    pub time_scale: f64,
}

impl Default for BlueBoatTwinConfig {
    fn default() -> Self {
        BlueBoatTwinConfig {
            frame_hz: 10.0,
            command_timeout: Duration::from_secs(2),
            time_scale: 1.0,
        }
    }
}

/// The simulated BlueBoat front seat.
pub struct BlueBoatTwin {
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: BlueBoatTwinConfig,
    sock: UdpSocket,
    addr: SocketAddr,
}

impl std::fmt::Debug for BlueBoatTwin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BlueBoatTwin")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl BlueBoatTwin {
    /// A twin on a free UDP port of 127.0.0.1.
    pub async fn bind(
        world: Arc<dyn SimVehicle>,
        control: TwinControl,
        cfg: BlueBoatTwinConfig,
    ) -> std::io::Result<BlueBoatTwin> {
        let sock = UdpSocket::bind(SocketAddr::from(([127, 0, 0, 1], 0))).await?;
        let addr = sock.local_addr()?;
        Ok(BlueBoatTwin {
            world,
            control,
            cfg,
            sock,
            addr,
        })
    }

    /// A twin on a UDP socket already bound (so a setup needing no runtime can bind it).
    pub fn from_std(
        world: Arc<dyn SimVehicle>,
        control: TwinControl,
        cfg: BlueBoatTwinConfig,
        sock: std::net::UdpSocket,
    ) -> std::io::Result<BlueBoatTwin> {
        sock.set_nonblocking(true)?;
        let addr = sock.local_addr()?;
        Ok(BlueBoatTwin {
            world,
            control,
            cfg,
            sock: UdpSocket::from_std(sock)?,
            addr,
        })
    }

    /// Where the back seat sends (`udp:127.0.0.1:0>ADDR`).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serve until `shutdown`.
    pub async fn run(self, mut shutdown: watch::Receiver<bool>) {
        let mut flags = self.control.subscribe();
        let mut tick = tokio::time::interval(period(self.cfg.frame_hz, self.cfg.time_scale));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let timeout = self
            .cfg
            .command_timeout
            .div_f64(self.cfg.time_scale.max(1e-6));
        let mut peer: Option<SocketAddr> = None;
        let mut last_cmd: Option<Instant> = None;
        let (mut tx, mut rx) = (0u64, 0u64);
        let mut buf = vec![0u8; 4096];
        loop {
            tokio::select! {
                _ = shutdown_signalled(&mut shutdown) => return,
                r = flags.changed() => {
                    if r.is_err() {
                        return;
                    }
                    let f = flags.borrow_and_update().clone();
                    if !f.control {
                        // RC mixing: the person with the transmitter holds the boat.
                        self.world.set_thrust(&ThrustCommand::default());
                        last_cmd = None;
                    }
                }
                r = self.sock.recv_from(&mut buf) => {
                    let Ok((n, from)) = r else { continue };
                    let f = flags.borrow().clone();
                    if !f.link {
                        continue;
                    }
                    rx += 1;
                    peer = Some(from);
                    let text = String::from_utf8_lossy(&buf[..n]).trim_end().to_string();
                    self.control.record(text);
                    let Ok(frame) = Frame::decode(&buf[..n]) else { continue };
                    if !f.acting || !f.control {
                        continue;
                    }
                    if frame.get_f64("ALL_STOP").is_some_and(|v| v != 0.0) {
                        self.world.set_thrust(&ThrustCommand::default());
                        last_cmd = None;
                    } else if let (Some(l), Some(r)) = (frame.get_f64("DESIRED_THRUST_L"), frame.get_f64("DESIRED_THRUST_R")) {
                        let pct = |v: f64| if v.is_finite() { v.clamp(-100.0, 100.0) / 100.0 } else { 0.0 };
                        self.world.set_thrust(&ThrustCommand { thrusters: vec![pct(l), pct(r)], rudders: Vec::new() });
                        last_cmd = Some(Instant::now());
                    }
                }
                _ = tick.tick() => {
                    if last_cmd.is_some_and(|t| t.elapsed() > timeout) {
                        self.world.set_thrust(&ThrustCommand::default());
                        last_cmd = None;
                    }
                    let f = flags.borrow().clone();
                    let (Some(p), true) = (peer, f.link) else { continue };
                    tx += 1;
                    let s = self.world.state();
                    let mut fr = Frame::new();
                    if f.nav {
                        fr.set_f64("NAV_LAT_DGNSS", s.lat_deg);
                        fr.set_f64("NAV_LONG_DGNSS", s.lon_deg);
                        fr.set_f64("NAV_SPEED_DGNSS", s.sog_mps);
                        fr.set_f64("NAV_COG_DGNSS", s.cog_deg.rem_euclid(360.0));
                        fr.set_f64("GPS_SATS_DGNSS", 24.0);
                        fr.set_f64("GPS_HDOP_DGNSS", 0.6);
                        fr.set_f64("NAV_HEADING_AHRS", s.heading_deg.rem_euclid(360.0));
                        fr.set_f64("NAV_ROLL_AHRS", 0.0);
                        fr.set_f64("NAV_PITCH_AHRS", 0.0);
                        fr.set_f64("GYRO_Z_LVL_IMU", s.yaw_rate_dps);
                    }
                    fr.set_f64("NAVIGATOR_VOLTAGE", s.battery_v);
                    fr.set_f64("NAVIGATOR_CURRENT", 3.5);
                    fr.set_f64("RC_CONNECTED", 1.0);
                    fr.set_f64("RC_CH6", if f.control { 1.0 } else { 2.0 });
                    fr.set_f64("FS_BROKER_TX_COUNT", tx as f64);
                    fr.set_f64("FS_BROKER_RX_COUNT", rx as f64);
                    let _ = self.sock.send_to(&fr.to_bytes(), p).await;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frontseat::blueboat::{BlueBoatConfig, BlueBoatDriver, STARTUP_FRAMES};
    use crate::frontseat::testkit::{step_world, Rig};
    use crate::frontseat::twin_util::KinematicVehicle;
    use backseat_protocols::msg::{FrontSeatState, Reading, Setpoint};

    fn thrust_l(line: &str) -> Option<f64> {
        Frame::decode(line.as_bytes())
            .ok()?
            .get_f64("DESIRED_THRUST_L")
    }

    /// An all-stop frame: ALL_STOP=1 and zero thrust.
    fn all_stop(line: &str) -> bool {
        Frame::decode(line.as_bytes()).is_ok_and(|f| {
            f.get_f64("ALL_STOP") == Some(1.0) && f.get_f64("DESIRED_THRUST_L") == Some(0.0)
        })
    }

    /// A twin on a stepped kinematic vehicle and a driver (`cfg` with the twin's
    /// address as its link) on the rig; the senders keep the twin and the stepper alive.
    async fn setup(cfg: BlueBoatConfig) -> (Rig, TwinControl, [watch::Sender<bool>; 2]) {
        let world = Arc::new(KinematicVehicle::new(
            42.358456,
            -71.087589,
            1_797_517_825.0,
        ));
        let control = TwinControl::default();
        let twin = BlueBoatTwin::bind(
            world.clone(),
            control.clone(),
            BlueBoatTwinConfig::default(),
        )
        .await
        .unwrap();
        let addr = twin.local_addr();
        let (stop, stop_rx) = watch::channel(false);
        tokio::spawn(twin.run(stop_rx));
        let stepper = step_world(world.clone());
        let driver = BlueBoatDriver::new(BlueBoatConfig {
            link: format!("udp:127.0.0.1:0>{addr}"),
            ..cfg
        })
        .unwrap();
        (Rig::start(&driver), control, [stop, stepper])
    }

    /// The daemon's end gone without a shutdown signal (the adapter ended first): the
    /// driver still ends with the all-stop frame it sends at shutdown.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_vanished_daemon_leaves_the_thrusters_stopped() {
        let (rig, control, _keep) = setup(BlueBoatConfig {
            // The setpoint must not go stale (a stale one is a stop too) during the test.
            command_timeout: 60.0,
            ..BlueBoatConfig::default()
        })
        .await;
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let mark = control.mark();
        rig.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.5, 0.4],
            rudders: Vec::new(),
        }));
        control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().any(|s| thrust_l(s) == Some(50.0))
            })
            .await
            .expect("thrust frames");
        let mark = control.mark();
        rig.abandon().await.unwrap();
        control
            .wait_for(mark, Duration::from_secs(5), |l| {
                l.last().is_some_and(|s| all_stop(s))
            })
            .await
            .expect("a last all-stop frame when the daemon's end is gone");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn frames_both_ways_rc_mixing_and_link_loss() {
        let (rig, control, _keep) = setup(BlueBoatConfig {
            frame_timeout: 0.3,
            ..BlueBoatConfig::default()
        })
        .await;
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let m = rig.mark();
        rig.wait(m, |r| matches!(r, Reading::Fix(_))).await;
        rig.wait(m, |r| matches!(r, Reading::Heading(_))).await;
        rig.wait(m, |r| matches!(r, Reading::Battery(_))).await;
        // The start-up id in the first frames only.
        let first = control.received();
        assert!(first[0].contains("BS_BROKER_STARTUP_ID=D:"), "{first:?}");

        // Thrust out; the vehicle moves.
        let mark = control.mark();
        rig.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.5, 0.4],
            rudders: Vec::new(),
        }));
        let lines = control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().any(|s| thrust_l(s) == Some(50.0))
            })
            .await
            .expect("thrust frames");
        let f = Frame::decode(
            lines
                .iter()
                .find(|s| thrust_l(s) == Some(50.0))
                .unwrap()
                .as_bytes(),
        )
        .unwrap();
        assert_eq!(f.get_f64("DESIRED_THRUST_R"), Some(40.0));
        assert_eq!(f.get_f64("ALL_STOP"), Some(0.0));
        assert!(control
            .received()
            .iter()
            .skip(STARTUP_FRAMES as usize)
            .all(|s| !s.contains("STARTUP_ID")));

        // RC mixing: IN_CONTROL, and back.
        let m = rig.mark();
        control.set_control(false);
        let fs = rig.wait_state(m, FrontSeatState::InControl).await;
        assert!(fs.detail.contains("RC"), "{fs:?}");
        let m = rig.mark();
        control.set_control(true);
        rig.wait_state(m, FrontSeatState::AcceptingCommands).await;

        // Frames stop: NOT_CONNECTED; they come back: accepting, with the loss counted.
        let m = rig.mark();
        control.set_link(false);
        rig.wait_state(m, FrontSeatState::NotConnected).await;
        // Keep it down for two 1 s link reports (at least 1 s, ~10 frames sent unheard),
        // so that the loss is more than the couple of frames counted as in flight.
        for _ in 0..2 {
            let m = rig.mark();
            rig.wait(m, |r| matches!(r, Reading::Link(_))).await;
        }
        let m = rig.mark();
        control.set_link(true);
        rig.wait_state(m, FrontSeatState::AcceptingCommands).await;
        // The loss reaches us in the front seat's next frames, and is posted at the next
        // 1 s report: the first post after the reconnect may still carry the old 0 %.
        let m = rig.mark();
        rig.wait(m, |r| {
            matches!(r, Reading::Var { name, value: backseat_protocols::msg::VarValue::Double(v) }
                if name == "BLUEBOAT_TX_LOSS_PCT" && *v > 0.0)
        })
        .await;

        // A stop: ALL_STOP=1 and zero thrust.
        let mark = control.mark();
        rig.issue(Setpoint::Stop);
        control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().any(|s| all_stop(s))
            })
            .await
            .expect("an all-stop frame");
        rig.shutdown().await.unwrap();
    }
}
