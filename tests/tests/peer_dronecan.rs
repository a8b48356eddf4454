//! backseat's DroneCAN codec against an independent implementation, PyPI
//! `dronecan` 1.0.27 (spec §2.1, §2.4), through `tests/peers/dronecan_peer.py`.
//! No bus and no network: frames pass as text over the peer's stdin/stdout and
//! pydronecan's own transfer and DSDL code does its side.
//!
//! * Ours → pydronecan: RawCommand (the spec vectors and random lengths 0–20),
//!   RPMCommand, esc.Status, NodeStatus, ArmingStatus, ArrayCommand and a
//!   GetNodeInfo response; pydronecan reassembles and decodes each, and every
//!   field must equal ours.
//! * pydronecan → ours: esc.Status (random floats, ties, subnormals, values
//!   beyond the float16 range), NodeStatus, RawCommand and a GetNodeInfo
//!   response; its frames must equal ours byte for byte, and our reassembler
//!   and decoders must give back the fields it was given (after float16
//!   rounding, which therefore has to match libuavcan's).
//!
//! Skips with a message when the peer venv is absent (`tests/peers/setup.sh`).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use backseat_e2e::{peer_python, peers_dir};
use backseat_protocols::can::CanFrame;
use backseat_protocols::dronecan::dsdl::{f16_bits_from_f32, f32_from_f16_bits};
use backseat_protocols::dronecan::types::actuator::Command as ActuatorCommand;
use backseat_protocols::dronecan::types::{
    ArmingStatus, ArrayCommand, EscStatus, GetNodeInfoResponse, Health, Mode, NodeStatus,
    RPMCommand, RawCommand,
};
use backseat_protocols::dronecan::{
    encode_message, encode_service, DataType, NodeId, Priority, Reassembler, Received, Transfer,
    TransferId,
};

/// splitmix64, for reproducible random values.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next() % (hi - lo + 1) as u64) as i64
    }

    /// A float anywhere from subnormal float16 to beyond its range.
    fn float(&mut self) -> f32 {
        let mag =
            2f32.powi(self.range(-26, 17) as i32) * (1.0 + (self.next() % 4096) as f32 / 4096.0);
        if self.next() % 2 == 0 {
            mag
        } else {
            -mag
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Msg {
    Raw(RawCommand),
    Rpm(RPMCommand),
    Status(EscStatus),
    Node(NodeStatus),
    Arm(ArmingStatus),
    Actuators(ArrayCommand),
    Info(Box<GetNodeInfoResponse>),
}

/// One transfer: who sends it, to whom, and what.
#[derive(Debug, Clone)]
struct Tx {
    src: u8,
    dst: Option<u8>,
    tid: u8,
    msg: Msg,
}

fn join<T: ToString>(v: impl IntoIterator<Item = T>) -> String {
    v.into_iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn float(v: f32) -> String {
    format!("{:?}", f64::from(v))
}

impl Msg {
    fn name(&self) -> &'static str {
        match self {
            Msg::Raw(_) => RawCommand::NAME,
            Msg::Rpm(_) => RPMCommand::NAME,
            Msg::Status(_) => EscStatus::NAME,
            Msg::Node(_) => NodeStatus::NAME,
            Msg::Arm(_) => ArmingStatus::NAME,
            Msg::Actuators(_) => ArrayCommand::NAME,
            Msg::Info(_) => GetNodeInfoResponse::NAME,
        }
    }

    /// The fields flattened as the peer prints them.
    fn fields(&self) -> Vec<(String, String)> {
        let mut f: Vec<(String, String)> = Vec::new();
        let mut put = |k: &str, v: String| f.push((k.to_string(), v));
        match self {
            Msg::Raw(m) => put("cmd", join(&m.cmd)),
            Msg::Rpm(m) => put("rpm", join(&m.rpm)),
            Msg::Status(s) => {
                put("error_count", s.error_count.to_string());
                put("voltage", float(s.voltage));
                put("current", float(s.current));
                put("temperature", float(s.temperature));
                put("rpm", s.rpm.to_string());
                put("power_rating_pct", s.power_rating_pct.to_string());
                put("esc_index", s.esc_index.to_string());
            }
            Msg::Node(n) => node_fields("", n, &mut put),
            Msg::Arm(a) => put("status", a.status.to_string()),
            Msg::Actuators(a) => {
                for (i, c) in a.commands.iter().enumerate() {
                    put(
                        &format!("commands.{i}.actuator_id"),
                        c.actuator_id.to_string(),
                    );
                    put(
                        &format!("commands.{i}.command_type"),
                        c.command_type.to_string(),
                    );
                    put(
                        &format!("commands.{i}.command_value"),
                        float(c.command_value),
                    );
                }
            }
            Msg::Info(r) => {
                node_fields("status.", &r.status, &mut put);
                let sw = &r.software_version;
                put("software_version.major", sw.major.to_string());
                put("software_version.minor", sw.minor.to_string());
                put(
                    "software_version.optional_field_flags",
                    sw.optional_field_flags.to_string(),
                );
                put("software_version.vcs_commit", sw.vcs_commit.to_string());
                put("software_version.image_crc", sw.image_crc.to_string());
                let hw = &r.hardware_version;
                put("hardware_version.major", hw.major.to_string());
                put("hardware_version.minor", hw.minor.to_string());
                put("hardware_version.unique_id", join(hw.unique_id));
                put(
                    "hardware_version.certificate_of_authenticity",
                    join(&hw.certificate_of_authenticity),
                );
                put("name", join(&r.name));
            }
        }
        f
    }

    fn frames(&self, tx: &Tx) -> Vec<CanFrame> {
        fn go<T: DataType>(m: &T, tx: &Tx) -> Vec<CanFrame> {
            let mut buf = vec![0u8; T::MAX_BYTES];
            let src = NodeId::new(tx.src).unwrap();
            let tid = TransferId::new(tx.tid).unwrap();
            match tx.dst {
                None => encode_message(m, Priority::DEFAULT, src, tid, &mut buf),
                Some(d) => encode_service(
                    m,
                    Priority::DEFAULT,
                    src,
                    NodeId::new(d).unwrap(),
                    tid,
                    &mut buf,
                ),
            }
            .unwrap()
            .collect()
        }
        match self {
            Msg::Raw(m) => go(m, tx),
            Msg::Rpm(m) => go(m, tx),
            Msg::Status(m) => go(m, tx),
            Msg::Node(m) => go(m, tx),
            Msg::Arm(m) => go(m, tx),
            Msg::Actuators(m) => go(m, tx),
            Msg::Info(m) => go(m.as_ref(), tx),
        }
    }

    fn decode(t: &Transfer<'_>) -> Msg {
        if t.is::<RawCommand>() {
            Msg::Raw(t.decode().unwrap())
        } else if t.is::<RPMCommand>() {
            Msg::Rpm(t.decode().unwrap())
        } else if t.is::<EscStatus>() {
            Msg::Status(t.decode().unwrap())
        } else if t.is::<NodeStatus>() {
            Msg::Node(t.decode().unwrap())
        } else if t.is::<ArmingStatus>() {
            Msg::Arm(t.decode().unwrap())
        } else if t.is::<ArrayCommand>() {
            Msg::Actuators(t.decode().unwrap())
        } else {
            Msg::Info(Box::new(t.decode().unwrap()))
        }
    }

    /// What the value becomes on the wire (float16 rounding, saturation).
    fn on_wire(&self) -> Msg {
        let r16 = |v: f32| f32_from_f16_bits(f16_bits_from_f32(v.clamp(-65504.0, 65504.0)));
        match self {
            Msg::Status(s) => Msg::Status(EscStatus {
                voltage: r16(s.voltage),
                current: r16(s.current),
                temperature: r16(s.temperature),
                ..*s
            }),
            Msg::Actuators(a) => {
                let mut a = a.clone();
                for c in &mut a.commands {
                    c.command_value = r16(c.command_value);
                }
                Msg::Actuators(a)
            }
            m => m.clone(),
        }
    }
}

fn node_fields(prefix: &str, n: &NodeStatus, put: &mut impl FnMut(&str, String)) {
    put(&format!("{prefix}uptime_sec"), n.uptime_sec.to_string());
    put(&format!("{prefix}health"), n.health.code().to_string());
    put(&format!("{prefix}mode"), n.mode.code().to_string());
    put(&format!("{prefix}sub_mode"), n.sub_mode.to_string());
    put(
        &format!("{prefix}vendor_specific_status_code"),
        n.vendor_specific_status_code.to_string(),
    );
}

impl Tx {
    /// The transfer as a peer line (the format the peer reads and prints).
    fn line(&self) -> String {
        let mut s = format!("{} src={}", self.msg.name(), self.src);
        if let Some(d) = self.dst {
            s += &format!(" dst={d}");
        }
        s += &format!(" tid={}", self.tid);
        for (k, v) in self.msg.fields() {
            s += &format!(" {k}={v}");
        }
        s
    }
}

/// A peer output line, as name and key=value pairs.
fn parse_line(line: &str) -> (String, BTreeMap<String, String>) {
    let mut words = line.split_whitespace();
    let name = words.next().unwrap_or_default().to_string();
    let fields = words
        .map(|w| {
            let (k, v) = w.split_once('=').unwrap_or((w, ""));
            (k.to_string(), v.to_string())
        })
        .collect();
    (name, fields)
}

/// Equal as text, or as lists of numbers (so `1e-05` equals `1e-5`).
fn same_value(a: &str, b: &str) -> bool {
    if a == b {
        return true;
    }
    let nums = |s: &str| {
        s.split(',')
            .map(|x| x.parse::<f64>())
            .collect::<Result<Vec<_>, _>>()
    };
    matches!((nums(a), nums(b)), (Ok(x), Ok(y)) if x == y)
}

fn run_peer(py: &Path, mode: &str, input: &str) -> String {
    let mut child = Command::new(py)
        .arg(peers_dir().join("dronecan_peer.py"))
        .arg(mode)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the dronecan peer");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "peer {mode} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn frame_line(f: &CanFrame) -> String {
    let hex: String = f.data().iter().map(|b| format!("{b:02x}")).collect();
    format!("{:08X} {hex}", f.id().as_raw())
}

fn ours_to_python() -> Vec<Tx> {
    let mut rng = Rng(0x00D2_0CA4);
    let mut txs = vec![
        Tx {
            src: 10,
            dst: None,
            tid: 0,
            msg: Msg::Raw(RawCommand::new(&[0, 4096, -2000, 8191]).unwrap()),
        },
        Tx {
            src: 10,
            dst: None,
            tid: 1,
            msg: Msg::Raw(RawCommand::new(&[100, 200, 300, 400, 500, 600]).unwrap()),
        },
    ];
    for i in 0..40u8 {
        let len = rng.range(0, 20) as usize;
        let cmd: Vec<i16> = (0..len).map(|_| rng.range(-8192, 8191) as i16).collect();
        txs.push(Tx {
            src: 11 + i % 3,
            dst: None,
            tid: i % 32,
            msg: Msg::Raw(RawCommand::new(&cmd).unwrap()),
        });
    }
    for i in 0..5u8 {
        let rpm: Vec<i32> = (0..rng.range(0, 20))
            .map(|_| rng.range(-131072, 131071) as i32)
            .collect();
        txs.push(Tx {
            src: 20,
            dst: None,
            tid: i,
            msg: Msg::Rpm(RPMCommand::new(&rpm).unwrap()),
        });
    }
    for i in 0..10u8 {
        let s = EscStatus {
            error_count: rng.next() as u32,
            voltage: rng.float(),
            current: rng.float(),
            temperature: rng.float(),
            rpm: rng.range(-131072, 131071) as i32,
            power_rating_pct: rng.range(0, 127) as u8,
            esc_index: rng.range(0, 31) as u8,
        };
        txs.push(Tx {
            src: 30,
            dst: None,
            tid: i,
            msg: Msg::Status(s),
        });
    }
    for i in 0..8u8 {
        let n = NodeStatus {
            uptime_sec: rng.next() as u32,
            health: Health::from_code(i),
            mode: Mode::from_code(i),
            sub_mode: i % 8,
            vendor_specific_status_code: rng.next() as u16,
        };
        txs.push(Tx {
            src: 127,
            dst: None,
            tid: i,
            msg: Msg::Node(n),
        });
    }
    for (i, status) in [0u8, 255, 17].into_iter().enumerate() {
        txs.push(Tx {
            src: 1,
            dst: None,
            tid: i as u8,
            msg: Msg::Arm(ArmingStatus { status }),
        });
    }
    let mut arr = ArrayCommand::default();
    for id in 0..15u8 {
        arr.commands.push(ActuatorCommand {
            actuator_id: id,
            command_type: id % 5,
            command_value: rng.float(),
        });
    }
    txs.push(Tx {
        src: 40,
        dst: None,
        tid: 3,
        msg: Msg::Actuators(arr),
    });
    txs.push(Tx {
        src: 40,
        dst: None,
        tid: 4,
        msg: Msg::Actuators(ArrayCommand::default()),
    });
    let mut info = GetNodeInfoResponse::default();
    info.status.uptime_sec = 77;
    info.software_version = backseat_protocols::dronecan::types::protocol::SoftwareVersion {
        major: 1,
        minor: 2,
        optional_field_flags: 3,
        vcs_commit: 0xDEAD_BEEF,
        image_crc: 0x0123_4567_89AB_CDEF,
    };
    info.hardware_version.unique_id = [7; 16];
    info.hardware_version
        .certificate_of_authenticity
        .extend((0..40).map(|i| i as u8));
    info.name.extend(b"org.backseat.gateway".iter().copied());
    txs.push(Tx {
        src: 5,
        dst: Some(9),
        tid: 11,
        msg: Msg::Info(Box::new(info)),
    });
    txs
}

#[test]
fn pydronecan_decodes_our_transfers() {
    let Some(py) = peer_python("peer_dronecan") else {
        return;
    };
    let txs = ours_to_python();
    let mut input = String::new();
    for tx in &txs {
        for f in tx.msg.frames(tx) {
            input += &frame_line(&f);
            input.push('\n');
        }
    }
    let out = run_peer(&py, "decode", &input);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines.len(),
        txs.len(),
        "one decoded line per transfer:\n{out}"
    );
    for (tx, line) in txs.iter().zip(&lines) {
        let (name, got) = parse_line(line);
        assert_eq!(name, tx.msg.name(), "{line}");
        let mut want: BTreeMap<String, String> = tx.msg.on_wire().fields().into_iter().collect();
        want.insert("src".into(), tx.src.to_string());
        want.insert("tid".into(), tx.tid.to_string());
        if let Some(d) = tx.dst {
            want.insert("dst".into(), d.to_string());
        }
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "{line}"
        );
        for (k, v) in &want {
            assert!(
                same_value(v, &got[k]),
                "{}: field {k}: ours {v}, pydronecan {}",
                tx.msg.name(),
                got[k]
            );
        }
    }
}

fn python_to_ours() -> Vec<Tx> {
    let mut rng = Rng(0x5EED_0001);
    let mut txs = Vec::new();
    // Values that exercise float16 rounding: exact ones, ties, subnormals,
    // and values past the range (saturated to 65504).
    let specials = [
        16.0f32,
        2.5,
        300.0,
        -0.0,
        1.0 + 1.0 / 2048.0,
        2049.0,
        65504.0,
        65519.0,
        70000.0,
        -1e6,
        1e-7,
        3e-5,
        f32::INFINITY,
    ];
    for (i, chunk) in specials.chunks(3).enumerate() {
        let v = |j: usize| chunk.get(j).copied().unwrap_or(1.0);
        let s = EscStatus {
            error_count: i as u32,
            voltage: v(0),
            current: v(1),
            temperature: v(2),
            rpm: -1200,
            power_rating_pct: 127,
            esc_index: 31,
        };
        txs.push(Tx {
            src: 50,
            dst: None,
            tid: i as u8,
            msg: Msg::Status(s),
        });
    }
    for i in 0..30u8 {
        let s = EscStatus {
            error_count: rng.next() as u32,
            voltage: rng.float(),
            current: rng.float(),
            temperature: rng.float(),
            rpm: rng.range(-131072, 131071) as i32,
            power_rating_pct: rng.range(0, 127) as u8,
            esc_index: rng.range(0, 31) as u8,
        };
        txs.push(Tx {
            src: 51 + i % 4,
            dst: None,
            tid: i % 32,
            msg: Msg::Status(s),
        });
    }
    for i in 0..8u8 {
        let n = NodeStatus {
            uptime_sec: rng.next() as u32,
            health: Health::from_code(i),
            mode: Mode::from_code(7 - i),
            sub_mode: i % 8,
            vendor_specific_status_code: rng.next() as u16,
        };
        txs.push(Tx {
            src: 60 + i,
            dst: None,
            tid: 31 - i,
            msg: Msg::Node(n),
        });
    }
    for i in 0..10u8 {
        let cmd: Vec<i16> = (0..rng.range(0, 20))
            .map(|_| rng.range(-8192, 8191) as i16)
            .collect();
        txs.push(Tx {
            src: 70,
            dst: None,
            tid: i,
            msg: Msg::Raw(RawCommand::new(&cmd).unwrap()),
        });
    }
    let mut info = GetNodeInfoResponse::default();
    info.status.health = Health::Warning;
    info.hardware_version
        .certificate_of_authenticity
        .extend([1, 2, 3]);
    info.name.extend(b"com.example.esc".iter().copied());
    txs.push(Tx {
        src: 9,
        dst: Some(5),
        tid: 12,
        msg: Msg::Info(Box::new(info)),
    });
    txs
}

#[test]
fn we_decode_pydronecan_transfers() {
    let Some(py) = peer_python("peer_dronecan") else {
        return;
    };
    let txs = python_to_ours();
    let input: String = txs.iter().map(|t| t.line() + "\n").collect();
    let out = run_peer(&py, "encode", &input);
    let mut groups: Vec<Vec<String>> = vec![Vec::new()];
    for line in out.lines() {
        if line == "END" {
            groups.push(Vec::new());
        } else {
            groups.last_mut().unwrap().push(line.to_string());
        }
    }
    groups.pop();
    assert_eq!(
        groups.len(),
        txs.len(),
        "one frame group per transfer:\n{out}"
    );

    let mut r = Reassembler::default();
    r.accept::<EscStatus>();
    r.accept::<NodeStatus>();
    r.accept::<RawCommand>();
    r.accept::<GetNodeInfoResponse>();
    for (tx, group) in txs.iter().zip(&groups) {
        // pydronecan's frames are ours, byte for byte.
        let ours: Vec<String> = tx.msg.frames(tx).iter().map(frame_line).collect();
        assert_eq!(group, &ours, "frames of {}", tx.line());
        let mut got = None;
        for line in group {
            let (id, hex) = line.split_once(' ').unwrap();
            let id = backseat_protocols::can::ExtendedId::new(u32::from_str_radix(id, 16).unwrap())
                .unwrap();
            let data: Vec<u8> = (0..hex.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
                .collect();
            let f = CanFrame::new(id, &data).unwrap();
            match r.push(&f, Duration::ZERO) {
                Received::Transfer(t) => {
                    assert_eq!(t.id.source().map(|n| n.get()), Some(tx.src));
                    assert_eq!(t.transfer_id.get(), tx.tid);
                    got = Some(Msg::decode(&t));
                }
                Received::Pending => {}
                Received::Dropped(why) => panic!("frame {line} of {} dropped: {why}", tx.line()),
            }
        }
        let got = got.unwrap_or_else(|| panic!("no transfer from {}", tx.line()));
        assert_eq!(got, tx.msg.on_wire(), "{}", tx.line());
    }
}
