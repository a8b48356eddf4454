//! The DroneCAN ESC twin (STYLE §2.5, platforms spec §2.1): simulated ESC nodes on a CAN
//! link (the in-process bus in `backseat sim --platform can`, vcan0 in the VM) that take
//! `esc.RawCommand` and `actuator.ArrayCommand` like real ESCs and servos, feed the
//! commanded thrust to the simulated vehicle ([`SimVehicle::set_thrust`]), and answer
//! with `esc.Status` (from the thrust they were given and the vehicle's battery) and
//! their own `protocol.NodeStatus`.
//!
//! Each simulated ESC has its own node id and ESC index; one task plays all of them.
//! Like a real ESC, a twin that gets no RawCommand for `command_timeout` stops its
//! motor. [`EscTwinControl`] silences one ESC (it stops sending anything), for the
//! fault tests.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::types::{
    ArrayCommand, EscStatus, Health, Mode, NodeStatus, RawCommand,
};
use backseat_protocols::dronecan::{NodeId, Priority, Reassembler, Received, RxConfig};
use backseat_protocols::msg::ThrustCommand;
use tokio::sync::watch;
use tokio::time::{Instant, MissedTickBehavior};

use super::dronecan_esc::Encoder;
use super::CanLink;
use crate::driver::shutdown_signalled;
use crate::twin::SimVehicle;

/// One simulated ESC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TwinEsc {
    /// Its node id.
    pub node_id: u8,
    /// Its index in RawCommand.
    pub esc_index: u8,
}

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct EscTwinConfig {
    /// The ESCs, by thruster index.
    pub escs: Vec<TwinEsc>,
    /// Actuator ids of the rudders, by rudder index.
    pub actuator_ids: Vec<u8>,
    /// Between esc.Status broadcasts of each ESC.
    pub status_period: Duration,
    /// An ESC with no command for this long stops.
    pub command_timeout: Duration,
    /// RPM at full thrust.
    pub max_rpm: f64,
}

impl EscTwinConfig {
    /// ESCs at nodes 20, 21, ... with ESC indices `indices`, rudders at `actuator_ids`.
    pub fn new(indices: &[u8], actuator_ids: &[u8]) -> EscTwinConfig {
        EscTwinConfig {
            escs: indices
                .iter()
                .enumerate()
                .map(|(i, &e)| TwinEsc {
                    node_id: 20 + u8::try_from(i).unwrap_or(0).min(100),
                    esc_index: e,
                })
                .collect(),
            actuator_ids: actuator_ids.to_vec(),
            status_period: Duration::from_millis(50),
            command_timeout: Duration::from_millis(500),
            max_rpm: 3000.0,
        }
    }
}

/// Fault injection for a running twin.
#[derive(Debug, Clone, Default)]
pub struct EscTwinControl {
    silenced: Arc<Mutex<Vec<usize>>>,
}

impl EscTwinControl {
    /// Make ESC `i` (thruster index) stop (or resume) sending.
    pub fn silence(&self, i: usize, silent: bool) {
        let mut s = self.silenced.lock().unwrap_or_else(|e| e.into_inner());
        s.retain(|&x| x != i);
        if silent {
            s.push(i);
        }
    }

    fn is_silenced(&self, i: usize) -> bool {
        self.silenced
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .contains(&i)
    }
}

struct Esc {
    cfg: TwinEsc,
    enc: Encoder,
}

/// Run the twin on `link` until `shutdown`.
pub async fn run(
    mut link: impl CanLink,
    cfg: EscTwinConfig,
    vehicle: Arc<dyn SimVehicle>,
    control: EscTwinControl,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut escs: Vec<Esc> = cfg
        .escs
        .iter()
        .filter_map(|e| {
            Some(Esc {
                cfg: *e,
                enc: Encoder::new(NodeId::new(e.node_id)?, Priority::DEFAULT),
            })
        })
        .collect();
    let mut rx = Reassembler::new(RxConfig::default());
    rx.accept::<RawCommand>();
    rx.accept::<ArrayCommand>();
    let t0 = Instant::now();
    let mut thrust = vec![0.0; escs.len()];
    let mut rudders = vec![0.0; cfg.actuator_ids.len()];
    let mut last_cmd: Option<Instant> = None;
    let mut status = tokio::time::interval(cfg.status_period);
    status.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut node = tokio::time::interval(Duration::from_secs(1));
    node.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut out: Vec<CanFrame> = Vec::new();
    loop {
        tokio::select! {
            _ = shutdown_signalled(&mut shutdown) => return,
            _ = status.tick() => {
                if last_cmd.is_some_and(|t| t.elapsed() > cfg.command_timeout) {
                    last_cmd = None;
                    thrust.iter_mut().for_each(|t| *t = 0.0);
                    vehicle.set_thrust(&ThrustCommand {
                        thrusters: thrust.clone(),
                        rudders: rudders.clone(),
                    });
                }
                let battery = vehicle.state().battery_v;
                for (i, e) in escs.iter_mut().enumerate() {
                    if control.is_silenced(i) {
                        continue;
                    }
                    let t = thrust[i];
                    let s = EscStatus {
                        error_count: 0,
                        voltage: battery as f32,
                        current: (25.0 * t.abs().powf(1.5)) as f32,
                        temperature: (300.0 + 20.0 * t.abs()) as f32,
                        rpm: (t * cfg.max_rpm).round() as i32,
                        power_rating_pct: (t.abs() * 100.0).round().min(127.0) as u8,
                        esc_index: e.cfg.esc_index,
                    };
                    e.enc.encode(&s, &mut out);
                }
            }
            _ = node.tick() => {
                let up = u32::try_from(t0.elapsed().as_secs()).unwrap_or(u32::MAX);
                for (i, e) in escs.iter_mut().enumerate() {
                    if control.is_silenced(i) {
                        continue;
                    }
                    e.enc.encode(&NodeStatus {
                        uptime_sec: up,
                        health: Health::Ok,
                        mode: Mode::Operational,
                        sub_mode: 0,
                        vendor_specific_status_code: 0,
                    }, &mut out);
                }
            }
            f = link.receive() => match f {
                Ok(f) => {
                    if let Received::Transfer(t) = rx.push(&f, t0.elapsed()) {
                        let mut changed = false;
                        if let Ok(c) = t.decode::<RawCommand>() {
                            for (i, e) in escs.iter().enumerate() {
                                if control.is_silenced(i) {
                                    continue;
                                }
                                let v = c.cmd.get(usize::from(e.cfg.esc_index)).copied().unwrap_or(0);
                                thrust[i] = f64::from(v) / f64::from(RawCommand::MAX);
                            }
                            last_cmd = Some(Instant::now());
                            changed = true;
                        } else if let Ok(a) = t.decode::<ArrayCommand>() {
                            for c in &a.commands {
                                if let Some(j) = cfg.actuator_ids.iter().position(|&id| id == c.actuator_id) {
                                    rudders[j] = f64::from(c.command_value).clamp(-1.0, 1.0);
                                    changed = true;
                                }
                            }
                        }
                        if changed {
                            vehicle.set_thrust(&ThrustCommand {
                                thrusters: thrust.clone(),
                                rudders: rudders.clone(),
                            });
                        }
                    }
                }
                Err(e) => {
                    tracing::debug!(error = %e, "ESC twin: link error");
                    tokio::select! {
                        _ = tokio::time::sleep(Duration::from_millis(100)) => {}
                        _ = shutdown_signalled(&mut shutdown) => return,
                    }
                }
            },
        }
        for f in out.drain(..) {
            if link.transmit(&f).await.is_err() {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backoff::BackoffConfig;
    use crate::can::bus::CanBus;
    use crate::can::dronecan_esc::{DroneCanConfig, DroneCanEsc};
    use crate::can::CanLinkConfig;
    use crate::driver::{
        readings_channel, readings_for, setpoint_channel, Driver, DriverId, DriverIo, Tagged,
    };
    use crate::twin::VehicleState;
    use backseat_protocols::msg::{
        CourseCommand, FrontSeatState, LinkState, Reading, Setpoint, VarValue,
    };
    use tokio::sync::mpsc;

    #[derive(Default)]
    struct Vehicle(Mutex<Vec<ThrustCommand>>);

    impl SimVehicle for Vehicle {
        fn state(&self) -> VehicleState {
            VehicleState {
                battery_v: 15.5,
                ..VehicleState::default()
            }
        }
        fn set_thrust(&self, cmd: &ThrustCommand) {
            self.0.lock().unwrap().push(cmd.clone());
        }
        fn set_course(&self, _: Option<CourseCommand>) {}
    }

    impl Vehicle {
        fn last(&self) -> Option<ThrustCommand> {
            self.0.lock().unwrap().last().cloned()
        }
    }

    async fn until(rx: &mut mpsc::Receiver<Tagged>, what: impl Fn(&Reading) -> bool) -> Reading {
        let wait = async {
            loop {
                let t = rx.recv().await.expect("driver alive");
                if what(&t.reading) {
                    return t.reading;
                }
            }
        };
        tokio::time::timeout(Duration::from_secs(10), wait)
            .await
            .expect("reading in time")
    }

    /// The driver against two twin ESCs and a twin servo on an in-process bus: thrust
    /// goes out and reaches the vehicle, esc.Status comes back as thruster readings, a
    /// silent ESC stops the vehicle, a bus that goes down and up is reconnected.
    #[tokio::test]
    async fn the_driver_drives_twin_escs_and_notices_faults() {
        let bus = CanBus::named("dronecan-twin-test");
        let vehicle = Arc::new(Vehicle::default());
        let control = EscTwinControl::default();
        let (stop_tx, stop_rx) = watch::channel(false);
        let (twin_stop_tx, twin_stop_rx) = watch::channel(false);
        let twin = tokio::spawn(run(
            bus.node(),
            EscTwinConfig::new(&[0, 1], &[3]),
            vehicle.clone(),
            control.clone(),
            twin_stop_rx,
        ));
        let mut cfg = DroneCanConfig::new(CanLinkConfig::Bus(bus.name().into()));
        cfg.actuator_ids = vec![3];
        cfg.timeout = Duration::from_millis(300);
        cfg.backoff = BackoffConfig {
            initial: Duration::from_millis(20),
            max: Duration::from_millis(100),
            stable_after: Duration::from_secs(10),
        };
        let driver = DroneCanEsc::new(cfg);
        let (tx, mut rx) = readings_channel(1024);
        let (sp_tx, sp_rx) = setpoint_channel();
        let (_rq_tx, rq_rx) = mpsc::channel(1);
        let task = driver.start(DriverIo {
            name: "escs".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        });
        let task = tokio::spawn(task);
        // Both ESCs report: the vehicle side accepts commands.
        until(
            &mut rx,
            |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
        )
        .await;
        sp_tx.issue(Setpoint::Thrust(ThrustCommand {
            thrusters: vec![0.5, -0.25],
            rudders: vec![0.4],
        }));
        let r = until(
            &mut rx,
            |r| matches!(r, Reading::Thruster(t) if t.index == 1 && t.rpm == Some(-750.0)),
        )
        .await;
        let Reading::Thruster(t) = r else {
            unreachable!()
        };
        assert_eq!(t.voltage_v, Some(15.5));
        let last = vehicle.last().unwrap();
        assert!((last.thrusters[0] - 0.5).abs() < 1e-3, "{last:?}");
        assert!((last.thrusters[1] + 0.25).abs() < 1e-3, "{last:?}");
        assert!((last.rudders[0] - 0.4).abs() < 1e-3, "{last:?}");
        // ESC 1 goes silent: a fault, and the vehicle side stops accepting.
        control.silence(1, true);
        let r = until(&mut rx, |r| matches!(r, Reading::Var { .. })).await;
        assert!(
            matches!(&r, Reading::Var { name, value: VarValue::Text(t) }
                if name == "ESCS_FAULT" && t.starts_with("esc 1 (thruster 1) silent")),
            "{r:?}"
        );
        until(
            &mut rx,
            |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::NotConnected),
        )
        .await;
        control.silence(1, false);
        until(
            &mut rx,
            |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
        )
        .await;
        // The bus goes down: the link is lost, then reconnected once it is back.
        bus.set_down(true);
        until(
            &mut rx,
            |r| matches!(r, Reading::Link(h) if h.state == LinkState::Down),
        )
        .await;
        bus.set_down(false);
        let r = until(
            &mut rx,
            |r| matches!(r, Reading::Link(h) if h.state == LinkState::Up),
        )
        .await;
        assert!(matches!(r, Reading::Link(h) if h.reconnects >= 1));
        until(
            &mut rx,
            |r| matches!(r, Reading::FrontSeat(f) if f.state == FrontSeatState::AcceptingCommands),
        )
        .await;
        // A stop is zero thrust at the ESCs.
        sp_tx.issue(Setpoint::Stop);
        until(
            &mut rx,
            |r| matches!(r, Reading::Thruster(t) if t.index == 0 && t.rpm == Some(0.0)),
        )
        .await;
        stop_tx.send(true).unwrap();
        task.await.unwrap().unwrap();
        tokio::time::timeout(Duration::from_secs(5), async {
            while !(vehicle.last().is_some_and(|l| l.thrusters == [0.0, 0.0])) {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
        .await
        .expect("the last stop reaches the twin");
        twin_stop_tx.send(true).unwrap();
        twin.await.unwrap();
        let last = vehicle.last().unwrap();
        assert_eq!(last.thrusters, [0.0, 0.0]);
    }
}
