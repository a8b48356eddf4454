//! `backseat sim`: run one or more simulated vehicles through a MOOS mission in simulated
//! time (spec §4.11–§4.12, §9.6, §11, §12.8, §13).
//!
//! A mission is a `.moos` file (nsplug applied, spec §5.8) and the `.bhv` files its
//! pHelmIvP block names. For each vehicle the sim makes one [`Bus`] on a shared mock
//! clock and starts the applications of the mission's Antler list that it implements
//! (uSimMarineV22/uSimMarine, pMarinePIDV22/pMarinePID, pHelmIvP, pNodeReporter, a
//! uTimerScript subset), each at its `AppTick`, launched `MSBetweenLaunches` apart as
//! pAntler does. Everything else in the list is reported as not simulated. The
//! [`runner`] then ticks them, logs every write to an `.alog`, makes the deploy pokes and
//! stops when the mission ends; [`plot`](crate::plot) draws the tracks.
//!
//! * [`apps`]: the app adapters (and the [`HelmCore`] trait the helm plugs into).
//! * [`engine_helm`]: the helm engine as a [`HelmCore`].
//! * [`runner`]: the deterministic scheduler.
//! * [`summary`]: what happened.
//! * [`mission`]: the bundled default mission.
//!
//! Determinism: the clock starts at a fixed epoch ([`SimOptions::start_epoch`]), the
//! schedule is fixed, and nothing reads the wall clock except the optional pacing; the
//! same mission, seed and flags give byte-identical logs.

pub mod apps;
pub mod engine_helm;
pub mod mission;
pub mod runner;
pub mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use backseat_helm::logic::Condition;
use backseat_helm::mission::nsplug::{self, IncludeSource, Macros};
use backseat_helm::mission::{parse_bhv, parse_moos, MissionSpec, MoosFile, ProcessConfig};

use crate::alog::AlogWriter;
use crate::bus::{Bus, BusConfig, ClientOptions};
use crate::clock::{Clock, Timestamp};
use crate::control::{MarinePid, MarinePidConfig};
use crate::node_reporter::{NodeReporter, NodeReporterConfig};
use crate::vehicle::{Geodesy, SimConfig, VehicleModel};

pub use apps::{HelmCore, HelmPost, ScriptedHelm};
pub use runner::{Pace, Poke, PokeWhen, RunOutcome, Runner, StopRule};
pub use summary::{Summary, VehicleRecord};

/// Errors of `backseat sim`.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A mission file could not be read, expanded or parsed.
    #[error(transparent)]
    Mission(#[from] backseat_helm::mission::Error),
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// An application's configuration block is unusable.
    #[error("{vehicle}: {app}: {msg}")]
    App {
        /// Vehicle.
        vehicle: String,
        /// Application.
        app: String,
        /// What is wrong.
        msg: String,
    },
    /// The mission cannot be set up (a missing bundled file, no app the sim runs).
    #[error("{0}")]
    Setup(String),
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

/// Where the mission comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum MissionSource {
    /// The bundled default mission ([`mission`]).
    Bundled,
    /// A `.moos` file; `.bhv` and `#include` files are looked up next to it.
    File(PathBuf),
}

/// One vehicle of a multi-vehicle run: its name (macro `VNAME`) and nsplug macros.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VehicleSpec {
    /// Name.
    pub name: String,
    /// Macros for this vehicle's expansion of the mission files.
    pub macros: Vec<(String, String)>,
}

impl VehicleSpec {
    /// Parse `NAME[:K=V[;K=V...]]` or `NAME=K=V[;K=V...]` (semicolons separate macros,
    /// since values such as `START_POS=x=0,y=0` contain commas).
    pub fn parse(s: &str) -> Result<VehicleSpec, SimError> {
        let (name, rest) = match s.find([':', '=']) {
            Some(i) => (&s[..i], &s[i + 1..]),
            None => (s, ""),
        };
        let name = name.trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(SimError::Usage(format!("--vehicle {s}: bad vehicle name")));
        }
        let mut macros = vec![("VNAME".to_string(), name.to_string())];
        for m in rest.split(';').map(str::trim).filter(|m| !m.is_empty()) {
            let (k, v) = m
                .split_once('=')
                .ok_or_else(|| SimError::Usage(format!("--vehicle {s}: `{m}` is not K=V")))?;
            macros.push((k.trim().to_string(), v.trim().to_string()));
        }
        Ok(VehicleSpec {
            name: name.to_string(),
            macros,
        })
    }
}

/// Makes a helm for a vehicle from its pHelmIvP block and parsed behaviours.
pub type HelmFactory =
    Arc<dyn Fn(HelmSetup<'_>) -> Result<Box<dyn HelmCore>, String> + Send + Sync>;

/// What a [`HelmFactory`] gets.
pub struct HelmSetup<'a> {
    /// Vehicle (community) name: the helm's ownship.
    pub community: &'a str,
    /// The pHelmIvP block.
    pub block: &'a ProcessConfig,
    /// The behaviour files, parsed and merged.
    pub mission: MissionSpec,
    /// Seed for any randomness.
    pub seed: u64,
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
            out_dir: None,
            helm,
            start_epoch: 1_750_000_000.0,
            bhv_files: Vec::new(),
        }
    }
}

/// The result of [`run`].
#[derive(Debug)]
pub struct SimRun {
    /// What happened.
    pub summary: Summary,
    /// How the run ended.
    pub outcome: RunOutcome,
}

/// Include lookup for the mission: the bundled files, or the mission's directory then `.`.
enum Source {
    Bundled(BTreeMap<String, String>),
    Dir(nsplug::FsSource),
}

impl IncludeSource for Source {
    fn load(&self, name: &str) -> Option<(String, String)> {
        match self {
            Source::Bundled(m) => m.load(name),
            Source::Dir(d) => d.load(name),
        }
    }
}

struct Loaded {
    moos: MoosFile,
    bhv: MissionSpec,
    name: String,
}

fn read(path: &Path) -> Result<String, SimError> {
    std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn load_vehicle(opts: &SimOptions, v: Option<&VehicleSpec>) -> Result<Loaded, SimError> {
    let mut macros = Macros::new();
    for (k, val) in opts
        .macros
        .iter()
        .chain(v.iter().flat_map(|v| v.macros.iter()))
    {
        macros.set(k, val);
    }
    let nopts = nsplug::Options::default();
    let (text, file, src, dir) = match &opts.mission {
        MissionSource::Bundled => (
            mission::MOOS.to_string(),
            mission::MOOS_NAME.to_string(),
            Source::Bundled(mission::files()),
            None,
        ),
        MissionSource::File(p) => {
            let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
            let dir = if dir.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                dir
            };
            (
                read(p)?,
                p.display().to_string(),
                Source::Dir(nsplug::FsSource::new(std::slice::from_ref(&dir))),
                Some(dir),
            )
        }
    };
    let expanded = nsplug::expand(&text, &file, &macros, &nopts, &src)?;
    let moos = parse_moos(&expanded, &file)?;
    let mut bhv = MissionSpec::default();
    if let Some(helm) = moos.block("pHelmIvP") {
        let named: Vec<String> = if opts.bhv_files.is_empty() {
            helm.values("behaviors")
                .map(|b| b.trim().to_string())
                .collect()
        } else {
            Vec::new()
        };
        for p in &opts.bhv_files {
            let name = p.display().to_string();
            let expanded = nsplug::expand(&read(p)?, &name, &macros, &nopts, &src)?;
            bhv.extend(parse_bhv(&expanded, &name)?);
        }
        for b in &named {
            let b = b.as_str();
            let (btext, bname) = match (&src, &dir) {
                (Source::Bundled(m), _) => (
                    m.get(b).cloned().ok_or_else(|| {
                        SimError::Setup(format!("bundled mission has no file {b}"))
                    })?,
                    b.to_string(),
                ),
                (_, Some(d)) => {
                    let p = d.join(b);
                    (read(&p)?, p.display().to_string())
                }
                (_, None) => (read(Path::new(b))?, b.to_string()),
            };
            let expanded = nsplug::expand(&btext, &bname, &macros, &nopts, &src)?;
            bhv.extend(parse_bhv(&expanded, &bname)?);
        }
    }
    let name = v
        .map(|v| v.name.clone())
        .or_else(|| moos.community().map(str::to_string))
        .unwrap_or_else(|| "vehicle".into());
    Ok(Loaded { moos, bhv, name })
}

/// The mission's name: the `.moos` file stem.
pub fn mission_name(src: &MissionSource) -> String {
    match src {
        MissionSource::Bundled => mission::NAME.to_string(),
        MissionSource::File(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into()),
    }
}

fn pairs(pc: &ProcessConfig) -> Vec<(String, String)> {
    // MOOS hands apps each line with every blank removed.
    let strip = |s: &str| s.chars().filter(|c| !c.is_whitespace()).collect::<String>();
    pc.params
        .iter()
        .map(|p| (strip(&p.key), strip(&p.value)))
        .collect()
}

fn apptick(pc: &ProcessConfig) -> Option<f64> {
    pc.get("AppTick").and_then(|v| v.trim().parse().ok())
}

fn app_err(vehicle: &str, app: &str, msg: impl ToString) -> SimError {
    SimError::App {
        vehicle: vehicle.to_string(),
        app: app.to_string(),
        msg: msg.to_string(),
    }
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
    for spec in specs {
        let l = load_vehicle(opts, spec)?;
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
                Some(
                    AlogWriter::new(w, &fname, opts.start_epoch)
                        .map_err(|source| SimError::Io { path, source })?,
                )
            }
            None => None,
        };
        let mut v = runner::VehicleRun::new(&l.name, bus.clone(), alog)?;
        add_apps(opts, &l, &bus, &mut v, &mut summary.notes)?;
        runner.add_vehicle(v);
    }
    let deploy: Vec<String> = opts
        .deploy
        .clone()
        .unwrap_or_else(|| vec!["DEPLOY=true".into(), "MOOS_MANUAL_OVERRIDE=false".into()]);
    let mut dp = Vec::new();
    for d in &deploy {
        dp.push(
            Poke::parse(d, PokeWhen::Deploy)
                .ok_or_else(|| SimError::Usage(format!("deploy poke `{d}` is not VAR=VALUE")))?,
        );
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
        let svg = crate::plot::render(&summary.mission, &summary.vehicles);
        std::fs::write(&path, svg).map_err(|source| SimError::Io {
            path: path.clone(),
            source,
        })?;
        summary.files.push(path);
    }
    Ok(SimRun { summary, outcome })
}

const LAUNCH_GAP_DEFAULT_MS: u64 = 100;

fn add_apps(
    opts: &SimOptions,
    l: &Loaded,
    bus: &Bus,
    v: &mut runner::VehicleRun,
    notes: &mut Vec<String>,
) -> Result<(), SimError> {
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
    for (i, app) in runs.iter().enumerate() {
        let offset = Duration::from_millis(gap.saturating_mul(i as u64));
        let empty = ProcessConfig {
            name: app.clone(),
            line: 0,
            params: Vec::new(),
        };
        let block = l.moos.block(app).unwrap_or(&empty);
        let p = pairs(block);
        let period = apps::app_period(apptick(block));
        let connect = |n: &str| bus.connect(n, ClientOptions::default());
        let vname = l.name.as_str();
        match app.as_str() {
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
                let a = apps::SimApp::new(app, connect(app)?, model, pid, period);
                v.add_app(Box::new(a), false, offset);
            }
            "pMarinePIDV22" | "pMarinePID" => {
                let p: Vec<(String, String)> = p
                    .into_iter()
                    .filter(|(k, _)| !k.eq_ignore_ascii_case("active_start"))
                    .collect();
                let cfg = MarinePidConfig::from_pairs(&p).map_err(|e| app_err(vname, app, e))?;
                let a = apps::PidApp::new(app, connect(app)?, MarinePid::new(cfg), period);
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
                let a = apps::NodeReporterApp::new(app, connect(app)?, core, period);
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
                let a = apps::HelmApp::new(app, connect(app)?, core, period);
                v.add_app(Box::new(a), true, offset);
            }
            "uTimerScript" => {
                match apps::TimerScriptApp::from_pairs(app, connect(app)?, period, &p) {
                    Ok(a) => v.add_app(Box::new(a), false, offset),
                    Err(e) => notes.push(format!("{vname}: {e}; uTimerScript not started")),
                }
            }
            "MOOSDB" => {
                let a = apps::DbApp::new(bus.clone(), Duration::from_secs(1));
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
    if !skipped.is_empty() {
        notes.push(format!("{}: not simulated: {}", l.name, skipped.join(", ")));
    }
    if started == 0 {
        return Err(SimError::Setup(format!(
            "{}: the mission starts none of the apps backseat sim runs",
            l.name
        )));
    }
    Ok(())
}

/// A [`HelmFactory`] that always fails with `msg` (for builds without a helm engine).
pub fn no_helm(msg: &'static str) -> HelmFactory {
    Arc::new(move |_| Err(msg.to_string()))
}

/// A [`HelmFactory`] of [`ScriptedHelm`]s with the given legs.
pub fn scripted_helm(legs: Vec<(f64, f64, f64)>) -> HelmFactory {
    Arc::new(move |_| Ok(Box::new(ScriptedHelm::new(legs.clone())) as Box<dyn HelmCore>))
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
        assert!(matches!(build(&o), Err(SimError::Io { .. })));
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
