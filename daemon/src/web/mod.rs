//! The map in the browser (issue 18): watch and command vehicles live, or replay logs —
//! what MOOS-IvP users get from pMarineViewer and alogview, served by the daemon itself
//! with nothing to install on the operator's laptop (spec §9 for what is drawn, §12.8 for
//! the logs, §12.10.5 for what pMarineViewer reads and posts).
//!
//! * [`server`]: the axum HTTP server: the embedded page ([`assets`]), `/ws` (a WebSocket
//!   per page: a `hello`, then `frame`s of what changed; commands back), `/api/stats`.
//! * [`scene`]: the state every page is drawn from (vehicles with trails, `VIEW_*`
//!   drawings by label, latest variables), sent as changes since the page's last frame.
//! * [`shapes`]: the `VIEW_*` and `NODE_REPORT` texts parsed into drawable objects.
//! * [`feed`]: the live source: one bus client per vehicle bus feeding the scene, and
//!   posting the page's commands. A page is never a bus client, so a slow browser never
//!   slows the bus: it gets fewer, fuller frames, and is dropped past `send_timeout`.
//! * [`commands`]: pMarineViewer's `button_*` and `action` entries, the all-stop
//!   (`MOOS_MANUAL_OVERRIDE=true`, see there), the page's messages.
//! * [`replay`]: `backseat view`: logs on one clock, a play head per page, plot series.
//!
//! Off unless configured (`[web] listen`, [`crate::config::web`]) or flagged (`--web
//! ADDR` on `run` and `sim`), on loopback unless another address is given; `view_only`
//! (`--web-view-only`) refuses every write from the page.

pub mod assets;
pub mod commands;
pub mod feed;
pub mod replay;
pub mod scene;
pub mod server;
pub mod shapes;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use tokio::sync::watch;

use crate::bus::Bus;
use crate::config::web::{parse_listen, WebConfig};
use crate::config::ConfigError;
use crate::geodesy::Geodesy;
pub use commands::CommandSet;
pub use server::{AppState, Source, Stats};

/// Errors starting the map.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// The address could not be bound.
    #[error("web map on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The background image.
    #[error("web map background: {0}")]
    Image(#[from] assets::ImageError),
    /// The logs.
    #[error(transparent)]
    Replay(#[from] replay::ReplayError),
    /// Joining a bus.
    #[error("web map: {0}")]
    Bus(#[from] crate::bus::BusError),
}

/// The `--web` flags of `backseat run` and `backseat sim`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct WebArgs {
    /// Serve the live map in a browser on ADDR (HOST:PORT, or a port on 127.0.0.1; 0 =
    /// any free port), e.g. 127.0.0.1:8080. Loopback unless another address is given.
    #[arg(long = "web", value_name = "ADDR")]
    pub web: Option<String>,
    /// The map only watches: no command buttons, no all-stop, no pokes.
    #[arg(long = "web-view-only")]
    pub view_only: bool,
}

impl WebArgs {
    /// Apply the flags over a config's `[web]`.
    pub fn apply_raw(&self, raw: &mut crate::config::RawConfig) {
        if let Some(w) = &self.web {
            raw.web.listen.clone_from(w);
        }
        if self.view_only {
            raw.web.view_only = true;
        }
    }

    /// The web config of the flags alone (`sim`, `view`).
    pub fn config(&self) -> Result<WebConfig, ConfigError> {
        let listen = match &self.web {
            Some(w) => Some(parse_listen(w).ok_or_else(|| {
                ConfigError::invalid(
                    "--web",
                    w,
                    "expected HOST:PORT (an IP or localhost) or a port",
                )
            })?),
            None => None,
        };
        Ok(WebConfig {
            listen,
            view_only: self.view_only,
            ..WebConfig::default()
        })
    }
}

/// What to serve.
#[derive(Debug)]
pub struct WebSetup {
    /// Address, view-only, image, rates.
    pub config: WebConfig,
    /// The mission's buttons and actions.
    pub commands: CommandSet,
    /// The mission's datum.
    pub datum: Option<Geodesy>,
    /// The page's title.
    pub title: String,
}

/// Where the data comes from, before it is started.
#[derive(Debug)]
pub enum Feed {
    /// Vehicle buses, `(name, bus)`.
    Live(Vec<(String, Bus)>),
    /// `.alog` files.
    Replay(Vec<PathBuf>),
}

/// A started map.
#[derive(Debug)]
pub struct WebHandle {
    /// The bound address.
    pub addr: SocketAddr,
    /// The server's state (counters).
    pub state: Arc<AppState>,
    /// The server and feed tasks; they end when the stop signal turns true.
    pub tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl WebHandle {
    /// Wait (at most `limit`) for the tasks to end after the stop signal.
    pub async fn join(self, limit: std::time::Duration) {
        for t in self.tasks {
            let _ = tokio::time::timeout(limit, t).await;
        }
    }
}

/// Bind `setup.config.listen` and serve the map of `feed` until `stop` turns true.
pub async fn start(
    setup: WebSetup,
    feed: Feed,
    stop: watch::Receiver<bool>,
) -> Result<WebHandle, WebError> {
    let addr = setup
        .config
        .listen
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 0)));
    let image = match &setup.config.image {
        Some((img, info)) => Some(assets::load_image(img, info, setup.datum.as_ref())?),
        None => None,
    };
    let mut tasks = Vec::new();
    let source = match feed {
        Feed::Live(buses) => {
            let (hub, t) = feed::LiveHub::start(buses, setup.datum, stop.clone())?;
            tasks.extend(t);
            Source::Live(hub)
        }
        Feed::Replay(files) => {
            let datum = setup.datum;
            // Reading logs is blocking work.
            let r = tokio::task::spawn_blocking(move || replay::Replay::load(&files, datum))
                .await
                .map_err(|e| {
                    WebError::Replay(replay::ReplayError::Io {
                        path: PathBuf::from("(logs)"),
                        source: std::io::Error::other(e.to_string()),
                    })
                })??;
            Source::Replay(Arc::new(r))
        }
    };
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| WebError::Bind { addr, source })?;
    let local = listener
        .local_addr()
        .map_err(|source| WebError::Bind { addr, source })?;
    if !local.ip().is_loopback() && !setup.config.view_only {
        tracing::warn!(addr = %local, "web map on a non-loopback address: anyone who reaches it can command the vehicle (set [web] view_only to forbid)");
    }
    let state = Arc::new(AppState {
        source,
        commands: setup.commands,
        view_only: setup.config.view_only,
        frame_hz: setup.config.frame_hz,
        send_timeout: setup.config.send_timeout,
        image,
        title: setup.title,
        stats: Stats::default(),
        stop,
    });
    tracing::info!(addr = %local, "web map on http://{local}/");
    let st = state.clone();
    tasks.push(tokio::spawn(async move {
        if let Err(e) = server::serve(listener, st).await {
            tracing::error!("web map server: {e}");
        }
    }));
    Ok(WebHandle {
        addr: local,
        state,
        tasks,
    })
}

/// The buttons, datum and title of a mission's pMarineViewer block (none: no buttons).
pub fn mission_setup(m: &crate::mission::VehicleMission, config: WebConfig) -> WebSetup {
    WebSetup {
        config,
        commands: m
            .moos
            .block("pMarineViewer")
            .map(CommandSet::from_block)
            .unwrap_or_default(),
        datum: m
            .moos
            .origin()
            .and_then(|(lat, lon)| Geodesy::new(lat, lon).ok()),
        title: m.name.clone(),
    }
}

/// `backseat sim --web ADDR`: the map of every simulated vehicle's bus, with the buttons
/// of the mission's pMarineViewer block (as loaded for the first vehicle). `None` without
/// `--web`. Prints the address.
pub async fn start_for_sim(
    args: &WebArgs,
    opts: &crate::sim::SimOptions,
    runner: &crate::sim::Runner,
    stop: watch::Receiver<bool>,
) -> Result<Option<WebHandle>, crate::cli::CliError> {
    let config = args.config()?;
    if config.listen.is_none() {
        return Ok(None);
    }
    let load = crate::mission::LoadOptions {
        source: &opts.mission,
        macros: &opts.macros,
        bhv_files: &opts.bhv_files,
    };
    let m = crate::mission::load_vehicle(&load, opts.vehicles.first())?;
    let mut setup = mission_setup(&m, config);
    setup.title = crate::mission::mission_name(&opts.mission);
    let buses = runner
        .vehicles
        .iter()
        .map(|v| (v.name.clone(), v.bus.clone()))
        .collect();
    let h = start(setup, Feed::Live(buses), stop).await?;
    eprintln!("backseat: web map on http://{}/", h.addr);
    Ok(Some(h))
}

/// `backseat view LOG.alog...`: serve the logs' map until `shutdown`. Prints the address.
pub async fn run_view(
    args: &WebArgs,
    logs: &[PathBuf],
    mission: Option<&std::path::Path>,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), crate::cli::CliError> {
    replay::check_files(logs).map_err(WebError::from)?;
    let config = args.config()?;
    let mut setup = WebSetup {
        config,
        commands: CommandSet::default(),
        datum: None,
        title: logs
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", "),
    };
    if let Some(m) = mission {
        let f = backseat_helm::mission::parse_moos_file(m)?;
        setup.datum = f
            .origin()
            .and_then(|(lat, lon)| Geodesy::new(lat, lon).ok());
        if let Some(b) = f.block("pMarineViewer") {
            // Only the scope list: a replay posts nothing.
            setup.commands.scope = CommandSet::from_block(b).scope;
        }
    }
    let (stop_tx, stop_rx) = watch::channel(false);
    let h = start(setup, Feed::Replay(logs.to_vec()), stop_rx).await?;
    if let Source::Replay(r) = &h.state.source {
        let (a, b) = r.range();
        eprintln!(
            "backseat: {} records of {} over {:.1} s",
            r.len(),
            r.vehicles().join(", "),
            b - a
        );
    }
    eprintln!("backseat: web map on http://{}/", h.addr);
    shutdown.await;
    let _ = stop_tx.send(true);
    h.join(std::time::Duration::from_millis(500)).await;
    Ok(())
}
