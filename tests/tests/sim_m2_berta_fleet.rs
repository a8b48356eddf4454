//! m2_berta as MOOS runs it (spec §13.1 item 3, §12.9–§12.10): both vehicles and the
//! shoreside from the mission's meta files through `missions/m2_berta.launch.toml`, one
//! `backseat sim` run. The vehicles learn of each other only through the shoreside's
//! pShare, uFldShoreBroker and uFldNodeComms, and are deployed only by the shoreside's
//! `DEPLOY_ALL`, which reaches them once the broker handshake completed.
//!
//! Checked over 1200 s (at least 6 crossings): the contact alert fires once per approach
//! (range entering the 85 m alert range), each alert spawns `avdcol_<other>`, which dies
//! once the range opens past 93.5 m; the vehicles never come closer than 10 m; the
//! loiter regions alternate on the shoreside's uTimerScript swaps; no BHV_ERROR, no
//! MALCONFIG. The same again with 5 % datagram loss and 0.2 s delay on the radio.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use backseat::sim::{self, launch::Launch, SimOptions};

fn shared_dir() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let d = std::env::var_os("BACKSEAT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared"));
    if d.join("fixtures/missions/m2_berta/meta_vehicle.moos")
        .exists()
    {
        Some(d)
    } else {
        eprintln!(
            "m2_berta fleet test skipped: no shared fixtures at {}",
            d.display()
        );
        None
    }
}

/// One vehicle's log: variable → [(t, value)].
type Log = BTreeMap<String, Vec<(f64, String)>>;

fn read_alog(p: &Path) -> Log {
    let text = std::fs::read_to_string(p).expect("alog");
    let mut log = Log::new();
    for line in text.lines().filter(|l| !l.starts_with('%')) {
        let mut it = line.split_whitespace();
        let (Some(t), Some(var)) = (it.next(), it.next()) else {
            continue;
        };
        let rest = line
            .split_whitespace()
            .skip(3)
            .collect::<Vec<_>>()
            .join(" ");
        if let Ok(t) = t.parse::<f64>() {
            log.entry(var.to_string()).or_default().push((t, rest));
        }
    }
    log
}

/// Positions at every NAV_Y (NAV_X is posted just before it).
fn track(log: &Log) -> Vec<(f64, f64, f64)> {
    let xs = &log["NAV_X"];
    let ys = &log["NAV_Y"];
    xs.iter()
        .zip(ys)
        .map(|(x, y)| (y.0, x.1.parse().unwrap(), y.1.parse().unwrap()))
        .collect()
}

fn range_at(a: &[(f64, f64, f64)], b: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    let mut j = 0;
    a.iter()
        .filter_map(|&(t, x, y)| {
            while j + 1 < b.len() && b[j + 1].0 <= t {
                j += 1;
            }
            let q = b.get(j)?;
            (q.0 <= t + 0.5).then(|| (t, ((x - q.1).powi(2) + (y - q.2).powi(2)).sqrt()))
        })
        .collect()
}

struct Outcome {
    closest: f64,
    crossings: usize,
}

/// Check the §13.1 criteria on one vehicle's log against the other's.
fn check_vehicle(me: &str, other: &str, mine: &Log, theirs: &Log, strict: bool) -> Outcome {
    let ranges = range_at(&track(mine), &track(theirs));
    assert!(!ranges.is_empty(), "{me}: no positions");
    let closest = ranges.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
    assert!(closest > 10.0, "{me}: {other} came within {closest:.1} m");
    // Approaches: range enters 85 m; it ends once the range opens past 85 m again.
    let mut approaches: Vec<(f64, f64, f64)> = Vec::new(); // (start, end, min)
    let mut inside: Option<(f64, f64)> = None;
    for &(t, r) in &ranges {
        match (&mut inside, r <= 85.0) {
            (None, true) => inside = Some((t, r)),
            (Some((_, m)), true) => *m = m.min(r),
            (Some((s, m)), false) => {
                approaches.push((*s, t, *m));
                inside = None;
            }
            (None, false) => {}
        }
    }
    if let Some((s, m)) = inside {
        approaches.push((s, f64::INFINITY, m));
    }
    // Alerts: the contact manager posts CONTACT_INFO (twice) per alert.
    let mut alerts: Vec<f64> = Vec::new();
    for (t, v) in mine.get("CONTACT_INFO").map(Vec::as_slice).unwrap_or(&[]) {
        assert!(v.contains(&format!("contact={other}")), "{me}: {v}");
        if alerts.last().is_none_or(|l| t - l > 0.01) {
            alerts.push(*t);
        }
    }
    for a in &alerts {
        let n = approaches
            .iter()
            .filter(|(s, e, _)| *a >= s - 1.0 && *a <= *e)
            .count();
        assert_eq!(
            n, 1,
            "{me}: alert at {a:.1} s outside an approach: {approaches:?}"
        );
    }
    for (s, e, m) in &approaches {
        let n = alerts
            .iter()
            .filter(|a| **a >= s - 1.0 && **a <= *e)
            .count();
        assert!(n <= 1, "{me}: {n} alerts in the approach {s:.1}..{e:.1}");
        if *m < 75.0 {
            assert_eq!(
                n, 1,
                "{me}: no alert in the approach {s:.1}..{e:.1} (min {m:.1} m)"
            );
        }
    }
    // Life events of avdcol_<other>: spawn after an alert, death at > 93.5 m.
    let bname = format!("bname=avdcol_{other}");
    let events: Vec<(f64, &str)> = mine["IVPHELM_LIFE_EVENT"]
        .iter()
        .filter(|(_, v)| v.contains(&bname))
        .map(|(t, v)| {
            let kind = if v.contains("event=spawn") {
                "spawn"
            } else if v.contains("event=death") {
                assert!(v.contains("post_mortem=rng1p1c"), "{me}: {v}");
                let rng: f64 = v
                    .split("#rng=")
                    .nth(1)
                    .and_then(|r| r.split('#').next())
                    .and_then(|r| r.parse().ok())
                    .expect("post-mortem range");
                assert!(rng >= 93.5, "{me}: died at {rng} m: {v}");
                "death"
            } else {
                panic!("{me}: {v}")
            };
            (*t, kind)
        })
        .collect();
    assert!(!events.is_empty(), "{me}: avdcol_{other} never spawned");
    for (i, (t, kind)) in events.iter().enumerate() {
        let expect = if i % 2 == 0 { "spawn" } else { "death" };
        assert_eq!(
            *kind, expect,
            "{me}: life events out of order at {t:.1} s: {events:?}"
        );
        if *kind == "spawn" {
            assert!(
                alerts.iter().any(|a| *a <= *t && t - a < 1.0),
                "{me}: spawn at {t:.1} s without an alert"
            );
        }
    }
    // The behaviour is named in IVPHELM_BHV_ACTIVE while it lives.
    assert!(
        mine["IVPHELM_BHV_ACTIVE"]
            .iter()
            .any(|(_, v)| v.contains(&format!("avdcol_{other}"))),
        "{me}: avdcol_{other} never active"
    );
    // No errors, no malconfig.
    assert!(
        !mine.contains_key("BHV_ERROR"),
        "{me}: {:?}",
        mine.get("BHV_ERROR")
    );
    for (_, v) in &mine["IVPHELM_STATE"] {
        assert!(!v.contains("MALCONFIG"), "{me}: IVPHELM_STATE={v}");
    }
    // Loiter regions alternate: each centre assigned is on the other side of the
    // previous, and the vehicle gets within 30 m of it before the next.
    let mut ups: Vec<(f64, f64, f64)> = mine
        .get("UP_LOITER")
        .map(Vec::as_slice)
        .unwrap_or(&[])
        .iter()
        .filter_map(|(t, v)| {
            let c = v.strip_prefix("center_assign=")?;
            let (x, y) = c.split_once(',')?;
            Some((*t, x.parse().ok()?, y.parse().ok()?))
        })
        .collect();
    // A duplicated datagram posts the same assignment twice.
    ups.dedup_by(|b, a| a.1 == b.1 && a.2 == b.2);
    assert!(ups.len() >= 3, "{me}: {} loiter swaps", ups.len());
    // A crossing: a swap followed by an alerted approach within 150 s.
    let crossings = ups
        .iter()
        .filter(|u| {
            alerts.iter().any(|a| *a > u.0 && *a < u.0 + 150.0)
                && approaches
                    .iter()
                    .any(|(s, _, m)| *s > u.0 && *s < u.0 + 150.0 && *m < 75.0)
        })
        .count();
    if !strict {
        // Over a lossy radio a swap may be lost (pShare does not retransmit).
        return Outcome { closest, crossings };
    }
    let tr = track(mine);
    for (k, w) in ups.windows(2).enumerate() {
        assert!(
            (w[0].1 < 60.0) != (w[1].1 < 60.0),
            "{me}: swap {k} does not alternate"
        );
        let reached = tr.iter().any(|&(t, x, y)| {
            t > w[0].0 && t < w[1].0 && ((x - w[0].1).powi(2) + (y - w[0].2).powi(2)).sqrt() < 30.0
        });
        assert!(
            reached,
            "{me}: never reached the loiter at ({:.0},{:.0})",
            w[0].1, w[0].2
        );
    }
    Outcome { closest, crossings }
}

fn run(tag: &str, strict: bool, tweak: impl FnOnce(&mut SimOptions)) {
    let Some(shared) = shared_dir() else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let launch = Launch::load(
        &root.join("missions/m2_berta.launch.toml"),
        Some(&shared.join("fixtures/missions/m2_berta")),
    )
    .expect("launch file");
    let mut o = SimOptions::from_launch(&launch, backseat::cli::sim_helm());
    // Swaps every 180 s from 180 s: the 6th crossing ends by about 1150 s.
    o.duration = Duration::from_secs(1200);
    let out = std::env::temp_dir().join(format!("backseat-m2-berta-{tag}-{}", std::process::id()));
    o.out_dir = Some(out.clone());
    tweak(&mut o);
    let run = sim::run(&o, |_| {}).expect("m2_berta runs");
    let s = &run.summary;
    let names: Vec<&str> = s.vehicles.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["abe", "ben", "shoreside"]);
    // Deployed by the shoreside through the brokers, not by a poke on the vehicles.
    for v in &s.vehicles[..2] {
        assert!(
            v.helm_states.iter().any(|(_, st)| st == "DRIVE"),
            "{}: never deployed: {:?}",
            v.name,
            v.helm_states
        );
    }
    let abe = read_alog(&out.join("meta_vehicle_abe.alog"));
    let ben = read_alog(&out.join("meta_vehicle_ben.alog"));
    let shore = read_alog(&out.join("meta_vehicle_shoreside.alog"));
    assert!(shore["UFSB_NODE_COUNT"]
        .iter()
        .any(|(_, v)| v.starts_with('2')));
    assert!(abe["NODE_BROKER_ACK"].len() > 10);
    let a = check_vehicle("abe", "ben", &abe, &ben, strict);
    let b = check_vehicle("ben", "abe", &ben, &abe, strict);
    eprintln!(
        "m2_berta {tag}: closest {:.1} m, crossings {} (abe) {} (ben)",
        a.closest.min(b.closest),
        a.crossings,
        b.crossings
    );
    // Over the lossy radio a lost swap leaves a vehicle where it is (no crossing then).
    let need = if strict { 6 } else { 2 };
    assert!(
        a.crossings >= need && b.crossings >= need,
        "{} {}",
        a.crossings,
        b.crossings
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn m2_berta_from_the_launch_file_meets_the_acceptance_criteria() {
    run("clean", true, |_| {});
}

#[test]
fn m2_berta_over_a_lossy_late_radio() {
    run("lossy", false, |o| {
        o.comms.loss = 0.05;
        o.comms.duplicate = 0.02;
        o.comms.delay = Duration::from_millis(200);
        o.comms.jitter = Duration::from_millis(300);
        o.seed = 3;
    });
}
