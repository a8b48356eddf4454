//! The helm engine: pHelmIvP's configuration, mail handling, iterate loop, behaviour set
//! and output posts (spec §4, §6, §7), plus a replay harness for reference traces.
//!
//! * [`config`]: `ProcessConfig = pHelmIvP` → [`HelmConfig`] (§4.1).
//! * [`engine`]: [`Helm`] with `new` / `startup` / `tick` (§4.2–§4.12).
//! * [`behavior_set`]: run-state machine, updates, durations, spawning (§4.7, §7).
//! * [`posts`]: posts, dedup, life events (§4.8, §4.10).
//! * [`ledger`]: the contact ledger fed by `NODE_REPORT`s (§4.13).
//! * [`replay`]: `t VAR=VAL` scripts and reference-trace replay with match rates.

pub mod behavior_set;
pub mod config;
#[allow(clippy::module_inception)]
pub mod engine;
pub mod ledger;
pub mod posts;
pub mod register;
pub mod replay;
pub mod timing;

pub use config::HelmConfig;
pub use engine::{desired_var, Helm};
pub use ledger::{ContactLedger, ContactRecord};
pub use posts::{LifeEvent, LifeKind, Post};
pub use timing::{NoClock, TickClock};

use crate::behaviors::RunState;
use crate::logic::Value;

/// One piece of mail delivered to the helm (a MOOS message).
#[derive(Debug, Clone, PartialEq)]
pub struct Mail {
    /// Variable name.
    pub var: String,
    /// Value.
    pub value: Value,
    /// Posting application (`pHelmIvP` for the helm's own posts coming back).
    pub src: String,
    /// Source auxiliary (`HELM_VAR_INIT` marks an echo of an `initialize` post).
    pub src_aux: String,
    /// Message time, seconds.
    pub time: f64,
}

impl Mail {
    /// Mail from another application.
    pub fn new(var: &str, value: impl Into<Value>, time: f64) -> Mail {
        Mail {
            var: var.to_string(),
            value: value.into(),
            src: "other".to_string(),
            src_aux: String::new(),
            time,
        }
    }
}

/// Helm states (§4.9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HelmState {
    /// Enabled without control.
    #[default]
    Park,
    /// Enabled with control: deciding.
    Drive,
    /// Standby helm waiting.
    Standby,
    /// Disabled.
    Disabled,
    /// Bad configuration: never decides.
    Malconfig,
}

impl HelmState {
    /// The `IVPHELM_STATE` text.
    pub fn as_str(self) -> &'static str {
        match self {
            HelmState::Park => "PARK",
            HelmState::Drive => "DRIVE",
            HelmState::Standby => "STANDBY",
            HelmState::Disabled => "DISABLED",
            HelmState::Malconfig => "MALCONFIG",
        }
    }
}

/// The decision of one iteration: a value per decided variable (problem-domain order).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Decision {
    /// `(variable, value)` pairs.
    pub values: Vec<(String, f64)>,
}

impl Decision {
    /// The value of `var`, if decided.
    pub fn get(&self, var: &str) -> Option<f64> {
        self.values.iter().find(|(n, _)| n == var).map(|(_, v)| *v)
    }
    /// Course/heading, degrees.
    pub fn heading(&self) -> Option<f64> {
        self.get("course")
    }
    /// Speed, m/s.
    pub fn speed(&self) -> Option<f64> {
        self.get("speed")
    }
    /// Depth, m.
    pub fn depth(&self) -> Option<f64> {
        self.get("depth")
    }
}

/// Per-behaviour report of one iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct BehaviorReport {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: String,
    /// State after this iteration.
    pub state: RunState,
    /// Priority weight.
    pub pwt: f64,
    /// Pieces of the function produced (0 if none).
    pub pieces: usize,
    /// Update summary `good/total`.
    pub updates: String,
}

/// Everything one tick produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Output {
    /// Posts in order.
    pub posts: Vec<Post>,
    /// The decision, when one was posted.
    pub decision: Option<Decision>,
    /// Helm state.
    pub state: HelmState,
    /// Current all-stop reason (`None` when clear or in the grace iteration).
    pub allstop: Option<String>,
    /// Per-behaviour reports (deciding iterations).
    pub reports: Vec<BehaviorReport>,
    /// Iteration number if this tick decided.
    pub iteration: Option<u64>,
    /// A behaviour stalled the iteration for this many seconds (BHV_TestFailure
    /// `burn`/`hang`, §8.22): the caller should hold the helm's next tick back.
    pub stall: Option<f64>,
    /// The helm aborted (BHV_TestFailure `crash`): it posts nothing from now on.
    pub aborted: bool,
}

/// Errors building a helm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// pHelmIvP configuration problem (the reference goes MALCONFIG).
    #[error("helm configuration: {0}")]
    Config(String),
    /// A behaviour could not be built (MALCONFIG in the reference).
    #[error("behavior {kind} at line {line}: {msg}")]
    Behavior {
        /// Declaration line.
        line: usize,
        /// Type.
        kind: String,
        /// What is wrong.
        msg: String,
    },
    /// A mission file could not be parsed.
    #[error("mission: {0}")]
    Mission(#[from] crate::mission::Error),
}
