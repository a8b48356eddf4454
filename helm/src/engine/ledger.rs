//! The helm's contact ledger: the latest `NODE_REPORT` of every other vehicle, for
//! contact behaviours (spec §4.13, MOOS-IvP `ContactLedger`).
//!
//! A report is accepted when it has a NAME, a TIME and local X/Y (the reference
//! cross-fills a missing pair through geodesy; this crate has no geodesy yet, so a
//! report with only LAT/LON is rejected). Types are normalised (`uuv` → `auv`, unknown
//! or missing → `ship`; `auv`/`glider` need a depth), lengths default per type, and a
//! missing course over ground is taken from the previous report. Reports about ownship
//! are ignored. Staleness is judged by the helm time at which the report was received
//! (not the report's TIME, which in replays and simulations is on another clock); a
//! contact older than `contact_max_age` is dropped unless named in `keep`, which then
//! survive until twice that age. Extrapolation is off, as in the helm's default.

use std::collections::BTreeMap;

use crate::geometry::NodeReport;

/// One contact as behaviours see it (the reference's `LedgerSnap` fields).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRecord {
    /// Vehicle name.
    pub name: String,
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Heading, degrees.
    pub hdg: f64,
    /// Speed, m/s.
    pub spd: f64,
    /// Depth, m.
    pub dep: f64,
    /// Course over ground, degrees.
    pub cog: f64,
    /// Latitude, if reported.
    pub lat: Option<f64>,
    /// Longitude, if reported.
    pub lon: Option<f64>,
    /// Report TIME (UTC seconds).
    pub utc: f64,
    /// Helm time the report was received.
    pub received: f64,
    /// Group.
    pub group: String,
    /// Normalised type.
    pub vtype: String,
    /// Source.
    pub vsource: String,
    /// Length, m.
    pub length: f64,
}

/// Contacts by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactLedger {
    records: BTreeMap<String, ContactRecord>,
    reports: u64,
    /// `(contacts, reports)` and the summary text for them.
    summary: Option<(usize, u64, String)>,
}

/// Default vessel length by (normalised) type (§4.13).
pub(crate) fn default_length(vtype: &str) -> f64 {
    match vtype {
        "auv" | "kayak" | "heron" => 3.0,
        "glider" => 2.0,
        t if t.starts_with("cray") => 1.5,
        "longship" => 15.0,
        "wamv" | "smr" => 6.0,
        _ => 12.0,
    }
}

/// Type normalisation of §4.13: `uuv` → `auv`, unknown or missing → `ship`.
pub(crate) fn normal_type(t: &str) -> String {
    let t = t.trim().to_ascii_lowercase();
    match t.as_str() {
        "uuv" => "auv".to_string(),
        "auv" | "glider" | "kayak" | "heron" | "ship" | "longship" | "wamv" | "smr" | "mokai"
        | "usv" | "buoy" | "swimmer" | "cray" | "crayx" | "uav" => t,
        _ => "ship".to_string(),
    }
}

impl ContactLedger {
    /// An empty ledger.
    pub fn new() -> Self {
        ContactLedger::default()
    }

    /// Processes one report received at helm time `now`; `ownship`'s own reports are
    /// ignored. Returns the contact's name, or why the report was rejected.
    pub fn process(&mut self, text: &str, ownship: &str, now: f64) -> Result<String, String> {
        let r = NodeReport::parse(text).map_err(|e| e.to_string())?;
        self.process_report(&r, ownship, now)
    }

    /// [`process`](Self::process) for a report already parsed (the helm parses each
    /// report once for its own variables and the ledger).
    pub fn process_report(
        &mut self,
        r: &NodeReport,
        ownship: &str,
        now: f64,
    ) -> Result<String, String> {
        if r.name.is_empty() {
            return Err("node report without NAME".into());
        }
        let utc = r.time.ok_or("node report without TIME")?;
        if r.name.eq_ignore_ascii_case(ownship) {
            return Ok(r.name.clone());
        }
        let (Some(x), Some(y)) = (r.x, r.y) else {
            return Err("node report without X/Y (LAT/LON conversion not built)".into());
        };
        let vtype = normal_type(&r.vtype);
        if (vtype == "auv" || vtype == "glider") && r.dep.is_none() {
            return Err(format!("{vtype} report without DEP"));
        }
        let prev_cog = self.records.get(&r.name).map(|p| p.cog);
        let hdg = r.hdg.unwrap_or(0.0);
        let rec = ContactRecord {
            name: r.name.clone(),
            x,
            y,
            hdg,
            spd: r.spd.unwrap_or(0.0),
            dep: r.dep.unwrap_or(0.0),
            cog: r.cog.or(prev_cog).unwrap_or(hdg),
            lat: r.lat,
            lon: r.lon,
            utc,
            received: now,
            group: r.group.clone(),
            length: r.length.unwrap_or_else(|| default_length(&vtype)),
            vtype,
            vsource: r.vsource.clone(),
        };
        self.reports += 1;
        self.records.insert(r.name.clone(), rec);
        Ok(r.name.clone())
    }

    /// Drops contacts not heard from for `max_age` seconds (those in `keep`: `2·max_age`).
    pub fn clear_stale(&mut self, now: f64, max_age: f64, keep: &[String]) {
        self.records.retain(|name, r| {
            let age = now - r.received;
            let limit = if keep.iter().any(|k| k == name) {
                2.0 * max_age
            } else {
                max_age
            };
            age.is_nan() || age <= limit
        });
    }

    /// A contact by name.
    pub fn get(&self, name: &str) -> Option<&ContactRecord> {
        self.records.get(name)
    }

    /// Contact names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.records.keys().map(String::as_str)
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True if there are no contacts.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// `IVPHELM_LEDGER_SUMMARY`: `now:<contacts>, reps:<reports>, who:<names>`.
    pub fn summary(&self) -> String {
        if let Some((n, r, s)) = &self.summary {
            if *n == self.records.len() && *r == self.reports {
                return s.clone();
            }
        }
        self.render_summary()
    }

    fn render_summary(&self) -> String {
        let who: Vec<&str> = self.names().collect();
        format!(
            "now:{}, reps:{}, who:{}",
            self.records.len(),
            self.reports,
            who.join(",")
        )
    }

    /// As [`summary`](Self::summary), caching the text until the ledger changes.
    pub fn summary_cached(&mut self) -> String {
        let fresh = matches!(&self.summary, Some((n, r, _)) if *n == self.records.len() && *r == self.reports);
        if !fresh {
            self.summary = Some((self.records.len(), self.reports, self.render_summary()));
        }
        self.summary
            .as_ref()
            .map(|(_, _, s)| s.clone())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BEN: &str =
        "NAME=ben,X=180,Y=0,SPD=0,HDG=180,COG=180,DEP=0,TYPE=kayak,TIME=1797.67,LENGTH=4";

    #[test]
    fn accepts_rejects_and_summarises() {
        let mut l = ContactLedger::new();
        assert_eq!(l.summary(), "now:0, reps:0, who:");
        assert_eq!(l.process(BEN, "abe", 1.0).unwrap(), "ben");
        assert_eq!(l.summary(), "now:1, reps:1, who:ben");
        assert!(l.process("NAME=x,X=1,Y=2", "abe", 1.0).is_err(), "no TIME");
        assert!(l.process("NAME=x,LAT=1,LON=2,TIME=3", "abe", 1.0).is_err());
        assert!(
            l.process("NAME=u,X=1,Y=2,TIME=3,TYPE=uuv", "abe", 1.0)
                .is_err(),
            "auv needs DEP"
        );
        l.process("NAME=u,X=1,Y=2,TIME=3,TYPE=uuv,DEP=4", "abe", 1.0)
            .unwrap();
        assert_eq!(l.get("u").unwrap().vtype, "auv");
        assert_eq!(l.get("u").unwrap().length, 3.0);
        l.process("NAME=abe,X=1,Y=2,TIME=3", "abe", 1.0).unwrap();
        assert_eq!(l.len(), 2, "ownship ignored");
        l.process("NAME=ben,X=181,Y=0,TIME=1798", "abe", 2.0)
            .unwrap();
        assert_eq!(
            l.get("ben").unwrap().cog,
            180.0,
            "COG kept from the previous report"
        );
        assert_eq!(l.get("ben").unwrap().vtype, "ship");
    }

    proptest::proptest! {
        #[test]
        fn reports_never_panic(text in "\\PC{0,200}", kv in proptest::collection::vec(("[A-Z]{1,5}", "[ -~]{0,10}"), 0..10)) {
            let mut l = ContactLedger::new();
            let _ = l.process(&text, "abe", 0.0);
            let joined: Vec<String> = kv.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let _ = l.process(&joined.join(","), "abe", 0.0);
            l.clear_stale(f64::NAN, 45.0, &[]);
            let _ = l.summary();
        }
    }

    #[test]
    fn stale_contacts_are_dropped() {
        let mut l = ContactLedger::new();
        l.process(BEN, "abe", 0.0).unwrap();
        l.process("NAME=cal,X=1,Y=1,TIME=1", "abe", 0.0).unwrap();
        l.clear_stale(50.0, 45.0, &["ben".to_string()]);
        assert_eq!(l.names().collect::<Vec<_>>(), ["ben"]);
        l.clear_stale(91.0, 45.0, &["ben".to_string()]);
        assert!(l.is_empty());
    }
}
