//! nsplug, the MOOS-IvP mission-file preprocessor (spec §5.8).
//!
//! Line oriented. A line whose first word (tabs read as blanks) is a directive is
//! consumed; every other line is output after macro expansion:
//!
//! * `#define NAME [value]` (NAME may be written `$(NAME)`; runs of blanks in the value
//!   are compacted; no value ⇒ defined-but-empty). Later definitions override; definitions
//!   made in included files persist.
//! * `#include file [<tag>]`: macros are expanded in the line first; quotes around the
//!   file are optional; the file is searched in `.` (the working directory) then in each
//!   `--path` directory, not relative to the including file. Without a tag the file is
//!   processed recursively (same macros); with `<tag>` only the lines between a line
//!   `<tag><name>` and the next `<tag>` line are included, with directive lines (`#...`)
//!   in that section skipped. A missing file or recursive include is an error.
//! * `#ifdef NAME [value] [|| NAME2 [value2] ...]` (or `&&`; mixing both is an error in
//!   strict mode and false otherwise): true if NAME is defined non-empty (a bare
//!   definition counts as non-empty; `NAME=` from the command line is empty), or, with a
//!   value, if NAME's value equals it or equals the value of the macro named by it.
//!   `#ifndef NAME [NAME2 ...]` is true if all are empty or undefined. `#elseifdef`,
//!   `#else`, `#endif`; nesting is tracked also inside skipped regions.
//! * expansion: `$(NAME)` → value, `%(NAME)` → upper-cased value, `$(NAME=default)` if
//!   undefined, `$(NAME:=default)` if undefined or empty; at most 100 substitutions per
//!   line. If a `$(` or `%(` is left afterwards, the default mode outputs the **original**
//!   line unexpanded, lenient mode the partial expansion, and strict mode fails — except
//!   on lines starting with `//`, which are never fatal.
//!
//! Not built: `-x` (`.moosx` substitution), `-i` (interactive) and the overwrite prompt:
//! those are CLI concerns. Deviation: an `#ifdef` left open at the end of a file (also an
//! included one) is an error here.

use super::error::{Error, ErrorKind};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A macro's definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MacroValue {
    /// Defined without a value (`#define NAME`, or a bare `NAME` argument): expands to
    /// the empty string but counts as non-empty for `#ifdef`.
    Defined,
    /// Defined with a value (possibly empty, from `NAME=` on the command line).
    Text(String),
}

/// A macro table.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Macros {
    map: BTreeMap<String, MacroValue>,
}

impl Macros {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parses command-line style arguments: `K=V` defines K as V, a bare word defines it
    /// without value.
    pub fn from_args<S: AsRef<str>>(args: &[S]) -> Self {
        let mut m = Macros::new();
        for a in args {
            let a = a.as_ref();
            match a.find('=') {
                Some(i) => m.set(&a[..i], &a[i + 1..]),
                None => m.set_defined(a),
            }
        }
        m
    }

    /// Defines `name` as `value`.
    pub fn set(&mut self, name: &str, value: &str) {
        self.map
            .insert(name.to_string(), MacroValue::Text(value.to_string()));
    }

    /// Defines `name` without a value.
    pub fn set_defined(&mut self, name: &str) {
        self.map.insert(name.to_string(), MacroValue::Defined);
    }

    /// The definition of `name`.
    pub fn get(&self, name: &str) -> Option<&MacroValue> {
        self.map.get(name)
    }

    /// What `$(name)` expands to, if defined.
    pub fn expansion(&self, name: &str) -> Option<&str> {
        match self.map.get(name)? {
            MacroValue::Defined => Some(""),
            MacroValue::Text(t) => Some(t),
        }
    }

    /// The value `#ifdef` compares: `<defined>` for a bare definition, "" if undefined.
    fn ifdef_value(&self, name: &str) -> &str {
        match self.map.get(name) {
            Some(MacroValue::Defined) => "<defined>",
            Some(MacroValue::Text(t)) => t,
            None => "",
        }
    }
}

/// What to do with a line that still contains `$(`/`%(` after expansion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UndefinedPolicy {
    /// Output the original line unexpanded (nsplug's default).
    #[default]
    KeepLine,
    /// Output the partial expansion (`--lenient`).
    Lenient,
    /// Fail (`--strict`).
    Strict,
}

/// nsplug options.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Options {
    /// Handling of undefined macros.
    pub undefined: UndefinedPolicy,
    /// `--path` directories searched for includes after `.`.
    pub path: Vec<PathBuf>,
}

impl Options {
    /// Appends the directories of a `--path=dir1:dir2` value (blank entries ignored).
    pub fn add_path_list(&mut self, list: &str) {
        self.path.extend(
            list.split(':')
                .map(str::trim)
                .filter(|d| !d.is_empty())
                .map(PathBuf::from),
        );
    }
}

/// Where `#include` finds files.
pub trait IncludeSource {
    /// Loads `name`; returns an identity (for loop detection and error messages) and the
    /// text, or `None` if not found.
    fn load(&self, name: &str) -> Option<(String, String)>;
}

/// Includes from the file system: `.` then each directory of `path`.
#[derive(Debug, Clone)]
pub struct FsSource {
    dirs: Vec<PathBuf>,
}

impl FsSource {
    /// Searches `.` then `path` in order.
    pub fn new(path: &[PathBuf]) -> Self {
        let mut dirs = vec![PathBuf::from(".")];
        dirs.extend(path.iter().cloned());
        FsSource { dirs }
    }
}

impl IncludeSource for FsSource {
    fn load(&self, name: &str) -> Option<(String, String)> {
        for d in &self.dirs {
            let p = d.join(name);
            if let Ok(text) = std::fs::read_to_string(&p) {
                let id = std::fs::canonicalize(&p)
                    .unwrap_or(p.clone())
                    .display()
                    .to_string();
                return Some((id, text));
            }
        }
        None
    }
}

/// Includes from memory (file name → text), for tests and embedded missions.
impl IncludeSource for BTreeMap<String, String> {
    fn load(&self, name: &str) -> Option<(String, String)> {
        self.get(name).map(|t| (name.to_string(), t.clone()))
    }
}

/// Expands `text` (named `file` in errors) with the given macros and include source.
pub fn expand(
    text: &str,
    file: &str,
    macros: &Macros,
    opts: &Options,
    src: &dyn IncludeSource,
) -> Result<String, Error> {
    let mut ctx = Ctx {
        macros: macros.clone(),
        opts,
        src,
        out: Vec::new(),
        stack: vec![file.to_string()],
    };
    ctx.process(text, file)?;
    let mut s = ctx.out.join("\n");
    s.push('\n');
    Ok(s)
}

/// Reads `path` and expands it; includes are searched in `.` then `opts.path`. This is
/// what `backseat nsplug IN OUT VAR=VAL...` calls.
pub fn expand_file(path: &Path, macros: &Macros, opts: &Options) -> Result<String, Error> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::new(&name, 0, 0, ErrorKind::Io(e.to_string())))?;
    let id = std::fs::canonicalize(path)
        .map(|p| p.display().to_string())
        .unwrap_or(name.clone());
    let src = FsSource::new(&opts.path);
    let mut ctx = Ctx {
        macros: macros.clone(),
        opts,
        src: &src,
        out: Vec::new(),
        stack: vec![id],
    };
    ctx.process(&text, &name)?;
    let mut s = ctx.out.join("\n");
    s.push('\n');
    Ok(s)
}

#[derive(Debug, Clone, Copy)]
struct Frame {
    parent_active: bool,
    active: bool,
    taken: bool,
    had_else: bool,
    line: usize,
}

struct Ctx<'a> {
    macros: Macros,
    opts: &'a Options,
    src: &'a dyn IncludeSource,
    out: Vec<String>,
    stack: Vec<String>,
}

/// Result of expanding one line.
struct Expanded {
    text: String,
    /// Byte offset and name of the first macro left unexpanded, if any.
    leftover: Option<(usize, String)>,
}

fn expand_line(line: &str, macros: &Macros) -> Expanded {
    let mut s = line.to_string();
    let mut subs = 0;
    let mut pos = 0;
    while subs <= 100 {
        let Some(rel) = find_macro_start(&s[pos..]) else {
            break;
        };
        let p = pos + rel;
        let upper = s.as_bytes()[p] == b'%';
        let Some(close_rel) = s[p + 2..].find(')') else {
            break;
        };
        let inner = &s[p + 2..p + 2 + close_rel];
        let (name, default, colon) = if let Some(i) = inner.find(":=") {
            (&inner[..i], Some(&inner[i + 2..]), true)
        } else if let Some(i) = inner.find('=') {
            (&inner[..i], Some(&inner[i + 1..]), false)
        } else {
            (inner, None, false)
        };
        let val = match (macros.expansion(name), default) {
            (Some(v), Some(d)) if colon && v.is_empty() => Some(d.to_string()),
            (Some(v), _) => Some(v.to_string()),
            (None, Some(d)) => Some(d.to_string()),
            (None, None) => None,
        };
        match val {
            Some(v) => {
                let v = if upper { v.to_uppercase() } else { v };
                s.replace_range(p..p + 2 + close_rel + 1, &v);
                subs += 1;
                pos = p;
            }
            None => pos = p + 2,
        }
    }
    let leftover = find_macro_start(&s).map(|p| {
        let rest = &s[p + 2..];
        let name = rest.split(')').next().unwrap_or("").to_string();
        (p, name)
    });
    Expanded { text: s, leftover }
}

fn find_macro_start(s: &str) -> Option<usize> {
    match (s.find("$("), s.find("%(")) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

fn first_word(s: &str) -> (&str, &str) {
    match s.find(' ') {
        Some(i) => (&s[..i], s[i..].trim()),
        None => (s, ""),
    }
}

impl Ctx<'_> {
    fn active(frames: &[Frame]) -> bool {
        frames.last().is_none_or(|f| f.active)
    }

    /// Expands a line per the undefined-macro policy; `Ok(None)`-like cases do not occur:
    /// returns the text to output.
    fn expand_checked(&self, line: &str, file: &str, line_no: usize) -> Result<String, Error> {
        let e = expand_line(line, &self.macros);
        let Some((off, name)) = e.leftover else {
            return Ok(e.text);
        };
        let commented = line.trim_start().starts_with("//");
        match self.opts.undefined {
            UndefinedPolicy::Strict if !commented => {
                let col = e.text[..off].chars().count() + 1;
                Err(Error::new(
                    file,
                    line_no,
                    col,
                    ErrorKind::UndefinedMacro(name),
                ))
            }
            UndefinedPolicy::Lenient => Ok(e.text),
            _ => Ok(line.to_string()),
        }
    }

    fn eval_ifdef(&self, rest: &str, file: &str, line: usize) -> Result<bool, Error> {
        let disj = rest.contains("||");
        let conj = rest.contains("&&");
        if disj && conj {
            if self.opts.undefined == UndefinedPolicy::Strict {
                return Err(Error::expected(
                    file,
                    line,
                    1,
                    "either `||` or `&&` in #ifdef, not both",
                    rest,
                ));
            }
            return Ok(false);
        }
        let sep = if conj { "&&" } else { "||" };
        let clause = |c: &str| -> bool {
            let (name, value) = first_word(c.trim());
            let mval = self.macros.ifdef_value(name);
            if value.is_empty() {
                !mval.is_empty()
            } else {
                mval == value
                    || self
                        .macros
                        .get(value)
                        .is_some_and(|_| self.macros.ifdef_value(value) == mval)
            }
        };
        let mut parts = rest.split(sep);
        Ok(if conj {
            parts.all(clause)
        } else {
            parts.any(clause)
        })
    }

    fn process(&mut self, text: &str, file: &str) -> Result<(), Error> {
        let mut frames: Vec<Frame> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let raw = raw.strip_suffix('\r').unwrap_or(raw);
            let norm = raw.replace('\t', " ");
            let trimmed = norm.trim();
            let (left, rest) = first_word(trimmed);
            let active = Self::active(&frames);
            match left {
                "#ifdef" | "#ifndef" => {
                    let cond = if !active {
                        false
                    } else if left == "#ifdef" {
                        self.eval_ifdef(rest, file, line_no)?
                    } else {
                        rest.split_whitespace()
                            .all(|n| self.macros.ifdef_value(n).is_empty())
                    };
                    frames.push(Frame {
                        parent_active: active,
                        active: active && cond,
                        taken: cond,
                        had_else: false,
                        line: line_no,
                    });
                }
                "#elseifdef" | "#else" => {
                    let Some(f) = frames.last().copied() else {
                        return Err(Error::expected(
                            file,
                            line_no,
                            1,
                            &format!("an open #ifdef or #ifndef before {left}"),
                            trimmed,
                        ));
                    };
                    if f.had_else {
                        return Err(Error::expected(
                            file,
                            line_no,
                            1,
                            "#endif after #else",
                            trimmed,
                        ));
                    }
                    let cond = if left == "#else" {
                        true
                    } else if f.parent_active && !f.taken {
                        self.eval_ifdef(rest, file, line_no)?
                    } else {
                        false
                    };
                    let now = f.parent_active && !f.taken && cond;
                    if let Some(top) = frames.last_mut() {
                        top.active = now;
                        top.taken = f.taken || now;
                        top.had_else = left == "#else";
                    }
                }
                // The guard pops the frame; the arm only runs when there was none.
                "#endif" if frames.pop().is_none() => {
                    return Err(Error::expected(
                        file,
                        line_no,
                        1,
                        "an open #ifdef or #ifndef before #endif",
                        trimmed,
                    ));
                }
                "#endif" => {}
                "#define" if active => {
                    let compact = rest.split_whitespace().collect::<Vec<_>>().join(" ");
                    let (mut name, value) = first_word(&compact);
                    if name.len() > 3 && name.starts_with("$(") && name.ends_with(')') {
                        name = &name[2..name.len() - 1];
                    }
                    if name.is_empty() {
                        return Err(Error::expected(
                            file,
                            line_no,
                            1,
                            "a macro name after #define",
                            trimmed,
                        ));
                    }
                    if value.is_empty() {
                        self.macros.set_defined(name);
                    } else {
                        let value = value.to_string();
                        self.macros.set(name, &value);
                    }
                }
                "#include" if active => self.include(rest, file, line_no)?,
                _ if active => {
                    let out = self.expand_checked(raw, file, line_no)?;
                    self.out.push(out);
                }
                _ => {}
            }
        }
        if let Some(f) = frames.last() {
            return Err(Error::new(
                file,
                text.lines().count().max(1),
                1,
                ErrorKind::Unterminated {
                    what: "#ifdef/#ifndef".into(),
                    opened: f.line,
                },
            ));
        }
        Ok(())
    }

    fn include(&mut self, rest: &str, file: &str, line_no: usize) -> Result<(), Error> {
        let arg = self.expand_checked(rest, file, line_no)?;
        let arg = arg.trim();
        let (name, tag) = match arg.rsplit_once(' ') {
            Some((n, t)) if t.starts_with('<') && t.ends_with('>') => (n.trim(), Some(t)),
            _ => (arg, None),
        };
        let name = crate::logic::strip_quotes(name);
        if name.is_empty() {
            return Err(Error::expected(
                file,
                line_no,
                1,
                "a file name after #include",
                arg,
            ));
        }
        let Some((id, text)) = self.src.load(name) else {
            return Err(Error::new(
                file,
                line_no,
                1,
                ErrorKind::IncludeNotFound(name.to_string()),
            ));
        };
        if self.stack.contains(&id) {
            return Err(Error::new(
                file,
                line_no,
                1,
                ErrorKind::RecursiveInclude(name.to_string()),
            ));
        }
        match tag {
            None => {
                self.stack.push(id);
                let r = self.process(&text, name);
                self.stack.pop();
                r
            }
            Some(tag) => {
                let header = format!("<tag>{tag}");
                let mut inside = false;
                let mut found = false;
                for (i, raw) in text.lines().enumerate() {
                    let raw = raw.strip_suffix('\r').unwrap_or(raw);
                    let t = raw.trim();
                    if t.starts_with("<tag>") {
                        if inside {
                            break;
                        }
                        if t == header {
                            inside = true;
                            found = true;
                        }
                        continue;
                    }
                    if inside && !t.starts_with('#') {
                        let out = self.expand_checked(raw, name, i + 1)?;
                        self.out.push(out);
                    }
                }
                if found {
                    Ok(())
                } else {
                    Err(Error::expected(
                        file,
                        line_no,
                        1,
                        &format!("a section `{header}` in {name}"),
                        arg,
                    ))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn run(text: &str, args: &[&str], policy: UndefinedPolicy) -> Result<String, Error> {
        let mut files = BTreeMap::new();
        files.insert(
            "plugs.txt".to_string(),
            "<tag><a>\nA1 $(X)\n#define Z 1\nA2\n<tag><b>\nB1\n".to_string(),
        );
        files.insert(
            "inc.txt".to_string(),
            "#define FROM_INC yes\ninc $(X)\n".to_string(),
        );
        files.insert("loop.txt".to_string(), "#include loop.txt\n".to_string());
        let opts = Options {
            undefined: policy,
            path: vec![],
        };
        expand(text, "main.txt", &Macros::from_args(args), &opts, &files)
    }

    #[test]
    fn macros_and_defaults() {
        let out = run(
            "a=$(X) b=%(X) c=$(Y=dflt) d=$(E:=dflt) e=$(E=dflt) f=[$(F)]\n",
            &["X=abc", "E=", "F"],
            UndefinedPolicy::Strict,
        )
        .unwrap();
        assert_eq!(out, "a=abc b=ABC c=dflt d=dflt e= f=[]\n");
    }

    #[test]
    fn undefined_policies() {
        let t = "v = $(X) $(NOPE)\n// c $(NOPE)\n";
        assert_eq!(
            run(t, &["X=1"], UndefinedPolicy::KeepLine).unwrap(),
            "v = $(X) $(NOPE)\n// c $(NOPE)\n"
        );
        assert_eq!(
            run(t, &["X=1"], UndefinedPolicy::Lenient).unwrap(),
            "v = 1 $(NOPE)\n// c $(NOPE)\n"
        );
        let e = run(t, &["X=1"], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(
            e.to_string(),
            "main.txt:1:7: undefined macro `NOPE` (strict mode)"
        );
        // Macro-looking text in `$[...]` form is never touched.
        assert_eq!(
            run("f = $[OSX]\n", &[], UndefinedPolicy::Strict).unwrap(),
            "f = $[OSX]\n"
        );
    }

    #[test]
    fn defines_and_conditionals() {
        let t = "#define $(A) one   two\n#define B\n\
                 #ifdef A\nya\n#else\nna\n#endif\n\
                 #ifdef B\nyb\n#endif\n\
                 #ifdef C\nyc\n#elseifdef M SIM\nsim\n#elseifdef M SIM\ndup\n#else\nelse\n#endif\n\
                 #ifndef C D\nnocd\n#endif\n\
                 #ifdef C || M SIM\nor\n#endif\n\
                 #ifdef A && M REAL\nand\n#endif\n\
                 #ifdef M $(A)\n#endif\n\
                 #ifdef C\n#ifdef A\nnested\n#endif\n#else\nafter\n#endif\n\
                 $(A)|$(B)|\n";
        let out = run(t, &["M=SIM", "E="], UndefinedPolicy::Strict).unwrap();
        assert_eq!(out, "ya\nyb\nsim\nnocd\nor\nafter\none two||\n");
        // a macro compared with another macro's value
        let out = run(
            "#ifdef M N\nyes\n#endif\n",
            &["M=SIM", "N=SIM"],
            UndefinedPolicy::Strict,
        );
        assert_eq!(out.unwrap(), "yes\n");
        // NAME= is empty => false; bare NAME => true
        let out = run(
            "#ifdef E\ne\n#endif\n#ifdef F\nf\n#endif\n",
            &["E=", "F"],
            UndefinedPolicy::Strict,
        );
        assert_eq!(out.unwrap(), "f\n");
    }

    #[test]
    fn includes() {
        let out = run(
            "#include inc.txt\n$(FROM_INC)\n",
            &["X=7"],
            UndefinedPolicy::Strict,
        )
        .unwrap();
        assert_eq!(out, "inc 7\nyes\n");
        let out = run(
            "#include \"plugs.txt\" <a>\n",
            &["X=7"],
            UndefinedPolicy::Strict,
        )
        .unwrap();
        assert_eq!(out, "A1 7\nA2\n");
        let out = run("#include plugs.txt <b>\n", &[], UndefinedPolicy::Strict).unwrap();
        assert_eq!(out, "B1\n");
        let e = run("#include plugs.txt <zz>\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(e.line, 1);
        let e = run("x\n#include missing.txt\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(
            e.to_string(),
            "main.txt:2:1: include file `missing.txt` not found"
        );
        let e = run("#include loop.txt\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::RecursiveInclude(_)));
        assert_eq!(e.file, "loop.txt");
        // includes inside a skipped region are not read
        assert_eq!(
            run(
                "#ifdef NO\n#include missing.txt\n#endif\n",
                &[],
                UndefinedPolicy::Strict
            )
            .unwrap(),
            "\n"
        );
    }

    #[test]
    fn directive_errors() {
        let e = run("#endif\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!((e.line, e.col), (1, 1));
        let e = run("#else\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(e.line, 1);
        let e = run("a\n#ifdef X\nb\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::Unterminated { opened: 2, .. }));
        let e = run("#define\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(e.line, 1);
        let e = run("#ifdef A || B && C\n#endif\n", &[], UndefinedPolicy::Strict).unwrap_err();
        assert_eq!(e.line, 1);
        assert!(
            run(
                "#ifdef A || B && C\nx\n#endif\n",
                &[],
                UndefinedPolicy::KeepLine
            )
            .unwrap()
                == "\n"
        );
    }

    #[test]
    fn path_list() {
        let mut o = Options::default();
        o.add_path_list("a: b::c");
        assert_eq!(
            o.path,
            vec![PathBuf::from("a"), PathBuf::from("b"), PathBuf::from("c")]
        );
    }

    #[test]
    fn substitution_limit_stops_self_reference() {
        let out = run("$(S)\n", &["S=x$(S)"], UndefinedPolicy::Lenient).unwrap();
        assert!(out.starts_with("xxxx"));
        assert!(out.len() < 200);
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,200}") {
            let _ = run(&s, &["X=1", "Y"], UndefinedPolicy::Strict);
            let _ = run(&s, &["X=1"], UndefinedPolicy::Lenient);
        }

        #[test]
        fn never_panics_on_directive_soup(
            lines in proptest::collection::vec(
                prop_oneof![
                    Just("#ifdef X".to_string()), Just("#ifndef Y".to_string()),
                    Just("#else".to_string()), Just("#elseifdef X 1".to_string()),
                    Just("#endif".to_string()), Just("#include inc.txt".to_string()),
                    Just("#include plugs.txt <a>".to_string()), Just("#define Q $(X)".to_string()),
                    "[a-z$%()=:X ]{0,16}",
                ],
                0..24)
        ) {
            let _ = run(&lines.join("\n"), &["X=1"], UndefinedPolicy::KeepLine);
        }
    }
}
