//! Benchmark of the CAN codecs (spec §2.1, §2.5): DroneCAN frames encoded and
//! decoded per second by backseat's codec and, in the same run, by pydronecan
//! (PyPI `dronecan`, through `tests/peers/dronecan_peer.py bench` in the peer
//! venv when it exists). Also our SLCAN line codec, for scale.
//!
//! Cases: esc.RawCommand with 4 ESCs (one frame), with 8 ESCs (three frames),
//! and esc.Status (three frames). "Encode" is serialising the message and
//! splitting it into frames; "decode" is reassembling the frames (a
//! [`Reassembler`] with the type accepted) and deserialising the message.
//!
//! Run: `cargo run --release -p backseat-protocols --example can-bench`
//! (`--quick` for a short run, `--no-python` to skip the peer).

use std::hint::black_box;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::types::{EscStatus, RawCommand};
use backseat_protocols::dronecan::{
    encode_message, DataType, NodeId, Priority, Reassembler, Received, TransferId,
};
use backseat_protocols::slcan::{Command as SlcanCommand, CommandDecoder, Item};

/// Median of `runs` timings of `f`, which handles `frames` frames per call.
fn rate(runs: usize, frames: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    frames as f64 / times[runs / 2].as_secs_f64()
}

fn encode_all<T: DataType>(msg: &T, n: usize) -> Vec<CanFrame> {
    let mut buf = vec![0u8; T::MAX_BYTES];
    let src = NodeId::new(10).expect("valid node id");
    let mut out = Vec::new();
    for i in 0..n {
        let tid = TransferId::wrapping(i as u8);
        out.extend(encode_message(msg, Priority::DEFAULT, src, tid, &mut buf).expect("encodes"));
    }
    out
}

struct Row {
    case: &'static str,
    frames_per_transfer: usize,
    encode: f64,
    decode: f64,
}

fn bench<T: DataType + PartialEq + std::fmt::Debug>(
    case: &'static str,
    msg: &T,
    n: usize,
    runs: usize,
) -> Row {
    let frames = encode_all(msg, n);
    let per = frames.len() / n;
    let src = NodeId::new(10).expect("valid node id");
    let mut buf = vec![0u8; T::MAX_BYTES];
    let encode = rate(runs, frames.len(), || {
        for i in 0..n {
            let tid = TransferId::wrapping(i as u8);
            let it = encode_message(black_box(msg), Priority::DEFAULT, src, tid, &mut buf)
                .expect("encodes");
            for f in it {
                black_box(f);
            }
        }
    });
    let decode = rate(runs, frames.len(), || {
        let mut r = Reassembler::default();
        r.accept::<T>();
        let mut got = 0usize;
        for (i, f) in frames.iter().enumerate() {
            // 100 µs per frame: a busy 1 Mbit/s bus carries about one frame
            // every 130 µs, so sessions never time out here.
            let now = Duration::from_micros(i as u64 * 100);
            if let Received::Transfer(t) = r.push(f, now) {
                black_box(t.decode::<T>().expect("decodes"));
                got += 1;
            }
        }
        assert_eq!(got, n, "every transfer decoded");
    });
    Row {
        case,
        frames_per_transfer: per,
        encode,
        decode,
    }
}

fn slcan_row(n: usize, runs: usize) -> Row {
    let frames = encode_all(
        &RawCommand::new(&[0, 4096, -2000, 8191]).expect("4 values"),
        n,
    );
    let mut bytes = Vec::with_capacity(frames.len() * 28);
    let encode = rate(runs, frames.len(), || {
        bytes.clear();
        for f in &frames {
            SlcanCommand::Transmit(*f).encode(&mut bytes);
        }
        black_box(&bytes);
    });
    let decode = rate(runs, frames.len(), || {
        let mut d = CommandDecoder::new();
        let mut got = 0usize;
        for chunk in bytes.chunks(64) {
            d.push(chunk);
            while let Some(item) = d.next_item() {
                if let Item::Ok(SlcanCommand::Transmit(f)) = item {
                    black_box(f);
                    got += 1;
                }
            }
        }
        assert_eq!(got, frames.len());
    });
    Row {
        case: "slcan T-line (RawCommand 4)",
        frames_per_transfer: 1,
        encode,
        decode,
    }
}

/// pydronecan's rates per case, from the peer's `bench` mode.
fn python_rates(n: usize) -> Result<Vec<(String, f64, f64)>, String> {
    let py = std::env::var_os("BACKSEAT_PEERS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let venv = std::env::var_os("BACKSEAT_PEERS_VENV")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("/var/tmp/backseat-peers-venv"));
            venv.join("bin/python")
        });
    if !py.exists() {
        return Err(format!(
            "no peer venv ({} not found; run tests/peers/setup.sh)",
            py.display()
        ));
    }
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/dronecan_peer.py");
    let out = Command::new(&py)
        .arg(&script)
        .arg("bench")
        .arg(n.to_string())
        .output()
        .map_err(|e| format!("running {}: {e}", py.display()))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut rows = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let [case, frames, enc, dec] = w.as_slice() else {
            return Err(format!("unexpected peer line {line:?}"));
        };
        let frames: f64 = frames.parse().map_err(|e| format!("{line:?}: {e}"))?;
        let enc: f64 = enc.parse().map_err(|e| format!("{line:?}: {e}"))?;
        let dec: f64 = dec.parse().map_err(|e| format!("{line:?}: {e}"))?;
        rows.push((case.to_string(), frames / enc, frames / dec));
    }
    Ok(rows)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let python = !args.iter().any(|a| a == "--no-python");
    let (n, runs, py_n) = if quick {
        (20_000, 3, 2_000)
    } else {
        (200_000, 7, 20_000)
    };

    let raw4 = RawCommand::new(&[0, 4096, -2000, 8191]).expect("4 values");
    let raw8 = RawCommand::new(&[100, -200, 300, -400, 500, -600, 700, -800]).expect("8 values");
    let status = EscStatus {
        error_count: 1,
        voltage: 16.0,
        current: 2.5,
        temperature: 300.0,
        rpm: 1200,
        power_rating_pct: 50,
        esc_index: 3,
    };
    let rows = [
        ("raw_command_4", bench("RawCommand, 4 ESCs", &raw4, n, runs)),
        ("raw_command_8", bench("RawCommand, 8 ESCs", &raw8, n, runs)),
        ("esc_status", bench("esc.Status", &status, n, runs)),
    ];
    let py = if python {
        python_rates(py_n)
    } else {
        Err("--no-python".into())
    };

    println!("transfers per run: ours {n} (median of {runs} runs), pydronecan {py_n} (one run)");
    println!();
    println!("| case | frames/transfer | ours encode frames/s | pydronecan encode frames/s | ours decode frames/s | pydronecan decode frames/s | speed-up enc / dec |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for (key, r) in &rows {
        let p = py
            .as_ref()
            .ok()
            .and_then(|v| v.iter().find(|(c, _, _)| c == key));
        let (pe, pd, ratio) = match p {
            Some((_, e, d)) => (
                format!("{e:.0}"),
                format!("{d:.0}"),
                format!("{:.0}× / {:.0}×", r.encode / e, r.decode / d),
            ),
            None => ("–".into(), "–".into(), "–".into()),
        };
        println!(
            "| {} | {} | {:.0} | {pe} | {:.0} | {pd} | {ratio} |",
            r.case, r.frames_per_transfer, r.encode, r.decode
        );
    }
    let s = slcan_row(n, runs);
    println!(
        "| {} | {} | {:.0} | – | {:.0} | – | – |",
        s.case, s.frames_per_transfer, s.encode, s.decode
    );
    if let Err(why) = py {
        println!();
        println!("pydronecan side skipped: {why}");
    }
}
