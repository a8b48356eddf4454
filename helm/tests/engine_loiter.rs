//! Golden tests of BHV_Loiter and BHV_StationKeep (spec §8.2, §8.3) with the project's
//! own mission `tests/data/engine/loiter.bhv`: scripted mail plus a kinematic stepper
//! closing the loop; the posts are compared with `<name>.expected` (regenerate with
//! `BLESS=1`) and the key events are asserted directly. Also a property test: random
//! parameters and mail never panic either behaviour.

use backseat_helm::behaviors::{build_behavior, BhvCtx, RunState};
use backseat_helm::engine::{ContactLedger, Output};
use backseat_helm::ivp::Domain;
use backseat_helm::logic::InfoBuffer;
use proptest::prelude::*;

mod engine_common;

use engine_common::posts_of;

/// Per-iteration numeric reports left out of the golden files (size); the decisions
/// and every state change stay in.
const NOISY: &[&str] = &[
    "IVPHELM_ITER",
    "IVPHELM_IPF_CNT",
    "LOITER_DIST_TO_VERT",
    "LOITER_DIST_TO_POLY",
    "LOITER_ETA_TO_POLY",
];

/// Runs `loiter.bhv` as vehicle `bravo` (see `engine_common::run`).
fn run(script: &str, end: f64, golden: &str) -> Vec<(f64, Output)> {
    engine_common::run("bravo", "loiter.bhv", script, end, golden, NOISY)
}

fn speed_at(outs: &[(f64, Output)], t: f64) -> Option<f64> {
    outs.iter()
        .find(|(tt, _)| (*tt - t).abs() < 1e-9)
        .and_then(|(_, o)| o.decision.as_ref().and_then(|d| d.speed()))
}

#[test]
fn loiter_then_station_keep() {
    let outs = run("loiter.script", 260.0, "loiter");
    // Acquisition from outside, then stable on the polygon.
    let modes: Vec<String> = posts_of(&outs, "LOITER_MODE").map(|(_, v)| v).collect();
    assert_eq!(
        modes.first().map(String::as_str),
        Some("acquiring_external")
    );
    assert!(modes.iter().any(|m| m == "stable"), "{modes:?}");
    // Every vertex of the octagon is visited.
    let idx: Vec<String> = posts_of(&outs, "LOITER_INDEX").map(|(_, v)| v).collect();
    for k in 0..8 {
        assert!(idx.contains(&format!("{k}.00000")), "{idx:?}");
    }
    // Loiter speed 2 while loitering.
    let loiter_speeds: Vec<f64> = outs
        .iter()
        .filter(|(t, _)| *t > 5.0 && *t < 60.0)
        .filter_map(|(_, o)| o.decision.as_ref().and_then(|d| d.speed()))
        .collect();
    assert!(!loiter_speeds.is_empty());
    assert!(loiter_speeds.iter().all(|s| (*s - 2.0).abs() < 1e-9));
    // Slingshot completion: LOITER_COMPLETE and the endflag once, then the death.
    let done: Vec<(f64, String)> = posts_of(&outs, "LOITER_COMPLETE").collect();
    assert_eq!(done.len(), 1, "{done:?}");
    let t_done = done[0].0;
    let station: Vec<(f64, String)> = posts_of(&outs, "STATION")
        .filter(|(_, v)| v == "true")
        .collect();
    assert_eq!(station, [(t_done, "true".to_string())]);
    let life: Vec<String> = posts_of(&outs, "IVPHELM_LIFE_EVENT")
        .map(|(_, v)| v)
        .collect();
    assert!(
        life.iter()
            .any(|l| l.contains("bname=loiter, btype=BHV_Loiter, event=death")),
        "{life:?}"
    );
    // Station keeping: the first iteration hibernates (quirk 21) with speed 0 ...
    let modes: Vec<(f64, String)> = posts_of(&outs, "PSKEEP_MODE").collect();
    assert_eq!(
        modes.first().map(|(_, v)| v.as_str()),
        Some("HIBERNATING"),
        "{modes:?}"
    );
    let t_hold = modes[0].0;
    assert!(t_hold > t_done);
    assert_eq!(speed_at(&outs, t_hold), Some(0.0));
    // ... the station is not measured during the 4-s swing (DIST_TO_STATION stays -1),
    // then the vehicle stays within the inner radius at speed 0.
    let dists: Vec<(f64, String)> = posts_of(&outs, "DIST_TO_STATION").collect();
    assert_eq!(dists[0], (t_hold, "-1.00000".to_string()));
    assert!(
        dists.get(1).is_some_and(|(t, _)| *t >= t_hold + 4.0),
        "{dists:?}"
    );
    for (_, d) in &dists[1..] {
        let d: f64 = d.parse().unwrap();
        assert!((0.0..4.0).contains(&d), "{dists:?}");
    }
    let modes: Vec<String> = posts_of(&outs, "MODE").map(|(_, v)| v).collect();
    assert_eq!(modes, ["ACTIVE:LOITERING", "ACTIVE:HOLDING"], "{modes:?}");
}

#[test]
fn loiter_center_update_moves_polygon() {
    let outs = run("loiter_update.script", 120.0, "loiter_update");
    let ok: Vec<String> = posts_of(&outs, "IVPHELM_UPDATE_RESULT")
        .map(|(_, v)| v)
        .collect();
    assert!(
        ok.iter()
            .any(|v| v.contains("bhv=loiter") && v.contains("result=success")),
        "{ok:?}"
    );
    // After the update the polygon (and so the drawn polygon) is centred at (40, 60).
    let polys: Vec<(f64, String)> = posts_of(&outs, "VIEW_POLYGON")
        .filter(|(t, _)| *t > 60.0)
        .collect();
    let (_, p) = polys.last().expect("a polygon after the update");
    let pts = p
        .strip_prefix("pts={")
        .and_then(|r| r.split('}').next())
        .expect("pts");
    let xy: Vec<(f64, f64)> = pts
        .split(':')
        .map(|v| {
            let mut it = v.split(',').map(|n| n.parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect();
    let n = xy.len() as f64;
    let cx = xy.iter().map(|p| p.0).sum::<f64>() / n;
    let cy = xy.iter().map(|p| p.1).sum::<f64>() / n;
    assert_eq!(xy.len(), 8, "{p}");
    assert!((cx - 40.0).abs() < 0.5 && (cy - 60.0).abs() < 0.5, "{p}");
    // The vehicle, now outside, re-acquires (recovering from the stable state).
    let modes: Vec<String> = posts_of(&outs, "LOITER_MODE")
        .filter(|(t, _)| *t > 60.0)
        .map(|(_, v)| v)
        .collect();
    assert_eq!(
        modes.first().map(String::as_str),
        Some("recovering_external")
    );
}

fn dom() -> Domain {
    "course:0:359:360 speed:0:4:41".parse().unwrap()
}

const PARAMS: &[&str] = &[
    "polygon",
    "clockwise",
    "speed",
    "radius",
    "nm_radius",
    "acquire_dist",
    "patience",
    "center_assign",
    "xcenter_assign",
    "center_activate",
    "mod_poly_rad",
    "slingshot",
    "spiral_factor",
    "post_suffix",
    "visual_hints",
    "ipf_type",
    "station_pt",
    "inner_radius",
    "outer_radius",
    "outer_speed",
    "extra_speed",
    "swing_time",
    "hibernation_radius",
];

fn value_strategy() -> impl Strategy<Value = String> {
    prop_oneof![
        "[ -~]{0,30}",
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
        Just("format=radial, x=0, y=0, radius=20, pts=6".to_string()),
        Just("0,0:10,0:10,10:0,10".to_string()),
        Just("best".to_string()),
        Just("present_position".to_string()),
        Just("true".to_string()),
        Just("nan".to_string()),
        Just("1e308".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_params_and_mail_never_panic(
        kind in prop_oneof![Just("BHV_Loiter"), Just("BHV_StationKeep")],
        params in prop::collection::vec((0..PARAMS.len(), value_strategy()), 0..8),
        nav in prop::collection::vec(
            (prop::option::of(-1e4f64..1e4), prop::option::of(-1e4f64..1e4),
             prop::option::of(-720f64..720.0), prop::option::of(-5f64..5.0), any::<bool>()),
            1..12),
    ) {
        let d = dom();
        let mut lines: Vec<(&str, &str)> = vec![("name", "b")];
        for (i, v) in &params {
            lines.push((PARAMS[*i], v.as_str()));
        }
        // Invalid parameters are errors, never panics.
        let Ok((mut b, mut core)) = build_behavior(kind, &d, "abe", lines) else {
            return Ok(());
        };
        let c = ContactLedger::default();
        for (k, (x, y, h, v, idle)) in nav.into_iter().enumerate() {
            let t = k as f64;
            let mut info = InfoBuffer::new(t);
            for (var, val) in [("NAV_X", x), ("NAV_Y", y), ("NAV_HEADING", h), ("NAV_SPEED", v)] {
                if let Some(val) = val {
                    info.set_double(var, val, t);
                }
            }
            let ctx = BhvCtx { info: &info, helm_domain: &d, now: t, iteration: k as u64, contacts: &c };
            if idle {
                b.on_idle_state(&mut core, &ctx);
                b.on_run_to_idle(&mut core, &ctx);
            } else {
                b.on_idle_to_run(&mut core, &ctx);
                b.on_every_state(&mut core, &ctx, RunState::Running);
                let _ = b.on_run_state(&mut core, &ctx);
            }
            core.posts.clear();
        }
    }
}
