//! Where the runner's logger (the pLogger of every vehicle, spec §12.8) writes: any
//! [`LogSink`]. `backseat sim` writes one [`AlogWriter`] per vehicle; `backseat run`
//! writes a [`RotatingAlog`]: a new `.alog` when the current one passes `max_file_bytes`,
//! at most `max_files` kept (the oldest removed), and a disk that fills up is not fatal:
//! the file is closed, records are counted as dropped, and a new file is tried every
//! `retry` seconds, so the daemon keeps driving the boat when its log disk is full.
//! Records are flushed to the file at least once a second, so a killed daemon loses at
//! most the last second of its log.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use crate::alog::AlogWriter;
use crate::bus::Var;

/// Receives every write the logger sees, in arrival order.
pub trait LogSink: Send {
    /// Log one write.
    fn record(&mut self, v: &Var) -> io::Result<()>;
    /// Flush buffered records.
    fn flush(&mut self) -> io::Result<()>;
    /// Records lost to write errors so far (a sink that fails instead returns errors).
    fn dropped(&self) -> u64 {
        0
    }
    /// The files written so far (where the sink knows them).
    fn files(&self) -> Vec<PathBuf> {
        Vec::new()
    }
}

impl<W: Write + Send> LogSink for AlogWriter<W> {
    fn record(&mut self, v: &Var) -> io::Result<()> {
        AlogWriter::record(self, v)
    }
    fn flush(&mut self) -> io::Result<()> {
        AlogWriter::flush(self)
    }
}

/// A writer that counts the bytes it passes on.
struct Counting<W> {
    inner: W,
    n: Arc<AtomicU64>,
}

impl<W: Write> Write for Counting<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.n.fetch_add(k as u64, Ordering::Relaxed);
        Ok(k)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Rotation settings.
#[derive(Debug, Clone)]
pub struct RotationConfig {
    /// Directory of the `.alog` files.
    pub dir: PathBuf,
    /// File name prefix (`<mission>_<vehicle>`).
    pub prefix: String,
    /// Start a new file past this size.
    pub max_file_bytes: u64,
    /// Keep at most this many files with the prefix.
    pub max_files: usize,
    /// After a write error, try a new file after this many seconds (MOOS time).
    pub retry_secs: f64,
}

/// The file being written: its writer, its byte count and its path.
type OpenFile = (AlogWriter<Box<dyn Write + Send>>, Arc<AtomicU64>, PathBuf);

/// `.alog` files that rotate by size and count, and survive a full disk.
pub struct RotatingAlog {
    cfg: RotationConfig,
    current: Option<OpenFile>,
    seq: u64,
    broken_since: Option<f64>,
    dropped: u64,
    last_flush: std::time::Instant,
    /// The time origin of every file of this log: the first record's time. Rotated files
    /// keep it, so that the records of consecutive files are on one time axis (and a
    /// record with a client's own odd time, such as 0, cannot become a file's origin).
    log_start: Option<f64>,
    /// Paths written so far, in order.
    pub files: Vec<PathBuf>,
}

impl RotatingAlog {
    /// A rotating log in `cfg.dir` (created if missing); the first file opens with the
    /// first record.
    pub fn new(cfg: RotationConfig) -> io::Result<RotatingAlog> {
        std::fs::create_dir_all(&cfg.dir)?;
        Ok(RotatingAlog {
            cfg,
            current: None,
            seq: 0,
            broken_since: None,
            dropped: 0,
            last_flush: std::time::Instant::now(),
            log_start: None,
            files: Vec::new(),
        })
    }

    fn open(&mut self, first_record: f64) -> io::Result<()> {
        let log_start = *self.log_start.get_or_insert(first_record);
        let stamp = compact_utc(unix_now());
        self.seq += 1;
        let name = format!("{}_{stamp}_{:03}.alog", self.cfg.prefix, self.seq);
        let path = self.cfg.dir.join(&name);
        let f = std::fs::File::create(&path)?;
        let n = Arc::new(AtomicU64::new(0));
        let w: Box<dyn Write + Send> = Box::new(Counting {
            inner: io::BufWriter::with_capacity(1 << 16, f),
            n: n.clone(),
        });
        let a = AlogWriter::new(w, &name, log_start)?;
        self.files.push(path.clone());
        self.current = Some((a, n, path));
        self.prune();
        Ok(())
    }

    /// Remove the oldest files of this prefix beyond `max_files`.
    fn prune(&self) {
        let Ok(rd) = std::fs::read_dir(&self.cfg.dir) else {
            return;
        };
        let mut mine: Vec<(std::time::SystemTime, PathBuf)> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| is_ours(p, &self.cfg.prefix))
            .filter_map(|p| Some((p.metadata().ok()?.modified().ok()?, p)))
            .collect();
        if mine.len() <= self.cfg.max_files {
            return;
        }
        mine.sort();
        let extra = mine.len() - self.cfg.max_files;
        for (_, p) in mine.into_iter().take(extra) {
            if self.current.as_ref().is_some_and(|c| c.2 == p) {
                continue;
            }
            let _ = std::fs::remove_file(p);
        }
    }

    fn fail(&mut self, t: f64, e: &io::Error) {
        tracing::error!(error = %e, "alog write failed; logging paused");
        self.current = None;
        self.broken_since = Some(t);
    }
}

fn is_ours(p: &Path, prefix: &str) -> bool {
    p.extension().is_some_and(|e| e == "alog")
        && p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with(prefix))
}

/// `YYYYMMDDTHHMMSS` (UTC) of Unix seconds `t`, for file names that sort by time.
pub fn compact_utc(t: f64) -> String {
    let s = if t.is_finite() {
        t.floor().clamp(0.0, 1e12) as i64
    } else {
        0
    };
    let (days, tod) = (s.div_euclid(86_400), s.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (proleptic Gregorian).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}",
        tod / 3600,
        (tod / 60) % 60,
        tod % 60
    )
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

impl LogSink for RotatingAlog {
    fn record(&mut self, v: &Var) -> io::Result<()> {
        let t = v.time.as_secs_f64();
        if let Some(since) = self.broken_since {
            if t - since < self.cfg.retry_secs {
                self.dropped += 1;
                return Ok(());
            }
            self.broken_since = None;
        }
        let full = self
            .current
            .as_ref()
            .is_some_and(|c| c.1.load(Ordering::Relaxed) >= self.cfg.max_file_bytes);
        if full {
            if let Some((mut a, _, _)) = self.current.take() {
                let _ = a.flush();
            }
        }
        if self.current.is_none() {
            if let Err(e) = self.open(t) {
                self.fail(t, &e);
                self.dropped += 1;
                return Ok(());
            }
        }
        let r = match self.current.as_mut() {
            Some((a, _, _)) => a.record(v),
            None => Ok(()),
        };
        if let Err(e) = r {
            self.fail(t, &e);
            self.dropped += 1;
        }
        // A daemon can be killed at any moment: what was logged a second ago is on disk.
        if self.last_flush.elapsed() >= std::time::Duration::from_secs(1) {
            self.last_flush = std::time::Instant::now();
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> io::Result<()> {
        let r = match self.current.as_mut() {
            Some((a, _, _)) => a.flush(),
            None => Ok(()),
        };
        if let Err(e) = &r {
            let t = self.broken_since.unwrap_or(0.0);
            self.fail(t, e);
        }
        Ok(())
    }

    fn dropped(&self) -> u64 {
        self.dropped
    }

    fn files(&self) -> Vec<PathBuf> {
        self.files.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::Value;
    use crate::clock::Timestamp;

    #[test]
    fn compact_stamps() {
        assert_eq!(compact_utc(0.0), "19700101T000000");
        assert_eq!(compact_utc(1_797_000_000.0), "20261211T144000");
        assert_eq!(compact_utc(951_782_400.0), "20000229T000000");
    }

    #[test]
    fn rotates_by_size_and_keeps_the_newest_files() {
        let dir = std::env::temp_dir().join(format!("backseat-rot-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut r = RotatingAlog::new(RotationConfig {
            dir: dir.clone(),
            prefix: "m_v".into(),
            max_file_bytes: 2_000,
            max_files: 3,
            retry_secs: 10.0,
        })
        .unwrap();
        for i in 0..400 {
            // Now and then a client's own time stamp of 0 (a MOOS client may send one):
            // it must not become a rotated file's origin.
            let t = if i % 7 == 3 {
                0.0
            } else {
                1000.0 + f64::from(i)
            };
            let v = Var::new(
                "NAV_X",
                Value::Double(f64::from(i)),
                "sim",
                Timestamp::from_secs_f64(t),
            );
            r.record(&v).unwrap();
        }
        r.flush().unwrap();
        assert!(r.files.len() > 3, "{:?}", r.files);
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| is_ours(&e.path(), "m_v"))
            .collect();
        assert_eq!(left.len(), 3);
        // Every remaining file is a readable alog with its own header.
        for e in left {
            let text = std::fs::read_to_string(e.path()).unwrap();
            assert!(text.starts_with("%%%%"), "{text}");
            // Every file keeps the first record's time origin: one time axis across files.
            assert!(
                text.contains("%% LOGSTART           1000.00000"),
                "{}",
                &text[..text.len().min(400)]
            );
        }
        assert_eq!(r.dropped(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failing_disk_pauses_logging_without_failing() {
        // A directory that disappears makes every open fail.
        let dir = std::env::temp_dir().join(format!("backseat-rot-gone-{}", std::process::id()));
        let mut r = RotatingAlog::new(RotationConfig {
            dir: dir.clone(),
            prefix: "x".into(),
            max_file_bytes: 1 << 20,
            max_files: 2,
            retry_secs: 5.0,
        })
        .unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        for i in 0..20 {
            let v = Var::new(
                "A",
                Value::Double(1.0),
                "s",
                Timestamp::from_secs_f64(f64::from(i)),
            );
            assert!(r.record(&v).is_ok());
        }
        assert_eq!(r.dropped(), 20);
        // Space is back: after the retry interval a new file opens.
        std::fs::create_dir_all(&dir).unwrap();
        let v = Var::new(
            "A",
            Value::Double(1.0),
            "s",
            Timestamp::from_secs_f64(100.0),
        );
        r.record(&v).unwrap();
        r.flush().unwrap();
        assert_eq!(r.files.len(), 1);
        assert!(r.files[0].exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
