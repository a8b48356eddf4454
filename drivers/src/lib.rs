//! Device IO for backseat (STYLE §2.5, platforms spec §7).
//!
//! Drivers own the transports (serial ports and ptys, TCP, UDP, SocketCAN, MAVLink) and
//! feed the sans-IO codecs of `backseat-protocols`. Each takes plain channel ends
//! ([`driver::DriverIo`]) and never sees the daemon's bus: it sends typed
//! [`backseat_protocols::msg::Reading`]s and sends the latest
//! [`backseat_protocols::msg::Setpoint`] to its device. Every driver has a twin, a
//! simulated device speaking the real bytes, beside it in its family's module.
//!
//! * [`driver`]: the driver interface and its channels.
//! * [`mavlink`]: ArduPilot Rover boats over MAVLink, with their twin.
//! * [`link`]: link strings (`serial:/dev/ttyUSB0:4800`, `tcp:HOST:PORT`, ...) and opening them.
//! * [`backoff`]: the reconnect-with-backoff loop every driver uses.
//! * [`can`]: CAN links (SocketCAN, SLCAN, in-process) and the CAN thruster drivers.
//! * [`gps`]: NMEA 0183 GPS/compass and gpsd drivers, and the NMEA twin.
//! * [`pty`]: pseudo-terminals for twins and tests.
//! * [`testio`]: readers that return partial reads, for tests.
//! * [`twin`]: the simulated vehicle as twins see it.
//! * [`frontseat`]: vendor front seats (Heron, Bluefin, Iver, BlueBoat) and their twins.
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod backoff;
pub mod can;
pub mod driver;
pub mod frontseat;
pub mod gps;
pub mod link;
pub mod mavlink;
pub mod pty;
pub mod testio;
pub mod twin;

pub use driver::{Accepts, Driver, DriverError, DriverId, DriverIo, DriverTask, ErrorKind};
pub use link::LinkConfig;
