//! Fuzz target for the mission readers an operator's files go through (spec §3, §4): the
//! nsplug preprocessor (with an in-memory include source so `#include` lines resolve to
//! the input itself or to nothing), the `.moos` reader, the `.bhv` reader, and building a
//! helm from what it parsed. Arbitrary text must give an error or a helm, never a panic.
#![no_main]

use std::collections::BTreeMap;

use backseat_helm::mission::nsplug::{expand, Macros, Options};
use backseat_helm::mission::{parse_bhv, parse_moos};
use backseat_helm::engine::{Helm, HelmConfig};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut includes = BTreeMap::new();
    includes.insert("plugs.moos".to_string(), text.to_string());
    let mut macros = Macros::new();
    macros.set("VNAME", "abe");
    macros.set_defined("SIM");
    let opts = Options::default();
    let expanded = expand(&text, "fuzz.moos", &macros, &opts, &includes);
    let _ = parse_moos(&text, "fuzz.moos");
    if let Ok(t) = &expanded {
        let _ = parse_moos(t, "fuzz.moos");
    }
    if let Ok(spec) = parse_bhv(&text, "fuzz.bhv") {
        if let Ok(mut helm) = Helm::new(HelmConfig::default(), spec) {
            let _ = helm.tick(0.0, &[]);
        }
    }
});
