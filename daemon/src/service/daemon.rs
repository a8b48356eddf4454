//! The daemon (`backseat run`, and `backseat sim --platform NAME`): one bus, the MOOS
//! server or bridge, the platform (its drivers under supervision, the adapter and the
//! safety core, the simulated vehicle and twins where there are any), and the mission's
//! apps ticked by the one [`Runner`] — on the wall clock in `run`, on simulated time paced
//! by a warp in `sim`. No second copy of the app loop.
//!
//! Start-up: the config is validated and the mission loaded (any error stops start-up
//! before anything moves), the sockets are bound, the drivers started, and then
//! `READY=1`. The systemd watchdog is kicked from the helm loop on a vehicle and from
//! pShare's tick on a shoreside (`run --shoreside`, no helm). Shutdown (SIGTERM/SIGINT, or the sim's stop rule): `STOPPING=1`, every driver
//! gets a stop and the front seats are told, the adapter logs the stop, the runner ends
//! and the log is flushed, all within a second or two.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use backseat_drivers::driver::{readings_channel, setpoint_channel};
use backseat_drivers::{Accepts, Driver};
use backseat_protocols::msg::Request;
use tokio::sync::{mpsc, watch};

use super::notify::Notifier;
use super::supervisor::{self, SuperviseArgs, Supervised};
use crate::apps::logger::{LogSink, RotatingAlog, RotationConfig};
use crate::apps::runner::{Pace, Poke, RunOutcome, Runner, RunnerClock, StopRule, VehicleRun};
use crate::apps::setup::{add_apps, AppSetup};
use crate::apps::HelmFactory;
use crate::bus::{Bus, BusConfig};
use crate::clock::Clock;
use crate::config::share::Role as ShareRole;
use crate::config::{Config, MoosMode, PlatformKind};
use crate::geodesy::Geodesy;
use crate::mission::{
    load_vehicle, mission_name, LoadOptions, MissionError, VehicleMission, VehicleSpec,
};
use crate::moos::{bridge, server};
use crate::platform::adapter::{self, AdapterConfig, AdapterIo, DriverInfo, StatusSink};
use crate::platform::registry;
use crate::platform::sim::{run_physics, SimDriver, SimWorld};
use crate::vehicle::SimConfig;

/// Errors that stop the daemon from starting (or end it).
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The configuration.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The mission.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// A socket or file.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The bus.
    #[error("bus: {0}")]
    Bus(#[from] crate::bus::BusError),
    /// The app loop.
    #[error(transparent)]
    Run(#[from] crate::apps::runner::RunError),
    /// The app loop's thread failed.
    #[error("the app loop failed: {0}")]
    Join(String),
    /// The web map.
    #[error(transparent)]
    Web(#[from] crate::web::WebError),
}

/// The clock the daemon runs on.
#[derive(Debug, Clone)]
pub enum DaemonClock {
    /// The wall clock with MOOS warp (`run`).
    Wall(Clock),
    /// Simulated time starting at `start_epoch`, paced at `warp` × real time (`sim
    /// --platform`: real transports need real time).
    Simulated {
        /// Unix seconds at the start.
        start_epoch: f64,
        /// Simulated seconds per wall second.
        warp: f64,
    },
}

/// A platform made of twins and real drivers (`backseat sim --platform NAME`), built by
/// the twin family's setup from the shared simulated vehicle.
pub struct TwinPlatform {
    /// The drivers, with their names.
    pub drivers: Vec<(String, Arc<dyn Driver>)>,
    /// The twins' tasks (ended at shutdown by the `watch` they were given).
    pub tasks: Vec<tokio::task::JoinHandle<()>>,
    /// Guards that keep ptys and sockets open for the run.
    pub guards: Vec<Box<dyn std::any::Any + Send>>,
}

/// What a twin setup is given besides the world.
#[derive(Debug, Clone)]
pub struct TwinContext {
    /// Becomes true at shutdown; twins end then.
    pub shutdown: watch::Receiver<bool>,
    /// The daemon's clock (simulated time).
    pub clock: Clock,
    /// Simulated seconds per wall second.
    pub warp: f64,
    /// A private directory for ptys' links and sockets, removed at the end.
    pub dir: PathBuf,
}

/// Builds a [`TwinPlatform`] for the world.
pub type TwinSetup =
    Box<dyn FnOnce(Arc<SimWorld>, TwinContext) -> Result<TwinPlatform, String> + Send>;

static TWIN_DIRS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Removes a directory when dropped.
struct RemoveDir(PathBuf);

impl Drop for RemoveDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// What to run.
pub struct DaemonSpec {
    /// The validated config.
    pub config: Config,
    /// The clock.
    pub clock: DaemonClock,
    /// How helms are made.
    pub helm: HelmFactory,
    /// Seed.
    pub seed: u64,
    /// When the app loop stops on its own (sim); `run` stops only on shutdown.
    pub stop: StopRule,
    /// Deploy pokes made once the vehicle is ready (sim); none in `run`.
    pub deploy: Vec<Poke>,
    /// Later pokes.
    pub pokes: Vec<Poke>,
    /// Twins and drivers instead of the config's platform (sim --platform).
    pub twins: Option<TwinSetup>,
    /// systemd notifications.
    pub notifier: Arc<Notifier>,
    /// Reports the MOOS address once bound (tests, the CLI's banner).
    pub on_bound: Option<Box<dyn FnOnce(std::net::SocketAddr) + Send>>,
}

/// How a daemon run ended.
#[derive(Debug)]
pub struct DaemonReport {
    /// The app loop's outcome.
    pub outcome: Option<RunOutcome>,
    /// What the vehicle did (as `backseat sim` records it).
    pub records: Vec<crate::sim::VehicleRecord>,
    /// The `.alog` files written.
    pub logs: Vec<PathBuf>,
    /// The vehicle's name.
    pub vehicle: String,
}

/// Load the config's mission for the vehicle.
pub fn load_mission(config: &Config) -> Result<VehicleMission, MissionError> {
    let load = LoadOptions {
        source: &config.mission.source,
        macros: &config.mission.macros,
        bhv_files: &config.mission.bhv,
    };
    let name = config.vehicle.name.clone().or_else(|| {
        (config.moos.community != crate::config::moos::DEFAULT_COMMUNITY)
            .then(|| config.moos.community.clone())
    });
    let spec = name.as_ref().map(|n| VehicleSpec {
        name: n.clone(),
        macros: vec![("VNAME".to_string(), n.clone())],
    });
    load_vehicle(&load, spec.as_ref())
}

/// The datum: the config's, else the mission's.
pub fn datum(config: &Config, m: &VehicleMission) -> Option<Geodesy> {
    config
        .vehicle
        .datum
        .or_else(|| m.moos.origin())
        .and_then(|(lat, lon)| Geodesy::new(lat, lon).ok())
}

/// The node reporter's overrides from `[vehicle]`.
fn node_overrides(config: &Config) -> Vec<(String, String)> {
    let mut v = Vec::new();
    if let Some(t) = &config.vehicle.kind {
        v.push(("platform_type".to_string(), t.clone()));
    }
    if let Some(l) = config.vehicle.length {
        v.push(("platform_length".to_string(), l.to_string()));
    }
    v
}

/// The simulator's config: the mission's uSimMarineV22 (or uSimMarine) block with the
/// `[sim]` overrides.
pub fn sim_config(config: &Config, m: &VehicleMission) -> Result<SimConfig, MissionError> {
    let (name, block) = ["uSimMarineV22", "uSimMarine"]
        .iter()
        .find_map(|n| m.moos.block(n).map(|b| (*n, Some(b))))
        .unwrap_or(("uSimMarineV22", None));
    let mut p = block.map(crate::mission::pairs).unwrap_or_default();
    p.extend(config.platform.sim.iter().cloned());
    let r = if name == "uSimMarine" {
        SimConfig::from_legacy_pairs(&p)
    } else {
        SimConfig::from_pairs(&p)
    };
    r.map_err(|e| crate::mission::app_err(&m.name, name, e))
}

/// Check a config completely without opening any device or socket: the mission loads,
/// every app builds (helm, controller, reporter, ...), every driver builds.
pub fn check(config: &Config, helm: &HelmFactory) -> Result<Vec<String>, DaemonError> {
    let m = load_mission(config)?;
    let mut notes = Vec::new();
    let (clock, _mock) = Clock::mock(crate::clock::Timestamp::from_secs_f64(1e9));
    let bus = Bus::new(
        clock,
        BusConfig {
            community: m.name.clone(),
        },
    );
    let mut v = VehicleRun::new(&m.name, bus.clone(), None)?;
    let nodes = node_overrides(config);
    // The fleet apps are built on an in-memory network: check opens no socket.
    let net = crate::fleet::link::SimNet::new(bus.clock().clone(), Default::default());
    let fleet = fleet_setup(config, net.factory(), None, 1.0, None);
    let setup = app_setup(config, helm, 1, 1e9, &nodes, fleet);
    add_apps(&setup, &m, &bus, &mut v, &mut notes)?;
    if config.platform.kind == PlatformKind::Sim && config.share.role != ShareRole::Shoreside {
        sim_config(config, &m)?;
    }
    for d in &config.platform.drivers {
        registry::build(d)?;
    }
    notes.insert(0, format!("apps: {}", v.app_names().join(", ")));
    Ok(notes)
}

/// The fleet setup of `[share]` (`None` when it is not enabled).
fn fleet_setup(
    config: &Config,
    link: crate::fleet::link::LinkFactory,
    port_db: Option<u16>,
    warp: f64,
    heartbeat: Option<crate::fleet::share::Heartbeat>,
) -> Option<crate::fleet::FleetSetup> {
    let s = &config.share;
    if !s.enabled {
        return None;
    }
    let ensure: Vec<String> = match s.role {
        ShareRole::Vehicle => vec!["pShare".into(), "pHostInfo".into(), "uFldNodeBroker".into()],
        ShareRole::Shoreside => vec![
            "pShare".into(),
            "pHostInfo".into(),
            "uFldShoreBroker".into(),
            "uFldNodeComms".into(),
        ],
    };
    Some(crate::fleet::FleetSetup {
        link,
        share: crate::fleet::share::ShareOptions {
            ignore_white_list: s.ignore_white_list,
            listen: s.listen.clone(),
            multicast_address: s.multicast_address,
            multicast_base_port: s.multicast_base_port,
            heartbeat,
        },
        shore: s.shore.clone(),
        port_db,
        warp: Some(warp),
        comms_range: s.comms_range,
        ensure,
    })
}

fn app_setup<'a>(
    config: &'a Config,
    helm: &'a HelmFactory,
    seed: u64,
    start_epoch: f64,
    nodes: &'a [(String, String)],
    fleet: Option<crate::fleet::FleetSetup>,
) -> AppSetup<'a> {
    AppSetup {
        helm,
        seed,
        start_epoch,
        simulate_vehicle: false,
        db_app: !matches!(config.moos.mode, MoosMode::Serve(_)),
        pid_overrides: &config.platform.controller,
        sim_overrides: &config.platform.sim,
        node_overrides: nodes,
        helm_tick: config.helm.tick_hz,
        helm_domain: &config.helm.domain,
        obstacle_file: None,
        mission_dir: crate::apps::setup::mission_dir(&config.mission.source),
        fleet,
    }
}

/// Run the daemon until `shutdown` resolves (or, in sim, until the stop rule).
pub async fn run(
    mut spec: DaemonSpec,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<DaemonReport, DaemonError> {
    let config = spec.config.clone();
    let mission = load_mission(&config)?;
    let geodesy = datum(&config, &mission);
    let vname = mission.name.clone();
    // The clock.
    let (clock, runner_clock, pace) = match &spec.clock {
        DaemonClock::Wall(c) => (c.clone(), RunnerClock::Wall(c.clone()), Pace::Fast),
        DaemonClock::Simulated { start_epoch, warp } => {
            let (c, mock) = Clock::mock(crate::clock::Timestamp::from_secs_f64(*start_epoch));
            (c, RunnerClock::Mock(mock), Pace::Warp(*warp))
        }
    };
    let warp = match &spec.clock {
        DaemonClock::Wall(c) => c.warp(),
        DaemonClock::Simulated { warp, .. } => *warp,
    };
    let bus = Bus::new(
        clock.clone(),
        BusConfig {
            community: vname.clone(),
        },
    );
    let (stop_tx, stop_rx) = watch::channel(false);

    // MOOS: bind before anything else, so a taken port stops start-up.
    let mut moos_port: Option<u16> = None;
    let moos_task = match &config.moos.mode {
        MoosMode::Serve(addr) => {
            let listener = tokio::net::TcpListener::bind(addr)
                .await
                .map_err(|source| DaemonError::Io {
                    what: format!("MOOS server on {addr}"),
                    source,
                })?;
            let local = listener.local_addr().map_err(|source| DaemonError::Io {
                what: "MOOS server".into(),
                source,
            })?;
            tracing::info!(addr = %local, "serving the bus over MOOS");
            moos_port = Some(local.port());
            if let Some(f) = spec.on_bound.take() {
                f(local);
            }
            let mut rx = stop_rx.clone();
            tokio::spawn(server::serve(
                listener,
                bus.clone(),
                config.moos.server.clone(),
                async move {
                    let _ = rx.wait_for(|s| *s).await;
                },
            ))
        }
        MoosMode::Off => tokio::spawn(async { Ok(()) }),
        MoosMode::Connect(b) => {
            let mut rx = stop_rx.clone();
            let b = b.clone();
            let bus = bus.clone();
            tokio::spawn(async move {
                bridge::run(bus, b, async move {
                    let _ = rx.wait_for(|s| *s).await;
                })
                .await;
                Ok(())
            })
        }
    };

    // The web map, beside the MOOS server, on the same stop signal.
    let web = match config.web.listen {
        Some(_) => {
            let setup = crate::web::mission_setup(&mission, config.web.clone());
            let feed = crate::web::Feed::Live(vec![(vname.clone(), bus.clone())]);
            let h = crate::web::start(setup, feed, stop_rx.clone()).await?;
            // As `sim --web` and `view` say it (the address of port 0 is known only now).
            eprintln!("backseat: web map on http://{}/", h.addr);
            Some(h)
        }
        None => None,
    };

    // The platform.
    let mut world_tasks = Vec::new();
    let mut guards: Vec<Box<dyn std::any::Any + Send>> = Vec::new();
    let mut drivers: Vec<(String, Arc<dyn Driver>)> = Vec::new();
    let start_s = clock.now().as_secs_f64();
    let mut twins_used = false;
    // Drivers configured with `navigation = false`.
    let mut no_nav: Vec<String> = Vec::new();
    let shoreside = config.share.enabled && config.share.role == ShareRole::Shoreside;
    let needs_world =
        !shoreside && (spec.twins.is_some() || config.platform.kind == PlatformKind::Sim);
    if needs_world {
        let sim_cfg = sim_config(&config, &mission)?;
        let pid_cfg = mission
            .moos
            .block("pMarinePIDV22")
            .or_else(|| mission.moos.block("pMarinePID"))
            .and_then(|b| {
                let mut p = crate::mission::pairs(b);
                p.extend(config.platform.controller.iter().cloned());
                crate::control::MarinePidConfig::from_pairs(&p).ok()
            });
        let world = SimWorld::new(
            &sim_cfg,
            geodesy,
            pid_cfg,
            config.platform.mixer.max_rudder,
            start_s,
        );
        world_tasks.push(tokio::spawn(run_physics(
            world.clone(),
            clock.clone(),
            // Every 100 ms of the clock's time; a mock clock has no pace of its own
            // (run_physics sees warp 1), so the tick is given in its paced wall time.
            Duration::from_secs_f64(0.1 / if clock.is_mock() { warp.max(1e-3) } else { 1.0 }),
            stop_rx.clone(),
        )));
        twins_used = spec.twins.is_some();
        match spec.twins.take() {
            Some(setup) => {
                let dir = std::env::temp_dir().join(format!(
                    "backseat-twins-{}-{}",
                    std::process::id(),
                    TWIN_DIRS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
                ));
                std::fs::create_dir_all(&dir).map_err(|source| DaemonError::Io {
                    what: format!("twin directory {}", dir.display()),
                    source,
                })?;
                guards.push(Box::new(RemoveDir(dir.clone())));
                let ctx = TwinContext {
                    shutdown: stop_rx.clone(),
                    clock: clock.clone(),
                    warp,
                    dir,
                };
                let tp = setup(world.clone(), ctx).map_err(|e| {
                    DaemonError::Mission(MissionError::Setup(format!("twins: {e}")))
                })?;
                drivers.extend(tp.drivers);
                world_tasks.extend(tp.tasks);
                guards.extend(tp.guards);
            }
            None => drivers.push((
                "sim".into(),
                Arc::new(SimDriver {
                    world: world.clone(),
                    nav_hz: Some(10.0),
                    warp,
                    accepts: Accepts::Thrust,
                }),
            )),
        }
    } else if config.platform.kind == PlatformKind::Drivers && !shoreside {
        for d in &config.platform.drivers {
            drivers.push((d.name.clone(), registry::build(d)?));
            if !d.navigation {
                no_nav.push(d.name.clone());
            }
        }
    }

    // The log first: its wildcard client sees every post from here on, the drivers'
    // and the adapter's first states included.
    let alog: Option<Box<dyn LogSink>> = match &config.logging.dir {
        Some(dir) => Some(Box::new(
            RotatingAlog::new(RotationConfig {
                dir: dir.clone(),
                prefix: format!("{}_{}", mission_name(&config.mission.source), vname),
                max_file_bytes: config.logging.max_file_bytes,
                max_files: config.logging.max_files,
                retry_secs: 10.0,
            })
            .map_err(|source| DaemonError::Io {
                what: format!("log directory {}", dir.display()),
                source,
            })?,
        )),
        None => None,
    };
    let mut v = VehicleRun::new(&vname, bus.clone(), alog)?;
    v.set_log_errors_fatal(false);
    if shoreside {
        v.set_shoreside();
    }

    // The adapter and the supervised drivers.
    let (readings_tx, readings_rx) = readings_channel(1024);
    let mut setpoints = Vec::new();
    let mut request_txs: Vec<mpsc::Sender<Request>> = Vec::new();
    let mut supervisors = Vec::new();
    let mut handles: Vec<Supervised> = Vec::new();
    for (i, (name, d)) in drivers.iter().enumerate() {
        let (sp_tx, _rx) = setpoint_channel();
        let sp_tx = Arc::new(sp_tx);
        let (rq_tx, rq_rx) = mpsc::channel(16);
        request_txs.push(rq_tx);
        let (h, task) = supervisor::spawn(SuperviseArgs {
            id: backseat_drivers::DriverId(u16::try_from(i).unwrap_or(u16::MAX)),
            name: name.clone(),
            driver: d.clone(),
            readings: readings_tx.clone(),
            setpoint: sp_tx.clone(),
            requests: rq_rx,
            shutdown: stop_rx.clone(),
            bus: bus.clone(),
        });
        tracing::info!(driver = %name, kind = d.kind(), link = %d.describe(), "driver started");
        handles.push(h);
        supervisors.push(task);
        setpoints.push(sp_tx);
    }
    drop(readings_tx);
    let adapter_cfg = AdapterConfig {
        kind: if twins_used {
            PlatformKind::Drivers
        } else {
            config.platform.kind
        },
        nav_stale_after: config.platform.nav_stale_after,
        command_stale_after: config.platform.command_stale_after,
        status_period: config.platform.status_period,
        control_rate_hz: config.platform.control_rate_hz,
        safety: config.platform.safety,
        mixer: config.platform.mixer.clone(),
        geodesy,
        takeover_on_deploy: config.platform.takeover_on_deploy,
        release_on_stop: config.platform.release_on_stop,
        drivers: drivers
            .iter()
            .map(|(n, d)| DriverInfo {
                name: n.clone(),
                accepts: d.accepts(),
                navigation: !no_nav.contains(n),
            })
            .collect(),
    };
    let notifier = spec.notifier.clone();
    let sink: StatusSink = Arc::new(move |s: &str| notifier.status(s));
    // A shoreside has no platform: no adapter, no safety core; its status line says
    // which vehicles it hears.
    let adapter_task = if shoreside {
        drop((readings_rx, setpoints, request_txs, sink, adapter_cfg));
        tokio::spawn(super::shore_status::run(
            bus.clone(),
            spec.notifier.clone(),
            stop_rx.clone(),
        ))
    } else {
        tokio::spawn(adapter::run(
            bus.clone(),
            adapter_cfg,
            AdapterIo {
                readings: readings_rx,
                setpoints,
                requests: request_txs,
                shutdown: stop_rx.clone(),
            },
            Some(sink),
        ))
    };

    // Test hook for drivers: `BACKSEAT_TEST_FAULT=panic:driver:NAME`.
    let fault_task = if config.faults.test_hooks {
        let client = bus.connect("backseat_driver_faults", Default::default())?;
        client.subscribe(crate::apps::runner::TEST_FAULT_VAR, Duration::ZERO);
        let handles = handles.clone();
        let mut rx = stop_rx.clone();
        Some(tokio::spawn(async move {
            let mut mail = Vec::new();
            loop {
                tokio::select! {
                    n = client.recv_many(&mut mail, 16) => {
                        if n == 0 { break; }
                        for m in mail.drain(..) {
                            if let Some(name) = m.value.as_str().and_then(|s| s.trim().strip_prefix("panic:driver:")) {
                                if let Some(h) = handles.iter().find(|h| h.name == name) {
                                    tracing::warn!(driver = name, "test fault: the driver panics");
                                    h.inject_panic();
                                }
                            }
                        }
                    }
                    _ = rx.wait_for(|s| *s) => break,
                }
            }
        }))
    } else {
        None
    };

    // The apps.
    let nodes = node_overrides(&config);
    let mut notes = Vec::new();
    let faults = config.share.faults;
    let mc_if = config
        .share
        .multicast_interface
        .unwrap_or(std::net::Ipv4Addr::UNSPECIFIED);
    let link: crate::fleet::link::LinkFactory = std::sync::Arc::new(move || {
        Box::new(crate::fleet::link::UdpLink::new(faults).with_multicast_interface(mc_if))
            as Box<dyn crate::fleet::link::Link>
    });
    // A shoreside has no helm: its watchdog heartbeat is pShare's tick (the app it runs
    // for), so a stalled app loop or a pShare that keeps failing trips the watchdog.
    let heartbeat = shoreside.then(|| {
        let n = spec.notifier.clone();
        crate::fleet::share::Heartbeat(Arc::new(move || n.helm_alive()))
    });
    let fleet = fleet_setup(&config, link, moos_port, warp, heartbeat);
    let setup = app_setup(&config, &spec.helm, spec.seed, start_s, &nodes, fleet);
    add_apps(&setup, &mission, &bus, &mut v, &mut notes)?;
    for n in &notes {
        tracing::info!("{n}");
    }
    let mut runner = Runner::with_clock(runner_clock, spec.stop.clone(), pace);
    runner.add_vehicle(v);
    if !spec.deploy.is_empty() {
        runner.set_deploy(spec.deploy.clone(), Duration::from_secs(2));
    } else {
        runner.set_deploy(Vec::new(), Duration::MAX);
    }
    for p in &spec.pokes {
        runner.add_poke(p.clone());
    }
    if config.faults.test_hooks {
        runner.enable_test_faults();
    }
    let notifier = spec.notifier.clone();
    runner.on_helm_tick(move || notifier.helm_alive());
    let cancel = runner.cancel_flag();
    let mut app_loop = tokio::task::spawn_blocking(move || {
        let r = runner.run(|_| {});
        (r, runner)
    });

    spec.notifier.ready();
    tracing::info!(vehicle = %vname, platform = config.platform.kind.as_str(), "backseat running");

    // Until shutdown or the end of the run.
    tokio::pin!(shutdown);
    let mut finished = None;
    tokio::select! {
        _ = &mut shutdown => {}
        r = &mut app_loop => finished = Some(r),
    }
    spec.notifier.stopping();
    tracing::info!("shutting down");
    // Stop the platform first: the adapter sends stops, drivers tell their devices.
    let _ = stop_tx.send(true);
    let _ = tokio::time::timeout(Duration::from_millis(800), adapter_task).await;
    for s in supervisors {
        let _ = tokio::time::timeout(Duration::from_millis(500), s).await;
    }
    for t in world_tasks {
        let _ = tokio::time::timeout(Duration::from_millis(200), t).await;
    }
    if let Some(t) = fault_task {
        t.abort();
    }
    // Then the app loop, which flushes the log with the stops in it.
    cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let joined = match finished {
        Some(r) => Some(r),
        None => tokio::time::timeout(Duration::from_millis(1000), &mut app_loop)
            .await
            .ok(),
    };
    let _ = tokio::time::timeout(Duration::from_millis(300), moos_task).await;
    if let Some(w) = web {
        w.join(Duration::from_millis(300)).await;
    }
    drop(guards);
    let (outcome, logs, records) = match joined {
        Some(Ok((r, runner))) => {
            let logs = runner.log_files();
            let records = runner.vehicles.iter().map(|v| v.record.clone()).collect();
            (Some(r?), logs, records)
        }
        Some(Err(e)) => return Err(DaemonError::Join(e.to_string())),
        None => {
            tracing::error!("the app loop did not stop in time");
            (None, Vec::new(), Vec::new())
        }
    };
    Ok(DaemonReport {
        outcome,
        records,
        logs,
        vehicle: vname,
    })
}
