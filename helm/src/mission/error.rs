//! The one error type of the mission layer: where (file, line, column) and what was
//! expected (spec §5; STYLE §3 "errors carry the context a user needs").
//!
//! Lines and columns are 1-based and refer to the text given to the parser (for a file
//! expanded by nsplug that is the expanded text unless the error comes from nsplug itself,
//! which reports the file it was reading). Displayed as `file:line:col: message`, the form
//! editors and `backseat check` understand.

use crate::logic::{ConditionError, FlagError, ModeError};
use std::fmt;

/// What went wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ErrorKind {
    /// Generic syntax error: what the parser expected at this point.
    #[error("expected {expected}, found `{found}`")]
    Expected {
        /// What would have been accepted.
        expected: String,
        /// What was found (may be truncated).
        found: String,
    },
    /// A block was still open at end of file.
    #[error("unterminated {what} opened at line {opened}")]
    Unterminated {
        /// What was open (`Behavior block`, `#ifdef`, ...).
        what: String,
        /// Line where it was opened.
        opened: usize,
    },
    /// A logic condition did not parse.
    #[error("{0}")]
    Condition(#[from] ConditionError),
    /// A flag specification did not parse.
    #[error("{0}")]
    Flag(#[from] FlagError),
    /// A mode declaration was invalid.
    #[error("{0}")]
    Mode(#[from] ModeError),
    /// A generic behaviour parameter had an invalid value.
    #[error("invalid value `{value}` for `{param}`: expected {expected}")]
    BadParam {
        /// Parameter name.
        param: String,
        /// The value given.
        value: String,
        /// What is accepted.
        expected: String,
    },
    /// Two behaviour names conflict (equal, or one a prefix of the other, §5.3).
    #[error("behavior name `{name}` conflicts with `{other}` (line {other_line}): names must be unique by prefix")]
    NameConflict {
        /// The new name.
        name: String,
        /// The earlier name.
        other: String,
        /// Line of the earlier name.
        other_line: usize,
    },
    /// nsplug: a macro was undefined in strict mode.
    #[error("undefined macro `{0}` (strict mode)")]
    UndefinedMacro(String),
    /// nsplug: include file not found.
    #[error("include file `{0}` not found")]
    IncludeNotFound(String),
    /// nsplug: recursive include.
    #[error("recursive include of `{0}`")]
    RecursiveInclude(String),
    /// A file could not be read.
    #[error("cannot read file: {0}")]
    Io(String),
    /// The file parses, but the helm would refuse this line at start (`backseat check`
    /// instantiating the behaviours, [`check`](super::check)).
    #[error("{0}")]
    Refused(String),
}

/// A mission-file error with its location.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    /// File name as given to the parser (`<input>` for in-memory text).
    pub file: String,
    /// 1-based line (0 if not applicable, e.g. a missing file).
    pub line: usize,
    /// 1-based column (0 if not applicable).
    pub col: usize,
    /// What went wrong.
    pub kind: ErrorKind,
}

impl Error {
    /// Builds an error.
    pub fn new(file: &str, line: usize, col: usize, kind: ErrorKind) -> Self {
        Error {
            file: file.to_string(),
            line,
            col,
            kind,
        }
    }

    /// Shorthand for [`ErrorKind::Expected`]; `found` is cut to 60 characters.
    pub fn expected(file: &str, line: usize, col: usize, expected: &str, found: &str) -> Self {
        let mut f: String = found.chars().take(60).collect();
        if f.len() < found.len() {
            f.push_str("...");
        }
        Self::new(
            file,
            line,
            col,
            ErrorKind::Expected {
                expected: expected.to_string(),
                found: f,
            },
        )
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.kind)
        } else {
            write!(f, "{}:{}:{}: {}", self.file, self.line, self.col, self.kind)
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_has_location() {
        let e = Error::expected("a.bhv", 3, 5, "`{`", "speed = 1");
        assert_eq!(e.to_string(), "a.bhv:3:5: expected `{`, found `speed = 1`");
        let e = Error::new("x.moos", 0, 0, ErrorKind::IncludeNotFound("p.moos".into()));
        assert_eq!(e.to_string(), "x.moos: include file `p.moos` not found");
    }
}
