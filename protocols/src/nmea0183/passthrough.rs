//! Sentences passed through uninterpreted: proprietary `$P…` ones and
//! standard ones without a typed decoder (platforms spec §3, §1a).
//!
//! ```text
//! $PYDIR,10.0,-20.0*78      Proprietary { key: "PYDIR", fields: "10.0", "-20.0" }
//! $CPNVG,120000.5,…*hh      Unknown { talker: CP, kind: "NVG", fields: … }
//! !AIVDM,1,1,,A,…*hh        Unknown { start: '!', talker: AI, kind: "VDM", … }
//! ```
//! Both borrow the line: the key, type and fields are `&str` slices of it.
//! The front-seat codecs read the Heron's `$CPxxx` (standard-shaped, with an
//! unknown type) and the back-seat `$PYxxx` (proprietary) from these.

use super::raw::{ascii, check_address, Fields, RawSentence};
use super::talker::Talker;
use super::writer::{check_text, SentenceWriter};
use super::Error;

/// A proprietary sentence: `$P` and a maker's key, then any fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Proprietary<'a> {
    key: &'a [u8],
    data: Option<&'a [u8]>,
}

impl<'a> Proprietary<'a> {
    /// A proprietary sentence to write: `key` is the whole address (`PYDIR`,
    /// starting with `P`), `data` the fields joined by commas (`None`: no
    /// fields at all).
    pub fn new(key: &'a str, data: Option<&'a str>) -> Result<Proprietary<'a>, Error> {
        if !key.starts_with('P') || check_address(key.as_bytes()).is_err() {
            return Err(Error::BadText {
                what: "key",
                offset: 0,
            });
        }
        if let Some(d) = data {
            check_text(d, "data", true)?;
        }
        Ok(Proprietary {
            key: key.as_bytes(),
            data: data.map(str::as_bytes),
        })
    }

    pub(crate) fn from_raw(raw: &RawSentence<'a>) -> Proprietary<'a> {
        Proprietary {
            key: raw.address_bytes(),
            data: raw.data_bytes(),
        }
    }

    /// The address, `P` included (`"PYDIR"`, `"PUBX"`, `"PGRMZ"`).
    pub fn key(&self) -> &'a str {
        ascii(self.key)
    }

    /// The fields, borrowed.
    pub fn fields(&self) -> Fields<'a> {
        Fields::new(self.data())
    }

    /// The fields' text, commas included.
    pub fn data(&self) -> Option<&'a str> {
        self.data.map(ascii)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        finish_with(SentenceWriter::begin(out, b'$', &[self.key]), self.data);
    }
}

/// A standard-shaped sentence with no typed decoder here (GSV, GLL, the
/// Heron's `$CPNVG`, AIS `!AIVDM`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unknown<'a> {
    start: u8,
    talker: Talker,
    kind: &'a [u8],
    data: Option<&'a [u8]>,
}

impl<'a> Unknown<'a> {
    /// A sentence to write: start byte `$` or `!`, talker, type (one or more
    /// upper-case letters or digits), fields joined by commas.
    pub fn new(
        start: u8,
        talker: Talker,
        kind: &'a str,
        data: Option<&'a str>,
    ) -> Result<Unknown<'a>, Error> {
        if start != b'$' && start != b'!' {
            return Err(Error::NoStartByte);
        }
        let len_ok = !kind.is_empty() && kind.len() + 2 <= super::raw::MAX_ADDRESS_LEN;
        if !len_ok || !kind.bytes().all(super::talker::is_address_byte) {
            return Err(Error::BadText {
                what: "kind",
                offset: 0,
            });
        }
        if let Some(d) = data {
            check_text(d, "data", true)?;
        }
        Ok(Unknown {
            start,
            talker,
            kind: kind.as_bytes(),
            data: data.map(str::as_bytes),
        })
    }

    /// From a parsed line (the caller checked it is not proprietary).
    pub(crate) fn from_raw(raw: &RawSentence<'a>, talker: Talker) -> Unknown<'a> {
        Unknown {
            start: raw.start(),
            talker,
            kind: raw.kind_bytes(),
            data: raw.data_bytes(),
        }
    }

    /// `b'$'`, or `b'!'` for encapsulated data.
    pub fn start(&self) -> u8 {
        self.start
    }

    /// The talker.
    pub fn talker(&self) -> Talker {
        self.talker
    }

    /// The sentence type after the talker (`"GSV"`, `"NVG"`, `"TIME"`).
    pub fn kind(&self) -> &'a str {
        ascii(self.kind)
    }

    /// The fields, borrowed.
    pub fn fields(&self) -> Fields<'a> {
        Fields::new(self.data())
    }

    /// The fields' text, commas included.
    pub fn data(&self) -> Option<&'a str> {
        self.data.map(ascii)
    }

    /// Append the sentence (checksum and CRLF included).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let w = SentenceWriter::begin(out, self.start, &[self.talker.as_bytes(), self.kind]);
        finish_with(w, self.data);
    }
}

fn finish_with(mut w: SentenceWriter<'_>, data: Option<&[u8]>) {
    // Addresses and data were checked on construction (or came from a
    // checked line), so they are written as they are.
    if let Some(d) = data {
        w.raw_fields(d);
    }
    w.finish();
}

#[cfg(test)]
mod tests {
    use super::super::testutil::{decode, encode, line};
    use super::super::Sentence;
    use super::*;

    #[test]
    fn proprietary() {
        let Sentence::Proprietary(p) = decode("$PYDIR,10.0,-20.0*78") else {
            panic!("not P")
        };
        assert_eq!(p.key(), "PYDIR");
        assert_eq!(p.fields().collect::<Vec<_>>(), ["10.0", "-20.0"]);
        assert_eq!(
            encode(&Sentence::Proprietary(p)),
            "$PYDIR,10.0,-20.0*78\r\n"
        );
        let Sentence::Proprietary(p) = decode(&line("PUBX,00,081350.00,4717.113210,N")) else {
            panic!("not P")
        };
        assert_eq!((p.key(), p.fields().count()), ("PUBX", 4));
        let Sentence::Proprietary(p) = decode(&line("PGRMT")) else {
            panic!("not P")
        };
        assert_eq!((p.data(), p.fields().count()), (None, 0));
        let made = Proprietary::new("PYDIR", Some("1,2")).unwrap();
        assert_eq!(encode(&Sentence::Proprietary(made)), line("PYDIR,1,2"));
        assert!(Proprietary::new("YDIR", None).is_err());
        assert!(Proprietary::new("PYDIR", Some("1*2")).is_err());
        assert!(Proprietary::new("PYDIR", Some("1\r\n")).is_err());
    }

    #[test]
    fn unknown() {
        // The Heron's navigation sentence, with its unpadded longitude (§1a).
        let s = line("CPNVG,120000.5,4221.2,N,7105.28,W,1,,,91.5,0.2,-1.1,120000.4");
        let Sentence::Unknown(u) = decode(&s) else {
            panic!("not unknown")
        };
        assert_eq!((u.talker(), u.kind(), u.start()), (Talker::CP, "NVG", b'$'));
        assert_eq!(u.fields().nth(3), Some("7105.28"));
        assert_eq!(encode(&Sentence::Unknown(u)), s);
        let s = line("CPTIME,120000.5");
        let Sentence::Unknown(u) = decode(&s) else {
            panic!("not unknown")
        };
        assert_eq!(u.kind(), "TIME");
        // The checksum does not cover the start byte, so swapping it keeps it valid.
        let s = line("AIVDM,1,1,,A,13aG?N0P000,0").replacen('$', "!", 1);
        let Sentence::Unknown(u) = decode(&s) else {
            panic!("not unknown")
        };
        assert_eq!(
            (u.start(), u.talker().as_str(), u.kind()),
            (b'!', "AI", "VDM")
        );
        assert_eq!(encode(&Sentence::Unknown(u)), s);
        let made = Unknown::new(b'$', Talker::GP, "GSV", Some("1,1,00")).unwrap();
        assert_eq!(encode(&Sentence::Unknown(made)), line("GPGSV,1,1,00"));
        assert!(Unknown::new(b'$', Talker::GP, "", None).is_err());
        assert!(Unknown::new(b'$', Talker::GP, "gsv", None).is_err());
        assert!(Unknown::new(b'#', Talker::GP, "GSV", None).is_err());
    }
}
