//! DroneCAN (UAVCAN v0), sans-IO: ids, tail bytes, transfers, DSDL and the
//! ESC-related data types (spec §2.1).
//!
//! * [`id`]: the 29-bit CAN id of message, anonymous and service frames.
//! * [`tail`]: the tail byte and mod-32 transfer ids.
//! * [`crc`]: the transfer CRC (signature, then payload).
//! * [`tx`]: a transfer into frames ([`tx::Frames`], [`tx::encode_message`]).
//! * [`rx`]: frames into transfers ([`rx::Reassembler`]), tolerant of lost,
//!   duplicated and interleaved frames, bounded in memory.
//! * [`dsdl`]: DSDL v0 bit packing and the [`dsdl::DataType`] trait.
//! * [`types`]: esc.RawCommand, esc.RPMCommand, esc.Status,
//!   protocol.NodeStatus, protocol.GetNodeInfo, safety.ArmingStatus and
//!   actuator.ArrayCommand.
//!
//! ```text
//!  send:     msg ──DataType::encode──► payload ──tx::Frames──► CanFrame, CanFrame, ...
//!  receive:  CanFrame ──rx::Reassembler::push──► Transfer ──Transfer::decode──► msg
//! ```
//!
//! # Why not the `dronecan` crate
//!
//! The registry's `dronecan` 0.2.0 (MPL-2.0) was evaluated first. It has an
//! `Id` enum for the 29-bit layout and a `Transfer` that reassembles one
//! sequence of frames into one caller-provided buffer and checks the CRC.
//! It lacks what a gateway needs, so we do not build on it:
//!
//! * no sending side at all: nothing splits a payload into frames, inserts
//!   the CRC or sets toggles and transfer ids;
//! * no sessions: one `Transfer` follows one stream, so frames of several
//!   nodes or types must be demultiplexed by the caller, and there is no
//!   timeout of a stale transfer;
//! * loss and duplicates reset it: a start frame while a transfer is open, a
//!   repeated frame or a wrong toggle returns an error *and* discards the
//!   transfer in progress (a duplicated middle frame kills a good transfer,
//!   a lost end frame then costs the next one too), and a repeated
//!   single-frame transfer is delivered twice;
//! * its growable (`alloc`) buffer has no size limit;
//! * no DSDL at all: no bit packing, no float16, no tail array optimisation,
//!   no data types.
//!
//! What it has is the id layout and a CRC call, about 60 lines here; taking
//! the crate for them would add `managed` and `embedded-can` and an
//! edition-2024 dependency for no behaviour we keep. We use the `crc` crate
//! for the CRC and `arrayvec` for bounded arrays, and pin everything to the
//! spec's pydronecan vectors (see `protocols/tests/dronecan_vectors.rs`) and
//! to pydronecan itself (`tests/tests/peer_dronecan.rs`).

pub mod crc;
pub mod dsdl;
pub mod id;
pub mod rx;
pub mod tail;
pub mod tx;
pub mod types;

pub use dsdl::{DataType, DsdlError};
pub use id::{FrameId, IdError, NodeId, Priority, TransferKind};
pub use rx::{Reassembler, Received, RxConfig, RxReject, RxStats, Transfer};
pub use tail::{TailByte, TransferId};
pub use tx::{encode_message, encode_service, Frames, TxError};
