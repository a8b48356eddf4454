//! Prints a timing table for the mission layer: `.bhv` parsing, nsplug expansion,
//! condition parsing/evaluation and mode evaluation, over the project's own test missions
//! (`helm/tests/data/`). Run with
//! `cargo run --release -p backseat-helm --example mission_timing`.
//!
//! A figure, not a test: nothing here asserts on time.

use backseat_helm::logic::{Condition, InfoBuffer};
use backseat_helm::mission::nsplug::{self, Macros, Options};
use backseat_helm::mission::parse_bhv;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

fn time<F: FnMut()>(name: &str, iters: u32, mut f: F) {
    for _ in 0..iters / 10 {
        f();
    }
    let t0 = Instant::now();
    for _ in 0..iters {
        f();
    }
    let per = t0.elapsed().as_secs_f64() / f64::from(iters);
    println!("{name:<44} {:>10.2} us", per * 1e6);
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let harbor = std::fs::read_to_string(data.join("harbor.bhv"))?;
    let meta = std::fs::read_to_string(data.join("meta_harbor.bhv"))?;
    let mut files = BTreeMap::new();
    files.insert(
        "harbor_plugs.txt".to_string(),
        std::fs::read_to_string(data.join("harbor_plugs.txt"))?,
    );
    let macros = Macros::from_args(&["VNAME=ida", "XMODE=SIM", "POINTS=1,1:2,2"]);
    let opts = Options::default();
    let spec = parse_bhv(&harbor, "harbor.bhv")?;
    let mut buf = InfoBuffer::new(0.0);
    buf.set_str("DEPLOY", "true", 0.0);
    buf.set_str("RETURN", "false", 0.0);
    buf.set_double("PATROL_LEG", 1.0, 0.0);
    let cond_text = "((MODE == PATROLLING) and (RETURN != true)) or (!(DEPLOY = false))";
    let cond = Condition::parse(cond_text)?;

    println!("{:<44} {:>13}", "operation", "time per op");
    time("parse harbor.bhv (4 behaviors, 3 modes)", 20_000, || {
        black_box(parse_bhv(black_box(&harbor), "h").ok());
    });
    time("nsplug meta_harbor.bhv (tagged include)", 20_000, || {
        black_box(nsplug::expand(black_box(&meta), "m", &macros, &opts, &files).ok());
    });
    time("parse a 3-relation condition", 200_000, || {
        black_box(Condition::parse(black_box(cond_text)).ok());
    });
    time("eval that condition on an InfoBuffer", 1_000_000, || {
        black_box(cond.eval(black_box(&buf)));
    });
    time("evaluate harbor's ModeSet once", 1_000_000, || {
        black_box(spec.modes.evaluate(black_box(&buf)));
    });
    Ok(())
}
