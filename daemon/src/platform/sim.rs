//! The simulated vehicle as a platform (platform `sim`, and every `backseat sim
//! --platform NAME`): the mission's uSimMarineV22 model (spec §11.2) behind the
//! [`SimVehicle`] interface that twins use, ticked on the daemon's clock, and
//! [`SimDriver`], the in-process driver that reads its state like a perfect sensor and
//! commands it like a thruster driver.
//!
//! * [`SimWorld`] holds the model. Its physics task ([`run_physics`]) advances it every
//!   `tick` of the clock (warped time in `run`, simulated time in `sim`).
//! * Thrust commands set the model's actuators directly: one thruster with a rudder is
//!   `DESIRED_THRUST`/`DESIRED_RUDDER`; two thrusters are the model's differential mode
//!   (`DESIRED_THRUST_L/R`). A course command (an autopilot or front-seat twin) is held by
//!   a marine PID inside the world, as the vehicle's own loops would.
//! * [`SimDriver`] reports the state at `nav_hz` (or only takes commands, when another
//!   driver's twin provides the navigation, e.g. `--platform nmea`) and reports its front
//!   seat as always accepting commands.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use backseat_drivers::driver::{shutdown_signalled, DriverIo, DriverTask};
use backseat_drivers::twin::{SimVehicle, VehicleState};
use backseat_drivers::{Accepts, Driver};
use backseat_protocols::msg::{
    CourseCommand, CourseSpeed, Depth, FixQuality, FrontSeatState, FrontSeatStatus, Heading,
    HeadingSource, LinkHealth, LinkState, NavFix, Reading, Setpoint, ThrustCommand,
};

use crate::clock::Clock;
use crate::control::{MarinePid, MarinePidConfig, PidInput};
use crate::geodesy::Geodesy;
use crate::vehicle::{SimConfig, VehicleModel};

struct World {
    model: VehicleModel,
    geodesy: Option<Geodesy>,
    pid: Option<MarinePid>,
    course: Option<CourseCommand>,
    max_rudder: f64,
    state: VehicleState,
    battery_v: f64,
}

/// The simulated vehicle, shared by its physics task, its driver and any twins.
pub struct SimWorld {
    inner: Mutex<World>,
}

impl std::fmt::Debug for SimWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimWorld").finish_non_exhaustive()
    }
}

/// A simple kayak-like PID for worlds whose mission has no controller to lend (course
/// commands from autopilot and front-seat twins).
fn default_pid() -> Option<MarinePid> {
    let pairs: Vec<(String, String)> = [
        ("speed_factor", "20"),
        ("yaw_pid_kp", "1.2"),
        ("yaw_pid_kd", "0.0"),
        ("yaw_pid_ki", "0.3"),
        ("yaw_pid_integral_limit", "0.07"),
        ("speed_pid_kp", "1.0"),
        ("speed_pid_kd", "0.0"),
        ("speed_pid_ki", "0.0"),
        ("speed_pid_integral_limit", "0.07"),
        ("maxrudder", "100"),
        ("maxthrust", "100"),
        ("depth_control", "false"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    MarinePidConfig::from_pairs(&pairs).ok().map(MarinePid::new)
}

impl SimWorld {
    /// A world at `now` (seconds on the daemon's clock) from the simulator's config, the
    /// mission's datum, and the controller used for course commands (the mission's PID,
    /// else a default one).
    pub fn new(
        cfg: &SimConfig,
        geodesy: Option<Geodesy>,
        pid: Option<MarinePidConfig>,
        max_rudder: f64,
        now: f64,
    ) -> Arc<SimWorld> {
        let model = VehicleModel::new(cfg, geodesy, now);
        let pid = pid.map(MarinePid::new).or_else(default_pid);
        let w = SimWorld {
            inner: Mutex::new(World {
                model,
                geodesy,
                pid,
                course: None,
                max_rudder: if max_rudder > 0.0 { max_rudder } else { 100.0 },
                state: VehicleState::default(),
                battery_v: 16.0,
            }),
        };
        {
            let mut g = w.lock();
            let s = snapshot(&g, now);
            g.state = s;
        }
        Arc::new(w)
    }

    fn lock(&self) -> MutexGuard<'_, World> {
        // The world is updated in short sections that leave it consistent.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Advance the model to `now` (seconds).
    pub fn step(&self, now: f64) {
        let mut g = self.lock();
        let w = &mut *g;
        if let (Some(c), Some(pid)) = (w.course, w.pid.as_mut()) {
            // The vehicle's own loops are always engaged while it holds a course.
            pid.on_mail(now, now, PidInput::ManualOverride("false".into()));
            w.model.feed_pid(pid, now);
            pid.on_mail(now, now, PidInput::DesiredHeading(c.heading_deg));
            pid.on_mail(now, now, PidInput::DesiredSpeed(c.speed_mps));
            let out = pid.iterate(now);
            if let Some(a) = out.actuators {
                w.model.set_differential(false);
                w.model.set_thrust(a.thrust);
                w.model.set_rudder(a.rudder, now);
            }
        }
        let _ = w.model.iterate(now);
        let s = snapshot(w, now);
        w.state = s;
    }
}

fn snapshot(w: &World, now: f64) -> VehicleState {
    let r = w.model.state();
    let (lat, lon) = match (r.lat, r.lon, &w.geodesy) {
        (Some(a), Some(b), _) => (a, b),
        (_, _, Some(g)) => g.local_to_latlon(r.x, r.y),
        _ => (0.0, 0.0),
    };
    let prev = w.state;
    let dt = now - prev.time_s;
    let yaw_rate = if dt > 0.0 && prev.time_s > 0.0 {
        let d = (r.heading - prev.heading_deg + 540.0).rem_euclid(360.0) - 180.0;
        d / dt
    } else {
        0.0
    };
    VehicleState {
        time_s: now,
        lat_deg: lat,
        lon_deg: lon,
        x_m: r.x,
        y_m: r.y,
        heading_deg: r.heading.rem_euclid(360.0),
        speed_mps: r.speed,
        cog_deg: r.heading_og.rem_euclid(360.0),
        sog_mps: r.speed_og,
        depth_m: r.depth,
        yaw_rate_dps: yaw_rate,
        battery_v: w.battery_v,
    }
}

impl SimVehicle for SimWorld {
    fn state(&self) -> VehicleState {
        self.lock().state
    }

    fn set_thrust(&self, cmd: &ThrustCommand) {
        let mut g = self.lock();
        let now = g.state.time_s;
        g.course = None;
        let fin = |v: f64| {
            if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        match cmd.thrusters.as_slice() {
            [l, r, ..] => {
                g.model.set_differential(true);
                g.model.set_thrust_left(fin(*l) * 100.0);
                g.model.set_thrust_right(fin(*r) * 100.0);
            }
            [t] => {
                g.model.set_differential(false);
                g.model.set_thrust(fin(*t) * 100.0);
                let rudder = cmd.rudders.first().copied().map(fin).unwrap_or(0.0) * g.max_rudder;
                g.model.set_rudder(rudder, now);
            }
            [] => {
                g.model.set_differential(false);
                g.model.set_thrust(0.0);
                g.model.set_rudder(0.0, now);
            }
        }
    }

    fn set_course(&self, cmd: Option<CourseCommand>) {
        let mut g = self.lock();
        let now = g.state.time_s;
        match cmd.filter(|c| c.heading_deg.is_finite() && c.speed_mps.is_finite()) {
            Some(c) => g.course = Some(c),
            None => {
                g.course = None;
                g.model.set_differential(false);
                g.model.set_thrust(0.0);
                g.model.set_rudder(0.0, now);
            }
        }
    }
}

/// Advance `world` every `tick` of `clock` until `shutdown`.
pub async fn run_physics(
    world: Arc<SimWorld>,
    clock: Clock,
    tick: Duration,
    mut shutdown: tokio::sync::watch::Receiver<bool>,
) {
    // The model advances by the clock's time; the wall wait is the tick over the warp.
    let warp = clock.warp().max(1e-6);
    let wall = Duration::from_secs_f64((tick.as_secs_f64() / warp).max(1e-4));
    let mut iv = tokio::time::interval(wall);
    iv.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = iv.tick() => world.step(clock.now().as_secs_f64()),
            r = shutdown.changed() => {
                if r.is_err() || *shutdown.borrow() {
                    break;
                }
            }
        }
    }
}

/// The in-process driver of the simulated vehicle.
#[derive(Debug, Clone)]
pub struct SimDriver {
    /// The world.
    pub world: Arc<SimWorld>,
    /// Report navigation this often (wall time over the clock's warp), or not at all.
    pub nav_hz: Option<f64>,
    /// The clock's warp (nav at `nav_hz` of the clock's time).
    pub warp: f64,
    /// Which setpoints it takes.
    pub accepts: Accepts,
}

impl Driver for SimDriver {
    fn kind(&self) -> &'static str {
        "sim"
    }

    fn describe(&self) -> String {
        "in-process simulated vehicle".into()
    }

    fn accepts(&self) -> Accepts {
        self.accepts
    }

    fn start(&self, io: DriverIo) -> DriverTask {
        let me = self.clone();
        Box::pin(async move { me.run(io).await })
    }
}

impl SimDriver {
    async fn run(self, mut io: DriverIo) -> Result<(), backseat_drivers::DriverError> {
        let mut health = LinkHealth::new(LinkState::Up);
        io.readings.send(Reading::Link(health.clone())).await?;
        io.readings
            .send(Reading::FrontSeat(FrontSeatStatus {
                state: FrontSeatState::AcceptingCommands,
                ignoring_commands: false,
                detail: "simulated vehicle".into(),
            }))
            .await?;
        let warp = self.warp.max(1e-6);
        let nav_period = self
            .nav_hz
            .filter(|h| *h > 0.0)
            .map(|h| Duration::from_secs_f64((1.0 / h / warp).max(1e-4)));
        let mut nav = tokio::time::interval(nav_period.unwrap_or(Duration::from_secs(3600)));
        nav.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        // Commands older than this are a stop (the daemon re-issues at its control rate).
        let timeout = Duration::from_secs(2);
        loop {
            tokio::select! {
                _ = shutdown_signalled(&mut io.shutdown) => {
                    self.apply(&Setpoint::Stop);
                    return Ok(());
                }
                r = io.setpoint.changed() => {
                    r?;
                    self.apply(&io.setpoint.current(timeout));
                }
                _ = nav.tick() => {
                    // Keep the actuators honest even when no new setpoint arrives.
                    self.apply(&io.setpoint.current(timeout));
                    if nav_period.is_some() {
                        let s = self.world.state();
                        health.rx_ok += 1;
                        for r in readings(&s) {
                            io.readings.send(r).await?;
                        }
                        if health.rx_ok % 10 == 0 {
                            io.readings.send(Reading::Link(health.clone())).await?;
                        }
                    }
                }
                Some(_) = io.requests.recv() => {}
            }
        }
    }

    fn apply(&self, s: &Setpoint) {
        match (self.accepts, s) {
            (Accepts::Thrust, Setpoint::Thrust(t)) => self.world.set_thrust(t),
            (Accepts::Course, Setpoint::Course(c)) => self.world.set_course(Some(*c)),
            (Accepts::Nothing, _) => {}
            _ => self.world.set_thrust(&ThrustCommand::default()),
        }
    }
}

/// A perfect sensor's readings of `s`.
pub fn readings(s: &VehicleState) -> [Reading; 4] {
    [
        Reading::Fix(NavFix {
            lat_deg: s.lat_deg,
            lon_deg: s.lon_deg,
            alt_m: None,
            quality: FixQuality::Simulation,
            sats: Some(12),
            hdop: Some(0.8),
            utc_secs_of_day: None,
        }),
        Reading::Heading(Heading {
            heading_deg: s.heading_deg,
            source: HeadingSource::Sim,
        }),
        Reading::CourseSpeed(CourseSpeed {
            cog_deg: Some(s.cog_deg),
            sog_mps: s.speed_mps,
        }),
        Reading::Depth(Depth { depth_m: s.depth_m }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> Arc<SimWorld> {
        let pairs: Vec<(String, String)> = [("start_pos", "x=0,y=0,heading=0,speed=0")]
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let cfg = SimConfig::from_pairs(&pairs).unwrap();
        let g = Geodesy::new(43.825300, -70.330400).ok();
        SimWorld::new(&cfg, g, None, 100.0, 1000.0)
    }

    #[test]
    fn thrust_moves_the_vehicle_and_a_stop_stops_it() {
        let w = world();
        w.set_thrust(&ThrustCommand {
            thrusters: vec![0.6],
            rudders: vec![0.0],
        });
        for i in 1..=200 {
            w.step(1000.0 + f64::from(i) * 0.1);
        }
        let s = w.state();
        assert!(s.y_m > 5.0, "moved north: {s:?}");
        assert!(s.speed_mps > 0.5, "{s:?}");
        assert!((s.lat_deg - 43.8253).abs() < 0.01, "{s:?}");
        w.set_thrust(&ThrustCommand::default());
        for i in 201..=600 {
            w.step(1000.0 + f64::from(i) * 0.1);
        }
        assert!(w.state().speed_mps < 0.1, "{:?}", w.state());
    }

    #[test]
    fn a_course_command_turns_the_vehicle_with_its_own_loops() {
        let w = world();
        w.set_course(Some(CourseCommand {
            heading_deg: 90.0,
            speed_mps: 1.5,
            depth_m: None,
        }));
        for i in 1..=600 {
            w.step(1000.0 + f64::from(i) * 0.1);
        }
        let s = w.state();
        let err = ((s.heading_deg - 90.0 + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(err < 10.0, "{s:?}");
        assert!(s.x_m > 20.0, "{s:?}");
        // Differential thrust turns it too.
        w.set_thrust(&ThrustCommand {
            thrusters: vec![0.8, 0.2],
            rudders: vec![],
        });
        let h0 = w.state().heading_deg;
        for i in 601..=700 {
            w.step(1000.0 + f64::from(i) * 0.1);
        }
        assert_ne!(w.state().heading_deg, h0);
    }
}
