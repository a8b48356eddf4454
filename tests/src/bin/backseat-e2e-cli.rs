//! The `backseat` command line built inside the end-to-end package, so its tests can run it
//! as a separate process (cargo gives integration tests `CARGO_BIN_EXE_backseat-e2e-cli`
//! only for binaries of their own package). It is the daemon's own front end: the same
//! [`backseat::cli::execute`] on the same SIGTERM/SIGINT shutdown, without the daemon
//! binary's allocator and log formatting. Used by `tests/web_browser.rs` (issue 18).

use clap::Parser;

#[tokio::main]
async fn main() -> std::process::ExitCode {
    let cli = backseat::cli::Cli::parse();
    let shutdown = backseat::service::signals::shutdown();
    match backseat::cli::execute(cli, shutdown).await {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", backseat::cli::error_report(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
