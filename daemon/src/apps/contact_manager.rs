//! pContactMgrV20 on the bus: an adapter over the pure contact manager core
//! ([`backseat_helm::contacts::ContactManager`], spec §10). It subscribes to what the
//! core reads (nav, `NODE_REPORT`, `BCM_ALERT_REQUEST`, `BCM_REPORT_REQUEST`,
//! `IVPHELM_STATE`, the disable/enable variables), hands each write to the core with
//! its source, and at every tick posts the core's output. Reports that carry only
//! LAT/LON are placed with the mission's datum.

use std::time::Duration;

use backseat_helm::contacts::ContactManager;
use backseat_helm::logic::Value as HValue;

use super::{helm_value, post_many, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;
use crate::geodesy::Geodesy;

/// The contact manager app.
pub struct ContactMgrApp {
    io: AppIo,
    core: ContactManager,
}

impl ContactMgrApp {
    /// The app `name` for vehicle `ownship` from its `ProcessConfig` lines (file
    /// order). Returns the configuration warnings alongside.
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        ownship: &str,
        lines: &[(String, String)],
        geodesy: Option<Geodesy>,
    ) -> (Self, Vec<String>) {
        let (mut core, warnings) = ContactManager::new(ownship, lines);
        if let Some(g) = geodesy {
            core.set_geodesy(Box::new(move |lat, lon| g.latlon_to_local(lat, lon)));
        }
        let app = ContactMgrApp {
            io: AppIo::new(name, client, period, core.subscriptions()),
            core,
        };
        (app, warnings)
    }

    /// The core (for tests and reports).
    pub fn core(&self) -> &ContactManager {
        &self.core
    }
}

impl App for ContactMgrApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        for m in self.io.drain() {
            if let Some(v) = helm_value(&m.value) {
                self.core.on_mail(&m.name, &v, &m.source);
            }
        }
        let posts = self.core.iterate(now.as_secs_f64());
        for w in self.core.take_warnings() {
            tracing::debug!(app = self.io.name(), warning = %w, "contact manager");
        }
        let batch = posts.into_iter().map(|p| {
            let value = match p.value {
                HValue::Double(d) => Value::Double(d),
                HValue::Str(s) => Value::String(s),
            };
            Var::new(p.var, value, "", now)
        });
        post_many(&self.io.client, batch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::{Bus, BusConfig, ClientOptions};
    use crate::clock::Clock;
    use std::sync::Arc;

    #[test]
    fn alerts_on_the_bus() {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(100.0));
        let bus = Bus::new(
            clock,
            BusConfig {
                community: "abe".into(),
            },
        );
        let client = bus
            .connect("pContactMgrV20", ClientOptions::default())
            .unwrap();
        let lines = vec![(
            "alert".to_string(),
            "id=avd_,var=CONTACT_INFO,val=\"name=$[VNAME]#contact=$[VNAME]\",alert_range=50,cpa_range=60"
                .to_string(),
        )];
        let (mut app, w) = ContactMgrApp::new(
            "pContactMgrV20",
            client,
            Duration::from_millis(500),
            "abe",
            &lines,
            None,
        );
        assert!(w.is_empty(), "{w:?}");
        let peer = bus.connect("pShare", ClientOptions::default()).unwrap();
        let watch = bus.connect("watch", ClientOptions::default()).unwrap();
        watch.subscribe("CONTACT_INFO", Duration::ZERO);
        for (var, v) in [
            ("NAV_X", 0.0),
            ("NAV_Y", 0.0),
            ("NAV_HEADING", 0.0),
            ("NAV_SPEED", 1.0),
        ] {
            peer.publish(Var::new(var, Value::Double(v), "", mock.now()))
                .unwrap();
        }
        peer.publish(Var::new(
            "NODE_REPORT",
            Value::String("NAME=ben,X=0,Y=40,HDG=180,SPD=1,TIME=100,TYPE=kayak".into()),
            "",
            mock.now(),
        ))
        .unwrap();
        app.tick(mock.now());
        let mut got: Vec<Arc<Var>> = Vec::new();
        watch.try_recv_many(&mut got, usize::MAX);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].value, Value::String("name=ben#contact=ben".into()));
        assert_eq!(got[0].source, "pContactMgrV20");
        assert!(app.core().contacts().contains_key("ben"));
    }
}
