//! GPS and compass drivers (platforms spec §3, §7; STYLE §5.3; issue 11).
//!
//! * [`nmea`]: the `nmea` kind — an NMEA 0183 receiver or compass on a serial port, a
//!   pty or a TCP stream, over the sans-IO [`backseat_protocols::nmea0183`] codec:
//!   [`Gps`] reads and decodes, [`fusion`] fuses fix, course/speed and heading (with a
//!   heading-source priority list), [`NmeaDriver`] keeps the link with backoff.
//! * [`gpsd`]: the `gpsd` kind — a client of a gpsd that owns the receiver.
//! * [`nmea_twin`]: the simulated receiver and gyro writing GGA/RMC/VTG/HDT from the
//!   simulated vehicle, with seeded noise, dropouts and corruption.
//! * [`config`]: both kinds' config tables.
//!
//! The daemon's platform adapter turns the readings into `NAV_LAT/LONG/X/Y`,
//! `NAV_SPEED`, `NAV_HEADING(_SOURCE)`, `GPS_QUALITY/SATS/HDOP`, `<NAME>_HEALTH` (from
//! the link reports: sentences, sentences/s, rejected lines with the checksum count in
//! the detail, age of the last fix) and `<NAME>_STALE`.

pub mod config;
pub mod fusion;
pub mod gpsd;
pub mod nmea;
pub mod nmea_twin;

pub use config::{GpsdConfig, GpsdSettings, NmeaConfig, NmeaSettings};
pub use gpsd::GpsdDriver;
pub use nmea::{Gps, GpsCore, GpsError, NmeaDriver};
pub use nmea_twin::{run_twin, NmeaTwin, NmeaTwinConfig};
