//! DSDL v0 serialisation: the bit stream, integers, `float16`, arrays, and the
//! [`DataType`] trait the message types implement (spec §2.1 "Serialisation").
//!
//! ```text
//!  stream:  fields back to back, MSB first, no alignment
//!  uintN/intN, N <= 8:  the N bits, most significant first
//!  uintN/intN, N > 8:   little-endian: the low 8 bits, the next 8, ..., and
//!                       last the N mod 8 top bits (e.g. int14 = 8 + 6 bits)
//!  floatN:              the IEEE bit pattern as a uintN (float16: binary16)
//!  T[<=M] dynamic:      a ceil(log2(M+1))-bit length, then the items, except
//!                       as the last field of the top-level type with items of
//!                       >= 8 bits ("tail array optimisation"): no length, the
//!                       items run to the end of the payload
//!  T[N] static:         the N items
//!  payload:             the stream padded with zero bits to whole bytes
//! ```
//!
//! Encoding follows DSDL's default "saturated" cast mode, as pydronecan does:
//! a value outside a field's range is clamped to the nearest end (so an `int14`
//! given 9000 sends 8191, and a `float16` given infinity sends 65504).
//! `float16` conversion reproduces libuavcan's (and so pydronecan's) rounding
//! bit for bit rather than using the `half` crate: libuavcan rounds ties away
//! from zero and maps NaN to 0x7FFF, where `half` rounds ties to even, so
//! `half` would disagree with real nodes on some values.
//!
//! Decoding never panics: every read is bounds-checked and reports
//! [`DsdlError::Truncated`]. Bytes after the last field are ignored (a newer
//! revision of a type may append fields), as libcanard and pydronecan do.

use thiserror::Error;

use super::crc::signature_crc;
use super::id::TransferKind;

/// Why a payload does not (de)serialise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DsdlError {
    /// The payload ends inside a field.
    #[error(
        "payload truncated: field {field} needs {needed} bits at bit {at}, {len} bits present"
    )]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Bit offset of the read.
        at: usize,
        /// Bits the read needs.
        needed: u32,
        /// Bits in the payload.
        len: usize,
    },
    /// The output buffer is too small.
    #[error("output buffer of {capacity} bytes is too small")]
    BufferFull {
        /// Size of the buffer.
        capacity: usize,
    },
    /// A dynamic array is longer than its bound.
    #[error("array {field} has {len} items, more than its bound {max}")]
    ArrayTooLong {
        /// The array field.
        field: &'static str,
        /// Items present or announced.
        len: usize,
        /// The DSDL bound.
        max: usize,
    },
    /// A transfer of another data type was asked to decode as this one.
    #[error("transfer is {kind:?} type {type_id}, not {expected}")]
    WrongType {
        /// The type asked for.
        expected: &'static str,
        /// The transfer's kind.
        kind: TransferKind,
        /// The transfer's data type id.
        type_id: u16,
    },
}

/// Writes a DSDL bit stream into a byte buffer.
#[derive(Debug)]
pub struct BitWriter<'a> {
    buf: &'a mut [u8],
    bit: usize,
}

impl<'a> BitWriter<'a> {
    /// A writer at the start of `buf`. The buffer need not be zeroed.
    pub fn new(buf: &'a mut [u8]) -> BitWriter<'a> {
        BitWriter { buf, bit: 0 }
    }

    /// Bits written so far.
    pub fn bit_len(&self) -> usize {
        self.bit
    }

    /// Bytes the payload occupies (bits rounded up; padding bits are zero).
    pub fn byte_len(&self) -> usize {
        self.bit.div_ceil(8)
    }

    /// Write the low `n` (1..=8) bits of `v`, most significant first.
    fn put_chunk(&mut self, v: u8, n: u32) -> Result<(), DsdlError> {
        debug_assert!((1..=8).contains(&n));
        let end = self.bit + n as usize;
        if end.div_ceil(8) > self.buf.len() {
            return Err(DsdlError::BufferFull {
                capacity: self.buf.len(),
            });
        }
        let idx = self.bit / 8;
        let off = (self.bit % 8) as u32;
        let masked = u16::from(v) & ((1u16 << n) - 1);
        let w = masked << (16 - off - n);
        let [hi, lo] = w.to_be_bytes();
        // Bytes are written whole when first touched, so a byte's bits below
        // the write position are already zero (the buffer need not be zeroed).
        if off == 0 {
            self.buf[idx] = hi;
        } else {
            self.buf[idx] |= hi;
        }
        if off + n > 8 {
            self.buf[idx + 1] = lo;
        }
        self.bit = end;
        Ok(())
    }

    /// Write an unsigned value of `bits` (1..=64) bits, saturating it to
    /// `0..2^bits`.
    pub fn write_unsigned(&mut self, v: u64, bits: u32) -> Result<(), DsdlError> {
        let max = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        self.write_raw(v.min(max), bits)
    }

    /// Write a signed value of `bits` (2..=64) bits in two's complement,
    /// saturating it to the field's range.
    pub fn write_signed(&mut self, v: i64, bits: u32) -> Result<(), DsdlError> {
        let (lo, hi) = signed_range(bits);
        let v = v.clamp(lo, hi);
        self.write_raw(v as u64, bits)
    }

    /// Write a boolean (1 bit).
    pub fn write_bool(&mut self, v: bool) -> Result<(), DsdlError> {
        self.put_chunk(u8::from(v), 1)
    }

    /// Write a `float16`, saturating to ±65504 (NaN stays NaN).
    pub fn write_f16(&mut self, v: f32) -> Result<(), DsdlError> {
        let v = if v.is_nan() {
            v
        } else {
            v.clamp(-F16_MAX, F16_MAX)
        };
        self.write_raw(u64::from(f16_bits_from_f32(v)), 16)
    }

    /// Write the low `bits` bits of `v` in DSDL byte order (no saturation).
    fn write_raw(&mut self, mut v: u64, bits: u32) -> Result<(), DsdlError> {
        let mut left = bits;
        while left > 0 {
            let n = left.min(8);
            self.put_chunk(v as u8, n)?;
            v >>= 8;
            left -= n;
        }
        Ok(())
    }
}

/// Reads a DSDL bit stream from a payload.
#[derive(Debug, Clone)]
pub struct BitReader<'a> {
    buf: &'a [u8],
    bit: usize,
}

impl<'a> BitReader<'a> {
    /// A reader at the start of `buf`.
    pub fn new(buf: &'a [u8]) -> BitReader<'a> {
        BitReader { buf, bit: 0 }
    }

    /// Bits not read yet (including padding).
    pub fn remaining_bits(&self) -> usize {
        self.buf.len() * 8 - self.bit
    }

    fn get_chunk(&mut self, n: u32, field: &'static str) -> Result<u8, DsdlError> {
        debug_assert!((1..=8).contains(&n));
        if self.remaining_bits() < n as usize {
            return Err(DsdlError::Truncated {
                field,
                at: self.bit,
                needed: n,
                len: self.buf.len() * 8,
            });
        }
        let idx = self.bit / 8;
        let off = (self.bit % 8) as u32;
        let hi = self.buf[idx];
        // The second byte is only needed (and only present) when the chunk
        // crosses a byte boundary; the length check above covers it.
        let lo = if off + n > 8 { self.buf[idx + 1] } else { 0 };
        let w = u16::from_be_bytes([hi, lo]);
        self.bit += n as usize;
        Ok(((w >> (16 - off - n)) & ((1u16 << n) - 1)) as u8)
    }

    fn read_raw(&mut self, bits: u32, field: &'static str) -> Result<u64, DsdlError> {
        if self.remaining_bits() < bits as usize {
            return Err(DsdlError::Truncated {
                field,
                at: self.bit,
                needed: bits,
                len: self.buf.len() * 8,
            });
        }
        let mut v = 0u64;
        let mut shift = 0;
        let mut left = bits;
        while left > 0 {
            let n = left.min(8);
            v |= u64::from(self.get_chunk(n, field)?) << shift;
            shift += 8;
            left -= n;
        }
        Ok(v)
    }

    /// Read an unsigned value of `bits` (1..=64) bits.
    pub fn read_unsigned(&mut self, bits: u32, field: &'static str) -> Result<u64, DsdlError> {
        self.read_raw(bits, field)
    }

    /// Read a signed value of `bits` (2..=64) bits.
    pub fn read_signed(&mut self, bits: u32, field: &'static str) -> Result<i64, DsdlError> {
        let raw = self.read_raw(bits, field)?;
        if bits >= 64 {
            return Ok(raw as i64);
        }
        let sign = 1u64 << (bits - 1);
        // Sign-extend from `bits` to 64.
        Ok(((raw ^ sign).wrapping_sub(sign)) as i64)
    }

    /// Read a boolean (1 bit).
    pub fn read_bool(&mut self, field: &'static str) -> Result<bool, DsdlError> {
        Ok(self.get_chunk(1, field)? != 0)
    }

    /// Read a `float16` as `f32` (exact: every binary16 value is an f32).
    pub fn read_f16(&mut self, field: &'static str) -> Result<f32, DsdlError> {
        Ok(f32_from_f16_bits(self.read_raw(16, field)? as u16))
    }

    /// Read a dynamic array length prefix for an array bounded by `max`.
    pub fn read_len(&mut self, max: usize, field: &'static str) -> Result<usize, DsdlError> {
        let len = self.read_raw(len_bits(max), field)? as usize;
        if len > max {
            return Err(DsdlError::ArrayTooLong { field, len, max });
        }
        Ok(len)
    }
}

/// Width of the length prefix of a dynamic array bounded by `max`:
/// `ceil(log2(max + 1))`.
pub const fn len_bits(max: usize) -> u32 {
    usize::BITS - max.leading_zeros()
}

/// The range of an `int<bits>`.
const fn signed_range(bits: u32) -> (i64, i64) {
    if bits >= 64 {
        (i64::MIN, i64::MAX)
    } else {
        let half = 1i64 << (bits - 1);
        (-half, half - 1)
    }
}

/// The largest finite binary16 value.
pub const F16_MAX: f32 = 65504.0;

/// Convert to binary16 bits the way libuavcan (and pydronecan) do: drop the
/// low 12 mantissa bits, rescale the exponent by multiplying with 2^-112, add
/// half a unit of the target's last place (ties away from zero), clamp to
/// infinity. NaN becomes 0x7FFF, ±infinity 0x7C00 with its sign.
pub fn f16_bits_from_f32(v: f32) -> u16 {
    const F32_INF: u32 = 255 << 23;
    const F16_INF: u32 = 31 << 23;
    let bits = v.to_bits();
    let sign = bits & 0x8000_0000;
    let mag = bits ^ sign;
    let out = if mag >= F32_INF {
        if mag > F32_INF {
            0x7FFF
        } else {
            0x7C00
        }
    } else {
        let scale = f32::from_bits(15 << 23);
        let scaled = (f32::from_bits(mag & !0xFFF) * scale).to_bits();
        let rounded = scaled.wrapping_add(0x1000).min(F16_INF);
        (rounded >> 13) as u16
    };
    out | (sign >> 16) as u16
}

/// Convert binary16 bits to `f32` (exact), as libuavcan does.
pub fn f32_from_f16_bits(h: u16) -> f32 {
    let scale = f32::from_bits((254 - 15) << 23);
    let inf_nan_from = f32::from_bits((127 + 16) << 23);
    let v = f32::from_bits(u32::from(h & 0x7FFF) << 13) * scale;
    let mut bits = v.to_bits();
    if v >= inf_nan_from {
        bits |= 255 << 23;
    }
    bits |= u32::from(h & 0x8000) << 16;
    f32::from_bits(bits)
}

/// A DSDL data type: its identity on the bus and its (de)serialisation.
///
/// `encode_bits`/`decode_bits` take `tao`: whether the type is the last thing
/// in the payload, so that its own last field may use the tail array
/// optimisation. Top-level calls pass `true`; a type nested in another passes
/// `tao` only if it is the outer type's last field.
pub trait DataType: Sized {
    /// Full DSDL name, e.g. `uavcan.equipment.esc.RawCommand`.
    const NAME: &'static str;
    /// Message, service request or service response.
    const KIND: TransferKind;
    /// Default data type id (16 bits for messages, 8 for services).
    const TYPE_ID: u16;
    /// 64-bit data type signature.
    const SIGNATURE: u64;
    /// The CRC register after the signature (see [`super::crc`]).
    const SIGNATURE_CRC: u16 = signature_crc(Self::SIGNATURE);
    /// Largest payload in bytes.
    const MAX_BYTES: usize;

    /// Write the fields.
    fn encode_bits(&self, w: &mut BitWriter<'_>, tao: bool) -> Result<(), DsdlError>;

    /// Read the fields.
    fn decode_bits(r: &mut BitReader<'_>, tao: bool) -> Result<Self, DsdlError>;

    /// Serialise into `buf` (at least [`Self::MAX_BYTES`] long is always
    /// enough); returns the payload length.
    fn encode(&self, buf: &mut [u8]) -> Result<usize, DsdlError> {
        let mut w = BitWriter::new(buf);
        self.encode_bits(&mut w, true)?;
        Ok(w.byte_len())
    }

    /// Deserialise a payload.
    fn decode(payload: &[u8]) -> Result<Self, DsdlError> {
        Self::decode_bits(&mut BitReader::new(payload), true)
    }
}

/// Write a dynamic array of `items`, each `item_bits` wide at least, bounded by
/// `max`: with a length prefix, or without one under the tail array
/// optimisation (`tao` and items of 8 bits or more).
pub(crate) fn write_array<T>(
    w: &mut BitWriter<'_>,
    items: &[T],
    max: usize,
    min_item_bits: u32,
    tao: bool,
    mut put: impl FnMut(&mut BitWriter<'_>, &T, bool) -> Result<(), DsdlError>,
) -> Result<(), DsdlError> {
    let n = items.len().min(max);
    let tail = tao && min_item_bits >= 8;
    if !tail {
        w.write_raw(n as u64, len_bits(max))?;
    }
    for (i, item) in items[..n].iter().enumerate() {
        // Under the length-prefixed form, the last item may itself use TAO if
        // the array is the payload's last field.
        put(w, item, tao && !tail && i + 1 == n)?;
    }
    Ok(())
}

/// Read a dynamic array (see [`write_array`]) into `push`, which receives each
/// item; returns the item count.
pub(crate) fn read_array(
    r: &mut BitReader<'_>,
    max: usize,
    min_item_bits: u32,
    tao: bool,
    field: &'static str,
    mut get: impl FnMut(&mut BitReader<'_>, bool) -> Result<(), DsdlError>,
) -> Result<usize, DsdlError> {
    if tao && min_item_bits >= 8 {
        // Items run to the end; fewer than 8 bits left is padding.
        let mut n = 0;
        while r.remaining_bits() >= 8 {
            if n == max {
                return Err(DsdlError::ArrayTooLong {
                    field,
                    len: n + 1,
                    max,
                });
            }
            get(r, false)?;
            n += 1;
        }
        Ok(n)
    } else {
        let n = r.read_len(max, field)?;
        for i in 0..n {
            get(r, tao && i + 1 == n)?;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn int14_layout() {
        // 4096 as int14: low byte 0x00, then the top 6 bits 0b010000, which
        // start at bit 22: stream 0000_0000 0000_0000 0000_0001 0000.
        let mut buf = [0xFFu8; 4];
        let mut w = BitWriter::new(&mut buf);
        w.write_signed(0, 14).unwrap();
        w.write_signed(4096, 14).unwrap();
        assert_eq!(w.bit_len(), 28);
        assert_eq!(&buf[..4], &[0x00, 0x00, 0x01, 0x00]);
    }

    #[test]
    fn saturation() {
        let mut buf = [0u8; 2];
        let mut w = BitWriter::new(&mut buf);
        w.write_signed(9000, 14).unwrap();
        let mut r = BitReader::new(&buf);
        assert_eq!(r.read_signed(14, "x").unwrap(), 8191);
        let mut w = BitWriter::new(&mut buf);
        w.write_unsigned(200, 7).unwrap();
        let mut r = BitReader::new(&buf);
        assert_eq!(r.read_unsigned(7, "x").unwrap(), 127);
        let mut w = BitWriter::new(&mut buf);
        w.write_f16(f32::INFINITY).unwrap();
        assert_eq!(BitReader::new(&buf).read_f16("x").unwrap(), 65504.0);
    }

    #[test]
    fn buffer_full_and_truncated() {
        let mut buf = [0u8; 1];
        let mut w = BitWriter::new(&mut buf);
        w.write_unsigned(1, 7).unwrap();
        assert_eq!(
            w.write_unsigned(1, 2),
            Err(DsdlError::BufferFull { capacity: 1 })
        );
        let mut r = BitReader::new(&buf);
        r.read_unsigned(7, "a").unwrap();
        assert!(matches!(
            r.read_unsigned(2, "b"),
            Err(DsdlError::Truncated {
                field: "b",
                at: 7,
                ..
            })
        ));
    }

    #[test]
    fn f16_known_values() {
        assert_eq!(f16_bits_from_f32(16.0), 0x4C00);
        assert_eq!(f16_bits_from_f32(2.5), 0x4100);
        assert_eq!(f16_bits_from_f32(300.0), 0x5CB0);
        assert_eq!(f16_bits_from_f32(-2.0), 0xC000);
        assert_eq!(f16_bits_from_f32(0.0), 0x0000);
        assert_eq!(f16_bits_from_f32(-0.0), 0x8000);
        assert_eq!(f16_bits_from_f32(65504.0), 0x7BFF);
        assert_eq!(f16_bits_from_f32(1e6), 0x7C00);
        assert_eq!(f16_bits_from_f32(f32::NAN), 0x7FFF);
        assert_eq!(f16_bits_from_f32(f32::NEG_INFINITY), 0xFC00);
        // Smallest subnormal, and a value that rounds to it.
        assert_eq!(f16_bits_from_f32(5.960_464_5e-8), 0x0001);
        // A tie (1 + 2^-11) rounds away from zero here (half would give 0x3C00).
        assert_eq!(f16_bits_from_f32(1.0 + 1.0 / 2048.0), 0x3C01);
        assert_eq!(f32_from_f16_bits(0x3C01), 1.0 + 1.0 / 1024.0);
        assert!(f32_from_f16_bits(0x7FFF).is_nan());
        assert_eq!(f32_from_f16_bits(0x7C00), f32::INFINITY);
        assert_eq!(f32_from_f16_bits(0x0001), 5.960_464_5e-8);
    }

    #[test]
    fn len_prefix_widths() {
        assert_eq!(len_bits(20), 5);
        assert_eq!(len_bits(15), 4);
        assert_eq!(len_bits(16), 5);
        assert_eq!(len_bits(80), 7);
        assert_eq!(len_bits(255), 8);
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(7),
            ..ProptestConfig::default()
        })]
        /// Every binary16 bit pattern except NaN survives f16 -> f32 -> f16.
        #[test]
        fn f16_round_trip(h in any::<u16>()) {
            let f = f32_from_f16_bits(h);
            if f.is_nan() {
                prop_assert_eq!(f16_bits_from_f32(f) & 0x7C00, 0x7C00);
            } else {
                prop_assert_eq!(f16_bits_from_f32(f), h);
            }
        }

        /// A random sequence of fields of random widths reads back as written.
        #[test]
        fn fields_round_trip(fields in proptest::collection::vec((1u32..=64, any::<u64>(), any::<bool>()), 0..40)) {
            let mut buf = [0u8; 40 * 8];
            let mut w = BitWriter::new(&mut buf);
            let mut expect = Vec::new();
            for &(bits, v, signed) in &fields {
                if signed && bits >= 2 {
                    let (lo, hi) = signed_range(bits);
                    let x = (v as i64).clamp(lo, hi);
                    w.write_signed(x, bits).unwrap();
                    expect.push((bits, true, x as u64));
                } else {
                    let max = if bits >= 64 { u64::MAX } else { (1 << bits) - 1 };
                    w.write_unsigned(v, bits).unwrap();
                    expect.push((bits, false, v.min(max)));
                }
            }
            let total = w.bit_len();
            let len = w.byte_len();
            let mut r = BitReader::new(&buf[..len]);
            for &(bits, signed, x) in &expect {
                if signed {
                    prop_assert_eq!(r.read_signed(bits, "f").unwrap() as u64, x);
                } else {
                    prop_assert_eq!(r.read_unsigned(bits, "f").unwrap(), x);
                }
            }
            prop_assert_eq!(r.remaining_bits(), len * 8 - total);
        }

        /// Reading never panics, whatever the payload and widths.
        #[test]
        fn reads_never_panic(payload in proptest::collection::vec(any::<u8>(), 0..16), widths in proptest::collection::vec(1u32..=64, 0..20)) {
            let mut r = BitReader::new(&payload);
            for bits in widths {
                let _ = r.read_signed(bits.max(2), "f");
                let _ = r.read_unsigned(bits, "f");
                let _ = r.read_len(bits as usize, "f");
            }
        }
    }
}
