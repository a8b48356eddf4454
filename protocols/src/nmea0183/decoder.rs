//! The stream decoder: framer, checksum policy and typed sentences together
//! (platforms spec §3; STYLE §2.2).
//!
//! Feed it bytes, take [`Item`]s. A bad line never stops the stream: it
//! comes out as [`Item::Rejected`] with the reason and its bytes, and is
//! counted in [`Stats`] (the GPS driver publishes these counters as device
//! health). The decoder allocates nothing per sentence: items borrow its
//! buffer until the next call.

use super::checksum::ChecksumPolicy;
use super::framer::{Line, LineFramer, DEFAULT_MAX_LINE};
use super::reader::FieldCount;
use super::sentence::Sentence;
use super::Error;

/// Per-device decoding settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// How the `*hh` checksum is treated (default: required).
    pub checksum: ChecksumPolicy,
    /// How strictly typed sentences' field counts are checked (default: strict).
    pub field_count: FieldCount,
    /// Longest line in bytes, start byte included (default 256).
    pub max_line: usize,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            checksum: ChecksumPolicy::Require,
            field_count: FieldCount::Strict,
            max_line: DEFAULT_MAX_LINE,
        }
    }
}

/// One item out of the decoder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Item<'a> {
    /// A sentence that passed every check.
    Sentence(Sentence<'a>),
    /// A line (or line-like run of bytes) that did not: skipped and counted.
    Rejected {
        /// Why.
        reason: Error,
        /// Its bytes, from the start byte, without the line ending.
        raw: &'a [u8],
    },
}

/// What the decoder has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Sentences handed out.
    pub sentences: u64,
    /// Items rejected, for any reason (the sum of the four below).
    pub rejected: u64,
    /// Rejected for the checksum: missing (under `Require`), malformed or wrong.
    pub checksum_errors: u64,
    /// Rejected for content: bad bytes, address, field count or field value.
    pub malformed: u64,
    /// Lines longer than the limit.
    pub overlong: u64,
    /// Lines cut short by a new start byte.
    pub interrupted: u64,
    /// Bytes outside any line (line endings not counted).
    pub noise_bytes: u64,
}

/// The sans-IO NMEA 0183 stream decoder.
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    framer: LineFramer,
    config: Config,
    sentences: u64,
    checksum_errors: u64,
    malformed: u64,
}

impl Decoder {
    /// A decoder with `config`.
    pub fn new(config: Config) -> Decoder {
        Decoder {
            framer: LineFramer::with_max_line(config.max_line),
            config,
            sentences: 0,
            checksum_errors: 0,
            malformed: 0,
        }
    }

    /// The settings in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Append received bytes (any amount, any chunking).
    pub fn push(&mut self, bytes: &[u8]) {
        self.framer.push(bytes);
    }

    /// Room to read into directly; follow with [`Self::commit`].
    pub fn spare_capacity_mut(&mut self) -> &mut [u8] {
        self.framer.spare_capacity_mut()
    }

    /// Mark `n` bytes written into [`Self::spare_capacity_mut`] as received.
    pub fn commit(&mut self, n: usize) {
        self.framer.commit(n);
    }

    /// The stream ended: a last line without a line ending is handed out too.
    pub fn finish(&mut self) {
        self.framer.finish();
    }

    /// Drop everything buffered (after a reconnect); counters are kept.
    pub fn clear(&mut self) {
        self.framer.clear();
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        let f = self.framer.stats();
        Stats {
            sentences: self.sentences,
            rejected: self.checksum_errors + self.malformed + f.overlong + f.interrupted,
            checksum_errors: self.checksum_errors,
            malformed: self.malformed,
            overlong: f.overlong,
            interrupted: f.interrupted,
            noise_bytes: f.noise_bytes,
        }
    }

    /// The next item, or `None` when more bytes are needed. It borrows the
    /// decoder until the next call.
    pub fn next_item(&mut self) -> Option<Item<'_>> {
        let line = self.framer.next_line()?;
        Some(match line {
            Line::Complete(bytes) => {
                match Sentence::parse(bytes, self.config.checksum, self.config.field_count) {
                    Ok(s) => {
                        self.sentences += 1;
                        Item::Sentence(s)
                    }
                    Err(reason) => {
                        if reason.is_checksum() {
                            self.checksum_errors += 1;
                        } else {
                            self.malformed += 1;
                        }
                        Item::Rejected { reason, raw: bytes }
                    }
                }
            }
            Line::Rejected { reason, raw } => Item::Rejected { reason, raw },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::line;
    use super::*;

    fn run(config: Config, input: &[u8]) -> (Vec<String>, Stats) {
        let mut d = Decoder::new(config);
        d.push(input);
        d.finish();
        let mut out = Vec::new();
        while let Some(item) = d.next_item() {
            out.push(match item {
                Item::Sentence(s) => s.kind().to_string(),
                Item::Rejected { reason, .. } => format!("rejected: {reason}"),
            });
        }
        (out, d.stats())
    }

    #[test]
    fn policies_on_one_stream() {
        let mut input = String::new();
        input.push_str(&line("GPHDT,1.0,T"));
        input.push_str("$GPHDT,2.0,T\r\n"); // no checksum
        input.push_str("$GPHDT,3.0,T*00\r\n"); // wrong checksum
        input.push_str(&line("GPHDT,x,T")); // bad field
        input.push_str(&line("GPHDT,4.0")); // short
        input.push_str("$GPHDT,5.0,T"); // last line, no line ending
        let input = input.as_bytes();

        let (got, st) = run(Config::default(), input);
        assert_eq!(got.iter().filter(|s| *s == "HDT").count(), 1, "{got:?}");
        assert_eq!(
            (st.sentences, st.checksum_errors, st.malformed, st.rejected),
            (1, 3, 2, 5)
        );

        let c = Config {
            checksum: ChecksumPolicy::ValidateIfPresent,
            ..Config::default()
        };
        let (_, st) = run(c, input);
        assert_eq!((st.sentences, st.checksum_errors, st.malformed), (3, 1, 2));

        let c = Config {
            checksum: ChecksumPolicy::Ignore,
            field_count: FieldCount::Lenient,
            ..Config::default()
        };
        let (got, st) = run(c, input);
        assert_eq!(
            (st.sentences, st.checksum_errors, st.malformed),
            (5, 0, 1),
            "{got:?}"
        );
        assert_eq!(
            got[3],
            "rejected: HDT: field 1 (heading) is malformed or out of range"
        );
    }

    #[test]
    fn long_lines_and_configured_limit() {
        // Longer than NMEA's 82 characters, as the Heron writes (§1a).
        let long = line(&format!("CPNVG,{}", ["123.456789"; 12].join(",")));
        assert!(long.len() > 82);
        let (got, _) = run(Config::default(), long.as_bytes());
        assert_eq!(got, ["NVG"]);
        let (got, st) = run(
            Config {
                max_line: 82,
                ..Config::default()
            },
            long.as_bytes(),
        );
        assert_eq!(
            got,
            ["rejected: line longer than the 82-byte limit (skipped to its end)"]
        );
        assert_eq!((st.overlong, st.rejected), (1, 1));
    }
}
