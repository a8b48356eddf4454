//! pObstacleMgr on the bus: an adapter over the pure obstacle manager core
//! ([`backseat_helm::contacts::ObstacleManager`], spec §8.8.1). It posts `OBM_CONNECT`
//! at its first tick, hands its mail (nav, `GIVEN_OBSTACLE`, the tracked-feature
//! variable, `OBM_ALERT_REQUEST`, the disable/enable variables) to the core and posts
//! the core's output at every tick.

use std::time::Duration;

use backseat_helm::contacts::ObstacleManager;
use backseat_helm::logic::Value as HValue;

use super::{helm_value, post_many, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;

/// Converts the core's posts to bus writes at `now`.
pub(crate) fn bus_posts(
    posts: Vec<backseat_helm::engine::Post>,
    now: Timestamp,
) -> impl Iterator<Item = Var> {
    posts.into_iter().map(move |p| {
        let value = match p.value {
            HValue::Double(d) => Value::Double(d),
            HValue::Str(s) => Value::String(s),
        };
        Var::new(p.var, value, "", now)
    })
}

/// The obstacle manager app.
pub struct ObstacleMgrApp {
    io: AppIo,
    core: ObstacleManager,
    started: bool,
}

impl ObstacleMgrApp {
    /// The app from its `ProcessConfig` lines; returns the configuration warnings.
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        lines: &[(String, String)],
    ) -> (Self, Vec<String>) {
        let (core, warnings) = ObstacleManager::new(lines);
        let app = ObstacleMgrApp {
            io: AppIo::new(name, client, period, core.subscriptions()),
            core,
            started: false,
        };
        (app, warnings)
    }

    /// The core.
    pub fn core(&self) -> &ObstacleManager {
        &self.core
    }
}

impl App for ObstacleMgrApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        if !self.started {
            self.started = true;
            post_many(&self.io.client, bus_posts(self.core.startup(), now));
        }
        for m in self.io.drain() {
            if let Some(v) = helm_value(&m.value) {
                self.core.on_mail(&m.name, &v);
            }
        }
        let posts = self.core.iterate(now.as_secs_f64());
        for w in self.core.take_warnings() {
            tracing::debug!(app = self.io.name(), warning = %w, "obstacle manager");
        }
        post_many(&self.io.client, bus_posts(posts, now));
    }
}
