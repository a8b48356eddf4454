//! The NMEA 0183 GPS/compass driver (platforms spec §3, §7; STYLE §5.3; issue 11):
//! [`Gps`] reads a byte stream into the sans-IO [`Decoder`] and fuses the sentences
//! ([`Fusion`]); [`NmeaDriver`] keeps the link (a serial port, a pty, or a TCP stream
//! from a marine gateway) with [`reconnecting`] and sends the readings on.
//!
//! Faults, none of them fatal:
//! * garbage, bad checksums, overlong or malformed lines are skipped and counted (the
//!   decoder's [`Stats`], reported in the link health: `rx` = sentences, `errors` =
//!   rejected lines, and the detail `checksum=N;malformed=N;overlong=N;interrupted=N;
//!   noise_bytes=N`);
//! * EOF or EIO (an unplugged USB adapter, a closed socket) ends the session and the
//!   link is reopened with backoff until the device returns; the decoder's buffer is
//!   dropped but its counters are kept;
//! * a link that stays silent for `reopen_after` is reopened too (a half-open TCP
//!   connection); staleness of the *data* is the platform adapter's business
//!   (`nav_stale_after`: `<NAME>_STALE`, all-stop).
//!
//! The hot path allocates nothing per sentence: bytes are read straight into the
//! decoder's buffer, sentences borrow it, and readings go through a fixed-size buffer
//! into the readings channel.

use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::msg::{LinkHealth, Reading};
use backseat_protocols::nmea0183::{Decoder, Error as NmeaError, Item, Stats};
use tokio::io::{AsyncRead, AsyncReadExt};
use tokio::time::Instant;

use super::config::NmeaSettings;
use super::fusion::{Fused, Fusion};
use crate::backoff::{reconnecting, Session, SessionEnd};
use crate::driver::{shutdown_signalled, Accepts, Driver, DriverError, DriverIo, DriverTask};
use crate::link::{open_stream, ByteStream};

/// Why reading stopped.
#[derive(Debug, thiserror::Error)]
pub enum GpsError {
    /// The stream ended (a closed socket; an unplugged pty or USB adapter).
    #[error("end of stream")]
    Eof,
    /// Reading failed (EIO from an unplugged USB adapter, a reset connection).
    #[error("read failed: {0}")]
    Io(#[from] std::io::Error),
}

/// The decoder and fusion state of one device, kept across reconnections.
#[derive(Debug, Clone)]
pub struct GpsCore {
    /// The stream decoder (its counters are the device's).
    pub decoder: Decoder,
    /// The fusion state.
    pub fusion: Fusion,
    /// Why the last line was rejected.
    pub last_rejected: Option<NmeaError>,
}

impl GpsCore {
    /// A core from settings.
    pub fn new(settings: &NmeaSettings) -> GpsCore {
        GpsCore {
            decoder: Decoder::new(settings.decoder),
            fusion: Fusion::new(settings.fusion.clone()),
            last_rejected: None,
        }
    }

    /// Decode what is buffered; readings are appended to `out`. Returns the number of
    /// sentences decoded.
    pub fn drain(&mut self, now: Instant, out: &mut Vec<Reading>) -> usize {
        let mut n = 0;
        let mut fused = Fused::new();
        while let Some(item) = self.decoder.next_item() {
            match item {
                Item::Sentence(s) => {
                    n += 1;
                    self.fusion.on_sentence(&s, now, &mut fused);
                    out.extend(fused.drain(..));
                }
                Item::Rejected { reason, .. } => {
                    tracing::trace!(%reason, "NMEA line rejected");
                    self.last_rejected = Some(reason);
                }
            }
        }
        n
    }

    /// Update `health`'s counters from the decoder's.
    pub fn account(&self, health: &mut LinkHealth) {
        let st = self.decoder.stats();
        health.rx_ok = st.sentences;
        health.rx_errors = st.rejected;
        health.detail = detail(&st);
    }

    /// Drop buffered bytes and source freshness (a new session).
    pub fn reset_link(&mut self) {
        self.decoder.clear();
        self.fusion.reset();
    }
}

/// The counters as the health detail (`;`-separated: the adapter joins fields with `,`).
pub fn detail(st: &Stats) -> String {
    format!(
        "checksum={};malformed={};overlong={};interrupted={};noise_bytes={}",
        st.checksum_errors, st.malformed, st.overlong, st.interrupted, st.noise_bytes
    )
}

/// An NMEA device on a byte stream (STYLE §5.3): read, decode, fuse.
#[derive(Debug)]
pub struct Gps<R> {
    reader: R,
    core: GpsCore,
}

impl<R: AsyncRead + Unpin> Gps<R> {
    /// A device on `reader` with `core`'s decoder and fusion.
    pub fn new(reader: R, core: GpsCore) -> Gps<R> {
        Gps { reader, core }
    }

    /// Read once (whatever the stream has, waiting for at least one byte), decode and
    /// fuse it; readings are appended to `out`. Returns the sentences decoded. Cancel
    /// safe: a read that did not complete consumed nothing.
    pub async fn read_some(&mut self, out: &mut Vec<Reading>) -> Result<usize, GpsError> {
        let n = self
            .reader
            .read(self.core.decoder.spare_capacity_mut())
            .await?;
        if n == 0 {
            // A last line without an ending is handed out too.
            self.core.decoder.finish();
            self.core.drain(Instant::now(), out);
            return Err(GpsError::Eof);
        }
        self.core.decoder.commit(n);
        Ok(self.core.drain(Instant::now(), out))
    }

    /// The decoder and fusion state.
    pub fn core(&self) -> &GpsCore {
        &self.core
    }

    /// Back to the core (the reader is dropped).
    pub fn into_core(self) -> GpsCore {
        self.core
    }
}

/// The `nmea` driver kind.
#[derive(Debug, Clone)]
pub struct NmeaDriver {
    settings: Arc<NmeaSettings>,
}

impl NmeaDriver {
    /// A driver with `settings` (opens nothing until started).
    pub fn new(settings: NmeaSettings) -> NmeaDriver {
        NmeaDriver {
            settings: Arc::new(settings),
        }
    }

    /// The settings.
    pub fn settings(&self) -> &NmeaSettings {
        &self.settings
    }
}

impl Driver for NmeaDriver {
    fn kind(&self) -> &'static str {
        "nmea"
    }

    fn describe(&self) -> String {
        self.settings.link.to_string()
    }

    fn accepts(&self) -> Accepts {
        Accepts::Nothing
    }

    fn start(&self, mut io: DriverIo) -> DriverTask {
        let settings = self.settings.clone();
        Box::pin(async move {
            let mut session = NmeaSession {
                core: Some(GpsCore::new(&settings)),
                out: Vec::with_capacity(64),
                settings,
            };
            reconnecting(&mut io, session.settings.backoff, &mut session).await
        })
    }
}

struct NmeaSession {
    settings: Arc<NmeaSettings>,
    /// `None` only while a session runs (it is inside the [`Gps`]).
    core: Option<GpsCore>,
    out: Vec<Reading>,
}

impl Session for NmeaSession {
    type Link = Box<dyn ByteStream>;

    async fn open(&mut self) -> Result<Self::Link, DriverError> {
        open_stream(&self.settings.link).await
    }

    async fn run(
        &mut self,
        link: Self::Link,
        io: &mut DriverIo,
        health: &mut LinkHealth,
    ) -> SessionEnd {
        let mut core = self
            .core
            .take()
            .unwrap_or_else(|| GpsCore::new(&self.settings));
        core.reset_link();
        let mut gps = Gps::new(link, core);
        let end = run_session(&mut gps, &self.settings, &mut self.out, io, health).await;
        let core = gps.into_core();
        core.account(health);
        self.core = Some(core);
        end
    }
}

async fn run_session<R: AsyncRead + Unpin>(
    gps: &mut Gps<R>,
    settings: &NmeaSettings,
    out: &mut Vec<Reading>,
    io: &mut DriverIo,
    health: &mut LinkHealth,
) -> SessionEnd {
    let mut report = tokio::time::interval(settings.health_period);
    report.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    report.reset();
    let silence = settings
        .reopen_after
        .unwrap_or(Duration::from_secs(3600 * 24 * 365));
    let mut last_sentence = Instant::now();
    loop {
        let deadline = last_sentence + silence;
        tokio::select! {
            biased;
            _ = shutdown_signalled(&mut io.shutdown) => return SessionEnd::Shutdown,
            r = gps.read_some(out) => {
                let r = match r {
                    Ok(n) => {
                        if n > 0 {
                            last_sentence = Instant::now();
                        }
                        Ok(())
                    }
                    Err(e) => Err(e),
                };
                for reading in out.drain(..) {
                    if io.readings.send(reading).await.is_err() {
                        return SessionEnd::Shutdown;
                    }
                }
                if let Err(e) = r {
                    return SessionEnd::Lost(e.to_string());
                }
            }
            _ = report.tick() => {
                gps.core().account(health);
                if io.readings.send(Reading::Link(health.clone())).await.is_err() {
                    return SessionEnd::Shutdown;
                }
            }
            _ = tokio::time::sleep_until(deadline), if settings.reopen_after.is_some() => {
                return SessionEnd::Lost(format!(
                    "no sentence for {:.1} s",
                    silence.as_secs_f64()
                ));
            }
            Some(_) = io.requests.recv() => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{readings_channel, readings_for, setpoint_channel, DriverId, Tagged};
    use crate::testio::{ChunkedReader, IntermittentReader};
    use backseat_protocols::msg::{FixQuality, LinkState};
    use backseat_protocols::nmea0183::checksum;
    use tokio::sync::{mpsc, watch};

    fn line(body: &str) -> String {
        format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
    }

    fn settings() -> NmeaSettings {
        NmeaSettings::new("tcp:127.0.0.1:1".parse().unwrap())
    }

    /// A mixed stream of `n` epochs (GGA with a distinct latitude each, RMC, VTG, HDT)
    /// with garbage and bad lines between them.
    fn stream(n: usize) -> (Vec<u8>, usize) {
        let mut s = Vec::new();
        for i in 0..n {
            let lat_min = 7.0 + i as f64 * 0.001;
            s.extend(
                line(&format!(
                    "GPGGA,1235{:02}.00,48{lat_min:09.6},N,01131.000,E,1,08,0.9,5.0,M,46.9,M,,",
                    i % 60
                ))
                .bytes(),
            );
            s.extend(b"\x00\xff garbage $$ \r\n");
            s.extend(
                line("GPRMC,123519,A,4807.038,N,01131.000,E,002.4,084.4,230394,003.1,W").bytes(),
            );
            s.extend(b"$GPHDT,1.0,T*00\r\n"); // bad checksum
            s.extend(line("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K").bytes());
            s.extend(line("HEHDT,10.5,T").bytes());
        }
        (s, n)
    }

    async fn fixes_from<R: AsyncRead + Unpin>(r: R) -> (Vec<f64>, Stats) {
        let mut gps = Gps::new(r, GpsCore::new(&settings()));
        let mut out = Vec::new();
        let mut lats = Vec::new();
        loop {
            let r = gps.read_some(&mut out).await;
            for x in out.drain(..) {
                if let Reading::Fix(f) = x {
                    assert_eq!(f.quality, FixQuality::Gps);
                    lats.push(f.lat_deg);
                }
            }
            if let Err(e) = r {
                assert!(matches!(e, GpsError::Eof), "{e}");
                break;
            }
        }
        (lats, gps.core().decoder.stats())
    }

    #[tokio::test]
    async fn every_chunk_size_gives_the_same_fixes() {
        let (s, n) = stream(20);
        let (want, st) = fixes_from(ChunkedReader::new(s.clone(), 4096)).await;
        assert_eq!(want.len(), n);
        assert_eq!(st.sentences, 4 * n as u64);
        // Per epoch: the bad checksum and the `$ ` line (none), and one `$` interrupted.
        assert_eq!(st.checksum_errors, 2 * n as u64);
        assert_eq!(st.interrupted, n as u64);
        for chunk in [1, 2, 3, 7, 64, 333] {
            let (got, _) = fixes_from(ChunkedReader::new(s.clone(), chunk)).await;
            assert_eq!(got, want, "chunk {chunk}");
            let (got, _) = fixes_from(IntermittentReader::new(s.clone(), chunk)).await;
            assert_eq!(got, want, "intermittent chunk {chunk}");
        }
    }

    fn io() -> (
        DriverIo,
        mpsc::Receiver<Tagged>,
        watch::Sender<bool>,
        crate::driver::SetpointTx,
        mpsc::Sender<backseat_protocols::msg::Request>,
    ) {
        let (tx, rx) = readings_channel(1024);
        let (sp_tx, sp_rx) = setpoint_channel();
        let (rq_tx, rq_rx) = mpsc::channel(4);
        let (stop_tx, stop_rx) = watch::channel(false);
        (
            DriverIo {
                name: "gps".into(),
                readings: readings_for(&tx, DriverId(0)),
                setpoint: sp_rx,
                requests: rq_rx,
                shutdown: stop_rx,
            },
            rx,
            stop_tx,
            sp_tx,
            rq_tx,
        )
    }

    #[tokio::test]
    async fn over_tcp_reconnects_after_the_gateway_drops_and_counts_errors() {
        use tokio::io::AsyncWriteExt;
        let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = l.local_addr().unwrap();
        let mut s = NmeaSettings::new(format!("tcp:{addr}").parse().unwrap());
        s.backoff.initial = Duration::from_millis(10);
        s.health_period = Duration::from_millis(50);
        let d = NmeaDriver::new(s);
        assert_eq!(d.describe(), format!("tcp:{addr}"));
        let (io, mut rx, stop, _sp, _rq) = io();
        let task = tokio::spawn(d.start(io));
        let (s1, n) = stream(5);
        // First connection: the stream, then the gateway hangs up.
        let (mut c, _) = l.accept().await.unwrap();
        c.write_all(&s1).await.unwrap();
        drop(c);
        // Second connection: the stream again.
        let (mut c, _) = l.accept().await.unwrap();
        c.write_all(&s1).await.unwrap();
        let mut fixes = 0;
        let mut last_health = None;
        while fixes < 2 * n
            || last_health
                .as_ref()
                .is_none_or(|h: &LinkHealth| h.rx_ok < 40)
        {
            let t = rx.recv().await.unwrap();
            match t.reading {
                Reading::Fix(_) => fixes += 1,
                Reading::Link(h) => last_health = Some(h),
                _ => {}
            }
        }
        let h = last_health.unwrap();
        assert_eq!((h.state, h.reconnects), (LinkState::Up, 1), "{h:?}");
        assert_eq!(h.rx_errors, 2 * 3 * n as u64);
        assert!(
            h.detail.contains(&format!("checksum={};", 2 * 2 * n)),
            "{h:?}"
        );
        stop.send(true).unwrap();
        task.await.unwrap().unwrap();
    }

    #[tokio::test(start_paused = true)]
    async fn a_silent_link_ends_the_session() {
        use tokio::io::AsyncWriteExt;
        let (client, mut server) = tokio::io::duplex(4096);
        let mut s = settings();
        s.reopen_after = Some(Duration::from_secs(3));
        let (mut io, mut rx, _stop, _sp, _rq) = io();
        let task = tokio::spawn(async move {
            let mut gps = Gps::new(client, GpsCore::new(&s));
            let mut out = Vec::new();
            let mut health = LinkHealth::new(LinkState::Up);
            let t0 = Instant::now();
            let end = run_session(&mut gps, &s, &mut out, &mut io, &mut health).await;
            (end, t0.elapsed())
        });
        server
            .write_all(
                line("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,5.0,M,46.9,M,,").as_bytes(),
            )
            .await
            .unwrap();
        let first = rx.recv().await.unwrap();
        assert!(matches!(first.reading, Reading::Fix(_)), "{first:?}");
        let (end, lasted) = task.await.unwrap();
        match end {
            SessionEnd::Lost(why) => assert_eq!(why, "no sentence for 3.0 s"),
            SessionEnd::Shutdown => panic!("ended by shutdown"),
        }
        assert!(lasted >= Duration::from_secs(3), "{lasted:?}");
        assert!(lasted < Duration::from_millis(3100), "{lasted:?}");
        drop(server);
    }
}
