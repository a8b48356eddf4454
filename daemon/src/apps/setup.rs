//! Which apps a vehicle's mission starts, and how each is built from its `ProcessConfig`
//! block (spec §4.11–§4.12, §9.6, §11): the mission's Antler list, in order, launched
//! `MSBetweenLaunches` apart as pAntler does. The same setup serves `backseat sim` and
//! `backseat run`; where a platform provides the vehicle side, the vehicle simulator apps
//! of the mission are left out ([`AppSetup::simulate_vehicle`]).

use std::time::Duration;

use backseat_helm::mission::ProcessConfig;

use super::app_period;
use super::contact_manager::ContactMgrApp;
use super::db::DbApp;
use super::helm::{HelmApp, HelmFactory, HelmSetup};
use super::node_reporter::{NodeReporter, NodeReporterApp, NodeReporterConfig};
use super::obstacle_field::ObstacleFieldApp;
use super::obstacle_manager::ObstacleMgrApp;
use super::pid::PidApp;
use super::runner::VehicleRun;
use super::sim_marine::SimApp;
use super::timer_script::TimerScriptApp;
use crate::bus::{Bus, ClientOptions};
use crate::control::{MarinePid, MarinePidConfig};
use crate::geodesy::Geodesy;
use crate::mission::{app_err, apptick, pairs, MissionError, VehicleMission};
use crate::vehicle::{SimConfig, VehicleModel};

/// How to build a vehicle's apps.
#[derive(Clone)]
pub struct AppSetup<'a> {
    /// How helms are made.
    pub helm: &'a HelmFactory,
    /// Seed for any randomness.
    pub seed: u64,
    /// The start time, Unix seconds (the vehicle model's clock origin).
    pub start_epoch: f64,
    /// Start the mission's vehicle simulator (uSimMarineV22 / uSimMarine). False where a
    /// platform provides the vehicle side.
    pub simulate_vehicle: bool,
    /// An obstacle file for a simulated obstacle field on every vehicle (`backseat sim
    /// --obstacles`), overriding a uFldObstacleSim block's `obstacle_file`.
    pub obstacle_file: Option<std::path::PathBuf>,
    /// The mission's directory, where a uFldObstacleSim `obstacle_file` is looked up.
    pub mission_dir: Option<std::path::PathBuf>,
}

const LAUNCH_GAP_DEFAULT_MS: u64 = 100;

/// Add the apps of `l`'s Antler list that backseat implements to `v`; what it does not
/// run is noted in `notes`.
pub fn add_apps(
    opts: &AppSetup<'_>,
    l: &VehicleMission,
    bus: &Bus,
    v: &mut VehicleRun,
    notes: &mut Vec<String>,
) -> Result<(), MissionError> {
    let antler = l.moos.block("ANTLER");
    let gap = antler
        .and_then(|a| a.get("MSBetweenLaunches"))
        .and_then(|s| s.trim().parse::<u64>().ok())
        .unwrap_or(LAUNCH_GAP_DEFAULT_MS);
    let runs: Vec<String> = match antler {
        Some(a) => a.antler_runs().into_iter().map(|(app, _)| app).collect(),
        None => l.moos.blocks.iter().map(|b| b.name.clone()).collect(),
    };
    let geodesy = l
        .moos
        .origin()
        .and_then(|(lat, lon)| Geodesy::new(lat, lon).ok());
    let start = opts.start_epoch;
    let mut skipped = Vec::new();
    let mut started = 0;
    let mut field_started = false;
    for (i, app) in runs.iter().enumerate() {
        let offset = Duration::from_millis(gap.saturating_mul(i as u64));
        let empty = ProcessConfig {
            name: app.clone(),
            line: 0,
            params: Vec::new(),
        };
        let block = l.moos.block(app).unwrap_or(&empty);
        let p = pairs(block);
        let period = app_period(apptick(block));
        let connect = |n: &str| bus.connect(n, ClientOptions::default());
        let vname = l.name.as_str();
        match app.as_str() {
            "uSimMarineV22" | "uSimMarine" if !opts.simulate_vehicle => {
                notes.push(format!(
                    "{vname}: {app}: not started (the platform is the vehicle)"
                ));
                started -= 1;
            }
            "uSimMarineV22" | "uSimMarine" => {
                let cfg = if app == "uSimMarine" {
                    SimConfig::from_legacy_pairs(&p)
                } else {
                    SimConfig::from_pairs(&p)
                }
                .map_err(|e| app_err(vname, app, e))?;
                if !cfg.unsupported.is_empty() {
                    notes.push(format!(
                        "{vname}: {app}: not simulated: {}",
                        cfg.unsupported.join(", ")
                    ));
                }
                let pid = cfg.pid.clone().map(MarinePid::new);
                let model = VehicleModel::new(&cfg, geodesy, start);
                let a = SimApp::new(app, connect(app)?, model, pid, period);
                v.add_app(Box::new(a), false, offset);
            }
            "pMarinePIDV22" | "pMarinePID" => {
                let p: Vec<(String, String)> = p
                    .into_iter()
                    .filter(|(k, _)| !k.eq_ignore_ascii_case("active_start"))
                    .collect();
                let cfg = MarinePidConfig::from_pairs(&p).map_err(|e| app_err(vname, app, e))?;
                let a = PidApp::new(app, connect(app)?, MarinePid::new(cfg), period);
                v.add_app(Box::new(a), false, offset);
            }
            "pNodeReporter" => {
                let cfg = NodeReporterConfig::from_pairs(vname, &p)
                    .map_err(|e| app_err(vname, app, e))?;
                if !cfg.ignored.is_empty() {
                    notes.push(format!(
                        "{vname}: {app}: ignored: {}",
                        cfg.ignored.join(", ")
                    ));
                }
                let core = NodeReporter::new(cfg, geodesy);
                let a = NodeReporterApp::new(app, connect(app)?, core, period);
                v.add_app(Box::new(a), false, offset);
            }
            "pHelmIvP" => {
                let core = (opts.helm)(HelmSetup {
                    community: vname,
                    block,
                    mission: l.bhv.clone(),
                    seed: opts.seed,
                })
                .map_err(|e| app_err(vname, app, e))?;
                let a = HelmApp::new(app, connect(app)?, core, period);
                v.add_app(Box::new(a), true, offset);
            }
            "pContactMgrV20" => {
                let (a, warnings) =
                    ContactMgrApp::new(app, connect(app)?, period, vname, &p, geodesy);
                for w in warnings {
                    notes.push(format!("{vname}: {app}: {w}"));
                }
                v.add_app(Box::new(a), false, offset);
            }
            "pObstacleMgr" => {
                let (a, warnings) = ObstacleMgrApp::new(app, connect(app)?, period, &p);
                for w in warnings {
                    notes.push(format!("{vname}: {app}: {w}"));
                }
                v.add_app(Box::new(a), false, offset);
            }
            "uFldObstacleSim" => {
                let file = opts.obstacle_file.clone().or_else(|| {
                    block.get("obstacle_file").map(|f| {
                        let f = std::path::PathBuf::from(f.trim());
                        match &opts.mission_dir {
                            Some(d) if f.is_relative() => d.join(f),
                            _ => f,
                        }
                    })
                });
                let Some(file) = file else {
                    notes.push(format!("{vname}: {app}: no obstacle_file; not started"));
                    continue;
                };
                let a = ObstacleFieldApp::new(app, connect(app)?, period, &file, &p, opts.seed)
                    .map_err(|e| app_err(vname, app, e))?;
                for w in a.1 {
                    notes.push(format!("{vname}: {app}: {w}"));
                }
                v.add_app(Box::new(a.0), false, offset);
                field_started = true;
            }
            "uTimerScript" => match TimerScriptApp::from_pairs(app, connect(app)?, period, &p) {
                Ok(a) => v.add_app(Box::new(a), false, offset),
                Err(e) => notes.push(format!("{vname}: {e}; uTimerScript not started")),
            },
            "MOOSDB" => {
                let a = DbApp::new(bus.clone(), Duration::from_secs(1));
                v.add_app(Box::new(a), false, offset);
                started -= 1;
            }
            "pLogger" => {
                started -= 1;
            }
            other => {
                skipped.push(other.to_string());
                started -= 1;
            }
        }
        started += 1;
    }
    if let (Some(file), false) = (&opts.obstacle_file, field_started) {
        // `--obstacles` without a uFldObstacleSim in the mission: the field still runs.
        let name = "uFldObstacleSim";
        let client = bus.connect(name, ClientOptions::default())?;
        let (a, warnings) =
            ObstacleFieldApp::new(name, client, app_period(Some(1.0)), file, &[], opts.seed)
                .map_err(|e| app_err(&l.name, name, e))?;
        notes.extend(
            warnings
                .into_iter()
                .map(|w| format!("{}: {name}: {w}", l.name)),
        );
        v.add_app(Box::new(a), false, Duration::ZERO);
    }
    if !skipped.is_empty() {
        notes.push(format!("{}: not simulated: {}", l.name, skipped.join(", ")));
    }
    if started == 0 {
        return Err(MissionError::Setup(format!(
            "{}: the mission starts none of the apps backseat sim runs",
            l.name
        )));
    }
    Ok(())
}
