//! Driver supervision (issue: every driver runs as a task; a failed or panicking task is
//! reported and restarted with backoff while the others keep running).
//!
//! Each driver runs in its own tokio task, started from its [`Driver`] with fresh channel
//! ends for every incarnation. When the task ends the supervisor reports its link down
//! (so the safety core sees the loss at once) and posts `BACKSEAT_FAULT`:
//! * `Ok(())` during shutdown: done;
//! * a [`ErrorKind::Config`] error: the driver cannot work as configured; it is not
//!   restarted (its front seat stays NOT_CONNECTED, so the platform stays out of COMMAND);
//! * any other error, a panic or an unexpected return: restarted after a backoff (0.5 s
//!   doubling to 30 s; reset after a minute of running).
//!
//! Requests from the adapter are forwarded into each incarnation's own channel, and a
//! test hook can make the running driver panic ([`Supervised::inject_panic`]).

use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::backoff::{Backoff, BackoffConfig};
use backseat_drivers::driver::{readings_for, SetpointTx, Tagged};
use backseat_drivers::{Driver, DriverId, DriverIo, ErrorKind};
use backseat_protocols::msg::{LinkHealth, LinkState, Reading, Request};
use tokio::sync::{mpsc, watch, Notify};

use crate::bus::{Bus, Value, Var};

/// A handle on a supervised driver.
#[derive(Debug, Clone)]
pub struct Supervised {
    /// Configured name.
    pub name: String,
    inject: Arc<Notify>,
}

impl Supervised {
    /// Make the running incarnation panic (test hook).
    pub fn inject_panic(&self) {
        self.inject.notify_one();
    }
}

/// Everything one supervisor needs.
pub struct SuperviseArgs {
    /// The driver's id (its readings' tag).
    pub id: DriverId,
    /// Configured name.
    pub name: String,
    /// The driver.
    pub driver: Arc<dyn Driver>,
    /// Where readings go.
    pub readings: mpsc::Sender<Tagged>,
    /// Its setpoint channel (a receiver is subscribed per incarnation).
    pub setpoint: Arc<SetpointTx>,
    /// Requests from the adapter.
    pub requests: mpsc::Receiver<Request>,
    /// Shutdown.
    pub shutdown: watch::Receiver<bool>,
    /// The bus, for fault posts.
    pub bus: Bus,
}

fn post(bus: &Bus, text: String) {
    tracing::error!(fault = %text, "driver fault");
    let _ = bus.publish(Var::new(
        "BACKSEAT_FAULT",
        Value::String(text),
        "backseat",
        bus.now(),
    ));
}

/// Start supervising; the returned handle's task ends at shutdown.
pub fn spawn(args: SuperviseArgs) -> (Supervised, tokio::task::JoinHandle<()>) {
    let inject = Arc::new(Notify::new());
    let h = Supervised {
        name: args.name.clone(),
        inject: inject.clone(),
    };
    let task = tokio::spawn(run(args, inject));
    (h, task)
}

async fn run(mut a: SuperviseArgs, inject: Arc<Notify>) {
    let mut backoff = Backoff::new(BackoffConfig {
        initial: Duration::from_millis(500),
        max: Duration::from_secs(30),
        // A driver that ran 10 s before failing was not crash-looping: restart it quickly.
        stable_after: Duration::from_secs(10),
    });
    let label = format!("driver:{}", a.name);
    let mut restarts = 0u32;
    loop {
        let (req_tx, req_rx) = mpsc::channel(16);
        let io = DriverIo {
            name: a.name.clone().into(),
            readings: readings_for(&a.readings, a.id),
            setpoint: a.setpoint.subscribe(),
            requests: req_rx,
            shutdown: a.shutdown.clone(),
        };
        let fut = a.driver.start(io);
        let inject = inject.clone();
        let started = tokio::time::Instant::now();
        let mut task = tokio::spawn(async move {
            tokio::select! {
                r = fut => r,
                _ = inject.notified() => panic!("test fault: injected panic"),
            }
        });
        let outcome = loop {
            tokio::select! {
                r = &mut task => break r,
                Some(req) = a.requests.recv() => {
                    let _ = req_tx.try_send(req);
                }
            }
        };
        let shutting_down = *a.shutdown.borrow();
        // Whatever happened, the link is gone now.
        let mut down = LinkHealth::new(LinkState::Down);
        down.detail = "driver stopped".into();
        let _ = a
            .readings
            .send(Tagged {
                driver: a.id,
                reading: Reading::Link(down),
            })
            .await;
        if shutting_down {
            return;
        }
        backoff.session_ended(started.elapsed());
        let event = match outcome {
            Ok(Ok(())) => "event=ended".to_string(),
            Ok(Err(e)) if e.kind() == ErrorKind::Config => {
                post(
                    &a.bus,
                    format!(
                        "task={label},event=config_error,error={}",
                        e.message.replace(',', ";")
                    ),
                );
                // Not restarted; wait for shutdown.
                let mut s = a.shutdown.clone();
                backseat_drivers::driver::shutdown_signalled(&mut s).await;
                return;
            }
            Ok(Err(e)) => format!("event=error,error={}", e.to_string().replace(',', ";")),
            Err(j) if j.is_panic() => {
                let p = j.into_panic();
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "panic".into());
                format!("event=panic,message={}", msg.replace(',', ";"))
            }
            Err(_) => "event=cancelled".to_string(),
        };
        restarts += 1;
        let wait = backoff.next_delay();
        post(
            &a.bus,
            format!(
                "task={label},{event},restarts={restarts},restart_in={:.1}",
                wait.as_secs_f64()
            ),
        );
        let mut s = a.shutdown.clone();
        tokio::select! {
            _ = tokio::time::sleep(wait) => {}
            _ = backseat_drivers::driver::shutdown_signalled(&mut s) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::BusConfig;
    use crate::clock::Clock;
    use backseat_drivers::driver::{readings_channel, setpoint_channel, DriverTask};
    use backseat_drivers::{Accepts, DriverError};
    use std::sync::atomic::{AtomicU32, Ordering};

    /// Fails its first run with an IO error, then runs until shutdown.
    struct Flaky(Arc<AtomicU32>);

    impl Driver for Flaky {
        fn kind(&self) -> &'static str {
            "flaky"
        }
        fn describe(&self) -> String {
            "test".into()
        }
        fn accepts(&self) -> Accepts {
            Accepts::Nothing
        }
        fn start(&self, mut io: DriverIo) -> DriverTask {
            let n = self.0.fetch_add(1, Ordering::SeqCst);
            Box::pin(async move {
                if n == 0 {
                    return Err(DriverError::new(ErrorKind::Io, "gone"));
                }
                io.readings
                    .send(Reading::Link(LinkHealth::new(LinkState::Up)))
                    .await?;
                io.shutdown_signalled().await;
                Ok(())
            })
        }
    }

    #[tokio::test]
    async fn failed_and_panicking_drivers_are_restarted() {
        let bus = Bus::new(Clock::wall(), BusConfig::default());
        let watcher = bus.connect("w", Default::default()).unwrap();
        watcher.subscribe("BACKSEAT_FAULT", Duration::ZERO);
        let (tx, mut rx) = readings_channel(64);
        let (sp, _) = setpoint_channel();
        let (_rq_tx, rq_rx) = mpsc::channel(4);
        let (stop_tx, stop_rx) = watch::channel(false);
        let runs = Arc::new(AtomicU32::new(0));
        let (handle, task) = spawn(SuperviseArgs {
            id: DriverId(0),
            name: "gps".into(),
            driver: Arc::new(Flaky(runs.clone())),
            readings: tx,
            setpoint: Arc::new(sp),
            requests: rq_rx,
            shutdown: stop_rx,
            bus: bus.clone(),
        });
        // Wait for the second incarnation to come up.
        let up = |rx: &mut mpsc::Receiver<Tagged>| {
            let mut seen = false;
            while let Ok(t) = rx.try_recv() {
                seen |= matches!(t.reading, Reading::Link(ref h) if h.state == LinkState::Up);
            }
            seen
        };
        let t0 = std::time::Instant::now();
        while runs.load(Ordering::SeqCst) < 2 || !up(&mut rx) {
            assert!(t0.elapsed() < Duration::from_secs(5), "not restarted");
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        // A panic injected into the running driver: reported, restarted.
        handle.inject_panic();
        while runs.load(Ordering::SeqCst) < 3 {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "not restarted after panic"
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        let mut faults = Vec::new();
        watcher.try_recv_many(&mut faults, 100);
        let texts: Vec<String> = faults.iter().map(|f| f.value.to_string()).collect();
        assert!(
            texts
                .iter()
                .any(|t| t.contains("task=driver:gps,event=error")),
            "{texts:?}"
        );
        assert!(texts.iter().any(|t| t.contains("event=panic")), "{texts:?}");
        stop_tx.send(true).unwrap();
        tokio::time::timeout(Duration::from_secs(2), task)
            .await
            .expect("ends at shutdown")
            .unwrap();
    }
}
