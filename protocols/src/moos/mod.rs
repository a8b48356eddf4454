//! The MOOS V10 wire protocol (spec §12), sans-IO.
//!
//! * [`message`]: one `CMOOSMsg`, its kinds, data types and serialisation (§12.2),
//!   plus the wildcard-subscription `sval` format and glob matching (§12.5).
//! * [`wire`]: packet framing (`CMOOSCommPkt`, §12.3) and a resyncing framer.
//! * [`handshake`]: the protocol string, name message, welcome and poison (§12.4).
//!
//! Everything is little-endian whatever the host, as MOOS puts on the wire.

pub mod handshake;
pub mod message;
pub mod wire;

pub use message::{glob_match, DataType, DecodeError, Message, MessageRef, MsgType, WildcardSpec};
pub use wire::{decode_packet, encode_packet, Frame, Packet, PacketBuilder, PacketFramer};
