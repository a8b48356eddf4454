//! What a twin sees of the simulated vehicle (STYLE §2.5): twins live beside their
//! drivers in this crate, but the vehicle model lives in the daemon, so the two meet
//! through the [`SimVehicle`] trait. A GPS twin reads [`VehicleState`] to write its
//! sentences; an ESC twin feeds the thrust it was commanded back with
//! [`SimVehicle::set_thrust`]; an autopilot or front-seat twin that is given a course
//! hands it to the vehicle's own controller with [`SimVehicle::set_course`].

use backseat_protocols::msg::{CourseCommand, ThrustCommand};

/// The simulated vehicle's true state, as a perfect sensor would report it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleState {
    /// MOOS time of this state, seconds (warped Unix time in `run`).
    pub time_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Local x (east) in the mission's datum, metres.
    pub x_m: f64,
    /// Local y (north), metres.
    pub y_m: f64,
    /// Heading, degrees true.
    pub heading_deg: f64,
    /// Speed through the water, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees true.
    pub cog_deg: f64,
    /// Speed over ground, m/s.
    pub sog_mps: f64,
    /// Depth, metres (0 at the surface).
    pub depth_m: f64,
    /// Yaw rate, degrees/s.
    pub yaw_rate_dps: f64,
    /// Battery voltage, V.
    pub battery_v: f64,
}

/// The simulated vehicle, shared by the twins of one simulated platform.
pub trait SimVehicle: Send + Sync {
    /// The current true state.
    fn state(&self) -> VehicleState;
    /// Command the vehicle's thrusters and rudders directly (normalised, as
    /// [`ThrustCommand`] defines).
    fn set_thrust(&self, cmd: &ThrustCommand);
    /// Have the vehicle's own controller hold a course and speed (an autopilot's or a
    /// front seat's loops); `None` stops it.
    fn set_course(&self, cmd: Option<CourseCommand>);
}
