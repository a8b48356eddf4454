//! Device IO for backseat.
//!
//! Drivers own the transports (serial ports, SocketCAN, MAVLink over UDP or
//! serial) and feed the sans-IO codecs of `backseat-protocols`. Every driver is
//! generic over its link and has a simulated loopback twin, so the whole daemon
//! runs without hardware. Nothing is implemented here yet; the crate exists so
//! the dependency graph (daemon → drivers → protocols) is fixed from the start.
#![warn(missing_docs)]
#![deny(unsafe_code)]
