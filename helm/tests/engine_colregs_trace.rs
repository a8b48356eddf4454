//! Replays the reference pHelmIvP traces of m2_berta (vehicles abe and ben: loiter,
//! BHV_AvdColregsV22 spawned five times per vehicle by the contact manager's
//! CONTACT_INFO) through our helm with the trace replay harness (issue 16
//! acceptance; `backseat replay TRACE --mission targ_<v>.moos` does the same).
//!
//! The mission's meta files are expanded with nsplug and the fixtures README's
//! macros into a scratch directory (the `targ_<v>.moos` / `targ_<v>.bhv` the
//! mission's launch script would write). Skips when `shared/fixtures` is absent.

use std::path::{Path, PathBuf};

use backseat_helm::engine::replay::{replay_trace, ReplayReport};
use backseat_helm::mission::nsplug::{self, Macros, Options, UndefinedPolicy};

mod common;

/// The fixtures README's macros for vehicle `v`.
fn macros(v: &str) -> Macros {
    let (start, loiter, mport, pport, color) = match v {
        "abe" => ("x=0,y=0,heading=180", "x=0,y=-75", "9001", "9201", "yellow"),
        _ => (
            "x=180,y=0,heading=180",
            "x=125,y=-50",
            "9002",
            "9202",
            "red",
        ),
    };
    Macros::from_args(&[
        format!("VNAME={v}"),
        format!("START_POS={start}"),
        format!("LOITER_POS={loiter}"),
        "STOCK_SPD=2".into(),
        "MAX_SPD=2".into(),
        format!("MOOS_PORT={mport}"),
        format!("PSHARE_PORT={pport}"),
        "XMODE=SIM".into(),
        "WARP=10".into(),
        "IP_ADDR=localhost".into(),
        "SHORE_IP=localhost".into(),
        "SHORE_PSHARE=9200".into(),
        format!("COLOR={color}"),
        "MMOD=".into(),
    ])
}

/// Writes `targ_<v>.moos` and `targ_<v>.bhv` into a fresh scratch directory and
/// returns the `.moos` path.
fn expand_mission(dir: &Path, v: &str) -> PathBuf {
    let out = std::env::temp_dir().join(format!("backseat-colregs-{}-{v}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let opts = Options {
        undefined: UndefinedPolicy::Strict,
        path: vec![dir.to_path_buf()],
    };
    let m = macros(v);
    for (meta, targ) in [("meta_vehicle.moos", "moos"), ("meta_vehicle.bhv", "bhv")] {
        let text = nsplug::expand_file(&dir.join(meta), &m, &opts).unwrap();
        std::fs::write(out.join(format!("targ_{v}.{targ}")), text).unwrap();
    }
    out.join(format!("targ_{v}.moos"))
}

fn replay(v: &str) -> Option<ReplayReport> {
    let trace = common::fixture(&format!("traces/m2_berta_{v}.trace"))?;
    let dir = common::fixture("missions/m2_berta")?;
    let moos = expand_mission(&dir, v);
    let r = replay_trace(&trace, &moos).expect("replay");
    let _ = std::fs::remove_dir_all(moos.parent().unwrap());
    println!("m2_berta_{v}:\n{r}");
    Some(r)
}

/// Figures reached (this commit): DESIRED_HEADING within 1° 3538/3566 (99.21 %, abe)
/// and 3545/3567 (99.38 %, ben); DESIRED_SPEED 100 %; all 13 life events of each
/// trace (3 at startup, 5 avdcol spawns and 5 deaths) at the same iteration with the
/// same post-mortem; IVPHELM_LEDGER_SUMMARY 100 %; the runxflag STATUS (mode, submode,
/// mode id, weight) 98.1 % / 96.2 %. The heading misses are calls where the COLREGS
/// function decides between near-equal candidates: the reference's RefineryCPA
/// plateau boxes (not built, helm/QUIRKS.md) change its piece layout and so the
/// fitted values near the plateau edges. `INFO` (the spawnxflag) differs only in its
/// `utc=` field, which the reference fills with the absolute MOOS time.
fn check(r: &ReplayReport) {
    assert!(r.deciding > 3500, "{r}");
    assert!(r.heading_rate() >= 0.99, "{r}");
    assert!(r.speed_rate() >= 0.99, "{r}");
    let rate = |v: &str| r.events.iter().find(|e| e.var == v).map(|e| e.rate());
    assert_eq!(rate("IVPHELM_LEDGER_SUMMARY"), Some(1.0), "{r}");
    assert!(rate("STATUS").unwrap() >= 0.95, "{r}");
    assert_eq!(rate("BHV_ERROR"), Some(1.0), "{r}");
    assert_eq!(rate("IVPHELM_BHV_ACTIVE"), Some(1.0), "{r}");
    let life = r
        .events
        .iter()
        .find(|e| e.var == "IVPHELM_LIFE_EVENT")
        .expect("life events compared");
    assert!(life.reference >= 13, "{r}");
    assert_eq!(life.matched, life.reference, "{r}");
    assert_eq!(life.ours, life.reference, "{r}");
}

#[test]
fn m2_berta_abe_trace_matches_reference() {
    if let Some(r) = replay("abe") {
        check(&r);
    }
}

#[test]
fn m2_berta_ben_trace_matches_reference() {
    if let Some(r) = replay("ben") {
        check(&r);
    }
}
