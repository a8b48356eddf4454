//! The command line (clap derive, STYLE §3): `backseat run` serves the bus
//! over the MOOS wire protocol (or joins a MOOSDB with `--moos-connect`),
//! `backseat poke HOST:PORT VAR=VAL...` writes variables like uPokeDB, and
//! `backseat scope HOST:PORT [VARS|--all]` shows them like uXMS (spec §12).
//! New subcommands (`sim`, `check`, ...) are added as [`Command`] variants and
//! arms of [`execute`]; the MOOS flags are a reusable [`MoosArgs`] group.

use std::future::Future;
use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use thiserror::Error;
use tracing::info;

use crate::bus::{Bus, BusConfig};
use crate::clock::Clock;
use crate::config::{ConfigError, MoosConfig, MoosMode, RawConfig};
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

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the daemon: the bus, served to MOOS tools (or bridged to a MOOSDB).
    Run(RunArgs),
    /// Write variables to a MOOSDB (ours or a real one), then show them.
    Poke(PokeArgs),
    /// Watch variables of a MOOSDB in the terminal (like uXMS).
    Scope(ScopeArgs),
}

/// `backseat run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Configuration file (TOML).
    #[arg(short = 'c', long = "config")]
    pub config: Option<PathBuf>,
    /// MOOS options (override the file).
    #[command(flatten)]
    pub moos: MoosArgs,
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
    /// Apply the flags over a file's `[moos]` section and validate.
    pub fn apply(&self, mut raw: RawConfig) -> Result<MoosConfig, ConfigError> {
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
        raw.moos.validate()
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
    }
    Ok(())
}

/// Execute a parsed command line; `shutdown` ends long-running commands.
pub async fn execute(cli: Cli, shutdown: impl Future<Output = ()>) -> Result<(), CliError> {
    match cli.command {
        Command::Run(args) => {
            let raw = match &args.config {
                Some(p) => RawConfig::load(p)?,
                None => RawConfig::default(),
            };
            let moos = args.moos.apply(raw)?;
            let clock = Clock::wall_warped(moos.time_warp);
            let bus = Bus::new(
                clock,
                BusConfig {
                    community: moos.community.clone(),
                },
            );
            run_moos(bus, &moos, shutdown).await
        }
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
