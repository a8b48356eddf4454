//! One framed line split into start byte, address, fields and checksum,
//! borrowed from the line (platforms spec §3).
//!
//! ```text
//!   $GPHDT,274.07,T*03
//!   ^^    ^         ^^
//!   |address        checksum: XOR of the bytes between '$' and '*'
//!   start byte      fields: everything between the address's comma and '*'
//! ```
//! A line is checked once, in one pass that computes the checksum, finds `*`
//! and rejects any byte that is not printable ASCII; after that the address
//! and fields are `&str` slices of the line, so nothing is copied or
//! allocated per sentence.

use super::checksum::{parse_hex2, ChecksumPolicy};
use super::swar::checksum_and_check;
use super::talker::{is_address_byte, Talker};
use super::Error;

/// Longest address accepted (a talker or `P` plus a key).
pub const MAX_ADDRESS_LEN: usize = 16;

/// A line taken apart but not yet interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawSentence<'a> {
    start: u8,
    address: &'a [u8],
    data: Option<&'a [u8]>,
    checksum: Option<u8>,
}

impl<'a> RawSentence<'a> {
    /// Take apart one line (from its start byte to before its line ending),
    /// checking the checksum as `policy` says.
    pub fn parse(line: &'a [u8], policy: ChecksumPolicy) -> Result<RawSentence<'a>, Error> {
        let (&start, body) = line.split_first().ok_or(Error::NoStartByte)?;
        if start != b'$' && start != b'!' {
            return Err(Error::NoStartByte);
        }
        // Fast path: the checksum field is where it nearly always is, and
        // every byte before it is clean; otherwise the exact byte-wise path
        // finds the first '*' and names the first bad byte.
        let n = body.len();
        let star = if n >= 3 && body[n - 3] == b'*' {
            n - 3
        } else {
            n
        };
        let (sum, clean) = checksum_and_check(&body[..star]);
        if !clean || (star == n && body.contains(&b'*')) {
            return Self::parse_exact(start, body, policy);
        }
        Self::finish(start, &body[..star], body.get(star + 1..), sum, policy)
    }

    #[cold]
    fn parse_exact(
        start: u8,
        body: &'a [u8],
        policy: ChecksumPolicy,
    ) -> Result<RawSentence<'a>, Error> {
        let mut sum = 0u8;
        let mut star = body.len();
        for (i, &b) in body.iter().enumerate() {
            if b == b'*' {
                star = i;
                break;
            }
            if !(0x20..=0x7e).contains(&b) || b == b'$' || b == b'!' {
                return Err(Error::BadByte {
                    offset: i + 1,
                    byte: b,
                });
            }
            sum ^= b;
        }
        Self::finish(start, &body[..star], body.get(star + 1..), sum, policy)
    }

    fn finish(
        start: u8,
        payload: &'a [u8],
        tail: Option<&'a [u8]>,
        sum: u8,
        policy: ChecksumPolicy,
    ) -> Result<RawSentence<'a>, Error> {
        let checksum = match (tail, policy) {
            (None, ChecksumPolicy::Require) => return Err(Error::MissingChecksum),
            (None, _) => None,
            (Some(t), ChecksumPolicy::Ignore) => parse_hex2(t),
            (Some(t), _) => {
                let found = parse_hex2(t).ok_or(Error::MalformedChecksum)?;
                if found != sum {
                    return Err(Error::ChecksumMismatch {
                        calculated: sum,
                        found,
                    });
                }
                Some(found)
            }
        };
        // Nearly every address is five letters: then the comma after them is
        // the first, and checking those five bytes checks the address.
        let (address, data) = match payload.get(5) {
            Some(b',') if payload[..5].iter().all(|&c| is_address_byte(c)) => {
                (&payload[..5], Some(&payload[6..]))
            }
            _ => {
                let head = &payload[..payload.len().min(MAX_ADDRESS_LEN + 1)];
                let (address, data) = match head.iter().position(|&b| b == b',') {
                    Some(i) => (&payload[..i], Some(&payload[i + 1..])),
                    None => (payload, None),
                };
                check_address(address)?;
                (address, data)
            }
        };
        Ok(RawSentence {
            start,
            address,
            data,
            checksum,
        })
    }

    /// `b'$'`, or `b'!'` for encapsulated data (AIS).
    pub fn start(&self) -> u8 {
        self.start
    }

    /// The address field: talker and type (`GPGGA`), or `P` and a key (`PYDIR`).
    pub fn address(&self) -> &'a str {
        ascii(self.address)
    }

    /// The address field's bytes.
    pub fn address_bytes(&self) -> &'a [u8] {
        self.address
    }

    /// Whether the address is proprietary (`$P…`).
    pub fn is_proprietary(&self) -> bool {
        self.address.first() == Some(&b'P')
    }

    /// The talker of a standard sentence (`None` if proprietary).
    pub fn talker(&self) -> Option<Talker> {
        match self.address {
            // A parsed address was checked (upper-case letters or digits,
            // three or more of them unless proprietary), so it is a talker.
            [a, b, _, ..] if *a != b'P' => Some(Talker::from_checked([*a, *b])),
            _ => None,
        }
    }

    /// The sentence type after the talker (`"GGA"`; the whole key after `P`
    /// for a proprietary sentence).
    pub fn kind(&self) -> &'a str {
        ascii(self.kind_bytes())
    }

    /// The sentence type's bytes.
    pub fn kind_bytes(&self) -> &'a [u8] {
        let skip = if self.is_proprietary() { 1 } else { 2 };
        self.address.get(skip..).unwrap_or_default()
    }

    /// The text of the fields, `None` if the address had no comma after it.
    pub fn data(&self) -> Option<&'a str> {
        self.data.map(ascii)
    }

    /// The fields' bytes.
    pub fn data_bytes(&self) -> Option<&'a [u8]> {
        self.data
    }

    /// The fields, borrowed.
    pub fn fields(&self) -> Fields<'a> {
        Fields { rest: self.data() }
    }

    /// The checksum on the line, when there was a well-formed one.
    pub fn checksum(&self) -> Option<u8> {
        self.checksum
    }
}

/// Bytes already checked to be printable ASCII, as text.
pub(crate) fn ascii(b: &[u8]) -> &str {
    // Every byte of a parsed line was checked to be printable ASCII, and
    // the encoders' inputs were checked on construction, so this is never "".
    std::str::from_utf8(b).unwrap_or_default()
}

/// Check an address: 2–16 upper-case letters or digits, at least 3 unless proprietary.
pub(crate) fn check_address(b: &[u8]) -> Result<(), Error> {
    let min = if b.first() == Some(&b'P') { 2 } else { 3 };
    if b.len() < min || b.len() > MAX_ADDRESS_LEN || !b.iter().all(|&c| is_address_byte(c)) {
        return Err(Error::BadAddress);
    }
    Ok(())
}

/// The comma-separated fields of a sentence, borrowed from the line.
///
/// Compares equal when the field text is equal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fields<'a> {
    rest: Option<&'a str>,
}

impl<'a> Fields<'a> {
    /// Fields of the text between an address's comma and `*` (`None`: no fields).
    pub(crate) fn new(data: Option<&'a str>) -> Fields<'a> {
        Fields { rest: data }
    }

    /// The remaining fields' text, commas included.
    pub fn as_str(&self) -> Option<&'a str> {
        self.rest
    }

    /// Number of fields left (cheaper than `count()` on a clone).
    pub fn remaining(&self) -> usize {
        self.rest
            .map_or(0, |r| 1 + r.bytes().filter(|&b| b == b',').count())
    }
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a str;

    fn next(&mut self) -> Option<&'a str> {
        let r = self.rest?;
        match r.as_bytes().iter().position(|&b| b == b',') {
            Some(i) => {
                self.rest = Some(&r[i + 1..]);
                Some(&r[..i])
            }
            None => {
                self.rest = None;
                Some(r)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str, policy: ChecksumPolicy) -> Result<RawSentence<'_>, Error> {
        RawSentence::parse(s.as_bytes(), policy)
    }

    #[test]
    fn splits() {
        let r = p("$GPHDT,274.07,T*03", ChecksumPolicy::Require).unwrap();
        assert_eq!(r.address(), "GPHDT");
        assert_eq!(r.talker(), Some(Talker::GP));
        assert_eq!(r.kind(), "HDT");
        assert_eq!(r.checksum(), Some(0x03));
        assert_eq!(r.fields().collect::<Vec<_>>(), ["274.07", "T"]);
        assert_eq!(r.fields().remaining(), 2);
        let r = p("$PYDIR,10,-20.5", ChecksumPolicy::ValidateIfPresent).unwrap();
        assert!(r.is_proprietary());
        assert_eq!((r.talker(), r.kind()), (None, "YDIR"));
        assert_eq!(r.fields().collect::<Vec<_>>(), ["10", "-20.5"]);
        let r = p("$GPXYZ*4C", ChecksumPolicy::Require).unwrap();
        assert_eq!((r.data(), r.fields().remaining()), (None, 0));
        let r = p("$GPXYZ,*60", ChecksumPolicy::Require).unwrap();
        assert_eq!(r.fields().collect::<Vec<_>>(), [""]);
        let r = p("!AIVDM,1,1,,A,13aG?N0P000,0*00", ChecksumPolicy::Ignore).unwrap();
        assert_eq!((r.start(), r.address()), (b'!', "AIVDM"));
    }

    #[test]
    fn checksum_policies() {
        use ChecksumPolicy::*;
        let good = "$GPHDT,274.07,T*03";
        let bad = "$GPHDT,274.07,T*04";
        let none = "$GPHDT,274.07,T";
        let junk = "$GPHDT,274.07,T*0";
        assert!(p(good, Require).is_ok());
        assert_eq!(
            p(bad, Require),
            Err(Error::ChecksumMismatch {
                calculated: 0x03,
                found: 0x04
            })
        );
        assert_eq!(p(none, Require), Err(Error::MissingChecksum));
        assert_eq!(p(junk, Require), Err(Error::MalformedChecksum));
        assert!(p(good, ValidateIfPresent).is_ok());
        assert!(p(bad, ValidateIfPresent).is_err());
        assert_eq!(p(none, ValidateIfPresent).unwrap().checksum(), None);
        assert_eq!(p(junk, ValidateIfPresent), Err(Error::MalformedChecksum));
        assert_eq!(
            p("$GPHDT,274.07,T*03x", ValidateIfPresent),
            Err(Error::MalformedChecksum)
        );
        assert!(p(good, Ignore).is_ok());
        assert_eq!(p(bad, Ignore).unwrap().checksum(), Some(0x04));
        assert!(p(none, Ignore).is_ok());
        assert_eq!(p(junk, Ignore).unwrap().checksum(), None);
        // Lower-case hex is accepted.
        assert!(p("$GPXYZ*4c", Require).is_ok() && p("$PABC*10", Require).is_ok());
    }

    #[test]
    fn rejects() {
        use ChecksumPolicy::Ignore;
        assert_eq!(p("", Ignore), Err(Error::NoStartByte));
        assert_eq!(p("GPHDT,1", Ignore), Err(Error::NoStartByte));
        assert_eq!(
            p("$GPHDT,1\t", Ignore),
            Err(Error::BadByte {
                offset: 8,
                byte: b'\t'
            })
        );
        assert_eq!(
            p("$GP$HDT", Ignore),
            Err(Error::BadByte {
                offset: 3,
                byte: b'$'
            })
        );
        assert_eq!(
            p("$GPHDT,\u{e9}", Ignore),
            Err(Error::BadByte {
                offset: 7,
                byte: 0xc3
            })
        );
        for a in [
            "$",
            "$,1",
            "$GP",
            "$P",
            "$gphdt",
            "$GP HDT",
            "$ABCDEFGHIJKLMNOPQ",
        ] {
            assert_eq!(p(a, Ignore), Err(Error::BadAddress), "{a}");
        }
        assert!(p("$PX", Ignore).is_ok());
        // A comma where a five-letter address would end is not always the first one.
        assert_eq!(p("$P00,A,", Ignore).unwrap().address(), "P00");
        assert_eq!(p("$P00,A,", Ignore).unwrap().data(), Some("A,"));
        assert!(p("$CPTIME,1", Ignore).is_ok());
    }
}
