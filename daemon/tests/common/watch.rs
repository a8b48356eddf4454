//! Waiting for a state on a daemon's MOOS bus: a client subscribed to some variables,
//! reading mail until a predicate on `(name, value)` holds or the time is up.

#![allow(dead_code)]

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use backseat::moos::client::{self, register};
use backseat_protocols::moos::DataType;

/// Subscribes to `vars` on the MOOS bus at `addr` and waits up to `d` until
/// `pred(name, value)` holds for a mail (a double's value as its shortest text); false if
/// the time ran out or the connection failed. The client says something every second,
/// as a libMOOS client does, so the server keeps it.
pub async fn watch_for(
    addr: &str,
    vars: &[&str],
    d: Duration,
    mut pred: impl FnMut(&str, &str) -> bool,
) -> bool {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let name = format!("watch_{}_{n}", std::process::id());
    let Ok((mut tx, mut rx, _)) = client::connect(addr, &name, 0.0, Duration::from_secs(5)).await
    else {
        return false;
    };
    let mut regs: Vec<_> = vars.iter().map(|v| register(v, 0.0)).collect();
    if tx.send(&mut regs).await.is_err() {
        return false;
    }
    let end = tokio::time::Instant::now() + d;
    let mut beat = tokio::time::interval(Duration::from_secs(1));
    loop {
        let msgs = tokio::select! {
            r = tokio::time::timeout_at(end, rx.recv()) => match r {
                Ok(Ok(m)) => m,
                _ => return false,
            },
            _ = beat.tick() => {
                if tx.send_timing(0.0).await.is_err() {
                    return false;
                }
                continue;
            }
        };
        for m in msgs {
            let v = if m.data_type == DataType::Double {
                m.dval.to_string()
            } else {
                String::from_utf8_lossy(&m.sval).into_owned()
            };
            if pred(&m.key, &v) {
                return true;
            }
        }
    }
}
