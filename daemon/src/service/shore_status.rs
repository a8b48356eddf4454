//! The service status of a fleet's shoreside (`backseat run --shoreside`): which vehicles
//! it hears, for `systemctl status` (systemd's `STATUS=`).
//!
//! A vehicle daemon's status line is its platform state; a shoreside has no platform, so
//! its line says what an operator at the shore wants to know first: which vehicles'
//! node reports are arriving and how long ago each was last heard. The vehicles' reports
//! reach the shoreside's bus as `NODE_REPORT` (pShare and uFldShoreBroker, spec §12.9);
//! a report without a `NAME` is not counted.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use backseat_helm::geometry::node_report::NodeReport;
use tokio::sync::watch;

use super::notify::Notifier;
use crate::bus::{Bus, BusError, ClientOptions};

/// How often the line is recomputed (the notifier sends it only when it changed).
const EVERY: Duration = Duration::from_secs(1);

/// The line for the vehicles `heard` (name → seconds since its last report).
pub fn summary(heard: &BTreeMap<String, f64>) -> String {
    if heard.is_empty() {
        return "shoreside: no vehicle heard yet".to_string();
    }
    let list: Vec<String> = heard
        .iter()
        .map(|(name, age)| format!("{name} {}", age_text(*age)))
        .collect();
    let n = heard.len();
    let s = if n == 1 { "" } else { "s" };
    format!("shoreside: {n} vehicle{s} heard: {}", list.join(", "))
}

/// A last-heard age: whole seconds, so the line changes about once a second at most.
fn age_text(age: f64) -> String {
    if age < 1.0 {
        "just now".to_string()
    } else {
        format!("{:.0} s ago", age.floor())
    }
}

/// Reads `NODE_REPORT` from the bus and keeps the notifier's status line current until
/// `stop` turns true.
pub async fn run(
    bus: Bus,
    notifier: std::sync::Arc<Notifier>,
    mut stop: watch::Receiver<bool>,
) -> Result<(), BusError> {
    let client = bus.connect("backseat_shore_status", ClientOptions::default())?;
    client.subscribe("NODE_REPORT", Duration::ZERO);
    let mut last: BTreeMap<String, Instant> = BTreeMap::new();
    let mut mail = Vec::new();
    let mut tick = tokio::time::interval(EVERY);
    loop {
        tokio::select! {
            n = client.recv_many(&mut mail, 64) => {
                if n == 0 {
                    return Ok(());
                }
                let now = Instant::now();
                for m in mail.drain(..) {
                    let Some(text) = m.value.as_str() else { continue };
                    if let Ok(r) = NodeReport::parse(text) {
                        if !r.name.is_empty() {
                            last.insert(r.name, now);
                        }
                    }
                }
            }
            _ = tick.tick() => {
                let now = Instant::now();
                let heard = last
                    .iter()
                    .map(|(k, t)| (k.clone(), now.duration_since(*t).as_secs_f64()))
                    .collect();
                notifier.status(&summary(&heard));
            }
            _ = stop.wait_for(|s| *s) => return Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_names_each_vehicle_and_its_age() {
        let mut h = BTreeMap::new();
        assert_eq!(summary(&h), "shoreside: no vehicle heard yet");
        h.insert("abe".to_string(), 0.4);
        assert_eq!(summary(&h), "shoreside: 1 vehicle heard: abe just now");
        h.insert("ben".to_string(), 12.7);
        assert_eq!(
            summary(&h),
            "shoreside: 2 vehicles heard: abe just now, ben 12 s ago"
        );
    }
}
