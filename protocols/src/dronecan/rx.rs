//! Reassembling DroneCAN transfers from received frames (spec §2.1 "Tail
//! byte", "Multi-frame").
//!
//! [`Reassembler::push`] takes one CAN frame and the time it arrived and says
//! what became of it ([`Received`]): a complete [`Transfer`], a frame taken
//! into a transfer still in progress, or a frame dropped with its reason
//! ([`RxReject`]). Nothing is fatal: a bad frame is counted and forgotten.
//!
//! ```text
//!  session = (kind, data type id, source node, destination node)
//!  start frame, tid not a repeat ──► new transfer (an unfinished one is abandoned)
//!  next frame: same tid, toggle = expected ──► appended; end frame ──► CRC check ──► Transfer
//!  toggle wrong (a duplicate), tid wrong, no start seen ──► dropped, session unchanged
//!  no frame for `timeout` ──► the unfinished transfer is abandoned, the session forgotten
//! ```
//!
//! The rules follow libcanard's v0 receiver, with two additions so that a
//! frame the bus delivers twice (a retransmission after a lost ACK, or the
//! same frame through two interfaces) never yields a transfer twice: a start
//! frame repeating the transfer id of the transfer in progress is a
//! duplicate, and so is one repeating the transfer id of the session's last
//! completed transfer within `timeout`. (A sender's ids wrap after 32
//! transfers, so a real new transfer only repeats that id after 31 lost ones.)
//! Frames of several nodes and types may interleave freely: each session
//! reassembles on its own.
//!
//! Memory is bounded: at most [`RxConfig::max_sessions`] sessions, each with a
//! buffer of at most its type's largest payload (capped at
//! [`RxConfig::max_payload`]); sessions are created only by start frames of
//! accepted types, and a full table drops new sessions rather than growing.
//! Time is an input (`now`, any monotonic origin), so tests drive it.

use core::time::Duration;

use thiserror::Error;

use super::crc::{signature_crc, transfer_crc};
use super::dsdl::{DataType, DsdlError};
use super::id::{FrameId, IdError, NodeId, TransferKind};
use super::tail::{TailByte, TransferId};
use crate::can::{CanFrame, Id};

/// Reassembler limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RxConfig {
    /// Most sessions tracked at once.
    pub max_sessions: usize,
    /// Cap on any transfer's payload, bytes (a type's own maximum applies
    /// when smaller).
    pub max_payload: usize,
    /// A transfer with no frame for this long is abandoned, and a session
    /// idle this long is forgotten (libcanard uses 2 s).
    pub timeout: Duration,
    /// If set, service frames for other nodes are dropped.
    pub local_node: Option<NodeId>,
}

impl Default for RxConfig {
    fn default() -> RxConfig {
        RxConfig {
            max_sessions: 64,
            max_payload: 512,
            timeout: Duration::from_secs(2),
            local_node: None,
        }
    }
}

/// A complete transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transfer<'a> {
    /// The frames' id (priority, kind, type, nodes).
    pub id: FrameId,
    /// The transfer id.
    pub transfer_id: TransferId,
    /// The payload (CRC removed).
    pub payload: &'a [u8],
    /// When its first frame arrived.
    pub timestamp: Duration,
}

impl Transfer<'_> {
    /// Whether this transfer is of type `T` (only the low 2 type-id bits can
    /// be compared for an anonymous frame).
    pub fn is<T: DataType>(&self) -> bool {
        match self.id {
            FrameId::Anonymous { type_id_low, .. } => {
                T::KIND == TransferKind::Message && T::TYPE_ID & 3 == u16::from(type_id_low)
            }
            id => id.kind() == T::KIND && id.type_id() == T::TYPE_ID,
        }
    }

    /// Deserialise the payload as `T`, after checking the type.
    pub fn decode<T: DataType>(&self) -> Result<T, DsdlError> {
        if !self.is::<T>() {
            return Err(DsdlError::WrongType {
                expected: T::NAME,
                kind: self.id.kind(),
                type_id: self.id.type_id(),
            });
        }
        T::decode(self.payload)
    }
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RxReject {
    /// An 11-bit id: not DroneCAN.
    #[error("standard (11-bit) id: not a DroneCAN frame")]
    StandardId,
    /// A remote frame: not DroneCAN.
    #[error("remote frame: not a DroneCAN frame")]
    RemoteFrame,
    /// No data, so no tail byte.
    #[error("empty frame has no tail byte")]
    NoTailByte,
    /// The id is not a valid DroneCAN id.
    #[error("{0}")]
    BadId(#[from] IdError),
    /// A data type nobody registered.
    #[error("{kind:?} type {type_id} is not accepted")]
    NotAccepted {
        /// Message, request or response.
        kind: TransferKind,
        /// Its data type id (low 2 bits only for an anonymous frame).
        type_id: u16,
    },
    /// A service frame for another node.
    #[error("service frame for node {destination}, not us")]
    NotForUs {
        /// The addressed node.
        destination: NodeId,
    },
    /// An anonymous frame that is not a whole transfer.
    #[error("anonymous frame is not a single-frame transfer")]
    AnonymousMultiFrame,
    /// The toggle bit is not the one expected (a repeated frame, or one lost).
    #[error("toggle bit {found} where {expected} was expected")]
    WrongToggle {
        /// Expected value.
        expected: bool,
        /// Received value.
        found: bool,
    },
    /// A continuation frame with no transfer in progress.
    #[error("continuation frame without a start frame")]
    MissedStart,
    /// A continuation frame of another transfer.
    #[error("transfer id {found} while transfer {expected} is in progress")]
    UnexpectedTransferId {
        /// The transfer in progress.
        expected: u8,
        /// The frame's.
        found: u8,
    },
    /// A frame of a transfer already received or in progress.
    #[error("duplicate of transfer {transfer_id}")]
    Duplicate {
        /// The repeated transfer id.
        transfer_id: u8,
    },
    /// A multi-frame start frame too short for the CRC and a payload byte.
    #[error("multi-frame start frame of {len} bytes is too short")]
    ShortStartFrame {
        /// Its length with the tail.
        len: usize,
    },
    /// The payload grew past the type's (or the configured) maximum.
    #[error("payload exceeds {max} bytes")]
    PayloadTooLong {
        /// The limit.
        max: usize,
    },
    /// The reassembled payload does not match its CRC.
    #[error("transfer CRC mismatch: frame says {expected:#06x}, payload gives {computed:#06x}")]
    BadCrc {
        /// The CRC sent.
        expected: u16,
        /// The CRC computed.
        computed: u16,
    },
    /// No room for another session.
    #[error("session table full ({max} sessions)")]
    SessionTableFull {
        /// The limit.
        max: usize,
    },
}

/// What became of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Received<'a> {
    /// It completed a transfer.
    Transfer(Transfer<'a>),
    /// It was taken into a transfer still in progress.
    Pending,
    /// It was dropped.
    Dropped(RxReject),
}

/// Counters since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RxStats {
    /// Frames pushed.
    pub frames: u64,
    /// Transfers completed.
    pub transfers: u64,
    /// Frames dropped (any reason).
    pub dropped: u64,
    /// Transfers begun and never completed (superseded, timed out, too long,
    /// bad CRC).
    pub abandoned: u64,
}

#[derive(Debug, Clone, Copy)]
struct Accepted {
    kind: TransferKind,
    type_id: u16,
    anonymous: bool,
    signature_crc: u16,
    max_payload: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SessionKey {
    kind: TransferKind,
    type_id: u16,
    source: NodeId,
    destination: Option<NodeId>,
}

#[derive(Debug, Clone, Copy)]
struct InProgress {
    transfer_id: TransferId,
    next_toggle: bool,
    expected_crc: u16,
    started: Duration,
    last: Duration,
}

#[derive(Debug)]
struct Session {
    key: SessionKey,
    last_frame: Duration,
    rx: Option<InProgress>,
    last_done: Option<(TransferId, Duration)>,
    buf: Vec<u8>,
}

/// The transfer reassembler (see the module doc).
#[derive(Debug)]
pub struct Reassembler {
    config: RxConfig,
    accepted: Vec<Accepted>,
    sessions: Vec<Session>,
    stats: RxStats,
}

impl Default for Reassembler {
    fn default() -> Self {
        Reassembler::new(RxConfig::default())
    }
}

impl Reassembler {
    /// A reassembler that accepts nothing yet (see [`Self::accept`]).
    pub fn new(config: RxConfig) -> Reassembler {
        Reassembler {
            config,
            accepted: Vec::new(),
            sessions: Vec::new(),
            stats: RxStats::default(),
        }
    }

    /// The limits in force.
    pub fn config(&self) -> &RxConfig {
        &self.config
    }

    /// Accept transfers of type `T`.
    pub fn accept<T: DataType>(&mut self) {
        self.accept_raw(T::KIND, T::TYPE_ID, T::SIGNATURE, T::MAX_BYTES);
    }

    /// Accept anonymous (source 0) messages whose type id has the low bits of
    /// `T`'s. Anonymous transfers are single-frame, so they carry no CRC
    /// and cannot be told apart from other types sharing those 2 bits.
    pub fn accept_anonymous<T: DataType>(&mut self) {
        self.register(Accepted {
            kind: TransferKind::Message,
            type_id: T::TYPE_ID & 3,
            anonymous: true,
            signature_crc: T::SIGNATURE_CRC,
            max_payload: T::MAX_BYTES.min(super::tx::SINGLE_FRAME_MAX),
        });
    }

    /// Accept a type given by its numbers (for types without a Rust
    /// definition): kind, id, signature and largest payload.
    pub fn accept_raw(
        &mut self,
        kind: TransferKind,
        type_id: u16,
        signature: u64,
        max_payload: usize,
    ) {
        self.register(Accepted {
            kind,
            type_id,
            anonymous: false,
            signature_crc: signature_crc(signature),
            max_payload: max_payload.min(self.config.max_payload),
        });
    }

    fn register(&mut self, a: Accepted) {
        match self
            .accepted
            .iter_mut()
            .find(|x| x.kind == a.kind && x.type_id == a.type_id && x.anonymous == a.anonymous)
        {
            Some(x) => *x = a,
            None => self.accepted.push(a),
        }
    }

    /// Counters.
    pub fn stats(&self) -> RxStats {
        self.stats
    }

    /// Sessions tracked now.
    pub fn session_count(&self) -> usize {
        self.sessions.len()
    }

    /// Bytes of session buffers held (at most `max_sessions × max_payload`).
    pub fn buffered_capacity(&self) -> usize {
        self.sessions.iter().map(|s| s.buf.capacity()).sum()
    }

    /// Forget sessions with no frame for longer than the timeout (abandoning
    /// their unfinished transfers). [`Self::push`] does this itself when the
    /// table is full; a driver may also call it periodically.
    pub fn expire(&mut self, now: Duration) {
        let timeout = self.config.timeout;
        let mut abandoned = 0;
        self.sessions.retain(|s| {
            let keep = now.saturating_sub(s.last_frame) <= timeout;
            if !keep && s.rx.is_some() {
                abandoned += 1;
            }
            keep
        });
        self.stats.abandoned += abandoned;
    }

    /// Take one frame received at `now`.
    pub fn push<'a>(&'a mut self, frame: &'a CanFrame, now: Duration) -> Received<'a> {
        self.stats.frames += 1;
        match self.step(frame, now) {
            Ok(Some(t)) => {
                self.stats.transfers += 1;
                Received::Transfer(t.resolve(frame, &self.sessions))
            }
            Ok(None) => Received::Pending,
            Err(reason) => {
                self.stats.dropped += 1;
                Received::Dropped(reason)
            }
        }
    }

    fn step(&mut self, frame: &CanFrame, now: Duration) -> Result<Option<Done>, RxReject> {
        let Id::Extended(raw) = frame.id() else {
            return Err(RxReject::StandardId);
        };
        if frame.is_remote() {
            return Err(RxReject::RemoteFrame);
        }
        let Some((&tail, body)) = frame.data().split_last() else {
            return Err(RxReject::NoTailByte);
        };
        let tail = TailByte::from_byte(tail);
        let id = FrameId::from_raw(raw)?;
        let tid = tail.transfer_id;

        let (source, destination) = match id {
            FrameId::Anonymous { type_id_low, .. } => {
                return self.anonymous(id, type_id_low, tail, body, now);
            }
            FrameId::Message { source, .. } => (source, None),
            FrameId::Service {
                source,
                destination,
                ..
            } => {
                if self.config.local_node.is_some_and(|n| n != destination) {
                    return Err(RxReject::NotForUs { destination });
                }
                (source, Some(destination))
            }
        };
        let kind = id.kind();
        let type_id = id.type_id();
        let acc = *self
            .accepted
            .iter()
            .find(|a| !a.anonymous && a.kind == kind && a.type_id == type_id)
            .ok_or(RxReject::NotAccepted { kind, type_id })?;
        let key = SessionKey {
            kind,
            type_id,
            source,
            destination,
        };
        let idx = match self.sessions.iter().position(|s| s.key == key) {
            Some(i) => i,
            None => {
                if !tail.start {
                    return Err(RxReject::MissedStart);
                }
                self.new_session(key, now)?
            }
        };
        let timeout = self.config.timeout;
        let s = &mut self.sessions[idx];
        s.last_frame = now;
        if let Some(rx) = s.rx {
            if now.saturating_sub(rx.last) > timeout {
                s.rx = None;
                self.stats.abandoned += 1;
            }
        }

        if tail.start {
            if let Some(rx) = s.rx {
                if rx.transfer_id == tid {
                    return Err(RxReject::Duplicate {
                        transfer_id: tid.get(),
                    });
                }
            }
            if let Some((done, at)) = s.last_done {
                if done == tid && now.saturating_sub(at) <= timeout {
                    return Err(RxReject::Duplicate {
                        transfer_id: tid.get(),
                    });
                }
            }
            if tail.toggle {
                return Err(RxReject::WrongToggle {
                    expected: false,
                    found: true,
                });
            }
            if tail.end {
                if body.len() > acc.max_payload {
                    return Err(RxReject::PayloadTooLong {
                        max: acc.max_payload,
                    });
                }
                if s.rx.take().is_some() {
                    self.stats.abandoned += 1;
                }
                s.last_done = Some((tid, now));
                return Ok(Some(Done {
                    id,
                    transfer_id: tid,
                    timestamp: now,
                    from: Source::Frame,
                }));
            }
            let Some((crc, first)) = body.split_first_chunk::<2>() else {
                return Err(RxReject::ShortStartFrame {
                    len: frame.data().len(),
                });
            };
            if first.is_empty() {
                return Err(RxReject::ShortStartFrame {
                    len: frame.data().len(),
                });
            }
            if first.len() > acc.max_payload {
                return Err(RxReject::PayloadTooLong {
                    max: acc.max_payload,
                });
            }
            if s.rx.is_some() {
                self.stats.abandoned += 1;
            }
            s.buf.clear();
            if s.buf.capacity() < acc.max_payload {
                s.buf.reserve_exact(acc.max_payload);
            }
            s.buf.extend_from_slice(first);
            s.rx = Some(InProgress {
                transfer_id: tid,
                next_toggle: true,
                expected_crc: u16::from_le_bytes(*crc),
                started: now,
                last: now,
            });
            return Ok(None);
        }

        let Some(rx) = s.rx.as_mut() else {
            return Err(RxReject::MissedStart);
        };
        if tid != rx.transfer_id {
            return Err(RxReject::UnexpectedTransferId {
                expected: rx.transfer_id.get(),
                found: tid.get(),
            });
        }
        if tail.toggle != rx.next_toggle {
            return Err(RxReject::WrongToggle {
                expected: rx.next_toggle,
                found: tail.toggle,
            });
        }
        if s.buf.len() + body.len() > acc.max_payload {
            s.rx = None;
            self.stats.abandoned += 1;
            return Err(RxReject::PayloadTooLong {
                max: acc.max_payload,
            });
        }
        s.buf.extend_from_slice(body);
        rx.next_toggle = !rx.next_toggle;
        rx.last = now;
        if !tail.end {
            return Ok(None);
        }
        let expected = rx.expected_crc;
        let started = rx.started;
        s.rx = None;
        let computed = transfer_crc(acc.signature_crc, &s.buf);
        if computed != expected {
            self.stats.abandoned += 1;
            return Err(RxReject::BadCrc { expected, computed });
        }
        s.last_done = Some((tid, now));
        Ok(Some(Done {
            id,
            transfer_id: tid,
            timestamp: started,
            from: Source::Session(idx),
        }))
    }

    fn anonymous(
        &self,
        id: FrameId,
        type_id_low: u8,
        tail: TailByte,
        body: &[u8],
        now: Duration,
    ) -> Result<Option<Done>, RxReject> {
        if !(tail.start && tail.end) {
            return Err(RxReject::AnonymousMultiFrame);
        }
        if tail.toggle {
            return Err(RxReject::WrongToggle {
                expected: false,
                found: true,
            });
        }
        let type_id = u16::from(type_id_low);
        let acc = self
            .accepted
            .iter()
            .find(|a| a.anonymous && a.type_id == type_id)
            .ok_or(RxReject::NotAccepted {
                kind: TransferKind::Message,
                type_id,
            })?;
        if body.len() > acc.max_payload {
            return Err(RxReject::PayloadTooLong {
                max: acc.max_payload,
            });
        }
        Ok(Some(Done {
            id,
            transfer_id: tail.transfer_id,
            timestamp: now,
            from: Source::Frame,
        }))
    }

    fn new_session(&mut self, key: SessionKey, now: Duration) -> Result<usize, RxReject> {
        if self.sessions.len() >= self.config.max_sessions {
            self.expire(now);
            if self.sessions.len() >= self.config.max_sessions {
                return Err(RxReject::SessionTableFull {
                    max: self.config.max_sessions,
                });
            }
        }
        self.sessions.push(Session {
            key,
            last_frame: now,
            rx: None,
            last_done: None,
            buf: Vec::new(),
        });
        Ok(self.sessions.len() - 1)
    }
}

/// Where a completed transfer's payload lives.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// The frame itself (single-frame transfer): all but the tail byte.
    Frame,
    /// A session's buffer.
    Session(usize),
}

/// A completed transfer before its payload is borrowed.
#[derive(Debug, Clone, Copy)]
struct Done {
    id: FrameId,
    transfer_id: TransferId,
    timestamp: Duration,
    from: Source,
}

impl Done {
    fn resolve<'a>(self, frame: &'a CanFrame, sessions: &'a [Session]) -> Transfer<'a> {
        let payload = match self.from {
            // A completed single-frame transfer has at least its tail byte.
            Source::Frame => frame.data().split_last().map_or(&[][..], |(_, b)| b),
            Source::Session(i) => sessions.get(i).map_or(&[][..], |s| s.buf.as_slice()),
        };
        Transfer {
            id: self.id,
            transfer_id: self.transfer_id,
            payload,
            timestamp: self.timestamp,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{ExtendedId, StandardId};
    use crate::dronecan::id::Priority;
    use crate::dronecan::tx::Frames;
    use crate::dronecan::types::{EscStatus, GetNodeInfoRequest, NodeStatus, RawCommand};

    fn node(n: u8) -> NodeId {
        NodeId::new(n).unwrap()
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    fn status_frames(src: u8, tid: u8, s: &EscStatus) -> Vec<CanFrame> {
        let mut buf = [0u8; EscStatus::MAX_BYTES];
        let n = s.encode(&mut buf).unwrap();
        let id = FrameId::message(Priority::DEFAULT, EscStatus::TYPE_ID, node(src));
        Frames::new(
            id,
            TransferId::new(tid).unwrap(),
            EscStatus::SIGNATURE_CRC,
            &buf[..n],
        )
        .unwrap()
        .collect()
    }

    fn reasm() -> Reassembler {
        let mut r = Reassembler::default();
        r.accept::<EscStatus>();
        r.accept::<RawCommand>();
        r.accept::<NodeStatus>();
        r
    }

    fn sample(i: u8) -> EscStatus {
        EscStatus {
            error_count: u32::from(i),
            voltage: 16.0,
            esc_index: i % 32,
            ..Default::default()
        }
    }

    fn feed(r: &mut Reassembler, frames: &[CanFrame], now: Duration) -> Vec<EscStatus> {
        let mut out = Vec::new();
        for f in frames {
            if let Received::Transfer(t) = r.push(f, now) {
                out.push(t.decode::<EscStatus>().unwrap());
            }
        }
        out
    }

    #[test]
    fn multi_frame() {
        let mut r = reasm();
        let frames = status_frames(10, 0, &sample(1));
        assert_eq!(frames.len(), 3);
        assert_eq!(r.push(&frames[0], ms(0)), Received::Pending);
        assert_eq!(r.push(&frames[1], ms(1)), Received::Pending);
        let Received::Transfer(t) = r.push(&frames[2], ms(2)) else {
            panic!()
        };
        assert_eq!(t.timestamp, ms(0));
        assert_eq!(t.id.source(), Some(node(10)));
        assert_eq!(t.decode::<EscStatus>().unwrap(), sample(1));
        assert!(matches!(
            t.decode::<RawCommand>(),
            Err(DsdlError::WrongType { .. })
        ));
    }

    #[test]
    fn duplicates_do_not_repeat_transfers() {
        let mut r = reasm();
        let frames = status_frames(10, 0, &sample(1));
        let doubled: Vec<_> = frames.iter().flat_map(|f| [*f, *f]).collect();
        assert_eq!(feed(&mut r, &doubled, ms(0)), vec![sample(1)]);
        // The whole transfer again, later but within the timeout: a duplicate.
        assert_eq!(feed(&mut r, &frames, ms(500)), vec![]);
        // After the timeout, the same id is a new transfer.
        assert_eq!(feed(&mut r, &frames, ms(3000)), vec![sample(1)]);
    }

    #[test]
    fn lost_middle_frame_loses_the_transfer_only() {
        let mut r = reasm();
        let mut frames = status_frames(10, 0, &sample(1));
        frames.remove(1);
        assert_eq!(feed(&mut r, &frames, ms(0)), vec![]);
        assert_eq!(
            feed(&mut r, &status_frames(10, 1, &sample(2)), ms(10)),
            vec![sample(2)]
        );
    }

    #[test]
    fn interleaved_nodes() {
        let mut r = reasm();
        let a = status_frames(10, 0, &sample(1));
        let b = status_frames(11, 0, &sample(2));
        let mixed = [a[0], b[0], b[1], a[1], a[2], b[2]];
        assert_eq!(feed(&mut r, &mixed, ms(0)), vec![sample(1), sample(2)]);
        assert_eq!(r.session_count(), 2);
    }

    #[test]
    fn bad_crc_is_rejected() {
        let mut r = reasm();
        let mut frames = status_frames(10, 0, &sample(1));
        let mut data = frames[1].data().to_vec();
        data[0] ^= 1;
        frames[1] = CanFrame::new(frames[1].id(), &data).unwrap();
        r.push(&frames[0], ms(0));
        r.push(&frames[1], ms(0));
        assert!(matches!(
            r.push(&frames[2], ms(0)),
            Received::Dropped(RxReject::BadCrc { .. })
        ));
    }

    #[test]
    fn stale_transfer_times_out() {
        let mut r = reasm();
        let frames = status_frames(10, 0, &sample(1));
        r.push(&frames[0], ms(0));
        r.push(&frames[1], ms(0));
        // The last frame comes too late: the transfer was abandoned.
        assert_eq!(
            r.push(&frames[2], ms(2500)),
            Received::Dropped(RxReject::MissedStart)
        );
        assert_eq!(r.stats().abandoned, 1);
        r.expire(ms(5000));
        assert_eq!(r.session_count(), 0);
    }

    #[test]
    fn not_dronecan_and_not_accepted() {
        let mut r = reasm();
        let std = CanFrame::new(StandardId::new(1).unwrap(), &[0xC0]).unwrap();
        assert_eq!(r.push(&std, ms(0)), Received::Dropped(RxReject::StandardId));
        let ext = ExtendedId::new(0x1404060A).unwrap();
        assert_eq!(
            r.push(&CanFrame::new(ext, &[]).unwrap(), ms(0)),
            Received::Dropped(RxReject::NoTailByte)
        );
        let remote = CanFrame::remote(ext, crate::can::Dlc::new(1).unwrap());
        assert_eq!(
            r.push(&remote, ms(0)),
            Received::Dropped(RxReject::RemoteFrame)
        );
        let other = FrameId::message(Priority::DEFAULT, 1100, node(3)).to_raw();
        assert!(matches!(
            r.push(&CanFrame::new(other, &[0, 0xC0]).unwrap(), ms(0)),
            Received::Dropped(RxReject::NotAccepted { type_id: 1100, .. })
        ));
        assert_eq!(r.session_count(), 0);
    }

    #[test]
    fn services_for_other_nodes_are_dropped() {
        let mut r = Reassembler::new(RxConfig {
            local_node: Some(node(5)),
            ..RxConfig::default()
        });
        r.accept::<GetNodeInfoRequest>();
        let to_us = FrameId::service(Priority::DEFAULT, 1, true, node(5), node(9)).to_raw();
        let to_them = FrameId::service(Priority::DEFAULT, 1, true, node(6), node(9)).to_raw();
        assert!(matches!(
            r.push(&CanFrame::new(to_us, &[0xC0]).unwrap(), ms(0)),
            Received::Transfer(_)
        ));
        assert_eq!(
            r.push(&CanFrame::new(to_them, &[0xC0]).unwrap(), ms(0)),
            Received::Dropped(RxReject::NotForUs {
                destination: node(6)
            })
        );
    }

    #[test]
    fn session_table_is_bounded() {
        let mut r = Reassembler::new(RxConfig {
            max_sessions: 4,
            ..RxConfig::default()
        });
        r.accept::<EscStatus>();
        for src in 1..=10u8 {
            let f = status_frames(src, 0, &sample(src));
            let got = r.push(&f[0], ms(0));
            if src <= 4 {
                assert_eq!(got, Received::Pending);
            } else {
                assert_eq!(
                    got,
                    Received::Dropped(RxReject::SessionTableFull { max: 4 })
                );
            }
        }
        assert_eq!(r.session_count(), 4);
        assert!(r.buffered_capacity() <= 4 * EscStatus::MAX_BYTES);
        // Once they are stale, new sessions get in.
        let f = status_frames(20, 0, &sample(20));
        assert_eq!(feed(&mut r, &f, ms(10_000)), vec![sample(20)]);
    }

    #[test]
    fn payload_cap() {
        let mut r = reasm();
        // 20 bytes of payload under the esc.Status id (max 14).
        let id = FrameId::message(Priority::DEFAULT, EscStatus::TYPE_ID, node(10));
        let frames: Vec<_> = Frames::new(id, TransferId::ZERO, EscStatus::SIGNATURE_CRC, &[0; 20])
            .unwrap()
            .collect();
        let mut rejects = Vec::new();
        for f in &frames {
            match r.push(f, ms(0)) {
                Received::Transfer(_) => panic!("over-long transfer delivered"),
                Received::Dropped(why) => rejects.push(why),
                Received::Pending => {}
            }
        }
        assert!(rejects.contains(&RxReject::PayloadTooLong { max: 14 }));
    }

    #[test]
    fn anonymous_frames() {
        let mut r = Reassembler::default();
        r.accept_anonymous::<NodeStatus>();
        let id = FrameId::anonymous(Priority::DEFAULT, NodeStatus::TYPE_ID, 99)
            .unwrap()
            .to_raw();
        let f = CanFrame::new(id, &[1, 2, 0xC3]).unwrap();
        let Received::Transfer(t) = r.push(&f, ms(0)) else {
            panic!()
        };
        assert_eq!(t.payload, &[1, 2]);
        assert!(t.is::<NodeStatus>());
        assert_eq!(
            r.push(&CanFrame::new(id, &[1, 2, 0x83]).unwrap(), ms(0)),
            Received::Dropped(RxReject::AnonymousMultiFrame)
        );
    }
}
