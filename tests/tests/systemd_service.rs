//! The Debian package and `systemd/backseat.service` under a real systemd (issue 10
//! acceptance; spec `platforms.md` §6): boots a throwaway VM whose PID 1 is systemd
//! (`../shared/tools/vcan-vm --systemd`) and runs `tests/systemd/service-test.sh` there,
//! which installs the `.deb`, starts the service (READY=1), deploys the mission over MOOS,
//! stalls the helm and sees systemd's watchdog restart the daemon, reinstalls it under the
//! running daemon, stops it (STOPPING=1, exit 0) and purges the package.
//!
//! This test builds nothing if it can help it. The `.deb` is, in order:
//! * `$BACKSEAT_DEB` (`.ci/run` builds the package with `cargo deb -p backseat` first and
//!   sets it; the file must then exist);
//! * the newest `backseat_*.deb` in the build directory's `debian/` (where `cargo deb`
//!   writes it), with a warning if a source file it is built from is newer;
//! * else built here with `cargo deb -p backseat` when cargo-deb is installed (in a
//!   separate build directory, so as not to wait on the lock of the running cargo).
//!
//! It skips, with a message on stderr that shows even when the test passes, only when
//! vcan-vm exits 77 (no VM possible here) or is absent, or when no `.deb` can be had
//! because cargo-deb is not installed (CI installs it).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Instant, SystemTime};

/// Printed on stderr directly (not through the test harness's capture), so that a skip
/// shows in the output of `cargo test` although the test passes.
fn loud(msg: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "\n*** systemd_service: {msg}\n");
}

/// The build directory of this test binary (`<target>/debug/deps/systemd_service-…`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    exe.ancestors()
        .nth(3)
        .expect("test binary in <target>/<profile>/deps")
        .to_path_buf()
}

fn modified(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// The newest modification time of the files below `dir`.
fn newest_mtime(dir: &Path) -> Option<SystemTime> {
    let mut newest = None;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                newest = newest.max(modified(&p));
            }
        }
    }
    newest
}

/// The newest `backseat_*.deb` in `dir`.
fn newest_deb(dir: &Path) -> Option<PathBuf> {
    let entries = std::fs::read_dir(dir).ok()?;
    entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("backseat_") && n.ends_with(".deb"))
        })
        .max_by_key(|p| modified(p))
}

fn cargo_deb_installed() -> bool {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    Command::new(cargo)
        .args(["deb", "--version"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The package to test, or `None` (after a loud message) when none can be had.
fn find_or_build_deb(workspace: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BACKSEAT_DEB") {
        let p = PathBuf::from(p);
        assert!(p.is_file(), "BACKSEAT_DEB={} does not exist", p.display());
        return Some(p);
    }
    let out_dir = target_dir().join("debian");
    if let Some(deb) = newest_deb(&out_dir) {
        let sources = ["daemon", "drivers", "protocols", "helm", "systemd"]
            .iter()
            .filter_map(|d| newest_mtime(&workspace.join(d)))
            .max();
        if let (Some(d), Some(s)) = (modified(&deb), sources) {
            if d < s {
                loud(&format!(
                    "warning: {} is older than the sources it is built from; it may not hold \
                     the current daemon (rebuild it with `cargo deb -p backseat`)",
                    deb.display()
                ));
            }
        }
        return Some(deb);
    }
    if !cargo_deb_installed() {
        loud(&format!(
            "SKIPPED: no backseat_*.deb in {} and cargo-deb is not installed \
             (`cargo install cargo-deb --locked`, then `cargo deb -p backseat`); \
             the package was NOT tested under systemd",
            out_dir.display()
        ));
        return None;
    }
    let build_dir = target_dir().join("systemd-deb-build");
    loud(&format!(
        "building the package with `cargo deb -p backseat` in {} (a release build)",
        build_dir.display()
    ));
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .args(["deb", "-p", "backseat", "--output"])
        .arg(&out_dir)
        .env("CARGO_TARGET_DIR", &build_dir)
        .current_dir(workspace)
        .status()
        .expect("run cargo deb");
    assert!(status.success(), "cargo deb -p backseat failed: {status}");
    Some(newest_deb(&out_dir).expect("cargo deb wrote a .deb"))
}

#[test]
fn package_under_real_systemd() {
    let workspace = backseat_e2e::manifest_dir()
        .parent()
        .expect("tests/ inside the workspace")
        .to_path_buf();
    let vcan_vm = workspace.join("../shared/tools/vcan-vm");
    if !vcan_vm.is_file() {
        loud(&format!(
            "SKIPPED: {} not found; the package was NOT tested under systemd",
            vcan_vm.display()
        ));
        return;
    }
    let Some(deb) = find_or_build_deb(&workspace) else {
        return;
    };
    let deb = deb.canonicalize().expect("the .deb's absolute path");
    println!("testing {}", deb.display());
    let started = Instant::now();
    let mut cmd = Command::new("bash");
    cmd.arg(&vcan_vm)
        .args(["--systemd", "--", "bash", "tests/systemd/service-test.sh"])
        .arg(&deb)
        .current_dir(&workspace);
    // Generous limits: on a loaded 2-core machine without KVM the guest's boot alone
    // has taken over a minute (vcan-vm's default boot limit is 60 s, then exit 77).
    for (var, secs) in [("VCAN_VM_TIMEOUT", "900"), ("VCAN_VM_BOOT_TIMEOUT", "240")] {
        if std::env::var_os(var).is_none() {
            cmd.env(var, secs);
        }
    }
    let out = cmd.output().expect("run vcan-vm");
    let secs = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    eprintln!("{stderr}");
    match out.status.code() {
        Some(0) => {
            assert!(
                stdout.contains("== [") && stdout.contains("PASS"),
                "the script ended without PASS"
            );
            loud(&format!(
                "the package passed under systemd in {secs:.0} s (VM boot included)"
            ));
        }
        Some(77) => {
            let lines: Vec<&str> = stderr.trim().lines().collect();
            let why = lines[lines.len().saturating_sub(2)..].join(" / ");
            loud(&format!(
                "SKIPPED: vcan-vm cannot start a VM here (exit 77: {why}); the package was \
                 NOT tested under systemd"
            ))
        }
        code => panic!("service-test.sh failed in the VM (exit {code:?}) after {secs:.0} s"),
    }
}
