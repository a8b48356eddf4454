//! MAVLink boats (platforms spec §4, §1d, §1e): an ArduPilot Rover (the stock BlueBoat and
//! other Rover boats) that runs its own heading and speed loops, commanded in GUIDED with
//! velocity-only targets while the back seat reads its navigation.
//!
//! * [`config`]: the `[[driver]] kind = "mavlink"` keys, validated without opening.
//! * [`vehicle`]: what is known of the vehicle (heartbeat, mode, armed, loss, reboot) and
//!   the front-seat state it means for the safety core.
//! * [`driver`]: the driver on the `mavlink` crate's async connections.
//! * [`twin`]: a simulated Rover speaking MAVLink over UDP on 127.0.0.1, driven by the
//!   simulated vehicle, for `backseat sim --platform mavlink` and the tests.
//!
//! The pure message ⇄ [`backseat_protocols::msg`] mapping is in
//! [`backseat_protocols::mavlink`].

pub mod config;
pub mod driver;
pub mod twin;
pub mod vehicle;

pub use config::{MavlinkConfig, Settings};
pub use driver::MavlinkDriver;
pub use twin::{KinematicBoat, RoverTwin, TwinConfig, TwinHandle, TwinStatus};
