//! `backseat check FILE.bhv|FILE.moos`: a mission checked the way the helm starts it
//! (spec §4.2 steps 3–5, §5.3–§5.4, §5.9), so that a mission the helm would refuse is
//! reported before it runs, each problem at its own `file:line:col`.
//!
//! Parsing alone (`mission::bhv`) accepts any behaviour-specific parameter, because
//! only the behaviour knows its own. Here every behaviour is instantiated with the
//! helm's factory, exactly as [`Helm::new`](crate::engine::Helm::new) does, and every
//! refusal is reported:
//!
//! * an unknown behaviour type (at the type in its `Behavior =` line, listing the
//!   known ones);
//! * a parameter the behaviour rejects — an unknown name such as `capture_radiuz`, or a
//!   value it does not accept — at that parameter's line and column; every rejected line
//!   of a behaviour is reported, not only the first;
//! * parameters that are individually fine but not together (`checkParamCollective`),
//!   a template without `updates`, and two behaviours with the same name, at the
//!   `Behavior =` line;
//! * for a `.moos` file, the pHelmIvP block's lines the helm refuses (unknown
//!   parameters, bad values, no `domain`), at their line; then every behaviour file it
//!   names, checked against that block's domain and `Community` (lines still holding
//!   nsplug macros, such as a behaviour file named with one, are listed as not
//!   checked).
//!
//! A file that does not parse is an error of its own ([`CheckError::Parse`]); a parsed
//! mission with refusals is [`CheckError::Refused`], listing all of them.

use std::fmt;
use std::path::Path;

use super::bhv::{parse_bhv, BehaviorSpec, MissionSpec, Templating};
use super::error::{Error, ErrorKind};
use super::moos_file::parse_moos;
use super::{summarize, MissionSummary};
use crate::behaviors::{build_behavior, BuildBhvError};
use crate::engine::HelmConfig;
use crate::ivp::Domain;

/// Why a mission does not pass `check`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckError {
    /// A file could not be read or parsed.
    #[error(transparent)]
    Parse(#[from] Error),
    /// The mission parses, but the helm would refuse it at start: every problem, in
    /// file order, one per line.
    #[error("{}", lines(.0))]
    Refused(Vec<Error>),
}

fn lines(errors: &[Error]) -> String {
    errors
        .iter()
        .map(Error::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

/// What a checked mission declares: the report `backseat check` prints.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CheckReport {
    /// `Community` of a `.moos` file.
    pub community: Option<String>,
    /// The `.moos` file's blocks: (line, application, number of parameter lines).
    pub blocks: Vec<(usize, String, usize)>,
    /// Each behaviour file checked, with its summary.
    pub missions: Vec<(String, MissionSummary)>,
    /// pHelmIvP lines not checked because they still hold nsplug macros (behaviour
    /// files named with a macro among them), as `file:line: key = value`.
    pub not_checked: Vec<String>,
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(c) = &self.community {
            writeln!(f, "community: {c}")?;
        }
        for (line, name, n) in &self.blocks {
            writeln!(
                f,
                "  line {line:>4}  ProcessConfig = {name} ({n} parameters)"
            )?;
        }
        for (file, summary) in &self.missions {
            if self.community.is_some() {
                writeln!(f, "{file}:")?;
            }
            write!(f, "{summary}")?;
        }
        for line in &self.not_checked {
            writeln!(
                f,
                "  {line}: not checked (nsplug macros; run `backseat nsplug` first)"
            )?;
        }
        Ok(())
    }
}

/// Checks a `.bhv` or `.moos` file (by extension; anything else is read as `.bhv`).
pub fn check_file(path: &Path) -> Result<CheckReport, CheckError> {
    let is_moos = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("moos"));
    let file = path.display().to_string();
    let text = read(path)?;
    if is_moos {
        check_moos(&text, &file, path.parent().unwrap_or(Path::new(".")))
    } else {
        check_bhv(
            &text,
            &file,
            &HelmConfig::from_params("", &default_domain()),
        )
    }
}

/// The domain a `.bhv` file is checked against on its own (the s1–s5 missions' helm
/// domain, with depth): behaviours are built the same whatever the domain.
fn default_domain() -> Vec<(String, String)> {
    ["course:0:359:360", "speed:0:4:41", "depth:0:500:501"]
        .iter()
        .map(|d| ("domain".to_string(), d.to_string()))
        .collect()
}

fn read(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| {
        Error::new(
            &path.display().to_string(),
            0,
            0,
            ErrorKind::Io(e.to_string()),
        )
    })
}

/// Checks the text of one `.bhv` file for a helm configured as `cfg`.
pub fn check_bhv(text: &str, file: &str, cfg: &HelmConfig) -> Result<CheckReport, CheckError> {
    let spec = parse_bhv(text, file)?;
    let problems = check_mission(&spec, file, &cfg.domain, &cfg.ownship);
    if !problems.is_empty() {
        return Err(CheckError::Refused(problems));
    }
    Ok(CheckReport {
        missions: vec![(file.to_string(), summarize(&spec))],
        ..CheckReport::default()
    })
}

/// Checks the text of a `.moos` file: its pHelmIvP block and the behaviour files it
/// names (relative to `dir`).
pub fn check_moos(text: &str, file: &str, dir: &Path) -> Result<CheckReport, CheckError> {
    let moos = parse_moos(text, file)?;
    let src: Vec<&str> = text.lines().collect();
    let ownship = moos.community().unwrap_or("").to_string();
    let mut report = CheckReport {
        community: Some(moos.community().unwrap_or("(none)").to_string()),
        blocks: moos
            .blocks
            .iter()
            .map(|b| (b.line, b.name.clone(), b.params.len()))
            .collect(),
        ..CheckReport::default()
    };
    let mut problems = Vec::new();
    for block in moos
        .blocks
        .iter()
        .filter(|b| b.name.eq_ignore_ascii_case("pHelmIvP"))
    {
        // The lines in delivery order, applied one more at a time: each new warning
        // belongs to the line just added.
        // Lines still holding nsplug macros cannot be judged: listed, left out.
        let has_macro = |v: &str| v.contains("$(") || v.contains("%(");
        let delivered: Vec<_> = block
            .params_as_delivered()
            .filter(|p| {
                let m = has_macro(&p.value);
                if m {
                    report
                        .not_checked
                        .push(format!("{file}:{}: {} = {}", p.line, p.key, p.value));
                }
                !m
            })
            .collect();
        report.not_checked.reverse();
        let mut pairs = Vec::with_capacity(delivered.len());
        let mut seen = 0;
        let mut block_problems = Vec::new();
        for p in &delivered {
            pairs.push((p.key.clone(), p.value.clone()));
            let cfg = HelmConfig::from_params(&ownship, &pairs);
            for w in cfg.warnings.iter().skip(seen) {
                let col = src
                    .get(p.line.wrapping_sub(1))
                    .and_then(|l| l.find(p.key.as_str()))
                    .map_or(1, |c| c + 1);
                block_problems.push(helm_error(file, p.line, col, w));
            }
            seen = cfg.warnings.len();
        }
        block_problems.sort_by_key(|e| (e.line, e.col));
        problems.extend(block_problems);
        let cfg = HelmConfig::from_params(&ownship, &pairs);
        let macro_domain = block
            .params
            .iter()
            .any(|p| p.key.eq_ignore_ascii_case("domain") && has_macro(&p.value));
        if cfg.domain.is_empty() && !macro_domain {
            problems.push(helm_error(
                file,
                block.line,
                1,
                "no decision domain configured (`domain = course:0:359:360`)",
            ));
            continue;
        }
        let mut all = MissionSpec::default();
        let mut files: Vec<(String, usize)> = Vec::new();
        for f in &cfg.behavior_files {
            let path = dir.join(f.trim());
            let name = path.display().to_string();
            let text = read(&path)?;
            let spec = parse_bhv(&text, &name)?;
            problems.extend(check_mission(&spec, &name, &cfg.domain, &cfg.ownship));
            report.missions.push((name.clone(), summarize(&spec)));
            files.push((name, spec.behaviors.len()));
            all.extend(spec);
        }
        // Names must be unique across the helm's files too.
        problems.extend(duplicate_names(&all, &files));
    }
    if problems.is_empty() {
        Ok(report)
    } else {
        Err(CheckError::Refused(problems))
    }
}

fn helm_error(file: &str, line: usize, col: usize, what: &str) -> Error {
    Error::new(
        file,
        line,
        col,
        ErrorKind::Refused(format!("pHelmIvP: {what}")),
    )
}

/// Every problem the helm would refuse in the behaviours of `spec` (read from `file`)
/// for a helm with `domain` on vehicle `ownship`, in file order.
pub fn check_mission(spec: &MissionSpec, file: &str, domain: &Domain, ownship: &str) -> Vec<Error> {
    let mut out = Vec::new();
    for b in &spec.behaviors {
        check_behavior(b, file, domain, ownship, &mut out);
    }
    out.extend(duplicate_names(
        spec,
        &[(file.to_string(), spec.behaviors.len())],
    ));
    out.sort_by_key(|e| (e.file.clone(), e.line, e.col));
    out
}

/// Builds one behaviour as the helm does, once more for each line it rejects (that
/// line left out), so every rejected line is reported.
fn check_behavior(
    b: &BehaviorSpec,
    file: &str,
    domain: &Domain,
    ownship: &str,
    out: &mut Vec<Error>,
) {
    let lines: Vec<_> = b.config_lines().collect();
    let mut skipped = vec![false; lines.len()];
    loop {
        let kept = lines
            .iter()
            .zip(&skipped)
            .filter(|(_, s)| !**s)
            .map(|(p, _)| (p.name.as_str(), p.value.as_str()));
        match build_behavior(&b.kind, domain, ownship, kept) {
            Ok(_) => break,
            Err(BuildBhvError::UnknownType(kind)) => {
                out.push(Error::new(
                    file,
                    b.line,
                    b.kind_col,
                    ErrorKind::Refused(BuildBhvError::UnknownType(kind).to_string()),
                ));
                return;
            }
            Err(BuildBhvError::BadParam {
                name,
                param,
                value,
                why,
                ..
            }) => {
                let Some(i) = lines
                    .iter()
                    .zip(&skipped)
                    .position(|(p, s)| !*s && p.name == param && p.value == value)
                else {
                    // Cannot happen: the rejected line is one of those handed over.
                    return;
                };
                skipped[i] = true;
                let p = lines[i];
                let what = if why.is_empty() {
                    format!(
                        "behavior {name} ({}): `{param} = {value}` rejected: {} has no \
                         parameter `{param}` or does not accept this value",
                        b.kind, b.kind
                    )
                } else {
                    format!("behavior {name} ({}): `{param} = {value}`{why}", b.kind)
                };
                out.push(Error::new(
                    file,
                    p.line,
                    p.name_col,
                    ErrorKind::Refused(what),
                ));
            }
            Err(e @ BuildBhvError::BadConfig { .. }) => {
                out.push(Error::new(
                    file,
                    b.line,
                    b.kind_col,
                    ErrorKind::Refused(e.to_string()),
                ));
                break;
            }
        }
    }
    if b.templating != Templating::Disallow && b.generic.updates.is_none() {
        out.push(Error::new(
            file,
            b.line,
            b.kind_col,
            ErrorKind::Refused(format!("{}: a template needs `updates = VAR`", b.kind)),
        ));
    }
}

/// Behaviours (not spawn templates) with the same name; `files` gives each file's
/// number of behaviours, in `spec`'s order, to name the file of each.
fn duplicate_names(spec: &MissionSpec, files: &[(String, usize)]) -> Vec<Error> {
    let mut owner: Vec<&str> = Vec::with_capacity(spec.behaviors.len());
    for (f, n) in files {
        owner.extend(std::iter::repeat_n(f.as_str(), *n));
    }
    let mut seen: Vec<(String, usize)> = Vec::new();
    let mut out = Vec::new();
    for (i, b) in spec.behaviors.iter().enumerate() {
        if b.templating == Templating::Spawn {
            continue;
        }
        let name = b.name().unwrap_or("???").to_string();
        if let Some((_, j)) = seen.iter().find(|(n, _)| *n == name) {
            let first = &spec.behaviors[*j];
            // Within one file the parser already refused names equal by prefix.
            if owner.get(*j) == owner.get(i) {
                continue;
            }
            out.push(Error::new(
                owner.get(i).copied().unwrap_or(""),
                b.line,
                b.kind_col,
                ErrorKind::Refused(format!(
                    "duplicate behavior name `{name}` (also in {} line {})",
                    owner.get(*j).copied().unwrap_or(""),
                    first.line
                )),
            ));
        } else {
            seen.push((name, i));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bhv_check(text: &str) -> Result<CheckReport, CheckError> {
        check_bhv(
            text,
            "m.bhv",
            &HelmConfig::from_params("", &default_domain()),
        )
    }

    fn refused(r: Result<CheckReport, CheckError>) -> Vec<Error> {
        match r {
            Err(CheckError::Refused(v)) => v,
            other => panic!("expected refusals, got {other:?}"),
        }
    }

    const WPT: &str = "Behavior = BHV_Waypoint\n{\n  name = w\n  speed = 2\n  points = 0,0:10,10\n";

    #[test]
    fn a_good_mission_passes() {
        let r = bhv_check(&format!("{WPT}  capture_radius = 5\n}}\n")).unwrap();
        assert_eq!(r.missions.len(), 1);
        assert_eq!(r.missions[0].1.behaviors.len(), 1);
    }

    #[test]
    fn an_unknown_parameter_is_reported_at_its_line_and_column() {
        let e = refused(bhv_check(&format!("{WPT}  capture_radiuz = 5\n}}\n")));
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!((e[0].line, e[0].col), (6, 3));
        let text = e[0].to_string();
        assert!(text.starts_with("m.bhv:6:3: "), "{text}");
        assert!(text.contains("capture_radiuz = 5"), "{text}");
    }

    #[test]
    fn every_rejected_line_is_reported() {
        let text = format!("{WPT}  speed = fast\n  lead = 8\n     bogus = 1\n}}\n");
        let e = refused(bhv_check(&text));
        let at: Vec<(usize, usize)> = e.iter().map(|e| (e.line, e.col)).collect();
        assert_eq!(at, [(6, 3), (8, 6)], "{e:?}");
    }

    #[test]
    fn an_unknown_type_lists_the_known_ones() {
        let e = refused(bhv_check("Behavior =  BHV_Wayp0int\n{\n  name = x\n}\n"));
        assert_eq!((e[0].line, e[0].col), (1, 13));
        let t = e[0].to_string();
        assert!(
            t.contains("BHV_Wayp0int") && t.contains("BHV_Waypoint") && t.contains("BHV_LegRun"),
            "{t}"
        );
    }

    #[test]
    fn bad_generic_values_and_collective_checks() {
        // A collective check: GoToDepth without depth levels.
        let gd = "Behavior = BHV_GoToDepth\n{\n  name = g\n  duration = 20\n}\n";
        let e = refused(bhv_check(gd));
        assert_eq!((e[0].line, e[0].col), (1, 12), "{e:?}");
        assert!(e[0].to_string().contains("depth"), "{e:?}");
        // A generic parameter with a bad value is refused by the parser already.
        let bad = "Behavior = BHV_GoToDepth\n{\n  name = g\n  duration = soon\n}\n";
        assert!(matches!(bhv_check(bad), Err(CheckError::Parse(_))));
        // A template without updates.
        let t = "Behavior = BHV_Waypoint\n{\n  name = t\n  templating = spawn\n  points = 0,0\n}\n";
        let e = refused(bhv_check(t));
        assert!(e[0].to_string().contains("updates"), "{e:?}");
    }

    #[test]
    fn a_parse_error_is_its_own_error() {
        match bhv_check("Behavior = BHV_Waypoint\n{\n  name = w\n") {
            Err(CheckError::Parse(e)) => assert!(e.to_string().starts_with("m.bhv:")),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_moos_file_checks_its_helm_block_and_behaviour_files() {
        let dir = std::env::temp_dir().join(format!("bhv-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.bhv"), format!("{WPT}}}\n")).unwrap();
        std::fs::write(
            dir.join("b.bhv"),
            format!("{WPT}  capture_radiuz = 5\n}}\n"),
        )
        .unwrap();
        let moos = |files: &str, extra: &str| {
            format!(
                "Community = alpha\nProcessConfig = pHelmIvP\n{{\n  domain = course:0:359:360\n  \
                 domain = speed:0:4:41\n{files}{extra}}}\n"
            )
        };
        let ok = check_moos(&moos("  behaviors = a.bhv\n", ""), "m.moos", &dir).unwrap();
        assert_eq!(ok.community.as_deref(), Some("alpha"));
        assert_eq!(ok.missions.len(), 1);
        let shown = ok.to_string();
        assert!(shown.contains("ProcessConfig = pHelmIvP"), "{shown}");
        // A bad line in the helm block, and a bad behaviour file.
        let text = moos("  behaviors = b.bhv\n", "  bogus_param = 3\n");
        let e = refused(check_moos(&text, "m.moos", &dir));
        assert_eq!(e.len(), 2, "{e:?}");
        assert_eq!((e[0].file.as_str(), e[0].line, e[0].col), ("m.moos", 7, 3));
        assert!(e[1].file.ends_with("b.bhv") && e[1].line == 6, "{e:?}");
        // The same name in two files.
        let text = moos("  behaviors = a.bhv\n  behaviors = a2.bhv\n", "");
        std::fs::write(dir.join("a2.bhv"), format!("{WPT}}}\n")).unwrap();
        let e = refused(check_moos(&text, "m.moos", &dir));
        assert!(
            e[0].to_string().contains("duplicate behavior name `w`"),
            "{e:?}"
        );
        // No domain.
        let text = "ProcessConfig = pHelmIvP\n{\n  behaviors = a.bhv\n}\n";
        let e = refused(check_moos(text, "m.moos", &dir));
        assert!(e[0].to_string().contains("domain"), "{e:?}");
        // Macro file names are listed, not checked.
        let r = check_moos(&moos("  behaviors = $(B).bhv\n", ""), "m.moos", &dir).unwrap();
        assert_eq!(r.not_checked, ["m.moos:6: behaviors = $(B).bhv"]);
        let text = "ProcessConfig = pHelmIvP\n{\n  domain = speed:0:$(MAX):21\n}\n";
        assert!(check_moos(text, "m.moos", &dir).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
