//! The vehicle side of the daemon (platforms spec §1c, §1e; STYLE §2.3): the platform's
//! drivers report [`Reading`](backseat_protocols::msg::Reading)s and take setpoints; the
//! [`adapter`] turns readings into the standard variables on the bus and the helm's and
//! controller's outputs into setpoints, and the [`safety`] core decides when anything but
//! a stop may go out.
//!
//! * [`adapter`]: the task between the drivers and the bus.
//! * [`safety`]: the front-seat state machine (STANDBY/LISTEN/COMMAND/HELM_ERROR/FS_ERROR).
//! * [`mixer`]: thrust/rudder to per-thruster commands.
//! * [`sim`]: the simulated vehicle as a platform, shared with the twins.
//! * [`frontseat`]: the vendor front seats' driver kinds and twin platforms.

pub mod adapter;
pub mod frontseat;
pub mod mixer;
pub mod registry;
pub mod safety;
pub mod sim;
pub mod twins;
