//! `backseat poke` (like uPokeDB) and `backseat scope` (a terminal view like
//! uXMS): small MOOS clients that work against a backseat or a real MOOSDB
//! (spec §12.5, §13: headless missions deploy by poking `DEPLOY=true`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

use backseat_protocols::moos::{DataType, Message, WildcardSpec};
use thiserror::Error;

use super::client::{self, ClientError};
use crate::clock::Clock;

/// Tool errors.
#[derive(Debug, Error)]
pub enum ToolError {
    /// Connection or protocol error.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// A bad `VAR=VAL` argument.
    #[error("bad assignment {arg:?}: expected VAR=VALUE or VAR:=STRING")]
    BadAssignment {
        /// The argument.
        arg: String,
    },
}

/// A client name unique to this call: the process id and a per-process count, so that
/// calls in quick succession (the previous connection not yet closed on the server) are
/// not refused as duplicates.
fn unique_name(prefix: &str) -> String {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    if n == 0 {
        format!("{prefix}_{}", std::process::id())
    } else {
        format!("{prefix}_{}_{n}", std::process::id())
    }
}

/// One `VAR=VAL` argument: a number becomes a double unless written `VAR:=VAL`.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Variable name.
    pub name: String,
    /// The value.
    pub value: PokeValue,
}

/// A poked value.
#[derive(Debug, Clone, PartialEq)]
pub enum PokeValue {
    /// A double.
    Double(f64),
    /// A string.
    String(String),
}

impl Assignment {
    /// Parse `VAR=VAL` (double if VAL parses as a number) or `VAR:=VAL` (string).
    pub fn parse(arg: &str) -> Result<Assignment, ToolError> {
        let bad = || ToolError::BadAssignment {
            arg: arg.to_owned(),
        };
        let (name, value) = if let Some((n, v)) = arg.split_once(":=") {
            (n, PokeValue::String(v.to_owned()))
        } else {
            let (n, v) = arg.split_once('=').ok_or_else(bad)?;
            match v.trim().parse::<f64>() {
                Ok(d) if !v.trim().is_empty() => (n, PokeValue::Double(d)),
                _ => (n, PokeValue::String(v.to_owned())),
            }
        };
        let name = name.trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(bad());
        }
        Ok(Assignment {
            name: name.to_owned(),
            value,
        })
    }

    fn to_message(&self, now: f64) -> Message {
        match &self.value {
            PokeValue::Double(d) => Message::notify_double(self.name.clone(), *d, now),
            PokeValue::String(s) => Message::notify_string(self.name.clone(), s.clone(), now),
        }
    }
}

/// The outcome of one poke, as read back from the DB.
#[derive(Debug, Clone, PartialEq)]
pub struct PokeResult {
    /// Variable name.
    pub name: String,
    /// Value the DB holds afterwards (`None`: no reply in time).
    pub value: Option<String>,
    /// Its writer.
    pub source: Option<String>,
    /// Whether the DB holds our value (false: e.g. the type was fixed otherwise).
    pub accepted: bool,
}

fn value_string(m: &Message) -> String {
    match m.data_type {
        DataType::Double => format!("{}", m.dval),
        DataType::String => String::from_utf8_lossy(&m.sval).into_owned(),
        DataType::Binary => format!("*binary* {} B", m.sval.len()),
        DataType::NotSet => "(not set)".into(),
    }
}

/// Write each assignment to the DB at `addr`, then read the values back (by
/// registering in the same packet, after the writes).
///
/// The writes are stamped with the DB's MOOS time (our clock plus the welcome's
/// skew), whatever its `MOOSTimeWarp`: a warped DB runs at Unix time × warp, and an
/// app there drops mail whose time is far from its own (the helm's `ok_skew`).
pub async fn poke(
    addr: &str,
    assignments: &[Assignment],
    timeout: Duration,
) -> Result<Vec<PokeResult>, ToolError> {
    let clock = Clock::wall();
    let name = unique_name("backseat_poke");
    let (mut tx, mut rx, w) =
        client::connect(addr, &name, clock.now().as_secs_f64(), timeout).await?;
    let now = db_time(&clock, w.skew);
    let mut msgs: Vec<Message> = assignments.iter().map(|a| a.to_message(now)).collect();
    msgs.extend(assignments.iter().map(|a| client::register(&a.name, 0.0)));
    tx.send(&mut msgs).await.map_err(ClientError::from)?;
    let mut got: BTreeMap<String, Message> = BTreeMap::new();
    let deadline = tokio::time::Instant::now() + timeout;
    while got.len() < assignments.len() {
        match tokio::time::timeout_at(deadline, rx.recv()).await {
            Ok(r) => {
                for m in r? {
                    if assignments.iter().any(|a| a.name == m.key) {
                        got.insert(m.key.clone(), m);
                    }
                }
            }
            Err(_) => break,
        }
    }
    Ok(assignments
        .iter()
        .map(|a| {
            let m = got.get(&a.name);
            let accepted = m.is_some_and(|m| match (&a.value, m.data_type) {
                (PokeValue::Double(d), DataType::Double) => m.dval == *d && m.source == name,
                (PokeValue::String(s), DataType::String) => {
                    m.sval_str() == Some(s.as_str()) && m.source == name
                }
                _ => false,
            });
            PokeResult {
                name: a.name.clone(),
                value: m.map(value_string),
                source: m.map(|m| m.source.clone()),
                accepted,
            }
        })
        .collect())
}

/// The DB's MOOS time now, from our clock and the welcome's skew (server time −
/// our time at the handshake). A non-finite skew is ignored.
fn db_time(clock: &Clock, skew: f64) -> f64 {
    let skew = if skew.is_finite() { skew } else { 0.0 };
    clock.now().as_secs_f64() + skew
}

/// One row of the scope.
#[derive(Debug, Clone)]
pub struct ScopeRow {
    /// Value as text.
    pub value: String,
    /// `D`, `S`, `B`.
    pub data_type: char,
    /// Writer (with `:src_aux` when present).
    pub source: String,
    /// Writer's time, seconds (MOOS time).
    pub time: f64,
    /// Updates since the last frame.
    pub refreshed: u64,
    /// Updates in total.
    pub updates: u64,
}

/// What the scope shows.
#[derive(Debug, Clone)]
pub struct ScopeOptions {
    /// Variables to watch (ignored with `all`).
    pub vars: Vec<String>,
    /// Watch every variable (wildcard `*`).
    pub all: bool,
    /// Print one frame once the first mail arrived (or after one period) and exit.
    pub once: bool,
    /// Redraw period.
    pub period: Duration,
}

/// `s` on one line (newlines shown as `\n`), cut to `max` characters.
fn one_line(s: &str, max: usize) -> String {
    let flat = s.replace('\n', "\\n");
    if flat.chars().count() > max {
        format!(
            "{}...",
            flat.chars().take(max.saturating_sub(3)).collect::<String>()
        )
    } else {
        flat
    }
}

/// Render the table: variable, value, source, time (relative to `t0`), refreshed.
pub fn render(rows: &BTreeMap<String, Option<ScopeRow>>, t0: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<24} {:<28} {:<20} {:>12} {:>9}",
        "VarName", "VarValue", "(S)ource", "(T)ime", "refreshed"
    );
    let _ = writeln!(
        s,
        "{:<24} {:<28} {:<20} {:>12} {:>9}",
        "-------", "--------", "--------", "------", "---------"
    );
    for (name, row) in rows {
        match row {
            Some(r) => {
                let v = one_line(&r.value, 60);
                let v = if r.data_type == 'S' {
                    format!("\"{v}\"")
                } else {
                    v
                };
                let _ = writeln!(
                    s,
                    "{:<24} {:<28} {:<20} {:>12.2} {:>9}",
                    name,
                    v,
                    r.source,
                    r.time - t0,
                    r.refreshed
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{:<24} {:<28} {:<20} {:>12} {:>9}",
                    name, "n/a", "n/a", "n/a", 0
                );
            }
        }
    }
    s
}

/// Run the scope against `addr`, printing frames to stdout until interrupted
/// (or once with `once`).
pub async fn scope(addr: &str, opts: &ScopeOptions) -> Result<(), ToolError> {
    let clock = Clock::wall();
    let name = unique_name("backseat_scope");
    let (mut tx, mut rx, welcome) = client::connect(
        addr,
        &name,
        clock.now().as_secs_f64(),
        Duration::from_secs(5),
    )
    .await?;
    let mut regs: Vec<Message> = if opts.all {
        vec![client::wildcard_register(&WildcardSpec {
            app_pattern: "*".into(),
            var_pattern: "*".into(),
            interval: 0.0,
        })]
    } else {
        opts.vars.iter().map(|v| client::register(v, 0.0)).collect()
    };
    tx.send(&mut regs).await.map_err(ClientError::from)?;
    let mut rows: BTreeMap<String, Option<ScopeRow>> =
        opts.vars.iter().map(|v| (v.clone(), None)).collect();
    let tty = std::io::stdout().is_terminal();
    let started = Instant::now();
    let mut tick = tokio::time::interval(opts.period);
    tick.tick().await;
    let mut got_mail = false;
    loop {
        tokio::select! {
            _ = tick.tick() => {
                tx.send_timing(clock.now().as_secs_f64()).await.map_err(ClientError::from)?;
                let frame = render(&rows, welcome.time);
                if tty && !opts.once {
                    print!("\x1b[2J\x1b[H");
                }
                println!("{frame}");
                for r in rows.values_mut().flatten() {
                    r.refreshed = 0;
                }
                if opts.once && (got_mail || started.elapsed() >= opts.period) {
                    return Ok(());
                }
            }
            msgs = rx.recv() => {
                for m in msgs? {
                    if !opts.all && !opts.vars.contains(&m.key) {
                        continue;
                    }
                    got_mail = true;
                    let source = if m.source_aux.is_empty() {
                        m.source.clone()
                    } else {
                        format!("{}:{}", m.source, m.source_aux)
                    };
                    let row = rows.entry(m.key.clone()).or_insert(None);
                    let (refreshed, updates) = row.as_ref().map(|r| (r.refreshed, r.updates)).unwrap_or((0, 0));
                    *row = Some(ScopeRow {
                        value: value_string(&m),
                        data_type: m.data_type.as_byte() as char,
                        source,
                        time: m.time,
                        refreshed: refreshed + 1,
                        updates: updates + 1,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_assignments() {
        assert_eq!(
            Assignment::parse("DEPLOY=true").unwrap().value,
            PokeValue::String("true".into())
        );
        assert_eq!(
            Assignment::parse("SPEED=1.5").unwrap().value,
            PokeValue::Double(1.5)
        );
        assert_eq!(
            Assignment::parse("ID:=12").unwrap(),
            Assignment {
                name: "ID".into(),
                value: PokeValue::String("12".into())
            }
        );
        assert_eq!(
            Assignment::parse("MSG=a=b").unwrap().value,
            PokeValue::String("a=b".into())
        );
        assert!(Assignment::parse("novalue").is_err());
        assert!(Assignment::parse("=3").is_err());
        assert_eq!(
            Assignment::parse("E=").unwrap().value,
            PokeValue::String(String::new())
        );
    }

    proptest::proptest! {
        #[test]
        fn parse_never_panics(arg in ".{0,40}") {
            if let Ok(a) = Assignment::parse(&arg) {
                proptest::prop_assert!(!a.name.is_empty());
            }
        }

        #[test]
        fn one_line_never_panics(s in ".{0,80}", max in 3usize..70) {
            let l = one_line(&s, max);
            proptest::prop_assert!(!l.contains('\n'));
            proptest::prop_assert!(l.chars().count() <= max);
        }
    }

    #[test]
    fn render_rows() {
        let mut rows = BTreeMap::new();
        rows.insert("A".to_string(), None);
        rows.insert(
            "B".to_string(),
            Some(ScopeRow {
                value: "x".into(),
                data_type: 'S',
                source: "p:aux".into(),
                time: 12.5,
                refreshed: 2,
                updates: 3,
            }),
        );
        let s = render(&rows, 10.0);
        let lines: Vec<&str> = s.lines().collect();
        assert!(lines[0].starts_with("VarName"));
        assert!(lines[2].starts_with("A ") && lines[2].contains("n/a"));
        assert!(
            lines[3].contains("\"x\"") && lines[3].contains("p:aux") && lines[3].contains("2.50")
        );
    }
}
