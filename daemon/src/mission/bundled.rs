//! The default mission `backseat sim` runs with no arguments (spec §13 formats): a
//! `.moos` + `.bhv` pair written for this project (not taken from MOOS-IvP), compiled
//! into the binary so the command works from any directory.
//!
//! One vehicle surveys a box of waypoints, speeds up mid-survey (a uTimerScript event
//! posting `SURVEY_UPDATE=speed=2.4`), loiters on a hexagon (BHV_Loiter, until it has
//! turned a full circle around the centre), then returns home and posts `MISSION=complete`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Mission name (file stem).
pub const NAME: &str = "backseat_demo";
/// The `.moos` file name.
pub const MOOS_NAME: &str = "backseat_demo.moos";
/// The `.bhv` file name.
pub const BHV_NAME: &str = "backseat_demo.bhv";
/// The `.moos` text.
pub const MOOS: &str = include_str!("../../missions/backseat_demo.moos");
/// The `.bhv` text.
pub const BHV: &str = include_str!("../../missions/backseat_demo.bhv");

/// The mission's files by name (the include source for nsplug and the helm).
pub fn files() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(MOOS_NAME.to_string(), MOOS.to_string());
    m.insert(BHV_NAME.to_string(), BHV.to_string());
    m
}

/// `backseat sim --write-example DIR`: write the mission's files into `dir` (created if
/// needed); returns their paths.
pub fn write_example(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (name, text) in [(MOOS_NAME, MOOS), (BHV_NAME, BHV)] {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        out.push(p);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_helm::mission::{parse_bhv, parse_moos};

    #[test]
    fn bundled_mission_parses() {
        let m = parse_moos(MOOS, MOOS_NAME).unwrap();
        let helm = m.block("pHelmIvP").unwrap();
        assert_eq!(helm.get("behaviors"), Some(BHV_NAME));
        let b = parse_bhv(BHV, BHV_NAME).unwrap();
        let names: Vec<_> = b.behaviors.iter().filter_map(|b| b.name()).collect();
        assert_eq!(names, ["survey", "loiter", "return"]);
    }

    #[test]
    fn example_is_written() {
        let d = std::env::temp_dir().join(format!("backseat-example-{}", std::process::id()));
        let files = write_example(&d).unwrap();
        assert_eq!(std::fs::read_to_string(&files[1]).unwrap(), BHV);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
