//! Fleets (spec §12.9–§12.10): the apps by which MOOS communities share variables, so a
//! shoreside and several vehicles run as one mission, in one `backseat sim` process or
//! across `backseat run` daemons.
//!
//! * [`link`]: where datagrams go: UDP sockets, or an in-process network on the simulated
//!   clock with seeded delay and loss.
//! * [`share`]: pShare (output/input routes, `PSHARE_CMD`, white lists, summaries).
//! * [`brokers`]: pHostInfo, uFldNodeBroker, uFldShoreBroker (the handshake).
//! * [`node_comms`]: uFldNodeComms (which vehicle hears which, by range).
//!
//! [`build_app`] makes these apps from a mission's blocks for [`crate::apps::setup`]; a
//! deployment says how in a [`FleetSetup`] (the link, overrides from `[share]` or the
//! launch file). Without one, the apps are reported as not simulated, as before.

pub mod brokers;
pub mod link;
pub mod node_comms;
pub mod share;

use std::time::Duration;

use backseat_helm::mission::MoosFile;

use crate::apps::runner::AppFactory;
use crate::apps::App;
use crate::bus::{Bus, ClientOptions};
use crate::geodesy::Geodesy;
use link::LinkFactory;
use share::{ShareConfig, ShareOptions};

/// The app names this module implements.
pub const APPS: [&str; 5] = [
    "pShare",
    "pHostInfo",
    "uFldNodeBroker",
    "uFldShoreBroker",
    "uFldNodeComms",
];

/// How a deployment runs the fleet apps.
#[derive(Clone)]
pub struct FleetSetup {
    /// Makes pShare's link.
    pub link: LinkFactory,
    /// pShare overrides.
    pub share: ShareOptions,
    /// Shoreside routes replacing uFldNodeBroker's `try_shore_host`s (`host:port`).
    pub shore: Vec<String>,
    /// The DB port written in the host record (else the `.moos` ServerPort, else 9000).
    pub port_db: Option<u16>,
    /// The time warp written in the host record (else the `.moos` MOOSTimeWarp, else 1).
    pub warp: Option<f64>,
    /// uFldNodeComms' `comms_range` override, metres.
    pub comms_range: Option<f64>,
    /// Start these fleet apps when the mission's Antler list does not (a `[share]`
    /// section over a mission without them).
    pub ensure: Vec<String>,
}

impl std::fmt::Debug for FleetSetup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FleetSetup")
            .field("share", &self.share)
            .field("shore", &self.shore)
            .field("port_db", &self.port_db)
            .field("comms_range", &self.comms_range)
            .finish_non_exhaustive()
    }
}

/// The default blocks of apps started by [`FleetSetup::ensure`].
fn default_pairs(app: &str) -> Vec<(String, String)> {
    match app {
        "uFldNodeBroker" => vec![
            (
                "bridge".into(),
                "src=NODE_REPORT_LOCAL,alias=NODE_REPORT".into(),
            ),
            (
                "bridge".into(),
                "src=NODE_MESSAGE_LOCAL,alias=NODE_MESSAGE".into(),
            ),
        ],
        "uFldShoreBroker" => vec![(
            "qbridge".into(),
            "DEPLOY,RETURN,STATION_KEEP,NODE_REPORT,NODE_MESSAGE,MOOS_MANUAL_OVERRIDE,AVOID".into(),
        )],
        "uFldNodeComms" => vec![("comms_range".into(), "1000".into())],
        _ => Vec::new(),
    }
}

/// A factory for fleet app `app` of the mission `moos` on `bus`, from its block's
/// `pairs` (`None`: its defaults); `Err` for a configuration that cannot work (pShare
/// cannot listen), `notes` gets warnings.
#[allow(clippy::too_many_arguments)]
pub fn build_app(
    app: &str,
    pairs: Option<Vec<(String, String)>>,
    period: Duration,
    bus: &Bus,
    fleet: &FleetSetup,
    moos: &MoosFile,
    geodesy: Option<Geodesy>,
    notes: &mut Vec<String>,
) -> Result<AppFactory, String> {
    let pairs = pairs.unwrap_or_else(|| default_pairs(app));
    let name = app.to_string();
    let bus = bus.clone();
    let vname = bus.community().to_string();
    let connect = move |bus: &Bus, n: &str| {
        bus.connect(n, ClientOptions::default())
            .map_err(|e| e.to_string())
    };
    let f: AppFactory = match app {
        "pShare" => {
            let cfg = ShareConfig::from_pairs(&pairs);
            notes.extend(cfg.warnings.iter().map(|w| format!("{vname}: pShare: {w}")));
            let opts = fleet.share.clone();
            let link = fleet.link.clone();
            // The first instance binds now, so a port in use stops start-up.
            let first = share::ShareApp::new(&name, connect(&bus, &name)?, link(), &cfg, &opts)
                .map_err(|e| e.to_string())?;
            let mut first = Some(first);
            Box::new(move || -> Result<Box<dyn App>, String> {
                if let Some(a) = first.take() {
                    return Ok(Box::new(a));
                }
                Ok(Box::new(
                    share::ShareApp::new(&name, connect(&bus, &name)?, link(), &cfg, &opts)
                        .map_err(|e| e.to_string())?,
                ))
            })
        }
        "pHostInfo" => {
            let port = fleet.port_db.or(moos.server_port()).unwrap_or(9000);
            let warp = fleet.warp.or(moos.time_warp()).unwrap_or(1.0);
            Box::new(move || -> Result<Box<dyn App>, String> {
                Ok(Box::new(brokers::HostInfoApp::new(
                    &name,
                    connect(&bus, &name)?,
                    period,
                    &pairs,
                    port,
                    warp,
                )))
            })
        }
        "uFldNodeBroker" => {
            let shore = fleet.shore.clone();
            Box::new(move || -> Result<Box<dyn App>, String> {
                Ok(Box::new(brokers::NodeBrokerApp::new(
                    &name,
                    connect(&bus, &name)?,
                    period,
                    &pairs,
                    &shore,
                )))
            })
        }
        "uFldShoreBroker" => Box::new(move || -> Result<Box<dyn App>, String> {
            Ok(Box::new(brokers::ShoreBrokerApp::new(
                &name,
                connect(&bus, &name)?,
                period,
                &pairs,
            )))
        }),
        "uFldNodeComms" => {
            let mut cfg = node_comms::NodeCommsConfig::from_pairs(&pairs);
            if let Some(r) = fleet.comms_range {
                cfg.comms_range = r;
                cfg.critical_range = cfg.critical_range.min(r);
            }
            Box::new(move || -> Result<Box<dyn App>, String> {
                Ok(Box::new(node_comms::NodeCommsApp::new(
                    &name,
                    connect(&bus, &name)?,
                    period,
                    cfg,
                    geodesy,
                )))
            })
        }
        other => return Err(format!("{other} is not a fleet app")),
    };
    Ok(f)
}
