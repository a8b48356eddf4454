//! Sans-IO codecs for backseat: bytes in, typed messages out.
//!
//! Nothing in this crate performs IO or depends on an async runtime. Each codec
//! holds only its framing state, takes bytes, and returns typed values or a
//! precise error; the transports that feed it live in `backseat-drivers`.
//! Planned modules: NMEA 0183, MAVLink glue, DroneCAN ESC frames, vendor
//! front-seat sentences, and the MOOS wire protocol (spec §12).
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod can;
pub mod dronecan;
pub mod frontseat;
pub mod gpsd;
pub mod mavlink;
pub mod moos;
pub mod msg;
pub mod nmea0183;
pub mod pshare;
pub mod slcan;
pub mod vesc_can;
