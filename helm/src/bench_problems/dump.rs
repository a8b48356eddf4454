//! Reader for the reference solver's problem dumps (`shared/bench/PROBLEMS.md` §6).
//!
//! The dumps list, per synthetic problem, every function's pieces (before the priority
//! weight is applied) and the reference solver's optimum and decision. Tests and the
//! benchmark use them as ground truth; the files themselves stay in `shared/` and are
//! never copied into the project.

use std::fmt;

use crate::ivp::{Domain, IvpFunction, Piece};

/// One dumped problem.
#[derive(Debug, Clone)]
pub struct DumpedProblem {
    /// Configuration name, e.g. `2D_zaic_k2`.
    pub config: String,
    /// Problem number within the configuration.
    pub index: u32,
    /// The generator seed.
    pub seed: u64,
    /// The problem domain.
    pub domain: Domain,
    /// The functions, with their priority weights set and coefficients unweighted.
    pub functions: Vec<IvpFunction>,
    /// The reference optimum.
    pub value: f64,
    /// The reference decision as (variable, native value).
    pub decision: Vec<(String, f64)>,
}

/// A line of a dump that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpError {
    /// 1-based line number.
    pub line: usize,
    /// What was expected there.
    pub msg: String,
}

impl fmt::Display for DumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.msg)
    }
}

impl std::error::Error for DumpError {}

/// Parses a whole dump file.
pub fn parse_dump(text: &str) -> Result<Vec<DumpedProblem>, DumpError> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let err = |line: usize, msg: &str| DumpError {
        line,
        msg: msg.to_string(),
    };
    while let Some((ln, line)) = lines.next() {
        if line.is_empty() {
            continue;
        }
        let head: Vec<&str> = line.split_whitespace().collect();
        if head.len() < 4 || head[0] != "problem" {
            return Err(err(ln, "expected `problem <config> <p> seed=<s> ...`"));
        }
        let index = head[2]
            .parse()
            .map_err(|_| err(ln, "problem number is not an integer"))?;
        let seed = key(head[3], "seed")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| err(ln, "expected seed=<integer>"))?;
        let (ln, dline) = lines.next().ok_or_else(|| err(ln, "missing domain line"))?;
        let domain: Domain = dline
            .strip_prefix("domain ")
            .ok_or_else(|| err(ln, "expected `domain ...`"))?
            .parse()
            .map_err(|e| err(ln, &format!("bad domain: {e}")))?;
        let dim = domain.len();
        let mut functions = Vec::new();
        loop {
            let (ln, l) = lines
                .next()
                .ok_or_else(|| err(ln, "missing solution line"))?;
            let words: Vec<&str> = l.split_whitespace().collect();
            match words.first() {
                Some(&"function") => {
                    let field = |name: &str| {
                        words
                            .iter()
                            .find_map(|w| key(w, name))
                            .ok_or_else(|| err(ln, &format!("expected {name}=")))
                    };
                    let pwt: f64 = field("pwt")?
                        .parse()
                        .map_err(|_| err(ln, "pwt is not a number"))?;
                    let n: usize = field("pieces")?
                        .parse()
                        .map_err(|_| err(ln, "pieces is not a count"))?;
                    let mut pieces = Vec::with_capacity(n);
                    for _ in 0..n {
                        let (pl, p) = lines.next().ok_or_else(|| err(ln, "missing piece line"))?;
                        pieces.push(parse_piece(p, dim).ok_or_else(|| {
                            err(
                                pl,
                                &format!(
                                    "expected {} bounds and {} coefficients",
                                    2 * dim,
                                    dim + 1
                                ),
                            )
                        })?);
                    }
                    let mut f = IvpFunction::new(domain.clone(), pieces)
                        .map_err(|e| err(ln, &e.to_string()))?;
                    f.set_pwt(pwt);
                    functions.push(f);
                }
                Some(&"solution") => {
                    let value = words
                        .get(1)
                        .and_then(|w| key(w, "value"))
                        .and_then(|v| v.parse().ok())
                        .ok_or_else(|| err(ln, "expected value=<number>"))?;
                    let mut decision = Vec::new();
                    for w in &words[2..] {
                        let (k, v) = w
                            .split_once('=')
                            .ok_or_else(|| err(ln, "expected var=value"))?;
                        let v: f64 = v
                            .parse()
                            .map_err(|_| err(ln, "decision value is not a number"))?;
                        decision.push((k.to_string(), v));
                    }
                    out.push(DumpedProblem {
                        config: head[1].to_string(),
                        index,
                        seed,
                        domain,
                        functions,
                        value,
                        decision,
                    });
                    break;
                }
                _ => return Err(err(ln, "expected `function ...` or `solution ...`")),
            }
        }
    }
    Ok(out)
}

fn key<'a>(word: &'a str, name: &str) -> Option<&'a str> {
    word.strip_prefix(name)?.strip_prefix('=')
}

fn parse_piece(line: &str, dim: usize) -> Option<Piece> {
    let w: Vec<&str> = line.split_whitespace().collect();
    if w.len() != 3 * dim + 1 {
        return None;
    }
    let mut lo = Vec::with_capacity(dim);
    let mut hi = Vec::with_capacity(dim);
    for d in 0..dim {
        lo.push(w[2 * d].parse().ok()?);
        hi.push(w[2 * d + 1].parse().ok()?);
    }
    let nums: Option<Vec<f64>> = w[2 * dim..].iter().map(|s| s.parse().ok()).collect();
    let mut nums = nums?;
    let intercept = nums.pop()?;
    Some(Piece::new(lo, hi, nums, intercept))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "problem 1D_x 0 seed=7 k=1
domain x:0:9:10
function 0 pwt=3 pieces=2 dim=1
0 4 2 0
5 9 -2 18
solution value=24 x=4
";

    #[test]
    fn parses_a_small_dump() {
        let p = parse_dump(SAMPLE).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].functions[0].len(), 2);
        assert_eq!(p[0].functions[0].pwt(), 3.0);
        assert_eq!(p[0].value, 24.0);
        assert_eq!(p[0].decision, vec![("x".to_string(), 4.0)]);
    }

    #[test]
    fn reports_the_line_at_fault() {
        let bad = SAMPLE.replace("5 9 -2 18", "5 9 -2");
        assert_eq!(parse_dump(&bad).unwrap_err().line, 5);
        let bad = SAMPLE.replace("seed=7", "seed=x");
        assert_eq!(parse_dump(&bad).unwrap_err().line, 1);
    }

    proptest::proptest! {
        #[test]
        fn never_panics(s in "(problem|domain|function|solution|[0-9 .=a-z:\n-]){0,200}") {
            let _ = parse_dump(&s);
        }
    }
}
