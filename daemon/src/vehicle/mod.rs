//! The vehicle simulator of uSimMarineV22 (spec §11.2) as a pure, deterministic model:
//! time is an input; no tokio, no clock. The daemon's simulator task feeds it the
//! `DESIRED_*` mail, calls [`VehicleModel::iterate`] each tick and publishes the returned
//! [`NavOutput`] (NAV_X, NAV_Y, NAV_LAT, NAV_LONG, NAV_HEADING, NAV_SPEED, NAV_DEPTH, ...).
//!
//! * [`model`]: the kinematic model and the nav values it posts.
//! * [`thrust_map`]: thrust → speed.
//! * [`config`]: building the simulator from `ProcessConfig = uSimMarineV22` pairs.

pub mod config;
pub mod model;
pub mod thrust_map;

pub use config::{SimConfig, SimVariant, StartPose};
pub use model::{NavNames, NavOutput, NodeState, TurnSpeedMap, VehicleModel, NAV_MODULO};
pub use thrust_map::{ThrustMap, ThrustMapError};
