//! The `NODE_REPORT` / `NODE_REPORT_LOCAL` record (spec §9.6, reference `NodeRecord.cpp`
//! `getSpec` and `NodeRecordUtils.cpp` `string2NodeRecord`): how vehicles describe
//! themselves to each other and to the helm's contact ledger.
//!
//! Input: comma-separated `KEY=value` (keys case-insensitive, braces protect commas, the
//! aliases `SPEED`, `HEADING`, `DEPTH`, `LEN`, `UTC_TIME`, `ALT`), or a braced JSON object
//! `{"NAME":"abe","X":1,...}`. Numeric fields must be numbers; unknown keys are kept as
//! extra properties. Output: the reference's field order, numbers with at most 2 decimals,
//! LAT/LON with 8, YAW with 7.

use super::{fmt_num, key_value, parse_num, GeomError, SplitTop};

/// One node report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeReport {
    /// `NAME`.
    pub name: String,
    /// `X` (metres east of the datum).
    pub x: Option<f64>,
    /// `Y` (metres north of the datum).
    pub y: Option<f64>,
    /// `SPD` (m/s).
    pub spd: Option<f64>,
    /// `HDG` (degrees).
    pub hdg: Option<f64>,
    /// `COG`: course over ground (degrees).
    pub cog: Option<f64>,
    /// `DEP` (metres).
    pub dep: Option<f64>,
    /// `LAT`.
    pub lat: Option<f64>,
    /// `LON`.
    pub lon: Option<f64>,
    /// `TYPE` (kayak, uuv, ...).
    pub vtype: String,
    /// `COLOR`.
    pub color: String,
    /// `GROUP`.
    pub group: String,
    /// `VSOURCE`.
    pub vsource: String,
    /// `MODE` (helm mode, e.g. `MODE@ACTIVE:LOITERING`).
    pub mode: String,
    /// `MODE_AUX`.
    pub mode_aux: String,
    /// `ALLSTOP`.
    pub allstop: String,
    /// `LOAD_WARNING`.
    pub load_warning: String,
    /// `ALTITUDE` (metres above the bottom).
    pub altitude: Option<f64>,
    /// `SPD_OG`.
    pub spd_og: Option<f64>,
    /// `HDG_OG`.
    pub hdg_og: Option<f64>,
    /// `INDEX` (report counter).
    pub index: Option<i64>,
    /// `THRUST_MODE_REVERSE`.
    pub thrust_mode_reverse: Option<bool>,
    /// `YAW` (radians).
    pub yaw: Option<f64>,
    /// `TIME` (MOOS seconds).
    pub time: Option<f64>,
    /// `TRANSPARENCY`.
    pub transparency: Option<f64>,
    /// `LENGTH` (metres).
    pub length: Option<f64>,
    /// `BEAM` (metres).
    pub beam: Option<f64>,
    /// `TRAJECTORY={...}` (kept verbatim, braces included).
    pub trajectory: Option<String>,
    /// Unknown keys, in input order, printed last as `KEY=value`.
    pub extra: Vec<(String, String)>,
}

fn err(field: &str, pos: usize, reason: impl Into<String>) -> GeomError {
    GeomError::Field {
        what: "node report",
        field: field.to_string(),
        pos,
        reason: reason.into(),
    }
}

impl NodeReport {
    /// Parse a report (`KEY=value,...` or a braced JSON object).
    pub fn parse(input: &str) -> Result<NodeReport, GeomError> {
        let s = input.trim();
        if s.is_empty() {
            return Err(GeomError::Empty {
                what: "node report",
            });
        }
        let mut r = NodeReport::default();
        if let Some(body) = s.strip_prefix('{').and_then(|b| b.strip_suffix('}')) {
            let base = input.len() - input.trim_start().len() + 1;
            for (pos, f) in SplitTop::new(body, ',') {
                if f.trim().is_empty() {
                    continue;
                }
                let Some((k, v)) = f.split_once(':') else {
                    return Err(err(f.trim(), base + pos, "expected \"key\":value"));
                };
                let k = k.trim().trim_matches('"');
                let v = v.trim().trim_matches('"');
                r.set(k, v, base + pos)?;
            }
            return Ok(r);
        }
        for (pos, f) in SplitTop::new(s, ',') {
            if f.trim().is_empty() {
                continue;
            }
            let (k, v) = key_value(f);
            let Some(v) = v else {
                return Err(err(k, pos, "expected KEY=value"));
            };
            r.set(k, v, pos)?;
        }
        Ok(r)
    }

    fn set(&mut self, key: &str, val: &str, pos: usize) -> Result<(), GeomError> {
        // The key upper-cased on the stack: every known key is short, and a longer one
        // is only ever an extra property (kept as given).
        let mut buf = [0u8; 24];
        let up = match buf.get_mut(..key.len()) {
            Some(b) => {
                b.copy_from_slice(key.as_bytes());
                b.make_ascii_uppercase();
                // ASCII upper-casing keeps UTF-8 valid; a longer key matches nothing.
                std::str::from_utf8(b).unwrap_or("")
            }
            None => "",
        };
        let num =
            || parse_num(val).ok_or_else(|| err(key, pos, format!("`{val}` is not a number")));
        match up {
            "NAME" => self.name = val.to_string(),
            "X" => self.x = Some(num()?),
            "Y" => self.y = Some(num()?),
            "SPD" | "SPEED" => self.spd = Some(num()?),
            "HDG" | "HEADING" => self.hdg = Some(num()?),
            "COG" => self.cog = Some(num()?),
            "DEP" | "DEPTH" => self.dep = Some(num()?),
            "LAT" => self.lat = Some(num()?),
            "LON" | "LONG" => self.lon = Some(num()?),
            "TYPE" => self.vtype = val.to_string(),
            "COLOR" => self.color = val.to_string(),
            "GROUP" => self.group = val.to_string(),
            "VSOURCE" => self.vsource = val.to_string(),
            "MODE" => self.mode = val.to_string(),
            "MODE_AUX" => self.mode_aux = val.to_string(),
            "ALLSTOP" => self.allstop = val.to_string(),
            "LOAD_WARNING" => self.load_warning = val.to_string(),
            "ALTITUDE" | "ALT" => self.altitude = Some(num()?),
            "SPD_OG" => self.spd_og = Some(num()?),
            "HDG_OG" => self.hdg_og = Some(num()?),
            "INDEX" => {
                let v = num()?;
                if v.fract() != 0.0 || v.abs() > 9.0e15 {
                    return Err(err(key, pos, "INDEX must be an integer"));
                }
                self.index = Some(v as i64);
            }
            "THRUST_MODE_REVERSE" => {
                self.thrust_mode_reverse = match val.to_ascii_lowercase().as_str() {
                    "true" => Some(true),
                    "false" => Some(false),
                    _ => return Err(err(key, pos, "must be true/false")),
                }
            }
            "YAW" => self.yaw = Some(num()?),
            "TIME" | "UTC_TIME" => self.time = Some(num()?),
            "TRANSPARENCY" => self.transparency = Some(num()?),
            "LENGTH" | "LEN" => self.length = Some(num()?),
            "BEAM" => self.beam = Some(num()?),
            "TRAJECTORY" => self.trajectory = Some(val.to_string()),
            _ => self.extra.push((key.to_string(), val.to_string())),
        }
        Ok(())
    }

    /// The report in the reference's `getSpec` order. `X`/`Y` are omitted when
    /// `coord_policy_global` is set (pNodeReporter's global coordinate policy).
    pub fn spec(&self, coord_policy_global: bool) -> String {
        let mut out: Vec<String> = Vec::new();
        let mut s = |k: &str, v: &str| {
            if !v.is_empty() {
                out.push(format!("{k}={v}"));
            }
        };
        s("NAME", &self.name);
        let n2 = |v: Option<f64>| v.map(|v| fmt_num(v, 2)).unwrap_or_default();
        if !coord_policy_global {
            s("X", &n2(self.x));
            s("Y", &n2(self.y));
        }
        s("SPD", &n2(self.spd));
        s("HDG", &n2(self.hdg));
        s("COG", &n2(self.cog));
        s("DEP", &n2(self.dep));
        s("LAT", &self.lat.map(|v| fmt_num(v, 8)).unwrap_or_default());
        s("LON", &self.lon.map(|v| fmt_num(v, 8)).unwrap_or_default());
        s("TYPE", &self.vtype);
        s("COLOR", &self.color);
        s("GROUP", &self.group);
        s("VSOURCE", &self.vsource);
        s("MODE", &self.mode);
        s("MODE_AUX", &self.mode_aux);
        s("ALLSTOP", &self.allstop);
        s("LOAD_WARNING", &self.load_warning);
        s("ALTITUDE", &n2(self.altitude));
        s("SPD_OG", &n2(self.spd_og));
        s("HDG_OG", &n2(self.hdg_og));
        s(
            "INDEX",
            &self.index.map(|i| i.to_string()).unwrap_or_default(),
        );
        if let Some(t) = self.thrust_mode_reverse {
            s("THRUST_MODE_REVERSE", if t { "true" } else { "false" });
        }
        s("YAW", &self.yaw.map(|v| fmt_num(v, 7)).unwrap_or_default());
        s("TIME", &n2(self.time));
        s("TRANSPARENCY", &n2(self.transparency));
        s("LENGTH", &n2(self.length));
        s("BEAM", &n2(self.beam));
        s("TRAJECTORY", self.trajectory.as_deref().unwrap_or(""));
        for (k, v) in &self.extra {
            s(k, v);
        }
        out.join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const V2: &str = "NAME=v2,X=-1.25,Y=-80.5,SPD=1.5,HDG=95.25,COG=96.5,DEP=0,LAT=42.35729712,LON=-71.08756188,TYPE=kayak,COLOR=red,MODE=MODE@ACTIVE:LOITERING,ALLSTOP=clear,INDEX=42,YAW=-0.0916298,TIME=1234567.5,LENGTH=4";

    #[test]
    fn reference_report_round_trips() {
        let r = NodeReport::parse(V2).unwrap();
        assert_eq!(r.name, "v2");
        assert_eq!(r.x, Some(-1.25));
        assert_eq!(r.index, Some(42));
        assert_eq!(r.spec(false), V2);
        let global = r.spec(true);
        assert!(global.starts_with("NAME=v2,SPD=1.5,"));
    }

    #[test]
    fn aliases_case_and_json() {
        let r = NodeReport::parse(
            "name=a,speed=2,heading=90,depth=3,len=5,utc_time=10,alt=7,FOO={1,2}",
        )
        .unwrap();
        assert_eq!(
            (r.spd, r.hdg, r.dep, r.length, r.time, r.altitude),
            (
                Some(2.0),
                Some(90.0),
                Some(3.0),
                Some(5.0),
                Some(10.0),
                Some(7.0)
            )
        );
        assert_eq!(r.extra, vec![("FOO".to_string(), "{1,2}".to_string())]);
        let j = NodeReport::parse("{\"NAME\":\"abe\",\"X\":1.5,\"Y\":-2}").unwrap();
        assert_eq!((j.name.as_str(), j.x, j.y), ("abe", Some(1.5), Some(-2.0)));
    }

    #[test]
    fn bad_number_names_field_and_position() {
        let e = NodeReport::parse("NAME=a,X=1,Y=oops").unwrap_err();
        assert_eq!(
            e,
            GeomError::Field {
                what: "node report",
                field: "Y".into(),
                pos: 11,
                reason: "`oops` is not a number".into()
            }
        );
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC{0,120}") {
            let _ = NodeReport::parse(&s);
        }

        #[test]
        fn round_trip(name in "[a-z]{1,8}", x in -1e4f64..1e4, hdg in 0f64..360.0, idx in 0i64..100000, t in 1e9f64..2e10) {
            let r = NodeReport {
                name,
                x: Some((x * 100.0).round() / 100.0),
                y: Some(-3.25),
                spd: Some(1.5),
                hdg: Some((hdg * 100.0).round() / 100.0),
                index: Some(idx),
                time: Some((t * 100.0).round() / 100.0),
                vtype: "kayak".into(),
                ..Default::default()
            };
            let back = NodeReport::parse(&r.spec(false)).unwrap();
            prop_assert_eq!(back.spec(false), r.spec(false));
        }
    }
}
