//! A MOOS V10 asynchronous client over tokio (spec §12.4, §12.5, §12.7): the
//! handshake, then a [`Sender`] (posts; id and source filled in like the
//! client library's `Post`) and a [`Receiver`] (mail, with leading `T`/`.`
//! messages and `_async_timing` filtered out). Works against our server or a
//! real MOOSDB; used by the bridge, `backseat poke`/`scope`, tests and the
//! benchmark.

use std::io;
use std::time::Duration;

use backseat_protocols::moos::handshake::{self, ClientHello, Welcome};
use backseat_protocols::moos::wire::{PacketBuilder, DEFAULT_MAX_PACKET_LEN};
use backseat_protocols::moos::{DataType, Frame, Message, MsgType, PacketFramer, WildcardSpec};
use bytes::{Bytes, BytesMut};
use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpStream, ToSocketAddrs};

/// Client errors.
#[derive(Debug, Error)]
pub enum ClientError {
    /// Socket error.
    #[error("io: {0}")]
    Io(#[from] io::Error),
    /// The handshake failed (including a `K` poison from the server).
    #[error("handshake: {0}")]
    Handshake(#[from] handshake::HandshakeError),
    /// The server closed the connection.
    #[error("connection closed by the server")]
    Closed,
    /// No welcome within the timeout.
    #[error("no welcome from the server within {0:?}")]
    Timeout(Duration),
}

/// Connect to a MOOSDB at `addr` as `name`, with `time` = our MOOS time in
/// seconds (the server's skew is relative to it).
pub async fn connect(
    addr: impl ToSocketAddrs,
    name: &str,
    time: f64,
    timeout: Duration,
) -> Result<(Sender, Receiver, Welcome), ClientError> {
    let stream = tokio::time::timeout(timeout, TcpStream::connect(addr))
        .await
        .map_err(|_| ClientError::Timeout(timeout))??;
    stream.set_nodelay(true)?;
    let (rd, mut wr) = stream.into_split();
    wr.write_all(&handshake::preamble()).await?;
    let hello = ClientHello {
        name: name.to_owned(),
        asynchronous: true,
        time,
    };
    let mut buf = BytesMut::new();
    backseat_protocols::moos::encode_packet(&[hello.to_message()], &mut buf);
    wr.write_all(&buf).await?;
    let mut rx = Receiver {
        rd,
        framer: PacketFramer::with_max_len(DEFAULT_MAX_PACKET_LEN),
        rejected: 0,
    };
    let reply = tokio::time::timeout(timeout, rx.recv_raw())
        .await
        .map_err(|_| ClientError::Timeout(timeout))??;
    let first = reply
        .first()
        .ok_or(handshake::HandshakeError::EmptyPacket)?;
    let welcome = Welcome::from_message(first)?;
    let tx = Sender {
        wr,
        name: name.to_owned(),
        next_id: 0,
        buf: BytesMut::with_capacity(64 * 1024),
    };
    Ok((tx, rx, welcome))
}

/// The sending half of a connection.
pub struct Sender {
    wr: OwnedWriteHalf,
    name: String,
    next_id: i32,
    buf: BytesMut,
}

impl Sender {
    /// Our client name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Send `msgs` as one packet. Messages with an empty source get our name
    /// and every message a fresh id (server requests: -2), as `Post` does.
    pub async fn send(&mut self, msgs: &mut [Message]) -> io::Result<()> {
        self.buf.clear();
        {
            let mut b = PacketBuilder::new(&mut self.buf);
            for m in msgs.iter_mut() {
                if m.source.is_empty() {
                    m.source.clone_from(&self.name);
                }
                m.id = if m.kind == MsgType::ServerRequest {
                    -2
                } else {
                    self.next_id = self.next_id.wrapping_add(1);
                    self.next_id
                };
                b.push(m.as_ref());
            }
            b.finish();
        }
        self.wr.write_all(&self.buf).await
    }

    /// Send already-encoded bytes (a packet or several), e.g. from a benchmark.
    pub async fn send_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.wr.write_all(bytes).await
    }

    /// Send the asynchronous timing message `_async_timing` alone.
    pub async fn send_timing(&mut self, now: f64) -> io::Result<()> {
        self.send(&mut [timing(now)]).await
    }
}

/// The receiving half of a connection.
pub struct Receiver {
    rd: OwnedReadHalf,
    framer: PacketFramer,
    rejected: u64,
}

impl Receiver {
    /// The next packet's messages as sent by the server.
    pub async fn recv_raw(&mut self) -> Result<Vec<Message>, ClientError> {
        loop {
            while let Some(f) = self.framer.next_frame() {
                match f {
                    Frame::Packet(p) => return Ok(p.messages),
                    Frame::Rejected { reason, .. } => {
                        self.rejected += 1;
                        tracing::warn!(%reason, "malformed packet from server skipped");
                    }
                }
            }
            if self.rd.read_buf(self.framer.buffer_mut()).await? == 0 {
                return Err(ClientError::Closed);
            }
        }
    }

    /// The next non-empty batch of mail: a leading `T` or `.` message is
    /// removed, as are `_async_timing` messages (spec §12.7).
    pub async fn recv(&mut self) -> Result<Vec<Message>, ClientError> {
        loop {
            let mut msgs = self.recv_raw().await?;
            if msgs
                .first()
                .is_some_and(|m| matches!(m.kind, MsgType::Timing | MsgType::Null))
            {
                msgs.remove(0);
            }
            msgs.retain(|m| m.key != "_async_timing");
            if !msgs.is_empty() {
                return Ok(msgs);
            }
        }
    }

    /// Packets from the server that were malformed and skipped.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}

/// A `R` register for `key` with a minimum interval in seconds.
pub fn register(key: &str, interval: f64) -> Message {
    let mut m = Message::new(MsgType::Register, key);
    m.dval = interval;
    m
}

/// A `U` unregister.
pub fn unregister(key: &str) -> Message {
    Message::new(MsgType::Unregister, key)
}

/// A `*` wildcard register (key = our name, filled in by [`Sender::send`]).
pub fn wildcard_register(spec: &WildcardSpec) -> Message {
    let mut m = Message::new(MsgType::WildcardRegister, "");
    m.data_type = DataType::String;
    m.sval = Bytes::from(spec.to_sval().into_bytes());
    m
}

/// A `/` wildcard unregister.
pub fn wildcard_unregister(spec: &WildcardSpec) -> Message {
    let mut m = wildcard_register(spec);
    m.kind = MsgType::WildcardUnregister;
    m
}

/// A `Q` server request (`ALL`, `VAR_SUMMARY`, `PROC_SUMMARY`, `DB_CLEAR`).
pub fn server_request(key: &str) -> Message {
    let mut m = Message::new(MsgType::ServerRequest, key);
    m.data_type = DataType::String;
    m
}

/// The asynchronous timing message (`T`, key `_async_timing`, dval 0).
pub fn timing(now: f64) -> Message {
    let mut m = Message::new(MsgType::Timing, "_async_timing");
    m.dval = 0.0;
    m.time = now;
    m
}
