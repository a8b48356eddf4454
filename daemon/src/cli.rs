//! The command line (clap derive, STYLE §3): `backseat run` serves the bus
//! over the MOOS wire protocol (or joins a MOOSDB with `--moos-connect`),
//! `backseat poke HOST:PORT VAR=VAL...` writes variables like uPokeDB, and
//! `backseat scope HOST:PORT [VARS|--all]` shows them like uXMS (spec §12).
//! New subcommands (`sim`, `check`, ...) are added as [`Command`] variants and
//! arms of [`execute`]; the MOOS flags are a reusable [`MoosArgs`] group.
//! `backseat sim` runs a mission in simulated time ([`crate::sim`], spec §13),
//! `backseat nsplug IN OUT VAR=VAL...` expands a mission file (spec §5.8) and
//! `backseat check FILE` parses a `.bhv`, `.moos` or `.toml` file and reports, and
//! `backseat replay TRACE` replays a reference helm trace (the helm's replay harness), and
//! `backseat view LOG.alog...` shows logs on the web map ([`crate::web`]; `--web ADDR` on
//! `run` and `sim` shows the live map).

use std::future::Future;
use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use thiserror::Error;
use tracing::info;

use crate::bus::Bus;
use crate::clock::Clock;
use crate::config::{ConfigError, ConfigFile, MoosConfig, MoosMode, RawConfig};
use crate::moos::tools::{self, Assignment, ScopeOptions, ToolError};
use crate::moos::{bridge, server};

/// backseat: a payload-autonomy gateway for marine robots.
#[derive(Debug, Parser)]
#[command(name = "backseat", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// The tracing filter the command's config asks for (`[logging] level` of `run -c`).
    pub fn log_level(&self) -> Option<String> {
        match &self.command {
            Command::Run(RunArgs {
                config: Some(p), ..
            }) => RawConfig::load(p).ok().map(|r| r.logging.level),
            _ => None,
        }
    }
}

/// Subcommands.
// Parsed once per process: the size of the larger variants costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the daemon: the bus, served to MOOS tools (or bridged to a MOOSDB).
    Run(RunArgs),
    /// Write variables to a MOOSDB (ours or a real one), then show them.
    Poke(PokeArgs),
    /// Watch variables of a MOOSDB in the terminal (like uXMS).
    Scope(ScopeArgs),
    /// Run a mission with simulated vehicles (default: the bundled mission).
    Sim(SimArgs),
    /// Expand a mission file with nsplug: IN OUT [VAR=VAL | FLAG]...
    Nsplug(NsplugArgs),
    /// Parse a .bhv, .moos or .toml file and report what it declares.
    Check(CheckArgs),
    /// Replay a reference pHelmIvP trace through the helm and report match rates.
    Replay(ReplayArgs),
    /// Show .alog files on the map in a browser, with a time slider (like alogview).
    View(ViewArgs),
}

/// `backseat view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The logs (one per vehicle; they play together on MOOS time).
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Serve the map on ADDR (HOST:PORT, or a port on 127.0.0.1; 0 = any free port).
    #[arg(long = "web", value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub web: String,
    /// The mission's .moos file: its datum places LAT/LON-only reports.
    #[arg(long)]
    pub mission: Option<PathBuf>,
}

/// `backseat replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The trace (format of shared/fixtures/traces/README.md).
    pub trace: PathBuf,
    /// The mission's .moos file (default: the one the trace header names).
    #[arg(long)]
    pub mission: Option<PathBuf>,
}

/// `backseat sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The mission's .moos file (nsplug is applied; its .bhv is read from the same
    /// directory). Default: the bundled mission.
    #[arg(conflicts_with = "launch")]
    pub mission: Option<PathBuf>,
    /// A launch description (TOML: the meta files, each vehicle's macros, the shoreside,
    /// the simulated radio) instead of a mission file; see `missions/m2_berta.launch.toml`.
    #[arg(long, value_name = "FILE.toml")]
    pub launch: Option<PathBuf>,
    /// The directory of the launch's meta files, replacing its `dir`.
    #[arg(long, value_name = "DIR", requires = "launch")]
    pub fixtures: Option<PathBuf>,
    /// Pace: N simulated seconds per wall second (default: as fast as possible).
    #[arg(long, conflicts_with = "fast")]
    pub warp: Option<f64>,
    /// Run as fast as possible (the default).
    #[arg(long)]
    pub fast: bool,
    /// Stop when this condition holds on a vehicle, e.g. "MODE = ACTIVE:RETURNING".
    #[arg(long, value_name = "COND")]
    pub until: Option<String>,
    /// Simulated-time limit, seconds.
    #[arg(long, value_name = "S", default_value_t = 3600.0)]
    pub duration: f64,
    /// A vehicle: NAME[:MACRO=VAL;MACRO=VAL...] or NAME=MACRO=VAL;... (repeat for several
    /// vehicles; VNAME=NAME is defined for nsplug).
    #[arg(long = "vehicle", value_name = "NAME=...")]
    pub vehicles: Vec<String>,
    /// An nsplug macro for every vehicle, MACRO=VAL (repeatable).
    #[arg(long = "macro", value_name = "K=V")]
    pub macros: Vec<String>,
    /// Deploy poke VAR=VAL (repeatable; replaces DEPLOY=true, MOOS_MANUAL_OVERRIDE=false).
    #[arg(long = "deploy", value_name = "VAR=VAL")]
    pub deploy: Vec<String>,
    /// A later poke, SECS:VAR=VAL, SECS after the deploy (repeatable).
    #[arg(long = "poke-at", value_name = "SECS:VAR=VAL")]
    pub poke_at: Vec<String>,
    /// Behaviour file to use instead of the helm block's `behaviors` (repeatable; nsplug
    /// is applied with each vehicle's macros), e.g. a mission's meta_vehicle.bhv.
    #[arg(long = "bhv", value_name = "FILE")]
    pub bhv: Vec<PathBuf>,
    /// Obstacle file (`poly = pts={..},label=..` lines, as uFldObstacleSim reads): a
    /// simulated obstacle field posting GIVEN_OBSTACLE on every vehicle.
    #[arg(long = "obstacles", value_name = "FILE")]
    pub obstacles: Option<PathBuf>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for the .alog files and the SVG plot.
    #[arg(long = "out", value_name = "DIR", default_value = "backseat-sim")]
    pub out: PathBuf,
    /// Write no files.
    #[arg(long)]
    pub no_log: bool,
    /// No progress line.
    #[arg(long, short)]
    pub quiet: bool,
    /// Write the bundled mission (.moos + .bhv) into DIR and exit.
    #[arg(long, value_name = "DIR")]
    pub write_example: Option<PathBuf>,
    /// Run the vehicle through a platform's real driver and its twin (speaking the real
    /// bytes over a pty, a socket or an in-process CAN bus) instead of the mission's
    /// simulator app: `sim` (the platform framework with the simulated vehicle), or a
    /// driver family's twin. Paced at `--warp` (default 10): real transports take real time.
    #[arg(long, value_name = "NAME")]
    pub platform: Option<String>,
    /// Serve each vehicle's bus over the MOOS protocol on 127.0.0.1, vehicle i on PORT+i
    /// (0 = any free port), so MOOS tools can watch or poke a `--warp` run. The run is then
    /// on MOOS time, Unix time × warp, as a MOOSDB's (so its log depends on when it ran);
    /// writes from such clients make the log depend on them too.
    #[arg(long = "moos-port", value_name = "PORT")]
    pub moos_port: Option<u16>,
    /// The live map (`--web ADDR`; a run with it is paced at warp 1 unless --warp or
    /// --fast is given, and the map stays up after the run until Ctrl-C).
    #[command(flatten)]
    pub web: crate::web::WebArgs,
}

/// `backseat nsplug`.
#[derive(Debug, Args)]
pub struct NsplugArgs {
    /// Input file.
    pub input: PathBuf,
    /// Output file (`-` for stdout).
    pub output: PathBuf,
    /// Macros: VAR=VAL, or a bare FLAG (defined without value).
    pub macros: Vec<String>,
    /// Directories searched for #include files after `.` (colon-separated).
    #[arg(long)]
    pub path: Vec<String>,
    /// Fail on an undefined macro.
    #[arg(long, conflicts_with = "lenient")]
    pub strict: bool,
    /// Keep partial expansions of lines with undefined macros.
    #[arg(long)]
    pub lenient: bool,
}

/// `backseat check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A .bhv, .moos or .toml file.
    pub file: PathBuf,
}

/// `backseat run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The vehicle configuration (TOML; see systemd/vehicle.toml.example). Without it the
    /// embedded default runs: the bundled mission on the simulated vehicle, MOOS on
    /// 127.0.0.1:9000, waiting for `backseat poke 127.0.0.1:9000 DEPLOY=true
    /// MOOS_MANUAL_OVERRIDE=false`.
    #[arg(short = 'c', long = "config")]
    pub config: Option<PathBuf>,
    /// Run as a fleet's shoreside: no platform, the mission's uFldShoreBroker and
    /// uFldNodeComms find the vehicles over pShare (`[share]` role = "shoreside",
    /// enabled).
    #[arg(long)]
    pub shoreside: bool,
    /// MOOS options (override the file).
    #[command(flatten)]
    pub moos: MoosArgs,
    /// The live map (over the file's `[web]`).
    #[command(flatten)]
    pub web: crate::web::WebArgs,
}

/// MOOS flags shared by `run` (and later `sim`).
#[derive(Debug, Clone, Default, Args)]
pub struct MoosArgs {
    /// Address to serve the bus on (default 127.0.0.1).
    #[arg(long = "moos-host")]
    pub host: Option<String>,
    /// Port to serve the bus on (default 9000; 0 = any free port).
    #[arg(long = "moos-port")]
    pub port: Option<u16>,
    /// Join the MOOSDB at HOST:PORT instead of serving.
    #[arg(long = "moos-connect", value_name = "HOST:PORT")]
    pub connect: Option<String>,
    /// Community name.
    #[arg(long = "moos-community")]
    pub community: Option<String>,
    /// MOOS time warp.
    #[arg(long = "moos-time-warp")]
    pub time_warp: Option<f64>,
}

impl MoosArgs {
    /// Apply the flags over a file's `[moos]` section and validate it.
    pub fn apply(&self, mut raw: RawConfig) -> Result<MoosConfig, ConfigError> {
        self.apply_raw(&mut raw);
        raw.moos.validate()
    }

    /// Apply the flags over a file's `[moos]` section.
    pub fn apply_raw(&self, raw: &mut RawConfig) {
        let m = &mut raw.moos;
        if let Some(h) = &self.host {
            m.host.clone_from(h);
        }
        if let Some(p) = self.port {
            m.port = p;
        }
        if let Some(c) = &self.connect {
            m.connect = Some(c.clone());
        }
        if let Some(c) = &self.community {
            m.community.clone_from(c);
        }
        if let Some(w) = self.time_warp {
            m.time_warp = w;
        }
    }
}

/// `backseat poke`.
#[derive(Debug, Args)]
pub struct PokeArgs {
    /// The MOOSDB, HOST:PORT.
    pub addr: String,
    /// VAR=VALUE (a number is a double) or VAR:=STRING.
    #[arg(required = true)]
    pub assignments: Vec<String>,
    /// How long to wait for the DB, milliseconds.
    #[arg(long, default_value_t = 3000)]
    pub timeout_ms: u64,
}

/// `backseat scope`.
#[derive(Debug, Args)]
pub struct ScopeArgs {
    /// The MOOSDB, HOST:PORT.
    pub addr: String,
    /// Variables to watch.
    pub vars: Vec<String>,
    /// Watch every variable.
    #[arg(long)]
    pub all: bool,
    /// Print one frame and exit.
    #[arg(long)]
    pub once: bool,
    /// Redraw period, milliseconds.
    #[arg(long, default_value_t = 1000)]
    pub period_ms: u64,
}

/// CLI errors.
#[derive(Debug, Error)]
pub enum CliError {
    /// Configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A MOOS tool failed.
    #[error(transparent)]
    Tool(#[from] ToolError),
    /// Serving failed (e.g. the port is taken).
    #[error("MOOS server: {0}")]
    Io(#[from] std::io::Error),
    /// Bad arguments.
    #[error("{0}")]
    Usage(String),
    /// A poke was not accepted by the DB.
    #[error("{0} of the writes were not accepted")]
    PokeRejected(usize),
    /// A mission file.
    #[error(transparent)]
    Mission(#[from] backseat_helm::mission::Error),
    /// The simulation.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// Loading a mission.
    #[error(transparent)]
    Load(#[from] crate::mission::MissionError),
    /// The helm (replay).
    #[error(transparent)]
    Helm(#[from] backseat_helm::engine::Error),
    /// `check`: the mission does not parse, or the helm would refuse it.
    #[error(transparent)]
    Check(#[from] backseat_helm::mission::CheckError),
    /// The daemon.
    #[error(transparent)]
    Daemon(#[from] crate::service::daemon::DaemonError),
    /// The web map.
    #[error(transparent)]
    Web(#[from] crate::web::WebError),
}

/// An error and its causes on one line, `outer: cause: root`, leaving out a cause whose
/// text the line already holds (our messages often quote their source).
pub fn error_report(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let t = c.to_string();
        if !text.contains(&t) {
            text.push_str(": ");
            text.push_str(&t);
        }
        cause = c.source();
    }
    text
}

/// The helm `backseat sim` uses: the helm engine.
pub fn sim_helm() -> crate::sim::HelmFactory {
    crate::apps::engine_helm::engine_helm()
}

fn parse_kv(s: &str) -> Result<(String, String), CliError> {
    s.split_once('=')
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .ok_or_else(|| CliError::Usage(format!("`{s}` is not K=V")))
}

/// Build the sim options of `backseat sim` from its arguments.
pub fn sim_options(args: &SimArgs) -> Result<crate::sim::SimOptions, CliError> {
    use crate::sim::{MissionSource, Pace, Poke, PokeWhen, SimOptions, VehicleSpec};
    let src = match &args.mission {
        Some(p) => MissionSource::File(p.clone()),
        None => MissionSource::Bundled,
    };
    let mut o = match &args.launch {
        Some(l) => {
            let l = crate::sim::launch::Launch::load(l, args.fixtures.as_deref())
                .map_err(|e| CliError::Usage(e.to_string()))?;
            SimOptions::from_launch(&l, sim_helm())
        }
        None => SimOptions::new(src, sim_helm()),
    };
    o.pace = match args.warp {
        Some(w) if w.is_finite() && w > 0.0 => Pace::Warp(w),
        Some(w) => return Err(CliError::Usage(format!("--warp {w}: must be > 0"))),
        None => Pace::Fast,
    };
    o.until.clone_from(&args.until);
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(CliError::Usage("--duration must be > 0".into()));
    }
    o.duration = Duration::from_secs_f64(args.duration);
    let vehicles: Vec<VehicleSpec> = args
        .vehicles
        .iter()
        .map(|v| VehicleSpec::parse(v))
        .collect::<Result<_, _>>()?;
    if !vehicles.is_empty() {
        o.vehicles = vehicles;
    }
    for m in &args.macros {
        o.macros.push(parse_kv(m)?);
    }
    if !args.deploy.is_empty() {
        o.deploy = Some(args.deploy.clone());
    }
    for p in &args.poke_at {
        let bad = || CliError::Usage(format!("--poke-at {p}: expected SECS:VAR=VAL"));
        let (t, a) = p.split_once(':').ok_or_else(bad)?;
        let t: f64 = t.trim().parse().map_err(|_| bad())?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(bad());
        }
        let poke =
            Poke::parse(a, PokeWhen::AfterDeploy(Duration::from_secs_f64(t))).ok_or_else(bad)?;
        o.pokes.push(poke);
    }
    o.seed = args.seed;
    if !args.bhv.is_empty() {
        o.bhv_files.clone_from(&args.bhv);
    }
    o.obstacles.clone_from(&args.obstacles);
    o.out_dir = (!args.no_log).then(|| args.out.clone());
    Ok(o)
}

async fn run_sim(args: SimArgs, shutdown: impl Future<Output = ()>) -> Result<(), CliError> {
    use std::io::IsTerminal;
    if let Some(dir) = &args.write_example {
        let files = crate::mission::bundled::write_example(dir)?;
        for f in files {
            println!("wrote {}", f.display());
        }
        return Ok(());
    }
    if let Some(name) = args.platform.clone() {
        return run_sim_platform(args, name, shutdown).await;
    }
    let mut opts = sim_options(&args)?;
    if args.web.web.is_some() && args.warp.is_none() && !args.fast {
        opts.pace = crate::sim::Pace::Warp(1.0);
    }
    if args.moos_port.is_some() {
        // Real MOOS apps attach: run on their clock (issue 9).
        crate::sim::use_moos_time(&mut opts);
    }
    let (mut runner, base) = crate::sim::build(&opts)?;
    let cancel = runner.cancel_flag();
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let web = crate::web::start_for_sim(&args.web, &opts, &runner, stop_rx.clone()).await?;
    let mut servers = Vec::new();
    if let Some(port) = args.moos_port {
        for (i, v) in runner.vehicles.iter().enumerate() {
            let p = if port == 0 {
                0
            } else {
                port.saturating_add(u16::try_from(i).unwrap_or(u16::MAX))
            };
            let listener = tokio::net::TcpListener::bind(("127.0.0.1", p)).await?;
            eprintln!(
                "serving {}'s bus over MOOS on {}",
                v.name,
                listener.local_addr()?
            );
            let mut rx = stop_rx.clone();
            servers.push(tokio::spawn(server::serve(
                listener,
                v.bus.clone(),
                server::ServerConfig::default(),
                async move {
                    let _ = rx.wait_for(|s| *s).await;
                },
            )));
        }
    }
    let quiet = args.quiet;
    let task = tokio::task::spawn_blocking(move || {
        let tty = std::io::stderr().is_terminal();
        let mut last = std::time::Instant::now();
        let mut last_line = -1e9;
        let r = crate::sim::finish(&opts, &mut runner, base, |p| {
            if quiet {
                return;
            }
            let due = if tty {
                last.elapsed() >= Duration::from_millis(200)
            } else {
                p.t - last_line >= 60.0
            };
            if !due {
                return;
            }
            last = std::time::Instant::now();
            last_line = p.t;
            let mut line = format!("t={:7.1}s", p.t);
            for v in &p.vehicles {
                let (x, y) = v.position.unwrap_or((0.0, 0.0));
                line.push_str(&format!(
                    "  {} {} x={x:.1} y={y:.1}{}",
                    v.name,
                    if v.state.is_empty() { "-" } else { v.state },
                    if v.mode.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", v.mode)
                    }
                ));
            }
            if tty {
                eprint!("\r{line:<100}");
            } else {
                eprintln!("{line}");
            }
        });
        if tty && !quiet {
            eprintln!();
        }
        r
    });
    tokio::pin!(task);
    tokio::pin!(shutdown);
    let mut stopped = false;
    let run = tokio::select! {
        r = &mut task => r,
        _ = &mut shutdown => {
            stopped = true;
            cancel.store(true, std::sync::atomic::Ordering::Relaxed);
            task.await
        }
    };
    let run = run.map_err(|e| CliError::Usage(format!("simulation task failed: {e}")));
    if let (Some(_), false) = (&web, stopped) {
        // The map keeps showing the run's end.
        if let Ok(Ok(r)) = &run {
            print!("{}", r.summary);
        }
        eprintln!("backseat: the run has ended; the map stays up until Ctrl-C");
        shutdown.await;
    }
    let _ = stop_tx.send(true);
    for s in servers {
        let _ = s.await;
    }
    if let Some(w) = web {
        w.join(Duration::from_millis(500)).await;
    }
    let run = run??;
    if args.web.web.is_none() || stopped {
        print!("{}", run.summary);
    }
    Ok(())
}

fn run_nsplug(args: NsplugArgs) -> Result<(), CliError> {
    use backseat_helm::mission::nsplug::{expand_file, Macros, Options, UndefinedPolicy};
    let macros = Macros::from_args(&args.macros);
    let mut opts = Options::default();
    for p in &args.path {
        opts.add_path_list(p);
    }
    opts.undefined = if args.strict {
        UndefinedPolicy::Strict
    } else if args.lenient {
        UndefinedPolicy::Lenient
    } else {
        UndefinedPolicy::KeepLine
    };
    let text = expand_file(&args.input, &macros, &opts)?;
    if args.output.as_os_str() == "-" {
        print!("{text}");
    } else {
        std::fs::write(&args.output, text)?;
    }
    Ok(())
}

fn run_check(args: CheckArgs) -> Result<(), CliError> {
    let ext = args
        .file
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        // Every behaviour instantiated, as the helm does at start (helm::mission::check).
        "bhv" | "moos" => print!("{}", backseat_helm::mission::check_file(&args.file)?),
        "toml" => {
            let file = ConfigFile::load(&args.file)?;
            let cfg = file.validate()?;
            let notes = match crate::service::daemon::check(&cfg, &sim_helm()) {
                Ok(n) => n,
                Err(crate::service::daemon::DaemonError::Config(e)) => {
                    return Err(file.locate_error(e).into())
                }
                Err(e) => return Err(e.into()),
            };
            println!(
                "vehicle: {}",
                cfg.vehicle
                    .name
                    .as_deref()
                    .unwrap_or("(the mission's Community)")
            );
            println!(
                "mission: {}",
                crate::mission::mission_name(&cfg.mission.source)
            );
            println!("platform: {}", cfg.platform.kind.as_str());
            for d in &cfg.platform.drivers {
                println!("  driver {} ({})", d.name, d.kind);
            }
            match &cfg.moos.mode {
                MoosMode::Serve(a) => println!("moos: serving on {a}"),
                MoosMode::Connect(b) => println!("moos: joining {}", b.addr),
                MoosMode::Off => println!("moos: off"),
            }
            if cfg.share.enabled {
                let sh = &cfg.share;
                println!(
                    "share: {} listening on {}{}",
                    match sh.role {
                        crate::config::share::Role::Vehicle => "vehicle",
                        crate::config::share::Role::Shoreside => "shoreside",
                    },
                    sh.listen
                        .as_ref()
                        .map(|r| r.to_string())
                        .unwrap_or_else(|| "the mission's pShare input".into()),
                    if sh.shore.is_empty() {
                        String::new()
                    } else {
                        format!(", shoreside {}", sh.shore.join(" & "))
                    }
                );
            }
            for n in notes {
                println!("  {n}");
            }
        }
        _ => {
            return Err(CliError::Usage(format!(
                "check: {}: expected a .bhv, .moos or .toml file",
                args.file.display()
            )))
        }
    }
    println!("{}: ok", args.file.display());
    Ok(())
}

/// Run the bus's MOOS side per `cfg` until `shutdown` resolves.
pub async fn run_moos(
    bus: Bus,
    cfg: &MoosConfig,
    shutdown: impl Future<Output = ()>,
) -> Result<(), CliError> {
    match &cfg.mode {
        MoosMode::Serve(addr) => {
            let listener = tokio::net::TcpListener::bind(addr).await?;
            info!(addr = %listener.local_addr()?, "serving the bus over MOOS");
            server::serve(listener, bus, cfg.server.clone(), shutdown).await?;
        }
        MoosMode::Connect(b) => bridge::run(bus, b.clone(), shutdown).await,
        MoosMode::Off => shutdown.await,
    }
    Ok(())
}

/// `backseat run`: the daemon on the wall clock until `shutdown`.
async fn run_daemon(args: RunArgs, shutdown: impl Future<Output = ()>) -> Result<(), CliError> {
    use crate::apps::runner::StopRule;
    use crate::service::daemon::{self, DaemonClock, DaemonSpec};
    let mut file = match &args.config {
        Some(p) => ConfigFile::load(p)?,
        None => ConfigFile::embedded(),
    };
    args.moos.apply_raw(&mut file.raw);
    args.web.apply_raw(&mut file.raw);
    if args.shoreside {
        file.raw.share.enabled = true;
        file.raw.share.role = Some("shoreside".into());
    }
    let config = file.validate()?;
    let clock = Clock::wall_warped(config.moos.time_warp);
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Wall(clock),
        helm: sim_helm(),
        seed: 1,
        stop: StopRule::default(),
        deploy: Vec::new(),
        pokes: Vec::new(),
        twins: None,
        notifier: std::sync::Arc::new(crate::service::notify::Notifier::from_env()),
        on_bound: Some(Box::new(|a| eprintln!("backseat: serving MOOS on {a}"))),
    };
    let report = daemon::run(spec, shutdown).await?;
    for l in &report.logs {
        eprintln!("backseat: wrote {}", l.display());
    }
    Ok(())
}

/// `backseat sim --platform NAME`: the daemon on simulated time paced at the warp, with
/// the twins of `NAME`.
async fn run_sim_platform(
    args: SimArgs,
    name: String,
    shutdown: impl Future<Output = ()>,
) -> Result<(), CliError> {
    use crate::service::daemon::{self, DaemonClock, DaemonSpec};
    if args.fast {
        return Err(CliError::Usage(
            "--platform runs real transports in real time: use --warp N, not --fast".into(),
        ));
    }
    let mut opts = sim_options(&args)?;
    if args.moos_port.is_some() {
        // Real MOOS apps attach: run on their clock (issue 9).
        crate::sim::use_moos_time(&mut opts);
    }
    if !opts.vehicles.is_empty() {
        return Err(CliError::Usage(
            "--platform runs one vehicle; --vehicle is for the plain sim".into(),
        ));
    }
    let twins = crate::platform::twins::setup(&name).map_err(CliError::Usage)?;
    let warp = match opts.pace {
        crate::sim::Pace::Warp(w) => w,
        crate::sim::Pace::Fast => 10.0,
    };
    let mut raw = RawConfig::default();
    raw.mission.moos = args.mission.clone();
    raw.mission.bhv.clone_from(&args.bhv);
    for (k, v) in &opts.macros {
        raw.mission
            .macros
            .insert(k.clone(), toml::Value::String(v.clone()));
    }
    raw.logging.dir = Some(match &opts.out_dir {
        Some(d) => d.display().to_string(),
        None => String::new(),
    });
    let mut config = raw.validate()?;
    config.web = args.web.config()?;
    config.moos.mode = match args.moos_port {
        Some(p) => MoosMode::Serve(std::net::SocketAddr::from(([127, 0, 0, 1], p))),
        None => MoosMode::Off,
    };
    let until = match &opts.until {
        Some(c) => Some(
            backseat_helm::logic::Condition::parse(c)
                .map_err(|e| CliError::Usage(format!("--until {c}: {e}")))?,
        ),
        None => None,
    };
    let mut deploy = Vec::new();
    for d in opts
        .deploy
        .clone()
        .unwrap_or_else(|| vec!["DEPLOY=true".into(), "MOOS_MANUAL_OVERRIDE=false".into()])
    {
        deploy.push(
            crate::sim::Poke::parse(&d, crate::sim::PokeWhen::Deploy)
                .ok_or_else(|| CliError::Usage(format!("deploy poke `{d}` is not VAR=VALUE")))?,
        );
    }
    let spec = DaemonSpec {
        config,
        clock: DaemonClock::Simulated {
            start_epoch: opts.start_epoch,
            warp,
        },
        helm: opts.helm.clone(),
        seed: opts.seed,
        stop: crate::sim::StopRule {
            until,
            duration: Some(opts.duration),
            on_mission_end: true,
            linger: opts.linger,
        },
        deploy,
        pokes: opts.pokes.clone(),
        twins: Some(twins),
        notifier: std::sync::Arc::new(crate::service::notify::Notifier::disabled()),
        on_bound: Some(Box::new(|a| eprintln!("serving the bus over MOOS on {a}"))),
    };
    let report = daemon::run(spec, shutdown).await?;
    let mut summary = crate::sim::Summary {
        mission: crate::mission::mission_name(&opts.mission),
        seed: opts.seed,
        ..Default::default()
    };
    if let Some(o) = &report.outcome {
        summary.sim_secs = o.sim_secs;
        summary.wall_secs = o.wall_secs;
        summary.deploy_at = o.deploy_at;
        summary.stop_reason = o.stop_reason.clone();
    }
    summary.vehicles = report.records;
    summary.files = report.logs;
    summary.notes.push(format!(
        "platform {name}: driver and twin over their real transport"
    ));
    print!("{summary}");
    Ok(())
}

/// Execute a parsed command line; `shutdown` ends long-running commands.
pub async fn execute(cli: Cli, shutdown: impl Future<Output = ()>) -> Result<(), CliError> {
    match cli.command {
        Command::Run(args) => run_daemon(args, shutdown).await,
        Command::Poke(args) => {
            let assignments = args
                .assignments
                .iter()
                .map(|a| Assignment::parse(a))
                .collect::<Result<Vec<_>, _>>()?;
            let results = tools::poke(
                &args.addr,
                &assignments,
                Duration::from_millis(args.timeout_ms),
            )
            .await?;
            let mut rejected = 0;
            for r in &results {
                let state = if r.accepted { "ok" } else { "NOT ACCEPTED" };
                if !r.accepted {
                    rejected += 1;
                }
                println!(
                    "{:<24} = {:<24} source={:<20} {}",
                    r.name,
                    r.value.as_deref().unwrap_or("(no reply)"),
                    r.source.as_deref().unwrap_or("-"),
                    state
                );
            }
            if rejected > 0 {
                return Err(CliError::PokeRejected(rejected));
            }
            Ok(())
        }
        Command::Scope(args) => {
            if args.vars.is_empty() && !args.all {
                return Err(CliError::Usage(
                    "scope: give variable names or --all".into(),
                ));
            }
            let opts = ScopeOptions {
                vars: args.vars,
                all: args.all,
                once: args.once,
                period: Duration::from_millis(args.period_ms.max(10)),
            };
            tokio::select! {
                r = tools::scope(&args.addr, &opts) => r?,
                _ = shutdown => {}
            }
            Ok(())
        }
        Command::Sim(args) => run_sim(args, shutdown).await,
        Command::Nsplug(args) => run_nsplug(args),
        Command::Check(args) => run_check(args),
        Command::View(args) => {
            let web = crate::web::WebArgs {
                web: Some(args.web),
                view_only: true,
            };
            crate::web::run_view(&web, &args.logs, args.mission.as_deref(), shutdown).await?;
            Ok(())
        }
        Command::Replay(args) => {
            use backseat_helm::engine::replay::{replay_trace, replay_trace_auto};
            let report = match &args.mission {
                Some(m) => replay_trace(&args.trace, m)?,
                None => replay_trace_auto(&args.trace)?,
            };
            print!("{report}");
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_report_is_one_line_without_repeats() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = CliError::Io(io);
        assert_eq!(error_report(&e), "MOOS server: no such file");
        let bad: Result<f64, _> = "x".parse::<f64>();
        let e = CliError::Usage(format!("--warp: {}", bad.unwrap_err()));
        assert_eq!(error_report(&e), "--warp: invalid float literal");
    }

    #[tokio::test]
    async fn run_serves_and_stops_on_shutdown() {
        let cli = Cli::try_parse_from(["backseat", "run", "--moos-port", "0"]).unwrap();
        let r = tokio::time::timeout(Duration::from_secs(10), execute(cli, async {})).await;
        assert!(matches!(r, Ok(Ok(()))), "{r:?}");
        let bad = Cli::try_parse_from(["backseat", "run", "--moos-host", "not-an-ip"]).unwrap();
        let e = execute(bad, async {}).await.unwrap_err();
        assert!(e.to_string().contains("moos.host"), "{e}");
    }

    #[test]
    fn parses_subcommands() {
        let c = Cli::try_parse_from([
            "backseat",
            "run",
            "--moos-host",
            "127.0.0.1",
            "--moos-port",
            "0",
        ])
        .unwrap();
        let Command::Run(r) = c.command else {
            panic!("not run")
        };
        let m = r.moos.apply(RawConfig::default()).unwrap();
        assert!(matches!(m.mode, MoosMode::Serve(a) if a.port() == 0));
        let c = Cli::try_parse_from(["backseat", "poke", "127.0.0.1:9000", "DEPLOY=true"]).unwrap();
        assert!(matches!(c.command, Command::Poke(p) if p.assignments == ["DEPLOY=true"]));
        assert!(Cli::try_parse_from(["backseat", "poke", "127.0.0.1:9000"]).is_err());
        let c =
            Cli::try_parse_from(["backseat", "replay", "t.trace", "--mission", "m.moos"]).unwrap();
        assert!(matches!(c.command, Command::Replay(r) if r.mission.is_some()));
        let c = Cli::try_parse_from(["backseat", "scope", "h:1", "--all", "--once"]).unwrap();
        assert!(matches!(c.command, Command::Scope(s) if s.all && s.once));
        let c = Cli::try_parse_from(["backseat", "run", "--moos-connect", "h:9000"]).unwrap();
        let Command::Run(r) = c.command else {
            panic!("not run")
        };
        assert!(matches!(
            r.moos.apply(RawConfig::default()).unwrap().mode,
            MoosMode::Connect(_)
        ));
    }

    fn sim_args(args: &[&str]) -> Result<SimArgs, clap::Error> {
        let mut v = vec!["backseat", "sim"];
        v.extend_from_slice(args);
        Cli::try_parse_from(v).map(|c| match c.command {
            Command::Sim(s) => s,
            _ => panic!("not sim"),
        })
    }

    #[test]
    fn sim_arguments_become_options() {
        use crate::sim::{MissionSource, Pace, PokeWhen};
        let a = sim_args(&[]).unwrap();
        let o = sim_options(&a).unwrap();
        assert_eq!(o.mission, MissionSource::Bundled);
        assert_eq!(o.pace, Pace::Fast);
        assert_eq!(o.out_dir, Some(PathBuf::from("backseat-sim")));
        assert!(o.deploy.is_none());
        let a = sim_args(&[
            "m.moos",
            "--warp",
            "10",
            "--until",
            "MODE = ACTIVE:RETURNING",
            "--duration",
            "120",
            "--vehicle",
            "abe:START_POS=x=0,y=0;COLOR=red",
            "--vehicle",
            "ben",
            "--macro",
            "WARP=10",
            "--deploy",
            "DEPLOY=true",
            "--poke-at",
            "300:RETURN=true",
            "--seed",
            "7",
            "--no-log",
        ])
        .unwrap();
        let o = sim_options(&a).unwrap();
        assert_eq!(o.mission, MissionSource::File("m.moos".into()));
        assert_eq!(o.pace, Pace::Warp(10.0));
        assert_eq!(o.duration, Duration::from_secs(120));
        assert_eq!(o.vehicles.len(), 2);
        assert_eq!(
            o.vehicles[0].macros,
            [
                ("VNAME".to_string(), "abe".to_string()),
                ("START_POS".to_string(), "x=0,y=0".to_string()),
                ("COLOR".to_string(), "red".to_string())
            ]
        );
        assert_eq!(o.macros, [("WARP".to_string(), "10".to_string())]);
        assert_eq!(o.deploy, Some(vec!["DEPLOY=true".to_string()]));
        assert!(
            matches!(o.pokes[0].when, PokeWhen::AfterDeploy(d) if d == Duration::from_secs(300))
        );
        assert_eq!(o.seed, 7);
        assert!(o.out_dir.is_none());
        assert!(sim_args(&["--warp", "2", "--fast"]).is_err());
        for bad in [
            &["--warp", "0"][..],
            &["--poke-at", "x:A=1"],
            &["--poke-at", "5:A"],
            &["--macro", "NOEQUALS"],
            &["--vehicle", ":X=1"],
            &["--duration=-1"],
        ] {
            let a = sim_args(bad).unwrap();
            assert!(sim_options(&a).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn check_and_nsplug_commands() {
        let d = std::env::temp_dir().join(format!("backseat-cli-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let bhv = d.join("t.bhv");
        std::fs::write(&bhv, "initialize DEPLOY=false\nBehavior = BHV_Waypoint\n{\n name = w\n condition = DEPLOY = true\n}\n").unwrap();
        run_check(CheckArgs { file: bhv.clone() }).unwrap();
        std::fs::write(d.join("bad.bhv"), "Behavior = \n{").unwrap();
        assert!(run_check(CheckArgs {
            file: d.join("bad.bhv")
        })
        .is_err());
        assert!(run_check(CheckArgs {
            file: d.join("x.txt")
        })
        .is_err());
        let input = d.join("in.moos");
        std::fs::write(
            &input,
            "Community = $(VNAME)\n#ifdef SIM\nsim = yes\n#endif\n",
        )
        .unwrap();
        let out = d.join("out.moos");
        run_nsplug(NsplugArgs {
            input,
            output: out.clone(),
            macros: vec!["VNAME=abe".into(), "SIM".into()],
            path: vec![],
            strict: true,
            lenient: false,
        })
        .unwrap();
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "Community = abe\nsim = yes\n"
        );
        run_check(CheckArgs { file: out }).unwrap();
        // A helm block's behaviour file is checked too, relative to the .moos.
        let moos = d.join("m.moos");
        let helm = |files: &str| {
            format!("ProcessConfig = pHelmIvP\n{{\n domain = course:0:359:360\n{files}}}\n")
        };
        std::fs::write(&moos, helm(" behaviors = t.bhv\n")).unwrap();
        run_check(CheckArgs { file: moos.clone() }).unwrap();
        // The helm would refuse a block without a domain.
        std::fs::write(
            &moos,
            "ProcessConfig = pHelmIvP\n{\n behaviors = t.bhv\n}\n",
        )
        .unwrap();
        let e = run_check(CheckArgs { file: moos.clone() }).unwrap_err();
        assert!(error_report(&e).contains("domain"), "{e}");
        // Every behaviour is instantiated: a misspelt parameter is refused at its line.
        std::fs::write(
            d.join("typo.bhv"),
            "Behavior = BHV_Waypoint\n{\n name = w\n capture_radiuz = 5\n}\n",
        )
        .unwrap();
        let e = run_check(CheckArgs {
            file: d.join("typo.bhv"),
        })
        .unwrap_err();
        assert!(error_report(&e).contains("typo.bhv:4:2: "), "{e}");
        std::fs::write(&moos, helm(" behaviors = gone.bhv\n")).unwrap();
        let e = run_check(CheckArgs { file: moos }).unwrap_err();
        assert!(error_report(&e).contains("gone.bhv"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
