//! Test harness for behaviour unit tests: builds a behaviour from `.bhv`-style lines,
//! runs its `on_run_state` once against given nav values, or drives it through the
//! engine's run-state machine (§4.7) step by step in simulated time.

use super::{build_behavior, Behavior, BehaviorCore, BhvCtx, RunState};
use crate::engine::behavior_set::{produce, Slot};
use crate::engine::ContactLedger;
use crate::ivp::{Domain, IvpFunction};
use crate::logic::{InfoBuffer, Value};

/// Ownship nav and extra variables for one step.
#[derive(Debug, Clone, Default)]
pub struct Nav {
    /// `NAV_X`, `NAV_Y`.
    pub pos: Option<(f64, f64)>,
    /// `NAV_HEADING`.
    pub heading: Option<f64>,
    /// `NAV_SPEED`.
    pub speed: Option<f64>,
    /// `NAV_DEPTH`.
    pub depth: Option<f64>,
    /// Other variables.
    pub vars: Vec<(String, Value)>,
}

impl Nav {
    /// Position, heading and speed.
    pub fn at(x: f64, y: f64, heading: f64, speed: f64) -> Nav {
        Nav {
            pos: Some((x, y)),
            heading: Some(heading),
            speed: Some(speed),
            ..Nav::default()
        }
    }
    /// With depth.
    pub fn depth(mut self, d: f64) -> Nav {
        self.depth = Some(d);
        self
    }
    /// With another variable.
    pub fn var(mut self, name: &str, v: impl Into<Value>) -> Nav {
        self.vars.push((name.to_string(), v.into()));
        self
    }
    /// Writes the values into `info` at time `t`.
    pub fn apply(&self, info: &mut InfoBuffer, t: f64) {
        info.set_time(t);
        if let Some((x, y)) = self.pos {
            info.set_double("NAV_X", x, t);
            info.set_double("NAV_Y", y, t);
        }
        if let Some(h) = self.heading {
            info.set_double("NAV_HEADING", h, t);
        }
        if let Some(v) = self.speed {
            info.set_double("NAV_SPEED", v, t);
        }
        if let Some(d) = self.depth {
            info.set_double("NAV_DEPTH", d, t);
        }
        for (k, v) in &self.vars {
            info.set_value(k, v, t);
        }
    }
}

/// Builds `kind` over the domain `dom` (e.g. `course:0:359:360 speed:0:4:41`) with
/// ownship `abe`, name `b` unless the lines name it, then `lines`.
pub fn bhv(kind: &str, dom: &str, lines: &[(&str, &str)]) -> (Box<dyn Behavior>, BehaviorCore) {
    let d: Domain = dom.parse().expect("test domain");
    let mut all: Vec<(&str, &str)> = vec![("name", "b")];
    all.extend_from_slice(lines);
    build_behavior(kind, &d, "abe", all).expect("test behaviour builds")
}

/// Calls `on_run_state` once with `nav` at time 0; returns the function and the posts
/// (taken out of the core).
pub fn run_once(
    b: &mut Box<dyn Behavior>,
    core: &mut BehaviorCore,
    nav: &Nav,
) -> (Option<IvpFunction>, Vec<(String, Value)>) {
    let mut info = InfoBuffer::new(0.0);
    nav.apply(&mut info, 0.0);
    let ledger = ContactLedger::new();
    let dom = core.domain.clone();
    let ctx = BhvCtx {
        info: &info,
        helm_domain: &dom,
        now: 0.0,
        iteration: 1,
        contacts: &ledger,
    };
    let f = b.on_run_state(core, &ctx);
    let posts = std::mem::take(&mut core.posts)
        .into_iter()
        .map(|p| (p.var, p.value))
        .collect();
    (f, posts)
}

/// A behaviour driven through the engine's run-state machine.
pub struct Driver {
    /// The behaviour and its core.
    pub slot: Slot,
    /// The InfoBuffer it reads.
    pub info: InfoBuffer,
    domain: Domain,
    ledger: ContactLedger,
    iter: u64,
}

/// What one [`Driver::step`] produced.
#[derive(Debug)]
pub struct StepOut {
    /// State after the step.
    pub state: RunState,
    /// The function, if one was produced this step.
    pub f: Option<IvpFunction>,
    /// Posts of this step, `BHV_STATUS` left out.
    pub posts: Vec<(String, Value)>,
}

impl StepOut {
    /// The last value posted to `var`.
    pub fn last(&self, var: &str) -> Option<&Value> {
        self.posts
            .iter()
            .rev()
            .find(|(v, _)| v == var)
            .map(|(_, x)| x)
    }
    /// Number of posts to `var`.
    pub fn count(&self, var: &str) -> usize {
        self.posts.iter().filter(|(v, _)| v == var).count()
    }
}

impl Driver {
    /// A driver for `kind` (see [`bhv`]).
    pub fn new(kind: &str, dom: &str, lines: &[(&str, &str)]) -> Driver {
        let (bhv, core) = bhv(kind, dom, lines);
        Driver {
            domain: core.domain.clone(),
            slot: Slot {
                bhv,
                core,
                last_fn: None,
                seed: String::new(),
            },
            info: InfoBuffer::new(0.0),
            ledger: ContactLedger::new(),
            iter: 0,
        }
    }

    /// One helm iteration at time `t` after applying `nav`; the behaviour's posts are
    /// written back into the InfoBuffer, as the helm does after the iteration.
    pub fn step(&mut self, t: f64, nav: &Nav) -> StepOut {
        nav.apply(&mut self.info, t);
        self.iter += 1;
        let ctx = BhvCtx {
            info: &self.info,
            helm_domain: &self.domain,
            now: t,
            iteration: self.iter,
            contacts: &self.ledger,
        };
        let mut upd = Vec::new();
        let produced = produce(&mut self.slot, &ctx, t, &mut upd);
        let f = if produced {
            self.slot.last_fn.clone()
        } else {
            None
        };
        let posts: Vec<(String, Value)> = std::mem::take(&mut self.slot.core.posts)
            .into_iter()
            .filter(|p| p.var != "BHV_STATUS")
            .map(|p| (p.var, p.value))
            .collect();
        for (k, v) in &posts {
            self.info.set_value(k, v, t);
        }
        self.info.clear_delta_vectors();
        StepOut {
            state: self.slot.core.state,
            f,
            posts,
        }
    }
}

/// The best point of a 2-D (course, speed) function by brute force: `(course index,
/// speed index)`.
pub fn argmax2(f: &IvpFunction) -> (u32, u32) {
    let d = f.domain();
    let mut best = (0, 0, f64::NEG_INFINITY);
    for a in 0..d.dim(0).points() {
        for b in 0..d.dim(1).points() {
            let v = f.eval(&[a, b]).unwrap_or(f64::NEG_INFINITY);
            if v > best.2 {
                best = (a, b, v);
            }
        }
    }
    (best.0, best.1)
}

/// The best index of a 1-D function by brute force.
pub fn argmax1(f: &IvpFunction) -> u32 {
    let d = f.domain();
    let mut best = (0, f64::NEG_INFINITY);
    for a in 0..d.dim(0).points() {
        let v = f.eval(&[a]).unwrap_or(f64::NEG_INFINITY);
        if v > best.1 {
            best = (a, v);
        }
    }
    best.0
}
