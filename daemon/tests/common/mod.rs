//! Helpers shared by the daemon's integration tests: where the reference material is,
//! `backseat` as a child process ([`daemon`]), a notify socket standing in for systemd's
//! ([`notify`]) and waiting for a state on a MOOS bus ([`watch`]).

#![allow(dead_code)]

pub mod daemon;
pub mod notify;
pub mod watch;

use std::path::PathBuf;

/// The shared reference directory: `$BACKSEAT_SHARED` if set, else `../shared` beside
/// the workspace. The package directory is read when the test runs (cargo sets
/// `CARGO_MANIFEST_DIR` for it), so a test binary built in another checkout that
/// shares the build cache still looks beside this one; the compile-time value is
/// the fallback.
pub fn shared() -> PathBuf {
    if let Some(p) = std::env::var_os("BACKSEAT_SHARED") {
        return PathBuf::from(p);
    }
    let pkg = std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    pkg.join("../../shared")
}
