//! The synthetic IvP problems of `shared/bench/PROBLEMS.md`, shared by the benchmark,
//! the fixture tests and the builder tests.
//!
//! * [`dump`]: reads the reference solver's problem dumps (ground truth).
//! * [`generator`]: builds the problems themselves, exactly as the reference does.

pub mod dump;
pub mod generator;
