//! The vehicle side of the daemon (platforms spec §1c, §1e; STYLE §2.3): the platform's
//! drivers report [`Reading`](backseat_protocols::msg::Reading)s and take setpoints; the
//! [`adapter`] turns readings into the standard variables on the bus and the helm's and
//! controller's outputs into setpoints, and the [`safety`] core decides when anything but
//! a stop may go out.
//!
//! * [`safety`]: the front-seat state machine (STANDBY/LISTEN/COMMAND/HELM_ERROR/FS_ERROR).
//! * [`mixer`]: thrust/rudder to per-thruster commands.

pub mod mixer;
pub mod safety;
