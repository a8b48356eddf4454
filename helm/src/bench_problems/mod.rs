//! The synthetic IvP problems of `shared/bench/PROBLEMS.md`, shared by the benchmark,
//! the fixture tests and the builder tests.
//!
//! * [`dump`]: reads the reference solver's problem dumps (ground truth).

pub mod dump;
