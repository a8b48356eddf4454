//! The Iver's twin (platforms spec §1c, the Iver notes): a simulated OceanServer Iver
//! speaking Remote Helm on a pty (the driver opens its stable symlink like the real
//! serial port), driven by the simulated vehicle.
//!
//! * Each `$OSD` request is answered with `$OSI` (mode, position in decimal degrees,
//!   speed in knots, true heading, depth in feet) and the compass line; nothing is
//!   answered while `nav` is off.
//! * `$OMS` hands heading, depth and speed (knots) to the vehicle's own loops for the
//!   command's timeout (vehicle seconds); after it the vehicle stops, as the Iver drops a
//!   stale command. `$OMSTOP` stops the vehicle.
//! * Its [`TwinControl`]: `link` off unplugs the pty (the driver reads EOF or EIO; the
//!   symlink comes back, to a new pty, when the link does); `control` off puts the Iver
//!   in `revoked_mode` (P, parking, by default; commands are then ignored and the vehicle
//!   held), on puts it in N (normal, Remote Helm accepted); `acting` off ignores commands.
//!   Every line received is recorded.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::frontseat::iver::{parse_line, Compass, IverSentence, Osi};
use backseat_protocols::msg::CourseCommand;
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::watch;
use tokio::time::Instant;

use super::common::{FOOT_M, KNOT_MPS};
use super::control::TwinControl;
use crate::driver::shutdown_signalled;
use crate::pty::PtyPair;
use crate::twin::SimVehicle;

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct IverTwinConfig {
    /// `$OMS` depth is in metres (Remote Helm v5 and later), else feet.
    pub depth_in_metres: bool,
    /// Vehicle seconds per wall second (`backseat sim --warp`).
    pub time_scale: f64,
}

impl Default for IverTwinConfig {
    fn default() -> Self {
        IverTwinConfig {
            depth_in_metres: true,
            time_scale: 1.0,
        }
    }
}

/// The simulated Iver.
pub struct IverTwin {
    world: Arc<dyn SimVehicle>,
    control: TwinControl,
    cfg: IverTwinConfig,
    link: PathBuf,
}

impl std::fmt::Debug for IverTwin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IverTwin")
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

impl IverTwin {
    /// A twin whose pty the driver finds at `link` (a symlink, created now).
    pub fn open(
        world: Arc<dyn SimVehicle>,
        control: TwinControl,
        cfg: IverTwinConfig,
        link: PathBuf,
    ) -> std::io::Result<(IverTwin, PtyPair)> {
        let pair = PtyPair::open(Some(&link))?;
        Ok((
            IverTwin {
                world,
                control,
                cfg,
                link,
            },
            pair,
        ))
    }

    /// The path the driver opens (`serial:PATH:19200`).
    pub fn link(&self) -> &std::path::Path {
        &self.link
    }

    /// Serve `pair` (from [`IverTwin::open`]), and new ptys on the same link after each
    /// unplugging, until `shutdown`.
    pub async fn run(self, pair: PtyPair, mut shutdown: watch::Receiver<bool>) {
        let mut flags = self.control.subscribe();
        let mut pair = Some(pair);
        loop {
            if flags.borrow_and_update().link {
                let p = match pair.take() {
                    Some(p) => p,
                    None => match PtyPair::open(Some(&self.link)) {
                        Ok(p) => p,
                        Err(e) => {
                            tracing::warn!(link = %self.link.display(), error = %e, "iver twin: no pty");
                            return;
                        }
                    },
                };
                self.control.connected();
                if !self.serve(p, &mut shutdown).await {
                    return;
                }
                // Unplugged: the vehicle's own loops have no command.
                self.world.set_course(None);
            } else {
                pair = None;
                tokio::select! {
                    _ = shutdown_signalled(&mut shutdown) => return,
                    r = flags.changed() => if r.is_err() { return },
                }
            }
        }
    }

    /// Serve one pty until the link flag goes off (`true`) or shutdown (`false`).
    async fn serve(&self, pair: PtyPair, shutdown: &mut watch::Receiver<bool>) -> bool {
        let (mut master, _guard) = pair.into_parts();
        let mut flags = self.control.subscribe();
        let scale = self.cfg.time_scale.max(1e-6);
        let mut check = tokio::time::interval(Duration::from_millis(50));
        let mut deadline: Option<Instant> = None;
        let mut buf = vec![0u8; 1024];
        let mut pending: Vec<u8> = Vec::new();
        let mut out = Vec::with_capacity(512);
        loop {
            out.clear();
            tokio::select! {
                _ = shutdown_signalled(shutdown) => return false,
                r = flags.changed() => {
                    if r.is_err() {
                        return false;
                    }
                    let f = flags.borrow_and_update().clone();
                    if !f.link {
                        return true;
                    }
                    if !f.control {
                        self.world.set_course(None);
                        deadline = None;
                    }
                }
                _ = check.tick() => {
                    if deadline.is_some_and(|d| Instant::now() >= d) {
                        self.world.set_course(None);
                        deadline = None;
                    }
                }
                r = master.read(&mut buf) => {
                    let n = match r {
                        Ok(0) | Err(_) => {
                            // The master is broken: wait for a flag change or the end.
                            tokio::select! {
                                _ = shutdown_signalled(shutdown) => return false,
                                _ = flags.changed() => continue,
                            }
                        }
                        Ok(n) => n,
                    };
                    pending.extend_from_slice(&buf[..n]);
                    if pending.len() > 4096 {
                        pending.clear();
                    }
                    while let Some(i) = pending.iter().position(|&b| b == b'\n') {
                        let line: Vec<u8> = pending.drain(..=i).collect();
                        let line = line.trim_ascii();
                        if line.is_empty() {
                            continue;
                        }
                        self.control.record(String::from_utf8_lossy(line).into_owned());
                        let f = flags.borrow().clone();
                        let Ok(s) = parse_line(line, ChecksumPolicy::ValidateIfPresent, FieldCount::Lenient) else {
                            continue;
                        };
                        match s {
                            IverSentence::Osd(_) if f.nav => self.reply(&f, &mut out),
                            IverSentence::Oms(o) if f.acting && f.control => {
                                let depth_m = if self.cfg.depth_in_metres { o.depth } else { o.depth * FOOT_M };
                                self.world.set_course(Some(CourseCommand {
                                    heading_deg: o.heading_deg,
                                    speed_mps: o.speed_kn * KNOT_MPS,
                                    depth_m: Some(depth_m),
                                }));
                                deadline = Some(Instant::now() + Duration::from_secs_f64(f64::from(o.timeout_s) / scale));
                            }
                            IverSentence::OmStop(_) if f.acting => {
                                self.world.set_course(None);
                                deadline = None;
                            }
                            _ => {}
                        }
                    }
                }
            }
            if !out.is_empty() && master.write_all(&out).await.is_err() {
                return true;
            }
        }
    }

    fn reply(&self, f: &super::control::Flags, out: &mut Vec<u8>) {
        let s = self.world.state();
        let mode = if f.control { 'N' } else { f.revoked_mode };
        IverSentence::Osi(Box::new(Osi {
            fin_motor: "0000".into(),
            mode: Some(mode),
            next_wp: "1".into(),
            lat_deg: Some(s.lat_deg),
            lon_deg: Some(s.lon_deg),
            speed_kn: Some(s.sog_mps / KNOT_MPS),
            dist_to_next: Some(0.0),
            error: "N".into(),
            altimeter_ft: Some(0.0),
            park_time: Some(0.0),
            declination_deg: Some(0.0),
            mission: "backseat".into(),
            remaining: Some(0.0),
            heading_deg: Some(s.heading_deg.rem_euclid(360.0)),
            depth_ft: Some(s.depth_m / FOOT_M),
            srp_active: "0".into(),
        }))
        .encode(out);
        IverSentence::Compass(Compass {
            heading_deg: s.heading_deg.rem_euclid(360.0),
            pitch_deg: Some(0.0),
            roll_deg: Some(0.0),
            temp_c: Some(20.0),
            depth: Some(s.depth_m / FOOT_M),
        })
        .encode(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frontseat::iver::{IverConfig, IverDriver};
    use crate::frontseat::testkit::{step_world, Rig};
    use crate::frontseat::twin_util::KinematicVehicle;
    use backseat_protocols::msg::{FrontSeatState, Reading, Setpoint};

    fn setup() -> (
        Rig,
        TwinControl,
        Arc<KinematicVehicle>,
        Vec<watch::Sender<bool>>,
        PathBuf,
    ) {
        let dir = std::env::temp_dir().join(format!(
            "backseat-iver-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("iver");
        let world = Arc::new(KinematicVehicle::new(
            42.358456,
            -71.087589,
            1_797_517_825.0,
        ));
        let control = TwinControl::default();
        let (twin, pair) = IverTwin::open(
            world.clone(),
            control.clone(),
            IverTwinConfig::default(),
            link.clone(),
        )
        .unwrap();
        let (stop_tx, stop_rx) = watch::channel(false);
        tokio::spawn(twin.run(pair, stop_rx));
        let driver = IverDriver::new(IverConfig {
            link: format!("serial:{}:19200", link.display()),
            request_period: 0.05,
            reply_timeout: 0.3,
            command_period: 0.05,
            reconnect_initial: 0.05,
            reconnect_max: 0.2,
            ..IverConfig::default()
        })
        .unwrap();
        let rig = Rig::start(&driver);
        let stepper = step_world(world.clone());
        (rig, control, world, vec![stop_tx, stepper], dir)
    }

    fn oms_moving(l: &str) -> bool {
        l.starts_with("$OMS,")
            && l.split(',')
                .nth(4)
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|v| v > 0.0)
    }

    /// Issue course 090 at 1.5 m/s and wait (10 s at most, else panic with `what`) for
    /// a moving $OMS; the lines the twin received since.
    async fn course_east(rig: &Rig, control: &TwinControl, what: &str) -> Vec<String> {
        let mark = control.mark();
        rig.issue(Setpoint::Course(CourseCommand {
            heading_deg: 90.0,
            speed_mps: 1.5,
            depth_m: None,
        }));
        control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().any(|s| oms_moving(s))
            })
            .await
            .unwrap_or_else(|| panic!("{what}"))
    }

    /// The daemon's end gone without a shutdown signal (the adapter ended first): the
    /// driver still ends with the zero-speed $OMS it sends at shutdown.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_vanished_daemon_leaves_the_vehicle_stopped() {
        let (rig, control, _world, _keep, dir) = setup();
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        course_east(&rig, &control, "an $OMS").await;
        let mark = control.mark();
        rig.abandon().await.unwrap();
        control
            .wait_for(mark, Duration::from_secs(5), |l| {
                l.last()
                    .is_some_and(|s| s.starts_with("$OMS,") && !oms_moving(s))
            })
            .await
            .expect("a last stop $OMS when the daemon's end is gone");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn request_reply_mode_table_commands_and_replug() {
        let (rig, control, world, _keep, dir) = setup();
        rig.wait_state(0, FrontSeatState::AcceptingCommands).await;
        let m = rig.mark();
        rig.wait(m, |r| matches!(r, Reading::Fix(_))).await;
        rig.wait(m, |r| matches!(r, Reading::Heading(_))).await;
        assert!(control
            .received()
            .iter()
            .any(|l| l.starts_with("$OSD,G,C,S,P,,,,")));

        // A course goes out as $OMS in knots and the vehicle follows it.
        let lines = course_east(&rig, &control, "an $OMS").await;
        let oms = lines.iter().find(|s| oms_moving(s)).unwrap();
        let f: Vec<&str> = oms.split(['*', ',']).collect();
        assert_eq!(f[1].parse::<f64>().unwrap(), 90.0, "{oms}");
        let kn: f64 = f[4].parse().unwrap();
        assert!((kn - 1.5 / KNOT_MPS).abs() < 0.06, "{oms}");
        let w = world.clone();
        control
            .wait_for(control.mark(), Duration::from_secs(10), move |_| {
                w.state().speed_mps > 0.5
            })
            .await;

        // Parking (control revoked): IDLE, and not one $OMS until it is back.
        let m = rig.mark();
        control.set_control(false);
        let fs = rig.wait_state(m, FrontSeatState::Idle).await;
        assert!(fs.detail.contains("mode P"), "{fs:?}");
        let mark = control.mark();
        control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().filter(|s| s.starts_with("$OSD")).count() >= 10
            })
            .await
            .unwrap();
        assert!(!control
            .received_since(mark)
            .iter()
            .any(|s| s.starts_with("$OMS")));
        let m = rig.mark();
        control.set_control(true);
        rig.wait_state(m, FrontSeatState::AcceptingCommands).await;

        // Unplugged and plugged back: NOT_CONNECTED, then accepting again on a new pty.
        let m = rig.mark();
        control.set_link(false);
        rig.wait_state(m, FrontSeatState::NotConnected).await;
        let m = rig.mark();
        control.set_link(true);
        rig.wait_state(m, FrontSeatState::AcceptingCommands).await;
        assert_eq!(control.connections(), 2);

        // A stop after a motion: one zero-speed $OMS (the setpoint is re-issued: an old
        // one reads as a stop after `command_timeout`).
        course_east(&rig, &control, "an $OMS after the replug").await;
        let mark = control.mark();
        rig.issue(Setpoint::Stop);
        control
            .wait_for(mark, Duration::from_secs(10), |l| {
                l.iter().any(|s| s.starts_with("$OMS,") && !oms_moving(s))
            })
            .await
            .expect("a stop $OMS");
        rig.shutdown().await.unwrap();
        let _ = std::fs::remove_dir_all(dir);
    }
}
