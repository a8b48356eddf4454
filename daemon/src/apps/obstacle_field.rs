//! The simulated obstacle field of `backseat sim` (a uFldObstacleSim subset, spec
//! §8.8.5) on a vehicle's bus: fixed convex polygons from an obstacle file, posted as
//! `GIVEN_OBSTACLE` (what a shoreside bridges to each vehicle), `KNOWN_OBSTACLE` and
//! `VIEW_POLYGON` by the pure [`backseat_helm::contacts::ObstacleField`]. One instance
//! runs on each vehicle's bus, which is what the shoreside's bridge would deliver.

use std::path::Path;
use std::time::Duration;

use backseat_helm::contacts::ObstacleField;

use super::obstacle_manager::bus_posts;
use super::{post_many, App, AppIo};
use crate::bus::Client;
use crate::clock::Timestamp;

/// The obstacle field app.
pub struct ObstacleFieldApp {
    io: AppIo,
    core: ObstacleField,
}

impl ObstacleFieldApp {
    /// The field of obstacle file `path`, configured by the uFldObstacleSim block's
    /// `lines` (may be empty). Returns the configuration warnings, or why the file is
    /// unusable.
    pub fn new(
        name: &str,
        client: Client,
        period: Duration,
        path: &Path,
        lines: &[(String, String)],
        seed: u64,
    ) -> Result<(Self, Vec<String>), String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut core =
            ObstacleField::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let warnings = core.configure(lines, seed);
        let app = ObstacleFieldApp {
            io: AppIo::new(name, client, period, ["OBM_CONNECT", "PMV_CONNECT"]),
            core,
        };
        Ok((app, warnings))
    }
}

impl App for ObstacleFieldApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let vars: Vec<String> = self.io.drain().iter().map(|m| m.name.clone()).collect();
        for v in vars {
            self.core.on_mail(&v);
        }
        let posts = self.core.tick(now.as_secs_f64());
        post_many(&self.io.client, bus_posts(posts, now));
    }
}
