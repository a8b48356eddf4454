//! pMarinePIDV22 / pMarinePID on the bus (spec §11.1): `DESIRED_HEADING/SPEED/DEPTH`
//! and `NAV_*` in, `DESIRED_RUDDER/THRUST/ELEVATOR` out.

use std::time::Duration;

use super::{mail_value, post_many, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::control::{MarinePid, PidInput, PostValue};

/// The marine PID app.
pub struct PidApp {
    io: AppIo,
    pid: MarinePid,
}

impl PidApp {
    /// A PID app over `pid`.
    pub fn new(name: &str, client: Client, pid: MarinePid, period: Duration) -> Self {
        PidApp {
            io: AppIo::new(name, client, period, pid.subscriptions()),
            pid,
        }
    }
}

impl App for PidApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let t = now.as_secs_f64();
        for m in self.io.drain() {
            if let Some(input) = mail_value(&m.value).and_then(|v| PidInput::from_var(&m.name, v)) {
                self.pid.on_mail(t, m.time.as_secs_f64(), input);
            }
        }
        let out = self.pid.iterate(t);
        let batch = out.posts.into_iter().map(|p| {
            let value = match p.value {
                PostValue::Num(d) => Value::Double(d),
                PostValue::Str(s) => Value::String(s),
            };
            Var::new(p.name, value, "", now)
        });
        post_many(&self.io.client, batch);
    }
}
