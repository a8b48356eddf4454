//! End-to-end tests of the backseat daemon live in `tests/tests/`; this
//! library holds the helpers they share (locating `../shared/fixtures`).
#![warn(missing_docs)]
#![deny(unsafe_code)]

use std::path::{Path, PathBuf};

/// The shared reference directory: `$BACKSEAT_SHARED` if set, else `../shared` next to
/// the workspace. `None` (after printing a skip message naming `what`) if absent.
pub fn shared_dir(what: &str) -> Option<PathBuf> {
    let p = match std::env::var_os("BACKSEAT_SHARED") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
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
