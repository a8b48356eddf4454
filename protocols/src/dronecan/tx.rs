//! Splitting a DroneCAN transfer into CAN frames (spec §2.1 "Single-frame",
//! "Multi-frame").
//!
//! ```text
//!  single frame  (payload <= 7):  [payload ...        ][tail S E t=0 tid]
//!  multi-frame   first:           [crc lo][crc hi][p0..p4][tail S . t=0 tid]
//!                middle:          [p5 .. p11        ][tail . . t=1 tid]
//!                last (may be short): [.. ][tail . E t tid]
//! ```
//! The CRC ([`super::crc`]) covers the data type signature and the payload.
//! [`Frames`] yields the frames without allocating; it borrows the payload.

use thiserror::Error;

use super::crc::transfer_crc;
use super::dsdl::{DataType, DsdlError};
use super::id::{FrameId, NodeId, Priority};
use super::tail::{TailByte, TransferId};
use crate::can::CanFrame;

/// Payload bytes that fit in one frame.
pub const SINGLE_FRAME_MAX: usize = 7;

/// Why a transfer cannot be sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum TxError {
    /// Anonymous transfers must fit in one frame.
    #[error(
        "anonymous transfer of {len} bytes does not fit in one frame (max {SINGLE_FRAME_MAX})"
    )]
    AnonymousMultiFrame {
        /// The payload length.
        len: usize,
    },
    /// The message did not serialise.
    #[error("serialising: {0}")]
    Dsdl(#[from] DsdlError),
}

/// The frames of one transfer, in order.
#[derive(Debug, Clone)]
pub struct Frames<'a> {
    id: crate::can::ExtendedId,
    transfer_id: TransferId,
    crc: [u8; 2],
    /// Bytes of the CRC still to send (2 for a multi-frame transfer, else 0).
    crc_left: usize,
    payload: &'a [u8],
    first: bool,
    toggle: bool,
    done: bool,
}

impl<'a> Frames<'a> {
    /// The frames carrying `payload` under `id` and `transfer_id`;
    /// `signature_crc` is the data type's [`super::crc::signature_crc`].
    pub fn new(
        id: FrameId,
        transfer_id: TransferId,
        signature_crc: u16,
        payload: &'a [u8],
    ) -> Result<Frames<'a>, TxError> {
        let multi = payload.len() > SINGLE_FRAME_MAX;
        if multi && matches!(id, FrameId::Anonymous { .. }) {
            return Err(TxError::AnonymousMultiFrame { len: payload.len() });
        }
        let crc = if multi {
            transfer_crc(signature_crc, payload).to_le_bytes()
        } else {
            [0; 2]
        };
        Ok(Frames {
            id: id.to_raw(),
            transfer_id,
            crc,
            crc_left: if multi { 2 } else { 0 },
            payload,
            first: true,
            toggle: false,
            done: false,
        })
    }

    /// How many frames a payload of `len` bytes takes.
    pub const fn count_for(len: usize) -> usize {
        if len <= SINGLE_FRAME_MAX {
            1
        } else {
            (len + 2).div_ceil(SINGLE_FRAME_MAX)
        }
    }
}

impl Iterator for Frames<'_> {
    type Item = CanFrame;

    fn next(&mut self) -> Option<CanFrame> {
        if self.done {
            return None;
        }
        let mut data = [0u8; 8];
        let mut n = 0;
        while self.crc_left > 0 && n < SINGLE_FRAME_MAX {
            data[n] = self.crc[2 - self.crc_left];
            self.crc_left -= 1;
            n += 1;
        }
        let take = (SINGLE_FRAME_MAX - n).min(self.payload.len());
        data[n..n + take].copy_from_slice(&self.payload[..take]);
        self.payload = &self.payload[take..];
        n += take;
        let end = self.payload.is_empty() && self.crc_left == 0;
        data[n] = TailByte {
            start: self.first,
            end,
            toggle: self.toggle,
            transfer_id: self.transfer_id,
        }
        .to_byte();
        self.first = false;
        self.toggle = !self.toggle;
        self.done = end;
        // n <= 7, so n + 1 <= 8 bytes always fit a classic frame.
        CanFrame::new(self.id, &data[..n + 1])
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        if self.done {
            return (0, Some(0));
        }
        let left = (self.crc_left + self.payload.len()).max(1);
        let n = left.div_ceil(SINGLE_FRAME_MAX);
        (n, Some(n))
    }
}

impl ExactSizeIterator for Frames<'_> {}

/// Serialise `msg` into `buf` and return the frames of a message transfer
/// from `source`. `buf` must hold the payload ([`DataType::MAX_BYTES`] is
/// always enough).
pub fn encode_message<'b, T: DataType>(
    msg: &T,
    priority: Priority,
    source: NodeId,
    transfer_id: TransferId,
    buf: &'b mut [u8],
) -> Result<Frames<'b>, TxError> {
    let n = msg.encode(buf)?;
    let id = FrameId::message(priority, T::TYPE_ID, source);
    Frames::new(id, transfer_id, T::SIGNATURE_CRC, &buf[..n])
}

/// Serialise a service request or response (`T::KIND` decides which) from
/// `source` to `destination`, as [`encode_message`] does.
pub fn encode_service<'b, T: DataType>(
    msg: &T,
    priority: Priority,
    source: NodeId,
    destination: NodeId,
    transfer_id: TransferId,
    buf: &'b mut [u8],
) -> Result<Frames<'b>, TxError> {
    let n = msg.encode(buf)?;
    let request = matches!(T::KIND, super::id::TransferKind::Request);
    let id = FrameId::service(priority, T::TYPE_ID as u8, request, destination, source);
    Frames::new(id, transfer_id, T::SIGNATURE_CRC, &buf[..n])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> FrameId {
        FrameId::message(Priority::DEFAULT, 1030, NodeId::new(10).unwrap())
    }

    #[test]
    fn frame_counts() {
        for len in 0..100 {
            let payload = vec![0xA5; len];
            let frames: Vec<_> = Frames::new(ids(), TransferId::ZERO, 0xFFFF, &payload)
                .unwrap()
                .collect();
            assert_eq!(frames.len(), Frames::count_for(len), "len {len}");
            // Every frame but the last is full; the tails' start/end/toggle.
            for (i, f) in frames.iter().enumerate() {
                let tail = TailByte::from_byte(*f.data().last().unwrap());
                assert_eq!(tail.start, i == 0);
                assert_eq!(tail.end, i + 1 == frames.len());
                assert_eq!(tail.toggle, i % 2 == 1);
                if i + 1 < frames.len() {
                    assert_eq!(f.data().len(), 8);
                }
            }
        }
    }

    #[test]
    fn size_hint_is_exact() {
        let payload = [1u8; 30];
        let mut f = Frames::new(ids(), TransferId::ZERO, 0, &payload).unwrap();
        let mut left = f.len();
        assert_eq!(left, 5);
        while f.next().is_some() {
            left -= 1;
            assert_eq!(f.len(), left);
        }
        assert_eq!(left, 0);
    }

    #[test]
    fn anonymous_must_be_single_frame() {
        let id = FrameId::anonymous(Priority::DEFAULT, 1, 7).unwrap();
        assert!(Frames::new(id, TransferId::ZERO, 0, &[0; 7]).is_ok());
        assert_eq!(
            Frames::new(id, TransferId::ZERO, 0, &[0; 8]).unwrap_err(),
            TxError::AnonymousMultiFrame { len: 8 }
        );
    }
}
