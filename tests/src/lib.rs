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
