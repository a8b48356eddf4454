//! What the back seat knows of the vehicle at the other end of a MAVLink link (platforms
//! spec §1d, §1c): which system is the autopilot, its last HEARTBEAT (type, mode, armed,
//! system status, the MAVLink version it speaks), whether its heartbeat is lost, and
//! whether it rebooted. From that it decides the front seat's state the safety core
//! sees: **AcceptingCommands only while the vehicle is GUIDED and armed**; IN_CONTROL
//! while it runs its own navigation (AUTO, RTL, LOITER, ...); IDLE otherwise (MANUAL,
//! HOLD, disarmed), with the reason in `detail` ("pilot switched to HOLD"); NOT_CONNECTED
//! before the first heartbeat and once it has been silent for `timeout`.
//!
//! Pure: time is passed in (tokio's [`Instant`], so tests pause and advance it); the
//! driver feeds it frames and asks it what changed.

use std::time::Duration;

use backseat_protocols::mavlink::{mode, rover_mode_is_autonomous, Heartbeat, Target};
use backseat_protocols::msg::{FrontSeatState, FrontSeatStatus};
use mavlink::MavlinkVersion;
use tokio::time::Instant;

/// A boot clock that went back by more than this is a reboot (UDP may reorder a few
/// frames, so a small step back is not one).
const REBOOT_STEP_BACK_MS: u32 = 1000;

/// What a heartbeat changed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HeartbeatChange {
    /// The first heartbeat from this vehicle (in this session or after a loss).
    pub regained: bool,
    /// The mode changed (old, new).
    pub mode: Option<(Option<u32>, u32)>,
    /// The armed state changed.
    pub armed: Option<bool>,
    /// The system status changed.
    pub status: Option<u8>,
    /// The version it speaks changed.
    pub version: Option<MavlinkVersion>,
}

/// The vehicle as last heard.
#[derive(Debug, Clone)]
pub struct Vehicle {
    want_system: Option<u8>,
    target: Option<Target>,
    last: Option<Heartbeat>,
    version: MavlinkVersion,
    last_heard: Option<Instant>,
    lost: bool,
    boot_ms: Option<u32>,
    timeout: Duration,
    /// The mode we asked for last (so a change we did not ask for is the pilot's).
    requested_mode: Option<u32>,
    /// Why the vehicle left GUIDED, kept until it is back in GUIDED.
    left_guided: Option<String>,
    /// The last takeover failure, kept until the vehicle accepts commands.
    takeover_error: Option<String>,
}

impl Vehicle {
    /// A tracker for `system` (`None`: the first autopilot heard), lost after `timeout`.
    pub fn new(system: Option<u8>, timeout: Duration) -> Vehicle {
        Vehicle {
            want_system: system,
            target: None,
            last: None,
            version: MavlinkVersion::V2,
            last_heard: None,
            lost: false,
            boot_ms: None,
            timeout,
            requested_mode: None,
            left_guided: None,
            takeover_error: None,
        }
    }

    /// Where commands go, once the autopilot is known.
    pub fn target(&self) -> Option<Target> {
        self.target
    }

    /// The last heartbeat.
    pub fn heartbeat(&self) -> Option<&Heartbeat> {
        self.last.as_ref()
    }

    /// The version the vehicle last spoke.
    pub fn version(&self) -> MavlinkVersion {
        self.version
    }

    /// Whether a frame from `system`/`component` is the autopilot's.
    pub fn is_vehicle(&self, system: u32, component: u8) -> bool {
        self.target
            .is_some_and(|t| u32::from(t.system) == system && t.component == component)
    }

    /// Take a HEARTBEAT from `system`/`component` in `version`; `None` when it is not the
    /// vehicle's (a GCS, another companion, another vehicle).
    pub fn on_heartbeat(
        &mut self,
        now: Instant,
        system: u32,
        component: u8,
        version: MavlinkVersion,
        hb: Heartbeat,
    ) -> Option<HeartbeatChange> {
        if !hb.is_autopilot() {
            return None;
        }
        let system = u8::try_from(system).ok()?;
        match (self.target, self.want_system) {
            (Some(t), _) if t.system != system || t.component != component => return None,
            (None, Some(w)) if w != system => return None,
            _ => {}
        }
        self.target = Some(Target { system, component });
        let mut ch = HeartbeatChange {
            regained: self.lost || self.last_heard.is_none(),
            ..Default::default()
        };
        let prev = self.last;
        if prev.map(|p| p.custom_mode) != Some(hb.custom_mode) {
            ch.mode = Some((prev.map(|p| p.custom_mode), hb.custom_mode));
            let was_guided = prev.is_some_and(|p| p.custom_mode == mode::GUIDED);
            if hb.custom_mode == mode::GUIDED {
                self.left_guided = None;
            } else if was_guided {
                let name = hb.mode_name();
                self.left_guided = Some(if self.requested_mode == Some(hb.custom_mode) {
                    format!("back seat switched to {name}")
                } else {
                    format!("pilot switched to {name}")
                });
            }
            if self.requested_mode == Some(hb.custom_mode) {
                self.requested_mode = None;
            }
        }
        if prev.map(|p| p.armed) != Some(hb.armed) {
            ch.armed = Some(hb.armed);
        }
        if prev.map(|p| p.system_status) != Some(hb.system_status) {
            ch.status = Some(hb.system_status);
        }
        if prev.is_none() || self.version != version {
            ch.version = Some(version);
        }
        self.version = version;
        self.last = Some(hb);
        self.last_heard = Some(now);
        self.lost = false;
        if hb.custom_mode == mode::GUIDED && hb.armed {
            self.takeover_error = None;
        }
        Some(ch)
    }

    /// When the heartbeat will count as lost (if nothing more is heard).
    pub fn lost_at(&self) -> Option<Instant> {
        if self.lost {
            return None;
        }
        self.last_heard.map(|t| t + self.timeout)
    }

    /// Check for a lost heartbeat at `now`; `true` the first time it is found lost.
    pub fn check_lost(&mut self, now: Instant) -> bool {
        match self.last_heard {
            Some(t) if !self.lost && now.saturating_duration_since(t) >= self.timeout => {
                self.lost = true;
                // A rebooted or restarted vehicle starts its boot clock again.
                self.boot_ms = None;
                true
            }
            _ => false,
        }
    }

    /// Whether the heartbeat is lost.
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    /// Take the boot time of a vehicle message; `true` if the vehicle rebooted (its boot
    /// clock went back by more than a second).
    pub fn on_boot_time(&mut self, ms: u32) -> bool {
        let rebooted = self
            .boot_ms
            .is_some_and(|prev| ms.saturating_add(REBOOT_STEP_BACK_MS) < prev);
        self.boot_ms = Some(if rebooted {
            ms
        } else {
            self.boot_ms.map_or(ms, |p| p.max(ms))
        });
        rebooted
    }

    /// Note that the back seat asked for `custom_mode` (HOLD on release, GUIDED on
    /// deploy), so the change is not taken for the pilot's.
    pub fn requested_mode(&mut self, custom_mode: u32) {
        self.requested_mode = Some(custom_mode);
    }

    /// Note a failed takeover (shown in the front seat's detail until it is in GUIDED
    /// and armed).
    pub fn takeover_failed(&mut self, why: String) {
        self.takeover_error = Some(why);
    }

    /// Whether the vehicle takes our targets now: heard, not lost, GUIDED and armed.
    pub fn accepting(&self) -> bool {
        !self.lost
            && self
                .last
                .is_some_and(|h| h.custom_mode == mode::GUIDED && h.armed)
    }

    /// Whether it is in GUIDED (armed or not): a zero target still means something.
    pub fn guided(&self) -> bool {
        !self.lost && self.last.is_some_and(|h| h.custom_mode == mode::GUIDED)
    }

    /// The front seat's state for the safety core.
    pub fn frontseat(&self) -> FrontSeatStatus {
        let status = |state, detail: String| FrontSeatStatus {
            state,
            ignoring_commands: false,
            detail,
        };
        let Some(h) = self.last else {
            return status(
                FrontSeatState::NotConnected,
                "no heartbeat from the vehicle".into(),
            );
        };
        if self.lost {
            return status(
                FrontSeatState::NotConnected,
                format!("heartbeat lost for {:.1} s", self.timeout.as_secs_f64()),
            );
        }
        let name = h.mode_name();
        if h.custom_mode == mode::GUIDED && h.armed {
            return status(FrontSeatState::AcceptingCommands, "GUIDED, armed".into());
        }
        let mut detail = match &self.left_guided {
            Some(why) => why.clone(),
            None if h.custom_mode == mode::GUIDED => "GUIDED, disarmed".into(),
            None => format!("mode {name}{}", if h.armed { "" } else { ", disarmed" }),
        };
        if let Some(e) = &self.takeover_error {
            detail.push_str("; ");
            detail.push_str(e);
        }
        let state = if rover_mode_is_autonomous(h.custom_mode) {
            FrontSeatState::InControl
        } else {
            FrontSeatState::Idle
        };
        status(state, detail)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hb(custom_mode: u32, armed: bool) -> Heartbeat {
        Heartbeat {
            mav_type: 11,
            autopilot: 3,
            custom_mode,
            armed,
            system_status: 4,
        }
    }

    #[tokio::test(start_paused = true)]
    async fn accepting_only_in_guided_and_armed_and_why_not() {
        let mut v = Vehicle::new(None, Duration::from_secs(3));
        assert_eq!(v.frontseat().state, FrontSeatState::NotConnected);
        let t0 = Instant::now();
        let ch = v
            .on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::MANUAL, false))
            .unwrap();
        assert!(ch.regained);
        assert_eq!(ch.mode, Some((None, mode::MANUAL)));
        assert_eq!(
            v.frontseat(),
            FrontSeatStatus {
                state: FrontSeatState::Idle,
                ignoring_commands: false,
                detail: "mode MANUAL, disarmed".into()
            }
        );
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, false));
        assert_eq!(v.frontseat().detail, "GUIDED, disarmed");
        assert!(!v.accepting() && v.guided());
        let ch = v
            .on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, true))
            .unwrap();
        assert_eq!(ch.armed, Some(true));
        assert!(!ch.regained);
        assert!(v.accepting());
        assert_eq!(v.frontseat().state, FrontSeatState::AcceptingCommands);
        // The pilot takes over.
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::HOLD, true));
        assert_eq!(
            (v.frontseat().state, v.frontseat().detail.as_str()),
            (FrontSeatState::Idle, "pilot switched to HOLD")
        );
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::AUTO, true));
        assert_eq!(v.frontseat().state, FrontSeatState::InControl);
        assert_eq!(v.frontseat().detail, "pilot switched to HOLD");
        // Back in GUIDED, then we release to HOLD ourselves.
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, true));
        v.requested_mode(mode::HOLD);
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::HOLD, true));
        assert_eq!(v.frontseat().detail, "back seat switched to HOLD");
    }

    #[tokio::test(start_paused = true)]
    async fn other_senders_are_not_the_vehicle() {
        let mut v = Vehicle::new(Some(2), Duration::from_secs(3));
        let t0 = Instant::now();
        // A GCS (autopilot INVALID) and another system are ignored.
        let gcs = Heartbeat {
            autopilot: 8,
            ..hb(0, false)
        };
        assert!(v.on_heartbeat(t0, 2, 1, MavlinkVersion::V2, gcs).is_none());
        assert!(v
            .on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(0, false))
            .is_none());
        assert!(v
            .on_heartbeat(t0, 2, 1, MavlinkVersion::V1, hb(0, false))
            .is_some());
        assert_eq!(v.version(), MavlinkVersion::V1);
        assert!(v.is_vehicle(2, 1));
        assert!(!v.is_vehicle(2, 190));
        assert!(v
            .on_heartbeat(t0, 2, 190, MavlinkVersion::V2, hb(0, false))
            .is_none());
    }

    #[tokio::test(start_paused = true)]
    async fn heartbeat_loss_and_recovery() {
        let mut v = Vehicle::new(None, Duration::from_secs(3));
        let t0 = Instant::now();
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, true));
        assert_eq!(v.lost_at(), Some(t0 + Duration::from_secs(3)));
        assert!(!v.check_lost(t0 + Duration::from_millis(2900)));
        assert!(v.check_lost(t0 + Duration::from_secs(3)));
        assert!(!v.check_lost(t0 + Duration::from_secs(4)), "only once");
        assert!(!v.accepting());
        let fs = v.frontseat();
        assert_eq!(fs.state, FrontSeatState::NotConnected);
        assert!(fs.detail.contains("lost"), "{fs:?}");
        let ch = v
            .on_heartbeat(
                t0 + Duration::from_secs(5),
                1,
                1,
                MavlinkVersion::V2,
                hb(mode::GUIDED, true),
            )
            .unwrap();
        assert!(ch.regained);
        assert!(v.accepting());
    }

    #[test]
    fn reboots_are_a_boot_clock_going_back() {
        let mut v = Vehicle::new(None, Duration::from_secs(3));
        assert!(!v.on_boot_time(50_000));
        assert!(!v.on_boot_time(50_100));
        assert!(!v.on_boot_time(49_800), "reordered, not a reboot");
        assert!(v.on_boot_time(1_200));
        assert!(!v.on_boot_time(1_300));
    }

    #[test]
    fn takeover_errors_show_until_accepting() {
        let mut v = Vehicle::new(None, Duration::from_secs(3));
        let t0 = Instant::now();
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, false));
        v.takeover_failed("arm refused: DENIED".into());
        assert_eq!(
            v.frontseat().detail,
            "GUIDED, disarmed; arm refused: DENIED"
        );
        v.on_heartbeat(t0, 1, 1, MavlinkVersion::V2, hb(mode::GUIDED, true));
        assert_eq!(v.frontseat().detail, "GUIDED, armed");
    }
}
