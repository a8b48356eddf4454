//! The logic condition language of `.bhv` files (spec §5.6, quirks §14.4–14.5).
//!
//! A condition is a relation `VAR op RHS`, a negation `!(expr)`, or a conjunction /
//! disjunction `(expr) and (expr)` / `(expr) or (expr)` whose operands must be
//! parenthesised. Parsing follows MOOS-IvP's `parseRelation` closely, because missions
//! depend on its exact acceptance rules:
//!
//! * tabs become blanks, blanks are inserted around parentheses, parentheses must balance
//!   and redundant outer pairs are pruned;
//! * the split point is the **first** connector at parenthesis depth 0, scanning left to
//!   right over all connector kinds at once (` or `, ` and`, `==`, `=`, `!=`, `>=`, `<=`,
//!   `>`, `<`, in that order of precedence at one position);
//! * a relation's left side must be a variable (no `" > < = ! ( )`, not `and`/`or`), its
//!   right side `$(VAR)`, a number or a literal (the same characters banned, quotes allowed
//!   around it).
//!
//! Evaluation ([`Condition::eval`]) takes values from a [`VarLookup`]. **A relation that
//! mentions an unknown variable is false, whatever its operator (also `!=`)** (§14.4).
//! String `==` is MOOS's `strFieldMatch` on `:`-separated fields, including its index
//! stepping bug: patterns of three or more fields never match (§14.5).
//!
//! Deviation (stricter): the original accepts a few degenerate trees that can never be
//! true (`A = B = C`, `(A=1) = 2`); they are rejected here as parse errors.

use super::{is_number, is_quoted, strip_quotes, Value, VarLookup};
use std::fmt;

/// A relational operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RelOp {
    /// `=`: exact equality.
    Eq,
    /// `==`: field match on strings (§5.6), equality on numbers.
    FieldEq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

impl RelOp {
    /// The operator's spelling in a condition.
    pub fn as_str(self) -> &'static str {
        match self {
            RelOp::Eq => "=",
            RelOp::FieldEq => "==",
            RelOp::Ne => "!=",
            RelOp::Lt => "<",
            RelOp::Le => "<=",
            RelOp::Gt => ">",
            RelOp::Ge => ">=",
        }
    }
}

impl fmt::Display for RelOp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The right-hand side of a relation.
#[derive(Debug, Clone, PartialEq)]
pub enum Operand {
    /// A numeric literal.
    Num(f64),
    /// A string literal (stored without surrounding quotes).
    Str(String),
    /// `$(VAR)`: the current value of another variable.
    Var(String),
}

/// A parsed logic condition.
#[derive(Debug, Clone, PartialEq)]
pub enum Condition {
    /// `VAR op RHS`
    Rel {
        /// Variable on the left.
        var: String,
        /// Operator.
        op: RelOp,
        /// Right-hand side.
        rhs: Operand,
    },
    /// `!(expr)`
    Not(Box<Condition>),
    /// `(a) and (b)`
    And(Box<Condition>, Box<Condition>),
    /// `(a) or (b)`
    Or(Box<Condition>, Box<Condition>),
}

/// Why a condition failed to parse. `fragment` is the piece of text at fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConditionError {
    /// Parentheses do not balance.
    #[error("unbalanced parentheses in `{fragment}`")]
    UnbalancedParens {
        /// Offending text.
        fragment: String,
    },
    /// No operator or connector where a relation was expected.
    #[error("expected a relation `VAR op VALUE` in `{fragment}`")]
    ExpectedRelation {
        /// Offending text.
        fragment: String,
    },
    /// An operand of `and`/`or` is not parenthesised.
    #[error("operands of and/or must be parenthesised: `{fragment}`")]
    UnparenthesisedOperand {
        /// Offending text.
        fragment: String,
    },
    /// The left side of a relation is not a valid variable name.
    #[error("invalid variable name `{fragment}`")]
    InvalidVariable {
        /// Offending text.
        fragment: String,
    },
    /// The right side of a relation is not a number, literal or `$(VAR)`.
    #[error("invalid value `{fragment}`")]
    InvalidValue {
        /// Offending text.
        fragment: String,
    },
    /// A top-level `==` where it is not allowed (mode declarations, §5.6).
    #[error("`==` is not allowed here (use `=`): `{fragment}`")]
    DoubleEqualsNotAllowed {
        /// Offending text.
        fragment: String,
    },
}

impl Condition {
    /// Parses a condition, allowing `==` everywhere.
    pub fn parse(text: &str) -> Result<Condition, ConditionError> {
        Self::parse_with(text, true)
    }

    /// Parses a behaviour `condition =` value: commas are first turned into `=` (the
    /// legacy form `VAR,VAL`, §5.4, quirk §14.5).
    pub fn parse_behavior(text: &str) -> Result<Condition, ConditionError> {
        Self::parse(&text.replace(',', "="))
    }

    /// Parses a condition line of a `set MODE` block: a top-level `==` is rejected.
    pub fn parse_mode(text: &str) -> Result<Condition, ConditionError> {
        Self::parse_with(text, false)
    }

    /// Parses `text`; `allow_double_equals = false` rejects a top-level `==`.
    pub fn parse_with(text: &str, allow_double_equals: bool) -> Result<Condition, ConditionError> {
        let mut s = text.replace('\t', " ");
        s = s.replace(')', ") ");
        s = s.replace('(', " (");
        s = s.replace("$ (", "$(");
        parse_expr(s.trim(), allow_double_equals)
    }

    /// Evaluates the condition against current variable values (§5.6).
    pub fn eval(&self, vars: &dyn VarLookup) -> bool {
        match self {
            Condition::Not(c) => !c.eval(vars),
            Condition::And(a, b) => {
                // Both sides are evaluated, as in the original (no observable effect).
                let l = a.eval(vars);
                let r = b.eval(vars);
                l && r
            }
            Condition::Or(a, b) => {
                let l = a.eval(vars);
                let r = b.eval(vars);
                l || r
            }
            Condition::Rel { var, op, rhs } => {
                let Some(left) = vars.lookup(var) else {
                    return false;
                };
                let right = match rhs {
                    Operand::Num(d) => Value::Double(*d),
                    Operand::Str(s) => Value::Str(s.clone()),
                    Operand::Var(v) => match vars.lookup(v) {
                        Some(val) => val,
                        None => return false,
                    },
                };
                eval_rel(*op, &left, &right)
            }
        }
    }

    /// A copy with every occurrence of `from` replaced by `to` in variable names and
    /// string operands. Contact behaviours use it after configuration to replace
    /// `$[CONTACT]` / `$[contact]` / `$[Contact]` by the contact name (§5.4).
    pub fn substitute(&self, from: &str, to: &str) -> Condition {
        match self {
            Condition::Rel { var, op, rhs } => Condition::Rel {
                var: var.replace(from, to),
                op: *op,
                rhs: match rhs {
                    Operand::Num(d) => Operand::Num(*d),
                    Operand::Str(s) => Operand::Str(s.replace(from, to)),
                    Operand::Var(v) => Operand::Var(v.replace(from, to)),
                },
            },
            Condition::Not(c) => Condition::Not(Box::new(c.substitute(from, to))),
            Condition::And(a, b) => Condition::And(
                Box::new(a.substitute(from, to)),
                Box::new(b.substitute(from, to)),
            ),
            Condition::Or(a, b) => Condition::Or(
                Box::new(a.substitute(from, to)),
                Box::new(b.substitute(from, to)),
            ),
        }
    }

    /// Every variable the condition reads (left sides and `$(VAR)` operands), in order of
    /// first appearance, without duplicates.
    pub fn vars(&self) -> Vec<String> {
        let mut out = Vec::new();
        self.collect_vars(&mut out);
        out
    }

    fn collect_vars(&self, out: &mut Vec<String>) {
        let mut push = |v: &String| {
            if !out.contains(v) {
                out.push(v.clone());
            }
        };
        match self {
            Condition::Rel { var, rhs, .. } => {
                push(var);
                if let Operand::Var(v) = rhs {
                    push(v);
                }
            }
            Condition::Not(c) => c.collect_vars(out),
            Condition::And(a, b) | Condition::Or(a, b) => {
                a.collect_vars(out);
                b.collect_vars(out);
            }
        }
    }
}

impl fmt::Display for Operand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Operand::Num(d) => write!(f, "{d}"),
            Operand::Var(v) => write!(f, "$({v})"),
            Operand::Str(s) => {
                let lower = s.to_ascii_lowercase();
                if s.is_empty()
                    || s.trim() != s
                    || is_number(s)
                    || lower == "and"
                    || lower == "or"
                    || s.len() == 1
                {
                    write!(f, "\"{s}\"")
                } else {
                    f.write_str(s)
                }
            }
        }
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Condition::Rel { var, op, rhs } => write!(f, "{var} {op} {rhs}"),
            Condition::Not(c) => write!(f, "!({c})"),
            Condition::And(a, b) => write!(f, "({a}) and ({b})"),
            Condition::Or(a, b) => write!(f, "({a}) or ({b})"),
        }
    }
}

fn eval_rel(op: RelOp, left: &Value, right: &Value) -> bool {
    match (left, right) {
        (Value::Str(l), Value::Str(r)) => {
            let (l, r) = (strip_quotes_if(l), strip_quotes_if(r));
            match op {
                RelOp::Eq => l == r,
                RelOp::FieldEq => str_field_match(l, r),
                RelOp::Ne => l != r,
                RelOp::Lt => l < r,
                RelOp::Le => l <= r,
                RelOp::Gt => l > r,
                RelOp::Ge => l >= r,
            }
        }
        (Value::Str(l), Value::Double(r)) => match numeric_str(l) {
            Some(l) => eval_num(op, l, *r),
            None => false,
        },
        (Value::Double(l), Value::Str(r)) => match numeric_str(r) {
            Some(r) => eval_num(op, *l, r),
            None => false,
        },
        (Value::Double(l), Value::Double(r)) => eval_num(op, *l, *r),
    }
}

fn strip_quotes_if(s: &str) -> &str {
    if is_quoted(s) {
        strip_quotes(s)
    } else {
        s
    }
}

fn numeric_str(s: &str) -> Option<f64> {
    let s = strip_quotes_if(s);
    if is_number(s) {
        s.trim().parse::<f64>().ok()
    } else {
        None
    }
}

fn eval_num(op: RelOp, l: f64, r: f64) -> bool {
    match op {
        RelOp::Eq | RelOp::FieldEq => l == r,
        RelOp::Ne => l != r,
        RelOp::Lt => l < r,
        RelOp::Le => l <= r,
        RelOp::Gt => l > r,
        RelOp::Ge => l >= r,
    }
}

/// MOOS-IvP's `strFieldMatch` with `:` as separator, reproducing its index-stepping bug
/// (the inner loop advances the long-side index by 1, 2, 3, ...), so a pattern of three or
/// more fields never matches (§5.6, §14.5).
pub fn str_field_match(a: &str, b: &str) -> bool {
    if !a.contains(b) && !b.contains(a) {
        return false;
    }
    let v1: Vec<&str> = a.split(':').map(str::trim).collect();
    let v2: Vec<&str> = b.split(':').map(str::trim).collect();
    let (short, long) = if v1.len() < v2.len() {
        (v1, v2)
    } else {
        (v2, v1)
    };
    let mut j = 0usize;
    while j < long.len() {
        if short[0] == long[j] {
            let mut possible = true;
            for (i, field) in short.iter().enumerate().skip(1) {
                j += i;
                if j >= long.len() || *field != long[j] {
                    possible = false;
                }
            }
            if possible {
                return true;
            }
        }
        j += 1;
    }
    false
}

fn legal_parens(s: &str) -> bool {
    let mut depth: i64 = 0;
    for c in s.bytes() {
        if c == b'(' {
            depth += 1;
        } else if c == b')' {
            depth -= 1;
            if depth < 0 {
                return false;
            }
        }
    }
    depth == 0
}

/// True if `s` is wrapped in one pair of parentheses that close each other.
fn global_parens(s: &str) -> bool {
    let s = s.trim();
    if !legal_parens(s) || s.len() < 2 || !s.starts_with('(') || !s.ends_with(')') {
        return false;
    }
    legal_parens(&s[1..s.len() - 1])
}

fn global_not_parens(s: &str) -> bool {
    let s = s.trim();
    s.len() >= 3 && s.starts_with('!') && global_parens(&s[1..])
}

fn prune_parens(mut s: &str) -> &str {
    s = s.trim();
    while global_parens(s) {
        s = s[1..s.len() - 1].trim();
    }
    s
}

enum Split<'a> {
    And(&'a str, &'a str),
    Or(&'a str, &'a str),
    Rel(&'a str, RelOp, &'a str),
}

/// Finds the first connector at depth 0, exactly as `parseRelation` scans.
fn find_split(s: &str) -> Option<Split<'_>> {
    let b = s.as_bytes();
    let len = b.len();
    let mut depth: i64 = 0;
    let ci = |from: usize, pat: &[u8]| -> bool {
        from + pat.len() <= len && b[from..from + pat.len()].eq_ignore_ascii_case(pat)
    };
    let cs = |from: usize, pat: &[u8]| -> bool {
        from + pat.len() <= len && &b[from..from + pat.len()] == pat
    };
    for i in 0..len {
        match b[i] {
            b'(' => depth += 1,
            b')' => depth -= 1,
            _ => {}
        }
        if depth != 0 {
            continue;
        }
        // Slicing below happens at ASCII bytes, hence on char boundaries.
        if i != 0 && len - i >= 3 && ci(i - 1, b" or ") {
            return Some(Split::Or(&s[..i], &s[i + 2..]));
        }
        if i != 0 && len - i >= 4 && ci(i - 1, b" and") {
            return Some(Split::And(&s[..i], &s[i + 3..]));
        }
        let ops: [(&[u8], RelOp); 7] = [
            (b"==", RelOp::FieldEq),
            (b"=", RelOp::Eq),
            (b"!=", RelOp::Ne),
            (b">=", RelOp::Ge),
            (b"<=", RelOp::Le),
            (b">", RelOp::Gt),
            (b"<", RelOp::Lt),
        ];
        for (pat, op) in ops {
            if cs(i, pat) {
                return Some(Split::Rel(&s[..i], op, &s[i + pat.len()..]));
            }
        }
    }
    None
}

fn parse_expr(s: &str, allow_double_equals: bool) -> Result<Condition, ConditionError> {
    let s = s.trim();
    if !legal_parens(s) {
        return Err(ConditionError::UnbalancedParens {
            fragment: s.to_string(),
        });
    }
    let s = prune_parens(s);
    if let Some(rest) = s.strip_prefix('!') {
        if global_parens(rest) {
            return Ok(Condition::Not(Box::new(parse_expr(rest, true)?)));
        }
    }
    let check_operand = |x: &str| -> Result<(), ConditionError> {
        if global_parens(x) || global_not_parens(x) {
            Ok(())
        } else {
            Err(ConditionError::UnparenthesisedOperand {
                fragment: x.trim().to_string(),
            })
        }
    };
    match find_split(s) {
        None => Err(ConditionError::ExpectedRelation {
            fragment: s.to_string(),
        }),
        Some(Split::And(l, r)) => {
            check_operand(l)?;
            check_operand(r)?;
            Ok(Condition::And(
                Box::new(parse_expr(l, true)?),
                Box::new(parse_expr(r, true)?),
            ))
        }
        Some(Split::Or(l, r)) => {
            check_operand(l)?;
            check_operand(r)?;
            Ok(Condition::Or(
                Box::new(parse_expr(l, true)?),
                Box::new(parse_expr(r, true)?),
            ))
        }
        Some(Split::Rel(l, op, r)) => {
            if op == RelOp::FieldEq && !allow_double_equals {
                return Err(ConditionError::DoubleEqualsNotAllowed {
                    fragment: s.to_string(),
                });
            }
            let var = l.trim();
            if !is_valid_variable(var) {
                return Err(ConditionError::InvalidVariable {
                    fragment: var.to_string(),
                });
            }
            let rhs = parse_operand(r.trim())?;
            Ok(Condition::Rel {
                var: var.to_string(),
                op,
                rhs,
            })
        }
    }
}

const BANNED: &[char] = &['"', '>', '<', '=', '!', '(', ')'];

fn is_valid_variable(s: &str) -> bool {
    !s.is_empty()
        && !s.contains(BANNED)
        && !s.eq_ignore_ascii_case("and")
        && !s.eq_ignore_ascii_case("or")
}

fn parse_operand(s: &str) -> Result<Operand, ConditionError> {
    if let Some(rest) = s.strip_prefix('$') {
        if s.len() >= 3 && global_parens(rest) {
            let rest = rest.trim();
            let inner = rest[1..rest.len() - 1].trim();
            if is_valid_variable(inner) {
                return Ok(Operand::Var(inner.to_string()));
            }
        }
    }
    if is_number(s) {
        if let Ok(d) = s.parse::<f64>() {
            return Ok(Operand::Num(d));
        }
    }
    let invalid = || ConditionError::InvalidValue {
        fragment: s.to_string(),
    };
    if s.is_empty() {
        return Err(invalid());
    }
    if s.len() > 1 && (s.eq_ignore_ascii_case("and") || s.eq_ignore_ascii_case("or")) {
        return Err(invalid());
    }
    let inner = if is_quoted(s) { &s[1..s.len() - 1] } else { s };
    if inner.contains(BANNED) || (s.len() == 1 && s.contains(BANNED)) {
        return Err(invalid());
    }
    Ok(Operand::Str(inner.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;

    fn vars(pairs: &[(&str, Value)]) -> HashMap<String, Value> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }
    fn s(v: &str) -> Value {
        Value::Str(v.into())
    }

    #[test]
    fn simple_relations() {
        let c = Condition::parse("DEPLOY = true").unwrap();
        assert_eq!(
            c,
            Condition::Rel {
                var: "DEPLOY".into(),
                op: RelOp::Eq,
                rhs: Operand::Str("true".into())
            }
        );
        let c = Condition::parse("MODE==LOITERING").unwrap();
        assert!(matches!(
            c,
            Condition::Rel {
                op: RelOp::FieldEq,
                ..
            }
        ));
        let c = Condition::parse("X >= -2.5").unwrap();
        assert_eq!(
            c,
            Condition::Rel {
                var: "X".into(),
                op: RelOp::Ge,
                rhs: Operand::Num(-2.5)
            }
        );
        let c = Condition::parse("A != $(B)").unwrap();
        assert!(matches!(c, Condition::Rel { rhs: Operand::Var(ref v), .. } if v == "B"));
    }

    #[test]
    fn connectors_need_parens() {
        assert!(Condition::parse("(LOITER = true) and (RETURN != true)").is_ok());
        assert!(Condition::parse("((A=1) and (B=2)) and (C=3)").is_ok());
        assert!(Condition::parse("(A=1) AND (B=2)").is_ok());
        assert!(Condition::parse("!(A=1) or (B=2)").is_ok());
        assert!(matches!(
            Condition::parse("A=1 or B=2"),
            Err(ConditionError::InvalidValue { .. })
        ));
        assert!(matches!(
            Condition::parse("(A=1) and (B=2) and (C=3)"),
            Err(ConditionError::UnparenthesisedOperand { .. })
        ));
        assert!(matches!(
            Condition::parse("(A=1"),
            Err(ConditionError::UnbalancedParens { .. })
        ));
        assert!(matches!(
            Condition::parse("JUSTAVAR"),
            Err(ConditionError::ExpectedRelation { .. })
        ));
    }

    #[test]
    fn unknown_variable_is_false_even_for_ne() {
        let v = vars(&[]);
        assert!(!Condition::parse("X != true").unwrap().eval(&v));
        assert!(!Condition::parse("X = true").unwrap().eval(&v));
        assert!(Condition::parse("!(X = true)").unwrap().eval(&v));
        let v = vars(&[("X", s("false"))]);
        assert!(Condition::parse("X != true").unwrap().eval(&v));
    }

    #[test]
    fn typed_comparisons() {
        let v = vars(&[
            ("N", Value::Double(3.0)),
            ("S", s("4")),
            ("T", s("abc")),
            ("D", s("TRUE")),
        ]);
        let t = |c: &str| Condition::parse(c).unwrap().eval(&v);
        assert!(t("N = 3"));
        assert!(t("N == 3"));
        assert!(t("N < 3.5"));
        assert!(!t("N > 3"));
        assert!(t("S > 3")); // numeric string vs number
        assert!(!t("T > 3")); // non-numeric string vs number: false
        assert!(t("N < $(S)"));
        assert!(t("T < abd"));
        assert!(!t("D = true")); // case-sensitive
        assert!(t("T = \"abc\""));
        assert!(!t("N = $(MISSING)"));
    }

    #[test]
    fn field_match_and_its_quirk() {
        assert!(str_field_match("ACTIVE:LOITERING", "LOITERING"));
        assert!(str_field_match("ACTIVE:LOITERING", "ACTIVE"));
        assert!(str_field_match("ACTIVE:LOITERING", "ACTIVE:LOITERING"));
        assert!(!str_field_match("ACTIVE:LOITERING", "LOITER"));
        assert!(!str_field_match(
            "ACTIVE:SURVEYING:LEG1",
            "ACTIVE:SURVEYING:LEG1"
        ));
        assert!(str_field_match("ACTIVE:SURVEYING:LEG1", "SURVEYING:LEG1"));
        let v = vars(&[("MODE", s("ACTIVE:LOITERING"))]);
        assert!(Condition::parse("MODE == LOITERING").unwrap().eval(&v));
        assert!(!Condition::parse("MODE = LOITERING").unwrap().eval(&v));
    }

    #[test]
    fn behavior_comma_quirk_and_mode_double_equals() {
        let c = Condition::parse_behavior("DEPLOY,true").unwrap();
        assert_eq!(c, Condition::parse("DEPLOY=true").unwrap());
        assert!(matches!(
            Condition::parse_mode("MODE == ACTIVE"),
            Err(ConditionError::DoubleEqualsNotAllowed { .. })
        ));
        assert!(Condition::parse_mode("(A == 1) and (B = 2)").is_ok());
    }

    #[test]
    fn substitute_contact_macro() {
        let c = Condition::parse("(AVOID_$[CONTACT] = true) and (TARGET = $[contact])").unwrap();
        let c = c
            .substitute("$[CONTACT]", "GILDA")
            .substitute("$[contact]", "gilda");
        assert_eq!(c.to_string(), "(AVOID_GILDA = true) and (TARGET = gilda)");
    }

    #[test]
    fn vars_listed_once() {
        let c = Condition::parse("((A=1) or (B=$(A))) and (!(C < $(D)))").unwrap();
        assert_eq!(c.vars(), vec!["A", "B", "C", "D"]);
    }

    fn arb_var() -> impl Strategy<Value = String> {
        "[A-Z][A-Z0-9_]{0,6}".prop_filter("and/or are not variables", |v| {
            !v.eq_ignore_ascii_case("and") && !v.eq_ignore_ascii_case("or")
        })
    }
    fn arb_operand() -> impl Strategy<Value = Operand> {
        prop_oneof![
            (-1.0e6f64..1.0e6).prop_map(Operand::Num),
            " ?[A-Za-z0-9_:.\\-]{1,8}( [a-z]{1,4})? ?".prop_map(Operand::Str),
            arb_var().prop_map(Operand::Var),
        ]
    }
    fn arb_op() -> impl Strategy<Value = RelOp> {
        prop_oneof![
            Just(RelOp::Eq),
            Just(RelOp::FieldEq),
            Just(RelOp::Ne),
            Just(RelOp::Lt),
            Just(RelOp::Le),
            Just(RelOp::Gt),
            Just(RelOp::Ge),
        ]
    }
    fn arb_cond() -> impl Strategy<Value = Condition> {
        let leaf = (arb_var(), arb_op(), arb_operand()).prop_map(|(var, op, rhs)| Condition::Rel {
            var,
            op,
            rhs,
        });
        leaf.prop_recursive(4, 16, 2, |inner| {
            prop_oneof![
                inner.clone().prop_map(|c| Condition::Not(Box::new(c))),
                (inner.clone(), inner.clone())
                    .prop_map(|(a, b)| Condition::And(Box::new(a), Box::new(b))),
                (inner.clone(), inner).prop_map(|(a, b)| Condition::Or(Box::new(a), Box::new(b))),
            ]
        })
    }

    proptest! {
        #[test]
        fn parse_never_panics(s in "\\PC{0,60}") {
            let _ = Condition::parse(&s);
            let _ = Condition::parse_mode(&s);
            let _ = Condition::parse_behavior(&s);
        }

        #[test]
        fn parse_never_panics_on_condition_like_text(s in "[()!=<> andorAB01\"$\t]{0,40}") {
            if let Ok(c) = Condition::parse(&s) {
                let _ = c.eval(&HashMap::<String, Value>::new());
            }
        }

        #[test]
        fn parsed_text_round_trips(s in "[()! =<>a-dAB01.:\"$\t-]{0,40}|[A-Z]{1,3} ?[=<>!]{1,2} ?[ -~]{1,12}") {
            if let Ok(c) = Condition::parse(&s) {
                let text = c.to_string();
                prop_assert_eq!(Condition::parse(&text), Ok(c), "from {:?} via {:?}", s, text);
            }
        }

        #[test]
        fn display_round_trips(c in arb_cond()) {
            let text = c.to_string();
            let back = Condition::parse(&text);
            prop_assert_eq!(back, Ok(c), "text: {}", text);
        }
    }
}
