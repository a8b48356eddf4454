//! What happened in a `backseat sim` run, gathered from the bus traffic the logger sees
//! (the same records the `.alog` holds): helm state, mode and behaviour changes, waypoints
//! reached (`WPT_INDEX` / `WPT_STAT`), `MISSION` posts, distance run, the track, the
//! `VIEW_*` objects for the plot, and the closest approach between vehicles (spec §13.1
//! lists what a run is judged on).

use std::collections::BTreeMap;
use std::fmt;

use crate::bus::{Value, Var};

/// A change of a watched variable: `(seconds since sim start, value)`.
pub type Change = (f64, String);

/// One vehicle's record of a run.
#[derive(Debug, Clone, Default)]
pub struct VehicleRecord {
    /// Vehicle (community) name.
    pub name: String,
    /// `IVPHELM_STATE` changes.
    pub helm_states: Vec<Change>,
    /// `MODE` changes.
    pub modes: Vec<Change>,
    /// `IVPHELM_BHV_ACTIVE` changes.
    pub active_behaviors: Vec<Change>,
    /// `IVPHELM_ALLSTOP` changes.
    pub allstops: Vec<Change>,
    /// `WPT_INDEX` changes with the posting behaviour (`src_aux` `<iter>:<bhv>`):
    /// `(t, behaviour, index)`.
    pub wpt_index: Vec<(f64, String, f64)>,
    /// `WPT_STAT` posts that say `completed`: `(t, text)`.
    pub wpt_completed: Vec<Change>,
    /// `MISSION` posts.
    pub mission: Vec<Change>,
    /// `BHV_ERROR` posts.
    pub bhv_errors: Vec<Change>,
    /// `BHV_WARNING` posts: distinct texts with the time each was first posted.
    pub bhv_warnings: Vec<(f64, String)>,
    /// Highest `IVPHELM_ITER` seen.
    pub helm_iterations: u64,
    /// Track: `(t, x, y)` at each nav post where the vehicle moved ≥ 0.25 m (and the last).
    pub track: Vec<(f64, f64, f64)>,
    /// Distance run, metres (sum of NAV_X/NAV_Y steps).
    pub distance: f64,
    /// Distance run since deploy, metres.
    pub distance_since_deploy: f64,
    /// Distance run at the end of the mission (when it ended).
    pub distance_at_end: Option<f64>,
    /// Last nav position.
    pub position: Option<(f64, f64)>,
    /// Last `NAV_SPEED`, `NAV_HEADING`.
    pub speed_heading: (f64, f64),
    /// Latest active `VIEW_*` object per (variable, label): the spec strings.
    pub views: BTreeMap<(String, String), String>,
    /// When the mission ended (seconds since start) and why.
    pub ended: Option<(f64, String)>,
    nav_x: Option<f64>,
    last_pt: Option<(f64, f64)>,
    deployed: bool,
}

fn text(v: &Value) -> String {
    match v {
        Value::Double(d) => backseat_helm::geometry::fmt_num(*d, 5),
        Value::String(s) => s.clone(),
        Value::Binary(b) => format!("*binary* {} bytes", b.len()),
    }
}

fn push_change(list: &mut Vec<Change>, t: f64, v: String) {
    if list.last().is_none_or(|(_, last)| *last != v) {
        list.push((t, v));
    }
}

fn view_label(spec: &str) -> String {
    for field in spec.split(',') {
        if let Some(l) = field.trim().strip_prefix("label=") {
            return l.to_string();
        }
    }
    String::new()
}

fn view_inactive(spec: &str) -> bool {
    spec.split(',')
        .any(|f| f.trim().eq_ignore_ascii_case("active=false"))
}

impl VehicleRecord {
    /// An empty record for vehicle `name`.
    pub fn new(name: &str) -> Self {
        VehicleRecord {
            name: name.to_string(),
            ..Default::default()
        }
    }

    /// Mark the deploy moment (distance since deploy starts counting).
    pub fn deployed(&mut self) {
        self.deployed = true;
    }

    /// Observe one bus write at `t` seconds since the sim start.
    pub fn observe(&mut self, t: f64, v: &Var) {
        match v.name.as_str() {
            "NAV_X" => self.nav_x = v.value.as_f64(),
            "NAV_Y" => {
                if let (Some(x), Some(y)) = (self.nav_x, v.value.as_f64()) {
                    if let Some((px, py)) = self.position {
                        let d = ((x - px).powi(2) + (y - py).powi(2)).sqrt();
                        self.distance += d;
                        if self.deployed {
                            self.distance_since_deploy += d;
                        }
                    }
                    self.position = Some((x, y));
                    let moved = self
                        .last_pt
                        .is_none_or(|(lx, ly)| (x - lx).powi(2) + (y - ly).powi(2) >= 0.0625);
                    if moved {
                        self.track.push((t, x, y));
                        self.last_pt = Some((x, y));
                    }
                }
            }
            "NAV_SPEED" => self.speed_heading.0 = v.value.as_f64().unwrap_or(0.0),
            "NAV_HEADING" => self.speed_heading.1 = v.value.as_f64().unwrap_or(0.0),
            "IVPHELM_STATE" => push_change(&mut self.helm_states, t, text(&v.value)),
            "MODE" => push_change(&mut self.modes, t, text(&v.value)),
            "IVPHELM_BHV_ACTIVE" => push_change(&mut self.active_behaviors, t, text(&v.value)),
            "IVPHELM_ALLSTOP" => push_change(&mut self.allstops, t, text(&v.value)),
            "IVPHELM_ITER" => {
                if let Some(i) = v.value.as_f64() {
                    self.helm_iterations = self.helm_iterations.max(i.max(0.0) as u64);
                }
            }
            "WPT_INDEX" => {
                let bhv = v
                    .source_aux
                    .split_once(':')
                    .map(|(_, b)| b.to_string())
                    .unwrap_or_default();
                let idx = v.value.as_f64().unwrap_or(0.0);
                let changed = self
                    .wpt_index
                    .iter()
                    .rev()
                    .find(|(_, b, _)| *b == bhv)
                    .is_none_or(|(_, _, i)| *i != idx);
                if changed {
                    self.wpt_index.push((t, bhv, idx));
                }
            }
            "WPT_STAT" => {
                let s = text(&v.value);
                if s.contains("completed") {
                    self.wpt_completed.push((t, s));
                }
            }
            "MISSION" => self.mission.push((t, text(&v.value))),
            "BHV_ERROR" => self.bhv_errors.push((t, text(&v.value))),
            "BHV_WARNING" => {
                let s = text(&v.value);
                if !self.bhv_warnings.iter().any(|(_, w)| *w == s) {
                    self.bhv_warnings.push((t, s));
                }
            }
            name if name.starts_with("VIEW_") => {
                if let Value::String(s) = &v.value {
                    let key = (name.to_string(), view_label(s));
                    if view_inactive(s) {
                        // Keep the last active drawing for the plot of the whole run.
                        self.views.entry(key).or_insert_with(|| s.clone());
                    } else {
                        self.views.insert(key, s.clone());
                    }
                }
            }
            _ => {}
        }
    }

    /// Waypoints reached per behaviour: increments of `WPT_INDEX` plus one per
    /// completion reported in `WPT_STAT` (the last point does not advance the index).
    pub fn waypoints_reached(&self) -> Vec<(String, u32)> {
        let mut per: BTreeMap<String, u32> = BTreeMap::new();
        let mut last: BTreeMap<String, f64> = BTreeMap::new();
        for (_, b, i) in &self.wpt_index {
            let prev = last.insert(b.clone(), *i);
            let e = per.entry(b.clone()).or_default();
            if prev.is_some_and(|p| *i > p) {
                *e += 1;
            }
        }
        for (_, s) in &self.wpt_completed {
            let b = s
                .split(',')
                .find_map(|f| f.trim().strip_prefix("behavior-name="))
                .unwrap_or("")
                .to_string();
            *per.entry(b).or_default() += 1;
        }
        per.into_iter().collect()
    }
}

/// The result of a whole run.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Mission name.
    pub mission: String,
    /// Seed.
    pub seed: u64,
    /// Simulated seconds run.
    pub sim_secs: f64,
    /// Wall seconds taken.
    pub wall_secs: f64,
    /// When the deploy pokes were made (seconds since start).
    pub deploy_at: Option<f64>,
    /// Why the run stopped.
    pub stop_reason: String,
    /// Per vehicle.
    pub vehicles: Vec<VehicleRecord>,
    /// Closest approach between two vehicles: `(a, b, metres, t)`.
    pub closest: Option<(String, String, f64, f64)>,
    /// Files written.
    pub files: Vec<std::path::PathBuf>,
    /// Notes (apps of the mission that are not simulated, ...).
    pub notes: Vec<String>,
}

fn changes(list: &[Change]) -> String {
    if list.is_empty() {
        return "none".into();
    }
    list.iter()
        .map(|(t, v)| format!("{}@{t:.1}", if v.is_empty() { "[]" } else { v }))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ratio = if self.wall_secs > 0.0 {
            format!("{:.0}x", self.sim_secs / self.wall_secs)
        } else {
            "-".into()
        };
        writeln!(
            f,
            "mission {} ({} vehicle{}), seed {}",
            self.mission,
            self.vehicles.len(),
            if self.vehicles.len() == 1 { "" } else { "s" },
            self.seed
        )?;
        writeln!(
            f,
            "  sim time {:.1} s, wall {:.2} s ({ratio}); deploy at {}; stopped: {}",
            self.sim_secs,
            self.wall_secs,
            self.deploy_at
                .map(|t| format!("{t:.1} s"))
                .unwrap_or_else(|| "never".into()),
            self.stop_reason
        )?;
        for v in &self.vehicles {
            writeln!(f, "  {}:", v.name)?;
            writeln!(f, "    helm iterations  {}", v.helm_iterations)?;
            writeln!(f, "    helm state       {}", changes(&v.helm_states))?;
            if !v.modes.is_empty() {
                writeln!(f, "    modes            {}", changes(&v.modes))?;
            }
            writeln!(f, "    active behaviors {}", changes(&v.active_behaviors))?;
            writeln!(f, "    all-stops        {}", changes(&v.allstops))?;
            let w = v.waypoints_reached();
            let w = if w.is_empty() {
                "none".to_string()
            } else {
                w.iter()
                    .map(|(b, n)| format!("{n} by {}", if b.is_empty() { "?" } else { b }))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            writeln!(f, "    waypoints        {w}")?;
            if !v.mission.is_empty() {
                writeln!(f, "    MISSION          {}", changes(&v.mission))?;
            }
            match &v.ended {
                Some((t, why)) => writeln!(
                    f,
                    "    mission end      {why} at {t:.1} s ({:.1} s after deploy, {:.1} m run)",
                    t - self.deploy_at.unwrap_or(0.0),
                    v.distance_at_end.unwrap_or(v.distance_since_deploy)
                )?,
                None => writeln!(f, "    mission end      not reached")?,
            }
            let (x, y) = v.position.unwrap_or((0.0, 0.0));
            writeln!(
                f,
                "    distance run     {:.1} m (since deploy {:.1} m); final x={x:.1} y={y:.1} speed={:.2} heading={:.1}",
                v.distance, v.distance_since_deploy, v.speed_heading.0, v.speed_heading.1
            )?;
            if !v.bhv_errors.is_empty() {
                writeln!(
                    f,
                    "    BHV_ERROR        {} (first: {})",
                    v.bhv_errors.len(),
                    v.bhv_errors[0].1
                )?;
            }
            // With the time: a warning at the helm's first iterations is often a
            // behaviour's start-up report (the reference's waypoint posts one from its
            // constructor, before its points are set), not a problem of the run.
            for (t, w) in &v.bhv_warnings {
                writeln!(f, "    BHV_WARNING      at {t:.1} s: {w}")?;
            }
        }
        if let Some((a, b, d, t)) = &self.closest {
            writeln!(f, "  closest approach {a}-{b}: {d:.1} m at {t:.1} s")?;
        }
        for n in &self.notes {
            writeln!(f, "  note: {n}")?;
        }
        for p in &self.files {
            writeln!(f, "  wrote {}", p.display())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::Timestamp;

    fn var(name: &str, value: Value, aux: &str) -> Var {
        let mut v = Var::new(name, value, "x", Timestamp::ZERO);
        v.source_aux = aux.into();
        v
    }

    #[test]
    fn records_distance_waypoints_and_views() {
        let mut r = VehicleRecord::new("alpha");
        for (i, (x, y)) in [(0.0, 0.0), (3.0, 4.0), (3.0, 4.1), (6.0, 8.0)]
            .iter()
            .enumerate()
        {
            r.observe(i as f64, &var("NAV_X", Value::Double(*x), ""));
            r.observe(i as f64, &var("NAV_Y", Value::Double(*y), ""));
            if i == 1 {
                r.deployed();
            }
        }
        let last = (9.0f64 + 3.9 * 3.9).sqrt();
        assert!((r.distance - (5.1 + last)).abs() < 1e-9);
        assert!((r.distance_since_deploy - (0.1 + last)).abs() < 1e-9);
        assert_eq!(r.track.len(), 3, "the 0.1 m step is not a track point");
        for (i, aux) in [
            (0.0, "1:survey"),
            (0.0, "2:survey"),
            (1.0, "9:survey"),
            (0.0, "10:ret"),
        ] {
            r.observe(1.0, &var("WPT_INDEX", Value::Double(i), aux));
        }
        r.observe(
            2.0,
            &var(
                "WPT_STAT",
                Value::String("behavior-name=survey,completed".into()),
                "",
            ),
        );
        assert_eq!(
            r.waypoints_reached(),
            vec![("ret".to_string(), 0), ("survey".to_string(), 2)]
        );
        let p = "pts={0,0:1,1},label=a";
        r.observe(1.0, &var("VIEW_SEGLIST", Value::String(p.into()), ""));
        r.observe(
            2.0,
            &var(
                "VIEW_SEGLIST",
                Value::String("pts={0,0},label=a,active=false".into()),
                "",
            ),
        );
        assert_eq!(r.views.values().next().unwrap(), p);
        for s in ["PARK", "PARK", "DRIVE"] {
            r.observe(3.0, &var("IVPHELM_STATE", Value::String(s.into()), ""));
        }
        assert_eq!(r.helm_states.len(), 2);
        let s = Summary {
            mission: "m".into(),
            vehicles: vec![r],
            ..Default::default()
        };
        let text = s.to_string();
        assert!(text.contains("2 by survey"), "{text}");
        assert!(text.contains("PARK@3.0, DRIVE@3.0"), "{text}");
    }
}
