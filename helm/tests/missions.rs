//! Mission-file integration tests (spec §5, §6): the real MOOS-IvP example missions in
//! `shared/fixtures/missions/` must parse unchanged (skipped with a message when the
//! fixtures are absent), and the project's own missions in `tests/data/` cover the same
//! grammar, including error cases with exact `file:line:col` messages.

use backseat_helm::logic::{ModeSet, Value, VarLookup};
use backseat_helm::mission::nsplug::{self, Macros, Options, UndefinedPolicy};
use backseat_helm::mission::{
    parse_bhv, parse_bhv_file, parse_moos, parse_moos_file, summarize, MissionSpec, Templating,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod common;

fn shared_missions() -> Option<PathBuf> {
    let base = match std::env::var_os("BACKSEAT_SHARED") {
        Some(p) => PathBuf::from(p),
        None => common::package_dir().join("../../shared"),
    };
    let dir = base.join("fixtures/missions");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipping: {} not found", dir.display());
        None
    }
}

fn data() -> PathBuf {
    common::package_dir().join("tests/data")
}

fn names_and_kinds(m: &MissionSpec) -> Vec<(String, String)> {
    m.behaviors
        .iter()
        .map(|b| (b.name().unwrap_or("").to_string(), b.kind.clone()))
        .collect()
}

fn pairs(x: &[(&str, &str)]) -> Vec<(String, String)> {
    x.iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}

/// (var, prefix, value, else) of each mode entry.
fn modes(m: &MissionSpec) -> Vec<(String, String, String, String)> {
    m.modes
        .entries
        .iter()
        .map(|e| {
            (
                e.var.clone(),
                e.prefix.clone(),
                e.value.clone(),
                e.else_value.clone(),
            )
        })
        .collect()
}

fn mode4(x: &[(&str, &str, &str, &str)]) -> Vec<(String, String, String, String)> {
    x.iter()
        .map(|(a, b, c, d)| (a.to_string(), b.to_string(), c.to_string(), d.to_string()))
        .collect()
}

fn strs(pairs: &[(&str, &str)]) -> HashMap<String, Value> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), Value::Str(v.to_string())))
        .collect()
}

fn mode_after(set: &ModeSet, vars: &mut HashMap<String, Value>) -> String {
    let out = set.evaluate(&*vars);
    for (k, v) in &out {
        vars.insert(k.clone(), Value::Str(v.clone()));
    }
    vars.lookup("MODE")
        .map(|v| v.to_string())
        .unwrap_or_default()
}

fn abe_macros() -> Macros {
    Macros::from_args(&[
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
    ])
}

fn strict_in(dir: &Path) -> Options {
    Options {
        undefined: UndefinedPolicy::Strict,
        path: vec![dir.to_path_buf()],
    }
}

// ---------------------------------------------------------------- shared fixtures

/// `backseat check` instantiates every behaviour, as the helm does at start: the
/// reference missions pass it, and a misspelt parameter in one of them is reported at
/// its own line and column.
#[test]
fn fixture_missions_pass_check() {
    let Some(dir) = shared_missions() else { return };
    for m in [
        "s1_alpha/alpha.moos",
        "s3_charlie/charlie.moos",
        "s4_delta/delta.moos",
        "s5_echo/echo.moos",
    ] {
        let r = backseat_helm::mission::check_file(&dir.join(m));
        let r = r.unwrap_or_else(|e| panic!("{m}: {e}"));
        assert!(!r.missions.is_empty(), "{m}");
    }
    let text = std::fs::read_to_string(dir.join("s1_alpha/alpha.bhv")).unwrap();
    let (line, l) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.trim_start().starts_with("capture_radius"))
        .expect("s1_alpha sets capture_radius");
    let col = l.len() - l.trim_start().len() + 1;
    let bad = text.replacen("capture_radius", "capture_radiuz", 1);
    let cfg = backseat_helm::engine::HelmConfig::from_params(
        "alpha",
        &[
            ("domain".into(), "course:0:359:360".into()),
            ("domain".into(), "speed:0:4:41".into()),
        ],
    );
    match backseat_helm::mission::check::check_bhv(&bad, "alpha.bhv", &cfg) {
        Err(backseat_helm::mission::CheckError::Refused(e)) => {
            assert_eq!(e.len(), 1, "{e:?}");
            assert_eq!((e[0].line, e[0].col), (line + 1, col));
            assert!(e[0].to_string().contains("capture_radiuz"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn fixture_s1_alpha() {
    let Some(dir) = shared_missions() else { return };
    let m = parse_bhv_file(&dir.join("s1_alpha/alpha.bhv")).unwrap();
    assert_eq!(
        names_and_kinds(&m),
        pairs(&[
            ("waypt_survey", "BHV_Waypoint"),
            ("waypt_return", "BHV_Waypoint"),
            ("const_speed", "BHV_ConstantSpeed"),
        ])
    );
    assert!(m.modes.is_empty());
    let init: Vec<_> = m.initialize.iter().map(|i| i.var.as_str()).collect();
    assert_eq!(init, ["DEPLOY", "RETURN"]);
    let survey = &m.behaviors[0];
    assert_eq!(survey.generic.conditions.len(), 2);
    assert_eq!(survey.generic.endflags.len(), 2);
    assert_eq!(survey.generic.perpetual, Some(true));
    assert_eq!(survey.param_values("speed").collect::<Vec<_>>(), ["3"]);
    let cs = &m.behaviors[2];
    assert_eq!(
        cs.generic.duration_reset,
        Some(("CONST_SPD_RESET".into(), "true".into()))
    );
    let moos = parse_moos_file(&dir.join("s1_alpha/alpha.moos")).unwrap();
    let helm = moos.block("pHelmIvP").expect("helm block");
    assert!(helm.values("behaviors").any(|b| b.contains("alpha.bhv")));
    assert!(moos.block("ANTLER").is_some());
}

#[test]
fn fixture_s3_charlie() {
    let Some(dir) = shared_missions() else { return };
    let m = parse_bhv_file(&dir.join("s3_charlie/charlie.bhv")).unwrap();
    assert_eq!(
        names_and_kinds(&m),
        pairs(&[
            ("loiter", "BHV_Loiter"),
            ("waypt_return", "BHV_Waypoint"),
            ("station-keep", "BHV_StationKeep"),
        ])
    );
    assert_eq!(
        modes(&m),
        mode4(&[
            ("MODE", "", "ACTIVE", "INACTIVE"),
            ("MODE", "ACTIVE", "LOITERING", ""),
            ("MODE", "ACTIVE", "RETURNING", "STATION-KEEPING"),
        ])
    );
    // The §6.2 sequence this mission relies on.
    let mut v = strs(&[
        ("DEPLOY", "false"),
        ("RETURN", "false"),
        ("LOITER", "true"),
        ("STATION_KEEP", "false"),
    ]);
    assert_eq!(mode_after(&m.modes, &mut v), "INACTIVE");
    v.insert("DEPLOY".into(), Value::Str("true".into()));
    assert_eq!(mode_after(&m.modes, &mut v), "ACTIVE:LOITERING");
    v.insert("RETURN".into(), Value::Str("true".into()));
    assert_eq!(mode_after(&m.modes, &mut v), "ACTIVE:RETURNING");
    v.insert("STATION_KEEP".into(), Value::Str("true".into()));
    assert_eq!(mode_after(&m.modes, &mut v), "ACTIVE:STATION-KEEPING");
    let cond = &m.behaviors[2].generic.conditions[0].cond;
    assert!(cond.eval(&v));
    parse_moos_file(&dir.join("s3_charlie/charlie.moos")).unwrap();
}

#[test]
fn fixture_m2_berta_after_nsplug() {
    let Some(dir) = shared_missions() else { return };
    let dir = dir.join("m2_berta");
    let opts = strict_in(&dir);
    let text = nsplug::expand_file(&dir.join("meta_vehicle.bhv"), &abe_macros(), &opts).unwrap();
    let m = parse_bhv(&text, "targ_abe.bhv").unwrap();
    assert_eq!(
        names_and_kinds(&m),
        pairs(&[
            ("loiter", "BHV_Loiter"),
            ("avdcol_", "BHV_AvdColregsV22"),
            ("waypt_return", "BHV_Waypoint"),
            ("station-keep", "BHV_StationKeep"),
        ])
    );
    assert_eq!(
        modes(&m),
        mode4(&[
            ("MODE", "", "ACTIVE", "INACTIVE"),
            ("MODE", "ACTIVE", "STATION-KEEPING", ""),
            ("MODE", "ACTIVE", "RETURNING", ""),
            ("MODE", "ACTIVE", "LOITERING", ""),
        ])
    );
    let loiter = &m.behaviors[0];
    assert_eq!(loiter.param_values("speed").collect::<Vec<_>>(), ["2"]);
    let poly: Vec<_> = loiter.param_values("polygon").collect();
    assert_eq!(
        poly,
        ["radial:: x=0,y=-75, radius=20, pts=8, snap=1, label=abe_LOITER"]
    );
    let avd = &m.behaviors[1];
    assert_eq!(avd.templating, Templating::Spawn);
    assert_eq!(avd.generic.updates.as_deref(), Some("CONTACT_INFO"));
    assert_eq!(avd.generic.conditions.len(), 2);
    assert_eq!(avd.generic.spawnxflags.len(), 1);
    assert_eq!(avd.generic.runxflags[0].var, "STATUS");
    // The commented-out BHV_AvoidCollision block was ignored.
    assert!(!m.behaviors.iter().any(|b| b.kind == "BHV_AvoidCollision"));

    let s = summarize(&m);
    for v in ["MODE", "AVOID", "DEPLOY", "CONTACT_INFO", "UP_LOITER"] {
        assert!(s.reads.contains(v), "reads {v}: {s}");
    }
    for v in ["VEHICLE_UNDERWAY", "STATION_KEEP", "STATIONING", "MODE"] {
        assert!(s.writes.contains(v), "writes {v}: {s}");
    }

    let moos_text =
        nsplug::expand_file(&dir.join("meta_vehicle.moos"), &abe_macros(), &opts).unwrap();
    let moos = parse_moos(&moos_text, "targ_abe.moos").unwrap();
    assert_eq!(moos.server_port(), Some(9001));
    assert_eq!(moos.community(), Some("abe"));
    assert_eq!(moos.origin(), Some((43.8253, -70.3304)));
    let helm = moos.block("pHelmIvP").unwrap();
    assert_eq!(helm.get("behaviors"), Some("targ_abe.bhv"));
    let delivered: Vec<_> = helm
        .params_as_delivered()
        .filter(|p| p.key == "domain")
        .map(|p| p.compact())
        .collect();
    assert_eq!(
        delivered,
        ["domain=speed:0:2:21", "domain=course:0:359:360"]
    );
    let runs: Vec<_> = moos
        .block("ANTLER")
        .unwrap()
        .antler_runs()
        .into_iter()
        .map(|r| r.0)
        .collect();
    assert!(runs.contains(&"uSimMarineV22".to_string()));
    assert!(!runs.contains(&"iM300".to_string()));
    for b in ["uSimMarineV22", "pShare", "pHostInfo", "uProcessWatch"] {
        assert!(moos.block(b).is_some(), "{b}");
    }
    assert_eq!(moos.block("pLogger").unwrap().get("File"), Some("LOG_ABE"));
    assert_eq!(
        moos.block("pNodeReporter").unwrap().get("vessel_type"),
        Some("kayak")
    );

    let shore = Macros::from_args(&[
        "WARP=1",
        "IP_ADDR=localhost",
        "MOOS_PORT=9000",
        "PSHARE_PORT=9200",
        "LAUNCH_GUI=yes",
        "MMOD=",
        "VNAMES=abe:ben",
    ]);
    let shore_text = nsplug::expand_file(&dir.join("meta_shoreside.moos"), &shore, &opts).unwrap();
    let shore = parse_moos(&shore_text, "targ_shoreside.moos").unwrap();
    assert_eq!(shore.server_port(), Some(9000));
    assert!(shore_text.contains("receivers=all:abe:ben"));
}

// ---------------------------------------------------------------- own missions

#[test]
fn own_harbor_mission() {
    let m = parse_bhv_file(&data().join("harbor.bhv")).unwrap();
    assert_eq!(
        names_and_kinds(&m),
        pairs(&[
            ("patrol", "BHV_Waypoint"),
            ("homing", "BHV_Waypoint"),
            ("keep_shallow", "BHV_ConstantDepth"),
            ("avoid_", "BHV_AvoidCollision"),
        ])
    );
    assert_eq!(
        modes(&m),
        mode4(&[
            ("MODE", "", "ACTIVE", "INACTIVE"),
            ("MODE", "ACTIVE", "PATROLLING", ""),
            ("MODE", "ACTIVE", "HOMING", "DOCKED"),
        ])
    );
    let init: Vec<_> = m
        .initialize
        .iter()
        .map(|i| (i.var.as_str(), i.value.clone(), i.deferred))
        .collect();
    assert_eq!(
        init,
        vec![
            ("DEPLOY", Value::Str("false".into()), false),
            ("RETURN", Value::Str("false".into()), false),
            ("LABEL", Value::Str("dock, north".into()), false),
            ("SPEED_HINT", Value::Double(1.5), false),
            ("PATROL_LEG", Value::Double(1.0), true),
        ]
    );
    let patrol = &m.behaviors[0];
    assert_eq!(
        patrol.param_values("points").collect::<Vec<_>>(),
        ["0,0 : 40,0 : 40,-40 : 0,-40"]
    );
    assert_eq!(patrol.param_values("speed").collect::<Vec<_>>(), ["1.5"]);
    let done = &patrol.generic.endflags[1];
    assert_eq!(done.var, "PATROL_DONE");
    assert!(done.condition.is_some());
    let names: Vec<_> = patrol.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "name",
            "pwt",
            "condition",
            "updates",
            "endflag",
            "endflag",
            "runflag",
            "perpetual",
            "duration",
            "speed",
            "points",
            "wptflag"
        ]
    );
    let avoid = &m.behaviors[3];
    assert_eq!(avoid.templating, Templating::Spawn);
    assert_eq!(avoid.max_spawnings, 5);
    assert_eq!(
        avoid
            .specific_params()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>(),
        ["contact", "cnflag"]
    );

    let mut v = strs(&[("DEPLOY", "true"), ("RETURN", "false")]);
    v.insert("PATROL_LEG".into(), Value::Double(1.0));
    assert_eq!(mode_after(&m.modes, &mut v), "ACTIVE:PATROLLING");
    v.insert("RETURN".into(), Value::Str("true".into()));
    assert_eq!(mode_after(&m.modes, &mut v), "ACTIVE:HOMING");
    // keep_shallow uses the legacy comma form: DEPLOY,true == DEPLOY=true
    assert!(m.behaviors[2].generic.conditions[0].cond.eval(&v));
    assert_eq!(
        m.modes.modeset_string(),
        "MODE#---,ACTIVE#---,INACTIVE#ACTIVE,PATROLLING#ACTIVE,HOMING#ACTIVE,DOCKED"
    );

    let s = summarize(&m);
    assert_eq!(
        backseat_helm::mission::check_bhv_file(&data().join("harbor.bhv")),
        Ok(s.clone())
    );
    assert!(s.writes.contains("NEXT_PT") && s.writes.contains("NEAR_MISS"));
    assert!(s.reads.contains("PATROL_UPDATE") && s.reads.contains("PATROL_LEG"));
}

#[test]
fn own_meta_mission_through_nsplug() {
    let dir = data();
    let macros = Macros::from_args(&["VNAME=ida", "XMODE=BENCH", "POINTS=1,1:2,2", "HOME="]);
    let text =
        nsplug::expand_file(&dir.join("meta_harbor.bhv"), &macros, &strict_in(&dir)).unwrap();
    let m = parse_bhv(&text, "targ_ida.bhv").unwrap();
    assert_eq!(
        names_and_kinds(&m),
        pairs(&[("patrol_ida", "BHV_Waypoint"), ("return", "BHV_Waypoint")])
    );
    let init: Vec<_> = m.initialize.iter().map(|i| i.var.as_str()).collect();
    assert_eq!(init, ["DEPLOY", "RETURN", "REAL_ONLY"]);
    let p = &m.behaviors[0];
    assert_eq!(p.generic.pwt, Some(150.0));
    assert_eq!(p.param_values("label").collect::<Vec<_>>(), ["IDA_loop"]);
    assert_eq!(p.param_values("lead").collect::<Vec<_>>(), ["8"]);
    assert_eq!(p.param_values("speed").collect::<Vec<_>>(), ["1.0"]);
    assert_eq!(p.param_values("points").collect::<Vec<_>>(), ["1,1:2,2"]);
    assert_eq!(
        m.behaviors[1].param_values("point").collect::<Vec<_>>(),
        ["0,0"]
    );
    assert!(!text.contains("NOT_APPLIED"));

    let skip = Macros::from_args(&["VNAME=ida", "SKIP_PATROL", "POINTS=x"]);
    let text = nsplug::expand_file(&dir.join("meta_harbor.bhv"), &skip, &strict_in(&dir)).unwrap();
    let m = parse_bhv(&text, "t").unwrap();
    assert_eq!(names_and_kinds(&m), pairs(&[("return", "BHV_Waypoint")]));
    assert_eq!(m.initialize.last().map(|i| i.var.as_str()), Some("NO_MODE"));

    // Strict mode fails on an undefined macro with the file and position.
    let e = nsplug::expand_file(
        &dir.join("meta_harbor.bhv"),
        &Macros::from_args(&["VNAME=ida"]),
        &strict_in(&dir),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .ends_with("meta_harbor.bhv:25:15: undefined macro `POINTS` (strict mode)"),
        "{e}"
    );
}

#[test]
fn own_meta_moos_through_nsplug() {
    let dir = data();
    let macros = Macros::from_args(&["VNAME=ida", "MOOS_PORT=9123", "XMODE=SIM"]);
    let text =
        nsplug::expand_file(&dir.join("meta_harbor.moos"), &macros, &strict_in(&dir)).unwrap();
    let m = parse_moos(&text, "targ_ida.moos").unwrap();
    assert_eq!(m.server_port(), Some(9123));
    assert_eq!(m.time_warp(), Some(1.0));
    assert_eq!(m.origin(), Some((42.36, -71.08)));
    let helm = m.block("pHelmIvP").unwrap();
    assert_eq!(helm.get("behaviors"), Some("IDA.bhv"));
    assert_eq!(
        helm.params_as_delivered()
            .map(|p| p.compact())
            .collect::<Vec<_>>(),
        [
            "domain=speed:0:3:31",
            "domain=course:0:359:360",
            "behaviors=IDA.bhv"
        ]
    );
    let runs = m.block("ANTLER").unwrap().antler_runs();
    assert_eq!(runs.len(), 3);
}

fn err_of(file: &str) -> String {
    let path = data().join(file);
    let e = if file.ends_with(".moos") {
        parse_moos_file(&path).map(|_| ()).unwrap_err()
    } else {
        parse_bhv_file(&path).map(|_| ()).unwrap_err()
    };
    let text = e.to_string();
    let name = path.display().to_string();
    text.strip_prefix(&name)
        .map(|r| format!("{file}{r}"))
        .unwrap_or(text)
}

#[test]
fn own_error_cases_report_file_line_col() {
    let cases = [
        (
            "err_unclosed.bhv",
            "err_unclosed.bhv:4:1: unterminated Behavior block opened at line 1",
        ),
        (
            "err_condition.bhv",
            "err_condition.bhv:6:15: operands of and/or must be parenthesised: `RETURN = false`",
        ),
        (
            "err_trailing_brace.bhv",
            "err_trailing_brace.bhv:6:1: expected `}` closing the Behavior block of line 1 before a new declaration (a `}` at the end of a content line does not close a block), found `Behavior = BHV_Loiter`",
        ),
        (
            "err_misc_block.bhv",
            "err_misc_block.bhv:5:1: expected a blank line or a declaration after an ignored `{...}` block, found `speed = 3`",
        ),
        (
            "err_mode_double_equals.bhv",
            "err_mode_double_equals.bhv:2:3: bad mode condition: `==` is not allowed here (use `=`): `DEPLOY == true`",
        ),
        (
            "err_pwt.bhv",
            "err_pwt.bhv:4:9: invalid value `heavy` for `pwt`: expected a number >= 0",
        ),
        (
            "err_name_prefix.bhv",
            "err_name_prefix.bhv:8:1: behavior name `wpt_return` conflicts with `wpt` (line 3): names must be unique by prefix",
        ),
        (
            "err_no_brace.moos",
            "err_no_brace.moos:3:3: expected `{` opening the ProcessConfig block, found `AppTick = 4`",
        ),
    ];
    for (file, want) in cases {
        assert_eq!(err_of(file), want);
    }
    // The undefined-macro file parses as a .bhv (the macro is just text there) but fails
    // nsplug in strict mode.
    let path = data().join("err_undefined_macro.bhv");
    parse_bhv_file(&path).unwrap();
    let e = nsplug::expand_file(&path, &Macros::new(), &strict_in(&data())).unwrap_err();
    assert_eq!((e.line, e.col), (4, 11));
}
