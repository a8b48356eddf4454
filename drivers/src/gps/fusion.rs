//! Fusing NMEA sentences into readings (platforms spec §3; issue 11): a receiver and a
//! compass say the same things several ways (position in GGA, GNS and RMC; course and
//! speed in RMC and VTG; heading in HDT, THS, HDG or, at speed, the course over ground),
//! and the back seat wants each quantity once, from the best source that is talking.
//!
//! Sans-IO and allocation-free: [`Fusion::on_sentence`] takes a decoded sentence and the
//! time it arrived and appends at most one [`Reading`] of each kind to a caller's buffer.
//!
//! * **Position.** Ranked GGA > GNS > RMC. A sentence speaks only when no better-ranked
//!   one has spoken within `source_timeout`, so a receiver sending GGA and RMC each epoch
//!   yields one fix per epoch, from GGA (which has quality, satellites and HDOP), and a
//!   receiver sending only RMC still works. A GGA of quality 0 (or, unless
//!   `accept_estimated`, 6 dead reckoning / 7 manual / 8 simulated), an RMC of status `V`
//!   or FAA mode `N`/`E`/`M`/`S`, a GNS whose constellations all lack a fix, or any of them
//!   without a position, is reported as a [`FixQuality::NoFix`] fix: not navigation
//!   (`GPS_QUALITY` 0, no `NAV_*`), but it still holds the rank, so a worse-ranked
//!   sentence cannot override the receiver's own verdict.
//! * **Course and speed.** Ranked RMC > VTG, the same way; VTG's speed in knots, else
//!   km/h. An invalid RMC or a VTG of mode `N` says nothing.
//! * **Heading.** The configured priority list (e.g. `hdt, ths, hdg, cog`): a source
//!   speaks when no source earlier in the list gave a *valid* heading within
//!   `source_timeout`. HDT: the heading as given. THS: only mode `A` (or no mode). HDG:
//!   sensor + deviation (the sentence's, else the configured one, else 0) + variation (the
//!   sentence's, else the last RMC's, else the configured one; with none known there is no
//!   true heading and the source is silent). COG: the reported course/speed sentence's
//!   course, only at or above `cog_min_speed_mps`.

use arrayvec::ArrayVec;
use backseat_protocols::msg::{CourseSpeed, FixQuality, Heading, HeadingSource, NavFix, Reading};
use backseat_protocols::nmea0183::{
    FaaMode, Gga, GgaQuality, Gns, Hdg, Rmc, Sentence, Status, Ths, Vtg,
};
use tokio::time::{Duration, Instant};

/// Metres per second in one knot.
pub const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;

/// An angle in degrees brought into [0, 360). `rem_euclid` alone is not enough: for a
/// tiny negative angle (`HDT,-1e-20`) the sum rounds up to 360, which is 0.
pub fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// A heading source a driver can be told to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HeadingKind {
    /// `HDT`.
    Hdt,
    /// `THS`.
    Ths,
    /// `HDG` corrected by deviation and variation.
    Hdg,
    /// Course over ground above a speed.
    Cog,
}

impl HeadingKind {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            HeadingKind::Hdt => "hdt",
            HeadingKind::Ths => "ths",
            HeadingKind::Hdg => "hdg",
            HeadingKind::Cog => "cog",
        }
    }

    /// From a config name.
    pub fn from_name(s: &str) -> Option<HeadingKind> {
        Some(match s.to_ascii_lowercase().as_str() {
            "hdt" => HeadingKind::Hdt,
            "ths" => HeadingKind::Ths,
            "hdg" => HeadingKind::Hdg,
            "cog" => HeadingKind::Cog,
            _ => return None,
        })
    }

    fn source(self) -> HeadingSource {
        match self {
            HeadingKind::Hdt => HeadingSource::Hdt,
            HeadingKind::Ths => HeadingSource::Ths,
            HeadingKind::Hdg => HeadingSource::Hdg,
            HeadingKind::Cog => HeadingSource::Cog,
        }
    }
}

/// Most heading sources in a priority list (there are four kinds).
pub const MAX_HEADING_SOURCES: usize = 4;

/// How sentences are fused.
#[derive(Debug, Clone, PartialEq)]
pub struct FusionConfig {
    /// Heading sources, best first; kinds not listed are ignored.
    pub heading: ArrayVec<HeadingKind, MAX_HEADING_SOURCES>,
    /// Course over ground is a heading only at or above this speed over ground, m/s.
    pub cog_min_speed_mps: f64,
    /// A better-ranked source that spoke within this long keeps worse ones quiet.
    pub source_timeout: Duration,
    /// Deviation for HDG sentences that give none, degrees (east positive).
    pub deviation_deg: Option<f64>,
    /// Variation when neither the HDG nor an RMC gives one, degrees (east positive).
    pub variation_deg: Option<f64>,
    /// Whether estimated (dead-reckoning), manual and simulated fixes count as navigation.
    pub accept_estimated: bool,
}

impl Default for FusionConfig {
    fn default() -> Self {
        let mut heading = ArrayVec::new();
        heading.extend([
            HeadingKind::Hdt,
            HeadingKind::Ths,
            HeadingKind::Hdg,
            HeadingKind::Cog,
        ]);
        FusionConfig {
            heading,
            cog_min_speed_mps: 0.5,
            source_timeout: Duration::from_secs(2),
            deviation_deg: None,
            variation_deg: None,
            accept_estimated: false,
        }
    }
}

/// Position sentences, best first.
const FIX_RANKS: usize = 3;
const RANK_GGA: usize = 0;
const RANK_GNS: usize = 1;
const RANK_RMC: usize = 2;
/// Course/speed sentences, best first.
const CS_RANKS: usize = 2;
const CS_RMC: usize = 0;
const CS_VTG: usize = 1;

/// The fusion state of one device.
#[derive(Debug, Clone)]
pub struct Fusion {
    cfg: FusionConfig,
    fix_seen: [Option<Instant>; FIX_RANKS],
    cs_seen: [Option<Instant>; CS_RANKS],
    heading_seen: [Option<Instant>; MAX_HEADING_SOURCES],
    rmc_variation: Option<(f64, Instant)>,
}

/// What one sentence produced: at most a fix, a course/speed and a heading.
pub type Fused = ArrayVec<Reading, 3>;

fn fresh(t: Option<Instant>, now: Instant, within: Duration) -> bool {
    t.is_some_and(|t| now.saturating_duration_since(t) <= within)
}

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|v| v.is_finite())
}

impl Fusion {
    /// Fusion with `cfg`.
    pub fn new(cfg: FusionConfig) -> Fusion {
        Fusion {
            cfg,
            fix_seen: [None; FIX_RANKS],
            cs_seen: [None; CS_RANKS],
            heading_seen: [None; MAX_HEADING_SOURCES],
            rmc_variation: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &FusionConfig {
        &self.cfg
    }

    /// Forget which sources were talking (after a reconnect).
    pub fn reset(&mut self) {
        self.fix_seen = [None; FIX_RANKS];
        self.cs_seen = [None; CS_RANKS];
        self.heading_seen = [None; MAX_HEADING_SOURCES];
        self.rmc_variation = None;
    }

    /// Fuse one sentence that arrived at `now`; readings go to `out`.
    pub fn on_sentence(&mut self, s: &Sentence<'_>, now: Instant, out: &mut Fused) {
        match s {
            Sentence::Gga(g) => self.fix(RANK_GGA, now, out, || gga_fix(g)),
            Sentence::Gns(g) => self.fix(RANK_GNS, now, out, || gns_fix(g)),
            Sentence::Rmc(r) => {
                if let Some(v) = finite(r.magnetic_variation_deg) {
                    self.rmc_variation = Some((v, now));
                }
                self.fix(RANK_RMC, now, out, || rmc_fix(r));
                let cs = rmc_course(r);
                self.course(CS_RMC, cs, now, out);
            }
            Sentence::Vtg(v) => self.course(CS_VTG, vtg_course(v), now, out),
            Sentence::Hdt(h) => self.heading(HeadingKind::Hdt, finite(h.heading_deg), now, out),
            Sentence::Ths(t) => self.heading(HeadingKind::Ths, ths_heading(t), now, out),
            Sentence::Hdg(h) => {
                let var = self.variation(now);
                let hd = self.hdg_heading(h, var);
                self.heading(HeadingKind::Hdg, hd, now, out)
            }
            _ => {}
        }
    }

    fn fix(&mut self, rank: usize, now: Instant, out: &mut Fused, make: impl FnOnce() -> NavFix) {
        let within = self.cfg.source_timeout;
        if self.fix_seen[..rank].iter().any(|t| fresh(*t, now, within)) {
            return;
        }
        self.fix_seen[rank] = Some(now);
        let mut f = make();
        if !f.quality.is_fix()
            || !f.lat_deg.is_finite()
            || !f.lon_deg.is_finite()
            || f.lat_deg.abs() > 90.0
            || f.lon_deg.abs() > 180.0
            || (!self.cfg.accept_estimated && is_estimated(f.quality))
        {
            f.quality = FixQuality::NoFix;
        }
        out.push(Reading::Fix(f));
    }

    fn course(&mut self, rank: usize, cs: Option<CourseSpeed>, now: Instant, out: &mut Fused) {
        let Some(cs) = cs else { return };
        let within = self.cfg.source_timeout;
        if self.cs_seen[..rank].iter().any(|t| fresh(*t, now, within)) {
            return;
        }
        self.cs_seen[rank] = Some(now);
        out.push(Reading::CourseSpeed(cs));
        let cog = cs
            .cog_deg
            .filter(|_| cs.sog_mps >= self.cfg.cog_min_speed_mps);
        self.heading(HeadingKind::Cog, cog, now, out);
    }

    fn heading(&mut self, kind: HeadingKind, deg: Option<f64>, now: Instant, out: &mut Fused) {
        let Some(prio) = self.cfg.heading.iter().position(|k| *k == kind) else {
            return;
        };
        let Some(deg) = deg.filter(|d| d.is_finite()) else {
            return;
        };
        let within = self.cfg.source_timeout;
        if self.heading_seen[..prio]
            .iter()
            .any(|t| fresh(*t, now, within))
        {
            return;
        }
        self.heading_seen[prio] = Some(now);
        out.push(Reading::Heading(Heading {
            heading_deg: wrap_deg(deg),
            source: kind.source(),
        }));
    }

    /// The variation for HDG when the sentence has none: the last RMC's (if recent),
    /// else the configured one.
    fn variation(&self, now: Instant) -> Option<f64> {
        match self.rmc_variation {
            Some((v, t)) if now.saturating_duration_since(t) <= self.cfg.source_timeout * 5 => {
                Some(v)
            }
            _ => self.cfg.variation_deg,
        }
    }

    fn hdg_heading(&self, h: &Hdg, fallback_variation: Option<f64>) -> Option<f64> {
        let mut h = *h;
        if h.deviation_deg.is_none() {
            h.deviation_deg = self.cfg.deviation_deg;
        }
        h.true_heading_deg(fallback_variation)
    }
}

fn is_estimated(q: FixQuality) -> bool {
    matches!(
        q,
        FixQuality::DeadReckoning | FixQuality::Manual | FixQuality::Simulation
    )
}

fn gga_quality(q: GgaQuality) -> FixQuality {
    FixQuality::from_gga(q.as_u8()).unwrap_or(FixQuality::NoFix)
}

fn faa_quality(m: FaaMode) -> FixQuality {
    match m {
        FaaMode::Autonomous => FixQuality::Gps,
        FaaMode::Differential => FixQuality::Dgps,
        FaaMode::Precise => FixQuality::Pps,
        FaaMode::FixedRtk => FixQuality::RtkFixed,
        FaaMode::FloatRtk => FixQuality::RtkFloat,
        FaaMode::Estimated => FixQuality::DeadReckoning,
        FaaMode::Manual => FixQuality::Manual,
        FaaMode::Simulator => FixQuality::Simulation,
        FaaMode::NoFix => FixQuality::NoFix,
    }
}

fn position(lat: Option<f64>, lon: Option<f64>) -> (f64, f64) {
    (lat.unwrap_or(f64::NAN), lon.unwrap_or(f64::NAN))
}

fn gga_fix(g: &Gga) -> NavFix {
    let (lat_deg, lon_deg) = position(g.lat_deg, g.lon_deg);
    NavFix {
        lat_deg,
        lon_deg,
        alt_m: finite(g.altitude_m),
        quality: g.quality.map_or(FixQuality::NoFix, gga_quality),
        sats: g.satellites,
        hdop: finite(g.hdop),
        utc_secs_of_day: g.time.map(|t| t.seconds_of_day()),
    }
}

fn gns_fix(g: &Gns) -> NavFix {
    let (lat_deg, lon_deg) = position(g.lat_deg, g.lon_deg);
    // The best constellation's mode stands for the fix.
    let quality = g
        .mode
        .and_then(|m| {
            m.modes()
                .filter(|m| m.is_valid())
                .map(faa_quality)
                .next()
                .or_else(|| m.modes().map(faa_quality).find(|q| q.is_fix()))
        })
        .unwrap_or(FixQuality::NoFix);
    NavFix {
        lat_deg,
        lon_deg,
        alt_m: finite(g.altitude_m),
        quality,
        sats: g.satellites,
        hdop: finite(g.hdop),
        utc_secs_of_day: g.time.map(|t| t.seconds_of_day()),
    }
}

fn rmc_valid(r: &Rmc) -> bool {
    r.status == Some(Status::Valid) && r.mode != Some(FaaMode::NoFix)
}

fn rmc_fix(r: &Rmc) -> NavFix {
    let (lat_deg, lon_deg) = position(r.lat_deg, r.lon_deg);
    let quality = if rmc_valid(r) {
        r.mode.map_or(FixQuality::Gps, faa_quality)
    } else {
        FixQuality::NoFix
    };
    NavFix {
        lat_deg,
        lon_deg,
        alt_m: None,
        quality,
        sats: None,
        hdop: None,
        utc_secs_of_day: r.time.map(|t| t.seconds_of_day()),
    }
}

fn rmc_course(r: &Rmc) -> Option<CourseSpeed> {
    if !rmc_valid(r) {
        return None;
    }
    let sog = finite(r.sog_kn)?;
    Some(CourseSpeed {
        cog_deg: finite(r.cog_deg).map(wrap_deg),
        sog_mps: sog * MPS_PER_KNOT,
    })
}

fn vtg_course(v: &Vtg) -> Option<CourseSpeed> {
    if v.mode == Some(FaaMode::NoFix) {
        return None;
    }
    let sog = finite(v.sog_kn)
        .map(|k| k * MPS_PER_KNOT)
        .or_else(|| finite(v.sog_kmh).map(|k| k / 3.6))?;
    Some(CourseSpeed {
        cog_deg: finite(v.cog_true_deg).map(wrap_deg),
        sog_mps: sog,
    })
}

fn ths_heading(t: &Ths) -> Option<f64> {
    if t.is_valid() {
        finite(t.heading_deg)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::nmea0183::{checksum, parse_line, Config};

    fn line(body: &str) -> String {
        format!("${body}*{:02X}", checksum(body.as_bytes()))
    }

    /// Feed `bodies` (one per 100 ms from `t0`) and collect the readings.
    fn run(f: &mut Fusion, t0: Instant, bodies: &[&str]) -> Vec<Reading> {
        let mut all = Vec::new();
        for (i, b) in bodies.iter().enumerate() {
            let l = line(b);
            let s = parse_line(l.as_bytes(), &Config::default()).unwrap();
            let mut out = Fused::new();
            f.on_sentence(&s, t0 + Duration::from_millis(100 * i as u64), &mut out);
            all.extend(out);
        }
        all
    }

    const GGA: &str = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
    const RMC: &str = "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W";
    const VTG: &str = "GPVTG,054.7,T,034.4,M,005.5,N,010.2,K";

    fn fixes(r: &[Reading]) -> Vec<NavFix> {
        r.iter()
            .filter_map(|r| match r {
                Reading::Fix(f) => Some(*f),
                _ => None,
            })
            .collect()
    }

    fn headings(r: &[Reading]) -> Vec<(HeadingSource, f64)> {
        r.iter()
            .filter_map(|r| match r {
                Reading::Heading(h) => Some((h.source, (h.heading_deg * 1e6).round() / 1e6)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn angles_are_below_360() {
        // Found by the gps_fusion fuzz target: -1e-20 + 360 rounds to 360.
        assert_eq!(wrap_deg(-1e-20), 0.0);
        assert_eq!(wrap_deg(360.0), 0.0);
        assert_eq!(wrap_deg(-90.0), 270.0);
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(
            &mut f,
            Instant::now(),
            &[
                "HEHDT,-0.00000000000000000001,T",
                "GPVTG,-0.00000000000000000001,T,,M,5.0,N,,K,A",
            ],
        );
        assert_eq!(headings(&r), [(HeadingSource::Hdt, 0.0)]);
        assert!(r.iter().any(|r| matches!(
            r,
            Reading::CourseSpeed(CourseSpeed { cog_deg: Some(c), .. }) if *c == 0.0
        )));
    }

    #[test]
    fn gga_speaks_for_the_position_and_rmc_for_course() {
        let mut f = Fusion::new(FusionConfig::default());
        let t0 = Instant::now();
        let r = run(&mut f, t0, &[GGA, RMC, VTG]);
        let fx = fixes(&r);
        assert_eq!(fx.len(), 1, "{r:?}");
        assert_eq!(fx[0].quality, FixQuality::Gps);
        assert!((fx[0].lat_deg - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert_eq!((fx[0].sats, fx[0].hdop), (Some(8), Some(0.9)));
        assert_eq!(
            fx[0].utc_secs_of_day,
            Some(12.0 * 3600.0 + 35.0 * 60.0 + 19.0)
        );
        // One course/speed (RMC's), the VTG one suppressed; COG above 0.5 m/s is a heading.
        let cs: Vec<_> = r
            .iter()
            .filter_map(|r| match r {
                Reading::CourseSpeed(c) => Some(*c),
                _ => None,
            })
            .collect();
        assert_eq!(cs.len(), 1);
        assert!((cs[0].sog_mps - 22.4 * MPS_PER_KNOT).abs() < 1e-12);
        assert_eq!(headings(&r), [(HeadingSource::Cog, 84.4)]);
    }

    #[test]
    fn worse_sources_take_over_when_better_ones_go_quiet() {
        let mut f = Fusion::new(FusionConfig::default());
        let t0 = Instant::now();
        assert_eq!(fixes(&run(&mut f, t0, &[GGA])).len(), 1);
        // RMC 1 s later: GGA still speaks for the position.
        let r = run(&mut f, t0 + Duration::from_secs(1), &[RMC]);
        assert!(fixes(&r).is_empty());
        // 3 s later (GGA quiet for more than source_timeout): RMC's position counts.
        let r = run(&mut f, t0 + Duration::from_secs(3), &[RMC]);
        assert_eq!(fixes(&r).len(), 1);
        assert_eq!(fixes(&r)[0].quality, FixQuality::Gps);
        // VTG speaks for course only when RMC has been quiet.
        let r = run(&mut f, t0 + Duration::from_secs(4), &[VTG]);
        assert!(r.is_empty(), "{r:?}");
        let r = run(&mut f, t0 + Duration::from_secs(6), &[VTG]);
        assert_eq!(headings(&r), [(HeadingSource::Cog, 54.7)]);
    }

    #[test]
    fn no_fix_quality_and_void_status_are_not_navigation() {
        let mut f = Fusion::new(FusionConfig::default());
        let t0 = Instant::now();
        let r = run(
            &mut f,
            t0,
            &["GPGGA,123519,4807.038,N,01131.000,E,0,00,,,M,,M,,", RMC],
        );
        // The GGA's verdict holds: RMC cannot override it.
        assert_eq!(fixes(&r).len(), 1);
        assert_eq!(fixes(&r)[0].quality, FixQuality::NoFix);
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(
            &mut f,
            t0,
            &["GPRMC,123519,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"],
        );
        assert_eq!(fixes(&r)[0].quality, FixQuality::NoFix);
        assert_eq!(r.len(), 1, "no course from a void RMC: {r:?}");
        // Dead reckoning is not navigation unless accepted.
        let dr = "GPGGA,123519,4807.038,N,01131.000,E,6,08,0.9,545.4,M,46.9,M,,";
        let mut f = Fusion::new(FusionConfig::default());
        assert_eq!(fixes(&run(&mut f, t0, &[dr]))[0].quality, FixQuality::NoFix);
        let mut f = Fusion::new(FusionConfig {
            accept_estimated: true,
            ..FusionConfig::default()
        });
        assert_eq!(
            fixes(&run(&mut f, t0, &[dr]))[0].quality,
            FixQuality::DeadReckoning
        );
        // A GGA with an empty position is no fix whatever its quality.
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(&mut f, t0, &["GPGGA,123519,,,,,1,08,0.9,,M,,M,,"]);
        assert_eq!(fixes(&r)[0].quality, FixQuality::NoFix);
    }

    #[test]
    fn gns_mode_strings() {
        let mut f = Fusion::new(FusionConfig::default());
        let t0 = Instant::now();
        let r = run(
            &mut f,
            t0,
            &["GNGNS,014035.00,4332.69262,S,17235.48549,E,NDA,12,0.9,10.0,,,,"],
        );
        assert_eq!(fixes(&r)[0].quality, FixQuality::Dgps);
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(
            &mut f,
            t0,
            &["GNGNS,014035.00,4332.69262,S,17235.48549,E,NNN,12,0.9,10.0,,,,"],
        );
        assert_eq!(fixes(&r)[0].quality, FixQuality::NoFix);
    }

    #[test]
    fn heading_priority_list() {
        let t0 = Instant::now();
        let hdt = "HEHDT,10.5,T";
        let ths = "INTHS,20.0,A";
        let ths_void = "INTHS,21.0,V";
        let hdg = "HCHDG,30.0,1.0,E,2.0,W";
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(&mut f, t0, &[hdg, ths, hdt, ths, hdg, hdt]);
        // HDG and THS speak until HDT starts, then only HDT.
        assert_eq!(
            headings(&r),
            [
                (HeadingSource::Hdg, 29.0),
                (HeadingSource::Ths, 20.0),
                (HeadingSource::Hdt, 10.5),
                (HeadingSource::Hdt, 10.5)
            ]
        );
        // A void THS does not count as talking.
        let mut f = Fusion::new(FusionConfig::default());
        let r = run(&mut f, t0, &[ths_void, hdg]);
        assert_eq!(headings(&r), [(HeadingSource::Hdg, 29.0)]);
        // A custom order: HDG before HDT; COG left out.
        let mut cfg = FusionConfig::default();
        cfg.heading.clear();
        cfg.heading.extend([HeadingKind::Hdg, HeadingKind::Hdt]);
        let mut f = Fusion::new(cfg);
        let r = run(&mut f, t0, &[hdt, hdg, hdt, RMC]);
        assert_eq!(
            headings(&r),
            [(HeadingSource::Hdt, 10.5), (HeadingSource::Hdg, 29.0)]
        );
    }

    #[test]
    fn hdg_variation_and_deviation() {
        let t0 = Instant::now();
        // No variation anywhere: no true heading.
        let mut f = Fusion::new(FusionConfig::default());
        assert!(headings(&run(&mut f, t0, &["HCHDG,100.0,,,,"])).is_empty());
        // Variation from the RMC (3.1 W), deviation from the config.
        let mut f = Fusion::new(FusionConfig {
            deviation_deg: Some(1.5),
            ..FusionConfig::default()
        });
        let r = run(&mut f, t0, &[RMC, "HCHDG,100.0,,,,"]);
        let h: Vec<_> = headings(&r)
            .into_iter()
            .filter(|h| h.0 == HeadingSource::Hdg)
            .collect();
        assert_eq!(h, [(HeadingSource::Hdg, 98.4)]);
        // Configured variation, wrapping below 0.
        let mut f = Fusion::new(FusionConfig {
            variation_deg: Some(-5.0),
            ..FusionConfig::default()
        });
        let r = run(&mut f, t0, &["HCHDG,2.0,,,,"]);
        assert_eq!(headings(&r), [(HeadingSource::Hdg, 357.0)]);
    }

    #[test]
    fn cog_only_at_speed() {
        let t0 = Instant::now();
        let mut f = Fusion::new(FusionConfig::default());
        // 0.5 kn is below 0.5 m/s.
        let r = run(&mut f, t0, &["GPVTG,054.7,T,034.4,M,000.5,N,000.9,K"]);
        assert!(headings(&r).is_empty());
        let r = run(&mut f, t0, &["GPVTG,054.7,T,034.4,M,,N,010.0,K"]);
        assert_eq!(headings(&r), [(HeadingSource::Cog, 54.7)]);
    }
}
