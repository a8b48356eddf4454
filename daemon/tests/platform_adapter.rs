//! The platform adapter and safety core in-process, on a mock clock (issue: the gateway
//! daemon's supervision tests): a driver's readings and the bus's DESIRED_* in, setpoints
//! out. Stale nav must stop the thrusters within `nav_stale_after` plus one control tick;
//! a front seat that revokes control, manual override, all-stop and stale commands all
//! stop them; and they come back when the cause clears, without a restart.

use std::sync::Arc;
use std::time::Duration;

use backseat::bus::{Bus, BusConfig, Value, Var};
use backseat::clock::{Clock, MockClock, Timestamp};
use backseat::config::PlatformKind;
use backseat::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo};
use backseat::platform::mixer::MixerConfig;
use backseat::platform::safety::SafetyConfig;
use backseat_drivers::driver::{readings_channel, setpoint_channel, SetpointRx, Tagged};
use backseat_drivers::{Accepts, DriverId};
use backseat_protocols::msg::{
    FixQuality, FrontSeatState, FrontSeatStatus, LinkHealth, LinkState, NavFix, Reading, Setpoint,
};
use tokio::sync::{mpsc, watch};

const STALE: Duration = Duration::from_secs(2);
const TICK: Duration = Duration::from_millis(100);

struct Rig {
    bus: Bus,
    mock: MockClock,
    tx: mpsc::Sender<Tagged>,
    sp: SetpointRx,
    poster: backseat::bus::Client,
    states: backseat::bus::Client,
    _stop: watch::Sender<bool>,
}

impl Rig {
    async fn new() -> Rig {
        Rig::with_drivers(vec![DriverInfo {
            name: "esc".into(),
            accepts: Accepts::Thrust,
            navigation: true,
        }])
        .await
    }

    /// A rig whose driver 0 is `drivers[0]` (its setpoint is the one read) and its
    /// link up and front seat accepting; the others report nothing until told.
    async fn with_drivers(drivers: Vec<DriverInfo>) -> Rig {
        let (clock, mock) = Clock::mock(Timestamp::from_secs_f64(1_000_000.0));
        let bus = Bus::new(clock, BusConfig::default());
        let (tx, rx) = readings_channel(64);
        let (sp_tx, sp) = setpoint_channel();
        let mut setpoints = vec![Arc::new(sp_tx)];
        let (rq_tx, _rq_rx) = mpsc::channel(4);
        let mut requests = vec![rq_tx];
        for _ in 1..drivers.len() {
            setpoints.push(Arc::new(setpoint_channel().0));
            requests.push(mpsc::channel(4).0);
        }
        let (stop_tx, stop_rx) = watch::channel(false);
        let cfg = AdapterConfig {
            kind: PlatformKind::Drivers,
            nav_stale_after: STALE,
            command_stale_after: Duration::from_secs(2),
            status_period: Duration::from_secs(5),
            control_rate_hz: 1.0 / TICK.as_secs_f64(),
            safety: SafetyConfig::default(),
            mixer: MixerConfig::default(),
            geodesy: backseat::geodesy::Geodesy::new(43.8253, -70.3304).ok(),
            takeover_on_deploy: false,
            release_on_stop: false,
            drivers,
        };
        let states = bus.connect("watcher", Default::default()).unwrap();
        states.subscribe("BACKSEAT_STATE", Duration::ZERO);
        tokio::spawn(adapter::run(
            bus.clone(),
            cfg,
            AdapterIo {
                readings: rx,
                setpoints,
                requests,
                shutdown: stop_rx,
            },
            None,
        ));
        let poster = bus.connect("test", Default::default()).unwrap();
        let r = Rig {
            bus,
            mock,
            tx,
            sp,
            poster,
            states,
            _stop: stop_tx,
        };
        r.reading(Reading::Link(LinkHealth::new(LinkState::Up)))
            .await;
        r.frontseat(FrontSeatState::AcceptingCommands, "").await;
        r
    }

    async fn reading(&self, r: Reading) {
        self.reading_from(0, r).await;
    }

    async fn reading_from(&self, driver: u16, r: Reading) {
        self.tx
            .send(Tagged {
                driver: DriverId(driver),
                reading: r,
            })
            .await
            .unwrap();
        settle().await;
    }

    async fn frontseat(&self, state: FrontSeatState, detail: &str) {
        self.reading(Reading::FrontSeat(FrontSeatStatus {
            state,
            ignoring_commands: false,
            detail: detail.into(),
        }))
        .await;
    }

    async fn fix(&self) {
        self.reading(Reading::Fix(NavFix {
            lat_deg: 43.8253,
            lon_deg: -70.3304,
            quality: FixQuality::Gps,
            ..Default::default()
        }))
        .await;
    }

    async fn post(&self, name: &str, v: Value) {
        self.poster
            .publish(Var::new(name, v, "", self.bus.now()))
            .unwrap();
        settle().await;
    }

    /// Drive: helm DRIVE and fresh thrust/rudder commands.
    async fn command(&self, thrust: f64) {
        self.post("IVPHELM_STATE", Value::String("DRIVE".into()))
            .await;
        self.post("DESIRED_THRUST", Value::Double(thrust)).await;
        self.post("DESIRED_RUDDER", Value::Double(0.0)).await;
    }

    fn setpoint(&self) -> Setpoint {
        self.sp.current(Duration::from_secs(10))
    }

    fn last_state(&self) -> String {
        let mut m = Vec::new();
        self.states.try_recv_many(&mut m, usize::MAX);
        m.last().map(|v| v.value.to_string()).unwrap_or_default()
    }

    /// Advance both clocks (the bus's mock time and tokio's paused time).
    async fn advance(&self, d: Duration) {
        self.mock.advance(d);
        tokio::time::advance(d).await;
        settle().await;
    }
}

/// Let the adapter run what is ready.
async fn settle() {
    for _ in 0..20 {
        tokio::task::yield_now().await;
    }
}

#[tokio::test(start_paused = true)]
async fn stale_nav_stops_within_the_threshold_plus_one_tick_and_recovers() {
    let r = Rig::new().await;
    r.fix().await;
    r.command(50.0).await;
    assert!(matches!(r.setpoint(), Setpoint::Thrust(ref t) if t.thrusters == [0.5]));
    // Nav keeps coming for a while: still commanding.
    for _ in 0..5 {
        r.advance(Duration::from_millis(300)).await;
        r.fix().await;
        r.command(50.0).await;
    }
    assert!(!r.setpoint().is_stop());
    let _ = r.last_state();
    // Nav stops. Just before the threshold the thrusters still run...
    r.advance(STALE - Duration::from_millis(150)).await;
    r.command(50.0).await;
    assert!(!r.setpoint().is_stop(), "stopped before nav was stale");
    // ...and one control tick after it, they are stopped.
    r.advance(Duration::from_millis(150) + TICK).await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    assert_eq!(r.last_state(), "FS_ERROR:FS_NOT_PROVIDING_DATA");
    // Nav is back: COMMAND again without a restart.
    r.fix().await;
    r.command(50.0).await;
    assert!(!r.setpoint().is_stop());
    assert_eq!(r.last_state(), "COMMAND");
}

#[tokio::test(start_paused = true)]
async fn revoked_control_override_allstop_and_stale_commands_stop() {
    let r = Rig::new().await;
    r.fix().await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    // The front seat takes control back: LISTEN, stop; given back: COMMAND.
    r.frontseat(FrontSeatState::InControl, "control revoked")
        .await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    assert_eq!(r.last_state(), "LISTEN");
    r.frontseat(FrontSeatState::AcceptingCommands, "").await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    // Manual override.
    r.post("MOOS_MANUAL_OVERRIDE", Value::String("true".into()))
        .await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    r.post("MOOS_MANUAL_OVERRIDE", Value::String("false".into()))
        .await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    // All-stop from the helm.
    r.post("IVPHELM_ALLSTOP", Value::String("NothingToDo".into()))
        .await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    r.post("IVPHELM_ALLSTOP", Value::String("clear".into()))
        .await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    // The controller stops posting: its last command goes stale and becomes a stop.
    r.fix().await;
    r.advance(Duration::from_millis(1500)).await;
    r.fix().await;
    r.advance(Duration::from_millis(700)).await;
    r.fix().await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    // The helm parks: HELM_ERROR, stop.
    r.post("IVPHELM_STATE", Value::String("PARK".into())).await;
    assert_eq!(r.last_state(), "HELM_ERROR:HELM_PARK");
    assert_eq!(r.setpoint(), Setpoint::Stop);
    // The link drops: FS_ERROR, and back.
    r.command(40.0).await;
    r.reading(Reading::Link(LinkHealth::new(LinkState::Down)))
        .await;
    r.frontseat(FrontSeatState::NotConnected, "link lost").await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    assert_eq!(r.last_state(), "FS_ERROR:FS_NOT_CONNECTED");
    r.reading(Reading::Link(LinkHealth::new(LinkState::Up)))
        .await;
    r.frontseat(FrontSeatState::AcceptingCommands, "").await;
    r.fix().await;
    r.command(40.0).await;
    assert_eq!(r.last_state(), "COMMAND");
    assert!(!r.setpoint().is_stop());
}

fn fix_at(lat: f64) -> Reading {
    Reading::Fix(NavFix {
        lat_deg: lat,
        lon_deg: -70.3304,
        quality: FixQuality::Gps,
        ..Default::default()
    })
}

fn frontseat_state(state: FrontSeatState) -> Reading {
    Reading::FrontSeat(FrontSeatStatus {
        state,
        ignoring_commands: false,
        detail: String::new(),
    })
}

/// With several drivers reporting a front seat, the least permissive decides: ESCs that
/// accept commands do not outvote an autopilot whose pilot has the boat.
#[tokio::test(start_paused = true)]
async fn the_least_permissive_front_seat_decides() {
    let r = Rig::with_drivers(vec![
        DriverInfo {
            name: "esc".into(),
            accepts: Accepts::Thrust,
            navigation: true,
        },
        DriverInfo {
            name: "autopilot".into(),
            accepts: Accepts::Course,
            navigation: true,
        },
    ])
    .await;
    r.reading_from(1, Reading::Link(LinkHealth::new(LinkState::Up)))
        .await;
    r.reading_from(1, frontseat_state(FrontSeatState::InControl))
        .await;
    r.fix().await;
    r.command(40.0).await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    assert_eq!(r.last_state(), "LISTEN");
    r.reading_from(1, frontseat_state(FrontSeatState::AcceptingCommands))
        .await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    assert_eq!(r.last_state(), "COMMAND");
    // One of them ignoring commands is an error for the vehicle.
    r.reading_from(
        1,
        Reading::FrontSeat(FrontSeatStatus {
            state: FrontSeatState::AcceptingCommands,
            ignoring_commands: true,
            detail: String::new(),
        }),
    )
    .await;
    assert_eq!(r.setpoint(), Setpoint::Stop);
    assert_eq!(r.last_state(), "FS_ERROR:FS_IGNORING_COMMANDS");
}

/// `navigation = false`: the driver's fixes are neither posted nor count as data.
#[tokio::test(start_paused = true)]
async fn a_driver_without_navigation_is_not_a_nav_source() {
    let r = Rig::with_drivers(vec![
        DriverInfo {
            name: "esc".into(),
            accepts: Accepts::Thrust,
            navigation: true,
        },
        DriverInfo {
            name: "autopilot".into(),
            accepts: Accepts::Nothing,
            navigation: false,
        },
    ])
    .await;
    let nav = r.bus.connect("nav_watch", Default::default()).unwrap();
    nav.subscribe("NAV_LAT", Duration::ZERO);
    r.reading_from(1, fix_at(43.9)).await;
    r.command(40.0).await;
    assert_eq!(r.setpoint(), Setpoint::Stop, "commanded on a non-nav fix");
    let mut m = Vec::new();
    nav.try_recv_many(&mut m, usize::MAX);
    assert!(m.is_empty(), "NAV_LAT posted from a non-nav driver: {m:?}");
    // The nav driver's fix is navigation.
    r.reading_from(0, fix_at(43.8253)).await;
    r.command(40.0).await;
    assert!(!r.setpoint().is_stop());
    assert_eq!(r.last_state(), "COMMAND");
    nav.try_recv_many(&mut m, usize::MAX);
    assert!(m.iter().all(|v| v.value.as_f64() == Some(43.8253)), "{m:?}");
}
