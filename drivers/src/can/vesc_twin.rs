//! The VESC twin (STYLE §2.5, platforms spec §2.2): simulated VESCs on a CAN link that
//! take the commands addressed to their ids (or to all, id 255) like the firmware,
//! feed the thrust to the simulated vehicle, release the motor when commands stop for
//! `command_timeout` (the firmware's app timeout), and broadcast STATUS, STATUS_4 and
//! STATUS_5 from the thrust and the vehicle's battery.

use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::msg::ThrustCommand;
use backseat_protocols::vesc_can::{self, Status1, Status4, Status5, StatusFrame, VescFrame};
use tokio::sync::watch;
use tokio::time::{Instant, MissedTickBehavior};

use super::vesc::VescCommand;
use super::CanLink;
use crate::driver::shutdown_signalled;
use crate::twin::SimVehicle;

/// The twin's settings.
#[derive(Debug, Clone)]
pub struct VescTwinConfig {
    /// The VESCs' ids, by thruster index.
    pub vesc_ids: Vec<u8>,
    /// How the commands carry the thrust (as the driver is configured).
    pub command: VescCommand,
    /// Between status broadcasts.
    pub status_period: Duration,
    /// A VESC with no command for this long releases its motor.
    pub command_timeout: Duration,
    /// ERPM at full thrust.
    pub max_erpm: f64,
}

impl VescTwinConfig {
    /// VESCs `ids`, commanded with `command`.
    pub fn new(ids: &[u8], command: VescCommand) -> VescTwinConfig {
        VescTwinConfig {
            vesc_ids: ids.to_vec(),
            command,
            status_period: Duration::from_millis(50),
            command_timeout: Duration::from_secs(1),
            max_erpm: 20_000.0,
        }
    }
}

/// Run the twin on `link` until `shutdown`.
pub async fn run(
    mut link: impl CanLink,
    cfg: VescTwinConfig,
    vehicle: Arc<dyn SimVehicle>,
    mut shutdown: watch::Receiver<bool>,
) {
    let n = cfg.vesc_ids.len();
    let mut thrust = vec![0.0; n];
    let mut last: Vec<Option<Instant>> = vec![None; n];
    let mut tick = tokio::time::interval(cfg.status_period);
    tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut out: Vec<CanFrame> = Vec::new();
    let push = |thrust: &[f64]| {
        vehicle.set_thrust(&ThrustCommand {
            thrusters: thrust.to_vec(),
            rudders: Vec::new(),
        })
    };
    loop {
        tokio::select! {
            _ = shutdown_signalled(&mut shutdown) => return,
            _ = tick.tick() => {
                let mut released = false;
                for i in 0..n {
                    if last[i].is_some_and(|t| t.elapsed() > cfg.command_timeout) {
                        last[i] = None;
                        thrust[i] = 0.0;
                        released = true;
                    }
                }
                if released {
                    push(&thrust);
                }
                let volts = vehicle.state().battery_v;
                for (i, &id) in cfg.vesc_ids.iter().enumerate() {
                    let t = thrust[i];
                    let s1 = Status1 {
                        erpm: (t * cfg.max_erpm).round() as i32,
                        current_x10: (250.0 * t.abs().powf(1.5) * t.signum()).round() as i16,
                        duty_x1000: (t * 1000.0).round() as i16,
                    };
                    let s4 = Status4 {
                        temp_fet_x10: (250.0 + 200.0 * t.abs()).round() as i16,
                        temp_motor_x10: (250.0 + 300.0 * t.abs()).round() as i16,
                        current_in_x10: (250.0 * t.abs().powf(1.5)).round() as i16,
                        pid_pos_x50: 0,
                    };
                    let s5 = Status5 {
                        tachometer: 0,
                        volts_in_x10: (volts * 10.0).round() as i16,
                    };
                    for s in [StatusFrame::Status1(s1), StatusFrame::Status4(s4), StatusFrame::Status5(s5)] {
                        out.push(s.to_frame(id));
                    }
                }
            }
            f = link.receive() => match f {
                Ok(f) => {
                    if let Ok(VescFrame::Command { target, command }) = vesc_can::decode(&f) {
                        let mut changed = false;
                        for (i, &id) in cfg.vesc_ids.iter().enumerate() {
                            if target != id && target != vesc_can::BROADCAST {
                                continue;
                            }
                            if let Some(v) = cfg.command.thrust_of(&command) {
                                thrust[i] = v;
                                last[i] = Some(Instant::now());
                                changed = true;
                            }
                        }
                        if changed {
                            push(&thrust);
                        }
                    }
                }
                Err(_) => {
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
    use crate::can::bus::CanBus;
    use crate::can::vesc::{RawVescConfig, Vesc};
    use crate::driver::{
        readings_channel, readings_for, setpoint_channel, Driver, DriverId, DriverIo,
    };
    use crate::twin::VehicleState;
    use backseat_protocols::msg::{CourseCommand, FrontSeatState, Reading, Setpoint};
    use std::sync::Mutex;
    use tokio::sync::mpsc;

    #[derive(Default)]
    struct Vehicle(Mutex<Vec<f64>>);

    impl SimVehicle for Vehicle {
        fn state(&self) -> VehicleState {
            VehicleState {
                battery_v: 24.0,
                ..VehicleState::default()
            }
        }
        fn set_thrust(&self, cmd: &ThrustCommand) {
            *self.0.lock().unwrap() = cmd.thrusters.clone();
        }
        fn set_course(&self, _: Option<CourseCommand>) {}
    }

    /// A driver and two twin VESCs (ids 10 and 11) on an in-process bus.
    struct Setup {
        vehicle: Arc<Vehicle>,
        stop_tx: watch::Sender<bool>,
        twin_stop_tx: watch::Sender<bool>,
        twin: tokio::task::JoinHandle<()>,
        rx: mpsc::Receiver<crate::driver::Tagged>,
        sp_tx: crate::driver::SetpointTx,
        _rq: mpsc::Sender<backseat_protocols::msg::Request>,
        task: tokio::task::JoinHandle<Result<(), crate::driver::DriverError>>,
    }

    fn setup(bus_name: &str, extra_toml: &str, twin_timeout: Duration) -> Setup {
        let bus = CanBus::named(bus_name);
        let vehicle = Arc::new(Vehicle::default());
        let (stop_tx, stop_rx) = watch::channel(false);
        let (twin_stop_tx, twin_stop_rx) = watch::channel(false);
        let raw: RawVescConfig = toml::from_str(&format!(
            "link = \"bus:{bus_name}\"\nvesc_ids = [10, 11]\ncommand = \"current\"\nmax_current = 20.0\n{extra_toml}"
        ))
        .unwrap();
        let cfg = raw.validate().unwrap();
        let twin = tokio::spawn(run(
            bus.node(),
            VescTwinConfig {
                command_timeout: twin_timeout,
                ..VescTwinConfig::new(&[10, 11], cfg.command)
            },
            vehicle.clone(),
            twin_stop_rx,
        ));
        let (tx, rx) = readings_channel(1024);
        let (sp_tx, sp_rx) = setpoint_channel();
        let (_rq, rq_rx) = mpsc::channel(1);
        let task = tokio::spawn(Vesc::new(cfg).start(DriverIo {
            name: "vescs".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        }));
        Setup {
            vehicle,
            stop_tx,
            twin_stop_tx,
            twin,
            rx,
            sp_tx,
            _rq,
            task,
        }
    }

    fn thrust(a: f64, b: f64) -> Setpoint {
        Setpoint::Thrust(ThrustCommand {
            thrusters: vec![a, b],
            rudders: vec![],
        })
    }

    #[tokio::test]
    async fn the_driver_drives_twin_vescs() {
        let Setup {
            vehicle,
            stop_tx,
            twin_stop_tx,
            twin,
            mut rx,
            sp_tx,
            _rq,
            task,
        } = setup("vesc-twin-test", "", Duration::from_secs(1));
        sp_tx.issue(thrust(0.5, 1.0));
        let mut accepting = false;
        let mut seen = false;
        tokio::time::timeout(Duration::from_secs(10), async {
            while !(accepting && seen) {
                match rx.recv().await.unwrap().reading {
                    Reading::FrontSeat(f) => {
                        accepting = f.state == FrontSeatState::AcceptingCommands
                    }
                    Reading::Thruster(t)
                        if t.index == 1 && t.rpm == Some(20000.0) && t.voltage_v.is_some() =>
                    {
                        assert_eq!(t.voltage_v, Some(24.0));
                        assert!(t.temp_c.is_some(), "{t:?}");
                        seen = true;
                    }
                    _ => {}
                }
            }
        })
        .await
        .expect("VESC readings");
        let v = vehicle.0.lock().unwrap().clone();
        assert!(
            (v[0] - 0.5).abs() < 1e-3 && (v[1] - 1.0).abs() < 1e-3,
            "{v:?}"
        );
        stop_tx.send(true).unwrap();
        task.await.unwrap().unwrap();
        tokio::time::timeout(Duration::from_secs(5), async {
            while !(vehicle.0.lock().unwrap().clone() == [0.0, 0.0]) {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
        .await
        .expect("the last stop reaches the twin");
        twin_stop_tx.send(true).unwrap();
        twin.await.unwrap();
        assert_eq!(*vehicle.0.lock().unwrap(), [0.0, 0.0]);
    }

    /// The daemon's end gone without a shutdown signal (its readings receiver dropped, as
    /// when the platform adapter ends first): the driver still ends with a stop. The
    /// twins' own command timeout is made long so that only the driver can stop them.
    #[tokio::test]
    async fn a_vanished_daemon_leaves_the_motors_stopped() {
        let s = setup(
            "vesc-twin-vanish",
            "command_timeout = 60.0\n",
            Duration::from_secs(60),
        );
        s.sp_tx.issue(thrust(0.5, 1.0));
        let v = s.vehicle.clone();
        tokio::time::timeout(Duration::from_secs(10), async {
            while v.0.lock().unwrap().clone() != [0.5, 1.0] {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
        .await
        .expect("thrust reaches the twins");
        drop(s.rx);
        tokio::time::timeout(Duration::from_secs(5), s.task)
            .await
            .expect("the driver ends")
            .unwrap()
            .unwrap();
        tokio::time::timeout(Duration::from_secs(5), async {
            while v.0.lock().unwrap().clone() != [0.0, 0.0] {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
        .await
        .expect("the last stop reaches the twins");
        drop((s.sp_tx, s.stop_tx));
        s.twin_stop_tx.send(true).unwrap();
        s.twin.await.unwrap();
    }
}
