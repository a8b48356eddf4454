//! The harness shared by the engine's golden tests: the project's own missions and
//! scripts in `tests/data/engine/`, a point-mass vehicle closing the loop, and the
//! comparison of the posts with `<name>.expected` (regenerate with `BLESS=1`).
#![allow(dead_code)]

use std::path::PathBuf;

use backseat_helm::engine::posts::value_text;
use backseat_helm::engine::replay::{parse_script, run_script, ScriptEvent};
use backseat_helm::engine::{Helm, HelmConfig, Mail, Output};
use backseat_helm::logic::Value;
use backseat_helm::mission::parse_bhv_file;

/// A file of `tests/data/engine/`. The package directory is read when the test runs
/// (cargo sets `CARGO_MANIFEST_DIR`), so a binary from a build cache made in another
/// checkout reads this checkout's files; the compile-time value is the fallback.
pub fn data(name: &str) -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
        .join("tests/data/engine")
        .join(name)
}

/// A point-mass vehicle: turns toward DESIRED_HEADING at ≤ 30°/s, takes DESIRED_SPEED.
pub struct Stepper {
    x: f64,
    y: f64,
    hdg: f64,
    spd: f64,
}

impl Stepper {
    /// At rest at the origin, heading north.
    pub fn new() -> Self {
        Stepper {
            x: 0.0,
            y: 0.0,
            hdg: 0.0,
            spd: 0.0,
        }
    }

    /// Takes one helm output (a 0.25 s step) and returns the nav mail that follows.
    pub fn step(&mut self, t: f64, out: &Output) -> Vec<Mail> {
        for p in &out.posts {
            match (p.var.as_str(), &p.value) {
                ("DESIRED_HEADING", Value::Double(h)) => {
                    let d = (h - self.hdg + 540.0).rem_euclid(360.0) - 180.0;
                    let lim = 30.0 * 0.25;
                    self.hdg = (self.hdg + d.clamp(-lim, lim)).rem_euclid(360.0);
                }
                ("DESIRED_SPEED", Value::Double(s)) => self.spd = *s,
                _ => {}
            }
        }
        let r = self.hdg.to_radians();
        self.x += self.spd * 0.25 * r.sin();
        self.y += self.spd * 0.25 * r.cos();
        let t1 = t + 0.1;
        vec![
            Mail::new("NAV_X", self.x, t1),
            Mail::new("NAV_Y", self.y, t1),
            Mail::new("NAV_HEADING", self.hdg, t1),
            Mail::new("NAV_SPEED", self.spd, t1),
            Mail::new("NAV_DEPTH", 0.0, t1),
        ]
    }
}

/// A helm for vehicle `ownship` on course:0:359:360 × speed:0:4:41.
pub fn config(ownship: &str) -> HelmConfig {
    HelmConfig::from_params(
        ownship,
        &[
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), "speed:0:4:41".into()),
        ],
    )
}

/// Runs mission `bhv` for `ownship` with `script` for `end` seconds; returns the
/// outputs and checks them against `<golden>.expected`, leaving out VIEW_* posts, the
/// summaries, the serialised functions (BHV_IPF), the CPU and piece counts, repeated
/// IVPHELM_STATE values and the variables in `skip`.
pub fn run(
    ownship: &str,
    bhv: &str,
    script: &str,
    end: f64,
    golden: &str,
    skip: &[&str],
) -> Vec<(f64, Output)> {
    let mission = parse_bhv_file(&data(bhv)).unwrap();
    let mut helm = Helm::new(config(ownship), mission).unwrap();
    let text = std::fs::read_to_string(data(script)).unwrap();
    let events = parse_script(&text).unwrap();
    let mut st = Stepper::new();
    let mut first = st.step(0.0, &Output::default());
    for m in &mut first {
        m.time = 0.0;
    }
    let mut all = events.clone();
    all.splice(
        0..0,
        first.into_iter().map(|mail| ScriptEvent { t: -1.0, mail }),
    );
    let outs = run_script(&mut helm, &all, 0.0, 0.25, end, &mut |t, o| st.step(t, o));
    let mut text = String::new();
    let mut last_state = String::new();
    for (t, o) in &outs {
        for p in &o.posts {
            if p.var.starts_with("VIEW_")
                || p.var == "IVPHELM_SUMMARY"
                || p.var == "IVPHELM_LEDGER_SUMMARY"
                || p.var == "BHV_IPF"
                || p.var.ends_with("_CPU")
                || p.var.starts_with("IVPHELM_TOTAL_PCS_")
                || skip.contains(&p.var.as_str())
            {
                continue;
            }
            let v = value_text(&p.value);
            if p.var == "IVPHELM_STATE" {
                if v == last_state {
                    continue;
                }
                last_state = v.clone();
            }
            text.push_str(&format!("{t:.2} {}={v}\n", p.var));
        }
    }
    let path = data(&format!("{golden}.expected"));
    if std::env::var_os("BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("{} missing: run with BLESS=1", path.display()));
    if expected != text {
        let diff: Vec<String> = expected
            .lines()
            .zip(text.lines())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .take(10)
            .map(|(i, (a, b))| format!("line {}: expected `{a}`, got `{b}`", i + 1))
            .collect();
        panic!(
            "{golden}: output differs from golden ({} vs {} lines):\n{}",
            expected.lines().count(),
            text.lines().count(),
            diff.join("\n")
        );
    }
    outs
}

/// Every post of `var` as (time, value text).
pub fn posts_of<'a>(
    outs: &'a [(f64, Output)],
    var: &'a str,
) -> impl Iterator<Item = (f64, String)> + 'a {
    outs.iter().flat_map(move |(t, o)| {
        o.posts
            .iter()
            .filter(move |p| p.var == var)
            .map(move |p| (*t, value_text(&p.value)))
    })
}
