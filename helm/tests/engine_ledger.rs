//! The contact ledger against the m2_berta reference trace: NODE_REPORTs are fed by the
//! replay rule and our `IVPHELM_LEDGER_SUMMARY` is compared with the reference's at
//! every Iterate() call. The README quantifies the ambiguity of relayed reports (about
//! one call in ten may have seen one report more or fewer), so the test requires 80 %.

mod common;

use backseat_helm::engine::replay::{parse_trace, TraceKind, DELIVERY_MARGIN};
use backseat_helm::engine::ContactLedger;
use backseat_helm::logic::Value;

#[test]
fn m2_berta_abe_ledger_summary() {
    let Some(path) = common::fixture("traces/m2_berta_abe.trace") else {
        return;
    };
    let text = std::fs::read_to_string(path).unwrap();
    let (events, _) = parse_trace(&text);
    let opens: Vec<usize> = events
        .iter()
        .enumerate()
        .filter(|(_, e)| e.kind == TraceKind::Out && e.var == "IVPHELM_CPU")
        .map(|(i, _)| i)
        .collect();
    let mut ledger = ContactLedger::new();
    let (mut fed, mut total, mut ok, mut who_ok) = (0, 0, 0, 0);
    for (ci, &oi) in opens.iter().enumerate() {
        let s_n = events[oi].t;
        while fed < events.len() && events[fed].t < s_n - DELIVERY_MARGIN {
            let e = &events[fed];
            if e.kind == TraceKind::In && e.var == "NODE_REPORT" {
                if let Value::Str(s) = &e.value {
                    let _ = ledger.process(s, "abe", e.t);
                }
            }
            fed += 1;
        }
        ledger.clear_stale(s_n, 45.0, &[]);
        let end = opens.get(ci + 1).copied().unwrap_or(events.len());
        let reference = events[oi..end]
            .iter()
            .find(|e| e.kind == TraceKind::Out && e.var == "IVPHELM_LEDGER_SUMMARY");
        if let Some(r) = reference {
            let Value::Str(r) = &r.value else { continue };
            total += 1;
            let ours = ledger.summary();
            if *r == ours {
                ok += 1;
            }
            let who = |s: &str| s.split("who:").nth(1).map(str::to_string);
            if who(r) == who(&ours) {
                who_ok += 1;
            }
        }
    }
    let rate = ok as f64 / total as f64;
    let who_rate = who_ok as f64 / total as f64;
    println!(
        "ledger summary: {ok}/{total} exact ({:.1}%), contacts {who_ok}/{total} ({:.1}%)",
        100.0 * rate,
        100.0 * who_rate
    );
    assert!(total > 3000);
    assert!(rate >= 0.8, "{rate}");
    assert!(who_rate >= 0.99, "{who_rate}");
}
