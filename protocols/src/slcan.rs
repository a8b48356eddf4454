//! SLCAN, the serial-line CAN protocol of Lawicel CANUSB and CANable-style USB
//! adapters, in both directions (spec §2.5): backseat as a host driving an
//! adapter ([`Command`] out, [`Response`] in), and the simulated adapter twin
//! serving a host such as the kernel's `slcand` or pydronecan's `slcan:` driver
//! ([`Command`] in, [`Response`] out).
//!
//! ```text
//!  host -> adapter (each ends with CR)        adapter -> host
//!  O   open           L  open listen-only     CR        OK
//!  C   close          Sn bitrate S0..S8       BEL 0x07  error (no CR)
//!  sXXYY  SJA1000 BTR0/BTR1                   z CR / Z CR  frame sent (Lawicel)
//!  tIIILDD..  standard frame (3 hex id)       tIIILDD..[TTTT] CR  frame received,
//!  TIIIIIIIILDD..  extended (8 hex id)          TTTT = ms timestamp (Z1), wraps at 60000
//!  rIIIL / RIIIIIIIIL  remote frames          rIIIL.. / RIIIIIIIIL.. likewise
//!  Z0 / Z1  timestamps off / on               Vhhss CR  version (hardware, software)
//!  V version   N serial   F status flags      Nxxxx CR  serial   Fxx CR  status flags
//!  bare CR: no-op (resets the parser)
//!
//!  bitrates  S0 10k  S1 20k  S2 50k  S3 100k  S4 125k  S5 250k  S6 500k  S7 800k  S8 1M
//! ```
//! L is the DLC digit, 0..8; DD.. its data bytes as hex pairs. We write hex in
//! upper case (as the Linux `slcan` driver does) and read either case
//! (pydronecan writes data in lower case).
//!
//! [`ResponseDecoder`] and [`CommandDecoder`] are line framers over a capped
//! buffer: a malformed line comes out as [`Item::Rejected`] with its bytes and
//! decoding carries on at the next CR; a line longer than [`MAX_LINE`] is
//! dropped up to its CR and reported once. The longest valid line is 30 bytes
//! (`T` + 8 + 1 + 16 + 4), so after draining, a decoder holds at most
//! [`MAX_LINE`] bytes. BEL ends a response by itself (adapters send it without
//! CR), so the response decoder treats it as a line end.
//!
//! We write our own rather than use the registry's `slcan` 0.1.3: it is a
//! blocking host-side serial driver, with no adapter side and no sans-IO
//! decoder to test at every chunk size.

use bytes::{Buf, BufMut, Bytes, BytesMut};
use thiserror::Error;

use crate::can::{CanFrame, Dlc, ExtendedId, Id, StandardId};

/// Longest line kept; longer ones are dropped and reported.
pub const MAX_LINE: usize = 64;

const CR: u8 = b'\r';
const LF: u8 = b'\n';
const BEL: u8 = 0x07;

/// Why a line is not valid SLCAN.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SlcanError {
    /// The first character is no command (or response) we know.
    #[error("unknown command {0:?}")]
    Unknown(char),
    /// A character that should be a hex digit is not.
    #[error("bad hex digit at column {at}")]
    BadHex {
        /// Byte offset in the line.
        at: usize,
    },
    /// A standard id above 0x7FF.
    #[error("standard id {0:#x} above 0x7FF")]
    IdOutOfRange(u32),
    /// A DLC digit above 8.
    #[error("DLC {0} above 8")]
    BadDlc(u8),
    /// The line is not as long as its kind (and DLC) require.
    #[error("line of {found} bytes, expected {expected}")]
    BadLength {
        /// Bytes expected (for a frame, without a timestamp).
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// A bitrate code outside S0..S8.
    #[error("bitrate code {0:?} outside S0..S8")]
    BadBitrate(char),
    /// A line longer than [`MAX_LINE`].
    #[error("line longer than {MAX_LINE} bytes")]
    TooLong,
    /// A partial line cut off by BEL.
    #[error("partial line cut off by BEL")]
    Interrupted,
}

/// The standard bitrates `S0`..`S8`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Bitrate {
    /// S0, 10 kbit/s.
    K10,
    /// S1, 20 kbit/s.
    K20,
    /// S2, 50 kbit/s.
    K50,
    /// S3, 100 kbit/s.
    K100,
    /// S4, 125 kbit/s.
    K125,
    /// S5, 250 kbit/s (NMEA 2000).
    K250,
    /// S6, 500 kbit/s (VESC's default).
    K500,
    /// S7, 800 kbit/s.
    K800,
    /// S8, 1 Mbit/s (DroneCAN's usual rate).
    M1,
}

impl Bitrate {
    const ALL: [Bitrate; 9] = [
        Bitrate::K10,
        Bitrate::K20,
        Bitrate::K50,
        Bitrate::K100,
        Bitrate::K125,
        Bitrate::K250,
        Bitrate::K500,
        Bitrate::K800,
        Bitrate::M1,
    ];

    /// The digit after `S`.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The bitrate of code `n` (0..=8).
    pub fn from_code(n: u8) -> Option<Bitrate> {
        Bitrate::ALL.get(usize::from(n)).copied()
    }

    /// Bits per second.
    pub const fn bps(self) -> u32 {
        match self {
            Bitrate::K10 => 10_000,
            Bitrate::K20 => 20_000,
            Bitrate::K50 => 50_000,
            Bitrate::K100 => 100_000,
            Bitrate::K125 => 125_000,
            Bitrate::K250 => 250_000,
            Bitrate::K500 => 500_000,
            Bitrate::K800 => 800_000,
            Bitrate::M1 => 1_000_000,
        }
    }

    /// The code for `bps`, if it is one of the nine.
    pub fn from_bps(bps: u32) -> Option<Bitrate> {
        Bitrate::ALL.into_iter().find(|b| b.bps() == bps)
    }
}

/// What a host sends an adapter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// `O`: open the channel.
    Open,
    /// `L`: open listen-only (no ACKs, no transmission).
    ListenOnly,
    /// `C`: close the channel.
    Close,
    /// `Sn`: set a standard bitrate (channel closed).
    Bitrate(Bitrate),
    /// `sXXYY`: set SJA1000 bit timing registers.
    Btr {
        /// BTR0.
        btr0: u8,
        /// BTR1.
        btr1: u8,
    },
    /// `t`/`T`/`r`/`R`: transmit a frame.
    Transmit(CanFrame),
    /// `Z0`/`Z1`: receive timestamps off/on.
    Timestamps(bool),
    /// `V`: ask for the version.
    Version,
    /// `N`: ask for the serial number.
    SerialNumber,
    /// `F`: ask for (and clear) the status flags.
    StatusFlags,
    /// A bare CR: does nothing but end any partial command.
    Empty,
}

/// What an adapter sends a host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Response {
    /// CR: the command worked.
    Ack,
    /// BEL: the command failed.
    Nack,
    /// `z`/`Z` CR: a standard/extended frame was queued (Lawicel adapters;
    /// CANable firmwares answer CR or nothing).
    TransmitAck {
        /// Whether it answers `T`/`R` (`Z`) rather than `t`/`r` (`z`).
        extended: bool,
    },
    /// A received frame.
    Frame {
        /// The frame.
        frame: CanFrame,
        /// Adapter time in ms (0..60000) when timestamps are on.
        timestamp_ms: Option<u16>,
    },
    /// `Vhhss`: hardware and software version.
    Version {
        /// Hardware version byte.
        hardware: u8,
        /// Software version byte.
        software: u8,
    },
    /// `Nxxxx`: serial number (4 characters).
    SerialNumber([u8; 4]),
    /// `Fxx`: status flags (SJA1000 style: bit 0 RX FIFO full, 1 TX FIFO
    /// full, 2 error warning, 3 data overrun, 5 error passive, 6 arbitration
    /// lost, 7 bus error).
    StatusFlags(u8),
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

fn put_hex(out: &mut impl BufMut, v: u32, digits: u32) {
    for i in (0..digits).rev() {
        out.put_u8(HEX[((v >> (4 * i)) & 0xF) as usize]);
    }
}

fn put_frame(out: &mut impl BufMut, f: &CanFrame) {
    let (kind, id, digits) = match (f.id(), f.is_remote()) {
        (Id::Standard(s), false) => (b't', u32::from(s.as_raw()), 3),
        (Id::Extended(e), false) => (b'T', e.as_raw(), 8),
        (Id::Standard(s), true) => (b'r', u32::from(s.as_raw()), 3),
        (Id::Extended(e), true) => (b'R', e.as_raw(), 8),
    };
    out.put_u8(kind);
    put_hex(out, id, digits);
    out.put_u8(b'0' + f.dlc().get());
    for &b in f.data() {
        put_hex(out, u32::from(b), 2);
    }
}

impl Command {
    /// Append the command's bytes (with its CR).
    pub fn encode(&self, out: &mut impl BufMut) {
        match *self {
            Command::Open => out.put_u8(b'O'),
            Command::ListenOnly => out.put_u8(b'L'),
            Command::Close => out.put_u8(b'C'),
            Command::Bitrate(b) => {
                out.put_u8(b'S');
                out.put_u8(b'0' + b.code());
            }
            Command::Btr { btr0, btr1 } => {
                out.put_u8(b's');
                put_hex(out, u32::from(btr0), 2);
                put_hex(out, u32::from(btr1), 2);
            }
            Command::Transmit(ref f) => put_frame(out, f),
            Command::Timestamps(on) => {
                out.put_u8(b'Z');
                out.put_u8(if on { b'1' } else { b'0' });
            }
            Command::Version => out.put_u8(b'V'),
            Command::SerialNumber => out.put_u8(b'N'),
            Command::StatusFlags => out.put_u8(b'F'),
            Command::Empty => {}
        }
        out.put_u8(CR);
    }

    /// Parse one command line (without its CR).
    pub fn parse(line: &[u8]) -> Result<Command, SlcanError> {
        let Some(&first) = line.first() else {
            return Ok(Command::Empty);
        };
        let single = |c: Command| {
            if line.len() == 1 {
                Ok(c)
            } else {
                Err(SlcanError::BadLength {
                    expected: 1,
                    found: line.len(),
                })
            }
        };
        match first {
            b'O' => single(Command::Open),
            b'L' => single(Command::ListenOnly),
            b'C' => single(Command::Close),
            b'V' => single(Command::Version),
            b'N' => single(Command::SerialNumber),
            b'F' => single(Command::StatusFlags),
            b'S' => {
                expect_len(line, 2)?;
                let d = line[1];
                d.checked_sub(b'0')
                    .and_then(Bitrate::from_code)
                    .map(Command::Bitrate)
                    .ok_or(SlcanError::BadBitrate(char::from(d)))
            }
            b's' => {
                expect_len(line, 5)?;
                Ok(Command::Btr {
                    btr0: hex(line, 1, 2)? as u8,
                    btr1: hex(line, 3, 2)? as u8,
                })
            }
            b'Z' => {
                expect_len(line, 2)?;
                match line[1] {
                    b'0' => Ok(Command::Timestamps(false)),
                    b'1' => Ok(Command::Timestamps(true)),
                    _ => Err(SlcanError::BadHex { at: 1 }),
                }
            }
            b't' | b'T' | b'r' | b'R' => {
                let (frame, ts) = parse_frame(line)?;
                match ts {
                    None => Ok(Command::Transmit(frame)),
                    Some(_) => Err(SlcanError::BadLength {
                        expected: line.len() - 4,
                        found: line.len(),
                    }),
                }
            }
            other => Err(SlcanError::Unknown(char::from(other))),
        }
    }
}

impl Response {
    /// Append the response's bytes (CR-terminated, except BEL).
    pub fn encode(&self, out: &mut impl BufMut) {
        match *self {
            Response::Ack => {}
            Response::Nack => {
                out.put_u8(BEL);
                return;
            }
            Response::TransmitAck { extended } => out.put_u8(if extended { b'Z' } else { b'z' }),
            Response::Frame {
                ref frame,
                timestamp_ms,
            } => {
                put_frame(out, frame);
                if let Some(ts) = timestamp_ms {
                    put_hex(out, u32::from(ts), 4);
                }
            }
            Response::Version { hardware, software } => {
                out.put_u8(b'V');
                put_hex(out, u32::from(hardware), 2);
                put_hex(out, u32::from(software), 2);
            }
            Response::SerialNumber(sn) => {
                out.put_u8(b'N');
                out.put_slice(&sn);
            }
            Response::StatusFlags(f) => {
                out.put_u8(b'F');
                put_hex(out, u32::from(f), 2);
            }
        }
        out.put_u8(CR);
    }

    /// Parse one response line (without its CR; BEL is handled by the
    /// decoder).
    pub fn parse(line: &[u8]) -> Result<Response, SlcanError> {
        let Some(&first) = line.first() else {
            return Ok(Response::Ack);
        };
        match first {
            b'z' | b'Z' => {
                expect_len(line, 1)?;
                Ok(Response::TransmitAck {
                    extended: first == b'Z',
                })
            }
            b't' | b'T' | b'r' | b'R' => {
                let (frame, timestamp_ms) = parse_frame(line)?;
                Ok(Response::Frame {
                    frame,
                    timestamp_ms,
                })
            }
            b'V' => {
                expect_len(line, 5)?;
                Ok(Response::Version {
                    hardware: hex(line, 1, 2)? as u8,
                    software: hex(line, 3, 2)? as u8,
                })
            }
            b'N' => {
                expect_len(line, 5)?;
                let mut sn = [0u8; 4];
                sn.copy_from_slice(&line[1..5]);
                Ok(Response::SerialNumber(sn))
            }
            b'F' => {
                expect_len(line, 3)?;
                Ok(Response::StatusFlags(hex(line, 1, 2)? as u8))
            }
            other => Err(SlcanError::Unknown(char::from(other))),
        }
    }
}

fn expect_len(line: &[u8], expected: usize) -> Result<(), SlcanError> {
    if line.len() == expected {
        Ok(())
    } else {
        Err(SlcanError::BadLength {
            expected,
            found: line.len(),
        })
    }
}

/// `digits` hex digits of `line` from `at` (the caller checked the length).
fn hex(line: &[u8], at: usize, digits: usize) -> Result<u32, SlcanError> {
    let mut v = 0u32;
    for (i, &c) in line[at..at + digits].iter().enumerate() {
        let d = match c {
            b'0'..=b'9' => c - b'0',
            b'A'..=b'F' => c - b'A' + 10,
            b'a'..=b'f' => c - b'a' + 10,
            _ => return Err(SlcanError::BadHex { at: at + i }),
        };
        v = (v << 4) | u32::from(d);
    }
    Ok(v)
}

/// Parse a `t`/`T`/`r`/`R` line; a 4-digit timestamp may follow the data.
fn parse_frame(line: &[u8]) -> Result<(CanFrame, Option<u16>), SlcanError> {
    let kind = line[0];
    let extended = kind == b'T' || kind == b'R';
    let remote = kind == b'r' || kind == b'R';
    let id_digits = if extended { 8 } else { 3 };
    let head = 1 + id_digits + 1;
    if line.len() < head {
        return Err(SlcanError::BadLength {
            expected: head,
            found: line.len(),
        });
    }
    let raw = hex(line, 1, id_digits)?;
    let id: Id = if extended {
        ExtendedId::new(raw)
            .ok_or(SlcanError::IdOutOfRange(raw))?
            .into()
    } else {
        let s = u16::try_from(raw).ok().and_then(StandardId::new);
        s.ok_or(SlcanError::IdOutOfRange(raw))?.into()
    };
    let n = hex(line, head - 1, 1)? as u8;
    let dlc = Dlc::new(n).ok_or(SlcanError::BadDlc(n))?;
    let data_len = if remote { 0 } else { usize::from(n) };
    let body = head + 2 * data_len;
    let timestamp = match line.len().checked_sub(body) {
        Some(0) => None,
        Some(4) => Some(hex(line, body, 4)? as u16),
        _ => {
            return Err(SlcanError::BadLength {
                expected: body,
                found: line.len(),
            })
        }
    };
    let frame = if remote {
        CanFrame::remote(id, dlc)
    } else {
        let mut data = [0u8; 8];
        for (i, b) in data[..data_len].iter_mut().enumerate() {
            *b = hex(line, head + 2 * i, 2)? as u8;
        }
        // data_len <= 8 (checked through Dlc above).
        CanFrame::new(id, &data[..data_len]).ok_or(SlcanError::BadDlc(n))?
    };
    Ok((frame, timestamp))
}

/// One item out of a decoder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Item<T> {
    /// A well-formed line.
    Ok(T),
    /// A malformed line: skipped and counted.
    Rejected {
        /// Why.
        reason: SlcanError,
        /// The line's bytes (at most [`MAX_LINE`]), without its terminator.
        raw: Bytes,
    },
}

/// The capped line buffer under both decoders.
#[derive(Debug, Default)]
struct Lines {
    buf: BytesMut,
    /// Dropping an over-long line up to its terminator; holds its start.
    overlong: Option<Bytes>,
    bel_ends_line: bool,
    rejected: u64,
}

enum Line {
    Text(Bytes),
    Bel,
    TooLong(Bytes),
    Interrupted(Bytes),
}

impl Lines {
    fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    fn next_line(&mut self) -> Option<Line> {
        // A line never starts with LF (the tail of a CR LF pair).
        if self.overlong.is_none() {
            let skip = self.buf.iter().take_while(|&&b| b == LF).count();
            self.buf.advance(skip);
        }
        let end = self
            .buf
            .iter()
            .position(|&b| b == CR || (self.bel_ends_line && b == BEL));
        let Some(end) = end else {
            if self.buf.len() > MAX_LINE {
                if self.overlong.is_none() {
                    self.overlong = Some(Bytes::copy_from_slice(&self.buf[..MAX_LINE]));
                }
                self.buf.clear();
            }
            return None;
        };
        // A BEL ending an over-long or partial line stays for the next call.
        let consumed = end + usize::from(self.buf[end] == CR);
        if let Some(start) = self.overlong.take() {
            self.buf.advance(consumed);
            return Some(Line::TooLong(start));
        }
        if end > MAX_LINE {
            let start = Bytes::copy_from_slice(&self.buf[..MAX_LINE]);
            self.buf.advance(consumed);
            return Some(Line::TooLong(start));
        }
        if self.buf[end] == BEL {
            if end > 0 {
                return Some(Line::Interrupted(self.buf.split_to(end).freeze()));
            }
            self.buf.advance(1);
            return Some(Line::Bel);
        }
        let line = self.buf.split_to(end).freeze();
        self.buf.advance(1);
        Some(Line::Text(line))
    }

    fn next_item<T>(
        &mut self,
        parse: impl Fn(&[u8]) -> Result<T, SlcanError>,
        bel: impl Fn() -> T,
    ) -> Option<Item<T>> {
        let (reason, raw) = match self.next_line()? {
            Line::Text(l) => match parse(&l) {
                Ok(v) => return Some(Item::Ok(v)),
                Err(reason) => (reason, l),
            },
            Line::Bel => return Some(Item::Ok(bel())),
            Line::TooLong(raw) => (SlcanError::TooLong, raw),
            Line::Interrupted(raw) => (SlcanError::Interrupted, raw),
        };
        self.rejected += 1;
        Some(Item::Rejected { reason, raw })
    }
}

/// Host side: decodes what an adapter sends.
#[derive(Debug)]
pub struct ResponseDecoder {
    lines: Lines,
}

impl Default for ResponseDecoder {
    fn default() -> Self {
        ResponseDecoder::new()
    }
}

impl ResponseDecoder {
    /// An empty decoder.
    pub fn new() -> ResponseDecoder {
        ResponseDecoder {
            lines: Lines {
                bel_ends_line: true,
                ..Lines::default()
            },
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.lines.push(bytes);
    }

    /// The next item, or `None` until more bytes arrive.
    pub fn next_item(&mut self) -> Option<Item<Response>> {
        self.lines.next_item(Response::parse, || Response::Nack)
    }

    /// Bytes held (at most [`MAX_LINE`] once drained).
    pub fn buffered(&self) -> usize {
        self.lines.buf.len()
    }

    /// Lines rejected so far.
    pub fn rejected(&self) -> u64 {
        self.lines.rejected
    }
}

/// Adapter side: decodes what a host sends.
#[derive(Debug, Default)]
pub struct CommandDecoder {
    lines: Lines,
}

impl CommandDecoder {
    /// An empty decoder.
    pub fn new() -> CommandDecoder {
        CommandDecoder::default()
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.lines.push(bytes);
    }

    /// The next item, or `None` until more bytes arrive.
    pub fn next_item(&mut self) -> Option<Item<Command>> {
        // BEL never ends a command line, so the fallback is unreachable; an
        // empty command is the harmless choice.
        self.lines.next_item(Command::parse, || Command::Empty)
    }

    /// Bytes held (at most [`MAX_LINE`] once drained).
    pub fn buffered(&self) -> usize {
        self.lines.buf.len()
    }

    /// Lines rejected so far.
    pub fn rejected(&self) -> u64 {
        self.lines.rejected
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ext(raw: u32) -> ExtendedId {
        ExtendedId::new(raw).unwrap()
    }

    fn std_id(raw: u16) -> StandardId {
        StandardId::new(raw).unwrap()
    }

    fn enc_cmd(c: Command) -> Vec<u8> {
        let mut v = Vec::new();
        c.encode(&mut v);
        v
    }

    fn enc_resp(r: Response) -> Vec<u8> {
        let mut v = Vec::new();
        r.encode(&mut v);
        v
    }

    #[test]
    fn spec_lines() {
        // What pydronecan sent for RawCommand (spec §2.5), and the kernel's cansend.
        let raw = CanFrame::new(
            ext(0x1404060A),
            &[0x00, 0x00, 0x01, 0x03, 0x0e, 0x3f, 0xdf, 0xc0],
        )
        .unwrap();
        assert_eq!(
            Command::parse(b"T1404060A8000001030e3fdfc0"),
            Ok(Command::Transmit(raw))
        );
        assert_eq!(
            enc_cmd(Command::Transmit(raw)),
            b"T1404060A8000001030E3FDFC0\r"
        );
        let kernel = CanFrame::new(ext(0x12345678), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
        assert_eq!(enc_cmd(Command::Transmit(kernel)), b"T123456784DEADBEEF\r");
        assert_eq!(
            Command::parse(b"T123456784deadbeef"),
            Ok(Command::Transmit(kernel))
        );
        assert_eq!(enc_cmd(Command::Bitrate(Bitrate::M1)), b"S8\r");
        assert_eq!(enc_cmd(Command::Open), b"O\r");
        assert_eq!(enc_cmd(Command::Close), b"C\r");
        assert_eq!(enc_cmd(Command::ListenOnly), b"L\r");
        assert_eq!(
            enc_cmd(Command::Btr {
                btr0: 0x03,
                btr1: 0x1C
            }),
            b"s031C\r"
        );
        assert_eq!(enc_cmd(Command::Timestamps(true)), b"Z1\r");
        assert_eq!(enc_cmd(Command::Empty), b"\r");
        let std = CanFrame::new(std_id(0x123), &[0x11, 0x22]).unwrap();
        assert_eq!(enc_cmd(Command::Transmit(std)), b"t12321122\r");
        let rtr = CanFrame::remote(std_id(0x7FF), Dlc::new(8).unwrap());
        assert_eq!(enc_cmd(Command::Transmit(rtr)), b"r7FF8\r");
        let rtr = CanFrame::remote(ext(0x1FFFFFFF), Dlc::new(0).unwrap());
        assert_eq!(enc_cmd(Command::Transmit(rtr)), b"R1FFFFFFF0\r");
    }

    #[test]
    fn responses() {
        let f = CanFrame::new(std_id(0x100), &[0xAB]).unwrap();
        assert_eq!(
            enc_resp(Response::Frame {
                frame: f,
                timestamp_ms: Some(0xEA5F)
            }),
            b"t1001ABEA5F\r"
        );
        assert_eq!(
            Response::parse(b"t1001abea5f"),
            Ok(Response::Frame {
                frame: f,
                timestamp_ms: Some(0xEA5F)
            })
        );
        assert_eq!(
            Response::parse(b"t1001AB"),
            Ok(Response::Frame {
                frame: f,
                timestamp_ms: None
            })
        );
        assert_eq!(enc_resp(Response::Nack), b"\x07");
        assert_eq!(enc_resp(Response::Ack), b"\r");
        assert_eq!(enc_resp(Response::TransmitAck { extended: true }), b"Z\r");
        assert_eq!(
            enc_resp(Response::Version {
                hardware: 0x10,
                software: 0x13
            }),
            b"V1013\r"
        );
        assert_eq!(enc_resp(Response::SerialNumber(*b"A123")), b"NA123\r");
        assert_eq!(enc_resp(Response::StatusFlags(0x08)), b"F08\r");
    }

    #[test]
    fn bad_lines() {
        assert_eq!(Command::parse(b"X"), Err(SlcanError::Unknown('X')));
        assert_eq!(Command::parse(b"S9"), Err(SlcanError::BadBitrate('9')));
        assert_eq!(
            Command::parse(b"O1"),
            Err(SlcanError::BadLength {
                expected: 1,
                found: 2
            })
        );
        assert_eq!(
            Command::parse(b"t8001AB"),
            Err(SlcanError::IdOutOfRange(0x800))
        );
        assert_eq!(
            Command::parse(b"T200000000"),
            Err(SlcanError::IdOutOfRange(0x2000_0000))
        );
        assert_eq!(Command::parse(b"t1009"), Err(SlcanError::BadDlc(9)));
        assert_eq!(
            Command::parse(b"t1002AB"),
            Err(SlcanError::BadLength {
                expected: 9,
                found: 7
            })
        );
        assert_eq!(
            Command::parse(b"t10G1AB"),
            Err(SlcanError::BadHex { at: 3 })
        );
        assert_eq!(
            Command::parse(b"t12"),
            Err(SlcanError::BadLength {
                expected: 5,
                found: 3
            })
        );
        // A host does not send timestamps.
        assert!(matches!(
            Command::parse(b"t1001AB1234"),
            Err(SlcanError::BadLength { .. })
        ));
        assert_eq!(Response::parse(b"q"), Err(SlcanError::Unknown('q')));
    }

    #[test]
    fn bitrates() {
        for n in 0..9 {
            let b = Bitrate::from_code(n).unwrap();
            assert_eq!(b.code(), n);
            assert_eq!(Bitrate::from_bps(b.bps()), Some(b));
        }
        assert_eq!(Bitrate::from_code(9), None);
        assert_eq!(Bitrate::from_bps(1_000_000), Some(Bitrate::M1));
    }

    fn drain_responses(d: &mut ResponseDecoder) -> Vec<Item<Response>> {
        std::iter::from_fn(|| d.next_item()).collect()
    }

    #[test]
    fn response_stream_with_bel_and_crlf() {
        let mut d = ResponseDecoder::new();
        d.push(b"\r\x07z\r\nt1001AB\rt1\x07junk\rV1013\r");
        let items = drain_responses(&mut d);
        assert_eq!(items[0], Item::Ok(Response::Ack));
        assert_eq!(items[1], Item::Ok(Response::Nack));
        assert_eq!(
            items[2],
            Item::Ok(Response::TransmitAck { extended: false })
        );
        assert!(matches!(items[3], Item::Ok(Response::Frame { .. })));
        assert_eq!(
            items[4],
            Item::Rejected {
                reason: SlcanError::Interrupted,
                raw: Bytes::from_static(b"t1")
            }
        );
        assert_eq!(items[5], Item::Ok(Response::Nack));
        assert!(matches!(
            items[6],
            Item::Rejected {
                reason: SlcanError::Unknown('j'),
                ..
            }
        ));
        assert_eq!(
            items[7],
            Item::Ok(Response::Version {
                hardware: 0x10,
                software: 0x13
            })
        );
        assert_eq!(items.len(), 8);
        assert_eq!(d.rejected(), 2);
    }

    #[test]
    fn overlong_lines_are_dropped_once() {
        let mut d = CommandDecoder::new();
        let long = vec![b'T'; 1000];
        for chunk in long.chunks(7) {
            d.push(chunk);
            assert!(d.next_item().is_none());
            assert!(d.buffered() <= MAX_LINE + 7);
        }
        d.push(b"\rO\r");
        assert!(
            matches!(d.next_item(), Some(Item::Rejected { reason: SlcanError::TooLong, raw }) if raw.len() == MAX_LINE)
        );
        assert_eq!(d.next_item(), Some(Item::Ok(Command::Open)));
        assert_eq!(d.next_item(), None);
        // A long line that arrives in one piece, CR included.
        let mut one = vec![b'x'; 200];
        one.extend_from_slice(b"\rC\r");
        d.push(&one);
        assert!(matches!(
            d.next_item(),
            Some(Item::Rejected {
                reason: SlcanError::TooLong,
                ..
            })
        ));
        assert_eq!(d.next_item(), Some(Item::Ok(Command::Close)));
    }

    fn frame() -> impl Strategy<Value = CanFrame> {
        (
            any::<bool>(),
            any::<bool>(),
            0u32..0x2000_0000,
            proptest::collection::vec(any::<u8>(), 0..=8),
        )
            .prop_map(|(e, r, id, data)| {
                let id: Id = if e {
                    ext(id).into()
                } else {
                    std_id((id & 0x7FF) as u16).into()
                };
                if r {
                    CanFrame::remote(id, Dlc::new(data.len() as u8).unwrap())
                } else {
                    CanFrame::new(id, &data).unwrap()
                }
            })
    }

    fn command() -> impl Strategy<Value = Command> {
        prop_oneof![
            Just(Command::Open),
            Just(Command::ListenOnly),
            Just(Command::Close),
            (0u8..9).prop_map(|n| Command::Bitrate(Bitrate::from_code(n).unwrap())),
            (any::<u8>(), any::<u8>()).prop_map(|(btr0, btr1)| Command::Btr { btr0, btr1 }),
            frame().prop_map(Command::Transmit),
            any::<bool>().prop_map(Command::Timestamps),
            Just(Command::Version),
            Just(Command::SerialNumber),
            Just(Command::StatusFlags),
            Just(Command::Empty),
        ]
    }

    fn response() -> impl Strategy<Value = Response> {
        prop_oneof![
            Just(Response::Ack),
            Just(Response::Nack),
            any::<bool>().prop_map(|extended| Response::TransmitAck { extended }),
            (frame(), proptest::option::of(any::<u16>())).prop_map(|(frame, timestamp_ms)| {
                Response::Frame {
                    frame,
                    timestamp_ms,
                }
            }),
            (any::<u8>(), any::<u8>())
                .prop_map(|(hardware, software)| Response::Version { hardware, software }),
            proptest::array::uniform4(proptest::sample::select(b"0123456789ABCDEFXYZ".to_vec()))
                .prop_map(Response::SerialNumber),
            any::<u8>().prop_map(Response::StatusFlags),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x51C4),
            ..ProptestConfig::default()
        })]
        /// Commands round-trip through the adapter-side decoder at every chunk size.
        #[test]
        fn commands_every_chunk_size(cmds in proptest::collection::vec(command(), 0..12)) {
            let mut bytes = Vec::new();
            for c in &cmds {
                c.encode(&mut bytes);
            }
            for chunk in 1..=bytes.len().max(1) {
                let mut d = CommandDecoder::new();
                let mut got = Vec::new();
                for piece in bytes.chunks(chunk) {
                    d.push(piece);
                    while let Some(item) = d.next_item() {
                        got.push(item);
                    }
                }
                let want: Vec<_> = cmds.iter().map(|c| Item::Ok(*c)).collect();
                prop_assert_eq!(&got, &want, "chunk size {}", chunk);
                prop_assert_eq!(d.buffered(), 0);
            }
        }

        /// Responses round-trip through the host-side decoder at every chunk size.
        #[test]
        fn responses_every_chunk_size(resps in proptest::collection::vec(response(), 0..12)) {
            let mut bytes = Vec::new();
            for r in &resps {
                r.encode(&mut bytes);
            }
            for chunk in 1..=bytes.len().max(1) {
                let mut d = ResponseDecoder::new();
                let mut got = Vec::new();
                for piece in bytes.chunks(chunk) {
                    d.push(piece);
                    while let Some(item) = d.next_item() {
                        got.push(item);
                    }
                }
                let want: Vec<_> = resps.iter().map(|r| Item::Ok(*r)).collect();
                prop_assert_eq!(&got, &want, "chunk size {}", chunk);
            }
        }

        /// After garbage and a CR, a valid line still decodes; the buffer stays capped.
        #[test]
        fn resyncs_after_garbage(garbage in proptest::collection::vec(any::<u8>(), 0..300), cmd in command(), chunk in 1usize..40) {
            let mut bytes = garbage.clone();
            bytes.push(CR);
            cmd.encode(&mut bytes);
            let mut d = CommandDecoder::new();
            let mut got = Vec::new();
            for piece in bytes.chunks(chunk) {
                d.push(piece);
                while let Some(item) = d.next_item() {
                    got.push(item);
                }
                prop_assert!(d.buffered() <= MAX_LINE);
            }
            prop_assert_eq!(got.last(), Some(&Item::Ok(cmd)));
            let mut r = ResponseDecoder::new();
            r.push(&bytes);
            while r.next_item().is_some() {}
            prop_assert!(r.buffered() <= MAX_LINE);
        }
    }
}
