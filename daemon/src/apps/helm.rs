//! pHelmIvP on the bus (spec §4): [`HelmApp`] over any [`HelmCore`] (the helm engine,
//! [`super::engine_helm`], or [`ScriptedHelm`], a fixed `DESIRED_HEADING/SPEED` schedule
//! used to exercise the loop without a helm).

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use backseat_helm::logic::Value as HValue;
use backseat_helm::mission::{MissionSpec, ProcessConfig};

use super::{post_many, App, AppIo};
use crate::bus::{Client, Value, Var};
use crate::clock::Timestamp;

/// Makes a helm for a vehicle from its pHelmIvP block and parsed behaviours.
pub type HelmFactory =
    Arc<dyn Fn(HelmSetup<'_>) -> Result<Box<dyn HelmCore>, String> + Send + Sync>;

/// What a [`HelmFactory`] gets.
pub struct HelmSetup<'a> {
    /// Vehicle (community) name: the helm's ownship.
    pub community: &'a str,
    /// The pHelmIvP block.
    pub block: &'a ProcessConfig,
    /// The behaviour files, parsed and merged.
    pub mission: MissionSpec,
    /// Seed for any randomness.
    pub seed: u64,
}

/// A [`HelmFactory`] that always fails with `msg` (for builds without a helm engine).
pub fn no_helm(msg: &'static str) -> HelmFactory {
    Arc::new(move |_| Err(msg.to_string()))
}

/// A [`HelmFactory`] of [`ScriptedHelm`]s with the given legs.
pub fn scripted_helm(legs: Vec<(f64, f64, f64)>) -> HelmFactory {
    Arc::new(move |_| Ok(Box::new(ScriptedHelm::new(legs.clone())) as Box<dyn HelmCore>))
}

/// One post a helm makes.
#[derive(Debug, Clone, PartialEq)]
pub struct HelmPost {
    /// Variable.
    pub var: String,
    /// Value.
    pub value: HValue,
    /// Source auxiliary (`HELM_VAR_INIT`, `<iter>:<bhv>`, ...).
    pub src_aux: String,
}

/// What the sim needs from a helm: its registrations and one tick (OnNewMail + Iterate).
pub trait HelmCore: Send {
    /// Variables the helm reads now (may grow after ticks).
    fn subscriptions(&self) -> BTreeSet<String>;
    /// Handle `mail` (the bus writes delivered since the last tick, in order) and
    /// iterate at `now` (seconds); returns the posts in order.
    fn tick(&mut self, now: f64, mail: &[Arc<Var>]) -> Vec<HelmPost>;
}

/// A `NODE_REPORT` with LAT/LON and no X/Y gets `X=`, `Y=` in front (others unchanged).
fn cross_fill(g: &crate::geodesy::Geodesy, m: &Arc<Var>) -> Arc<Var> {
    if m.name != "NODE_REPORT" {
        return m.clone();
    }
    let Some(s) = m.value.as_str() else {
        return m.clone();
    };
    let field = |k: &str| {
        s.split(',').find_map(|f| {
            let (a, b) = f.split_once('=')?;
            a.trim().eq_ignore_ascii_case(k).then(|| b.trim())
        })
    };
    if field("X").is_some() || field("Y").is_some() {
        return m.clone();
    }
    let (Some(lat), Some(lon)) = (
        field("LAT").and_then(|v| v.parse::<f64>().ok()),
        field("LON").and_then(|v| v.parse::<f64>().ok()),
    ) else {
        return m.clone();
    };
    let (x, y) = g.latlon_to_local(lat, lon);
    let mut v = (**m).clone();
    v.value = Value::String(format!("X={x:.2},Y={y:.2},{s}"));
    Arc::new(v)
}

/// A bus value as the helm sees it (`None` for binary values, which it ignores).
pub fn helm_value(v: &Value) -> Option<HValue> {
    match v {
        Value::Double(d) => Some(HValue::Double(*d)),
        Value::String(s) => Some(HValue::Str(s.clone())),
        Value::Binary(_) => None,
    }
}

/// pHelmIvP on the bus, over a [`HelmCore`].
pub struct HelmApp {
    io: AppIo,
    core: Box<dyn HelmCore>,
    subscribed: BTreeSet<String>,
    ticks: u64,
    geodesy: Option<crate::geodesy::Geodesy>,
    filled: Vec<Arc<Var>>,
}

impl HelmApp {
    /// A helm app (process name usually `pHelmIvP`).
    pub fn new(name: &str, client: Client, core: Box<dyn HelmCore>, period: Duration) -> Self {
        let mut app = HelmApp {
            io: AppIo::new(name, client, period, [] as [&str; 0]),
            core,
            subscribed: BTreeSet::new(),
            ticks: 0,
            geodesy: None,
            filled: Vec::new(),
        };
        app.update_subscriptions();
        app
    }

    /// Cross-fill X/Y of node reports that carry only LAT/LON (pNodeReporter's
    /// `coord_policy_global`, as m2_berta's vehicles send), with the mission's datum, as
    /// the reference's contact ledger does with its geodesy (spec §4.13).
    pub fn with_geodesy(mut self, g: Option<crate::geodesy::Geodesy>) -> Self {
        self.geodesy = g;
        self
    }

    fn update_subscriptions(&mut self) {
        let want = self.core.subscriptions();
        if want.len() == self.subscribed.len() {
            return;
        }
        for v in want.difference(&self.subscribed) {
            self.io.client.subscribe(v, Duration::ZERO);
        }
        self.subscribed = want;
    }
}

impl App for HelmApp {
    fn name(&self) -> &str {
        self.io.name()
    }
    fn period(&self) -> Duration {
        self.io.period()
    }
    fn tick(&mut self, now: Timestamp) {
        let posts = match self.geodesy {
            None => self.core.tick(now.as_secs_f64(), self.io.drain()),
            Some(g) => {
                let mut filled = std::mem::take(&mut self.filled);
                filled.clear();
                filled.extend(self.io.drain().iter().map(|m| cross_fill(&g, m)));
                let posts = self.core.tick(now.as_secs_f64(), &filled);
                self.filled = filled;
                posts
            }
        };
        let batch = posts.into_iter().map(|p| {
            let value = match p.value {
                HValue::Double(d) => Value::Double(d),
                HValue::Str(s) => Value::String(s),
            };
            let mut v = Var::new(p.var, value, "", now);
            v.source_aux = p.src_aux;
            v
        });
        post_many(&self.io.client, batch);
        // New registrations (behaviours' variables) are picked up on the first ticks,
        // then every 4th tick: asking the helm costs a set build per call.
        self.ticks += 1;
        if self.ticks <= 8 || self.ticks % 4 == 0 {
            self.update_subscriptions();
        }
    }
}

/// A stand-in helm: posts `IVPHELM_STATE` (PARK until `MOOS_MANUAL_OVERRIDE=false`,
/// then DRIVE) and, in DRIVE, `DESIRED_HEADING`/`DESIRED_SPEED` from a schedule of
/// `(seconds since DRIVE, heading, speed)` legs; after the last leg it posts
/// `MISSION=complete` once and zeros. For exercising the sim loop without a helm.
#[derive(Debug, Clone)]
pub struct ScriptedHelm {
    legs: Vec<(f64, f64, f64)>,
    drive_since: Option<f64>,
    overridden: bool,
    iter: u64,
    done: bool,
}

impl ScriptedHelm {
    /// A schedule of `(start_secs, heading_deg, speed_mps)` legs, sorted by start.
    pub fn new(mut legs: Vec<(f64, f64, f64)>) -> Self {
        legs.sort_by(|a, b| a.0.total_cmp(&b.0));
        ScriptedHelm {
            legs,
            drive_since: None,
            overridden: true,
            iter: 0,
            done: false,
        }
    }
}

impl HelmCore for ScriptedHelm {
    fn subscriptions(&self) -> BTreeSet<String> {
        ["MOOS_MANUAL_OVERRIDE", "NAV_X", "NAV_Y"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn tick(&mut self, now: f64, mail: &[Arc<Var>]) -> Vec<HelmPost> {
        for m in mail {
            if m.name == "MOOS_MANUAL_OVERRIDE" {
                if let Value::String(s) = &m.value {
                    self.overridden = !s.eq_ignore_ascii_case("false");
                }
            }
        }
        let p = |var: &str, value: HValue| HelmPost {
            var: var.to_string(),
            value,
            src_aux: String::new(),
        };
        if self.overridden {
            self.drive_since = None;
            return vec![p("IVPHELM_STATE", HValue::Str("PARK".into()))];
        }
        let since = *self.drive_since.get_or_insert(now);
        self.iter += 1;
        let mut out = vec![
            p("IVPHELM_STATE", HValue::Str("DRIVE".into())),
            p("IVPHELM_ITER", HValue::Double(self.iter as f64)),
        ];
        let elapsed = now - since;
        let leg = self.legs.iter().rev().find(|l| l.0 <= elapsed);
        let last_start = self.legs.last().map(|l| l.0).unwrap_or(0.0);
        let finished =
            self.legs.is_empty() || elapsed >= last_start && leg.is_some_and(|l| l.2 == 0.0);
        match leg {
            Some(&(_, hdg, spd)) if !finished => {
                out.push(p("DESIRED_HEADING", HValue::Double(hdg)));
                out.push(p("DESIRED_SPEED", HValue::Double(spd)));
            }
            _ => {
                if !self.done {
                    self.done = true;
                    out.push(p("MISSION", HValue::Str("complete".into())));
                    out.push(p("DESIRED_HEADING", HValue::Double(0.0)));
                    out.push(p("DESIRED_SPEED", HValue::Double(0.0)));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripted_helm_parks_then_drives() {
        let mut h = ScriptedHelm::new(vec![(0.0, 90.0, 2.0), (10.0, 0.0, 0.0)]);
        let out = h.tick(1.0, &[]);
        assert_eq!(out[0].value, HValue::Str("PARK".into()));
        let m = Var::new(
            "MOOS_MANUAL_OVERRIDE",
            Value::String("false".into()),
            "x",
            Timestamp::ZERO,
        );
        let out = h.tick(2.0, &[Arc::new(m)]);
        assert!(out
            .iter()
            .any(|p| p.var == "DESIRED_SPEED" && p.value == HValue::Double(2.0)));
        let out = h.tick(12.5, &[]);
        assert!(out.iter().any(|p| p.var == "MISSION"));
        let out = h.tick(13.0, &[]);
        assert!(!out.iter().any(|p| p.var == "MISSION"));
    }
}
