//! Which apps a vehicle's mission starts, and how each is built from its `ProcessConfig`
//! block (spec §4.11–§4.12, §9.6, §11): the mission's Antler list, in order, launched
//! `MSBetweenLaunches` apart as pAntler does. The same setup serves `backseat sim` and
//! `backseat run`; where a platform provides the vehicle side, the vehicle simulator apps
//! of the mission are left out ([`AppSetup::simulate_vehicle`]).

use std::time::Duration;

use backseat_helm::mission::ProcessConfig;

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
use super::{app_period, App};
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
    /// Post the MOOSDB's own variables from an app (false where a MOOS server does).
    pub db_app: bool,
    /// pMarinePIDV22 parameters over the mission's block (`[controller]`).
    pub pid_overrides: &'a [(String, String)],
    /// uSimMarineV22 parameters over the mission's block (`[sim]`).
    pub sim_overrides: &'a [(String, String)],
    /// pNodeReporter parameters over the mission's block (from `[vehicle]`).
    pub node_overrides: &'a [(String, String)],
    /// pHelmIvP's AppTick, Hz (`[helm] tick_hz`).
    pub helm_tick: Option<f64>,
    /// Decision domain lines replacing the helm block's (`[helm] domain`).
    pub helm_domain: &'a [String],
    /// How the fleet apps (pShare, the brokers, ...) run; `None`: they are not started.
    pub fleet: Option<crate::fleet::FleetSetup>,
}

impl<'a> AppSetup<'a> {
    /// The settings of `backseat sim`: the mission as it is, simulated vehicle included.
    pub fn mission_as_is(helm: &'a HelmFactory, seed: u64, start_epoch: f64) -> Self {
        AppSetup {
            helm,
            seed,
            start_epoch,
            simulate_vehicle: true,
            db_app: true,
            pid_overrides: &[],
            sim_overrides: &[],
            node_overrides: &[],
            helm_tick: None,
            helm_domain: &[],
            obstacle_file: None,
            mission_dir: None,
            fleet: None,
        }
    }
}

/// The PID's pairs with the overrides after them (later keys win), without
/// `active_start`, which the bus app handles as MOOS does (the helm's override rules).
fn pid_pairs(
    mut p: Vec<(String, String)>,
    overrides: &[(String, String)],
) -> Vec<(String, String)> {
    p.extend(overrides.iter().cloned());
    p.into_iter()
        .filter(|(k, _)| !k.eq_ignore_ascii_case("active_start"))
        .collect()
}

/// The helm's block with the config's overrides: `[helm] domain` replaces its `domain`
/// lines.
fn helm_block(block: &ProcessConfig, opts: &AppSetup<'_>) -> ProcessConfig {
    let mut b = block.clone();
    if !opts.helm_domain.is_empty() {
        b.params
            .retain(|p| !p.key.trim().eq_ignore_ascii_case("domain"));
        for d in opts.helm_domain {
            b.params.push(backseat_helm::mission::MoosParam {
                key: "domain".into(),
                value: d.clone(),
                line: 0,
            });
        }
    }
    b
}

/// The directory of a mission file (where its uFldObstacleSim `obstacle_file` is
/// looked up); `None` for the bundled mission.
pub fn mission_dir(src: &crate::mission::MissionSource) -> Option<std::path::PathBuf> {
    match src {
        crate::mission::MissionSource::File(p) => p.parent().map(|d| {
            if d.as_os_str().is_empty() {
                std::path::PathBuf::from(".")
            } else {
                d.to_path_buf()
            }
        }),
        crate::mission::MissionSource::Bundled => None,
    }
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
    let mut fleet_started: Vec<String> = Vec::new();
    for (i, app) in runs.iter().enumerate() {
        let offset = Duration::from_millis(gap.saturating_mul(i as u64));
        let empty = ProcessConfig {
            name: app.clone(),
            line: 0,
            params: Vec::new(),
        };
        let block = l.moos.block(app).unwrap_or(&empty);
        let mut p = pairs(block);
        let period = app_period(apptick(block));
        let vname = l.name.as_str();
        let name = app.clone();
        let bus = bus.clone();
        let connect = move |bus: &Bus, n: &str| {
            bus.connect(n, ClientOptions::default())
                .map_err(|e| e.to_string())
        };
        let err = |e: String| app_err(vname, app, e);
        match app.as_str() {
            "uSimMarineV22" | "uSimMarine" if !opts.simulate_vehicle => {
                notes.push(format!(
                    "{vname}: {app}: not started (the platform is the vehicle)"
                ));
                started -= 1;
            }
            "uSimMarineV22" | "uSimMarine" => {
                p.extend(opts.sim_overrides.iter().cloned());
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
                let make = move || -> Result<Box<dyn App>, String> {
                    let pid = cfg.pid.clone().map(MarinePid::new);
                    let model = VehicleModel::new(&cfg, geodesy, start);
                    Ok(Box::new(SimApp::new(
                        &name,
                        connect(&bus, &name)?,
                        model,
                        pid,
                        period,
                    )))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
            }
            "pMarinePIDV22" | "pMarinePID" => {
                let p = pid_pairs(p, opts.pid_overrides);
                let cfg = MarinePidConfig::from_pairs(&p).map_err(|e| app_err(vname, app, e))?;
                let make = move || -> Result<Box<dyn App>, String> {
                    let pid = MarinePid::new(cfg.clone());
                    Ok(Box::new(PidApp::new(
                        &name,
                        connect(&bus, &name)?,
                        pid,
                        period,
                    )))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
            }
            "pNodeReporter" => {
                p.extend(opts.node_overrides.iter().cloned());
                let cfg = NodeReporterConfig::from_pairs(vname, &p)
                    .map_err(|e| app_err(vname, app, e))?;
                if !cfg.ignored.is_empty() {
                    notes.push(format!(
                        "{vname}: {app}: ignored: {}",
                        cfg.ignored.join(", ")
                    ));
                }
                let make = move || -> Result<Box<dyn App>, String> {
                    let core = NodeReporter::new(cfg.clone(), geodesy);
                    Ok(Box::new(NodeReporterApp::new(
                        &name,
                        connect(&bus, &name)?,
                        core,
                        period,
                    )))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
            }
            "pHelmIvP" => {
                let block = helm_block(block, opts);
                let period = app_period(opts.helm_tick.or_else(|| apptick(&block)));
                let helm = opts.helm.clone();
                let community = vname.to_string();
                let mission = l.bhv.clone();
                let seed = opts.seed;
                let make = move || -> Result<Box<dyn App>, String> {
                    let core = helm(HelmSetup {
                        community: &community,
                        block: &block,
                        mission: mission.clone(),
                        seed,
                    })?;
                    Ok(Box::new(
                        HelmApp::new(&name, connect(&bus, &name)?, core, period)
                            .with_geodesy(geodesy),
                    ))
                };
                v.add_supervised(Box::new(make), true, offset)
                    .map_err(err)?;
            }
            "uTimerScript" => {
                // Its own random stream per vehicle and launch slot, from the run's seed
                // (a restarted instance draws the same stream again).
                let seed = opts.seed
                    ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    ^ vname
                        .bytes()
                        .fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
                let community = vname.to_string();
                let first = connect(&bus, &name).map_err(err)?;
                match TimerScriptApp::from_pairs(&name, &community, first, period, &p, seed) {
                    Ok(built) => {
                        // The first instance is the one just checked; a restart builds anew.
                        let mut built = Some(built);
                        let make = move || -> Result<Box<dyn App>, String> {
                            if let Some(a) = built.take() {
                                return Ok(Box::new(a));
                            }
                            let c = connect(&bus, &name)?;
                            TimerScriptApp::from_pairs(&name, &community, c, period, &p, seed)
                                .map(|a| Box::new(a) as Box<dyn App>)
                                .map_err(|e| e.to_string())
                        };
                        v.add_supervised(Box::new(make), false, offset)
                            .map_err(err)?;
                    }
                    Err(e) => notes.push(format!("{vname}: {e}; uTimerScript not started")),
                }
            }
            "pContactMgrV20" => {
                let (_, warnings) = backseat_helm::contacts::ContactManager::new(vname, &p);
                notes.extend(warnings.into_iter().map(|w| format!("{vname}: {app}: {w}")));
                let ownship = vname.to_string();
                let make = move || -> Result<Box<dyn App>, String> {
                    let client = connect(&bus, &name)?;
                    let (a, _) = ContactMgrApp::new(&name, client, period, &ownship, &p, geodesy);
                    Ok(Box::new(a))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
            }
            "pObstacleMgr" => {
                let (_, warnings) = backseat_helm::contacts::ObstacleManager::new(&p);
                notes.extend(warnings.into_iter().map(|w| format!("{vname}: {app}: {w}")));
                let make = move || -> Result<Box<dyn App>, String> {
                    let client = connect(&bus, &name)?;
                    Ok(Box::new(ObstacleMgrApp::new(&name, client, period, &p).0))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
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
                let seed = opts.seed;
                let first = connect(&bus, &name).map_err(err)?;
                let (built, warnings) =
                    ObstacleFieldApp::new(&name, first, period, &file, &p, seed).map_err(err)?;
                notes.extend(warnings.into_iter().map(|w| format!("{vname}: {app}: {w}")));
                let mut built = Some(built);
                let make = move || -> Result<Box<dyn App>, String> {
                    if let Some(a) = built.take() {
                        return Ok(Box::new(a));
                    }
                    let c = connect(&bus, &name)?;
                    Ok(Box::new(
                        ObstacleFieldApp::new(&name, c, period, &file, &p, seed)?.0,
                    ))
                };
                v.add_supervised(Box::new(make), false, offset)
                    .map_err(err)?;
                field_started = true;
            }
            app if opts.fleet.is_some() && crate::fleet::APPS.contains(&app) => {
                if let Some(f) = &opts.fleet {
                    let period = if app == "pShare" {
                        crate::fleet::share::SHARE_PERIOD
                    } else {
                        period
                    };
                    let make = crate::fleet::build_app(
                        app,
                        Some(p),
                        period,
                        &bus,
                        f,
                        &l.moos,
                        geodesy,
                        notes,
                    )
                    .map_err(|e| app_err(vname, app, e))?;
                    v.add_supervised(make, false, offset).map_err(err)?;
                    fleet_started.push(app.to_string());
                }
            }
            "MOOSDB" => {
                if opts.db_app {
                    let a = DbApp::new(bus.clone(), Duration::from_secs(1));
                    v.add_app(Box::new(a), false, offset);
                }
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
    if let Some(f) = &opts.fleet {
        for app in &f.ensure {
            if fleet_started.contains(app) {
                continue;
            }
            let period = if app == "pShare" {
                crate::fleet::share::SHARE_PERIOD
            } else {
                app_period(Some(1.0))
            };
            let make = crate::fleet::build_app(app, None, period, bus, f, &l.moos, geodesy, notes)
                .map_err(|e| app_err(&l.name, app, e))?;
            v.add_supervised(make, false, Duration::ZERO)
                .map_err(|e| app_err(&l.name, app, e))?;
        }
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
