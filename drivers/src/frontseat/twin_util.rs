//! What the front-seat twins share: the simulated vehicle's time as a UTC time of day
//! and date, rates on a warped clock, and a TCP listener that can be closed and reopened
//! on the same port (a front seat that drops its link refuses connections until it is
//! back, so the driver's reconnection is exercised for real).

use std::net::SocketAddr;
use std::time::Duration;

use backseat_protocols::nmea0183::{Date, Time};
use tokio::net::{TcpListener, TcpSocket};

/// The UTC time of day of `time_s` (Unix seconds), to the millisecond.
pub fn time_of_day(time_s: f64) -> Option<Time> {
    if !time_s.is_finite() || time_s < 0.0 {
        return None;
    }
    let ms = (time_s * 1000.0).round() as u64;
    let s = (ms / 1000) % 86_400;
    Time::new(
        (s / 3600) as u8,
        (s / 60 % 60) as u8,
        (s % 60) as u8,
        (ms % 1000) as u32 * 1_000_000,
    )
}

/// The UTC date of `time_s` (Unix seconds).
pub fn date_of(time_s: f64) -> Option<Date> {
    if !time_s.is_finite() || time_s < 0.0 {
        return None;
    }
    // Days since 1970-01-01 to a civil date (Howard Hinnant's algorithm).
    let z = (time_s / 86_400.0).floor() as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let year = yoe + era * 400 + i64::from(month <= 2);
    Date::new(u16::try_from(year).ok()?, month, day)
}

/// The wall period of `hz` on a clock `scale` times faster than the wall.
pub fn period(hz: f64, scale: f64) -> Duration {
    let hz = if hz.is_finite() && hz > 0.0 { hz } else { 1.0 };
    let scale = if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    };
    Duration::from_secs_f64((1.0 / hz / scale).max(1e-4))
}

/// A TCP listener with address reuse, so it can be closed and bound again on the same
/// port while connections it accepted linger.
pub fn listen(addr: SocketAddr) -> std::io::Result<TcpListener> {
    let s = if addr.is_ipv4() {
        TcpSocket::new_v4()?
    } else {
        TcpSocket::new_v6()?
    };
    s.set_reuseaddr(true)?;
    s.bind(addr)?;
    s.listen(16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unix_time_to_utc() {
        // 2026-12-17 14:30:25.25 UTC.
        let t = 1_797_517_825.25;
        assert_eq!(time_of_day(t), Time::new(14, 30, 25, 250_000_000));
        assert_eq!(date_of(t), Date::new(2026, 12, 17));
        assert_eq!(date_of(0.0), Date::new(1970, 1, 1));
        assert_eq!(date_of(951_782_400.0), Date::new(2000, 2, 29));
        assert_eq!(period(5.0, 10.0), Duration::from_millis(20));
    }
}

/// A small kinematic vehicle for twins' tests (and any test that needs a [`SimVehicle`](crate::twin::SimVehicle)
/// without the daemon's model): thrust drives speed (100 % = `max_speed`), the thrust
/// difference of two thrusters or a rudder turns it, and a course command is held by a
/// proportional heading and speed loop. Time advances only through [`Self::step`].
#[derive(Debug)]
pub struct KinematicVehicle {
    inner: std::sync::Mutex<Kin>,
}

#[derive(Debug, Clone, Copy)]
struct Kin {
    state: crate::twin::VehicleState,
    thrust: f64,
    turn: f64,
    course: Option<backseat_protocols::msg::CourseCommand>,
    max_speed: f64,
}

impl KinematicVehicle {
    /// At rest at `lat_deg`, `lon_deg`, heading north, at Unix time `time_s`.
    pub fn new(lat_deg: f64, lon_deg: f64, time_s: f64) -> KinematicVehicle {
        KinematicVehicle {
            inner: std::sync::Mutex::new(Kin {
                state: crate::twin::VehicleState {
                    time_s,
                    lat_deg,
                    lon_deg,
                    battery_v: 16.2,
                    ..Default::default()
                },
                thrust: 0.0,
                turn: 0.0,
                course: None,
                max_speed: 2.0,
            }),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Kin> {
        // Updated in short sections that leave it consistent.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Advance by `dt` seconds.
    pub fn step(&self, dt: f64) {
        let mut k = self.lock();
        if let Some(c) = k.course {
            let err = (c.heading_deg - k.state.heading_deg + 540.0).rem_euclid(360.0) - 180.0;
            k.turn = (err / 45.0).clamp(-1.0, 1.0);
            k.thrust = (c.speed_mps / k.max_speed).clamp(0.0, 1.0);
        }
        let target = k.thrust * k.max_speed;
        let speed = k.state.speed_mps + (target - k.state.speed_mps) * (dt / 1.0).min(1.0);
        let rate = 30.0 * k.turn;
        let heading = (k.state.heading_deg + rate * dt).rem_euclid(360.0);
        let (s, c) = heading.to_radians().sin_cos();
        let north = speed * c * dt;
        let east = speed * s * dt;
        let st = &mut k.state;
        st.lat_deg += north / 111_320.0;
        st.lon_deg += east / (111_320.0 * st.lat_deg.to_radians().cos().max(1e-6));
        st.x_m += east;
        st.y_m += north;
        st.heading_deg = heading;
        st.cog_deg = heading;
        st.speed_mps = speed;
        st.sog_mps = speed;
        st.yaw_rate_dps = rate;
        st.time_s += dt;
    }

    /// The last thrust command as (mean thrust, turn), each −1…1.
    pub fn actuators(&self) -> (f64, f64) {
        let k = self.lock();
        (k.thrust, k.turn)
    }

    /// The course being held, if any.
    pub fn course(&self) -> Option<backseat_protocols::msg::CourseCommand> {
        self.lock().course
    }
}

impl crate::twin::SimVehicle for KinematicVehicle {
    fn state(&self) -> crate::twin::VehicleState {
        self.lock().state
    }

    fn set_thrust(&self, cmd: &backseat_protocols::msg::ThrustCommand) {
        let mut k = self.lock();
        k.course = None;
        let fin = |v: f64| {
            if v.is_finite() {
                v.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        let (t, turn) = match cmd.thrusters.as_slice() {
            [l, r, ..] => ((fin(*l) + fin(*r)) / 2.0, (fin(*l) - fin(*r)) / 2.0),
            [t] => (fin(*t), fin(cmd.rudders.first().copied().unwrap_or(0.0))),
            [] => (0.0, 0.0),
        };
        k.thrust = t;
        k.turn = turn;
    }

    fn set_course(&self, cmd: Option<backseat_protocols::msg::CourseCommand>) {
        let mut k = self.lock();
        k.course = cmd;
        if cmd.is_none() {
            k.thrust = 0.0;
            k.turn = 0.0;
        }
    }
}
