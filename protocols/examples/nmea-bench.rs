//! Sentences per second parsed by `backseat_protocols::nmea0183`, by the
//! `nmea` crate 0.8 and by pynmea2 1.19 on the same mixed stream
//! (GGA/RMC/VTG/HDT/GSA), side by side in one run (issue 11; platforms spec §3).
//!
//! Run: `cargo run --release -p backseat-protocols --example nmea-bench`
//! (`--count N` sentences, default 200,000; `--quick` for a tenth of that;
//! `--ours-only` skips the other parsers, for profiling; `NMEA_BENCH_DUMP=FILE`
//! writes the stream to FILE).
//! pynmea2 runs through the peer venv (`tests/peers/setup.sh`) when it is
//! there, on the first 50,000 sentences of the same stream.
//!
//! Rows:
//! * `backseat Decoder`: the whole pipeline, bytes pushed in 4 KiB chunks
//!   (framing with resync, checksum, typed decode), one core.
//! * `backseat parse_line`: typed decode of lines already split.
//! * `nmea parse_str`: the `nmea` crate on the same lines already split
//!   (it has no framer); `nmea` with `str::lines` adds the splitting.
//! * `pynmea2.parse`: pynmea2 on the same lines, in CPython.

use std::hint::black_box;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use backseat_protocols::nmea0183::{
    parse_line, Config, Date, Decoder, FaaMode, Gga, GgaQuality, Gsa, GsaFix, Hdt, Item, Line,
    LineFramer, Rmc, SelectionMode, Sentence, Status, Talker, Time, Vtg,
};

/// splitmix64: a seeded generator, so every run parses the same stream.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi), rounded to `dp` decimals (as receivers print).
    fn value(&mut self, lo: f64, hi: f64, dp: i32) -> f64 {
        let s = 10f64.powi(dp);
        ((lo + (hi - lo) * self.unit()) * s).round() / s
    }
}

/// A mixed stream like a u-blox receiver plus a gyro: per second one GGA,
/// RMC, VTG and GSA, and two HDT.
fn stream(count: usize) -> Vec<u8> {
    let mut rng = Rng(0x5EED_0011);
    let mut out = Vec::with_capacity(count * 72);
    let (mut lat, mut lon) = (42.358, -71.087);
    let mut n = 0;
    let mut sec = 0u32;
    while n < count {
        sec += 1;
        lat += rng.value(-1e-5, 1e-5, 9);
        lon += rng.value(-1e-5, 1e-5, 9);
        let time = Time::new(
            (sec / 3600 % 24) as u8,
            (sec / 60 % 60) as u8,
            (sec % 60) as u8,
            0,
        );
        let sog = rng.value(0.0, 6.0, 3);
        let cog = rng.value(0.0, 360.0, 2);
        let mut gga = Gga::new(Talker::GP);
        gga.time = time;
        gga.lat_deg = Some(lat);
        gga.lon_deg = Some(lon);
        gga.quality = Some(GgaQuality::Gps);
        gga.satellites = Some(6 + (rng.next() % 8) as u8);
        gga.hdop = Some(rng.value(0.5, 2.0, 2));
        gga.altitude_m = Some(rng.value(-5.0, 30.0, 1));
        gga.geoid_separation_m = Some(-33.1);
        let mut rmc = Rmc::new(Talker::GP);
        rmc.time = time;
        rmc.status = Some(Status::Valid);
        rmc.lat_deg = Some(lat);
        rmc.lon_deg = Some(lon);
        rmc.sog_kn = Some(sog);
        rmc.cog_deg = Some(cog);
        rmc.date = Date::new(2026, 12, 13);
        rmc.mode = Some(FaaMode::Autonomous);
        let mut vtg = Vtg::new(Talker::GP);
        vtg.cog_true_deg = Some(cog);
        vtg.sog_kn = Some(sog);
        vtg.sog_kmh = Some((sog * 1.852 * 1000.0).round() / 1000.0);
        vtg.mode = Some(FaaMode::Autonomous);
        let mut gsa = Gsa::new(Talker::GP);
        gsa.selection = Some(SelectionMode::Automatic);
        gsa.fix = Some(GsaFix::Fix3D);
        for (i, s) in gsa.satellites.iter_mut().take(8).enumerate() {
            *s = Some(2 + 3 * i as u16);
        }
        gsa.pdop = Some(rng.value(1.0, 3.0, 2));
        gsa.hdop = gga.hdop;
        gsa.vdop = Some(rng.value(1.0, 3.0, 2));
        let hdt = |rng: &mut Rng| Hdt {
            talker: Talker::HE,
            heading_deg: Some(rng.value(0.0, 360.0, 2)),
        };
        let batch = [
            Sentence::Gga(gga),
            Sentence::Hdt(hdt(&mut rng)),
            Sentence::Rmc(rmc),
            Sentence::Vtg(vtg),
            Sentence::Hdt(hdt(&mut rng)),
            Sentence::Gsa(gsa),
        ];
        for s in batch.iter().take(count - n) {
            s.encode(&mut out);
            n += 1;
        }
    }
    out
}

/// CPU time this thread has run, from `/proc/thread-self/schedstat` (ns).
/// The machine is shared, so wall time also counts other processes' turns;
/// CPU time is what the parser itself used.
fn cpu_time() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace()
        .next()?
        .parse()
        .ok()
        .map(Duration::from_nanos)
}

/// One measurement: sentences parsed, best wall time, best CPU time.
#[derive(Clone, Copy)]
struct Timing {
    parsed: usize,
    wall: Duration,
    cpu: Option<Duration>,
}

/// The best of `runs` timings of `f` (which returns how many sentences it parsed).
fn best(runs: usize, mut f: impl FnMut() -> usize) -> Timing {
    let mut wall = Duration::MAX;
    let mut cpu: Option<Duration> = None;
    let mut parsed = 0;
    for _ in 0..runs {
        let c0 = cpu_time();
        let t = Instant::now();
        parsed = black_box(f());
        wall = wall.min(t.elapsed());
        if let (Some(a), Some(b)) = (c0, cpu_time()) {
            cpu = Some(cpu.map_or(b - a, |c| c.min(b - a)));
        }
    }
    Timing { parsed, wall, cpu }
}

/// Something of every sentence, so the optimiser cannot skip the decoding.
fn touch(s: &Sentence<'_>) -> f64 {
    match s {
        Sentence::Gga(g) => g.lat_deg.unwrap_or(0.0) + g.hdop.unwrap_or(0.0),
        Sentence::Rmc(r) => r.lon_deg.unwrap_or(0.0) + r.sog_kn.unwrap_or(0.0),
        Sentence::Vtg(v) => v.cog_true_deg.unwrap_or(0.0),
        Sentence::Hdt(h) => h.heading_deg.unwrap_or(0.0),
        Sentence::Gsa(g) => g.pdop.unwrap_or(0.0) + g.used().count() as f64,
        _ => 1.0,
    }
}

fn peer_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BACKSEAT_PEERS_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = std::env::var_os("BACKSEAT_PEERS_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/var/tmp/backseat-peers-venv"));
    let p = venv.join("bin/python");
    p.exists().then_some(p)
}

/// pynmea2's timing on `lines`, through the peer script.
fn pynmea2_rate(lines: &[&str]) -> Result<Timing, String> {
    let py = peer_python().ok_or("no peer venv (run tests/peers/setup.sh)")?;
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/nmea_peer.py");
    let file = std::env::temp_dir().join(format!("nmea-bench-{}.nmea", std::process::id()));
    std::fs::write(&file, lines.join("\n")).map_err(|e| e.to_string())?;
    let out = Command::new(py)
        .arg(&script)
        .arg("bench")
        .arg(&file)
        .output()
        .map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&file);
    let out = out?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut it = text.split_whitespace();
    let mut num = || {
        it.next()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or("bad output")
    };
    let parsed = num()? as usize;
    let wall = Duration::from_secs_f64(num()?);
    let cpu = Some(Duration::from_secs_f64(num()?));
    Ok(Timing { parsed, wall, cpu })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut count = 200_000;
    if let Some(i) = args.iter().position(|a| a == "--count") {
        count = args
            .get(i + 1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(count);
    }
    if args.iter().any(|a| a == "--quick") {
        count /= 10;
    }
    let runs = 5;
    let bytes = stream(count);
    let text = std::str::from_utf8(&bytes).expect("the encoder writes ASCII");
    let lines: Vec<&str> = text.lines().collect();
    if let Ok(p) = std::env::var("NMEA_BENCH_DUMP") {
        let _ = std::fs::write(p, &bytes);
    }
    println!(
        "stream: {} sentences, {} bytes ({:.1} bytes/sentence), GGA:HDT:RMC:VTG:HDT:GSA; best of {runs} runs",
        lines.len(),
        bytes.len(),
        bytes.len() as f64 / lines.len() as f64
    );

    let mut rows: Vec<(&str, Timing)> = Vec::new();

    let t = best(runs, || {
        let mut d = Decoder::new(Config::default());
        let mut n = 0;
        let mut acc = 0.0;
        for chunk in bytes.chunks(4096) {
            d.push(chunk);
            while let Some(item) = d.next_item() {
                if let Item::Sentence(s) = item {
                    acc += touch(&s);
                    n += 1;
                }
            }
        }
        black_box(acc);
        n
    });
    rows.push(("backseat Decoder (bytes in, 4 KiB chunks)", t));

    let t = best(runs, || {
        let mut f = LineFramer::new();
        let mut n = 0;
        let mut len = 0;
        for chunk in bytes.chunks(4096) {
            f.push(chunk);
            while let Some(line) = f.next_line() {
                if let Line::Complete(l) = line {
                    len += l.len();
                    n += 1;
                }
            }
        }
        black_box(len);
        n
    });
    rows.push(("backseat LineFramer only (framing, no parsing)", t));

    let t = best(runs, || {
        let d = Config::default();
        let mut acc = 0.0;
        let mut n = 0;
        for l in &lines {
            if let Ok(s) = parse_line(l.as_bytes(), &d) {
                acc += touch(&s);
                n += 1;
            }
        }
        black_box(acc);
        n
    });
    rows.push(("backseat parse_line (lines split)", t));

    // `--ours-only` (for profiling) stops here.
    let others = !args.iter().any(|a| a == "--ours-only");
    let t = best(if others { runs } else { 0 }, || {
        let mut n = 0;
        for l in &lines {
            if let Ok(r) = nmea::parse_str(l) {
                black_box(&r);
                n += 1;
            }
        }
        n
    });
    rows.push(("nmea 0.8 parse_str (lines split)", t));

    let t = best(if others { runs } else { 0 }, || {
        let mut n = 0;
        for l in text.lines() {
            if let Ok(r) = nmea::parse_str(l) {
                black_box(&r);
                n += 1;
            }
        }
        n
    });
    rows.push(("nmea 0.8 parse_str + str::lines", t));

    let py_lines = &lines[..lines.len().min(50_000)];
    let py = if others {
        pynmea2_rate(py_lines)
    } else {
        Err("--ours-only".to_string())
    };

    // Rates per CPU second where the kernel reports thread CPU time, else per wall second.
    let rate = |t: &Timing| t.parsed as f64 / t.cpu.unwrap_or(t.wall).as_secs_f64();
    rows.retain(|(_, t)| t.wall != Duration::MAX);
    let nmea_rate = rows
        .iter()
        .find(|(name, _)| name.starts_with("nmea 0.8 parse_str (lines"))
        .map(|(_, t)| rate(t));
    let py_rate = py.as_ref().ok().map(&rate);
    if let Ok(t) = &py {
        rows.push(("pynmea2 1.19 parse (lines split, CPython)", *t));
    }
    let ratio =
        |r: f64, base: Option<f64>| base.map_or("n/a".to_string(), |b| format!("{:.1}", r / b));
    println!();
    println!("| parser | sentences parsed | wall time | CPU time | sentences per CPU second | ns per sentence | × nmea crate | × pynmea2 |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, t) in &rows {
        let r = rate(t);
        println!(
            "| {name} | {} | {:.1} ms | {} | {:.2} M | {:.0} | {} | {} |",
            t.parsed,
            t.wall.as_secs_f64() * 1e3,
            t.cpu.map_or("n/a".to_string(), |c| format!(
                "{:.1} ms",
                c.as_secs_f64() * 1e3
            )),
            r / 1e6,
            1e9 / r,
            ratio(r, nmea_rate),
            ratio(r, py_rate),
        );
    }
    if let Err(e) = &py {
        println!("| pynmea2 | skipped: {e} | | | | | | |");
    }
}
