//! Mission files: `.bhv` behaviour files, the nsplug preprocessor and `.moos` files
//! (spec §5.1–§5.4, §5.8, §5.9, §6.1).
//!
//! The parsers work on `&str` and are pure; the `*_file` front ends are the only
//! functions that read files.

pub mod bhv;
pub mod error;
pub mod nsplug;

pub use bhv::{
    parse_bhv, parse_bhv_file, BehaviorSpec, GenericParams, InitVar, MissionSpec, Param,
};
pub use error::{Error, ErrorKind};
