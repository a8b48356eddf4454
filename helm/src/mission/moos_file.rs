//! `.moos` mission files: global `Key = value` lines and `ProcessConfig = NAME { ... }`
//! blocks (spec §5.9; the reversed delivery order of §1.1 / quirk §14.1).
//!
//! * `//` starts a comment anywhere; lines starting with `#` (un-preprocessed nsplug
//!   directives) are skipped.
//! * Global lines are `Key = value` (keys case-insensitive for lookup).
//! * `ProcessConfig = NAME` (keyword case-insensitive), then `{` (on the same line or the
//!   next non-blank one), parameter lines, and a `}` line.
//! * Inside blocks, MOOS removes all blanks from a line before the app sees
//!   `param=value`: [`MoosParam::compact`] gives that view, while `key`/`value` keep the
//!   trimmed text. MOOS delivers a block's lines to the app in **reverse** file order;
//!   [`ProcessConfig::params_as_delivered`] exposes that order (it is why the helm's
//!   decision domain is the reverse of its `domain =` lines).
//!
//! Not built: `${ENV}` environment substitution (that would read the environment; do it
//! before calling the parser if needed) and verbatim quoting.

use super::error::{Error, ErrorKind};

/// One `key = value` line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MoosParam {
    /// Key, trimmed, case preserved.
    pub key: String,
    /// Value, trimmed, case preserved (empty if the line had no `=`).
    pub value: String,
    /// Source line.
    pub line: usize,
}

impl MoosParam {
    /// The line as a MOOS app sees it: `key=value` with every blank removed.
    pub fn compact(&self) -> String {
        let mut s: String = self.key.chars().filter(|c| !c.is_whitespace()).collect();
        s.push('=');
        s.extend(self.value.chars().filter(|c| !c.is_whitespace()));
        s
    }
}

/// One `ProcessConfig = NAME { ... }` block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessConfig {
    /// Application name as written.
    pub name: String,
    /// Line of the `ProcessConfig` declaration.
    pub line: usize,
    /// Parameter lines in file order.
    pub params: Vec<MoosParam>,
}

impl ProcessConfig {
    /// Parameters in the order MOOS hands them to the application: reversed (§1.1).
    pub fn params_as_delivered(&self) -> impl Iterator<Item = &MoosParam> {
        self.params.iter().rev()
    }

    /// All values of `key` (case-insensitive) in file order.
    pub fn values<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.params
            .iter()
            .filter(move |p| p.key.eq_ignore_ascii_case(key))
            .map(|p| p.value.as_str())
    }

    /// The first value of `key` (case-insensitive) in file order.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|p| p.key.eq_ignore_ascii_case(key))
            .map(|p| p.value.as_str())
    }

    /// pAntler `Run = App @ NewConsole = false [~ Alias]` entries as (app, alias).
    pub fn antler_runs(&self) -> Vec<(String, Option<String>)> {
        self.values("Run")
            .map(|v| {
                let app = v.split('@').next().unwrap_or("").trim().to_string();
                let alias = v
                    .split_once('~')
                    .map(|(_, a)| a.trim().to_string())
                    .filter(|a| !a.is_empty());
                (app, alias)
            })
            .collect()
    }
}

/// A parsed `.moos` file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MoosFile {
    /// Global `Key = value` lines in file order.
    pub globals: Vec<MoosParam>,
    /// `ProcessConfig` blocks in file order.
    pub blocks: Vec<ProcessConfig>,
}

impl MoosFile {
    /// First global value of `key` (case-insensitive).
    pub fn global(&self, key: &str) -> Option<&str> {
        self.globals
            .iter()
            .find(|p| p.key.eq_ignore_ascii_case(key))
            .map(|p| p.value.as_str())
    }

    /// The block of application `name` (case-insensitive), if any.
    pub fn block(&self, name: &str) -> Option<&ProcessConfig> {
        self.blocks
            .iter()
            .find(|b| b.name.eq_ignore_ascii_case(name))
    }

    /// `ServerPort`, default 9000; `None` if present but not a port number.
    pub fn server_port(&self) -> Option<u16> {
        match self.global("ServerPort") {
            None => Some(9000),
            Some(v) => v.parse().ok(),
        }
    }

    /// `Community`.
    pub fn community(&self) -> Option<&str> {
        self.global("Community")
    }

    /// `MOOSTimeWarp`, default 1.
    pub fn time_warp(&self) -> Option<f64> {
        match self.global("MOOSTimeWarp") {
            None => Some(1.0),
            Some(v) => v.parse().ok(),
        }
    }

    /// (`LatOrigin`, `LongOrigin`) if both are present and numeric.
    pub fn origin(&self) -> Option<(f64, f64)> {
        let lat = self.global("LatOrigin")?.parse().ok()?;
        let lon = self.global("LongOrigin")?.parse().ok()?;
        Some((lat, lon))
    }
}

fn split_kv(s: &str) -> Option<(&str, &str)> {
    s.find('=').map(|i| (s[..i].trim(), s[i + 1..].trim()))
}

fn col_of(raw: &str) -> usize {
    raw[..raw.len() - raw.trim_start().len()].chars().count() + 1
}

/// Parses the text of a `.moos` file. `file` names it in errors.
pub fn parse_moos(text: &str, file: &str) -> Result<MoosFile, Error> {
    enum St {
        Top,
        Declared,
        Inside,
    }
    let mut out = MoosFile::default();
    let mut st = St::Top;
    let mut current: Option<ProcessConfig> = None;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        let no_comment = match raw.find("//") {
            Some(p) => &raw[..p],
            None => raw,
        };
        let t = no_comment.trim();
        let col = col_of(no_comment);
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        match st {
            St::Top => {
                let Some((k, v)) = split_kv(t) else {
                    return Err(Error::expected(
                        file,
                        line_no,
                        col,
                        "`Key = value` or `ProcessConfig = NAME`",
                        t,
                    ));
                };
                if k.eq_ignore_ascii_case("processconfig") {
                    let (name, brace) = match v.strip_suffix('{') {
                        Some(n) => (n.trim(), true),
                        None => (v, false),
                    };
                    if name.is_empty() || name.contains(char::is_whitespace) {
                        return Err(Error::expected(
                            file,
                            line_no,
                            col,
                            "an application name after `ProcessConfig =`",
                            t,
                        ));
                    }
                    current = Some(ProcessConfig {
                        name: name.to_string(),
                        line: line_no,
                        params: Vec::new(),
                    });
                    st = if brace { St::Inside } else { St::Declared };
                } else {
                    if k.is_empty() {
                        return Err(Error::expected(file, line_no, col, "a key before `=`", t));
                    }
                    out.globals.push(MoosParam {
                        key: k.to_string(),
                        value: v.to_string(),
                        line: line_no,
                    });
                }
            }
            St::Declared => {
                if t != "{" {
                    return Err(Error::expected(
                        file,
                        line_no,
                        col,
                        "`{` opening the ProcessConfig block",
                        t,
                    ));
                }
                st = St::Inside;
            }
            St::Inside => {
                if t == "}" {
                    if let Some(b) = current.take() {
                        out.blocks.push(b);
                    }
                    st = St::Top;
                    continue;
                }
                if t == "{" {
                    return Err(Error::expected(
                        file,
                        line_no,
                        col,
                        "a parameter line or `}` (unexpected `{`)",
                        t,
                    ));
                }
                let (k, v) = split_kv(t).unwrap_or((t, ""));
                if k.eq_ignore_ascii_case("processconfig") {
                    let opened = current.as_ref().map_or(0, |b| b.line);
                    return Err(Error::expected(
                        file,
                        line_no,
                        col,
                        &format!("`}}` closing the ProcessConfig block of line {opened}"),
                        t,
                    ));
                }
                if let Some(b) = current.as_mut() {
                    b.params.push(MoosParam {
                        key: k.to_string(),
                        value: v.to_string(),
                        line: line_no,
                    });
                }
            }
        }
    }
    match (st, current) {
        (St::Top, _) => Ok(out),
        (_, b) => Err(Error::new(
            file,
            text.lines().count().max(1),
            1,
            ErrorKind::Unterminated {
                what: "ProcessConfig block".into(),
                opened: b.map_or(0, |b| b.line),
            },
        )),
    }
}

/// Reads and parses a `.moos` file.
pub fn parse_moos_file(path: &std::path::Path) -> Result<MoosFile, Error> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::new(&name, 0, 0, ErrorKind::Io(e.to_string())))?;
    parse_moos(&text, &name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const T: &str = "ServerHost = localhost\nserverport = 9005 // c\nCommunity = abe\n\
        LatOrigin = 43.8\nLongOrigin = -70.3\n\n#include x.moos\n\
        ProcessConfig = ANTLER\n{\n  Run = MOOSDB @ NewConsole = false\n  Run = pHelmIvP @ NewConsole = false ~ helm2\n}\n\
        processconfig = pHelmIvP {\n  AppTick = 4\n  domain = course:0:359:360\n  domain = speed : 0 : 2 : 21\n\t}\n";

    #[test]
    fn parses_globals_and_blocks() {
        let m = parse_moos(T, "t.moos").unwrap();
        assert_eq!(m.global("SERVERHOST"), Some("localhost"));
        assert_eq!(m.server_port(), Some(9005));
        assert_eq!(m.community(), Some("abe"));
        assert_eq!(m.origin(), Some((43.8, -70.3)));
        assert_eq!(m.time_warp(), Some(1.0));
        assert_eq!(m.blocks.len(), 2);
        let a = m.block("antler").unwrap();
        assert_eq!(
            a.antler_runs(),
            vec![
                ("MOOSDB".into(), None),
                ("pHelmIvP".into(), Some("helm2".into()))
            ]
        );
        let h = m.block("pHelmIvP").unwrap();
        let doms: Vec<_> = h.values("domain").collect();
        assert_eq!(doms, ["course:0:359:360", "speed : 0 : 2 : 21"]);
        let delivered: Vec<_> = h.params_as_delivered().map(|p| p.compact()).collect();
        assert_eq!(
            delivered,
            [
                "domain=speed:0:2:21",
                "domain=course:0:359:360",
                "AppTick=4"
            ]
        );
        assert_eq!(h.get("apptick"), Some("4"));
    }

    #[test]
    fn errors() {
        let e = parse_moos("ProcessConfig = X\nfoo = 1\n", "e.moos").unwrap_err();
        assert_eq!((e.line, e.col), (2, 1));
        let e = parse_moos("ProcessConfig = X\n{\n a = 1\n", "e.moos").unwrap_err();
        assert!(matches!(e.kind, ErrorKind::Unterminated { opened: 1, .. }));
        let e = parse_moos("  just words\n", "e.moos").unwrap_err();
        assert_eq!(
            e.to_string(),
            "e.moos:1:3: expected `Key = value` or `ProcessConfig = NAME`, found `just words`"
        );
        let e = parse_moos("ProcessConfig = A\n{\nProcessConfig = B\n", "e.moos").unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(
            parse_moos("ServerPort = x\n", "e").unwrap().server_port(),
            None
        );
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,200}") {
            let _ = parse_moos(&s, "p");
        }
    }
}
