//! Fuzz target for the daemon's vehicle configuration (`vehicle.toml`, issue 10): arbitrary
//! text through the TOML reader, the schema, validation (in an empty directory, so mission
//! paths do not resolve) and the error locator that names the line and key. An operator's
//! broken file must give an error, never a panic.
#![no_main]

use backseat::config::{ConfigFile, RawConfig};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data).to_string();
    let Ok(raw) = RawConfig::from_toml(&text) else {
        return;
    };
    let file = ConfigFile {
        path: Some("/nonexistent-backseat-fuzz/vehicle.toml".into()),
        text,
        raw,
    };
    if let Err(e) = file.validate() {
        let _ = e.to_string();
    }
});
