//! The web map in a real browser (issue 18): Debian's Chromium, headless, driven through
//! chromium-driver by Selenium (`tests/peers/web_browser.py`, in the peer venv).
//!
//! * `backseat sim s1_alpha/alpha.moos --web 127.0.0.1:0 --warp 10` with the helm kept
//!   parked: the page loads, the DEPLOY button (from the mission's pMarineViewer block)
//!   deploys the helm, the vehicle marker moves, the survey polygon is drawn, the
//!   all-stop stops it; the measuring tool measures.
//! * `backseat run --web 127.0.0.1:0` (the daemon, sim platform, MOOS warp 10) with the
//!   s1_alpha mission in its config: the same, on the daemon's own bus.
//! * `backseat view` over the s1_alpha log of a finished run: the slider is dragged,
//!   the log plays, NAV_SPEED is plotted.
//!
//! Screenshots are saved under the cargo target directory (`web-artifacts/`) and their
//! paths printed. Skips with a message where Chromium, chromium-driver, the peer venv or
//! the shared fixtures are missing (CI installs them all: `.ci/run`).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::sync::Mutex;
use std::time::Duration;

use backseat_e2e::{peer_python, peers_dir, shared_dir};

/// One browser at a time: the machine has two cores.
static BROWSER: Mutex<()> = Mutex::new(());

const CLI: &str = env!("CARGO_BIN_EXE_backseat-e2e-cli");

fn chromium() -> Option<(PathBuf, PathBuf)> {
    let c = std::env::var_os("BACKSEAT_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    let d = std::env::var_os("BACKSEAT_CHROMEDRIVER")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromedriver"));
    if c.exists() && d.exists() {
        return Some((c, d));
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must install chromium and chromium-driver (.ci/run APT_PKGS)"
    );
    println!(
        "skipping the browser tests: {} or {} not installed (apt-get install chromium chromium-driver)",
        c.display(),
        d.display()
    );
    None
}

/// Where screenshots go: `<target dir>/web-artifacts`.
fn artifacts() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    // target/<profile>/deps/web_browser-<hash>
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .map(|p| p.join("web-artifacts"))
        .unwrap_or_else(|| std::env::temp_dir().join("backseat-web-artifacts"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A `backseat` process serving the map; ended with SIGTERM when dropped.
struct Server {
    child: Child,
    url: String,
    stderr: mpsc::Receiver<String>,
}

impl Server {
    fn start(args: &[&str]) -> Server {
        let mut child = Command::new(CLI)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("backseat-e2e-cli runs");
        let err = child.stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut seen = Vec::new();
        let url = loop {
            match rx.recv_timeout(Duration::from_secs(60)) {
                Ok(l) => {
                    if let Some(u) = l.strip_prefix("backseat: web map on ") {
                        break u.trim().to_string();
                    }
                    seen.push(l);
                }
                Err(e) => panic!("no web map address ({e}): {seen:?}"),
            }
        };
        Server {
            child,
            url,
            stderr: rx,
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        for _ in 0..50 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            // Draining its stderr is also the wait between checks.
            let _ = self.stderr.recv_timeout(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn browse(py: &Path, scenario: &str, url: &str, shots: &Path, driver: &(PathBuf, PathBuf)) {
    let out = Command::new(py)
        .arg(peers_dir().join("web_browser.py"))
        .args([scenario, url, "--shots"])
        .arg(shots)
        .arg("--chromium")
        .arg(&driver.0)
        .arg("--chromedriver")
        .arg(&driver.1)
        .output()
        .expect("the browser script runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    println!("{text}");
    assert!(
        out.status.success() && text.lines().any(|l| l == "ok"),
        "{scenario} in the browser failed:\n{text}\n{err}"
    );
    for l in text.lines().filter(|l| l.contains("\"screenshot\"")) {
        println!("screenshot artefact: {l}");
    }
}

#[test]
fn live_map_deploys_and_all_stops_in_chromium() {
    let Some(shared) = shared_dir("the live web map in a browser") else {
        return;
    };
    let Some(driver) = chromium() else {
        return;
    };
    let Some(py) = peer_python("the live web map in a browser") else {
        return;
    };
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    let out = std::env::temp_dir().join(format!("backseat-web-live-{}", std::process::id()));
    let server = Server::start(&[
        "sim",
        mission.to_str().unwrap(),
        "--web",
        "127.0.0.1:0",
        "--warp",
        "10",
        // Keep the helm parked: the page's DEPLOY button is what deploys it.
        "--deploy",
        "MOOS_MANUAL_OVERRIDE=true",
        "--duration",
        "3000",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    browse(&py, "live", &server.url, &artifacts(), &driver);
    drop(server);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn daemon_map_deploys_and_all_stops_in_chromium() {
    let Some(shared) = shared_dir("the daemon's web map in a browser") else {
        return;
    };
    let Some(driver) = chromium() else {
        return;
    };
    let Some(py) = peer_python("the daemon's web map in a browser") else {
        return;
    };
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("backseat-web-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("vehicle.toml");
    let mission = shared.join("fixtures/missions/s1_alpha/alpha.moos");
    // The helm starts parked (a daemon is never deployed by itself); MOOS on any free
    // port; the map from the flag, not the config.
    std::fs::write(
        &cfg,
        format!(
            "[mission]\nmoos = {:?}\n[platform]\ntype = \"sim\"\n\
             nav_stale_after = 5.0\ncommand_stale_after = 5.0\n\
             [moos]\nport = 0\ntime_warp = 10\n[logging]\ndir = {:?}\n",
            mission.to_str().unwrap(),
            dir.join("logs").to_str().unwrap(),
        ),
    )
    .unwrap();
    let server = Server::start(&["run", "-c", cfg.to_str().unwrap(), "--web", "127.0.0.1:0"]);
    let shots = artifacts().join("run");
    std::fs::create_dir_all(&shots).unwrap();
    browse(&py, "live", &server.url, &shots, &driver);
    drop(server);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn log_view_slider_and_plot_in_chromium() {
    let Some(shared) = shared_dir("the log view in a browser") else {
        return;
    };
    let Some(driver) = chromium() else {
        return;
    };
    let Some(py) = peer_python("the log view in a browser") else {
        return;
    };
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    // An s1_alpha run, in simulated time as fast as possible.
    let out = std::env::temp_dir().join(format!("backseat-web-view-{}", std::process::id()));
    let mut o = backseat::sim::SimOptions::new(
        backseat::sim::MissionSource::File(shared.join("fixtures/missions/s1_alpha/alpha.moos")),
        backseat::cli::sim_helm(),
    );
    o.out_dir = Some(out.clone());
    o.duration = Duration::from_secs(900);
    let run = backseat::sim::run(&o, |_| {}).expect("s1_alpha runs");
    let log = run
        .summary
        .files
        .iter()
        .find(|f| f.extension().is_some_and(|e| e == "alog"))
        .expect("an alog")
        .clone();
    let server = Server::start(&["view", log.to_str().unwrap(), "--web", "127.0.0.1:0"]);
    browse(&py, "view", &server.url, &artifacts(), &driver);
    drop(server);
    let _ = std::fs::remove_dir_all(&out);
}
