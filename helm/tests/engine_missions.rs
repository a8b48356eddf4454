//! Acceptance 1 of the helm engine: every `.bhv` under the shared fixture missions parses
//! into behaviours the engine instantiates (skipped when the fixtures are absent), and an
//! unknown parameter of a known behaviour is a configuration error (MALCONFIG).

mod common;

use backseat_helm::behaviors::{BuildBhvError, KNOWN_TYPES};
use backseat_helm::engine::behavior_set::build_from_spec;
use backseat_helm::engine::replay::load_mission;
use backseat_helm::engine::{Error, Helm, HelmConfig, HelmState};
use backseat_helm::ivp::Domain;
use backseat_helm::mission::nsplug::{self, Macros, Options, UndefinedPolicy};
use backseat_helm::mission::{parse_bhv, parse_bhv_file, MissionSpec};

fn helm_domain() -> Domain {
    let mut d = Domain::new();
    d.add("speed", 0.0, 4.0, 41).unwrap();
    d.add("course", 0.0, 359.0, 360).unwrap();
    d.add("depth", 0.0, 100.0, 101).unwrap();
    d
}

/// Builds every behaviour of `m`; returns the types that are not registered.
fn instantiate_all(m: &MissionSpec) -> Vec<String> {
    let mut missing = Vec::new();
    for spec in &m.behaviors {
        match build_from_spec(spec, &helm_domain(), "abe") {
            Ok((_, core)) => assert!(
                KNOWN_TYPES.contains(&spec.kind.as_str()),
                "{} built",
                core.name
            ),
            Err(BuildBhvError::UnknownType(t)) => {
                assert!(!KNOWN_TYPES.contains(&t.as_str()));
                missing.push(t);
            }
            Err(e) => panic!("line {}: {e}", spec.line),
        }
    }
    missing
}

#[test]
fn s1_alpha_instantiates_and_starts() {
    let Some(moos) = common::fixture("missions/s1_alpha/alpha.moos") else {
        return;
    };
    let (cfg, mission) = load_mission(&moos).unwrap();
    assert!(instantiate_all(&mission).is_empty());
    let helm = Helm::new(cfg, mission).unwrap();
    assert_eq!(
        helm.behavior_names(),
        ["waypt_survey", "waypt_return", "const_speed"]
    );
}

#[test]
fn s3_charlie_known_types_instantiate() {
    let Some(bhv) = common::fixture("missions/s3_charlie/charlie.bhv") else {
        return;
    };
    let m = parse_bhv_file(&bhv).unwrap();
    let missing = instantiate_all(&m);
    println!("not registered (other helpers' behaviours): {missing:?}");
    assert!(missing.is_empty(), "{missing:?}");
}

#[test]
fn m2_berta_known_types_instantiate() {
    let Some(dir) = common::fixture("missions/m2_berta") else {
        return;
    };
    let macros = Macros::from_args(&[
        "VNAME=abe",
        "START_POS=x=0,y=0,heading=180",
        "LOITER_POS=x=0,y=-75",
        "STOCK_SPD=2",
        "MAX_SPD=2",
        "MOOS_PORT=9001",
        "PSHARE_PORT=9201",
        "XMODE=SIM",
        "WARP=1",
        "IP_ADDR=localhost",
        "SHORE_IP=localhost",
        "SHORE_PSHARE=9200",
        "COLOR=yellow",
        "MMOD=",
    ]);
    let opts = Options {
        undefined: UndefinedPolicy::Strict,
        path: vec![dir.clone()],
    };
    let text = nsplug::expand_file(&dir.join("meta_vehicle.bhv"), &macros, &opts).unwrap();
    let m = parse_bhv(&text, "targ_abe.bhv").unwrap();
    let missing = instantiate_all(&m);
    println!("not registered (other helpers' behaviours): {missing:?}");
    // Every type of m2_berta is registered now (BHV_AvdColregsV22 included).
    assert!(missing.is_empty(), "{missing:?}");
}

fn cfg() -> HelmConfig {
    HelmConfig::from_params(
        "alpha",
        &[
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), "speed:0:4:41".into()),
        ],
    )
}

#[test]
fn unknown_parameter_is_malconfig() {
    let text = "Behavior = BHV_Waypoint\n{\n name = w\n points = 0,0\n speeed = 2\n}\n";
    let m = parse_bhv(text, "t.bhv").unwrap();
    let e = Helm::new(cfg(), m.clone()).unwrap_err();
    let h = Helm::new_or_malconfig(cfg(), m);
    assert_eq!(h.malconfig_reasons(), [e.to_string()]);
    assert!(matches!(e, Error::Behavior { line: 1, .. }), "{e}");
    assert!(e.to_string().contains("speeed"), "{e}");
    let mut h = Helm::malconfigured(cfg(), vec![e.to_string()]);
    let out = h.tick(0.0, &[]);
    assert_eq!(out.state, HelmState::Malconfig);
    assert_eq!(out.posts.len(), 1);
    assert_eq!(out.posts[0].var, "IVPHELM_STATE");
}

#[test]
fn unknown_helm_parameter_is_malconfig() {
    let c = HelmConfig::from_params("a", &[("bogus".into(), "1".into())]);
    assert_eq!(c.warnings.len(), 1);
    assert!(matches!(
        Helm::new(c, MissionSpec::default()),
        Err(Error::Config(_))
    ));
}
