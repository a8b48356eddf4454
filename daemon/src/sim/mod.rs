//! `backseat sim`: run one or more simulated vehicles through a MOOS mission in simulated
//! time (spec §4.11–§4.12, §9.6, §11, §12.8, §13).
//!
//! For each vehicle the sim loads the mission ([`crate::mission`]), makes one [`Bus`] on a
//! shared mock clock and starts the applications of the mission's Antler list that backseat
//! implements ([`crate::apps::setup`]), each at its `AppTick`. The
//! [`Runner`] then ticks them, logs every write to an `.alog`,
//! makes the deploy pokes and stops when the mission ends; [`plot`] draws the tracks and
//! [`summary`] says what happened.
//!
//! Determinism: the clock starts at a fixed epoch ([`SimOptions::start_epoch`]), the
//! schedule is fixed, and nothing reads the wall clock except the optional pacing; the
//! same mission, seed and flags give byte-identical logs.
//!
//! MOOS time (issue 9): a run that real MOOS apps attach to (`--moos-port`) starts
//! instead at MOOSDB's clock, Unix time × warp ([`use_moos_time`]), so those apps see
//! the skew they would see against a MOOSDB; its logs then depend on when it ran.

pub mod launch;
pub mod plot;
pub mod summary;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use backseat_helm::logic::Condition;

use crate::alog::AlogWriter;
use crate::apps::runner::{self, VehicleRun};
use crate::apps::setup::{add_apps, AppSetup};
use crate::bus::{Bus, BusConfig};
use crate::clock::{moos_time_now, Clock, Timestamp};
use crate::fleet::link::{LinkFaults, SimNet};
use crate::fleet::share::ShareOptions;
use crate::fleet::FleetSetup;
use crate::mission::{load_vehicle, mission_name, LoadOptions};

pub use crate::apps::helm::{no_helm, scripted_helm};
pub use crate::apps::runner::{Pace, Poke, PokeWhen, RunOutcome, Runner, StopRule};
pub use crate::apps::{HelmCore, HelmFactory, HelmPost, HelmSetup, ScriptedHelm};
pub use crate::mission::{MissionError, MissionSource, VehicleSpec};
pub use summary::{Summary, VehicleRecord};

/// Errors of `backseat sim`.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Loading the mission or setting up its apps.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// Writing a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A bad option value.
    #[error("{0}")]
    Usage(String),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] runner::RunError),
    /// Bus setup.
    #[error("bus: {0}")]
    Bus(#[from] crate::bus::BusError),
}

/// Options of a run.
#[derive(Clone)]
pub struct SimOptions {
    /// The mission.
    pub mission: MissionSource,
    /// Global nsplug macros (`K=V`).
    pub macros: Vec<(String, String)>,
    /// Vehicles; empty = one vehicle, the mission as it is.
    pub vehicles: Vec<VehicleSpec>,
    /// Pacing.
    pub pace: Pace,
    /// Stop when this condition holds on any vehicle.
    pub until: Option<String>,
    /// Simulated-time limit (default 3600 s).
    pub duration: Duration,
    /// Keep running this long after the mission ended.
    pub linger: Duration,
    /// Deploy pokes (`VAR=VAL`); `None` = `DEPLOY=true`, `MOOS_MANUAL_OVERRIDE=false`.
    pub deploy: Option<Vec<String>>,
    /// Further pokes.
    pub pokes: Vec<Poke>,
    /// Seed.
    pub seed: u64,
    /// A shoreside community (a launch file's): its pShare and brokers connect the
    /// vehicles over a simulated radio ([`crate::fleet`]) and the deploy pokes are made
    /// on it. `None`: the runner relays node reports between vehicles itself.
    pub shoreside: Option<launch::Shoreside>,
    /// The simulated radio (with a shoreside).
    pub comms: launch::Comms,
    /// Where to write the `.alog` files and the plot (`None` = write nothing).
    pub out_dir: Option<PathBuf>,
    /// How helms are made.
    pub helm: HelmFactory,
    /// The simulated start time, Unix seconds (fixed so logs are reproducible).
    pub start_epoch: f64,
    /// Behaviour file(s) to use instead of the pHelmIvP block's `behaviors` (e.g. a
    /// mission's `meta_vehicle.bhv`, expanded with each vehicle's macros, where its
    /// launch script would have written `targ_<vehicle>.bhv`).
    pub bhv_files: Vec<PathBuf>,
    /// An obstacle file: a simulated obstacle field on every vehicle (uFldObstacleSim),
    /// used instead of a uFldObstacleSim block's `obstacle_file`.
    pub obstacles: Option<PathBuf>,
    /// The wall instant at which the simulated clock read `start_epoch` (pacing holds
    /// the run to it); `None`: the start of the run.
    pub wall_origin: Option<Instant>,
}

impl std::fmt::Debug for SimOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimOptions")
            .field("mission", &self.mission)
            .field("vehicles", &self.vehicles)
            .field("pace", &self.pace)
            .field("until", &self.until)
            .field("duration", &self.duration)
            .field("seed", &self.seed)
            .field("out_dir", &self.out_dir)
            .finish_non_exhaustive()
    }
}

impl SimOptions {
    /// Defaults for `mission` with helms from `helm`.
    pub fn new(mission: MissionSource, helm: HelmFactory) -> Self {
        SimOptions {
            mission,
            macros: Vec::new(),
            vehicles: Vec::new(),
            pace: Pace::Fast,
            until: None,
            duration: Duration::from_secs(3600),
            linger: Duration::from_secs(5),
            deploy: None,
            pokes: Vec::new(),
            seed: 1,
            shoreside: None,
            comms: launch::Comms::default(),
            out_dir: None,
            helm,
            start_epoch: 1_750_000_000.0,
            bhv_files: Vec::new(),
            obstacles: None,
            wall_origin: None,
        }
    }
}

impl SimOptions {
    /// The options of a launch: its vehicles and shoreside, with helms from `helm`.
    pub fn from_launch(l: &launch::Launch, helm: HelmFactory) -> Self {
        let mut o = SimOptions::new(MissionSource::File(l.vehicle_moos.clone()), helm);
        o.bhv_files.clone_from(&l.vehicle_bhv);
        o.macros.clone_from(&l.macros);
        o.vehicles.clone_from(&l.vehicles);
        o.shoreside.clone_from(&l.shoreside);
        o.deploy.clone_from(&l.deploy);
        o.comms = l.comms;
        o
    }
}

/// Put a run on MOOS time, for runs that real MOOS apps attach to (`--moos-port`): the
/// simulated clock starts at MOOSDB's clock now, Unix time × the run's warp (1 for an
/// unpaced run), and pacing is held to the wall clock from this instant, so an app with
/// the same `MOOSTimeWarp` computes the skew it would against a MOOSDB (spec §12.4,
/// §12.7). The logs' LOGSTART is that time, so such a run is not reproducible.
pub fn use_moos_time(opts: &mut SimOptions) {
    let warp = match opts.pace {
        Pace::Warp(w) => w,
        Pace::Fast => 1.0,
    };
    opts.wall_origin = Some(Instant::now());
    opts.start_epoch = moos_time_now(warp).as_secs_f64();
}

/// The result of [`run`].
#[derive(Debug)]
pub struct SimRun {
    /// What happened.
    pub summary: Summary,
    /// How the run ended.
    pub outcome: RunOutcome,
}

/// Build and run the simulation.
pub fn run(
    opts: &SimOptions,
    progress: impl FnMut(&runner::Progress<'_>),
) -> Result<SimRun, SimError> {
    let (mut runner, summary_base) = build(opts)?;
    finish(opts, &mut runner, summary_base, progress)
}

/// Build the runner for `opts` (vehicles, apps, pokes, stop rule) without running it.
pub fn build(opts: &SimOptions) -> Result<(Runner, Summary), SimError> {
    let start = Timestamp::from_secs_f64(opts.start_epoch);
    let (clock, mock) = Clock::mock(start);
    let until = match &opts.until {
        Some(c) => {
            Some(Condition::parse(c).map_err(|e| SimError::Usage(format!("--until {c}: {e}")))?)
        }
        None => None,
    };
    let stop = StopRule {
        until,
        duration: Some(opts.duration),
        on_mission_end: true,
        linger: opts.linger,
    };
    let mut runner = Runner::new(mock, stop, opts.pace);
    if let Some(at) = opts.wall_origin {
        runner.set_wall_origin(at);
    }
    let name = mission_name(&opts.mission);
    let mut summary = Summary {
        mission: name.clone(),
        seed: opts.seed,
        ..Default::default()
    };
    let specs: Vec<Option<&VehicleSpec>> = if opts.vehicles.is_empty() {
        vec![None]
    } else {
        opts.vehicles.iter().map(Some).collect()
    };
    let mut names = Vec::new();
    if let Some(d) = &opts.out_dir {
        std::fs::create_dir_all(d).map_err(|source| SimError::Io {
            path: d.clone(),
            source,
        })?;
    }
    let load = LoadOptions {
        source: &opts.mission,
        macros: &opts.macros,
        bhv_files: &opts.bhv_files,
    };
    let mut setup = AppSetup::mission_as_is(&opts.helm, opts.seed, opts.start_epoch);
    if opts.shoreside.is_some() {
        let c = &opts.comms;
        let net = SimNet::new(
            clock.clone(),
            LinkFaults {
                loss: c.loss,
                duplicate: c.duplicate,
                delay: c.delay,
                jitter: c.jitter,
                seed: c.seed.unwrap_or(opts.seed ^ 0x05EE_D0F7_AD10),
            },
        );
        setup.fleet = Some(FleetSetup {
            link: net.factory(),
            share: ShareOptions {
                ignore_white_list: c.ignore_white_list,
                listen: None,
                ..Default::default()
            },
            shore: Vec::new(),
            port_db: None,
            warp: None,
            comms_range: c.range,
            ensure: Vec::new(),
        });
    }
    setup.obstacle_file = opts.obstacles.clone();
    setup.mission_dir = crate::apps::setup::mission_dir(&opts.mission);
    for spec in specs {
        let l = load_vehicle(&load, spec)?;
        if names.contains(&l.name) {
            return Err(SimError::Usage(format!("vehicle {} given twice", l.name)));
        }
        names.push(l.name.clone());
        let bus = Bus::new(
            clock.clone(),
            BusConfig {
                community: l.name.clone(),
            },
        );
        let alog = match &opts.out_dir {
            Some(d) => {
                let fname = format!("{name}_{}.alog", l.name);
                let path = d.join(&fname);
                let f = std::fs::File::create(&path).map_err(|source| SimError::Io {
                    path: path.clone(),
                    source,
                })?;
                let w: Box<dyn std::io::Write + Send> =
                    Box::new(std::io::BufWriter::with_capacity(1 << 16, f));
                summary.files.push(path.clone());
                let a = AlogWriter::new(w, &fname, opts.start_epoch)
                    .map_err(|source| SimError::Io { path, source })?;
                Some(Box::new(a) as Box<dyn crate::apps::logger::LogSink>)
            }
            None => None,
        };
        let mut v = VehicleRun::new(&l.name, bus.clone(), alog)?;
        add_apps(&setup, &l, &bus, &mut v, &mut summary.notes)?;
        runner.add_vehicle(v);
    }
    if let Some(sh) = &opts.shoreside {
        let shore_src = MissionSource::File(sh.moos.clone());
        let load = LoadOptions {
            source: &shore_src,
            macros: &opts.macros,
            bhv_files: &[],
        };
        let spec = VehicleSpec {
            name: sh.name.clone(),
            macros: sh.macros.clone(),
        };
        let l = load_vehicle(&load, Some(&spec))?;
        if names.contains(&l.name) {
            return Err(SimError::Usage(format!(
                "the shoreside is named {} like a vehicle",
                l.name
            )));
        }
        let bus = Bus::new(
            clock.clone(),
            BusConfig {
                community: l.name.clone(),
            },
        );
        let alog = match &opts.out_dir {
            Some(d) => {
                let fname = format!("{name}_{}.alog", l.name);
                let path = d.join(&fname);
                let f = std::fs::File::create(&path).map_err(|source| SimError::Io {
                    path: path.clone(),
                    source,
                })?;
                let w: Box<dyn std::io::Write + Send> =
                    Box::new(std::io::BufWriter::with_capacity(1 << 16, f));
                summary.files.push(path.clone());
                let a = AlogWriter::new(w, &fname, opts.start_epoch)
                    .map_err(|source| SimError::Io { path, source })?;
                Some(Box::new(a) as Box<dyn crate::apps::logger::LogSink>)
            }
            None => None,
        };
        let mut v = VehicleRun::new(&l.name, bus.clone(), alog)?;
        v.set_shoreside();
        let mut shore_setup = setup.clone();
        shore_setup.mission_dir = Some(sh.moos.parent().map(Path::to_path_buf).unwrap_or_default());
        add_apps(&shore_setup, &l, &bus, &mut v, &mut summary.notes)?;
        runner.add_vehicle(v);
    }
    let deploy: Vec<String> = opts
        .deploy
        .clone()
        .unwrap_or_else(|| vec!["DEPLOY=true".into(), "MOOS_MANUAL_OVERRIDE=false".into()]);
    let mut dp = Vec::new();
    for d in &deploy {
        let mut p = Poke::parse(d, PokeWhen::Deploy)
            .ok_or_else(|| SimError::Usage(format!("deploy poke `{d}` is not VAR=VALUE")))?;
        // With a shoreside, deploying is the shore's job (its brokers relay the pokes).
        p.vehicle = opts.shoreside.as_ref().map(|s| s.name.clone());
        dp.push(p);
    }
    runner.set_deploy(dp, Duration::from_secs(2));
    for p in &opts.pokes {
        runner.add_poke(p.clone());
    }
    Ok((runner, summary))
}

/// Run a built runner and assemble the summary (writes the plot when `out_dir` is set).
pub fn finish(
    opts: &SimOptions,
    runner: &mut Runner,
    mut summary: Summary,
    progress: impl FnMut(&runner::Progress<'_>),
) -> Result<SimRun, SimError> {
    let outcome = runner.run(progress)?;
    summary.sim_secs = outcome.sim_secs;
    summary.wall_secs = outcome.wall_secs;
    summary.deploy_at = outcome.deploy_at;
    summary.stop_reason = outcome.stop_reason.clone();
    summary.closest = outcome.closest.clone();
    summary.vehicles = runner.vehicles.iter().map(|v| v.record.clone()).collect();
    if let Some(d) = &opts.out_dir {
        let path = d.join(format!("{}.svg", summary.mission));
        let svg = plot::render(&summary.mission, &summary.vehicles);
        std::fs::write(&path, svg).map_err(|source| SimError::Io {
            path: path.clone(),
            source,
        })?;
        summary.files.push(path);
    }
    Ok(SimRun { summary, outcome })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn vehicle_specs() {
        let v =
            VehicleSpec::parse("abe:START_POS=x=0,y=0,heading=180;LOITER_POS=x=0,y=-75").unwrap();
        assert_eq!(v.name, "abe");
        assert_eq!(
            v.macros[1],
            ("START_POS".into(), "x=0,y=0,heading=180".into())
        );
        assert_eq!(v.macros[2], ("LOITER_POS".into(), "x=0,y=-75".into()));
        assert!(VehicleSpec::parse("a b").is_err());
        let w = VehicleSpec::parse("ben=START_POS=x=180,y=0;MAX_SPD=2").unwrap();
        assert_eq!(w.name, "ben");
        assert_eq!(w.macros[1], ("START_POS".into(), "x=180,y=0".into()));
        assert_eq!(w.macros[2], ("MAX_SPD".into(), "2".into()));
        assert!(VehicleSpec::parse("abe:NOVALUE").is_err());
        let p = Poke::parse("WPT_UPDATE=speed=1.5", PokeWhen::Deploy).unwrap();
        assert_eq!(p.var, "WPT_UPDATE");
        assert_eq!(
            p.value,
            backseat_helm::logic::Value::Str("speed=1.5".into())
        );
        let p = Poke::parse("X = 2", PokeWhen::Deploy).unwrap();
        assert_eq!(p.value, backseat_helm::logic::Value::Double(2.0));
        assert!(Poke::parse("=1", PokeWhen::Deploy).is_none());
    }

    #[test]
    fn missing_mission_file_is_an_error() {
        let o = SimOptions::new(
            MissionSource::File("/nonexistent/x.moos".into()),
            scripted_helm(vec![]),
        );
        assert!(matches!(
            build(&o),
            Err(SimError::Mission(MissionError::Io { .. }))
        ));
        let mut o = SimOptions::new(MissionSource::Bundled, no_helm("no helm here"));
        o.until = Some("((".into());
        assert!(matches!(build(&o), Err(SimError::Usage(_))));
        o.until = None;
        let e = build(&o).err().unwrap().to_string();
        assert!(e.contains("no helm here"), "{e}");
    }

    proptest! {
        #[test]
        fn spec_parsers_never_panic(s in "\\PC{0,60}") {
            let _ = VehicleSpec::parse(&s);
            let _ = Poke::parse(&s, PokeWhen::Deploy);
        }
    }
}
