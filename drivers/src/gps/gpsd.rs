//! The gpsd source (platforms spec §3, "gpsd as an integration point"; issue 11): for
//! boats where gpsd already owns the receiver, the back seat connects to gpsd over TCP,
//! sends `?WATCH={"enable":true,"json":true};` and turns its reports into readings:
//!
//! * `TPV` → [`Reading::Fix`] (mode 2/3 with a position; gpsd's `status` gives the
//!   quality; mode 0/1, time-only, or, unless `accept_estimated`, dead-reckoning and
//!   simulated fixes are [`FixQuality::NoFix`], not navigation) with the satellites and
//!   HDOP of the last `SKY`, and [`Reading::CourseSpeed`] from `track` and `speed`;
//! * `ATT` with a heading → [`Reading::Heading`] (source `imu`: a compass or IMU behind
//!   gpsd; gpsd 3.22 makes no ATT from `$HEHDT`, spec §3, so an NMEA heading device is
//!   better read with the `nmea` driver);
//! * `ERROR` is logged and shown in the link health's detail.
//!
//! The JSON is decoded by the sans-IO [`backseat_protocols::gpsd`] codec; this is only
//! the TCP session, kept by [`reconnecting`] (gpsd restarting is a lost link, reopened
//! with backoff), with the same health counters as the NMEA driver.

use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::gpsd::{GpsdDecoder, GpsdItem, Report, Sky, Tpv};
use backseat_protocols::msg::{
    CourseSpeed, FixQuality, Heading, HeadingSource, LinkHealth, NavFix, Reading,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::Instant;

use super::config::GpsdSettings;
use crate::backoff::{reconnecting, Session, SessionEnd};
use crate::driver::{
    shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask, ErrorKind,
};
use crate::link::{open_stream, ByteStream};

/// The fix quality of a TPV (before the estimated-fix rule).
pub fn tpv_quality(t: &Tpv) -> FixQuality {
    if !t.has_position() {
        return FixQuality::NoFix;
    }
    match t.status {
        None | Some(0) | Some(1) => FixQuality::Gps,
        Some(2) => FixQuality::Dgps,
        Some(3) => FixQuality::RtkFixed,
        Some(4) => FixQuality::RtkFloat,
        Some(5) | Some(6) => FixQuality::DeadReckoning,
        Some(7) => FixQuality::NoFix,
        Some(8) => FixQuality::Simulation,
        Some(9) => FixQuality::Pps,
        Some(_) => FixQuality::Gps,
    }
}

/// Turns gpsd reports into readings.
#[derive(Debug, Clone, Default)]
pub struct GpsdMapper {
    accept_estimated: bool,
    device: Option<String>,
    sky: Option<(Option<u8>, Option<f64>)>,
    /// The last ERROR gpsd sent.
    pub last_error: Option<String>,
}

impl GpsdMapper {
    /// A mapper; with `device`, reports from other devices are ignored.
    pub fn new(accept_estimated: bool, device: Option<String>) -> GpsdMapper {
        GpsdMapper {
            accept_estimated,
            device,
            ..GpsdMapper::default()
        }
    }

    fn ours(&self, device: &Option<String>) -> bool {
        match (&self.device, device) {
            (Some(want), Some(got)) => want == got,
            _ => true,
        }
    }

    /// The readings of one report, appended to `out`.
    pub fn on_report(&mut self, r: &Report, out: &mut Vec<Reading>) {
        match r {
            Report::Tpv(t) if self.ours(&t.device) => {
                let mut quality = tpv_quality(t);
                if !self.accept_estimated
                    && matches!(
                        quality,
                        FixQuality::DeadReckoning | FixQuality::Manual | FixQuality::Simulation
                    )
                {
                    quality = FixQuality::NoFix;
                }
                let (sats, hdop) = self.sky.unwrap_or((None, None));
                out.push(Reading::Fix(NavFix {
                    lat_deg: t.lat.unwrap_or(f64::NAN),
                    lon_deg: t.lon.unwrap_or(f64::NAN),
                    alt_m: t.alt_msl.or(t.alt).filter(|a| a.is_finite()),
                    quality,
                    sats,
                    hdop,
                    utc_secs_of_day: t.utc_secs_of_day(),
                }));
                if let Some(sog) = t.speed.filter(|s| s.is_finite() && *s >= 0.0) {
                    if t.has_position() {
                        out.push(Reading::CourseSpeed(CourseSpeed {
                            cog_deg: t
                                .track
                                .filter(|c| c.is_finite())
                                .map(super::fusion::wrap_deg),
                            sog_mps: sog,
                        }));
                    }
                }
            }
            Report::Sky(s) if self.ours(&s.device) => self.on_sky(s),
            Report::Att(a) if self.ours(&a.device) => {
                if let Some(h) = a.heading.filter(|h| h.is_finite()) {
                    out.push(Reading::Heading(Heading {
                        heading_deg: super::fusion::wrap_deg(h),
                        source: HeadingSource::Imu,
                    }));
                }
            }
            Report::Error(e) => {
                tracing::warn!(message = %e.message, "gpsd error");
                self.last_error = Some(e.message.clone());
            }
            _ => {}
        }
    }

    fn on_sky(&mut self, s: &Sky) {
        let sats = s.used().map(|n| u8::try_from(n).unwrap_or(u8::MAX));
        let hdop = s.hdop.filter(|h| h.is_finite());
        if sats.is_some() || hdop.is_some() {
            self.sky = Some((sats, hdop));
        }
    }
}

/// The `gpsd` driver kind.
#[derive(Debug, Clone)]
pub struct GpsdDriver {
    settings: Arc<GpsdSettings>,
}

impl GpsdDriver {
    /// A driver with `settings` (opens nothing until started).
    pub fn new(settings: GpsdSettings) -> GpsdDriver {
        GpsdDriver {
            settings: Arc::new(settings),
        }
    }
}

impl Driver for GpsdDriver {
    fn kind(&self) -> &'static str {
        "gpsd"
    }

    fn describe(&self) -> String {
        match &self.settings.device {
            Some(d) => format!("gpsd {} device {d}", self.settings.link),
            None => format!("gpsd {}", self.settings.link),
        }
    }

    fn accepts(&self) -> Accepts {
        Accepts::Nothing
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let settings = self.settings.clone();
        Box::pin(async move {
            let mut s = GpsdSession {
                decoder: GpsdDecoder::default(),
                mapper: GpsdMapper::new(settings.accept_estimated, settings.device.clone()),
                settings,
            };
            reconnecting(&mut io, s.settings.backoff, &mut s).await
        })
    }
}

struct GpsdSession {
    settings: Arc<GpsdSettings>,
    decoder: GpsdDecoder,
    mapper: GpsdMapper,
}

impl GpsdSession {
    fn account(&self, health: &mut LinkHealth) {
        let st = self.decoder.stats();
        health.rx_ok = st.reports;
        health.rx_errors = st.rejected;
        health.detail = format!("malformed={};overlong={}", st.malformed, st.overlong);
        if let Some(e) = &self.mapper.last_error {
            health.detail.push_str(";gpsd_error=");
            health.detail.push_str(e);
        }
    }
}

impl Session for GpsdSession {
    type Link = Box<dyn ByteStream>;

    async fn open(&mut self) -> Result<Self::Link, DriverError> {
        let mut s = open_stream(&self.settings.link).await?;
        s.write_all(
            backseat_protocols::gpsd::watch_command(self.settings.device.as_deref()).as_bytes(),
        )
        .await
        .map_err(|e| DriverError::new(ErrorKind::Disconnected, format!("?WATCH: {e}")))?;
        Ok(s)
    }

    async fn run(
        &mut self,
        mut link: Self::Link,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        self.decoder.clear();
        let mut buf = vec![0u8; 8192];
        let mut out = Vec::new();
        let mut report = tokio::time::interval(self.settings.health_period);
        report.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        report.reset();
        let silence = self
            .settings
            .reopen_after
            .unwrap_or(Duration::from_secs(3600 * 24 * 365));
        let mut last = Instant::now();
        let end = loop {
            tokio::select! {
                biased;
                _ = shutdown_signalled(&mut io.shutdown) => break SessionEnd::Shutdown,
                r = link.read(&mut buf) => match r {
                    Ok(0) => break SessionEnd::Lost("gpsd closed the connection".into()),
                    Ok(n) => {
                        self.decoder.push(&buf[..n]);
                        while let Some(item) = self.decoder.next_item() {
                            match item {
                                GpsdItem::Report(r) => {
                                    last = Instant::now();
                                    self.mapper.on_report(&r, &mut out);
                                }
                                GpsdItem::Rejected(e) => tracing::debug!(error = %e, "gpsd line rejected"),
                            }
                        }
                        for r in out.drain(..) {
                            if io.readings.send(r).await.is_err() {
                                return SessionEnd::Shutdown;
                            }
                        }
                    }
                    Err(e) => break SessionEnd::Lost(format!("read failed: {e}")),
                },
                _ = report.tick() => {
                    self.account(health);
                    if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                        break SessionEnd::Shutdown;
                    }
                }
                _ = tokio::time::sleep_until(last + silence), if self.settings.reopen_after.is_some() => {
                    break SessionEnd::Lost(format!("no report for {:.1} s", silence.as_secs_f64()));
                }
                Some(_) = io.requests.recv() => {}
            }
        };
        self.account(health);
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId};
    use backseat_protocols::gpsd::{SkySatellite, Version};
    use tokio::sync::{mpsc, watch};

    fn tpv(status: Option<u8>) -> Tpv {
        Tpv {
            device: Some("/dev/gps0".into()),
            mode: 3,
            status,
            time: Some("2026-12-17T16:54:09.500Z".into()),
            lat: Some(43.8253),
            lon: Some(-70.3304),
            alt_msl: Some(5.0),
            track: Some(365.0),
            speed: Some(1.25),
            ..Tpv::default()
        }
    }

    #[test]
    fn reports_to_readings() {
        let mut m = GpsdMapper::new(false, Some("/dev/gps0".into()));
        let mut out = Vec::new();
        m.on_report(
            &Report::Sky(Sky {
                hdop: Some(0.8),
                satellites: Some(vec![
                    SkySatellite {
                        prn: Some(3),
                        used: Some(true),
                        ss: None,
                    };
                    7
                ]),
                ..Sky::default()
            }),
            &mut out,
        );
        m.on_report(&Report::Tpv(tpv(None)), &mut out);
        let [Reading::Fix(f), Reading::CourseSpeed(c)] = out.as_slice() else {
            panic!("{out:?}")
        };
        assert_eq!(
            (f.quality, f.sats, f.hdop),
            (FixQuality::Gps, Some(7), Some(0.8))
        );
        assert_eq!(
            (f.lat_deg, f.lon_deg, f.alt_m),
            (43.8253, -70.3304, Some(5.0))
        );
        assert_eq!(f.utc_secs_of_day, Some(60849.5));
        assert_eq!((c.cog_deg, c.sog_mps), (Some(5.0), 1.25));
        out.clear();
        // Dead reckoning is not navigation by default; another device is ignored.
        m.on_report(&Report::Tpv(tpv(Some(5))), &mut out);
        assert!(matches!(out[0], Reading::Fix(f) if f.quality == FixQuality::NoFix));
        out.clear();
        m.on_report(
            &Report::Tpv(Tpv {
                device: Some("/dev/other".into()),
                ..tpv(Some(2))
            }),
            &mut out,
        );
        assert!(out.is_empty());
        // No fix: NoFix, no course.
        m.on_report(
            &Report::Tpv(Tpv {
                mode: 1,
                ..tpv(None)
            }),
            &mut out,
        );
        assert!(matches!(out.as_slice(), [Reading::Fix(f)] if f.quality == FixQuality::NoFix));
        out.clear();
        m.on_report(
            &Report::Att(backseat_protocols::gpsd::Att {
                heading: Some(-10.0),
                ..Default::default()
            }),
            &mut out,
        );
        assert!(
            matches!(out.as_slice(), [Reading::Heading(h)] if h.heading_deg == 350.0 && h.source == HeadingSource::Imu)
        );
        assert_eq!(tpv_quality(&tpv(Some(2))), FixQuality::Dgps);
        assert_eq!(tpv_quality(&tpv(Some(7))), FixQuality::NoFix);
    }

    #[tokio::test]
    async fn watches_a_fake_gpsd_and_reconnects() {
        let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = l.local_addr().unwrap();
        let settings = crate::gps::GpsdConfig {
            link: format!("tcp:{addr}"),
            device: None,
            accept_estimated: false,
            reopen_after: 10.0,
            health_period: 0.05,
            reconnect_min: 0.01,
            reconnect_max: 0.05,
        }
        .validate()
        .unwrap();
        let d = GpsdDriver::new(settings);
        let (tx, mut rx) = readings_channel(256);
        let (_sp, sp_rx) = setpoint_channel();
        let (_rq, rq_rx) = mpsc::channel(1);
        let (stop, stop_rx) = watch::channel(false);
        let task = tokio::spawn(d.start(DriverIo {
            name: "gpsd".into(),
            readings: readings_for(&tx, DriverId(0)),
            setpoint: sp_rx,
            requests: rq_rx,
            shutdown: stop_rx,
        }));
        for round in 0..2 {
            let (mut c, _) = l.accept().await.unwrap();
            let mut cmd = vec![0u8; backseat_protocols::gpsd::WATCH_JSON.len()];
            c.read_exact(&mut cmd).await.unwrap();
            assert_eq!(cmd, backseat_protocols::gpsd::WATCH_JSON.as_bytes());
            let mut text = Report::Version(Version {
                release: "3.22".into(),
                proto_major: 3,
                proto_minor: 14,
            })
            .to_line();
            text.push_str("{\"class\":\"DEVICES\",\"devices\":[]}\r\nnot json\r\n");
            text.push_str(&Report::Tpv(tpv(None)).to_line());
            c.write_all(text.as_bytes()).await.unwrap();
            loop {
                let t = rx.recv().await.unwrap();
                if let Reading::Fix(f) = t.reading {
                    assert_eq!(f.lat_deg, 43.8253);
                    break;
                }
            }
            if round == 0 {
                drop(c); // gpsd restarts
            } else {
                loop {
                    let t = rx.recv().await.unwrap();
                    if let Reading::Link(h) = t.reading {
                        if h.rx_errors == 2 && h.rx_ok == 6 {
                            assert_eq!(h.reconnects, 1);
                            assert!(h.detail.starts_with("malformed=2;"), "{h:?}");
                            break;
                        }
                    }
                }
            }
        }
        stop.send(true).unwrap();
        task.await.unwrap().unwrap();
    }
}
