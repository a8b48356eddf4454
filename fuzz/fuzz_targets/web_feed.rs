//! Fuzz target for the web map's decoders (issue 18; spec §9, §12.10.5): arbitrary text as
//! a message from the page (`ClientMsg::parse`), as every `VIEW_*` drawing and node report
//! applied to a scene (the helm's geometry parsers plus the marker and arrow formats), and
//! as a pMarineViewer `.info` file, and as a `.moos` file whose blocks give buttons and
//! actions. Nothing may panic, and the scene's frame must always
//! serialize to JSON that parses back (what the page receives).
#![no_main]

use std::path::Path;

use backseat::web::assets::parse_info;
use backseat::web::commands::{ClientMsg, CommandSet};
use backseat::web::scene::{Scene, Val, Watch};
use libfuzzer_sys::fuzz_target;

const VARS: [&str; 8] = [
    "VIEW_POLYGON",
    "VIEW_SEGLIST",
    "VIEW_POINT",
    "VIEW_CIRCLE",
    "VIEW_MARKER",
    "VIEW_ARROW",
    "NODE_REPORT_LOCAL",
    "NODE_REPORT",
];

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = ClientMsg::parse(text);
    let mut scene = Scene::new(None);
    let mut watch = Watch::default();
    watch.vars.insert("VIEW_POINT".into());
    for (i, var) in VARS.iter().enumerate() {
        scene.apply("v", var, Val::Str(text.to_string()), "fuzz", i as f64);
        // Each line too, as separate posts of the same variable.
        for line in text.lines().take(8) {
            scene.apply("w", var, Val::Str(line.to_string()), "fuzz", i as f64 + 0.5);
        }
    }
    scene.set_time(1e9);
    let json = serde_json::to_string(&scene.frame(0, &watch)).expect("a frame serializes");
    serde_json::from_str::<serde_json::Value>(&json).expect("a frame is JSON");
    let _ = parse_info(text, Path::new("fuzz.info"));
    // pMarineViewer blocks: buttons and actions from any block text.
    if let Ok(m) = backseat_helm::mission::parse_moos(text, "fuzz.moos") {
        for b in &m.blocks {
            let _ = CommandSet::from_block(b);
        }
    }
});
