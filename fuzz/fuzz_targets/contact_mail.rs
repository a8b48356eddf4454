//! Fuzz target for the contact and obstacle managers' mail parsers (spec §8.8.1, §10):
//! arbitrary text as `NODE_REPORT`, `BCM_ALERT_REQUEST`, `BCM_REPORT_REQUEST`,
//! `GIVEN_OBSTACLE`, `TRACKED_FEATURE`, `OBM_ALERT_REQUEST`, as configuration lines and
//! as an obstacle file. Nothing may panic; the managers must keep iterating.
#![no_main]

use backseat_helm::contacts::{ContactManager, ObstacleField, ObstacleManager};
use backseat_helm::logic::Value;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let parts: Vec<&str> = text.split('\n').collect();
    let lines: Vec<(String, String)> = parts
        .iter()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let (mut cm, _) = ContactManager::new("abe", &lines);
    let (mut om, _) = ObstacleManager::new(&lines);
    for (i, p) in parts.iter().enumerate() {
        let v = Value::Str(p.to_string());
        for var in ["NODE_REPORT", "BCM_ALERT_REQUEST", "BCM_REPORT_REQUEST"] {
            cm.on_mail(var, &v, "fuzz");
        }
        for var in ["GIVEN_OBSTACLE", "TRACKED_FEATURE", "OBM_ALERT_REQUEST", "NAV_X"] {
            om.on_mail(var, &v);
        }
        let _ = cm.iterate(i as f64);
        let _ = om.iterate(i as f64);
    }
    if let Ok(mut f) = ObstacleField::parse(&text) {
        let _ = f.configure(&lines, 1);
        let _ = f.tick(0.0);
    }
});
