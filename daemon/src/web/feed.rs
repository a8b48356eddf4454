//! The live feed: one bus client per vehicle bus (`backseat_web`, every variable by the
//! wildcard `*`/`*`) drained by its own task into the shared [`Scene`], and the same
//! client posting the page's commands.
//!
//! Why this never slows the bus (issue 18): a browser is not a bus client. The bus
//! delivers into this client's bounded queue ([`Overflow::DropNewest`]: a full queue drops
//! and counts, the publisher never waits), and the draining task only updates the scene —
//! latest value per variable, per drawing, per vehicle — under a short lock. Each browser
//! is sent frames of the scene's changes by its own task ([`super::server`]), which waits
//! on its socket alone and is dropped when a frame takes longer than `send_timeout`; a
//! browser that reads slowly simply gets fewer, fuller frames.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::sync::watch;

use super::commands::{post_value, CommandError};
use super::scene::{Scene, Val};
use crate::bus::{Bus, BusError, Client, ClientOptions, Overflow, Value, Var};
use crate::geodesy::Geodesy;

/// The feed's bus client name (the source of the page's posts).
pub const CLIENT_NAME: &str = "backseat_web";

/// The feed client's queue bound, messages.
pub const QUEUE_CAPACITY: usize = 65_536;

/// The live side of the web map: the scene and one bus client per vehicle.
pub struct LiveHub {
    scene: Mutex<Scene>,
    buses: Vec<(String, Arc<Client>)>,
}

impl std::fmt::Debug for LiveHub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveHub")
            .field("vehicles", &self.vehicles())
            .finish_non_exhaustive()
    }
}

/// A bus value as the scene keeps it.
pub fn scene_value(v: &Value) -> Val {
    match v {
        Value::Double(d) => Val::Num(*d),
        Value::String(s) => Val::Str(s.clone()),
        Value::Binary(b) => Val::Str(format!("*binary* {} bytes", b.len())),
    }
}

impl LiveHub {
    /// Join every bus (`(vehicle name, bus)`) and start draining them until `stop` turns
    /// true. Fails if a bus already has a client of this name.
    pub fn start(
        buses: Vec<(String, Bus)>,
        datum: Option<Geodesy>,
        stop: watch::Receiver<bool>,
    ) -> Result<(Arc<LiveHub>, Vec<tokio::task::JoinHandle<()>>), BusError> {
        let mut clients = Vec::new();
        for (name, bus) in &buses {
            let c = bus.connect(
                CLIENT_NAME,
                ClientOptions {
                    queue_capacity: QUEUE_CAPACITY,
                    overflow: Overflow::DropNewest,
                    echo: true,
                },
            )?;
            c.subscribe_pattern("*", "*", Duration::ZERO);
            clients.push((name.clone(), Arc::new(c)));
        }
        let hub = Arc::new(LiveHub {
            scene: Mutex::new(Scene::new(datum)),
            buses: clients,
        });
        let mut tasks = Vec::new();
        for i in 0..hub.buses.len() {
            let hub = hub.clone();
            let mut stop = stop.clone();
            tasks.push(tokio::spawn(async move {
                let (veh, client) = &hub.buses[i];
                let mut mail: Vec<Arc<Var>> = Vec::with_capacity(1024);
                loop {
                    tokio::select! {
                        n = client.recv_many(&mut mail, 4096) => {
                            if n == 0 {
                                break;
                            }
                            let mut sc = hub.scene();
                            for v in mail.drain(..) {
                                sc.apply(veh, &v.name, scene_value(&v.value), &v.source, v.time.as_secs_f64());
                            }
                        }
                        _ = async { let _ = stop.wait_for(|s| *s).await; } => break,
                    }
                }
            }));
        }
        Ok((hub, tasks))
    }

    /// The scene (a short lock: take what you need and let go).
    pub fn scene(&self) -> MutexGuard<'_, Scene> {
        // Scene updates leave it consistent at every step; a panic elsewhere mid-update
        // leaves at worst one write half applied, so a poisoned lock is still usable.
        self.scene.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The vehicles, by bus.
    pub fn vehicles(&self) -> Vec<String> {
        self.buses.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Messages the bus dropped for the feed's clients (full queues).
    pub fn bus_drops(&self) -> u64 {
        self.buses.iter().map(|(_, c)| c.dropped()).sum()
    }

    /// Post `posts` to vehicle `target` (every vehicle when `None` or `all`); returns the
    /// vehicles written to.
    pub fn post(
        &self,
        target: Option<&str>,
        posts: &[(String, String)],
    ) -> Result<Vec<String>, CommandError> {
        let targets: Vec<&(String, Arc<Client>)> = match target {
            None | Some("all") | Some("") => self.buses.iter().collect(),
            Some(t) => {
                let v: Vec<_> = self.buses.iter().filter(|(n, _)| n == t).collect();
                if v.is_empty() {
                    return Err(CommandError::NoVehicle(t.to_string()));
                }
                v
            }
        };
        for (_, c) in &targets {
            for (k, v) in posts {
                c.publish(Var::new(k, post_value(v), "", c.bus().now()))
                    .map_err(|e| CommandError::Bus(e.to_string()))?;
            }
        }
        Ok(targets.iter().map(|(n, _)| n.clone()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::BusConfig;
    use crate::clock::{Clock, Timestamp};
    use crate::web::scene::Watch;

    #[tokio::test]
    async fn drains_buses_and_posts_commands() {
        let (clock, _m) = Clock::mock(Timestamp::from_secs_f64(100.0));
        let a = Bus::new(
            clock.clone(),
            BusConfig {
                community: "abe".into(),
            },
        );
        let b = Bus::new(
            clock,
            BusConfig {
                community: "ben".into(),
            },
        );
        let (stop_tx, stop) = watch::channel(false);
        let (hub, tasks) = LiveHub::start(
            vec![("abe".into(), a.clone()), ("ben".into(), b.clone())],
            None,
            stop,
        )
        .unwrap();
        let helm = a.connect("pHelmIvP", ClientOptions::default()).unwrap();
        let obs = b.connect("obs", ClientOptions::default()).unwrap();
        obs.subscribe("DEPLOY", Duration::ZERO);
        helm.publish_string("VIEW_POINT", "x=1,y=2,label=p")
            .unwrap();
        helm.publish_string("NODE_REPORT_LOCAL", "NAME=abe,X=3,Y=4,HDG=0")
            .unwrap();
        for _ in 0..100 {
            if hub.scene().nodes().count() == 1 && hub.scene().shapes().count() == 1 {
                break;
            }
            tokio::task::yield_now().await;
        }
        assert_eq!(hub.scene().nodes().next().map(|n| n.x), Some(3.0));
        assert!(hub.scene().frame(0, &Watch::default()).shape_count() == 1);
        let to = hub
            .post(
                None,
                &[("DEPLOY".into(), "true".into()), ("SPD".into(), "2".into())],
            )
            .unwrap();
        assert_eq!(to, ["abe", "ben"]);
        assert_eq!(b.get("DEPLOY").unwrap().value, Value::String("true".into()));
        assert_eq!(b.get("SPD").unwrap().value, Value::Double(2.0));
        assert_eq!(b.get("DEPLOY").unwrap().source, CLIENT_NAME);
        assert!(matches!(
            hub.post(Some("cal"), &[("X".into(), "1".into())]),
            Err(CommandError::NoVehicle(_))
        ));
        hub.post(Some("abe"), &[("ONLY".into(), "1".into())])
            .unwrap();
        assert!(b.get("ONLY").is_none() && a.get("ONLY").is_some());
        assert_eq!(hub.bus_drops(), 0);
        stop_tx.send(true).unwrap();
        for t in tasks {
            t.await.unwrap();
        }
    }
}
