//! A notify socket of the test's own, standing in for systemd's: every datagram the daemon
//! sends is kept with when it arrived, so a test can wait for `READY=1`, count
//! `WATCHDOG=1` kicks in a window or look at the `STATUS=` lines.

#![allow(dead_code)]

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::net::UnixDatagram;

/// Every datagram the daemon sent to its notify socket, with when it arrived.
#[derive(Clone, Default)]
pub struct Notes(Arc<Mutex<Vec<(Instant, String)>>>);

impl Notes {
    /// Reads `sock` in the background for as long as the runtime lives.
    pub fn listen(sock: UnixDatagram) -> Notes {
        let n = Notes::default();
        let log = n.0.clone();
        tokio::spawn(async move {
            let mut buf = vec![0u8; 4096];
            while let Ok(k) = sock.recv(&mut buf).await {
                let s = String::from_utf8_lossy(&buf[..k]).trim().to_string();
                log.lock().unwrap().push((Instant::now(), s));
            }
        });
        n
    }

    /// The datagrams received since `t`.
    pub fn since(&self, t: Instant) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, _)| *at >= t)
            .map(|(_, s)| s.clone())
            .collect()
    }

    /// Every datagram received so far.
    pub fn all(&self) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .map(|(_, s)| s.clone())
            .collect()
    }

    /// Arrival times of the `WATCHDOG=1` kicks since `t`.
    pub fn kicks_since(&self, t: Instant) -> Vec<Instant> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, s)| *at >= t && s.contains("WATCHDOG=1"))
            .map(|(at, _)| *at)
            .collect()
    }

    /// Waits up to `d` for a datagram since `t` that satisfies `pred`; when it came.
    pub async fn until(
        &self,
        t: Instant,
        d: Duration,
        pred: impl Fn(&str) -> bool,
    ) -> Option<Instant> {
        poll_for(d, || {
            self.0
                .lock()
                .unwrap()
                .iter()
                .find(|(at, s)| *at >= t && pred(s))
                .map(|(at, _)| *at)
        })
        .await
    }
}

/// Calls `probe` every 20 ms until it gives a value or `d` has passed (then `None`).
pub async fn poll_for<T>(d: Duration, mut probe: impl FnMut() -> Option<T>) -> Option<T> {
    let end = Instant::now() + d;
    loop {
        if let Some(v) = probe() {
            return Some(v);
        }
        if Instant::now() >= end {
            return None;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}
