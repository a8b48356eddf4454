//! `backseat run --shoreside` as systemd runs it (issue 16; platforms spec §6, STYLE §3):
//! a shoreside has no platform and no helm, so the helm loop's watchdog heartbeat never
//! fires there; a unit with `WatchdogSec=` would be killed. The shoreside kicks the
//! watchdog from pShare's tick instead. With a notify socket of the test's own standing in
//! for systemd and a 1 s watchdog, the shoreside must say READY=1, send WATCHDOG=1 about
//! every 0.5 s, keep kicking after its pShare panicked and was rebuilt (the test hook;
//! the rebuilt app carries the heartbeat), and on SIGTERM say STOPPING=1 and exit 0. Everything on 127.0.0.1, ports picked by the OS.

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use backseat::moos::tools::{poke, Assignment};
use common::daemon::Daemon;
use common::notify::Notes;
use tokio::net::UnixDatagram;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("backseat-shore-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn max_gap(kicks: &[Instant]) -> Duration {
    kicks
        .windows(2)
        .map(|w| w[1] - w[0])
        .max()
        .unwrap_or_default()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shoreside_says_ready_kicks_the_watchdog_from_pshare_and_stops_cleanly() {
    let dir = scratch("watchdog");
    let notify = dir.join("notify.sock");
    let notes = Notes::listen(UnixDatagram::bind(&notify).unwrap());
    // A shoreside mission with no helm at all: pShare and the brokers only.
    std::fs::write(
        dir.join("shore.moos"),
        "ServerHost = localhost\nServerPort = 9000\nCommunity = shoreside\n\
         MOOSTimeWarp = 1\n\n\
         ProcessConfig = ANTLER\n{\n  Run = MOOSDB @ NewConsole = false\n  \
         Run = pShare @ NewConsole = false\n  Run = pHostInfo @ NewConsole = false\n  \
         Run = uFldShoreBroker @ NewConsole = false\n}\n\n\
         ProcessConfig = pShare\n{\n  input = route = localhost:9200\n}\n\n\
         ProcessConfig = uFldShoreBroker\n{\n  AppTick = 1\n  qbridge = DEPLOY, NODE_REPORT\n}\n",
    )
    .unwrap();
    let cfg = dir.join("shore.toml");
    std::fs::write(
        &cfg,
        format!(
            "[mission]\nmoos = \"{}\"\n\
             [moos]\nhost = \"127.0.0.1\"\nport = 0\ntime_warp = 1\n\
             [share]\nlisten = \"127.0.0.1:0\"\n\
             [logging]\ndir = \"\"\n\
             [faults]\ntest_hooks = true\n",
            dir.join("shore.moos").display()
        ),
    )
    .unwrap();
    let t0 = Instant::now();
    let mut d = Daemon::run(&cfg, &["--shoreside"], Some(&notify));
    assert!(
        notes
            .until(t0, Duration::from_secs(20), |s| s.contains("READY=1"))
            .await
            .is_some(),
        "no READY=1: {:?}",
        notes.all()
    );

    // The status line: no vehicle yet, then the vehicle whose node report arrives.
    assert!(
        notes
            .until(t0, Duration::from_secs(5), |s| s
                .contains("STATUS=shoreside: no vehicle heard yet"))
            .await
            .is_some(),
        "no shoreside STATUS=: {:?}",
        notes.all()
    );
    let report = [Assignment::parse("NODE_REPORT:=NAME=abe,X=10,Y=-4,SPD=1.2,HDG=90").unwrap()];
    let r = poke(&d.moos, &report, Duration::from_secs(5))
        .await
        .expect("poke");
    assert!(r.iter().all(|r| r.accepted), "{r:?}");
    assert!(
        notes
            .until(t0, Duration::from_secs(5), |s| s
                .contains("STATUS=shoreside: 1 vehicle heard: abe"))
            .await
            .is_some(),
        "the status does not name the vehicle heard: {:?}",
        notes.all()
    );

    // Running: WATCHDOG=1 about every 0.5 s, never a gap near the 1 s WatchdogSec.
    let t = Instant::now();
    tokio::time::sleep(Duration::from_millis(3000)).await;
    let kicks = notes.kicks_since(t);
    assert!(
        (4..=8).contains(&kicks.len()),
        "{} watchdog kicks in 3 s: {:?}",
        kicks.len(),
        notes.all()
    );
    assert!(
        max_gap(&kicks) < Duration::from_millis(900),
        "a gap of {:?} between kicks",
        max_gap(&kicks)
    );

    // pShare panics (the test hook) and is rebuilt from its factory: the rebuilt app
    // carries the heartbeat, so the kicks go on after the restart.
    let t = Instant::now();
    let a = [Assignment::parse("BACKSEAT_TEST_FAULT=panic:pShare").unwrap()];
    let r = poke(&d.moos, &a, Duration::from_secs(5))
        .await
        .expect("poke");
    assert!(r.iter().all(|r| r.accepted), "{r:?}");
    let end = Instant::now() + Duration::from_secs(15);
    let restarted = loop {
        let f = d.lines_with("task fault");
        if let Some((at, _)) = f
            .iter()
            .find(|(_, l)| l.contains("task=pShare,event=restarted"))
        {
            break *at;
        }
        assert!(Instant::now() < end, "pShare was not restarted: {f:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    tokio::time::sleep(Duration::from_millis(2000)).await;
    let after = notes.kicks_since(restarted);
    assert!(
        after.len() >= 3,
        "{} kicks in the 2 s after pShare's restart (poked at {t:?}): {:?}",
        after.len(),
        notes.all()
    );
    assert!(
        max_gap(&after) < Duration::from_millis(900),
        "a gap of {:?} between kicks after the restart",
        max_gap(&after)
    );

    // SIGTERM: STOPPING=1, exit 0.
    let t = Instant::now();
    let pid = d.child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    assert!(
        notes
            .until(t, Duration::from_secs(3), |s| s.contains("STOPPING=1"))
            .await
            .is_some(),
        "no STOPPING=1: {:?}",
        notes.all()
    );
    let status = loop {
        if let Some(s) = d.child.try_wait().unwrap() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(3), "did not exit in 3 s");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert!(status.success(), "{status:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
