//! COLREGS encounter classification of BHV_AvdColregsV22 (spec §8.7.4,
//! `updateAvoidMode`): which rule applies to the contact — overtaking (Rule 13),
//! head-on (Rule 14), being overtaken (stand-on, Rules 13/17), give-way (Rules
//! 15/16), stand-on (Rule 17) or the plain CPA catch-all — and the submode that
//! says how (pass to port/starboard, cross bow/stern, in extremis, ...).
//!
//! The six checks run in the reference's order, each only while the mode is `none`,
//! `cpa` or its own, so a check that enters its mode blocks the later ones. Entry
//! and release tests differ on purpose (hysteresis, so the mode does not thrash).
//! The reference's decision-changing quirks are reproduced (§8.7.8): give-way has no
//! closing-rate test on entry (so it alternates with `cpa` while opening), head-on has
//! no range release, a stand-on whose entry geometry fails keeps its mode and
//! submode, and the overtaking release leaves submode `cpa` until the catch-all
//! check of the same iteration. The "contact crossed ownship's bow line" input is
//! always false in the reference (§8.7.8 item 1); the behaviour computes it the same
//! way, so it is false here too, but the checks honour it.

use crate::behaviors::contact_base::ContactState;

/// Overtaking sector half-width, degrees (Rule 13: more than 22.5° abaft the beam).
pub const OVERTAKING_BNG_RANGE: f64 = 67.5;
/// Head-on: both relative bearings within this many degrees of dead ahead.
pub const HEADON_ABS_RELBNG_THRESH: f64 = 12.0;
/// Side hysteresis of the overtaking submode, degrees.
const THRASH_BUFFER: f64 = 5.0;

/// The avoidance mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Not engaged.
    #[default]
    None,
    /// Plain CPA avoidance (no rule applies, or after a release).
    Cpa,
    /// Rule 14: head-on, both turn to starboard.
    HeadOn,
    /// Rule 13: ownship overtakes the contact.
    Overtaking,
    /// Rules 15/16: the contact is on ownship's starboard side; ownship gives way.
    GiveWay,
    /// Rule 17: ownship is the stand-on vessel of a crossing.
    StandOn,
    /// Rules 13/17: ownship is being overtaken and stands on.
    StandOnOt,
    /// The behaviour completed.
    Complete,
}

impl Mode {
    /// The reference's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::None => "none",
            Mode::Cpa => "cpa",
            Mode::HeadOn => "headon",
            Mode::Overtaking => "overtaking",
            Mode::GiveWay => "giveway",
            Mode::StandOn => "standon",
            Mode::StandOnOt => "standon_ot",
            Mode::Complete => "complete",
        }
    }

    /// Parses a mode a mission may force (`avoid_mode`): none, cpa, headon, giveway,
    /// overtaking, standon (the reference accepts no other).
    pub fn parse_forced(s: &str) -> Option<Mode> {
        Some(match s {
            "none" => Mode::None,
            "cpa" => Mode::Cpa,
            "headon" => Mode::HeadOn,
            "giveway" => Mode::GiveWay,
            "overtaking" => Mode::Overtaking,
            "standon" => Mode::StandOn,
            _ => return None,
        })
    }
}

/// The submode: how the mode is carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Submode {
    /// None.
    #[default]
    None,
    /// Left by the overtaking release until the catch-all check clears it.
    Cpa,
    /// Overtaking: pass the contact on its port side / being overtaken on ownship's port.
    Port,
    /// Overtaking: pass on the contact's starboard side / being overtaken on starboard.
    Starboard,
    /// Give-way: cross behind; stand-on: the contact will pass astern.
    Stern,
    /// Give-way: cross ahead; stand-on: the contact will cross ahead.
    Bow,
    /// Stand-on: ownship is on the contact's port side.
    Neither,
    /// Stand-on: not yet clear which way the contact will pass.
    Unsure,
    /// Stand-on: probably ahead.
    UnsureBow,
    /// Stand-on: probably astern.
    UnsureStern,
    /// Stand-on: collision cannot be avoided by the give-way vessel alone (Rule 17(a)(ii)).
    InExtremis,
}

impl Submode {
    /// The reference's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Submode::None => "none",
            Submode::Cpa => "cpa",
            Submode::Port => "port",
            Submode::Starboard => "starboard",
            Submode::Stern => "stern",
            Submode::Bow => "bow",
            Submode::Neither => "neither",
            Submode::Unsure => "unsure",
            Submode::UnsureBow => "unsure_bow",
            Submode::UnsureStern => "unsure_stern",
            Submode::InExtremis => "inextremis",
        }
    }

    /// Parses `avoid_submode` for a forced `mode`: it must fit the mode (giveway:
    /// stern/bow/neither/none; overtaking: port/starboard/none; standon:
    /// bow/stern/unsure/neither/none/inextremis; other modes take any known name).
    pub fn parse_for(mode: Mode, s: &str) -> Option<Submode> {
        let sub = match s {
            "none" => Submode::None,
            "cpa" => Submode::Cpa,
            "port" => Submode::Port,
            "starboard" => Submode::Starboard,
            "stern" => Submode::Stern,
            "bow" => Submode::Bow,
            "neither" => Submode::Neither,
            "unsure" => Submode::Unsure,
            "unsure_bow" => Submode::UnsureBow,
            "unsure_stern" => Submode::UnsureStern,
            "inextremis" => Submode::InExtremis,
            _ => return None,
        };
        use Submode as S;
        let fits = match mode {
            Mode::GiveWay => matches!(sub, S::Stern | S::Bow | S::Neither | S::None),
            Mode::Overtaking => matches!(sub, S::Port | S::Starboard | S::None),
            Mode::StandOn => matches!(
                sub,
                S::Bow | S::Stern | S::Unsure | S::Neither | S::None | S::InExtremis
            ),
            _ => true,
        };
        fits.then_some(sub)
    }
}

/// `MODE_ID` / `COLREGS_AVOID_IX` of a mode and submode (§8.7.4).
pub fn mode_id(mode: Mode, sub: Submode) -> u32 {
    match (mode, sub) {
        (Mode::Complete, _) => 3,
        (Mode::HeadOn, _) => 10,
        (Mode::GiveWay, Submode::Stern) => 20,
        (Mode::GiveWay, Submode::Bow) => 22,
        (Mode::StandOn, Submode::Stern) => 30,
        (Mode::StandOn, Submode::InExtremis) => 31,
        (Mode::StandOn, Submode::Bow) => 32,
        (Mode::StandOn, Submode::UnsureStern) => 34,
        (Mode::StandOn, Submode::UnsureBow) => 36,
        (Mode::StandOn, Submode::Unsure) => 38,
        (Mode::StandOn, Submode::Neither) => 39,
        (Mode::Overtaking, Submode::Port) => 43,
        (Mode::Overtaking, _) => 47,
        (Mode::Cpa, _) => 50,
        _ => 0,
    }
}

/// The distances the checks use (unscaled by the velocity filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeParams {
    /// `pwt_outer_dist`.
    pub outer: f64,
    /// `min_util_cpa_dist`.
    pub min_util: f64,
    /// `max_util_cpa_dist`.
    pub max_util: f64,
    /// `giveway_bow_dist` (≤ 0: automatic).
    pub giveway_bow_dist: f64,
}

impl ModeParams {
    /// The give-way "healthy bow crossing" distance: `giveway_bow_dist` if set, else
    /// `(2·max + min)/3`.
    pub fn acceptable_bow_dist(&self) -> f64 {
        if self.giveway_bow_dist > 0.0 {
            self.giveway_bow_dist
        } else {
            (2.0 * self.max_util + self.min_util) / 3.0
        }
    }
}

/// What the checks read besides the contact state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Situation<'a> {
    /// The contact state of this iteration.
    pub st: &'a ContactState,
    /// The contact crossed ownship's bow–stern line since the last iteration.
    pub crossed: bool,
    /// Give-way turn gap (§8.7.4 item 4(a)).
    pub turn_gap: f64,
    /// Ownship's speed along the contact's heading, `v·cos(h − ch)`.
    pub os_spd_in_cn_hdg: f64,
    /// The contact's turn rate over the heading history (deg/s), if valid.
    pub cn_turn_rate: Option<f64>,
}

/// Debug posts the checks ask for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Notes {
    /// `HEADON_DEBUG_<OWNSHIP>` reasons, in order.
    pub headon: Vec<&'static str>,
    /// `XCN_BOW_DIST_<CN>`.
    pub xcn_bow_dist: Option<f64>,
    /// `XCN_BOW_TURN_GAP_<CN>`.
    pub xcn_bow_turn_gap: Option<f64>,
}

/// The current mode and submode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ModeState {
    /// Mode.
    pub mode: Mode,
    /// Submode.
    pub sub: Submode,
}

impl ModeState {
    fn reset(&mut self) {
        self.set(Mode::None, Submode::None);
    }

    fn set(&mut self, mode: Mode, sub: Submode) {
        self.mode = mode;
        self.sub = sub;
    }

    /// The check for `own` may run: the mode is none, cpa or `own`.
    fn open_for(&self, own: Mode) -> bool {
        matches!(self.mode, Mode::None | Mode::Cpa) || self.mode == own
    }

    /// Runs the six checks of §8.7.4 in order and returns the debug notes.
    pub fn update(&mut self, p: &ModeParams, s: &Situation) -> Notes {
        let mut notes = Notes::default();
        if self.open_for(Mode::Overtaking) {
            self.check_overtaking(p, s);
        }
        if self.open_for(Mode::HeadOn) {
            self.check_headon(p, s, &mut notes);
        }
        if self.open_for(Mode::StandOnOt) {
            self.check_standon_ot(p, s);
        }
        if self.open_for(Mode::GiveWay) {
            self.check_giveway(p, s, &mut notes);
        }
        if self.open_for(Mode::StandOn) {
            self.check_standon(p, s);
        }
        if matches!(self.mode, Mode::None | Mode::Cpa) {
            if s.st.range > p.outer {
                self.reset();
            } else {
                self.set(Mode::Cpa, Submode::None);
            }
        }
        notes
    }

    /// Rule 13, ownship overtaking.
    fn check_overtaking(&mut self, p: &ModeParams, s: &Situation) {
        let st = s.st;
        if st.range >= p.outer || st.rate_of_closure < 0.0 {
            self.reset();
            return;
        }
        if self.mode == Mode::Overtaking {
            if st.cn_os_rel_bng > 360.0 - 22.5 || st.cn_os_rel_bng < 22.5 {
                // Now abeam or ahead of the contact: still bound to keep clear (Rule
                // 13(d)), as plain CPA avoidance.
                self.set(Mode::Cpa, Submode::Cpa);
            }
            let rb = st.os_cn_rel_bng;
            if self.sub == Submode::Port {
                if rb > 180.0 && rb < 360.0 - THRASH_BUFFER {
                    self.sub = Submode::Starboard;
                }
            } else if rb < THRASH_BUFFER {
                self.sub = Submode::Port;
            }
            return;
        }
        let (lo, hi) = (180.0 - OVERTAKING_BNG_RANGE, 180.0 + OVERTAKING_BNG_RANGE);
        if st.cn_os_rel_bng < lo || st.cn_os_rel_bng > hi || !st.os_passes_cn {
            self.reset();
            return;
        }
        let sub = if st.cn_port_of_os {
            Submode::Starboard
        } else {
            Submode::Port
        };
        self.set(Mode::Overtaking, sub);
    }

    /// Rule 14, head-on.
    fn check_headon(&mut self, p: &ModeParams, s: &Situation, notes: &mut Notes) {
        let st = s.st;
        if self.mode == Mode::HeadOn {
            if st.range > p.min_util && st.rate_of_closure < 0.0 {
                notes.headon.push("release due to opening range");
                self.reset();
            }
            if st.os_aft_of_cn {
                notes.headon.push("release due to os aft of cn");
                self.reset();
            }
            if st.os_star_of_cn && st.cn_star_of_os {
                let x1 = st.os_cn_rel_bng - HEADON_ABS_RELBNG_THRESH;
                let x2 = st.cn_os_rel_bng - HEADON_ABS_RELBNG_THRESH;
                if x1 > 5.0 || x2 > 5.0 || x1 + x2 > 7.5 {
                    self.reset();
                    notes.headon.push("release due to passing to port");
                }
            }
            return;
        }
        if st.range >= 2.0 * p.outer {
            self.reset();
            notes.headon.push("not entered due to range");
            return;
        }
        let abs = |a: f64| crate::geometry::angle::angle180(a).abs();
        if abs(st.os_cn_rel_bng) > HEADON_ABS_RELBNG_THRESH
            || abs(st.cn_os_rel_bng) > HEADON_ABS_RELBNG_THRESH
        {
            notes.headon.push("not entered due to rel bearing");
            self.reset();
            return;
        }
        notes.headon.push("entered head-on mode");
        self.set(Mode::HeadOn, Submode::None);
    }

    /// Rules 13/17, ownship being overtaken.
    fn check_standon_ot(&mut self, p: &ModeParams, s: &Situation) {
        let st = s.st;
        if st.range >= p.outer {
            self.reset();
            return;
        }
        if self.mode == Mode::StandOnOt {
            if s.crossed || st.rate_of_closure < 0.0 {
                self.reset();
                return;
            }
        } else {
            let (lo, hi) = (180.0 - OVERTAKING_BNG_RANGE, 180.0 + OVERTAKING_BNG_RANGE);
            if st.os_cn_rel_bng < lo
                || st.os_cn_rel_bng > hi
                || !st.cn_passes_os
                || st.os_curr_cpa_dist > p.max_util
            {
                self.reset();
                return;
            }
        }
        let sub = if st.range <= p.max_util && st.os_curr_cpa_dist <= p.min_util {
            Submode::InExtremis
        } else if st.cn_port_of_os {
            Submode::Port
        } else {
            Submode::Starboard
        };
        self.set(Mode::StandOnOt, sub);
    }

    /// Rules 15/16, give-way.
    fn check_giveway(&mut self, p: &ModeParams, s: &Situation, notes: &mut Notes) {
        let st = s.st;
        if st.range >= p.outer {
            self.reset();
            return;
        }
        if self.mode == Mode::GiveWay {
            if st.range > p.min_util && st.rate_of_closure < 0.0 {
                self.set(Mode::Cpa, Submode::None);
            }
            if st.os_star_of_cn {
                self.set(Mode::Cpa, Submode::None);
            }
            return;
        }
        if st.cn_os_rel_bng < 247.5 || st.os_cn_rel_bng > 112.5 {
            self.reset();
            return;
        }
        let mut sub = Submode::Stern;
        notes.xcn_bow_dist = Some(st.os_crosses_cn_bow_dist);
        if st.os_crosses_cn_bow {
            let a = p.acceptable_bow_dist();
            if st.os_crosses_cn_bow_dist > a {
                sub = Submode::Bow;
            }
            if s.turn_gap < a {
                sub = Submode::Bow;
            }
            notes.xcn_bow_turn_gap = Some(s.turn_gap);
        }
        if !st.os_crosses_cn && s.os_spd_in_cn_hdg > 0.0 {
            sub = Submode::Bow;
        }
        self.set(Mode::GiveWay, sub);
    }

    /// Rule 17, stand-on.
    fn check_standon(&mut self, p: &ModeParams, s: &Situation) {
        let st = s.st;
        if st.range >= p.outer {
            self.reset();
            return;
        }
        if self.mode == Mode::StandOn
            && (s.crossed || (st.range > p.min_util && st.rate_of_closure < 0.0))
        {
            self.reset();
            return;
        }
        // Entry test, re-run every iteration; a failure keeps the mode and submode.
        if st.os_cn_rel_bng < 247.5
            || st.cn_os_rel_bng > 112.5
            || !st.cn_crosses_os
            || st.rate_of_closure < 0.0
        {
            return;
        }
        self.set(Mode::StandOn, Submode::Unsure);
        if st.range <= p.max_util && st.os_curr_cpa_dist <= p.min_util {
            self.sub = Submode::InExtremis;
            return;
        }
        if st.os_port_of_cn {
            self.sub = Submode::Neither;
            return;
        }
        self.sub = standon_band(
            p,
            st.os_cn_rel_bng,
            st.cn_crosses_os_bow_dist,
            s.cn_turn_rate,
        );
    }
}

/// The stand-on submode from the relative-bearing band, where the contact crosses
/// ownship's track line ahead (`d`, −1 when not ahead) and its turn rate (§8.7.4
/// item 5 table).
fn standon_band(p: &ModeParams, rb: f64, d: f64, rate: Option<f64>) -> Submode {
    use Submode as S;
    let below = |k: f64| rate.is_some_and(|r| r < k);
    let (min, max) = (p.min_util, p.max_util);
    let half = (max + min) / 2.0;
    let pick = |cond: bool, yes: Submode, no: Submode| if cond { yes } else { no };
    if rb > 350.0 {
        if d >= min {
            pick(below(0.0), S::Bow, S::UnsureBow)
        } else if d > 0.0 {
            pick(below(0.0), S::UnsureBow, S::Unsure)
        } else {
            S::UnsureStern
        }
    } else if rb > 315.0 {
        if d >= half {
            pick(below(3.0), S::Bow, S::UnsureBow)
        } else if d >= min {
            pick(below(0.1), S::Bow, S::UnsureBow)
        } else if d > 0.0 {
            pick(below(0.0), S::UnsureBow, S::Unsure)
        } else {
            S::Stern
        }
    } else if rb >= 270.0 {
        if d >= max {
            S::Bow
        } else if d >= half {
            pick(below(0.1), S::Bow, S::UnsureBow)
        } else if d > 0.0 {
            pick(below(0.0), S::UnsureBow, S::Unsure)
        } else {
            S::Stern
        }
    } else if d >= half {
        pick(below(0.1), S::UnsureBow, S::Unsure)
    } else if d > 0.0 {
        S::Unsure
    } else {
        S::Stern
    }
}

/// The contact's turn rate (deg/s) over a `(heading, time)` history: the sum of the
/// wrapped successive heading changes over the time spanned; `None` with fewer than
/// two samples or a span under `min_secs`.
pub fn heading_rate(hist: &std::collections::VecDeque<(f64, f64)>, min_secs: f64) -> Option<f64> {
    if hist.len() <= 1 {
        return None;
    }
    let (first, last) = (hist.front()?.1, hist.back()?.1);
    let span = last - first;
    if span < min_secs {
        return None;
    }
    let mut turn = 0.0;
    for (a, b) in hist.iter().zip(hist.iter().skip(1)) {
        let mut d = b.0 - a.0;
        if d < -180.0 {
            d += 360.0;
        } else if d > 180.0 {
            d -= 360.0;
        }
        turn += d;
    }
    Some(turn / span)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviors::contact_base::ContactState;
    use crate::contacts::cpa_engine::rel_bearing;
    use crate::contacts::CpaEngine;

    const P: ModeParams = ModeParams {
        outer: 80.0,
        min_util: 10.0,
        max_util: 18.0,
        giveway_bow_dist: -1.0,
    };

    /// The contact state of ownship (x, y, h, v) and the contact (x, y, h, v), as the
    /// contact base computes it.
    fn state(os: (f64, f64, f64, f64), cn: (f64, f64, f64, f64)) -> ContactState {
        let e = CpaEngine::new(os.0, os.1, cn.0, cn.1, cn.2, cn.3);
        let rv = CpaEngine::new(cn.0, cn.1, os.0, os.1, os.2, os.3);
        ContactState {
            range: e.range(),
            os_cn_rel_bng: rel_bearing(os.0, os.1, os.2, cn.0, cn.1),
            cn_os_rel_bng: rel_bearing(cn.0, cn.1, cn.2, os.0, os.1),
            rate_of_closure: e.eval_roc(os.2, os.3),
            os_aft_of_cn: e.aft_of_contact(),
            os_fore_of_cn: e.fore_of_contact(),
            os_port_of_cn: e.port_of_contact(),
            os_star_of_cn: e.starboard_of_contact(),
            cn_port_of_os: rv.port_of_contact(),
            cn_star_of_os: rv.starboard_of_contact(),
            os_passes_cn: e.passes_port_or_star(os.2, os.3),
            cn_passes_os: rv.passes_port_or_star(cn.2, cn.3),
            os_crosses_cn: e.crosses_bow_or_stern(os.2, os.3),
            os_crosses_cn_bow: e.crosses_bow(os.2, os.3),
            os_crosses_cn_bow_dist: e.crosses_bow_dist(os.2, os.3),
            cn_crosses_os: rv.crosses_bow_or_stern(cn.2, cn.3),
            cn_crosses_os_bow_dist: rv.crosses_bow_dist(cn.2, cn.3),
            os_curr_cpa_dist: e.eval_cpa(os.2, os.3, 120.0),
            range_gamma: e.range_gamma(),
            ..Default::default()
        }
    }

    fn classify(m: &mut ModeState, st: &ContactState) -> Notes {
        let s = Situation {
            st,
            crossed: false,
            turn_gap: st.range_gamma,
            os_spd_in_cn_hdg: 0.0,
            cn_turn_rate: None,
        };
        m.update(&P, &s)
    }

    fn fresh(os: (f64, f64, f64, f64), cn: (f64, f64, f64, f64)) -> ModeState {
        let mut m = ModeState::default();
        classify(&mut m, &state(os, cn));
        m
    }

    #[test]
    fn head_on_entry_and_release() {
        // Contact 60 m dead ahead on a reciprocal course.
        let mut m = ModeState::default();
        let n = classify(
            &mut m,
            &state((0.0, 0.0, 0.0, 2.0), (1.0, 60.0, 180.0, 2.0)),
        );
        assert_eq!((m.mode, m.sub), (Mode::HeadOn, Submode::None));
        assert_eq!(n.headon, ["entered head-on mode"]);
        // Head-on has no range release: tracked up to twice the outer distance on
        // entry, kept at any range while closing.
        let mut far = ModeState::default();
        classify(
            &mut far,
            &state((0.0, 0.0, 0.0, 2.0), (0.0, 150.0, 180.0, 2.0)),
        );
        assert_eq!(far.mode, Mode::HeadOn);
        let n = classify(
            &mut far,
            &state((0.0, 0.0, 0.0, 2.0), (0.0, 170.0, 180.0, 2.0)),
        );
        assert_eq!(far.mode, Mode::HeadOn);
        assert!(n.headon.is_empty());
        let mut too_far = ModeState::default();
        let n = classify(
            &mut too_far,
            &state((0.0, 0.0, 0.0, 2.0), (0.0, 170.0, 180.0, 2.0)),
        );
        assert_eq!(n.headon, ["not entered due to range"]);
        assert_eq!(too_far.mode, Mode::None, "beyond outer: no cpa either");
        // Opened after passing port to port: released, then plain CPA.
        let n = classify(
            &mut m,
            &state((0.0, 0.0, 0.0, 2.0), (-15.0, -20.0, 180.0, 2.0)),
        );
        assert_eq!(
            n.headon,
            [
                "release due to opening range",
                "release due to os aft of cn"
            ]
        );
        assert_eq!(m.mode, Mode::Cpa);
        // 13° off the bow is not head-on.
        let m = fresh(
            (0.0, 0.0, 0.0, 2.0),
            (
                60.0 * 13f64.to_radians().sin(),
                60.0 * 13f64.to_radians().cos(),
                180.0,
                2.0,
            ),
        );
        assert_ne!(m.mode, Mode::HeadOn);
    }

    #[test]
    fn head_on_releases_when_passing_starboard_to_starboard() {
        let mut m = ModeState {
            mode: Mode::HeadOn,
            sub: Submode::None,
        };
        // Contact 30° on ownship's starboard bow, heading south: ownship is on the
        // contact's starboard side too.
        let st = state((0.0, 0.0, 0.0, 2.0), (20.0, 40.0, 180.0, 2.0));
        assert!(st.os_star_of_cn && st.cn_star_of_os);
        let n = classify(&mut m, &st);
        assert_eq!(n.headon, ["release due to passing to port"]);
        assert_ne!(m.mode, Mode::HeadOn);
    }

    #[test]
    fn crossing_from_starboard_is_give_way() {
        // Contact 50 m off the starboard beam-ish (45°), heading west: it sees
        // ownship on its port bow.
        let m = fresh((0.0, 0.0, 0.0, 2.0), (35.0, 35.0, 270.0, 2.0));
        assert_eq!(m.mode, Mode::GiveWay);
        assert_eq!(m.sub, Submode::Stern);
        assert_eq!(mode_id(m.mode, m.sub), 20);
    }

    #[test]
    fn give_way_crosses_the_bow_when_already_well_ahead() {
        // Contact far off the starboard beam, slow: ownship crosses its bow by far
        // more than (2·18 + 10)/3 m.
        let mut m = ModeState::default();
        let st = state((0.0, 0.0, 10.0, 2.0), (60.0, 10.0, 300.0, 0.3));
        assert!(st.os_crosses_cn_bow, "{st:?}");
        let n = classify(&mut m, &st);
        assert_eq!((m.mode, m.sub), (Mode::GiveWay, Submode::Bow));
        assert!(n.xcn_bow_dist.unwrap() > P.acceptable_bow_dist());
        assert!(n.xcn_bow_turn_gap.is_some());
    }

    #[test]
    fn give_way_alternates_with_cpa_while_opening() {
        let mut m = ModeState {
            mode: Mode::GiveWay,
            sub: Submode::Stern,
        };
        // Still inside the give-way sector but opening (ownship turned away west).
        let st = state((0.0, 0.0, 300.0, 2.0), (35.0, 35.0, 270.0, 0.3));
        assert!(st.rate_of_closure < 0.0);
        classify(&mut m, &st);
        assert_eq!(m.mode, Mode::Cpa, "released on opening range");
        classify(&mut m, &st);
        assert_eq!(
            m.mode,
            Mode::GiveWay,
            "re-entered: no closing test on entry"
        );
        classify(&mut m, &st);
        assert_eq!(m.mode, Mode::Cpa);
    }

    #[test]
    fn crossing_from_port_is_stand_on_and_then_in_extremis() {
        // Contact 45° on the port bow heading east: ownship stands on.
        let m = fresh((0.0, 0.0, 0.0, 2.0), (-40.0, 40.0, 90.0, 2.0));
        assert_eq!(m.mode, Mode::StandOn);
        assert!(
            matches!(
                m.sub,
                Submode::Unsure
                    | Submode::UnsureBow
                    | Submode::UnsureStern
                    | Submode::Bow
                    | Submode::Stern
            ),
            "{:?}",
            m.sub
        );
        // Close and on a collision course: in extremis.
        let mut m = m;
        classify(
            &mut m,
            &state((0.0, 0.0, 0.0, 2.0), (-10.0, 10.0, 90.0, 2.0)),
        );
        assert_eq!((m.mode, m.sub), (Mode::StandOn, Submode::InExtremis));
        assert_eq!(mode_id(m.mode, m.sub), 31);
        // Geometry leaves the entry sector while still closing: mode and submode kept.
        let st = state((0.0, 0.0, 0.0, 2.0), (-3.0, 12.0, 170.0, 2.0));
        assert!(st.rate_of_closure >= 0.0);
        classify(&mut m, &st);
        assert_eq!((m.mode, m.sub), (Mode::StandOn, Submode::InExtremis));
        // Opening beyond the collision distance: released.
        classify(
            &mut m,
            &state((0.0, 0.0, 0.0, 2.0), (20.0, -15.0, 90.0, 2.0)),
        );
        assert_ne!(m.mode, Mode::StandOn);
    }

    #[test]
    fn overtaking_and_side_hysteresis() {
        // Contact 50 m ahead, slightly to starboard, same heading, slower.
        let mut m = ModeState::default();
        classify(&mut m, &state((0.0, 0.0, 0.0, 2.0), (4.0, 50.0, 0.0, 0.5)));
        assert_eq!(m.mode, Mode::Overtaking);
        assert_eq!(
            m.sub,
            Submode::Port,
            "contact to starboard: pass its port side"
        );
        assert_eq!(mode_id(m.mode, m.sub), 43);
        // The contact drifts to ownship's port bow by less than 5°: submode kept.
        classify(&mut m, &state((0.0, 0.0, 0.0, 2.0), (-2.0, 45.0, 0.0, 0.5)));
        assert_eq!(m.sub, Submode::Port);
        // More than 5° to port: pass on its starboard side.
        classify(&mut m, &state((0.0, 0.0, 0.0, 2.0), (-6.0, 45.0, 0.0, 0.5)));
        assert_eq!(
            m.sub,
            Submode::Starboard,
            "rel bearing in (180, 355): starboard"
        );
        classify(&mut m, &state((0.0, 0.0, 0.0, 2.0), (2.0, 40.0, 0.0, 0.5)));
        assert_eq!(m.sub, Submode::Port, "back within 5° of the bow");
        // Past it and opening: released, plain CPA.
        classify(&mut m, &state((0.0, 0.0, 0.0, 2.0), (3.0, -30.0, 0.0, 0.5)));
        assert_eq!((m.mode, m.sub), (Mode::Cpa, Submode::None));
    }

    #[test]
    fn being_overtaken_is_stand_on_ot() {
        // A faster contact 40 m astern, 3 m to port, same heading.
        let m = fresh((0.0, 0.0, 0.0, 1.0), (-3.0, -40.0, 0.0, 2.5));
        assert_eq!((m.mode, m.sub), (Mode::StandOnOt, Submode::Port));
        assert_eq!(mode_id(m.mode, m.sub), 0);
        // Close with a collision-course CPA: in extremis.
        let m = fresh((0.0, 0.0, 0.0, 1.0), (0.0, -15.0, 0.0, 2.5));
        assert_eq!((m.mode, m.sub), (Mode::StandOnOt, Submode::InExtremis));
    }

    #[test]
    fn catch_all_and_range() {
        // Contact opening astern-abeam: none of the rules, plain CPA inside outer.
        let m = fresh((0.0, 0.0, 0.0, 2.0), (30.0, -30.0, 135.0, 1.0));
        assert_eq!(m.mode, Mode::Cpa);
        let m = fresh((0.0, 0.0, 0.0, 2.0), (90.0, -30.0, 135.0, 1.0));
        assert_eq!(m.mode, Mode::None);
    }

    #[test]
    fn standon_band_table() {
        let p = P;
        assert_eq!(standon_band(&p, 355.0, 12.0, Some(-1.0)), Submode::Bow);
        assert_eq!(standon_band(&p, 355.0, 12.0, None), Submode::UnsureBow);
        assert_eq!(standon_band(&p, 355.0, 5.0, None), Submode::Unsure);
        assert_eq!(standon_band(&p, 355.0, -1.0, None), Submode::UnsureStern);
        assert_eq!(standon_band(&p, 330.0, 15.0, Some(2.0)), Submode::Bow);
        assert_eq!(standon_band(&p, 330.0, 11.0, Some(0.5)), Submode::UnsureBow);
        assert_eq!(standon_band(&p, 330.0, -1.0, None), Submode::Stern);
        assert_eq!(standon_band(&p, 300.0, 20.0, None), Submode::Bow);
        assert_eq!(standon_band(&p, 300.0, 15.0, Some(0.0)), Submode::Bow);
        assert_eq!(standon_band(&p, 260.0, 15.0, Some(0.0)), Submode::UnsureBow);
        assert_eq!(standon_band(&p, 260.0, 5.0, None), Submode::Unsure);
        assert_eq!(standon_band(&p, 260.0, -1.0, None), Submode::Stern);
    }

    #[test]
    fn turn_rate_needs_four_seconds() {
        let mut h = std::collections::VecDeque::new();
        h.push_back((350.0, 0.0));
        h.push_back((10.0, 2.0));
        assert_eq!(heading_rate(&h, 4.0), None);
        h.push_back((20.0, 4.0));
        assert_eq!(heading_rate(&h, 4.0), Some(7.5), "wraps through north");
    }

    #[test]
    fn forced_modes_validate() {
        assert_eq!(Mode::parse_forced("standon_ot"), None);
        assert_eq!(Submode::parse_for(Mode::GiveWay, "port"), None);
        assert_eq!(
            Submode::parse_for(Mode::StandOn, "inextremis"),
            Some(Submode::InExtremis)
        );
    }
}
