//! `backseat view RUN.alog [MORE.alog...]`: the map over logs, like alogview (spec §12.8).
//!
//! Every file is read with [`crate::alog::parse_record`]; its `%% LOGSTART` puts its
//! records on MOOS time, so several vehicles' logs play together on one clock. A file's
//! vehicle is the `NAME` of its first `NODE_REPORT_LOCAL`, else the community of its
//! `MOOSDB_<community>` records, else the file's name. Records are kept in time order
//! (a stable sort: records of equal time keep their file order).
//!
//! Each browser has its own play head ([`Session`]): the records up to the head are fed
//! into a fresh [`Scene`] — the same state the live feed keeps — so the page draws a log
//! exactly as it would have drawn the run. Seeking forward feeds on from the cursor;
//! seeking back starts the scene again (a few tens of milliseconds for an hour of
//! s1_alpha). Numeric variables can be read out whole, thinned, for the page's plot.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::scene::{Scene, Val};
use crate::alog::parse_record;
use crate::geodesy::Geodesy;

/// Errors reading logs.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file is not an alog.
    #[error("{path}: not an .alog file (no `%% LOGSTART` header line)")]
    NoLogStart {
        /// The file.
        path: PathBuf,
    },
    /// No files.
    #[error("no log files given")]
    Empty,
}

/// One record, on MOOS time.
#[derive(Debug, Clone)]
struct Record {
    t: f64,
    veh: u16,
    var: u32,
    source: u32,
    val: Val,
}

/// The logs, loaded.
#[derive(Debug)]
pub struct Replay {
    vehicles: Vec<String>,
    names: Vec<String>,
    sources: Vec<String>,
    records: Vec<Record>,
    start: f64,
    end: f64,
    datum: Option<Geodesy>,
    files: Vec<PathBuf>,
}

fn intern(
    table: &mut Vec<String>,
    index: &mut std::collections::HashMap<String, u32>,
    s: &str,
) -> u32 {
    if let Some(&i) = index.get(s) {
        return i;
    }
    let i = u32::try_from(table.len()).unwrap_or(u32::MAX);
    table.push(s.to_string());
    index.insert(s.to_string(), i);
    i
}

impl Replay {
    /// Read `files`; `datum` places node reports that carry only LAT/LON.
    pub fn load(files: &[PathBuf], datum: Option<Geodesy>) -> Result<Replay, ReplayError> {
        if files.is_empty() {
            return Err(ReplayError::Empty);
        }
        let mut r = Replay {
            vehicles: Vec::new(),
            names: Vec::new(),
            sources: Vec::new(),
            records: Vec::new(),
            start: f64::INFINITY,
            end: f64::NEG_INFINITY,
            datum,
            files: files.to_vec(),
        };
        let mut name_ix = std::collections::HashMap::new();
        let mut src_ix = std::collections::HashMap::new();
        for path in files {
            let text = std::fs::read_to_string(path).map_err(|source| ReplayError::Io {
                path: path.clone(),
                source,
            })?;
            let t0 = text
                .lines()
                .take_while(|l| l.starts_with('%'))
                .find_map(|l| l.strip_prefix("%% LOGSTART"))
                .and_then(|v| v.trim().parse::<f64>().ok())
                .ok_or_else(|| ReplayError::NoLogStart { path: path.clone() })?;
            let veh = u16::try_from(r.vehicles.len()).unwrap_or(u16::MAX);
            let mut name: Option<String> = None;
            let mut community: Option<String> = None;
            for line in text.lines() {
                let Some(rec) = parse_record(line) else {
                    continue;
                };
                if name.is_none() && rec.var == "NODE_REPORT_LOCAL" {
                    name = backseat_helm::geometry::NodeReport::parse(&rec.value)
                        .ok()
                        .map(|n| n.name)
                        .filter(|n| !n.is_empty());
                }
                if community.is_none() {
                    community = rec
                        .source
                        .strip_prefix("MOOSDB_")
                        .filter(|c| !c.is_empty())
                        .map(str::to_string);
                }
                let val = match rec.as_f64() {
                    Some(d) => Val::Num(d),
                    None => Val::Str(rec.value.clone()),
                };
                let t = t0 + rec.time;
                r.start = r.start.min(t);
                r.end = r.end.max(t);
                // The source without its `:aux`, as the page shows it.
                let src = rec.source.split(':').next().unwrap_or("");
                r.records.push(Record {
                    t,
                    veh,
                    var: intern(&mut r.names, &mut name_ix, &rec.var),
                    source: intern(&mut r.sources, &mut src_ix, src),
                    val,
                });
            }
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| format!("log{}", veh));
            let mut v = name.or(community).unwrap_or(stem);
            if r.vehicles.contains(&v) {
                v = format!("{v}#{}", r.vehicles.len() + 1);
            }
            r.vehicles.push(v);
        }
        if r.records.is_empty() {
            r.start = 0.0;
            r.end = 0.0;
        }
        r.records.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok(r)
    }

    /// The vehicles, one per file.
    pub fn vehicles(&self) -> &[String] {
        &self.vehicles
    }

    /// The files.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// First and last record times (MOOS seconds).
    pub fn range(&self) -> (f64, f64) {
        (self.start, self.end)
    }

    /// Records loaded.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether no records were loaded.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The samples `(t, value)` of numeric variable `var` on vehicle `veh` (default: the
    /// first vehicle that has it), at most `max` of them (evenly thinned, the last kept).
    pub fn series(&self, var: &str, veh: Option<&str>, max: usize) -> (String, Vec<[f64; 2]>) {
        let Some(var_ix) = self.names.iter().position(|n| n == var) else {
            return (String::new(), Vec::new());
        };
        let var_ix = u32::try_from(var_ix).unwrap_or(u32::MAX);
        let veh_ix = match veh {
            Some(v) => self.vehicles.iter().position(|n| n == v),
            None => self
                .records
                .iter()
                .find(|r| r.var == var_ix && matches!(r.val, Val::Num(_)))
                .map(|r| usize::from(r.veh)),
        };
        let Some(veh_ix) = veh_ix else {
            return (String::new(), Vec::new());
        };
        let pts: Vec<[f64; 2]> = self
            .records
            .iter()
            .filter(|r| r.var == var_ix && usize::from(r.veh) == veh_ix)
            .filter_map(|r| match r.val {
                Val::Num(d) => Some([r.t, d]),
                Val::Str(_) => None,
            })
            .collect();
        let name = self.vehicles[veh_ix].clone();
        let max = max.max(2);
        if pts.len() <= max {
            return (name, pts);
        }
        let step = pts.len().div_ceil(max);
        let mut out: Vec<[f64; 2]> = pts.iter().step_by(step).copied().collect();
        if let (Some(last), Some(kept)) = (pts.last(), out.last()) {
            if last[0] != kept[0] {
                out.push(*last);
            }
        }
        (name, out)
    }
}

/// One browser's play head over a [`Replay`].
#[derive(Debug)]
pub struct Session {
    replay: Arc<Replay>,
    scene: Scene,
    cursor: usize,
    head: f64,
    /// Playing (else paused).
    pub playing: bool,
    /// Log seconds per wall second.
    pub speed: f64,
    /// The scene was started again: the next frame must reset the page.
    pub reset: bool,
}

impl Session {
    /// A session at the start of the logs, paused.
    pub fn new(replay: Arc<Replay>) -> Session {
        let datum = replay.datum;
        let head = replay.start;
        let mut s = Session {
            replay,
            scene: Scene::new(datum),
            cursor: 0,
            head,
            playing: false,
            speed: 1.0,
            reset: true,
        };
        s.seek(head);
        s
    }

    /// The play head (MOOS seconds).
    pub fn head(&self) -> f64 {
        self.head
    }

    /// The scene at the play head.
    pub fn scene(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// The logs.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// Move the play head to `t` (clamped to the logs).
    pub fn seek(&mut self, t: f64) {
        let (start, end) = self.replay.range();
        let t = if t.is_finite() {
            t.clamp(start, end)
        } else {
            start
        };
        if t < self.head {
            self.scene = Scene::new(self.replay.datum);
            self.cursor = 0;
            self.reset = true;
        }
        let recs = &self.replay.records;
        while let Some(r) = recs.get(self.cursor) {
            if r.t > t {
                break;
            }
            let veh = &self.replay.vehicles[usize::from(r.veh)];
            let name = &self.replay.names[r.var as usize];
            let src = &self.replay.sources[r.source as usize];
            self.scene.apply(veh, name, r.val.clone(), src, r.t);
            self.cursor += 1;
        }
        self.head = t;
        self.scene.set_time(t);
    }

    /// Advance by `wall_secs` of wall time when playing; stops at the end.
    pub fn advance(&mut self, wall_secs: f64) {
        if !self.playing {
            return;
        }
        let end = self.replay.range().1;
        let t = self.head + wall_secs * self.speed;
        if t >= end {
            self.playing = false;
        }
        self.seek(t.min(end));
    }
}

/// The files given on the command line: each must exist.
pub fn check_files(files: &[PathBuf]) -> Result<(), ReplayError> {
    if files.is_empty() {
        return Err(ReplayError::Empty);
    }
    for f in files {
        if !Path::new(f).is_file() {
            return Err(ReplayError::Io {
                path: f.clone(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alog::AlogWriter;
    use crate::bus::{Value, Var};
    use crate::clock::Timestamp;
    use crate::web::scene::Watch;

    fn write_log(dir: &Path, name: &str, veh: &str, t0: f64, x0: f64) -> PathBuf {
        let p = dir.join(name);
        let f = std::fs::File::create(&p).unwrap();
        let mut w = AlogWriter::new(f, name, t0).unwrap();
        let mut v = |n: &str, val: Value, src: &str, t: f64| {
            w.record(&Var::new(n, val, src, Timestamp::from_secs_f64(t)))
                .unwrap()
        };
        v(
            "DB_TIME",
            Value::Double(t0),
            &format!("MOOSDB_{veh}"),
            t0 + 0.1,
        );
        for i in 0..100 {
            let t = t0 + 1.0 + f64::from(i);
            let x = x0 + f64::from(i);
            v(
                "NODE_REPORT_LOCAL",
                Value::String(format!("NAME={veh},X={x},Y=0,HDG=90,SPD=1")),
                "pNodeReporter",
                t,
            );
            v(
                "NAV_SPEED",
                Value::Double(f64::from(i) / 10.0),
                "uSimMarine",
                t,
            );
        }
        v(
            "VIEW_POINT",
            Value::String("x=5,y=5,label=p".into()),
            "pHelmIvP",
            t0 + 50.5,
        );
        v(
            "VIEW_POINT",
            Value::String("x=5,y=5,active=false,label=p".into()),
            "pHelmIvP",
            t0 + 70.5,
        );
        w.into_inner().unwrap();
        p
    }

    #[test]
    fn two_logs_play_together_and_seek_both_ways() {
        let d = std::env::temp_dir().join(format!("backseat-replay-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let a = write_log(&d, "a.alog", "abe", 1000.0, 0.0);
        let b = write_log(&d, "b.alog", "ben", 1010.0, 500.0);
        let r = Arc::new(Replay::load(&[a, b], None).unwrap());
        assert_eq!(r.vehicles(), ["abe", "ben"]);
        assert_eq!(r.range().0, 1000.1);
        assert!((r.range().1 - 1110.0).abs() < 1e-6, "{:?}", r.range());
        let mut s = Session::new(r.clone());
        let w = Watch::default();
        s.seek(1040.0);
        let xs: Vec<(String, f64)> = s.scene().nodes().map(|n| (n.name.clone(), n.x)).collect();
        assert!(xs.contains(&("abe".into(), 39.0)), "{xs:?}");
        assert!(xs.contains(&("ben".into(), 529.0)), "{xs:?}");
        assert_eq!(s.scene().shapes().count(), 0);
        s.seek(1060.0);
        assert_eq!(
            s.scene().shapes().count(),
            1,
            "abe's point is drawn at 1060"
        );
        assert!(!s.reset || s.scene().seq() > 0);
        let _ = s.scene().frame(0, &w);
        s.reset = false;
        s.seek(1020.0);
        assert!(s.reset, "seeking back starts the scene again");
        assert_eq!(s.scene().shapes().count(), 0);
        s.seek(1075.0);
        assert_eq!(
            s.scene().shapes().count(),
            1,
            "abe's erased at 1070.5, ben's drawn at 1060.5"
        );
        s.playing = true;
        s.speed = 100.0;
        s.advance(10.0);
        assert!(!s.playing && (s.head() - 1110.0).abs() < 1e-6);
        let (veh, pts) = r.series("NAV_SPEED", Some("ben"), 1000);
        assert_eq!((veh.as_str(), pts.len()), ("ben", 100));
        assert_eq!(pts[10], [1021.0, 1.0]);
        let (_, thin) = r.series("NAV_SPEED", None, 10);
        assert!(
            thin.len() <= 11 && thin.last() == Some(&[1100.0, 9.9]),
            "{thin:?}"
        );
        assert!(r.series("NOPE", None, 10).1.is_empty());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn errors_name_the_file() {
        let d = std::env::temp_dir().join(format!("backseat-replay-e-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("x.alog");
        std::fs::write(&p, "not a log\n").unwrap();
        let e = Replay::load(std::slice::from_ref(&p), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.alog") && e.contains("LOGSTART"), "{e}");
        assert!(Replay::load(&[], None).is_err());
        assert!(check_files(&[d.join("missing.alog")]).is_err());
        assert!(check_files(&[p]).is_ok());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
