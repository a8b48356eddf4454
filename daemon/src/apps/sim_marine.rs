//! uSimMarineV22 / uSimMarine on the bus (spec §11.2): the vehicle model fed
//! `DESIRED_*` mail, with its embedded PID when the block has gains, posting `NAV_*`
//! (and `<prefix>_GT` ground truth).

use std::time::Duration;

use super::{mail_value, post_many, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::control::{MarinePid, PidInput};
use crate::vehicle::{NavNames, VehicleModel};

/// The variables uSimMarineV22 reads.
pub const SIM_INPUTS: &[&str] = &[
    "DESIRED_THRUST",
    "DESIRED_RUDDER",
    "DESIRED_ELEVATOR",
    "DESIRED_THRUST_L",
    "DESIRED_THRUST_R",
    "DRIFT_X",
    "DRIFT_Y",
    "CURRENT_X",
    "CURRENT_Y",
    "DRIFT_VECTOR",
    "DRIFT_VECTOR_ADD",
    "DRIFT_VECTOR_MULT",
    "ROTATE_SPEED",
    "BUOYANCY_RATE",
    "WATER_DEPTH",
    "USM_TURN_RATE",
    "USM_SIM_PAUSED",
    "THRUST_MODE_REVERSE",
    "THRUST_MODE_DIFFERENTIAL",
    "USM_RESET",
    "USM_ENABLED",
    "OBSTACLE_HIT",
];

/// The vehicle simulator app.
pub struct SimApp {
    io: AppIo,
    model: VehicleModel,
    pid: Option<MarinePid>,
    /// The posted names of the model's prefix and of its ground truth (`<P>_GT`); the
    /// prefix is fixed when the model is built.
    names: NavNames,
    gt_names: NavNames,
}

impl SimApp {
    /// A simulator app over `model`; `pid` is the embedded controller when the sim's block
    /// has PID gains.
    pub fn new(
        name: &str,
        client: Client,
        model: VehicleModel,
        pid: Option<MarinePid>,
        period: Duration,
    ) -> Self {
        let pid_inputs = pid.iter().flat_map(|p| p.subscriptions());
        let vars = SIM_INPUTS.iter().copied().chain(pid_inputs);
        let prefix = model.prefix();
        SimApp {
            io: AppIo::new(name, client, period, vars),
            names: NavNames::new(prefix),
            gt_names: NavNames::new(&format!("{prefix}_GT")),
            model,
            pid,
        }
    }

    /// The model.
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }
}

impl App for SimApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        for m in self.io.drain() {
            let Some(v) = mail_value(&m.value) else {
                continue;
            };
            if let Some(pid) = self.pid.as_mut() {
                if let Some(input) = PidInput::from_var(&m.name, v) {
                    if !m.name.starts_with("NAV_") {
                        pid.on_mail(t, m.time.as_secs_f64(), input);
                        continue;
                    }
                }
            }
            self.model.handle_mail(t, &m.name, v);
        }
        if let Some(pid) = self.pid.as_mut() {
            self.model.feed_pid(pid, t);
            let out = pid.iterate(t);
            if let Some(a) = out.actuators {
                self.model.set_thrust(a.thrust);
                self.model.set_rudder(a.rudder, t);
                if let Some(e) = a.elevator {
                    self.model.set_elevator(e);
                }
            }
        }
        let Some(nav) = self.model.iterate(t) else {
            return;
        };
        let extras = self.model.posts_depth_extras();
        let mut batch: Vec<Var> = Vec::with_capacity(20);
        for (name, v) in nav.variables(&self.names, extras) {
            batch.push(Var::new(name, Value::Double(v), "", now));
        }
        if extras {
            batch.push(Var::new(
                "SIMULATION_MODE",
                Value::String("TRUE".into()),
                "",
                now,
            ));
        }
        if let Some(gt) = self.model.nav_gt() {
            for (name, v) in gt.variables(&self.gt_names, false) {
                batch.push(Var::new(name, Value::Double(v), "", now));
            }
        }
        post_many(&self.io.client, batch);
    }
}
