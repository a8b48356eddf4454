//! backseat-helm: a reimplementation of the MOOS-IvP IvP Helm.
//!
//! The helm is pure and deterministic: it performs no IO and reads no clock;
//! time is an input. Modules mirror MOOS-IvP's libraries:
//!
//! * [`ivp`]: decision domains and piecewise-linear IvP functions (`lib_ivpcore`).
//! * [`solver`]: the exact branch-and-bound IvP solver (`lib_ivpsolve`).
//! * [`build`]: builders that turn preferences into IvP functions (`lib_ivpbuild`).
//! * [`bench_problems`]: the synthetic problems of `shared/bench/PROBLEMS.md`.
//! * [`mission`]: `.bhv`/`.moos` parsing and the nsplug preprocessor (spec §5).
//! * [`logic`]: conditions, InfoBuffer, flags, modes, updates and macros (spec §4.4, §5.5–§7.1).
//! * [`behaviors`]: the Behavior trait, generic behaviour state and Waypoint/Constant* (spec §5.4, §8).
//! * [`engine`]: the helm engine (pHelmIvP: config, iterate, behaviour set, posts, replay; spec §4, §7).
//! * [`contacts`]: CPA geometry, filters, the contact and obstacle manager cores (spec §8.6–§8.8, §10).
//! * [`geometry`]: angles, shapes, their string formats and NODE_REPORT (`lib_geometry`).
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod behaviors;
pub mod bench_problems;
pub mod build;
pub mod contacts;
pub mod engine;
pub mod geometry;
pub mod ivp;
pub mod logic;
pub mod mission;
pub mod solver;
