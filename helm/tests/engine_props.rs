//! Property tests: random mail sequences (any variable, any value, any time, including
//! NaN and infinities) never panic the helm, and decisions stay inside the domain.

use backseat_helm::engine::{Helm, HelmConfig, Mail};
use backseat_helm::logic::Value;
use backseat_helm::mission::{parse_bhv, parse_bhv_file, MissionSpec};
use proptest::prelude::*;

mod engine_common;

fn mission() -> MissionSpec {
    let dir = engine_common::data("");
    let mut m = parse_bhv_file(&dir.join("survey.bhv")).unwrap();
    m.extend(parse_bhv_file(&dir.join("spawn.bhv")).unwrap());
    m.extend(parse_bhv_file(&dir.join("modes.bhv")).unwrap());
    let extra =
        "Behavior = BHV_ConstantDepth\n{\n name = dep\n depth = 5\n condition = DIVE = true\n \
                 duration = 3\n perpetual = true\n duration_reset = DIVE_RESET = go\n \
                 duration_status = DIVE_LEFT\n nostarve = NAV_DEPTH,2\n}\n";
    m.extend(parse_bhv(extra, "extra.bhv").unwrap());
    m
}

fn config() -> HelmConfig {
    HelmConfig::from_params(
        "alpha",
        &[
            ("domain".into(), "depth:0:100:101:optional".into()),
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), "speed:0:4:41".into()),
        ],
    )
}

const VARS: &[&str] = &[
    "NAV_X",
    "NAV_Y",
    "NAV_HEADING",
    "NAV_SPEED",
    "NAV_DEPTH",
    "DEPLOY",
    "RETURN",
    "DIVE",
    "DIVE_RESET",
    "MOOS_MANUAL_OVERRIDE",
    "SURVEY_UPDATE",
    "CONTACT_INFO",
    "IVPHELM_STATE",
    "MODE",
    "BHV_ERROR",
    "OTHER",
];

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<f64>().prop_map(Value::Double),
        (-200.0..200.0f64).prop_map(Value::Double),
        prop_oneof![
            Just("true".to_string()),
            Just("false".to_string()),
            Just("go".to_string()),
            Just("name=x # heading=10".to_string()),
            Just("speed=nan".to_string()),
            Just("points=0,0:5,5 # speed=3".to_string()),
            Just("name=gilda".to_string()),
            Just("toggle # order=toggle".to_string()),
            "[ -~]{0,30}",
        ]
        .prop_map(Value::Str),
    ]
}

fn mail() -> impl Strategy<Value = (usize, Value, f64)> {
    (
        0..VARS.len(),
        value(),
        prop_oneof![any::<f64>(), 0.0..100.0f64],
    )
}

proptest! {
    // 48 cases by default; PROPTEST_CASES overrides (e.g. for a long soak).
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_mail_never_panics(
        steps in prop::collection::vec((prop::collection::vec(mail(), 0..6), 0.0..2.0f64), 1..60),
        weird_time in any::<f64>(),
    ) {
        let mut helm = Helm::new(config(), mission()).unwrap();
        // Start deciding at once so the random mail reaches the behaviours.
        let start: Vec<Mail> = [
            ("NAV_X", Value::Double(0.0)),
            ("NAV_Y", Value::Double(0.0)),
            ("NAV_HEADING", Value::Double(0.0)),
            ("NAV_SPEED", Value::Double(0.0)),
            ("NAV_DEPTH", Value::Double(0.0)),
            ("MOOS_MANUAL_OVERRIDE", Value::Str("false".into())),
            ("DEPLOY", Value::Str("true".into())),
        ]
        .into_iter()
        .map(|(v, x)| Mail::new(v, x, 0.0))
        .collect();
        helm.tick(-2.0, &start);
        let mut now = 0.0;
        for (i, (batch, dt)) in steps.iter().enumerate() {
            now += dt;
            let t = if i == 7 { weird_time } else { now };
            let mail: Vec<Mail> = batch
                .iter()
                .map(|(v, val, time)| Mail::new(VARS[*v], val.clone(), *time))
                .collect();
            let out = helm.tick(t, &mail);
            if let Some(d) = &out.decision {
                for (name, v) in &d.values {
                    let dim = helm.domain().get(name).unwrap();
                    prop_assert!(*v >= dim.low() && *v <= dim.high(), "{name}={v}");
                }
            }
        }
    }
}
