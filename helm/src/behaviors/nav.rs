//! Ownship navigation as behaviours read it from the InfoBuffer (spec §8, the common
//! helper `updatePlatformInfo()`), plus the integer-rounded post several behaviours use
//! for their status variables (`postIntMessage`).
//!
//! [`OwnNav::read`] is the reference's platform update: `NAV_X`, `NAV_Y` and
//! `NAV_HEADING` are required (a missing one posts `BHV_ERROR`, which halts the helm),
//! `NAV_SPEED` only warns, `NAV_DEPTH` is read when present. [`OwnNav::read_fresh`]
//! is the variant of the newer turn behaviours (ZigZag, FixedTurn, FullStop): a value
//! missing or older than a threshold makes the behaviour produce nothing this
//! iteration, without an error.

use super::{BehaviorCore, BhvCtx};

/// Ownship position, heading, speed and depth at this iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OwnNav {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Heading, degrees.
    pub heading: f64,
    /// Speed, m/s (0 when unknown).
    pub speed: f64,
    /// Depth, metres (0 when unknown).
    pub depth: f64,
}

impl OwnNav {
    /// `updatePlatformInfo()`: `None` after posting `BHV_ERROR` when position or
    /// heading is missing; a missing speed posts a warning and reads as 0.
    pub fn read(core: &mut BehaviorCore, ctx: &BhvCtx) -> Option<OwnNav> {
        let info = ctx.info;
        let (Some(x), Some(y)) = (info.double_val("NAV_X"), info.double_val("NAV_Y")) else {
            core.post_emessage("No ownship X/Y info in info_buffer.");
            return None;
        };
        let Some(heading) = info.double_val("NAV_HEADING") else {
            core.post_emessage("No ownship heading info in info_buffer.");
            return None;
        };
        let speed = match info.double_val("NAV_SPEED") {
            Some(v) => v,
            None => {
                core.post_wmessage("No ownship speed info in info_buffer");
                0.0
            }
        };
        Some(OwnNav {
            x,
            y,
            heading,
            speed,
            depth: info.double_val("NAV_DEPTH").unwrap_or(0.0),
        })
    }

    /// Position, heading and speed, each known and updated at most `stale` seconds
    /// ago; `None` (no post) otherwise.
    pub fn read_fresh(ctx: &BhvCtx, stale: f64) -> Option<OwnNav> {
        let info = ctx.info;
        let fresh = |v: &str| {
            let age = info.t_query(v);
            if age < 0.0 || age > stale {
                None
            } else {
                info.double_val(v)
            }
        };
        Some(OwnNav {
            x: fresh("NAV_X")?,
            y: fresh("NAV_Y")?,
            heading: fresh("NAV_HEADING")?,
            speed: fresh("NAV_SPEED")?,
            depth: info.double_val("NAV_DEPTH").unwrap_or(0.0),
        })
    }
}

/// The reference's `(int)(v + 0.5)`: rounds half up for positive values and toward
/// zero otherwise; a value out of `i32` range (or NaN) becomes `i32::MIN`, what the
/// conversion gives on the reference's x86 platforms.
pub fn int_round(v: f64) -> f64 {
    let t = (v + 0.5).trunc();
    if t.is_nan() || t < f64::from(i32::MIN) || t > f64::from(i32::MAX) {
        f64::from(i32::MIN)
    } else {
        t
    }
}

/// `postIntMessage`: posts `int_round(v)` deduplicated.
pub fn post_int(core: &mut BehaviorCore, var: &str, v: f64) {
    core.post(var, int_round(v));
}

/// Posts `v` as is when at most 1, otherwise rounded (the status convention of
/// PeriodicSpeed and OpRegion: fewer distinct posts while far from zero).
pub fn post_time_or_int(core: &mut BehaviorCore, var: &str, v: f64) {
    if v <= 1.0 {
        core.post(var, v);
    } else {
        post_int(core, var, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ContactLedger;
    use crate::ivp::Domain;
    use crate::logic::{InfoBuffer, Value};

    #[test]
    fn int_round_matches_c_cast() {
        assert_eq!(int_round(2.4), 2.0);
        assert_eq!(int_round(2.5), 3.0);
        assert_eq!(int_round(-2.7), -2.0);
        assert_eq!(int_round(f64::INFINITY), f64::from(i32::MIN));
        assert_eq!(int_round(f64::NAN), f64::from(i32::MIN));
    }

    #[test]
    fn read_requires_position_and_heading() {
        let d: Domain = "speed:0:4:5".parse().unwrap();
        let ledger = ContactLedger::new();
        let ctx = |info: &InfoBuffer| -> (BehaviorCore, Option<OwnNav>) {
            let c = BhvCtx {
                info,
                helm_domain: &d,
                now: info.time(),
                iteration: 1,
                contacts: &ledger,
            };
            let mut core = BehaviorCore::new("BHV_X", &d, &["speed"]);
            core.name = "b".into();
            let n = OwnNav::read(&mut core, &c);
            (core, n)
        };
        let mut info = InfoBuffer::new(0.0);
        let (core, n) = ctx(&info);
        assert!(n.is_none());
        assert!(!core.state_ok);
        info.set_double("NAV_X", 1.0, 0.0);
        info.set_double("NAV_Y", 2.0, 0.0);
        info.set_double("NAV_HEADING", 90.0, 0.0);
        let (core, n) = ctx(&info);
        let n = n.unwrap();
        assert_eq!((n.x, n.y, n.heading, n.speed), (1.0, 2.0, 90.0, 0.0));
        assert!(core.state_ok);
        assert!(matches!(&core.posts[0].value, Value::Str(s) if s.contains("speed")));
        // Stale values do not count as fresh.
        info.set_double("NAV_SPEED", 1.0, 0.0);
        info.set_time(10.0);
        let fresh = |stale: f64| {
            let c = BhvCtx {
                info: &info,
                helm_domain: &d,
                now: 10.0,
                iteration: 1,
                contacts: &ledger,
            };
            OwnNav::read_fresh(&c, stale)
        };
        assert!(fresh(5.0).is_none());
        assert!(fresh(20.0).is_some());
    }
}
