//! The NMEA GPS/compass twin (STYLE §2.5; platforms spec §3, §7; issue 11): a simulated
//! receiver and gyro that write `GGA`, `RMC`, `VTG` and `HDT` from the simulated
//! vehicle's true state ([`SimVehicle::state`]) to a pty master or any byte stream, as
//! a real one would to its serial port, so `backseat sim --platform nmea` runs the real
//! [`NmeaDriver`](super::NmeaDriver) over real bytes.
//!
//! [`NmeaTwin`] is the sans-IO part: [`NmeaTwin::step`] takes a state and returns the
//! bytes due at its time (each sentence has its own rate, in the vehicle's time, so the
//! output does not depend on how often it is polled). Optional, seeded faults: Gaussian
//! noise on position, heading and speed; dropouts (silences of `dropout_s`, starting at
//! `dropout_rate` per second on average); and corrupted bytes (a fraction of sentences
//! get one byte between `$` and `*` flipped, which the checksum catches). [`run_twin`]
//! polls the vehicle and writes to the stream until shutdown.
//!
//! Values are written as a receiver writes them: minutes of arc to 6 decimals (2 mm),
//! heading and course to 0.01°, speed to 0.001 kn, time to 0.01 s, with a date from
//! the vehicle's clock (Unix seconds).

use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::nmea0183::{
    Date, FaaMode, Gga, GgaQuality, Hdt, Rmc, Status, Talker, Time, Vtg,
};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use tokio::io::{AsyncWrite, AsyncWriteExt};
use tokio::sync::watch;

use super::fusion::MPS_PER_KNOT;
use crate::driver::shutdown_signalled;
use crate::twin::{SimVehicle, VehicleState};

/// The twin's settings (a `[twin]`-style table; every key has a default).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NmeaTwinConfig {
    /// GGA per second of vehicle time (0 = none).
    pub gga_hz: f64,
    /// RMC per second.
    pub rmc_hz: f64,
    /// VTG per second.
    pub vtg_hz: f64,
    /// HDT per second.
    pub hdt_hz: f64,
    /// Talker of the GNSS sentences.
    pub talker: String,
    /// Talker of HDT (a gyro: `HE`).
    pub heading_talker: String,
    /// GGA quality (0–8); 0 also makes RMC's status `V`.
    pub quality: u8,
    /// Satellites used.
    pub satellites: u8,
    /// HDOP.
    pub hdop: f64,
    /// Position noise, standard deviation in metres (each axis).
    pub position_noise_m: f64,
    /// Heading noise, standard deviation in degrees.
    pub heading_noise_deg: f64,
    /// Speed noise, standard deviation in m/s.
    pub speed_noise_mps: f64,
    /// Dropouts started per second of vehicle time, on average.
    pub dropout_rate: f64,
    /// How long a dropout lasts, s.
    pub dropout_s: f64,
    /// Fraction of sentences with one corrupted byte.
    pub corrupt_fraction: f64,
    /// Seed of the fault generator.
    pub seed: u64,
}

impl Default for NmeaTwinConfig {
    fn default() -> Self {
        NmeaTwinConfig {
            gga_hz: 10.0,
            rmc_hz: 10.0,
            vtg_hz: 10.0,
            hdt_hz: 10.0,
            talker: "GP".into(),
            heading_talker: "HE".into(),
            quality: 1,
            satellites: 10,
            hdop: 0.9,
            position_noise_m: 0.0,
            heading_noise_deg: 0.0,
            speed_noise_mps: 0.0,
            dropout_rate: 0.0,
            dropout_s: 1.0,
            corrupt_fraction: 0.0,
            seed: 1,
        }
    }
}

/// A twin setting that cannot work.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("NMEA twin: {0}")]
pub struct TwinConfigError(String);

/// What the twin has written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TwinStats {
    /// Sentences written (corrupted ones included).
    pub sentences: u64,
    /// Sentences written with a corrupted byte.
    pub corrupted: u64,
    /// Sentences not written because of a dropout.
    pub dropped: u64,
}

const GGA: usize = 0;
const RMC: usize = 1;
const VTG: usize = 2;
const HDT: usize = 3;

/// The sans-IO twin.
#[derive(Debug, Clone)]
pub struct NmeaTwin {
    cfg: NmeaTwinConfig,
    talker: Talker,
    heading_talker: Talker,
    quality: GgaQuality,
    periods: [Option<f64>; 4],
    next: [f64; 4],
    last_t: Option<f64>,
    dropout_until: f64,
    rng: Xoshiro256PlusPlus,
    buf: Vec<u8>,
    stats: TwinStats,
}

fn rate(name: &str, hz: f64) -> Result<Option<f64>, TwinConfigError> {
    if !(hz.is_finite() && (0.0..=1000.0).contains(&hz)) {
        return Err(TwinConfigError(format!(
            "{name} = {hz}: expected 0 to 1000 Hz"
        )));
    }
    Ok((hz > 0.0).then(|| 1.0 / hz))
}

fn non_negative(name: &str, v: f64) -> Result<(), TwinConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(TwinConfigError(format!("{name} = {v}: expected ≥ 0")))
    }
}

fn round(v: f64, decimals: i32) -> f64 {
    let k = 10f64.powi(decimals);
    (v * k).round() / k
}

/// The UTC time of day and date of Unix time `t` (seconds), to 0.01 s; no date outside
/// 1980–2079 (what RMC's `ddmmyy` can say).
pub fn utc(t: f64) -> (Option<Time>, Option<Date>) {
    if !t.is_finite() || t.abs() > 1e12 {
        return (None, None);
    }
    let cs = (t * 100.0).floor() as i64;
    let secs = cs.div_euclid(100);
    let frac = cs.rem_euclid(100) as u32;
    let day = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400) as u32;
    let time = Time::new(
        (sod / 3600) as u8,
        (sod / 60 % 60) as u8,
        (sod % 60) as u8,
        frac * 10_000_000,
    );
    let (y, m, d) = civil_from_days(day);
    // RMC's two-digit year covers 1980–2079.
    let date = u16::try_from(y)
        .ok()
        .filter(|y| (1980..2080).contains(y))
        .and_then(|y| Date::new(y, m as u8, d as u8));
    (time, date)
}

/// Days since 1970-01-01 to (year, month, day) in the proleptic Gregorian calendar
/// (the era arithmetic of Howard Hinnant's `civil_from_days`, written out here).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

impl NmeaTwin {
    /// A twin with `cfg`.
    pub fn new(cfg: &NmeaTwinConfig) -> Result<NmeaTwin, TwinConfigError> {
        let talker = Talker::new(&cfg.talker)
            .ok_or_else(|| TwinConfigError(format!("talker = {:?}: not a talker", cfg.talker)))?;
        let heading_talker = Talker::new(&cfg.heading_talker).ok_or_else(|| {
            TwinConfigError(format!(
                "heading_talker = {:?}: not a talker",
                cfg.heading_talker
            ))
        })?;
        let quality = (cfg.quality <= 8)
            .then(|| GgaQuality::from_byte(b'0' + cfg.quality))
            .flatten()
            .ok_or_else(|| TwinConfigError(format!("quality = {}: expected 0–8", cfg.quality)))?;
        for (n, v) in [
            ("hdop", cfg.hdop),
            ("position_noise_m", cfg.position_noise_m),
            ("heading_noise_deg", cfg.heading_noise_deg),
            ("speed_noise_mps", cfg.speed_noise_mps),
            ("dropout_rate", cfg.dropout_rate),
            ("dropout_s", cfg.dropout_s),
        ] {
            non_negative(n, v)?;
        }
        if !(0.0..=1.0).contains(&cfg.corrupt_fraction) {
            return Err(TwinConfigError(format!(
                "corrupt_fraction = {}: expected 0 to 1",
                cfg.corrupt_fraction
            )));
        }
        Ok(NmeaTwin {
            periods: [
                rate("gga_hz", cfg.gga_hz)?,
                rate("rmc_hz", cfg.rmc_hz)?,
                rate("vtg_hz", cfg.vtg_hz)?,
                rate("hdt_hz", cfg.hdt_hz)?,
            ],
            cfg: cfg.clone(),
            talker,
            heading_talker,
            quality,
            next: [f64::NEG_INFINITY; 4],
            last_t: None,
            dropout_until: f64::NEG_INFINITY,
            rng: Xoshiro256PlusPlus::seed_from_u64(cfg.seed),
            buf: Vec::with_capacity(512),
            stats: TwinStats::default(),
        })
    }

    /// How often to poll the vehicle, in its time: half the shortest sentence period.
    pub fn poll_period(&self) -> f64 {
        self.periods.iter().flatten().copied().fold(1.0, f64::min) / 2.0
    }

    /// What the twin has written.
    pub fn stats(&self) -> TwinStats {
        self.stats
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma <= 0.0 {
            return 0.0;
        }
        // Box–Muller.
        let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
        let u2: f64 = self.rng.random();
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The bytes due at `s.time_s` (empty when nothing is due, or the time has not
    /// moved since the last step).
    pub fn step(&mut self, s: &VehicleState) -> &[u8] {
        self.buf.clear();
        let t = s.time_s;
        if !t.is_finite() || self.last_t.is_some_and(|l| t <= l) {
            return &self.buf;
        }
        let dt = self.last_t.map_or(0.0, |l| t - l);
        self.last_t = Some(t);
        if self.cfg.dropout_rate > 0.0
            && t >= self.dropout_until
            && self.rng.random::<f64>() < 1.0 - (-self.cfg.dropout_rate * dt).exp()
        {
            self.dropout_until = t + self.cfg.dropout_s;
        }
        let mut due = [false; 4];
        for k in 0..4 {
            if let Some(p) = self.periods[k] {
                if t >= self.next[k] {
                    due[k] = true;
                    // Keep the rate; after a gap, start again from now.
                    self.next[k] = if t - self.next[k] > p {
                        t + p
                    } else {
                        self.next[k] + p
                    };
                }
            }
        }
        if t < self.dropout_until {
            self.stats.dropped += due.iter().filter(|d| **d).count() as u64;
            return &self.buf;
        }
        // One noisy reading of the state for every sentence of this epoch.
        let north = self.gauss(self.cfg.position_noise_m);
        let east = self.gauss(self.cfg.position_noise_m);
        let lat = s.lat_deg + north / 111_320.0;
        let lon = s.lon_deg + east / (111_320.0 * s.lat_deg.to_radians().cos().max(1e-6));
        let heading = round(
            (s.heading_deg + self.gauss(self.cfg.heading_noise_deg)).rem_euclid(360.0),
            2,
        )
        .rem_euclid(360.0);
        let sog_mps = (s.sog_mps + self.gauss(self.cfg.speed_noise_mps)).max(0.0);
        let sog_kn = round(sog_mps / MPS_PER_KNOT, 3);
        let cog = round(s.cog_deg.rem_euclid(360.0), 2).rem_euclid(360.0);
        let (time, date) = utc(t);
        let fix = self.quality.is_valid();
        let faa = match self.quality {
            GgaQuality::Invalid => FaaMode::NoFix,
            GgaQuality::DGps => FaaMode::Differential,
            GgaQuality::FixedRtk => FaaMode::FixedRtk,
            GgaQuality::FloatRtk => FaaMode::FloatRtk,
            GgaQuality::Pps => FaaMode::Precise,
            GgaQuality::Estimated => FaaMode::Estimated,
            GgaQuality::Manual => FaaMode::Manual,
            GgaQuality::Simulation => FaaMode::Simulator,
            GgaQuality::Gps => FaaMode::Autonomous,
        };
        for (k, due) in due.into_iter().enumerate() {
            if !due {
                continue;
            }
            let start = self.buf.len();
            match k {
                GGA => Gga {
                    time,
                    lat_deg: Some(lat),
                    lon_deg: Some(lon),
                    quality: Some(self.quality),
                    satellites: Some(self.cfg.satellites),
                    hdop: Some(round(self.cfg.hdop, 2)),
                    altitude_m: Some(round(-s.depth_m, 2)),
                    geoid_separation_m: Some(0.0),
                    ..Gga::new(self.talker)
                }
                .encode(&mut self.buf),
                RMC => Rmc {
                    time,
                    status: Some(if fix { Status::Valid } else { Status::Invalid }),
                    lat_deg: Some(lat),
                    lon_deg: Some(lon),
                    sog_kn: Some(sog_kn),
                    cog_deg: Some(cog),
                    date,
                    mode: Some(faa),
                    ..Rmc::new(self.talker)
                }
                .encode(&mut self.buf),
                VTG => Vtg {
                    cog_true_deg: Some(cog),
                    sog_kn: Some(sog_kn),
                    sog_kmh: Some(round(sog_mps * 3.6, 3)),
                    mode: Some(faa),
                    ..Vtg::new(self.talker)
                }
                .encode(&mut self.buf),
                HDT => Hdt {
                    talker: self.heading_talker,
                    heading_deg: Some(heading),
                }
                .encode(&mut self.buf),
                _ => continue,
            }
            self.stats.sentences += 1;
            if self.cfg.corrupt_fraction > 0.0
                && self.rng.random::<f64>() < self.cfg.corrupt_fraction
            {
                // A byte between `$` and `*`: whatever it becomes, the sentence is
                // rejected (checksum, start byte or line ending) and the next is intact.
                let star = self.buf[start..]
                    .iter()
                    .rposition(|&b| b == b'*')
                    .map_or(self.buf.len(), |i| start + i);
                if star > start + 1 {
                    let i = self.rng.random_range(start + 1..star);
                    self.buf[i] ^= self.rng.random_range(1..=255u8);
                    self.stats.corrupted += 1;
                }
            }
        }
        &self.buf
    }
}

/// Write `twin`'s sentences for `vehicle` to `out` until shutdown, polling every `poll`
/// of wall time (the vehicle's time decides what is due). Ends with the stream's error
/// if a write fails.
pub async fn run_twin<W: AsyncWrite + Unpin>(
    mut twin: NmeaTwin,
    vehicle: Arc<dyn SimVehicle>,
    mut out: W,
    poll: Duration,
    mut shutdown: watch::Receiver<bool>,
) -> std::io::Result<TwinStats> {
    let mut iv = tokio::time::interval(poll.max(Duration::from_micros(100)));
    iv.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = shutdown_signalled(&mut shutdown) => return Ok(twin.stats()),
            _ = iv.tick() => {
                let s = vehicle.state();
                let bytes = twin.step(&s);
                if !bytes.is_empty() {
                    tokio::select! {
                        r = out.write_all(bytes) => r?,
                        _ = shutdown_signalled(&mut shutdown) => return Ok(twin.stats()),
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use backseat_protocols::nmea0183::{Config, Decoder, Item, Sentence};

    fn state(t: f64) -> VehicleState {
        VehicleState {
            time_s: t,
            lat_deg: 43.8253,
            lon_deg: -70.3304,
            heading_deg: 359.999,
            cog_deg: 12.345,
            sog_mps: 1.5,
            speed_mps: 1.5,
            ..VehicleState::default()
        }
    }

    fn decode(bytes: &[u8]) -> (Vec<String>, u64) {
        let mut d = Decoder::new(Config::default());
        d.push(bytes);
        let mut kinds = Vec::new();
        while let Some(i) = d.next_item() {
            if let Item::Sentence(s) = i {
                kinds.push(s.kind().to_string());
            }
        }
        (kinds, d.stats().rejected)
    }

    #[test]
    fn dates_and_times() {
        // 2026-12-17T16:54:09.25Z
        let (t, d) = utc(1_797_526_449.25);
        let t = t.unwrap();
        assert_eq!(
            (t.hour, t.minute, t.second, t.nanos),
            (16, 54, 9, 250_000_000)
        );
        assert_eq!(d, Date::new(2026, 12, 17));
        // 1970 is outside RMC's two-digit years: no date, but a time.
        assert_eq!(utc(0.0), (Time::new(0, 0, 0, 0), None));
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }

    #[test]
    fn rates_are_in_vehicle_time() {
        let mut tw = NmeaTwin::new(&NmeaTwinConfig {
            gga_hz: 10.0,
            rmc_hz: 1.0,
            vtg_hz: 0.0,
            hdt_hz: 5.0,
            ..NmeaTwinConfig::default()
        })
        .unwrap();
        assert!((tw.poll_period() - 0.05).abs() < 1e-12);
        let mut all = Vec::new();
        // Polled every 10 ms for 10 s of vehicle time.
        for i in 0..1000 {
            all.extend_from_slice(tw.step(&state(1_797_526_449.0 + f64::from(i) * 0.01)));
        }
        let (kinds, rejected) = decode(&all);
        assert_eq!(rejected, 0);
        let n = |k: &str| kinds.iter().filter(|x| *x == k).count();
        assert_eq!((n("GGA"), n("RMC"), n("VTG"), n("HDT")), (100, 10, 0, 50));
        // The same time again writes nothing.
        assert!(tw.step(&state(1_797_526_449.0 + 9.99)).is_empty());
    }

    #[test]
    fn what_it_writes_reads_back_to_the_state() {
        let mut tw = NmeaTwin::new(&NmeaTwinConfig::default()).unwrap();
        let bytes = tw.step(&state(1_797_526_449.0)).to_vec();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(
            text.starts_with("$GPGGA,165409.00,4349.518000,N,07019.824000,W,1,10,0.9,"),
            "{text}"
        );
        assert!(text.contains("$HEHDT,0,T*"), "{text}");
        let mut d = Decoder::new(Config::default());
        d.push(&bytes);
        let mut seen = 0;
        while let Some(Item::Sentence(s)) = d.next_item() {
            seen += 1;
            match s {
                Sentence::Rmc(r) => {
                    assert!((r.sog_kn.unwrap() * MPS_PER_KNOT - 1.5).abs() < 1e-3);
                    assert_eq!(r.cog_deg, Some(12.35));
                    assert_eq!(r.date, Date::new(2026, 12, 17));
                    assert!((r.lat_deg.unwrap() - 43.8253).abs() < 1e-9);
                }
                Sentence::Vtg(v) => assert_eq!(v.mode, Some(FaaMode::Autonomous)),
                _ => {}
            }
        }
        assert_eq!(seen, 4);
    }

    #[test]
    fn seeded_faults_are_reproducible_and_detected() {
        let cfg = NmeaTwinConfig {
            position_noise_m: 3.0,
            heading_noise_deg: 2.0,
            dropout_rate: 0.2,
            dropout_s: 1.0,
            corrupt_fraction: 0.1,
            seed: 7,
            ..NmeaTwinConfig::default()
        };
        let run = || {
            let mut tw = NmeaTwin::new(&cfg).unwrap();
            let mut all = Vec::new();
            for i in 0..600 {
                all.extend_from_slice(tw.step(&state(1000.0 + f64::from(i) * 0.1)));
            }
            (all, tw.stats())
        };
        let (a, st) = run();
        let (b, _) = run();
        assert_eq!(a, b, "same seed, same bytes");
        assert!(st.dropped > 0 && st.corrupted > 0, "{st:?}");
        let (kinds, rejected) = decode(&a);
        // Every corrupted sentence is caught, and only it.
        assert_eq!(kinds.len() as u64, st.sentences - st.corrupted, "{st:?}");
        assert!(rejected >= st.corrupted, "{rejected} {st:?}");
        // The noise: positions scatter by metres around the truth.
        let mut d = Decoder::new(Config::default());
        d.push(&a);
        let mut err2 = 0.0;
        let mut n = 0.0;
        while let Some(i) = d.next_item() {
            if let Item::Sentence(Sentence::Gga(g)) = i {
                let dn = (g.lat_deg.unwrap() - 43.8253) * 111_320.0;
                err2 += dn * dn;
                n += 1.0;
            }
        }
        let sigma = (err2 / n).sqrt();
        assert!((2.0..4.0).contains(&sigma), "{sigma}");
    }

    #[test]
    fn bad_settings() {
        for cfg in [
            NmeaTwinConfig {
                gga_hz: -1.0,
                ..NmeaTwinConfig::default()
            },
            NmeaTwinConfig {
                talker: "PX".into(),
                ..NmeaTwinConfig::default()
            },
            NmeaTwinConfig {
                quality: 9,
                ..NmeaTwinConfig::default()
            },
            NmeaTwinConfig {
                corrupt_fraction: 2.0,
                ..NmeaTwinConfig::default()
            },
        ] {
            assert!(NmeaTwin::new(&cfg).is_err(), "{cfg:?}");
        }
    }
}
