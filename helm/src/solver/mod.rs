//! The IvP solver: the exact global argmax of a weighted sum of IvP functions
//! (spec §2, MOOS-IvP `lib_ivpsolve`).
//!
//! [`Solver`] holds reusable scratch space; [`problem_domain`] applies the helm's rule
//! for which variables a problem decides (§2.1).

mod branch_and_bound;

pub use branch_and_bound::{Solution, Solver, Stats};

use crate::ivp::{Domain, IvpFunction};

/// Why a problem could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// There is nothing to solve.
    #[error("no IvP functions to solve")]
    NoFunctions,
    /// The problem domain is empty or too large.
    #[error("a problem domain needs 1 to 16 dimensions, not {0}")]
    BadDomain(usize),
    /// A function uses a variable the problem domain lacks.
    #[error("DomainVar {0} not recognized")]
    UnknownVariable(String),
    /// A function's variable differs in range or resolution from the problem's.
    #[error("variable {0} differs in range or resolution from the helm domain")]
    DomainMismatch(String),
    /// A function has no pieces.
    #[error("function {0} has no pieces")]
    EmptyFunction(usize),
    /// A function has a NaN coefficient or weight.
    #[error("function {0} contains NaN")]
    NotANumber(usize),
    /// The functions' pieces leave every point uncovered by some function.
    #[error("the functions have no point in common")]
    NoSolution,
}

/// The domain of a problem over `functions` within `helm`: the helm domain itself when
/// the functions use all its variables, otherwise just the used variables in the order
/// they are first met (functions in the order given, each in its own dimension order).
pub fn problem_domain(helm: &Domain, functions: &[&IvpFunction]) -> Result<Domain, SolveError> {
    let mut used = Domain::new();
    for f in functions {
        for d in f.domain().dims() {
            if helm.get(d.name()).is_none() {
                return Err(SolveError::UnknownVariable(d.name().to_string()));
            }
            if used.get(d.name()).is_none() {
                // A name not yet in `used` cannot be a duplicate.
                let _ = used.push(d.clone());
            }
        }
    }
    if used.len() == helm.len() {
        Ok(helm.clone())
    } else {
        Ok(used)
    }
}
