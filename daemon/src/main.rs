//! The `backseat` binary: a thin wrapper over the `backseat` library
//! (argument parsing, logging setup, SIGTERM/SIGINT as the shutdown signal).
//!
//! It uses mimalloc as the global allocator: every bus write allocates its
//! variable's name, source and value, and glibc's malloc/free were a fifth of
//! the CPU time of `backseat sim` (BENCHMARKS.md, "Simulation"). It is built without
//! transparent huge pages (`no_thp`): with them its eagerly committed arena tripled
//! the peak RSS of a sim run (18 MB against 7 MB) for no measurable speed.

use clap::Parser;
use tracing_subscriber::EnvFilter;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[tokio::main]
async fn main() -> std::process::ExitCode {
    let cli = backseat::cli::Cli::parse();
    // RUST_LOG wins over the config's `[logging] level`, which wins over `info`.
    let level = cli.log_level().unwrap_or_else(|| "info".into());
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level)),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let shutdown = backseat::service::signals::shutdown();
    match backseat::cli::execute(cli, shutdown).await {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line naming the file or field at fault, whatever RUST_BACKTRACE says.
            eprintln!("error: {}", backseat::cli::error_report(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
