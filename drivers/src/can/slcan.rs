//! The SLCAN link (platforms spec §2.5): backseat as the host of a CANable-style USB
//! adapter, over any byte stream (tokio-serial in a vehicle, a pty in tests), speaking
//! the host side of [`backseat_protocols::slcan`].
//!
//! Opening: `C` (close the channel in case it was left open; the answer, if any, is
//! ignored, as some adapters NACK a close of a closed channel), `Sn` (the bitrate) and
//! `O` (open), each of the last two acknowledged with CR; a NACK (BEL) or no answer
//! within the timeout fails the open, which the driver retries with backoff.
//!
//! Running: every frame goes out as a `t`/`T`/`r`/`R` line and is acknowledged by the
//! adapter (CR, or `z`/`Z` from Lawicel adapters). We do not wait for each answer
//! (it would halve the throughput); answers are matched as they come, while receiving.
//! A NACK is counted; [`MAX_CONSECUTIVE_NACKS`] in a row mean the adapter has stopped
//! sending (bus-off, or its channel closed), and the link fails with
//! [`CanError::BusOff`] so that the driver reopens it. EOF or EIO from the port means
//! the adapter was unplugged ([`CanError::Unplugged`]); a write that cannot complete
//! within [`WRITE_TIMEOUT`] means it stopped reading ([`CanError::Stalled`]).
//! Malformed lines from the adapter are skipped and counted.

use std::time::Duration;

use backseat_protocols::can::CanFrame;
use backseat_protocols::slcan::{Bitrate, Command, Item, Response, ResponseDecoder};
use bytes::BytesMut;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use super::{CanError, CanLink};
use crate::driver::{DriverError, ErrorKind};
use crate::link::ByteStream;

/// NACKs in a row that mean the adapter no longer sends.
pub const MAX_CONSECUTIVE_NACKS: u32 = 16;

/// Longest a write to the adapter may block.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(1);

/// Longest the close at open time waits for its (optional) answer.
const CLOSE_WAIT: Duration = Duration::from_millis(100);

/// An open SLCAN adapter.
#[derive(Debug)]
pub struct SlcanLink<S> {
    io: S,
    name: String,
    dec: ResponseDecoder,
    buf: Box<[u8; 512]>,
    out: BytesMut,
    /// Frames sent whose answer has not come yet.
    pending: u32,
    consecutive_nacks: u32,
    errors: u64,
    nacks: u64,
}

/// What waiting for an answer at open time gave.
enum Answer {
    Ack,
    Nack,
    Timeout,
}

impl<S: ByteStream> SlcanLink<S> {
    /// Set the adapter on `io` to `bitrate` and open its channel; `timeout` bounds each
    /// answer. `name` (the port) is used in errors.
    pub async fn open(
        io: S,
        name: impl Into<String>,
        bitrate: Bitrate,
        timeout: Duration,
    ) -> Result<SlcanLink<S>, DriverError> {
        let mut l = SlcanLink {
            io,
            name: name.into(),
            dec: ResponseDecoder::new(),
            buf: Box::new([0; 512]),
            out: BytesMut::with_capacity(64),
            pending: 0,
            consecutive_nacks: 0,
            errors: 0,
            nacks: 0,
        };
        l.command(&Command::Close).await?;
        let _ = l.answer(CLOSE_WAIT).await?;
        for cmd in [Command::Bitrate(bitrate), Command::Open] {
            l.command(&cmd).await?;
            match l.answer(timeout).await? {
                Answer::Ack => {}
                Answer::Nack => {
                    return Err(DriverError::new(
                        ErrorKind::Disconnected,
                        format!("{}: the SLCAN adapter refused {cmd:?}", l.name),
                    ))
                }
                Answer::Timeout => {
                    return Err(DriverError::new(
                        ErrorKind::Timeout,
                        format!(
                            "{}: no answer to {cmd:?} within {} ms (not an SLCAN adapter?)",
                            l.name,
                            timeout.as_millis()
                        ),
                    ))
                }
            }
        }
        Ok(l)
    }

    /// Close the channel (best effort) and give back the stream.
    pub async fn close(mut self) -> S {
        let _ = self.command(&Command::Close).await;
        self.io
    }

    /// NACKs counted since opening.
    pub fn nacks(&self) -> u64 {
        self.nacks
    }

    async fn command(&mut self, cmd: &Command) -> Result<(), CanError> {
        self.out.clear();
        cmd.encode(&mut self.out);
        let w = async {
            self.io.write_all(&self.out).await?;
            self.io.flush().await
        };
        match tokio::time::timeout(WRITE_TIMEOUT, w).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(CanError::Unplugged {
                iface: self.name.clone(),
                detail: e.to_string(),
            }),
            Err(_) => Err(CanError::Stalled {
                iface: self.name.clone(),
                detail: format!(
                    "the adapter took no bytes for {} ms",
                    WRITE_TIMEOUT.as_millis()
                ),
            }),
        }
    }

    /// Read more bytes into the decoder (cancel-safe: bytes read are kept).
    async fn fill(&mut self) -> Result<(), CanError> {
        match self.io.read(&mut self.buf[..]).await {
            Ok(0) => Err(CanError::Unplugged {
                iface: self.name.clone(),
                detail: "end of file".into(),
            }),
            Ok(n) => {
                self.dec.push(&self.buf[..n]);
                Ok(())
            }
            Err(e) => Err(CanError::Unplugged {
                iface: self.name.clone(),
                detail: e.to_string(),
            }),
        }
    }

    /// The next ACK or NACK at open time (frames before it are dropped: the channel
    /// may still have been open).
    async fn answer(&mut self, timeout: Duration) -> Result<Answer, CanError> {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            while let Some(item) = self.dec.next_item() {
                match item {
                    Item::Ok(Response::Ack | Response::TransmitAck { .. }) => {
                        return Ok(Answer::Ack)
                    }
                    Item::Ok(Response::Nack) => return Ok(Answer::Nack),
                    Item::Ok(_) => {}
                    Item::Rejected { .. } => self.errors += 1,
                }
            }
            match tokio::time::timeout_at(deadline, self.fill()).await {
                Ok(r) => r?,
                Err(_) => return Ok(Answer::Timeout),
            }
        }
    }
}

impl<S: ByteStream> CanLink for SlcanLink<S> {
    async fn transmit(&mut self, frame: &CanFrame) -> Result<(), CanError> {
        self.command(&Command::Transmit(*frame)).await?;
        self.pending = self.pending.saturating_add(1);
        Ok(())
    }

    async fn receive(&mut self) -> Result<CanFrame, CanError> {
        loop {
            while let Some(item) = self.dec.next_item() {
                match item {
                    Item::Ok(Response::Frame { frame, .. }) => return Ok(frame),
                    Item::Ok(Response::Ack | Response::TransmitAck { .. }) => {
                        self.pending = self.pending.saturating_sub(1);
                        self.consecutive_nacks = 0;
                    }
                    Item::Ok(Response::Nack) => {
                        self.pending = self.pending.saturating_sub(1);
                        self.nacks += 1;
                        self.errors += 1;
                        self.consecutive_nacks += 1;
                        if self.consecutive_nacks >= MAX_CONSECUTIVE_NACKS {
                            self.consecutive_nacks = 0;
                            return Err(CanError::BusOff {
                                iface: self.name.clone(),
                                detail: format!(
                                    "the adapter refused {MAX_CONSECUTIVE_NACKS} frames in a row"
                                ),
                            });
                        }
                    }
                    Item::Ok(_) => {}
                    Item::Rejected { .. } => self.errors += 1,
                }
            }
            self.fill().await?;
        }
    }

    fn take_rx_errors(&mut self) -> u64 {
        std::mem::take(&mut self.errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::can::{ExtendedId, StandardId};
    use tokio::io::{duplex, AsyncBufReadExt, BufReader};

    /// A scripted adapter: answers each command line with `answer(line)`.
    fn adapter(
        io: tokio::io::DuplexStream,
        answer: impl Fn(&str) -> Option<&'static [u8]> + Send + 'static,
    ) -> tokio::task::JoinHandle<Vec<String>> {
        tokio::spawn(async move {
            let (r, mut w) = tokio::io::split(io);
            let mut r = BufReader::new(r);
            let mut seen = Vec::new();
            let mut line = Vec::new();
            while let Ok(n) = r.read_until(b'\r', &mut line).await {
                if n == 0 {
                    break;
                }
                let l = String::from_utf8_lossy(&line[..line.len() - 1]).to_string();
                let a = answer(&l);
                seen.push(l);
                line.clear();
                if let Some(a) = a {
                    if w.write_all(a).await.is_err() {
                        break;
                    }
                }
            }
            seen
        })
    }

    #[tokio::test]
    async fn opens_sends_receives_and_matches_acks() {
        let (ours, theirs) = duplex(4096);
        let peer = adapter(theirs, |l| match l {
            "C" => Some(b"\x07"),
            "S8" | "O" => Some(b"\r"),
            l if l.starts_with('T') => Some(b"Z\rT1404060A3112233\r"),
            _ => None,
        });
        let mut link = SlcanLink::open(ours, "test", Bitrate::M1, Duration::from_secs(1))
            .await
            .unwrap();
        let f = CanFrame::new(ExtendedId::new(0x1404_060A).unwrap(), &[0, 1, 2]).unwrap();
        link.transmit(&f).await.unwrap();
        assert_eq!(link.pending, 1);
        let got = link.receive().await.unwrap();
        assert_eq!(
            got,
            CanFrame::new(ExtendedId::new(0x1404_060A).unwrap(), &[0x11, 0x22, 0x33]).unwrap()
        );
        assert_eq!(link.pending, 0);
        let s = StandardId::new(0x123).unwrap();
        link.transmit(&CanFrame::new(s, &[0xAB]).unwrap())
            .await
            .unwrap();
        drop(link.close().await);
        let seen = peer.await.unwrap();
        assert_eq!(seen, ["C", "S8", "O", "T1404060A3000102", "t1231AB", "C"]);
    }

    #[tokio::test]
    async fn a_refused_bitrate_or_silence_fails_the_open() {
        let (ours, theirs) = duplex(4096);
        let _peer = adapter(theirs, |l| (l == "S8").then_some(&b"\x07"[..]));
        let e = SlcanLink::open(ours, "x", Bitrate::M1, Duration::from_millis(200))
            .await
            .unwrap_err();
        assert!(e.message.contains("refused"), "{e}");
        let (ours, theirs) = duplex(4096);
        let _peer = adapter(theirs, |_| None);
        let e = SlcanLink::open(ours, "x", Bitrate::K500, Duration::from_millis(50))
            .await
            .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
    }

    #[tokio::test]
    async fn nacks_are_counted_and_a_run_of_them_is_bus_off() {
        let (ours, theirs) = duplex(1 << 16);
        let _peer = adapter(theirs, |l| match l {
            "S6" | "O" => Some(b"\r"),
            l if l.starts_with('T') => Some(b"\x07"),
            _ => None,
        });
        let mut link = SlcanLink::open(ours, "x", Bitrate::K500, Duration::from_secs(1))
            .await
            .unwrap();
        let f = CanFrame::new(ExtendedId::new(1).unwrap(), &[]).unwrap();
        for _ in 0..MAX_CONSECUTIVE_NACKS {
            link.transmit(&f).await.unwrap();
        }
        let r = link.receive().await;
        assert!(matches!(r, Err(CanError::BusOff { .. })), "{r:?}");
        assert_eq!(link.nacks(), u64::from(MAX_CONSECUTIVE_NACKS));
        assert_eq!(link.take_rx_errors(), u64::from(MAX_CONSECUTIVE_NACKS));
    }

    #[tokio::test]
    async fn garbage_is_skipped_and_eof_is_unplugged() {
        let (ours, theirs) = duplex(4096);
        let peer = tokio::spawn(async move {
            let mut theirs = theirs;
            let mut buf = [0u8; 64];
            // Answer the three commands, then garbage, a frame, and hang up.
            let mut got = 0;
            while got < 3 {
                let n = theirs.read(&mut buf).await.unwrap();
                got += buf[..n].iter().filter(|&&b| b == b'\r').count();
                for _ in 0..buf[..n].iter().filter(|&&b| b == b'\r').count() {
                    theirs.write_all(b"\r").await.unwrap();
                }
            }
            theirs
                .write_all(b"Xnonsense\rT0000000929\rt7FF0\r")
                .await
                .unwrap();
        });
        let mut link = SlcanLink::open(ours, "x", Bitrate::M1, Duration::from_secs(1))
            .await
            .unwrap();
        let f = link.receive().await.unwrap();
        assert_eq!(f.id().as_raw(), 0x7FF);
        assert_eq!(link.take_rx_errors(), 2);
        peer.await.unwrap();
        let r = link.receive().await;
        assert!(matches!(r, Err(CanError::Unplugged { .. })), "{r:?}");
    }
}
