//! The in-process CAN bus (STYLE §2.5): any number of nodes in one process, each hearing
//! every frame the others send (not its own, as a SocketCAN socket by default), for
//! tests, benchmarks and the twins of `backseat sim --platform can`.
//!
//! Frames travel through a tokio `broadcast` channel, so a node that falls behind by
//! more than the bus's capacity loses the oldest frames, as a CAN controller whose
//! receive FIFO overflows does; the loss is counted in
//! [`CanLink::take_rx_errors`], not an error.
//! [`CanBus::set_down`] takes the whole bus down (every node's transmit and receive
//! fail with [`CanError::Down`] until it is up again), which is how tests make an
//! interface go away outside the VM.
//!
//! [`CanBus::named`] gives a process-wide bus by name, so a vehicle config can say
//! `link = "bus:NAME"` for a driver whose twin is in the same process.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock, Weak};

use backseat_protocols::can::CanFrame;
use tokio::sync::{broadcast, watch};

use super::{CanError, CanLink};

/// Frames a node may fall behind by before it loses some.
pub const DEFAULT_CAPACITY: usize = 4096;

#[derive(Debug)]
struct Inner {
    name: String,
    tx: broadcast::Sender<(u64, CanFrame)>,
    down: watch::Sender<bool>,
    next_node: AtomicU64,
}

/// An in-process CAN bus; clones share it.
#[derive(Debug, Clone)]
pub struct CanBus {
    inner: Arc<Inner>,
}

fn registry() -> &'static Mutex<HashMap<String, Weak<Inner>>> {
    static BUSES: OnceLock<Mutex<HashMap<String, Weak<Inner>>>> = OnceLock::new();
    BUSES.get_or_init(|| Mutex::new(HashMap::new()))
}

impl CanBus {
    /// A new bus of [`DEFAULT_CAPACITY`].
    pub fn new(name: &str) -> CanBus {
        CanBus::with_capacity(name, DEFAULT_CAPACITY)
    }

    /// A new bus; a node may fall `capacity` frames behind.
    pub fn with_capacity(name: &str, capacity: usize) -> CanBus {
        let (tx, _) = broadcast::channel(capacity.max(1));
        let (down, _) = watch::channel(false);
        CanBus {
            inner: Arc::new(Inner {
                name: name.to_string(),
                tx,
                down,
                next_node: AtomicU64::new(0),
            }),
        }
    }

    /// The process-wide bus called `name`, created on first use (and dropped when no
    /// handle or node holds it any more).
    pub fn named(name: &str) -> CanBus {
        // A poisoned registry still holds valid weak pointers.
        let mut map = registry().lock().unwrap_or_else(|e| e.into_inner());
        if let Some(inner) = map.get(name).and_then(Weak::upgrade) {
            return CanBus { inner };
        }
        let bus = CanBus::new(name);
        map.retain(|_, w| w.strong_count() > 0);
        map.insert(name.to_string(), Arc::downgrade(&bus.inner));
        bus
    }

    /// The bus's name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// A new node on the bus.
    pub fn node(&self) -> BusNode {
        BusNode {
            _bus: self.inner.clone(),
            id: self.inner.next_node.fetch_add(1, Ordering::Relaxed),
            iface: format!("bus:{}", self.inner.name),
            tx: self.inner.tx.clone(),
            rx: self.inner.tx.subscribe(),
            down: self.inner.down.subscribe(),
            lost: 0,
        }
    }

    /// Take the bus down (or bring it back up).
    pub fn set_down(&self, down: bool) {
        self.inner.down.send_replace(down);
    }

    /// Whether the bus is down.
    pub fn is_down(&self) -> bool {
        *self.inner.down.borrow()
    }
}

/// One node on a [`CanBus`].
#[derive(Debug)]
pub struct BusNode {
    /// Keeps the bus (and its down flag) alive while the node exists.
    _bus: Arc<Inner>,
    id: u64,
    iface: String,
    tx: broadcast::Sender<(u64, CanFrame)>,
    rx: broadcast::Receiver<(u64, CanFrame)>,
    down: watch::Receiver<bool>,
    lost: u64,
}

impl BusNode {
    fn down_error(&self) -> CanError {
        CanError::Down {
            iface: self.iface.clone(),
        }
    }
}

impl CanLink for BusNode {
    async fn transmit(&mut self, frame: &CanFrame) -> Result<(), CanError> {
        if *self.down.borrow() {
            return Err(self.down_error());
        }
        // Nobody listening is not an error here (a real bus would leave the frame
        // unacknowledged and retry; the in-process bus just drops it).
        let _ = self.tx.send((self.id, *frame));
        Ok(())
    }

    async fn receive(&mut self) -> Result<CanFrame, CanError> {
        loop {
            if *self.down.borrow_and_update() {
                // Frames sent while down are not delivered after it comes back.
                self.rx = self.rx.resubscribe();
                return Err(self.down_error());
            }
            tokio::select! {
                r = self.rx.recv() => match r {
                    Ok((from, f)) if from != self.id => return Ok(f),
                    Ok(_) => {}
                    Err(broadcast::error::RecvError::Lagged(n)) => self.lost += n,
                    // We hold a sender, so the channel cannot close.
                    Err(broadcast::error::RecvError::Closed) => return Err(self.down_error()),
                },
                r = self.down.changed() => {
                    if r.is_err() {
                        return Err(self.down_error());
                    }
                }
            }
        }
    }

    fn take_rx_errors(&mut self) -> u64 {
        std::mem::take(&mut self.lost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::can::ExtendedId;
    use std::time::Duration;

    fn frame(n: u8) -> CanFrame {
        CanFrame::new(ExtendedId::new(0x100 + u32::from(n)).unwrap(), &[n]).unwrap()
    }

    #[tokio::test]
    async fn every_other_node_hears_a_frame() {
        let bus = CanBus::new("t");
        let mut a = bus.node();
        let mut b = bus.node();
        let mut c = bus.node();
        a.transmit(&frame(1)).await.unwrap();
        assert_eq!(b.receive().await.unwrap(), frame(1));
        assert_eq!(c.receive().await.unwrap(), frame(1));
        // The sender does not hear itself.
        b.transmit(&frame(2)).await.unwrap();
        assert_eq!(a.receive().await.unwrap(), frame(2));
        assert_eq!(c.receive().await.unwrap(), frame(2));
        let r = tokio::time::timeout(Duration::from_millis(20), b.receive()).await;
        assert!(r.is_err(), "b heard its own frame: {r:?}");
    }

    #[tokio::test]
    async fn a_slow_node_loses_old_frames_and_counts_them() {
        let bus = CanBus::with_capacity("t", 4);
        let mut a = bus.node();
        let mut b = bus.node();
        for i in 0..10 {
            a.transmit(&frame(i)).await.unwrap();
        }
        assert_eq!(b.receive().await.unwrap(), frame(6));
        assert_eq!(b.take_rx_errors(), 6);
        assert_eq!(b.take_rx_errors(), 0);
    }

    #[tokio::test]
    async fn a_bus_taken_down_fails_both_ways_until_it_is_up() {
        let bus = CanBus::new("t");
        let mut a = bus.node();
        let mut b = bus.node();
        let waiting = tokio::spawn(async move {
            let r = b.receive().await;
            (b, r)
        });
        tokio::task::yield_now().await;
        bus.set_down(true);
        let (mut b, r) = waiting.await.unwrap();
        assert!(matches!(r, Err(CanError::Down { .. })), "{r:?}");
        assert!(matches!(
            a.transmit(&frame(1)).await,
            Err(CanError::Down { .. })
        ));
        bus.set_down(false);
        a.transmit(&frame(3)).await.unwrap();
        assert_eq!(b.receive().await.unwrap(), frame(3));
    }

    #[tokio::test]
    async fn named_buses_are_shared_by_name() {
        let one = CanBus::named("shared-test");
        let mut a = one.node();
        let mut b = CanBus::named("shared-test").node();
        let mut other = CanBus::named("other-test").node();
        a.transmit(&frame(7)).await.unwrap();
        assert_eq!(b.receive().await.unwrap(), frame(7));
        let r = tokio::time::timeout(Duration::from_millis(20), other.receive()).await;
        assert!(r.is_err());
        assert_eq!(one.name(), "shared-test");
    }
}
