//! `backseat` as a child process of a test: started with the arguments (and, standing in
//! for systemd, the notify socket) the test chooses; its stderr read in the background,
//! every line kept with when it was read and error lines echoed to the test's output; the
//! MOOS address it reports waited for; the process killed when the test drops it.

#![allow(dead_code)]

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// A running `backseat` (see the module doc).
pub struct Daemon {
    /// The process.
    pub child: Child,
    /// The MOOS address it reported (`backseat: serving MOOS on ADDR`).
    pub moos: String,
    lines: Arc<Mutex<Vec<(Instant, String)>>>,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Daemon {
    /// Starts `backseat run -c CONFIG EXTRA...` (see [`start`](Self::start)).
    pub fn run(config: &Path, extra: &[&str], notify: Option<&Path>) -> Daemon {
        let mut args: Vec<&OsStr> = vec![OsStr::new("run"), OsStr::new("-c"), config.as_os_str()];
        args.extend(extra.iter().map(OsStr::new));
        Daemon::start(&args, notify)
    }

    /// Starts `backseat ARGS` with `RUST_LOG=info`; with `notify`, also `NOTIFY_SOCKET`
    /// and a 1 s watchdog as systemd would set them. Waits up to 60 s for the MOOS
    /// address.
    pub fn start<S: AsRef<OsStr>>(args: &[S], notify: Option<&Path>) -> Daemon {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_backseat"));
        cmd.args(args)
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(sock) = notify {
            cmd.env("NOTIFY_SOCKET", sock)
                .env("WATCHDOG_USEC", "1000000")
                .env_remove("WATCHDOG_PID");
        }
        let mut child = cmd.spawn().expect("backseat runs");
        let err = child.stderr.take().expect("stderr");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let keep = lines.clone();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if let Some(a) = line.strip_prefix("backseat: serving MOOS on ") {
                    let _ = tx.send(a.trim().to_string());
                }
                if line.contains("ERROR") || line.starts_with("error") {
                    eprintln!("daemon: {line}");
                }
                keep.lock().unwrap().push((Instant::now(), line));
            }
        });
        let moos = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("the daemon reports its MOOS address");
        Daemon { child, moos, lines }
    }

    /// The stderr lines read so far that contain `needle`, with when they were read.
    pub fn lines_with(&self, needle: &str) -> Vec<(Instant, String)> {
        self.lines
            .lock()
            .unwrap()
            .iter()
            .filter(|(_, l)| l.contains(needle))
            .cloned()
            .collect()
    }

    /// Waits up to `d` for a stderr line that contains `needle`; the first such line.
    pub fn wait_line(&self, needle: &str, d: Duration) -> Option<String> {
        let end = Instant::now() + d;
        loop {
            if let Some((_, l)) = self.lines_with(needle).into_iter().next() {
                return Some(l);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}
