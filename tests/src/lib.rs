//! End-to-end tests of the backseat daemon live in `tests/tests/`; this
//! library holds the helpers they share (locating `../shared/fixtures`).
#![warn(missing_docs)]
#![deny(unsafe_code)]

use std::path::PathBuf;

/// This package's directory, read when the test runs (cargo sets `CARGO_MANIFEST_DIR`
/// for it) so that a binary built in another checkout sharing the build cache still
/// looks beside this one; the compile-time value is the fallback.
pub fn manifest_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The shared reference directory: `$BACKSEAT_SHARED` if set, else `../shared` next to
/// the workspace. `None` (after printing a skip message naming `what`) if absent.
pub fn shared_dir(what: &str) -> Option<PathBuf> {
    let p = match std::env::var_os("BACKSEAT_SHARED") {
        Some(p) => PathBuf::from(p),
        None => manifest_dir().join("../../shared"),
    };
    if p.join("fixtures").is_dir() {
        Some(p)
    } else {
        println!(
            "skipping {what}: {} not found",
            p.join("fixtures").display()
        );
        None
    }
}

/// The Python interpreter of the peer venv (`tests/peers/setup.sh`):
/// `$BACKSEAT_PEERS_PYTHON`, else `$BACKSEAT_PEERS_VENV/bin/python`, else
/// `/var/tmp/backseat-peers-venv/bin/python`. `None` (after printing a skip message naming
/// `what`) where none exists; CI always creates it.
pub fn peer_python(what: &str) -> Option<PathBuf> {
    let p = if let Some(p) = std::env::var_os("BACKSEAT_PEERS_PYTHON") {
        PathBuf::from(p)
    } else {
        let venv = std::env::var_os("BACKSEAT_PEERS_VENV")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("/var/tmp/backseat-peers-venv"));
        venv.join("bin/python")
    };
    if p.exists() {
        Some(p)
    } else {
        println!(
            "skipping {what}: no peer venv ({} not found; run tests/peers/setup.sh)",
            p.display()
        );
        None
    }
}

/// The `tests/peers` directory of this checkout (the Python peers' scripts).
pub fn peers_dir() -> PathBuf {
    manifest_dir().join("peers")
}
