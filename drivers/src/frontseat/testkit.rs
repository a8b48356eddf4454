//! Test rig for the front-seat drivers: a driver started on plain channels, its readings
//! collected, and waits that wake on every reading (never a fixed sleep).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use backseat_protocols::msg::{FrontSeatState, FrontSeatStatus, Reading, Request, Setpoint};
use tokio::sync::{mpsc, watch, Notify};

use super::twin_util::KinematicVehicle;
use crate::driver::{
    readings_channel, readings_for, setpoint_channel, Driver, DriverError, DriverId, DriverIo,
    SetpointTx,
};

pub(crate) struct Rig {
    pub setpoint: SetpointTx,
    pub requests: mpsc::Sender<Request>,
    stop: watch::Sender<bool>,
    readings: Arc<Mutex<Vec<Reading>>>,
    notify: Arc<Notify>,
    collector: tokio::task::JoinHandle<()>,
    task: tokio::task::JoinHandle<Result<(), DriverError>>,
}

impl Rig {
    pub fn start(driver: &dyn Driver) -> Rig {
        let (tx, mut rx) = readings_channel(1024);
        let (sp_tx, sp_rx) = setpoint_channel();
        let (rq_tx, rq_rx) = mpsc::channel(16);
        let (stop, stop_rx) = watch::channel(false);
        let io = DriverIo {
            name: "t".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        };
        let readings = Arc::new(Mutex::new(Vec::new()));
        let notify = Arc::new(Notify::new());
        let (r2, n2) = (readings.clone(), notify.clone());
        let collector = tokio::spawn(async move {
            while let Some(t) = rx.recv().await {
                r2.lock().unwrap().push(t.reading);
                n2.notify_waiters();
            }
        });
        let task = tokio::spawn(driver.start(io));
        Rig {
            setpoint: sp_tx,
            requests: rq_tx,
            stop,
            readings,
            notify,
            collector,
            task,
        }
    }

    pub fn mark(&self) -> usize {
        self.readings.lock().unwrap().len()
    }

    /// Wait (at most 10 s) until a reading after `mark` satisfies `pred`.
    pub async fn wait(&self, mark: usize, mut pred: impl FnMut(&Reading) -> bool) -> Reading {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
        loop {
            let n = self.notify.notified();
            tokio::pin!(n);
            n.as_mut().enable();
            if let Some(r) = self
                .readings
                .lock()
                .unwrap()
                .get(mark..)
                .and_then(|v| v.iter().find(|r| pred(r)).cloned())
            {
                return r;
            }
            if tokio::time::timeout_at(deadline, n).await.is_err() {
                panic!(
                    "no such reading; got {:#?}",
                    self.readings.lock().unwrap().get(mark..)
                );
            }
        }
    }

    /// Wait for a front-seat report in `state` after `mark`.
    pub async fn wait_state(&self, mark: usize, state: FrontSeatState) -> FrontSeatStatus {
        match self
            .wait(
                mark,
                |r| matches!(r, Reading::FrontSeat(f) if f.state == state),
            )
            .await
        {
            Reading::FrontSeat(f) => f,
            _ => unreachable!(),
        }
    }

    pub fn issue(&self, sp: Setpoint) {
        self.setpoint.issue(sp);
    }

    pub async fn shutdown(self) -> Result<(), DriverError> {
        let _ = self.stop.send(true);
        self.task.await.expect("driver task")
    }

    /// The daemon's side goes away without a shutdown signal: the readings receiver is
    /// dropped while the setpoint and request senders (and the unsignalled shutdown) stay,
    /// as when the platform adapter has ended a moment before the driver notices shutdown.
    /// Waits (at most 10 s) for the driver to end.
    pub async fn abandon(self) -> Result<(), DriverError> {
        self.collector.abort();
        let _ = self.collector.await;
        let r = tokio::time::timeout(Duration::from_secs(10), self.task)
            .await
            .expect("the driver ends when its readings receiver is gone")
            .expect("driver task");
        drop((self.setpoint, self.requests, self.stop));
        r
    }
}

/// Step a kinematic vehicle at 50 Hz of real time until the returned sender is dropped.
pub(crate) fn step_world(world: Arc<KinematicVehicle>) -> watch::Sender<bool> {
    let (tx, mut rx) = watch::channel(false);
    tokio::spawn(async move {
        let mut iv = tokio::time::interval(Duration::from_millis(20));
        loop {
            tokio::select! {
                _ = iv.tick() => world.step(0.02),
                r = rx.changed() => if r.is_err() { return },
            }
        }
    });
    tx
}
