//! The SLCAN adapter twin (platforms spec §2.5, §7): a simulated CANable-style USB
//! adapter on a pty, serving a host (our [`super::slcan::SlcanLink`], the kernel's
//! `slcand`, pydronecan's `slcan:` driver) with the adapter side of
//! [`backseat_protocols::slcan`], and bridging its channel to an in-process
//! [`CanBus`](super::bus::CanBus) node.
//!
//! It answers `O`, `L`, `C`, `Sn`, `sXXYY`, `Z0/Z1`, `F`, `V`, `N` and bare CRs as a
//! CANable does (CR, or the value asked for), NACKs (BEL) what it cannot do (a bitrate
//! change or a transmit while the channel is in the wrong state, a malformed line, a
//! transmit while the bus is down), forwards every transmitted frame to the bus and
//! writes every frame heard on the bus (while the channel is open) back to the host,
//! with a millisecond timestamp when `Z1` asked for one. Dropping the pty is unplugging
//! the adapter.

use std::io;
use std::time::Duration;

use backseat_protocols::slcan::{Command, CommandDecoder, Item, Response};
use bytes::BytesMut;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::watch;
use tokio::time::Instant;

use super::bus::BusNode;
use super::CanLink;
use crate::driver::shutdown_signalled;
use crate::link::ByteStream;

/// Counters of a finished adapter run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AdapterStats {
    /// Frames the host sent that went onto the bus.
    pub to_bus: u64,
    /// Frames from the bus written to the host.
    pub to_host: u64,
    /// Commands NACKed.
    pub nacks: u64,
}

#[derive(Debug, Default)]
struct State {
    open: bool,
    timestamps: bool,
}

/// Serve the host on `io` until it hangs up (EOF or an error), or `shutdown`.
pub async fn run(
    mut io: impl ByteStream,
    mut node: BusNode,
    mut shutdown: watch::Receiver<bool>,
) -> io::Result<AdapterStats> {
    let mut dec = CommandDecoder::new();
    let mut st = State::default();
    let mut stats = AdapterStats::default();
    let mut buf = [0u8; 512];
    let mut out = BytesMut::with_capacity(1024);
    let t0 = Instant::now();
    loop {
        tokio::select! {
            _ = shutdown_signalled(&mut shutdown) => return Ok(stats),
            r = io.read(&mut buf) => {
                let n = r?;
                if n == 0 {
                    return Ok(stats);
                }
                dec.push(&buf[..n]);
                while let Some(item) = dec.next_item() {
                    let resp = match item {
                        Item::Ok(cmd) => answer(&cmd, &mut st, &mut node, &mut stats).await,
                        Item::Rejected { .. } => Response::Nack,
                    };
                    if resp == Response::Nack {
                        stats.nacks += 1;
                    }
                    resp.encode(&mut out);
                }
            }
            f = node.receive() => match f {
                Ok(frame) => {
                    if st.open {
                        let ms = (t0.elapsed().as_millis() % 60_000) as u16;
                        Response::Frame {
                            frame,
                            timestamp_ms: st.timestamps.then_some(ms),
                        }
                        .encode(&mut out);
                        stats.to_host += 1;
                    }
                }
                Err(_) => {
                    // The bus is down: transmits are NACKed meanwhile.
                    tokio::select! {
                        _ = tokio::time::sleep(Duration::from_millis(50)) => {}
                        _ = shutdown_signalled(&mut shutdown) => return Ok(stats),
                    }
                }
            },
        }
        if !out.is_empty() {
            io.write_all(&out).await?;
            io.flush().await?;
            out.clear();
        }
    }
}

async fn answer(
    cmd: &Command,
    st: &mut State,
    node: &mut BusNode,
    stats: &mut AdapterStats,
) -> Response {
    match *cmd {
        Command::Open | Command::ListenOnly => {
            st.open = true;
            Response::Ack
        }
        Command::Close => {
            st.open = false;
            Response::Ack
        }
        Command::Bitrate(_) | Command::Btr { .. } if st.open => Response::Nack,
        Command::Bitrate(_) | Command::Btr { .. } => Response::Ack,
        Command::Timestamps(on) => {
            st.timestamps = on;
            Response::Ack
        }
        Command::Transmit(f) => {
            if !st.open {
                return Response::Nack;
            }
            match node.transmit(&f).await {
                Ok(()) => {
                    stats.to_bus += 1;
                    Response::Ack
                }
                Err(_) => Response::Nack,
            }
        }
        Command::Version => Response::Version {
            hardware: 0x10,
            software: 0x13,
        },
        Command::SerialNumber => Response::SerialNumber(*b"BSAT"),
        Command::StatusFlags => Response::StatusFlags(0),
        Command::Empty => Response::Ack,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::bus::CanBus;
    use crate::can::slcan::SlcanLink;
    use backseat_protocols::can::{CanFrame, ExtendedId};
    use backseat_protocols::slcan::Bitrate;

    #[tokio::test]
    async fn our_host_link_talks_through_the_twin_to_the_bus() {
        let bus = CanBus::new("slcan-twin");
        let mut other = bus.node();
        let (host, adapter) = tokio::io::duplex(4096);
        let (_stop_tx, stop) = watch::channel(false);
        let twin = tokio::spawn(run(adapter, bus.node(), stop));
        let mut link = SlcanLink::open(host, "twin", Bitrate::M1, Duration::from_secs(1))
            .await
            .unwrap();
        let f = CanFrame::new(ExtendedId::new(0x1404_060A).unwrap(), &[9, 8, 7]).unwrap();
        link.transmit(&f).await.unwrap();
        assert_eq!(other.receive().await.unwrap(), f);
        let g = CanFrame::new(ExtendedId::new(0x0102_0304).unwrap(), &[1]).unwrap();
        other.transmit(&g).await.unwrap();
        assert_eq!(link.receive().await.unwrap(), g);
        // A bus taken down makes the adapter NACK; our link sees a run of NACKs as
        // bus-off.
        bus.set_down(true);
        let mut end = None;
        for _ in 0..200 {
            if let Err(e) = link.transmit(&f).await {
                end = Some(e);
                break;
            }
            match tokio::time::timeout(Duration::from_millis(5), link.receive()).await {
                Ok(Err(e)) => {
                    end = Some(e);
                    break;
                }
                _ => continue,
            }
        }
        assert!(
            matches!(end, Some(crate::can::CanError::BusOff { .. })),
            "{end:?}"
        );
        drop(link);
        let stats = twin.await.unwrap().unwrap();
        assert_eq!(stats.to_bus, 1);
        assert_eq!(stats.to_host, 1);
        assert!(stats.nacks >= u64::from(crate::can::slcan::MAX_CONSECUTIVE_NACKS));
    }
}
