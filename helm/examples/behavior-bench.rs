//! Behaviour benchmark: the time one behaviour takes to build its objective function
//! (`on_run_state`, spec §4.6 part 2) as the vehicle moves, for Loiter and the heavier
//! behaviours of issue 15 (LegRun, BearingLine, ...), with Waypoint as the baseline.
//! Each behaviour is built from mission-like parameters, then run `N` times against a
//! vehicle walking a circle of radius 60 m round (30,−60) at 2 m/s (ZigZag: a straight
//! line east), nav changing every call so nothing is reused; the table gives the median,
//! p99 and max per call and the pieces of the function made (BearingLine makes none: it
//! only draws, so its row is the cost of a running iteration).
//!
//! Run: `cargo run --release -p backseat-helm --example behavior-bench [N]` (default
//! N = 5000).

use std::time::Instant;

use backseat_helm::behaviors::{build_behavior, BhvCtx};
use backseat_helm::engine::ContactLedger;
use backseat_helm::ivp::Domain;
use backseat_helm::logic::InfoBuffer;

struct Case {
    kind: &'static str,
    domain: &'static str,
    lines: &'static [(&'static str, &'static str)],
    depth: bool,
    /// Drive a straight line east instead of the circle.
    straight: bool,
}

const CASES: &[Case] = &[
    Case {
        kind: "BHV_Waypoint",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            ("speed", "2"),
            ("points", "60,-40:60,-160:150,-160:180,-100:150,-40"),
            ("lead", "8"),
            ("repeat", "1000"),
        ],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_Loiter",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            ("speed", "1.3"),
            ("clockwise", "best"),
            ("radius", "4"),
            ("nm_radius", "15"),
            ("polygon", "radial:: x=20, y=-80, radius=20, pts=8, snap=1"),
        ],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_LegRun",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            ("p1", "0,-20"),
            ("p2", "100,-120"),
            ("turn_rad", "15"),
            ("speed", "2"),
            ("capture_radius", "5"),
            ("slip_radius", "10"),
            ("repeat", "1000"),
        ],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_BearingLine",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[("bearing_point", "100,-100"), ("line_pct", "50")],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_ZigZag",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            ("speed", "2"),
            ("stem_hdg", "90"),
            ("zig_angle", "30"),
            ("hdg_thresh", "5"),
        ],
        depth: false,
        straight: true,
    },
    Case {
        kind: "BHV_FixedTurn",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[("fix_turn", "10000"), ("speed", "2"), ("turn_dir", "port")],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_HeadingChange",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            // The vehicle circles to port: a starboard change never completes.
            ("heading_delta", "350"),
            ("turn_type", "starboard"),
        ],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_MemoryTurnLimit",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[("memory_time", "10"), ("turn_range", "45")],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_StationKeep",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[
            ("station_pt", "30,-60"),
            ("outer_radius", "15"),
            ("inner_radius", "5"),
        ],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_MaxSpeed",
        domain: "course:0:359:360 speed:0:4:41",
        lines: &[("max_speed", "1.5")],
        depth: false,
        straight: false,
    },
    Case {
        kind: "BHV_GoToDepth",
        domain: "course:0:359:360 speed:0:4:41 depth:0:199:200",
        lines: &[("depth", "10,5:20,5:30,5"), ("repeat", "1000")],
        depth: true,
        straight: false,
    },
    Case {
        kind: "BHV_MaxDepth",
        domain: "course:0:359:360 speed:0:4:41 depth:0:199:200",
        lines: &[("max_depth", "7"), ("tolerance", "1")],
        depth: true,
        straight: false,
    },
    Case {
        kind: "BHV_PeriodicSurface",
        domain: "course:0:359:360 speed:0:4:41 depth:0:199:200",
        lines: &[("period", "1"), ("max_time_at_surface", "100000")],
        depth: true,
        straight: false,
    },
];

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5000);
    println!("function build time per call (on_run_state), {n} calls each, moving vehicle");
    println!();
    println!("| behaviour | domain | pieces (median) | median µs | p99 µs | max µs |");
    println!("|---|---|---|---|---|---|");
    let ledger = ContactLedger::new();
    for c in CASES {
        let domain: Domain = c.domain.parse().expect("domain");
        let mut lines: Vec<(&str, &str)> = vec![("name", "b")];
        lines.extend_from_slice(c.lines);
        let (mut b, mut core) = match build_behavior(c.kind, &domain, "abe", lines) {
            Ok(x) => x,
            Err(e) => {
                println!("| {} | {e} | | | | |", c.kind);
                continue;
            }
        };
        let mut info = InfoBuffer::new(0.0);
        let mut times = Vec::with_capacity(n);
        let mut pieces = Vec::with_capacity(n);
        let warm = n / 10;
        for k in 0..(n + warm) {
            let t = k as f64 * 0.25;
            // 2 m/s on a circle of radius 60 m round (30,-60), counter-clockwise.
            let a = t * 2.0 / 60.0;
            let (x, y, heading) = if c.straight {
                (2.0 * t, 0.0, 90.0)
            } else {
                let h = (90.0 - (a.to_degrees() + 90.0)).rem_euclid(360.0);
                (30.0 + 60.0 * a.cos(), -60.0 + 60.0 * a.sin(), h)
            };
            info.set_time(t);
            info.set_double("NAV_X", x, t);
            info.set_double("NAV_Y", y, t);
            info.set_double("NAV_HEADING", heading, t);
            info.set_double("NAV_SPEED", 2.0, t);
            info.set_double("DESIRED_SPEED", 2.0, t);
            if c.depth {
                info.set_double("NAV_DEPTH", 5.0 + 5.0 * a.sin(), t);
            }
            let ctx = BhvCtx {
                info: &info,
                helm_domain: &domain,
                now: t,
                iteration: k as u64 + 1,
                contacts: &ledger,
            };
            let t0 = Instant::now();
            let f = b.on_run_state(&mut core, &ctx);
            let dt = t0.elapsed().as_secs_f64() * 1e6;
            core.posts.clear();
            if k >= warm {
                times.push(dt);
                pieces.push(f.as_ref().map_or(0, |f| f.len()));
            }
            info.clear_delta_vectors();
        }
        times.sort_by(f64::total_cmp);
        pieces.sort_unstable();
        println!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.1} |",
            c.kind,
            c.domain.replace(' ', " × "),
            pieces[pieces.len() / 2],
            quantile(&times, 0.5),
            quantile(&times, 0.99),
            times[times.len() - 1],
        );
    }
}
