//! A fleet across processes (spec §12.9–§12.10, §13.1 item 3): three `backseat run`
//! daemons on 127.0.0.1 — the m2_berta shoreside (`--shoreside`) and its two vehicles
//! abe and ben, each on the sim platform with its own MOOS and pShare ports (all picked
//! by the OS: port 0) — find each other through pShare over UDP and the uField broker
//! handshake, with 5 % of every daemon's datagrams dropped (`[share] test_loss`). The
//! shoreside's `DEPLOY_ALL` reaches both vehicles; the vehicles learn of each other only
//! through the shoreside; when the shore's uTimerScript swaps their loiter regions they
//! cross, avdcol_<other> is spawned on abe and dies again, and they never come closer
//! than 10 m (ranges from the node reports the shoreside receives).

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use backseat::geodesy::Geodesy;
use backseat::moos::tools::{poke, Assignment};
use common::daemon::Daemon;
use common::watch::watch_for;

fn fixtures() -> Option<PathBuf> {
    let d = common::shared().join("fixtures/missions/m2_berta");
    if d.join("meta_vehicle.moos").exists() {
        Some(d)
    } else {
        eprintln!("fleet_udp skipped: no m2_berta fixtures at {}", d.display());
        None
    }
}

/// `backseat run -c config [--shoreside]` and the pShare port it reports on stderr.
fn start(config: &Path, shoreside: bool) -> (Daemon, u16) {
    let extra: &[&str] = if shoreside { &["--shoreside"] } else { &[] };
    let d = Daemon::run(config, extra, None);
    let line = d
        .wait_line("pShare listening", Duration::from_secs(60))
        .expect("the daemon reports its pShare port");
    let port = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("port="))
        .and_then(|p| p.parse::<u16>().ok())
        .expect("a port= field");
    (d, port)
}

fn common_macros() -> String {
    "WARP = \"10\", IP_ADDR = \"localhost\", SHORE_IP = \"localhost\", SHORE_PSHARE = \"9200\", \
     XMODE = \"SIM\", STOCK_SPD = \"2\", MAX_SPD = \"2\", MMOD = \"\""
        .into()
}

fn write_config(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, body).unwrap();
    p
}

fn vehicle_config(
    fx: &Path,
    dir: &Path,
    name: &str,
    start: &str,
    loiter: &str,
    shore: u16,
    seed: u64,
) -> PathBuf {
    let body = format!(
        r#"
[mission]
moos = "{fx}/meta_vehicle.moos"
bhv = ["{fx}/meta_vehicle.bhv"]
macros = {{ VNAME = "{name}", START_POS = "{start}", LOITER_POS = "{loiter}", MOOS_PORT = "9001", PSHARE_PORT = "9201", {common} }}

[moos]
host = "127.0.0.1"
port = 0
time_warp = 10.0

[platform]
type = "sim"

[share]
enabled = true
listen = "127.0.0.1:0"
shore = ["127.0.0.1:{shore}"]
ignore_white_list = true
test_loss = 0.05
test_seed = {seed}

[logging]
dir = ""
"#,
        fx = fx.display(),
        common = common_macros(),
    );
    write_config(dir, name, &body)
}

fn field(report: &str, key: &str) -> Option<f64> {
    report.split(',').find_map(|f| {
        let (k, v) = f.split_once('=')?;
        (k == key).then(|| v.parse().ok()).flatten()
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_daemons_share_node_reports_and_commands_over_lossy_udp() {
    let Some(fx) = fixtures() else { return };
    let dir = std::env::temp_dir().join(format!("backseat-fleet-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    let shore_cfg = write_config(
        &dir,
        "shoreside",
        &format!(
            r#"
[mission]
moos = "{fx}/meta_shoreside.moos"
macros = {{ WARP = "10", IP_ADDR = "localhost", MOOS_PORT = "9000", PSHARE_PORT = "9200", LAUNCH_GUI = "no", MMOD = "", VNAMES = "abe:ben" }}

[moos]
host = "127.0.0.1"
port = 0
time_warp = 10.0

[share]
listen = "127.0.0.1:0"
ignore_white_list = true
test_loss = 0.05
test_seed = 3

[logging]
dir = ""
"#,
            fx = fx.display()
        ),
    );
    let (shore, shore_port) = start(&shore_cfg, true);
    let abe_cfg = vehicle_config(
        &fx,
        &dir,
        "abe",
        "x=0,y=0,heading=180",
        "x=0,y=-75",
        shore_port,
        1,
    );
    let ben_cfg = vehicle_config(
        &fx,
        &dir,
        "ben",
        "x=180,y=0,heading=180",
        "x=125,y=-50",
        shore_port,
        2,
    );
    let (abe, abe_port) = start(&abe_cfg, false);
    let (ben, ben_port) = start(&ben_cfg, false);
    assert_ne!(abe_port, ben_port);

    // Both vehicles registered with the shoreside (the handshake, over lossy UDP).
    let registered = watch_for(
        &shore.moos,
        &["UFSB_NODE_COUNT"],
        Duration::from_secs(60),
        |_, v| v.starts_with('2'),
    )
    .await;
    assert!(registered, "the shoreside never saw both vehicles");

    // Deploy from the shoreside, as pMarineViewer's DEPLOY button does.
    for a in [
        "DEPLOY_ALL=true",
        "MOOS_MANUAL_OVERRIDE_ALL=false",
        "AVOID_ALL=true",
        "RETURN_ALL=false",
    ] {
        let r = poke(
            &shore.moos,
            &[Assignment::parse(a).unwrap()],
            Duration::from_secs(5),
        )
        .await
        .expect("poke");
        assert!(r.iter().all(|r| r.accepted), "{a}: {r:?}");
    }

    // Ranges from the reports the shoreside receives, while abe goes through one
    // encounter: avdcol_ben spawned, then dead.
    let geo = Geodesy::new(43.8253, -70.3304).unwrap();
    // (closest range, reports seen), shared with the shoreside watcher.
    let seen = std::sync::Arc::new(std::sync::Mutex::new((f64::INFINITY, 0u32)));
    let shore_watch = {
        let addr = shore.moos.clone();
        let seen = seen.clone();
        tokio::spawn(async move {
            let mut last: std::collections::BTreeMap<String, (f64, f64, f64)> = Default::default();
            watch_for(&addr, &["NODE_REPORT"], Duration::from_secs(300), |_, v| {
                let name = v
                    .split(',')
                    .find_map(|f| f.strip_prefix("NAME="))
                    .unwrap_or("")
                    .to_string();
                let (Some(t), Some(lat), Some(lon)) =
                    (field(v, "TIME"), field(v, "LAT"), field(v, "LON"))
                else {
                    return false;
                };
                let (x, y) = geo.latlon_to_local(lat, lon);
                let other = if name == "abe" { "ben" } else { "abe" };
                let mut s = seen.lock().unwrap();
                s.1 += 1;
                if let Some(&(to, xo, yo)) = last.get(other) {
                    // Reports of the two taken within 0.5 s (warped) of each other.
                    if (t - to).abs() <= 0.5 {
                        s.0 = s.0.min(((x - xo).powi(2) + (y - yo).powi(2)).sqrt());
                    }
                }
                last.insert(name, (t, x, y));
                false
            })
            .await;
        })
    };
    let mut spawned = false;
    let mut alerts = 0;
    let encounter = watch_for(
        &abe.moos,
        &["IVPHELM_LIFE_EVENT", "CONTACT_INFO"],
        Duration::from_secs(150),
        |k, v| {
            if k == "CONTACT_INFO" && v.contains("contact=ben") {
                alerts += 1;
            }
            if k == "IVPHELM_LIFE_EVENT" && v.contains("bname=avdcol_ben") {
                if v.contains("event=spawn") {
                    spawned = true;
                } else if v.contains("event=death") && spawned {
                    return true;
                }
            }
            false
        },
    )
    .await;
    shore_watch.abort();
    let _ = shore_watch.await;
    let (closest, reports) = *seen.lock().unwrap();
    eprintln!(
        "fleet_udp: {reports} node reports at the shoreside, {alerts} CONTACT_INFO on abe, closest {closest:.1} m"
    );
    assert!(alerts > 0, "abe never got a contact alert about ben");
    assert!(spawned, "avdcol_ben never spawned on abe");
    assert!(
        encounter,
        "avdcol_ben never died on abe (the encounter did not end)"
    );
    assert!(
        reports > 100,
        "the shoreside got only {reports} node reports"
    );
    assert!(
        closest.is_finite(),
        "no simultaneous reports of both vehicles"
    );
    assert!(closest > 10.0, "abe and ben came within {closest:.1} m");
    assert!(
        closest < 80.0,
        "they never approached ({closest:.1} m): no encounter was checked"
    );
    drop((abe, ben, shore));
    let _ = std::fs::remove_dir_all(&dir);
}
