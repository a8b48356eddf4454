//! A vehicle's mission, loaded the same way for `backseat run` and `backseat sim`
//! (spec §5.8, §5.9): a `.moos` file (nsplug applied) and the `.bhv` files its pHelmIvP
//! block names (or files given instead, such as a mission's `meta_vehicle.bhv`), expanded
//! with the vehicle's macros. [`bundled`] holds the mission built into the binary.
//!
//! What runs from a loaded mission is decided in [`crate::apps::setup`].

pub mod bundled;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use backseat_helm::mission::nsplug::{self, IncludeSource, Macros};
use backseat_helm::mission::{parse_bhv, parse_moos, MissionSpec, MoosFile, ProcessConfig};

/// Errors of loading a mission and setting up its apps.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// A mission file could not be expanded or parsed.
    #[error(transparent)]
    Parse(#[from] backseat_helm::mission::Error),
    /// Reading a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// An application's configuration block is unusable.
    #[error("{vehicle}: {app}: {msg}")]
    App {
        /// Vehicle.
        vehicle: String,
        /// Application.
        app: String,
        /// What is wrong.
        msg: String,
    },
    /// The mission cannot be set up (a missing bundled file, no app that backseat runs).
    #[error("{0}")]
    Setup(String),
    /// A bad vehicle specification.
    #[error("{0}")]
    Usage(String),
    /// Bus setup.
    #[error("bus: {0}")]
    Bus(#[from] crate::bus::BusError),
}

/// Where the mission comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum MissionSource {
    /// The bundled default mission ([`bundled`]).
    Bundled,
    /// A `.moos` file; `.bhv` and `#include` files are looked up next to it.
    File(PathBuf),
}

/// One vehicle of a multi-vehicle run: its name (macro `VNAME`) and nsplug macros.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VehicleSpec {
    /// Name.
    pub name: String,
    /// Macros for this vehicle's expansion of the mission files.
    pub macros: Vec<(String, String)>,
}

impl VehicleSpec {
    /// Parse `NAME[:K=V[;K=V...]]` or `NAME=K=V[;K=V...]` (semicolons separate macros,
    /// since values such as `START_POS=x=0,y=0` contain commas).
    pub fn parse(s: &str) -> Result<VehicleSpec, MissionError> {
        let (name, rest) = match s.find([':', '=']) {
            Some(i) => (&s[..i], &s[i + 1..]),
            None => (s, ""),
        };
        let name = name.trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(MissionError::Usage(format!(
                "--vehicle {s}: bad vehicle name"
            )));
        }
        let mut macros = vec![("VNAME".to_string(), name.to_string())];
        for m in rest.split(';').map(str::trim).filter(|m| !m.is_empty()) {
            let (k, v) = m
                .split_once('=')
                .ok_or_else(|| MissionError::Usage(format!("--vehicle {s}: `{m}` is not K=V")))?;
            macros.push((k.trim().to_string(), v.trim().to_string()));
        }
        Ok(VehicleSpec {
            name: name.to_string(),
            macros,
        })
    }
}

/// Include lookup for the mission: the bundled files, or the mission's directory then `.`.
enum Source {
    Bundled(BTreeMap<String, String>),
    Dir(nsplug::FsSource),
}

impl IncludeSource for Source {
    fn load(&self, name: &str) -> Option<(String, String)> {
        match self {
            Source::Bundled(m) => m.load(name),
            Source::Dir(d) => d.load(name),
        }
    }
}

/// One vehicle's mission, loaded: its `.moos` file and its behaviours.
#[derive(Debug, Clone)]
pub struct VehicleMission {
    /// The `.moos` file, expanded and parsed.
    pub moos: MoosFile,
    /// The behaviour files, expanded, parsed and merged.
    pub bhv: MissionSpec,
    /// The vehicle's name: its spec's, else the `.moos` Community, else `vehicle`.
    pub name: String,
}

/// What to load.
#[derive(Debug, Clone, Copy)]
pub struct LoadOptions<'a> {
    /// The mission.
    pub source: &'a MissionSource,
    /// Global nsplug macros (`K=V`).
    pub macros: &'a [(String, String)],
    /// Behaviour file(s) to use instead of the pHelmIvP block's `behaviors`.
    pub bhv_files: &'a [PathBuf],
}

pub(crate) fn read(path: &Path) -> Result<String, MissionError> {
    std::fs::read_to_string(path).map_err(|source| MissionError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Load the mission for one vehicle (`None`: the mission as it is, one vehicle).
pub fn load_vehicle(
    opts: &LoadOptions<'_>,
    v: Option<&VehicleSpec>,
) -> Result<VehicleMission, MissionError> {
    let mut macros = Macros::new();
    for (k, val) in opts
        .macros
        .iter()
        .chain(v.iter().flat_map(|v| v.macros.iter()))
    {
        macros.set(k, val);
    }
    let nopts = nsplug::Options::default();
    let (text, file, src, dir) = match opts.source {
        MissionSource::Bundled => (
            bundled::MOOS.to_string(),
            bundled::MOOS_NAME.to_string(),
            Source::Bundled(bundled::files()),
            None,
        ),
        MissionSource::File(p) => {
            let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
            let dir = if dir.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                dir
            };
            (
                read(p)?,
                p.display().to_string(),
                Source::Dir(nsplug::FsSource::new(std::slice::from_ref(&dir))),
                Some(dir),
            )
        }
    };
    let expanded = nsplug::expand(&text, &file, &macros, &nopts, &src)?;
    let moos = parse_moos(&expanded, &file)?;
    let mut bhv = MissionSpec::default();
    if let Some(helm) = moos.block("pHelmIvP") {
        let named: Vec<String> = if opts.bhv_files.is_empty() {
            helm.values("behaviors")
                .map(|b| b.trim().to_string())
                .collect()
        } else {
            Vec::new()
        };
        for p in opts.bhv_files {
            let name = p.display().to_string();
            let expanded = nsplug::expand(&read(p)?, &name, &macros, &nopts, &src)?;
            bhv.extend(parse_bhv(&expanded, &name)?);
        }
        for b in &named {
            let b = b.as_str();
            let (btext, bname) = match (&src, &dir) {
                (Source::Bundled(m), _) => (
                    m.get(b).cloned().ok_or_else(|| {
                        MissionError::Setup(format!("bundled mission has no file {b}"))
                    })?,
                    b.to_string(),
                ),
                (_, Some(d)) => {
                    let p = d.join(b);
                    (read(&p)?, p.display().to_string())
                }
                (_, None) => (read(Path::new(b))?, b.to_string()),
            };
            let expanded = nsplug::expand(&btext, &bname, &macros, &nopts, &src)?;
            bhv.extend(parse_bhv(&expanded, &bname)?);
        }
    }
    let name = v
        .map(|v| v.name.clone())
        .or_else(|| moos.community().map(str::to_string))
        .unwrap_or_else(|| "vehicle".into());
    Ok(VehicleMission { moos, bhv, name })
}

/// The mission's name: the `.moos` file stem.
pub fn mission_name(src: &MissionSource) -> String {
    match src {
        MissionSource::Bundled => bundled::NAME.to_string(),
        MissionSource::File(p) => p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into()),
    }
}

pub(crate) fn pairs(pc: &ProcessConfig) -> Vec<(String, String)> {
    // MOOS hands apps each line with every blank removed.
    let strip = |s: &str| s.chars().filter(|c| !c.is_whitespace()).collect::<String>();
    pc.params
        .iter()
        .map(|p| (strip(&p.key), strip(&p.value)))
        .collect()
}

pub(crate) fn apptick(pc: &ProcessConfig) -> Option<f64> {
    pc.get("AppTick").and_then(|v| v.trim().parse().ok())
}

pub(crate) fn app_err(vehicle: &str, app: &str, msg: impl ToString) -> MissionError {
    MissionError::App {
        vehicle: vehicle.to_string(),
        app: app.to_string(),
        msg: msg.to_string(),
    }
}
