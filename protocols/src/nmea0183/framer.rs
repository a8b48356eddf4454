//! Line framing: bytes in, whole sentence lines out (platforms spec §3, §1a;
//! STYLE §2.1, §5.1).
//!
//! A sans-IO state machine in the shape of rust-mavlink's `FrameDecoder`:
//! bytes go in through [`LineFramer::push`] or, without a copy, through
//! [`LineFramer::spare_capacity_mut`] + [`LineFramer::commit`] (read straight
//! into it); [`LineFramer::next_line`] hands out borrowed lines until it
//! needs more bytes. Chunking does not matter: a line split over any number
//! of pushes comes out the same, and scanning resumes where it stopped, so a
//! byte at a time costs no rescans.
//!
//! ```text
//!  hunting ──'$' or '!'──▶ in line ──CR or LF──▶ Line::Complete, back to hunting
//!     ▲                     │  │
//!     │                     │  └──'$' or '!'──▶ Rejected(Interrupted); the new start
//!     │                     │                   byte begins the next line (never dropped)
//!     │                     └──max_line bytes, no ending──▶ Rejected(Overlong) ──▶ discarding
//!     └──────────CR or LF──────────────────────────────────────────────── discarding ──'$'/'!'──▶ in line
//! ```
//! CRLF, LF and CR line endings are all accepted (the byte after CR is a line
//! ending too, and line endings between lines are not noise). Bytes outside
//! any line are counted as noise; the bytes of an overlong line past what was
//! reported are counted too. Nothing here is ever fatal.

use super::swar::{find_any, find_line_end};
use super::Error;

/// Default longest line, start byte included and line ending excluded. NMEA
/// allows 82 characters; the Heron and others write longer (§1a, §3).
pub const DEFAULT_MAX_LINE: usize = 256;

/// Shortest line limit accepted by [`LineFramer::with_max_line`].
pub const MIN_MAX_LINE: usize = 8;

/// What [`LineFramer::spare_capacity_mut`] makes room for at least.
const READ_CHUNK: usize = 4096;

/// One item out of the framer, borrowing its buffer until the next call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line<'a> {
    /// A line from its start byte to before its line ending.
    Complete(&'a [u8]),
    /// A run of bytes that began like a line but is not one: skipped, counted.
    Rejected {
        /// [`Error::Interrupted`] or [`Error::Overlong`].
        reason: Error,
        /// The bytes from the start byte (at most `max_line + 1` of them).
        raw: &'a [u8],
    },
}

/// Counters of what the framer saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FramerStats {
    /// Complete lines handed out.
    pub lines: u64,
    /// Lines rejected as longer than the limit.
    pub overlong: u64,
    /// Lines cut short by a new start byte.
    pub interrupted: u64,
    /// Bytes outside any line, line endings not included.
    pub noise_bytes: u64,
    /// Bytes of overlong lines dropped after the part that was reported.
    pub overlong_bytes: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Looking for a start byte.
    Hunting,
    /// `buf[start]` is a start byte; `scan` is where to look for its end.
    InLine,
    /// Dropping the rest of an overlong line.
    Discarding,
}

/// The sans-IO line framer.
#[derive(Debug, Clone)]
pub struct LineFramer {
    /// Storage; the data is `buf[start..end]`, `buf[end..]` is spare.
    buf: Vec<u8>,
    start: usize,
    end: usize,
    scan: usize,
    /// Bytes at `start` handed out by the last call, consumed on the next.
    pending: usize,
    state: State,
    max_line: usize,
    stats: FramerStats,
}

impl Default for LineFramer {
    fn default() -> Self {
        LineFramer::new()
    }
}

fn is_eol(b: u8) -> bool {
    b == b'\r' || b == b'\n'
}

impl LineFramer {
    /// A framer with the [`DEFAULT_MAX_LINE`] limit.
    pub fn new() -> LineFramer {
        LineFramer::with_max_line(DEFAULT_MAX_LINE)
    }

    /// A framer whose lines may be up to `max_line` bytes (start byte
    /// included, line ending excluded; at least [`MIN_MAX_LINE`]).
    pub fn with_max_line(max_line: usize) -> LineFramer {
        let max_line = max_line.max(MIN_MAX_LINE);
        LineFramer {
            buf: vec![0; READ_CHUNK + max_line],
            start: 0,
            end: 0,
            scan: 0,
            pending: 0,
            state: State::Hunting,
            max_line,
            stats: FramerStats::default(),
        }
    }

    /// The line limit.
    pub fn max_line(&self) -> usize {
        self.max_line
    }

    /// What the framer has seen so far.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Bytes held that have not been handed out yet.
    pub fn buffered(&self) -> usize {
        self.end - self.start - self.pending
    }

    /// Append received bytes (any amount, any chunking).
    pub fn push(&mut self, bytes: &[u8]) {
        self.reserve(bytes.len());
        self.buf[self.end..self.end + bytes.len()].copy_from_slice(bytes);
        self.end += bytes.len();
    }

    /// Room to read into directly (at least 4 KiB); follow with [`Self::commit`].
    pub fn spare_capacity_mut(&mut self) -> &mut [u8] {
        self.reserve(READ_CHUNK);
        &mut self.buf[self.end..]
    }

    /// Mark `n` bytes written into [`Self::spare_capacity_mut`] as received
    /// (clamped to the room there was).
    pub fn commit(&mut self, n: usize) {
        self.end += n.min(self.buf.len() - self.end);
    }

    /// Tell the framer the stream ended: a last line without a line ending
    /// is then handed out by [`Self::next_line`] like any other.
    pub fn finish(&mut self) {
        self.push(b"\n");
    }

    /// Drop everything buffered (e.g. after a reconnect); counters are kept.
    pub fn clear(&mut self) {
        self.start = 0;
        self.end = 0;
        self.scan = 0;
        self.pending = 0;
        self.state = State::Hunting;
    }

    /// Consume what the last call handed out.
    fn release(&mut self) {
        self.start += self.pending;
        self.pending = 0;
        if self.start == self.end {
            self.start = 0;
            self.end = 0;
            self.scan = 0;
        }
    }

    /// Make room for `n` more bytes after `end`.
    fn reserve(&mut self, n: usize) {
        self.release();
        if self.buf.len() - self.end >= n {
            return;
        }
        if self.start > 0 {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.scan = self.scan.saturating_sub(self.start);
            self.start = 0;
        }
        if self.buf.len() - self.end < n {
            self.buf.resize(self.end + n, 0);
        }
    }

    fn count_noise(&mut self, from: usize, to: usize) {
        let n = self.buf[from..to].iter().filter(|&&b| !is_eol(b)).count();
        self.stats.noise_bytes += n as u64;
    }

    /// The next line, or `None` when more bytes are needed. The line borrows
    /// the framer until the next call.
    pub fn next_line(&mut self) -> Option<Line<'_>> {
        self.release();
        loop {
            match self.state {
                State::Hunting => {
                    // Fast path: the line endings left by the last line, then
                    // the next start byte straight after them.
                    let mut i = self.start;
                    while i < self.end && is_eol(self.buf[i]) {
                        i += 1;
                    }
                    if i < self.end && (self.buf[i] == b'$' || self.buf[i] == b'!') {
                        self.start = i;
                        self.scan = i + 1;
                        self.state = State::InLine;
                        continue;
                    }
                    let found = find_any(&self.buf[self.start..self.end], [b'$', b'!']);
                    match found {
                        Some(i) => {
                            self.count_noise(self.start, self.start + i);
                            self.start += i;
                            self.scan = self.start + 1;
                            self.state = State::InLine;
                        }
                        None => {
                            self.count_noise(self.start, self.end);
                            self.clear_data();
                            return None;
                        }
                    }
                }
                State::InLine => {
                    let limit = self.end.min(self.start + self.max_line + 1);
                    let found = find_line_end(&self.buf[self.scan..limit]);
                    let start = self.start;
                    match found {
                        Some(j) => {
                            let i = self.scan + j;
                            let len = i - start;
                            if is_eol(self.buf[i]) {
                                self.state = State::Hunting;
                                self.pending = len + 1;
                                self.stats.lines += 1;
                                return Some(Line::Complete(&self.buf[start..i]));
                            }
                            // A start byte: it begins the next candidate.
                            self.scan = i + 1;
                            self.pending = len;
                            self.stats.interrupted += 1;
                            return Some(Line::Rejected {
                                reason: Error::Interrupted { len },
                                raw: &self.buf[start..i],
                            });
                        }
                        None if limit == start + self.max_line + 1 => {
                            self.state = State::Discarding;
                            self.pending = limit - start;
                            self.stats.overlong += 1;
                            return Some(Line::Rejected {
                                reason: Error::Overlong { max: self.max_line },
                                raw: &self.buf[start..limit],
                            });
                        }
                        None => {
                            self.scan = limit;
                            return None;
                        }
                    }
                }
                State::Discarding => {
                    let found = find_line_end(&self.buf[self.start..self.end]);
                    match found {
                        Some(i) => {
                            self.stats.overlong_bytes += i as u64;
                            if is_eol(self.buf[self.start + i]) {
                                self.start += i + 1;
                                self.state = State::Hunting;
                            } else {
                                self.start += i;
                                self.scan = self.start + 1;
                                self.state = State::InLine;
                            }
                        }
                        None => {
                            self.stats.overlong_bytes += (self.end - self.start) as u64;
                            self.clear_data();
                            return None;
                        }
                    }
                }
            }
        }
    }

    fn clear_data(&mut self) {
        self.start = 0;
        self.end = 0;
        self.scan = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything the framer hands out for `input` pushed in `chunk`-byte pieces.
    fn frame(input: &[u8], chunk: usize, max: usize) -> (Vec<Result<Vec<u8>, Error>>, FramerStats) {
        let mut f = LineFramer::with_max_line(max);
        let mut got = Vec::new();
        for c in input.chunks(chunk.max(1)) {
            f.push(c);
            while let Some(l) = f.next_line() {
                got.push(match l {
                    Line::Complete(b) => Ok(b.to_vec()),
                    Line::Rejected { reason, .. } => Err(reason),
                });
            }
        }
        (got, f.stats())
    }

    fn ok(s: &str) -> Result<Vec<u8>, Error> {
        Ok(s.as_bytes().to_vec())
    }

    #[test]
    fn line_endings() {
        let input = b"$A*00\r\n$B*00\n$C*00\r$D*00\n\r\n\n$E";
        for chunk in 1..=input.len() {
            let (got, st) = frame(input, chunk, 256);
            assert_eq!(
                got,
                [ok("$A*00"), ok("$B*00"), ok("$C*00"), ok("$D*00")],
                "chunk {chunk}"
            );
            assert_eq!((st.lines, st.noise_bytes), (4, 0));
        }
    }

    #[test]
    fn noise_and_interrupted_lines() {
        let input = b"xx$GPGGA,12$GPHDT,1,T*00\r\n garbage!AI\r\n";
        for chunk in 1..=input.len() {
            let (got, st) = frame(input, chunk, 256);
            assert_eq!(
                got,
                [
                    Err(Error::Interrupted { len: 9 }),
                    ok("$GPHDT,1,T*00"),
                    ok("!AI")
                ],
                "chunk {chunk}"
            );
            assert_eq!((st.noise_bytes, st.interrupted, st.lines), (10, 1, 2));
        }
    }

    #[test]
    fn overlong_lines_are_skipped_not_fatal() {
        let mut input = b"$AB*00\r\n$".to_vec();
        input.extend(std::iter::repeat_n(b'x', 40));
        input.extend_from_slice(b"\r\n$CD*00\r\n$");
        input.extend(std::iter::repeat_n(b'y', 30));
        // A start byte inside an overlong line is never dropped.
        input.extend_from_slice(b"$EF*00\r\n");
        for chunk in 1..=input.len() {
            let (got, st) = frame(&input, chunk, 16);
            assert_eq!(
                got,
                [
                    ok("$AB*00"),
                    Err(Error::Overlong { max: 16 }),
                    ok("$CD*00"),
                    Err(Error::Overlong { max: 16 }),
                    ok("$EF*00")
                ],
                "chunk {chunk}"
            );
            assert_eq!((st.overlong, st.overlong_bytes), (2, 41 - 17 + 31 - 17));
        }
    }

    #[test]
    fn exactly_max_line() {
        let line = format!("${}", "x".repeat(15));
        let (got, _) = frame(format!("{line}\r\n").as_bytes(), 3, 16);
        assert_eq!(got, [ok(&line)]);
        let (got, _) = frame(format!("{line}x\r\n").as_bytes(), 3, 16);
        assert_eq!(got, [Err(Error::Overlong { max: 16 })]);
    }

    #[test]
    fn read_in_place_and_finish() {
        let mut f = LineFramer::new();
        let input = b"$A*00\r\n$B";
        let spare = f.spare_capacity_mut();
        assert!(spare.len() >= 4096);
        spare[..input.len()].copy_from_slice(input);
        f.commit(input.len());
        assert_eq!(f.next_line(), Some(Line::Complete(b"$A*00")));
        assert_eq!(f.next_line(), None);
        assert_eq!(f.buffered(), 2);
        f.finish();
        assert_eq!(f.next_line(), Some(Line::Complete(b"$B")));
        assert_eq!(f.next_line(), None);
        assert_eq!(f.buffered(), 0);
        f.push(b"$C");
        f.clear();
        f.push(b"\n");
        assert_eq!(f.next_line(), None);
    }

    #[test]
    fn large_pushes_grow_then_reuse() {
        let mut f = LineFramer::with_max_line(64);
        let mut big = vec![b'z'; 100_000];
        big.extend_from_slice(b"$OK*00\r\n");
        f.push(&big);
        assert_eq!(f.next_line(), Some(Line::Complete(b"$OK*00")));
        assert_eq!(f.next_line(), None);
        assert_eq!(f.stats().noise_bytes, 100_000);
    }
}
