//! Fuzz target for the GPS drivers' byte-to-reading paths (issue 11; platforms spec §3):
//! arbitrary bytes through the NMEA driver's core (`GpsCore`: the nmea0183 stream
//! decoder, then the fusion of fix, course/speed and heading, with a heading priority
//! list, thresholds and policies taken from the input) and through the gpsd source's
//! decoder and report mapper, in input-chosen chunks with time moving between them.
//! Nothing may panic, and every reading must be one the adapter can publish as is: a fix
//! that counts as navigation has a finite position on the globe, a heading is finite and
//! in [0, 360), a course is in [0, 360), a speed is finite.
#![no_main]

use std::time::Duration;

use backseat_drivers::gps::fusion::{HeadingKind, MAX_HEADING_SOURCES};
use backseat_drivers::gps::gpsd::GpsdMapper;
use backseat_drivers::gps::{GpsCore, NmeaSettings};
use backseat_protocols::gpsd::{GpsdDecoder, GpsdItem};
use backseat_protocols::msg::Reading;
use backseat_protocols::nmea0183::{ChecksumPolicy, FieldCount};
use libfuzzer_sys::fuzz_target;
use tokio::time::Instant;

fn check(r: &Reading) {
    match r {
        Reading::Fix(f) => {
            if f.quality.is_fix() {
                assert!(
                    f.lat_deg.is_finite() && f.lat_deg.abs() <= 90.0,
                    "navigation fix off the globe: {f:?}"
                );
                assert!(
                    f.lon_deg.is_finite() && f.lon_deg.abs() <= 180.0,
                    "navigation fix off the globe: {f:?}"
                );
            }
            assert!(f.alt_m.is_none_or(f64::is_finite), "{f:?}");
            assert!(f.hdop.is_none_or(f64::is_finite), "{f:?}");
        }
        Reading::CourseSpeed(cs) => {
            assert!(cs.sog_mps.is_finite(), "{cs:?}");
            assert!(
                cs.cog_deg.is_none_or(|c| (0.0..360.0).contains(&c)),
                "{cs:?}"
            );
        }
        Reading::Heading(h) => {
            assert!((0.0..360.0).contains(&h.heading_deg), "{h:?}");
        }
        _ => {}
    }
}

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(4));
    let byte = |i: usize| head.get(i).copied().unwrap_or(0);
    let link = "tcp:127.0.0.1:1".parse().expect("a valid link string");
    let mut settings = NmeaSettings::new(link);
    settings.decoder.checksum = [
        ChecksumPolicy::Require,
        ChecksumPolicy::ValidateIfPresent,
        ChecksumPolicy::Ignore,
    ][usize::from(byte(0) % 3)];
    settings.decoder.field_count = if byte(0) & 4 == 0 {
        FieldCount::Strict
    } else {
        FieldCount::Lenient
    };
    settings.fusion.accept_estimated = byte(0) & 8 != 0;
    settings.fusion.cog_min_speed_mps = f64::from(byte(0) >> 4) * 0.25;
    settings.fusion.deviation_deg = (byte(2) & 1 != 0).then(|| f64::from(byte(2)) - 128.0);
    settings.fusion.variation_deg = (byte(2) & 2 != 0).then(|| f64::from(byte(3)) - 128.0);
    // A heading priority list: a rotation of the four kinds, cut to 1-4 entries.
    let kinds = [
        HeadingKind::Hdt,
        HeadingKind::Ths,
        HeadingKind::Hdg,
        HeadingKind::Cog,
    ];
    settings.fusion.heading.clear();
    let len = 1 + usize::from(byte(1) >> 6);
    for i in 0..len.min(MAX_HEADING_SOURCES) {
        settings.fusion.heading.push(kinds[(usize::from(byte(1)) + i) % 4]);
    }
    let chunk = 1 + usize::from(byte(1) & 63);
    let step = Duration::from_millis(u64::from(byte(3)) * 20);

    let mut core = GpsCore::new(&settings);
    let mut gpsd = GpsdDecoder::new(64 + usize::from(byte(2)) * 16);
    let mut mapper = GpsdMapper::new(settings.fusion.accept_estimated, None);
    let mut now = Instant::now();
    let mut out = Vec::new();
    for part in rest.chunks(chunk) {
        core.decoder.push(part);
        core.drain(now, &mut out);
        gpsd.push(part);
        while let Some(item) = gpsd.next_item() {
            if let GpsdItem::Report(r) = item {
                mapper.on_report(&r, &mut out);
            }
        }
        out.iter().for_each(check);
        out.clear();
        now += step;
    }
    core.decoder.finish();
    core.drain(now, &mut out);
    out.iter().for_each(check);
});
