//! The applications that run on a vehicle's bus, in `backseat sim` and `backseat run`
//! alike: each is a thin adapter that turns bus mail into calls of a pure core and the
//! core's output into bus writes (spec §4.11–§4.12, §9.6, §11). The [`runner`] ticks
//! them at their `AppTick`, on simulated or on wall-clock time.
//!
//! * [`sim_marine`]: uSimMarineV22 / uSimMarine over the vehicle model (`NAV_*` out).
//! * [`pid`]: pMarinePIDV22 / pMarinePID (`DESIRED_RUDDER/THRUST`).
//! * [`node_reporter`]: pNodeReporter (`NODE_REPORT_LOCAL`).
//! * [`helm`]: pHelmIvP over any [`HelmCore`]; [`engine_helm`] is the helm engine as one.
//! * [`timer_script`]: a uTimerScript subset.
//! * [`logger`]: where the runner's logger writes (rotating `.alog` files for `run`).
//! * [`db`]: the MOOSDB's own periodic posts, where no MOOS server runs.
//! * [`contact_manager`]: pContactMgrV20 (contact alerts that spawn contact behaviours).
//! * [`obstacle_manager`]: pObstacleMgr (obstacle alerts that spawn obstacle behaviours).
//! * [`obstacle_field`]: a fixed simulated obstacle field (uFldObstacleSim subset).
//!
//! A tick reads all queued mail (MOOS `OnNewMail`), then iterates (MOOS `Iterate`).

pub mod contact_manager;
pub mod db;
pub mod engine_helm;
pub mod helm;
pub mod logger;
pub mod node_reporter;
pub mod obstacle_field;
pub mod obstacle_manager;
pub mod pid;
pub mod runner;
pub mod setup;
pub mod sim_marine;
pub mod timer_script;

use std::sync::Arc;
use std::time::Duration;

use backseat_helm::logic::{Value as HValue, VarLookup};

use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::control::MailValue;

pub use helm::{helm_value, HelmApp, HelmCore, HelmFactory, HelmPost, HelmSetup, ScriptedHelm};

/// One application ticked by the runner.
pub trait App: Send {
    /// Process name (the source of its posts).
    fn name(&self) -> &str;
    /// Time between ticks (1 / AppTick).
    fn period(&self) -> Duration;
    /// Read mail and iterate at `now`.
    fn tick(&mut self, now: Timestamp);
}

/// The period of an `AppTick` (Hz); non-positive or absurd values fall back to 4 Hz, as
/// MOOS apps default to.
pub fn app_period(apptick: Option<f64>) -> Duration {
    let hz = apptick.filter(|h| h.is_finite() && *h > 0.0 && *h <= 1000.0);
    Duration::from_nanos((1e9 / hz.unwrap_or(4.0)).round() as u64)
}

pub(crate) fn mail_value(v: &Value) -> Option<MailValue<'_>> {
    match v {
        Value::Double(d) => Some(MailValue::Num(*d)),
        Value::String(s) => Some(MailValue::Str(s)),
        Value::Binary(_) => None,
    }
}

/// Publishes a batch as `client`, logging (not failing on) rejected writes.
pub(crate) fn post_many(client: &Client, batch: impl IntoIterator<Item = Var>) {
    for e in client.publish_many(batch) {
        tracing::debug!(app = client.name(), error = %e, "post rejected");
    }
}

pub(crate) fn post(client: &Client, name: &str, value: Value, aux: &str, now: Timestamp) {
    let mut v = Var::new(name, value, "", now);
    v.source_aux = aux.to_string();
    if let Err(e) = client.publish(v) {
        tracing::debug!(app = client.name(), error = %e, "post rejected");
    }
}

/// What every app on a bus client has: its process name, the client, its tick period
/// and the buffer its mail is drained into (kept from tick to tick).
pub struct AppIo {
    name: String,
    client: Client,
    period: Duration,
    mail: Vec<Arc<Var>>,
}

impl AppIo {
    /// `name` on `client`, ticking every `period`, subscribed to every write of `vars`.
    pub fn new<S: AsRef<str>>(
        name: &str,
        client: Client,
        period: Duration,
        vars: impl IntoIterator<Item = S>,
    ) -> Self {
        for v in vars {
            client.subscribe(v.as_ref(), Duration::ZERO);
        }
        AppIo {
            name: name.to_string(),
            client,
            period,
            mail: Vec::new(),
        }
    }

    /// The process name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The tick period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The bus client.
    pub fn client(&self) -> &Client {
        &self.client
    }

    /// Takes the mail queued since the last call, in arrival order.
    pub(crate) fn drain(&mut self) -> &[Arc<Var>] {
        self.mail.clear();
        self.client.try_recv_many(&mut self.mail, usize::MAX);
        &self.mail
    }
}

/// Bus values as a condition lookup (the numeric/string typing the helm uses).
#[derive(Debug, Default, Clone)]
pub struct VarTable(pub std::collections::BTreeMap<String, HValue>);

impl VarTable {
    /// Record a bus write.
    pub fn set(&mut self, name: &str, v: &Value) {
        let hv = match v {
            Value::Double(d) => HValue::Double(*d),
            Value::String(s) => HValue::Str(s.clone()),
            Value::Binary(_) => return,
        };
        self.0.insert(name.to_string(), hv);
    }
}

impl VarLookup for VarTable {
    fn lookup(&self, name: &str) -> Option<HValue> {
        self.0.get(name).cloned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn app_periods() {
        assert_eq!(helm_value(&Value::Binary(Default::default())), None);
        assert_eq!(app_period(Some(4.0)), Duration::from_millis(250));
        assert_eq!(app_period(Some(20.0)), Duration::from_millis(50));
        assert_eq!(app_period(None), Duration::from_millis(250));
        assert_eq!(app_period(Some(-1.0)), Duration::from_millis(250));
    }
}
