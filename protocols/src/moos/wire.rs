//! MOOS packet framing (`CMOOSCommPkt`, spec §12.3) as a sans-IO framer.
//!
//! ```text
//!  offset  size  field
//!  0       4     packet_len   i32 LE, the whole packet including this 9-byte header
//!  4       4     n_msgs       i32 LE
//!  8       1     compressed   always 0
//!  9       ..    n_msgs messages, each carrying its own length (see message.rs)
//! ```
//! Every TCP exchange in both directions is a packet, except the 32-byte
//! protocol string that opens a connection (see handshake.rs).
//!
//! [`PacketFramer`] holds the bytes read so far and yields [`Frame`]s. Like
//! rust-mavlink's frame decoder (STYLE §5.1) it resyncs one byte at a time: a
//! header that cannot be a packet (length outside `9..=max`, a message count
//! that cannot fit, a non-zero compression flag) costs one skipped byte; a
//! plausible packet whose messages do not decode comes out as
//! [`Frame::Rejected`] with the reason and its raw bytes, and scanning resumes
//! one byte after its start, so a real packet that follows is never lost.

use bytes::{Buf, BufMut, Bytes, BytesMut};

use super::message::{
    len_i32, DataType, DecodeError, Message, MessageRef, MsgType, MIN_MESSAGE_LEN,
};

/// Size of the packet header: length, message count, compression flag.
pub const HEADER_LEN: usize = 9;

/// Largest packet accepted by default (64 MiB): binary variables (images,
/// sonar pings) can be large, but a length beyond this is taken as garbage.
pub const DEFAULT_MAX_PACKET_LEN: usize = 64 << 20;

/// A decoded packet: its messages in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    /// The messages, in wire order.
    pub messages: Vec<Message>,
}

/// One item out of the framer.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    /// A well-formed packet.
    Packet(Packet),
    /// A packet-shaped run of bytes whose content is malformed: skipped, counted.
    Rejected {
        /// Why it was rejected.
        reason: DecodeError,
        /// The candidate packet's bytes.
        raw: Bytes,
    },
}

/// Append a packet holding `messages` to `out`.
pub fn encode_packet(messages: &[Message], out: &mut BytesMut) {
    let mut b = PacketBuilder::new(out);
    for m in messages {
        b.push(m.as_ref());
    }
    b.finish();
}

/// Incremental packet encoder: writes a header placeholder, appends messages,
/// and patches length and count on [`PacketBuilder::finish`].
pub struct PacketBuilder<'a> {
    out: &'a mut BytesMut,
    start: usize,
    count: usize,
}

impl<'a> PacketBuilder<'a> {
    /// Start a packet at the end of `out`.
    pub fn new(out: &'a mut BytesMut) -> PacketBuilder<'a> {
        let start = out.len();
        out.put_bytes(0, HEADER_LEN);
        PacketBuilder {
            out,
            start,
            count: 0,
        }
    }

    /// Append one message.
    pub fn push(&mut self, m: MessageRef<'_>) {
        self.out.reserve(m.encoded_len());
        m.encode(self.out);
        self.count += 1;
    }

    /// Messages appended so far.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Bytes of the packet so far, header included.
    pub fn len(&self) -> usize {
        self.out.len() - self.start
    }

    /// Whether no message was appended yet.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Patch the header; returns the packet's length in bytes.
    pub fn finish(self) -> usize {
        let len = self.out.len() - self.start;
        let s = self.start;
        self.out[s..s + 4].copy_from_slice(&len_i32(len).to_le_bytes());
        self.out[s + 4..s + 8].copy_from_slice(&len_i32(self.count).to_le_bytes());
        self.out[s + 8] = 0;
        len
    }
}

fn read_i32(b: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Check a packet header (at least [`HEADER_LEN`] bytes); returns the packet
/// length and message count.
fn check_header(b: &[u8], max_len: usize) -> Result<(usize, usize), DecodeError> {
    let declared = read_i32(b, 0);
    let len = usize::try_from(declared)
        .ok()
        .filter(|l| (HEADER_LEN..=max_len).contains(l))
        .ok_or(DecodeError::BadPacketLength {
            declared,
            min: HEADER_LEN,
            max: max_len,
        })?;
    let max_count = (len - HEADER_LEN) / MIN_MESSAGE_LEN;
    let count_raw = read_i32(b, 4);
    let count = usize::try_from(count_raw)
        .ok()
        .filter(|&c| c <= max_count && (c > 0 || len == HEADER_LEN))
        .ok_or(DecodeError::BadMessageCount {
            count: count_raw,
            max: max_count,
        })?;
    if b[8] != 0 {
        return Err(DecodeError::Compressed { flag: b[8] });
    }
    Ok((len, count))
}

enum Candidate {
    Implausible,
    NeedMore,
    Header { len: usize, count: usize },
}

/// Judge the bytes at the start of `b` as a packet start with what is
/// buffered: the header fields, then the first message's length and type
/// bytes, so that resyncing rarely waits on a garbage length.
fn candidate(b: &[u8], max_len: usize) -> Candidate {
    if b.len() < 4 {
        return Candidate::NeedMore;
    }
    let declared = read_i32(b, 0);
    if !usize::try_from(declared).is_ok_and(|l| (HEADER_LEN..=max_len).contains(&l)) {
        return Candidate::Implausible;
    }
    if b.len() < HEADER_LEN {
        return Candidate::NeedMore;
    }
    let Ok((len, count)) = check_header(b, max_len) else {
        return Candidate::Implausible;
    };
    if count > 0 {
        if b.len() < HEADER_LEN + 4 {
            return Candidate::NeedMore;
        }
        let first = read_i32(b, HEADER_LEN);
        if !usize::try_from(first).is_ok_and(|l| (MIN_MESSAGE_LEN..=len - HEADER_LEN).contains(&l))
        {
            return Candidate::Implausible;
        }
        if b.len() < HEADER_LEN + 10 {
            return Candidate::NeedMore;
        }
        if MsgType::from_byte(b[HEADER_LEN + 8]).is_none()
            || DataType::from_byte(b[HEADER_LEN + 9]).is_none()
        {
            return Candidate::Implausible;
        }
    }
    Candidate::Header { len, count }
}

/// Decode exactly one whole packet from `bytes` (which must hold nothing else).
pub fn decode_packet(bytes: &[u8], max_len: usize) -> Result<Packet, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Truncated {
            field: "packet header",
            offset: 0,
            needed: HEADER_LEN,
            available: bytes.len(),
        });
    }
    let (len, count) = check_header(bytes, max_len)?;
    if len != bytes.len() {
        return Err(DecodeError::BadPacketLength {
            declared: len_i32(len),
            min: bytes.len(),
            max: bytes.len(),
        });
    }
    decode_body(bytes, count)
}

fn decode_body(packet: &[u8], count: usize) -> Result<Packet, DecodeError> {
    let mut messages = Vec::with_capacity(count);
    let mut at = HEADER_LEN;
    for _ in 0..count {
        let (m, used) = Message::decode(&packet[at..], at)?;
        messages.push(m);
        at += used;
    }
    if at != packet.len() {
        return Err(DecodeError::TrailingBytes {
            offset: at,
            count: packet.len() - at,
        });
    }
    Ok(Packet { messages })
}

fn decode_refs(packet: &[u8], count: usize) -> Result<Vec<MessageRef<'_>>, DecodeError> {
    let mut messages = Vec::with_capacity(count);
    let mut at = HEADER_LEN;
    for _ in 0..count {
        let (m, used) = MessageRef::decode(&packet[at..], at)?;
        messages.push(m);
        at += used;
    }
    if at != packet.len() {
        return Err(DecodeError::TrailingBytes {
            offset: at,
            count: packet.len() - at,
        });
    }
    Ok(messages)
}

/// The sans-IO packet framer: feed bytes, take frames.
#[derive(Debug)]
pub struct PacketFramer {
    buf: BytesMut,
    max_len: usize,
    skipped: u64,
    rejected: u64,
}

impl Default for PacketFramer {
    fn default() -> Self {
        PacketFramer::new()
    }
}

impl PacketFramer {
    /// A framer accepting packets up to [`DEFAULT_MAX_PACKET_LEN`].
    pub fn new() -> PacketFramer {
        PacketFramer::with_max_len(DEFAULT_MAX_PACKET_LEN)
    }

    /// A framer accepting packets up to `max_len` bytes (at least the header).
    pub fn with_max_len(max_len: usize) -> PacketFramer {
        PacketFramer {
            buf: BytesMut::with_capacity(16 * 1024),
            max_len: max_len.max(HEADER_LEN),
            skipped: 0,
            rejected: 0,
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The receive buffer, for reading straight into it (e.g. tokio's
    /// `read_buf`): bytes appended to it are consumed by [`Self::next_frame`].
    pub fn buffer_mut(&mut self) -> &mut BytesMut {
        &mut self.buf
    }

    /// Bytes held and not yet framed.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Bytes skipped while resyncing.
    pub fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Packet candidates rejected as malformed.
    pub fn rejected_packets(&self) -> u64 {
        self.rejected
    }

    /// The next frame, or `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            let (len, count) = match candidate(&self.buf, self.max_len) {
                Candidate::Implausible => {
                    self.skip_one();
                    continue;
                }
                Candidate::NeedMore => return None,
                Candidate::Header { len, count } => (len, count),
            };
            if self.buf.len() < len {
                self.buf.reserve(len - self.buf.len());
                return None;
            }
            return match decode_body(&self.buf[..len], count) {
                Ok(p) => {
                    self.buf.advance(len);
                    Some(Frame::Packet(p))
                }
                Err(reason) => {
                    let raw = Bytes::copy_from_slice(&self.buf[..len]);
                    self.rejected += 1;
                    self.skip_one();
                    Some(Frame::Rejected { reason, raw })
                }
            };
        }
    }

    /// Like [`Self::next_frame`] but without copying: the next packet's
    /// messages are decoded as borrowed [`MessageRef`]s (all of them checked
    /// first, so `f` only sees a well-formed packet) and handed to `f`; its
    /// result is returned. A malformed candidate comes back as
    /// `Err(Frame::Rejected { .. })` and resyncing continues as in
    /// [`Self::next_frame`]. `None` when more bytes are needed.
    pub fn next_packet_with<R>(
        &mut self,
        f: impl FnOnce(&[MessageRef<'_>]) -> R,
    ) -> Option<Result<R, Frame>> {
        loop {
            let (len, count) = match candidate(&self.buf, self.max_len) {
                Candidate::Implausible => {
                    self.skip_one();
                    continue;
                }
                Candidate::NeedMore => return None,
                Candidate::Header { len, count } => (len, count),
            };
            if self.buf.len() < len {
                self.buf.reserve(len - self.buf.len());
                return None;
            }
            let result = match decode_refs(&self.buf[..len], count) {
                Ok(refs) => Ok(f(&refs)),
                Err(reason) => Err(reason),
            };
            return match result {
                Ok(r) => {
                    self.buf.advance(len);
                    Some(Ok(r))
                }
                Err(reason) => {
                    let raw = Bytes::copy_from_slice(&self.buf[..len]);
                    self.rejected += 1;
                    self.skip_one();
                    Some(Err(Frame::Rejected { reason, raw }))
                }
            };
        }
    }

    fn skip_one(&mut self) {
        self.buf.advance(1);
        self.skipped += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::super::message::tests::arb_message;
    use super::*;
    use proptest::prelude::*;

    fn packet_bytes(msgs: &[Message]) -> Vec<u8> {
        let mut b = BytesMut::new();
        encode_packet(msgs, &mut b);
        b.to_vec()
    }

    /// Golden bytes: the handshake welcome of §12.4 (skew 0.25, community
    /// "alpha", hostname "h", server time 100), framed as a one-message packet.
    #[test]
    fn golden_welcome_packet() {
        let mut w = Message::new(MsgType::Welcome, "");
        w.dval = 0.25;
        w.time = 100.0;
        w.sval = Bytes::from_static(b"asynchronous");
        w.source_aux = "hostname=h".into();
        w.community = "alpha".into();
        let got = packet_bytes(std::slice::from_ref(&w));
        let mut msg = Vec::new();
        let mlen: i32 = 54 + 10 + 5 + 12;
        msg.extend_from_slice(&mlen.to_le_bytes());
        msg.extend_from_slice(&(-1i32).to_le_bytes());
        msg.extend_from_slice(b"WD");
        msg.extend_from_slice(&0i32.to_le_bytes());
        msg.extend_from_slice(&10i32.to_le_bytes());
        msg.extend_from_slice(b"hostname=h");
        msg.extend_from_slice(&5i32.to_le_bytes());
        msg.extend_from_slice(b"alpha");
        msg.extend_from_slice(&0i32.to_le_bytes());
        msg.extend_from_slice(&100.0f64.to_le_bytes());
        msg.extend_from_slice(&0.25f64.to_le_bytes());
        msg.extend_from_slice(&(-1.0f64).to_le_bytes());
        msg.extend_from_slice(&12i32.to_le_bytes());
        msg.extend_from_slice(b"asynchronous");
        let mut want = Vec::new();
        want.extend_from_slice(&(9 + mlen).to_le_bytes());
        want.extend_from_slice(&1i32.to_le_bytes());
        want.push(0);
        want.extend_from_slice(&msg);
        assert_eq!(got, want);
        assert_eq!(
            decode_packet(&got, DEFAULT_MAX_PACKET_LEN)
                .unwrap()
                .messages,
            vec![w]
        );
    }

    #[test]
    fn empty_packet_is_nine_bytes() {
        let b = packet_bytes(&[]);
        assert_eq!(b, vec![9, 0, 0, 0, 0, 0, 0, 0, 0]);
        let mut f = PacketFramer::new();
        f.push(&b);
        assert_eq!(
            f.next_frame(),
            Some(Frame::Packet(Packet { messages: vec![] }))
        );
    }

    fn sample() -> Vec<Message> {
        let mut a = Message::notify_double("NAV_X", 12.5, 1000.0);
        a.source = "uSim".into();
        let b = Message::notify_string("DEPLOY", "true", 1000.1);
        let c = Message::notify_binary("IMG", vec![0u8, 255, 9], 1000.2);
        let mut r = Message::new(MsgType::Register, "NAV_Y");
        r.dval = 0.0;
        vec![a, b, c, r]
    }

    #[test]
    fn every_chunk_size() {
        let msgs = sample();
        let mut stream = packet_bytes(&msgs[..2]);
        stream.extend(packet_bytes(&msgs[2..]));
        stream.extend(packet_bytes(&msgs));
        for chunk in 1..=stream.len() {
            let mut f = PacketFramer::new();
            let mut got = Vec::new();
            for c in stream.chunks(chunk) {
                f.push(c);
                while let Some(fr) = f.next_frame() {
                    got.push(fr);
                }
            }
            assert_eq!(got.len(), 3, "chunk {chunk}");
            assert_eq!(f.skipped_bytes(), 0);
            assert_eq!(f.buffered(), 0);
        }
    }

    #[test]
    fn garbage_then_packet_resyncs() {
        let msgs = sample();
        let mut stream = vec![0xffu8, 0xff, 0xff, 0xff, 1, 2, 3];
        stream.extend(packet_bytes(&msgs));
        let mut f = PacketFramer::new();
        f.push(&stream);
        match f.next_frame() {
            Some(Frame::Packet(p)) => assert_eq!(p.messages, msgs),
            other => panic!("{other:?}"),
        }
        assert_eq!(f.skipped_bytes(), 7);
    }

    #[test]
    fn malformed_packet_is_rejected_and_next_kept() {
        let msgs = sample();
        let mut bad = packet_bytes(&msgs[..1]);
        // the src length of the first message: negative
        bad[9 + 10..9 + 14].copy_from_slice(&(-3i32).to_le_bytes());
        let good = packet_bytes(&msgs[1..]);
        let mut stream = bad.clone();
        stream.extend(&good);
        let mut f = PacketFramer::new();
        f.push(&stream);
        let first = f.next_frame();
        assert_eq!(
            first,
            Some(Frame::Rejected {
                reason: DecodeError::NegativeStringLength {
                    field: "src",
                    offset: 19,
                    len: -3
                },
                raw: Bytes::from(bad.clone()),
            })
        );
        let mut packets = Vec::new();
        while let Some(fr) = f.next_frame() {
            if let Frame::Packet(p) = fr {
                packets.push(p);
            }
        }
        assert_eq!(
            packets,
            vec![Packet {
                messages: msgs[1..].to_vec()
            }]
        );
        assert_eq!(f.rejected_packets(), 1);
    }

    #[test]
    fn header_errors_are_precise() {
        let mut b = packet_bytes(&sample());
        b[8] = 1;
        assert_eq!(
            decode_packet(&b, DEFAULT_MAX_PACKET_LEN),
            Err(DecodeError::Compressed { flag: 1 })
        );
        b[8] = 0;
        b[4..8].copy_from_slice(&(-1i32).to_le_bytes());
        assert!(matches!(
            decode_packet(&b, DEFAULT_MAX_PACKET_LEN),
            Err(DecodeError::BadMessageCount { count: -1, .. })
        ));
        b[4..8].copy_from_slice(&3i32.to_le_bytes());
        assert!(matches!(
            decode_packet(&b, DEFAULT_MAX_PACKET_LEN),
            Err(DecodeError::TrailingBytes { .. })
        ));
        assert!(matches!(
            decode_packet(&b, 20),
            Err(DecodeError::BadPacketLength { max: 20, .. })
        ));
    }

    #[test]
    fn data_types_survive() {
        let msgs = sample();
        let b = packet_bytes(&msgs);
        let p = decode_packet(&b, DEFAULT_MAX_PACKET_LEN).unwrap();
        assert_eq!(p.messages[0].data_type, DataType::Double);
        assert_eq!(p.messages[1].sval_str(), Some("true"));
        assert_eq!(&p.messages[2].sval[..], &[0, 255, 9]);
    }

    proptest! {
        #[test]
        fn packet_roundtrip(msgs in prop::collection::vec(arb_message(), 0..6), chunk in 1usize..64) {
            let b = packet_bytes(&msgs);
            prop_assert_eq!(decode_packet(&b, DEFAULT_MAX_PACKET_LEN).unwrap().messages, msgs.clone());
            let mut f = PacketFramer::new();
            let mut got = None;
            for c in b.chunks(chunk) {
                f.push(c);
                if let Some(fr) = f.next_frame() { got = Some(fr); }
            }
            prop_assert_eq!(got, Some(Frame::Packet(Packet { messages: msgs })));
        }

        #[test]
        fn borrowed_path_agrees(prefix in prop::collection::vec(any::<u8>(), 0..20), msgs in prop::collection::vec(arb_message(), 0..4), chunk in 1usize..40) {
            let mut stream = prefix;
            stream.extend(packet_bytes(&msgs));
            let (mut a, mut b) = (PacketFramer::with_max_len(4096), PacketFramer::with_max_len(4096));
            let (mut fa, mut fb) = (Vec::new(), Vec::new());
            for c in stream.chunks(chunk) {
                a.push(c);
                b.push(c);
                while let Some(f) = a.next_frame() { fa.push(f); }
                while let Some(r) = b.next_packet_with(|m| m.iter().map(|x| x.to_owned_message()).collect::<Vec<_>>()) {
                    fb.push(match r { Ok(messages) => Frame::Packet(Packet { messages }), Err(f) => f });
                }
            }
            prop_assert_eq!(fa, fb);
        }

        #[test]
        fn framer_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..400), chunk in 1usize..50) {
            let mut f = PacketFramer::with_max_len(1000);
            for c in bytes.chunks(chunk) {
                f.push(c);
                while f.next_frame().is_some() {}
            }
        }

        #[test]
        fn garbage_prefix_never_hides_packet(prefix in prop::collection::vec(any::<u8>(), 0..40), msgs in prop::collection::vec(arb_message(), 1..3)) {
            // Whatever precedes it, a valid packet is found once the stream is
            // followed by enough bytes to complete any pending candidate.
            let mut stream = prefix;
            let p = packet_bytes(&msgs);
            stream.extend(&p);
            let mut f = PacketFramer::with_max_len(p.len());
            f.push(&stream);
            let mut found = false;
            while let Some(fr) = f.next_frame() {
                if fr == Frame::Packet(Packet { messages: msgs.clone() }) { found = true; }
            }
            prop_assert!(found);
        }
    }
}
