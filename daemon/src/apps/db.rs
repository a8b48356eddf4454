//! The MOOSDB's own periodic posts where no MOOS server runs (`backseat sim`).

use std::time::Duration;

use super::App;
use crate::bus::{Value, Var};
use crate::clock::Timestamp;

/// The MOOSDB's own periodic posts, as far as apps use them: `DB_TIME`, `DB_UPTIME`
/// and `DB_CLIENTS` (`a,b,c,`, e.g. for the helm's `hold_on_apps`), once per period.
/// The summaries (`DB_VARSUMMARY`, `DB_RWSUMMARY`, `DB_QOS`) are not posted.
pub struct DbApp {
    name: String,
    bus: crate::bus::Bus,
    period: Duration,
}

impl DbApp {
    /// The DB of `bus`, posting every `period`.
    pub fn new(bus: crate::bus::Bus, period: Duration) -> Self {
        DbApp {
            name: bus.db_name().to_string(),
            bus,
            period,
        }
    }
}

impl App for DbApp {
    fn name(&self) -> &str {
        &self.name
    }
    fn period(&self) -> Duration {
        self.period
    }
    fn tick(&mut self, now: Timestamp) {
        let clients: String = self
            .bus
            .client_names()
            .iter()
            .map(|n| format!("{n},"))
            .collect();
        let up = now.saturating_since(self.bus.start_time()).as_secs_f64();
        for (n, v) in [
            ("DB_TIME", Value::Double(now.as_secs_f64())),
            ("DB_UPTIME", Value::Double(up)),
            ("DB_CLIENTS", Value::String(clients)),
        ] {
            let _ = self.bus.publish(Var::new(n, v, self.name.clone(), now));
        }
    }
}
