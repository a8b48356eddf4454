//! Vendor front-seat protocols, sans-IO (platforms spec §1a, §1b, §1c, §1d, §1e): what a
//! commercial vehicle's own computer says to the payload ("back seat") and what it takes
//! from it, decoded and encoded both ways so the drivers in `backseat-drivers` and their
//! twins speak exactly the same bytes.
//!
//! * [`spi`]: the SPI-style NMEA sentences shared by the Clearpath Heron (M300, talkers
//!   `CP` from the vehicle and `PY` from the payload) and the Bluefin Standard Payload
//!   Interface (`BF`/`BP`): one codec with the talkers as a parameter, on the
//!   [`crate::nmea0183`] framing (resync, capped lines, checksum policy and field-count
//!   switch), passing the vehicle's GPS sentences through as typed NMEA.
//! * [`iver`]: the OceanServer Iver Remote Helm sentences (`$OSD` request, `$OSI` and
//!   compass replies, `$OMS` / `$OMSTART` / `$OMSTOP` commands).
//! * [`broker`]: the BlueBoat "broker v2" UDP frame (`<KEY=D:…|KEY=S:…>`).
pub mod broker;
pub mod iver;
pub mod spi;
