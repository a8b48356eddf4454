//! Property tests of DroneCAN reassembly under bus faults (spec §2.1): several
//! nodes send RawCommand (random lengths 0–20), esc.Status and NodeStatus
//! transfers; their frames are lost, duplicated and interleaved at random, and
//! random garbage frames are mixed in. Checked: the reassembler never panics,
//! never exceeds its session and buffer bounds, delivers per session an
//! in-order subsequence of what was sent (nothing invented, nothing twice,
//! every payload decoding to the value sent), and with no loss delivers
//! everything exactly once.

use core::time::Duration;

use backseat_protocols::can::{CanFrame, ExtendedId};
use backseat_protocols::dronecan::types::{EscStatus, Health, Mode, NodeStatus, RawCommand};
use backseat_protocols::dronecan::{
    encode_message, DataType, FrameId, NodeId, Priority, Reassembler, Received, RxConfig,
    TransferId,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A message as sent.
#[derive(Debug, Clone, PartialEq)]
enum Msg {
    Raw(RawCommand),
    Status(EscStatus),
    Node(NodeStatus),
}

impl Msg {
    fn type_id(&self) -> u16 {
        match self {
            Msg::Raw(_) => RawCommand::TYPE_ID,
            Msg::Status(_) => EscStatus::TYPE_ID,
            Msg::Node(_) => NodeStatus::TYPE_ID,
        }
    }

    fn frames(&self, src: NodeId, tid: TransferId) -> Vec<CanFrame> {
        fn go<T: DataType>(m: &T, src: NodeId, tid: TransferId) -> Vec<CanFrame> {
            let mut buf = vec![0u8; T::MAX_BYTES];
            encode_message(m, Priority::DEFAULT, src, tid, &mut buf)
                .unwrap()
                .collect()
        }
        match self {
            Msg::Raw(m) => go(m, src, tid),
            Msg::Status(m) => go(m, src, tid),
            Msg::Node(m) => go(m, src, tid),
        }
    }
}

fn msg() -> impl Strategy<Value = Msg> {
    prop_oneof![
        proptest::collection::vec(-8192i16..=8191, 0..=20)
            .prop_map(|v| Msg::Raw(RawCommand::new(&v).unwrap())),
        (any::<u32>(), -131072i32..=131071, 0u8..=127, 0u8..32).prop_map(|(e, rpm, p, i)| {
            Msg::Status(EscStatus {
                error_count: e,
                voltage: 12.5,
                current: -3.25,
                temperature: 310.0,
                rpm,
                power_rating_pct: p,
                esc_index: i,
            })
        }),
        (any::<u32>(), any::<u16>()).prop_map(|(up, v)| Msg::Node(NodeStatus {
            uptime_sec: up,
            health: Health::Warning,
            mode: Mode::Operational,
            sub_mode: 1,
            vendor_specific_status_code: v,
        })),
    ]
}

/// splitmix64: the fault schedule's randomness, seeded by proptest.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

/// A sent transfer: session (node, type) and what it carried.
#[derive(Debug, Clone, PartialEq)]
struct Sent {
    node: u8,
    type_id: u16,
    tid: u8,
    msg: Msg,
}

struct Outcome {
    sent: Vec<Sent>,
    got: Vec<Sent>,
}

/// What a received transfer carried; `None` if it does not decode (which only
/// forged frames can cause).
fn decode(node: u8, t: &backseat_protocols::dronecan::Transfer<'_>) -> Option<Sent> {
    let msg = if t.is::<RawCommand>() {
        Msg::Raw(t.decode().ok()?)
    } else if t.is::<EscStatus>() {
        Msg::Status(t.decode().ok()?)
    } else {
        Msg::Node(t.decode().ok()?)
    };
    Some(Sent {
        node,
        type_id: msg.type_id(),
        tid: t.transfer_id.get(),
        msg,
    })
}

/// Garbage mixed into the bus, in percent of frames.
#[derive(Debug, Clone, Copy, Default)]
struct Garbage {
    /// Random frames of types nobody accepted (must not disturb anything).
    foreign: u64,
    /// Random data under the ids of the real sessions (forgeries).
    forged: u64,
}

/// Send `plan` (per node, its messages) through the faults and reassemble.
fn run(plan: &[Vec<Msg>], seed: u64, loss: u64, dup: u64, garbage: Garbage) -> Outcome {
    let mut rng = Rng(seed);
    // Per-session frame streams, with losses and adjacent duplicates applied.
    let mut streams: Vec<Vec<CanFrame>> = Vec::new();
    let mut sent = Vec::new();
    for (n, msgs) in plan.iter().enumerate() {
        let node = n as u8 + 1;
        let src = NodeId::new(node).unwrap();
        let mut tids = [TransferId::ZERO; 3];
        let mut per_type: [Vec<CanFrame>; 3] = Default::default();
        for m in msgs {
            let slot = match m {
                Msg::Raw(_) => 0,
                Msg::Status(_) => 1,
                Msg::Node(_) => 2,
            };
            let tid = tids[slot];
            tids[slot] = tid.next();
            sent.push(Sent {
                node,
                type_id: m.type_id(),
                tid: tid.get(),
                msg: m.clone(),
            });
            for f in m.frames(src, tid) {
                if rng.chance(loss) {
                    continue;
                }
                per_type[slot].push(f);
                if rng.chance(dup) {
                    per_type[slot].push(f);
                }
            }
        }
        streams.extend(per_type);
    }
    let mut r = Reassembler::new(RxConfig {
        max_sessions: 16,
        ..RxConfig::default()
    });
    r.accept::<RawCommand>();
    r.accept::<EscStatus>();
    r.accept::<NodeStatus>();
    let cap = r.config().max_sessions * r.config().max_payload;
    let mut got = Vec::new();
    let mut now = Duration::ZERO;
    let mut pos = vec![0usize; streams.len()];
    loop {
        let open: Vec<usize> = (0..streams.len())
            .filter(|&i| pos[i] < streams[i].len())
            .collect();
        if open.is_empty() {
            break;
        }
        now += Duration::from_micros(rng.next() % 500);
        let forged = rng.chance(garbage.forged);
        if forged || rng.chance(garbage.foreign) {
            let id = if forged {
                let node = NodeId::new((rng.next() % plan.len() as u64) as u8 + 1).unwrap();
                let ty = [RawCommand::TYPE_ID, EscStatus::TYPE_ID, NodeStatus::TYPE_ID]
                    [(rng.next() % 3) as usize];
                FrameId::message(Priority::DEFAULT, ty, node).to_raw()
            } else {
                let raw = ExtendedId::masked(rng.next() as u32);
                match FrameId::from_raw(raw) {
                    Ok(FrameId::Message { type_id, .. })
                        if [RawCommand::TYPE_ID, EscStatus::TYPE_ID, NodeStatus::TYPE_ID]
                            .contains(&type_id) =>
                    {
                        ExtendedId::masked(raw.as_raw() ^ 0x10_0000)
                    }
                    _ => raw,
                }
            };
            let len = (rng.next() % 9) as usize;
            let bytes = rng.next().to_le_bytes();
            let f = CanFrame::new(id, &bytes[..len]).unwrap();
            if let Received::Transfer(t) = r.push(&f, now) {
                if let Some(s) = t.id.source().and_then(|n| decode(n.get(), &t)) {
                    got.push(s);
                }
            }
        }
        let i = open[(rng.next() % open.len() as u64) as usize];
        let f = streams[i][pos[i]];
        pos[i] += 1;
        if let Received::Transfer(t) = r.push(&f, now) {
            let node = t.id.source().unwrap().get();
            if let Some(s) = decode(node, &t) {
                got.push(s);
            } else {
                assert!(garbage.forged > 0, "a real transfer did not decode");
            }
        }
        assert!(r.session_count() <= 16);
        assert!(r.buffered_capacity() <= cap);
    }
    Outcome { sent, got }
}

/// Whether, for every session, `got` is an in-order subsequence of `sent`.
fn subsequence_per_session(o: &Outcome) -> Result<(), String> {
    let mut sessions: Vec<(u8, u16)> = o.sent.iter().map(|s| (s.node, s.type_id)).collect();
    sessions.sort_unstable();
    sessions.dedup();
    for (node, ty) in sessions {
        let sent: Vec<_> = o
            .sent
            .iter()
            .filter(|s| s.node == node && s.type_id == ty)
            .collect();
        let got: Vec<_> = o
            .got
            .iter()
            .filter(|s| s.node == node && s.type_id == ty)
            .collect();
        let mut it = sent.iter();
        for g in &got {
            if !it.any(|s| *s == *g) {
                return Err(format!(
                    "node {node} type {ty}: {g:?} was not sent (or came twice, or out of order)"
                ));
            }
        }
    }
    if o.got.iter().any(|g| {
        !o.sent
            .iter()
            .any(|s| s.node == g.node && s.type_id == g.type_id)
    }) {
        return Err("a transfer from a session that sent nothing".into());
    }
    Ok(())
}

fn plan() -> impl Strategy<Value = Vec<Vec<Msg>>> {
    proptest::collection::vec(proptest::collection::vec(msg(), 0..25), 1..=5)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: RngSeed::Fixed(0xD0_0C_A1),
        ..ProptestConfig::default()
    })]

    /// No loss: duplicates and interleaving cost nothing.
    #[test]
    fn duplicated_and_interleaved_all_arrive_once(plan in plan(), seed in any::<u64>()) {
        let o = run(&plan, seed, 0, 30, Garbage::default());
        prop_assert_eq!(subsequence_per_session(&o), Ok(()));
        prop_assert_eq!(o.got.len(), o.sent.len(), "every transfer arrives exactly once");
    }

    /// Loss, duplicates and interleaving: what arrives was sent, in order, once.
    #[test]
    fn lossy_bus_delivers_a_subsequence(plan in plan(), seed in any::<u64>(), loss in 1u64..40, dup in 0u64..40) {
        let o = run(&plan, seed, loss, dup, Garbage::default());
        prop_assert_eq!(subsequence_per_session(&o), Ok(()));
    }

    /// Frames of types nobody accepted, mixed in, disturb nothing.
    #[test]
    fn foreign_frames_change_nothing(plan in plan(), seed in any::<u64>(), foreign in 1u64..60) {
        let o = run(&plan, seed, 0, 10, Garbage { foreign, forged: 0 });
        prop_assert_eq!(subsequence_per_session(&o), Ok(()));
        prop_assert_eq!(o.got.len(), o.sent.len());
    }

    /// Forged frames under the real sessions' ids: transfers may be lost or
    /// forged, but nothing panics and `run` finds the session and buffer
    /// bounds kept after every frame.
    #[test]
    fn forged_frames_keep_the_bounds(plan in plan(), seed in any::<u64>(), loss in 0u64..20, forged in 1u64..60) {
        run(&plan, seed, loss, 10, Garbage { foreign: 10, forged });
    }

    /// Arbitrary frames alone, at arbitrary times.
    #[test]
    fn arbitrary_frames(frames in proptest::collection::vec((0u32..0x2000_0000, proptest::collection::vec(any::<u8>(), 0..=8), 0u64..3_000_000), 0..300)) {
        let mut r = Reassembler::new(RxConfig { max_sessions: 8, max_payload: 64, ..RxConfig::default() });
        r.accept::<RawCommand>();
        r.accept::<EscStatus>();
        r.accept::<NodeStatus>();
        let mut now = Duration::ZERO;
        for (id, data, dt) in frames {
            now += Duration::from_micros(dt);
            let f = CanFrame::new(ExtendedId::new(id).unwrap(), &data).unwrap();
            let _ = r.push(&f, now);
            prop_assert!(r.session_count() <= 8);
            prop_assert!(r.buffered_capacity() <= 8 * 64);
        }
    }
}
