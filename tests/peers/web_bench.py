#!/usr/bin/env python3
"""Benchmark of the web map (BENCHMARKS.md, "Web map"): a `backseat sim` of N vehicles of
the bundled mission at warp W (pNodeReporter's AppTick 2 x warp 5 = 10 Hz node reports
per vehicle, in wall time), measured three ways over the same window:

  A. the sim without --web                      (server CPU)
  B. the sim with --web, no browser             (server CPU)
  C. the same with one headless Chromium page   (server CPU; the page's draw time per
     rendered frame, message handling time, frames and node updates per second)

CPU is the process's utime+stime from /proc over the window, in % of one core.

    web_bench.py --backseat target/release/backseat [--vehicles 10] [--warp 5] [--seconds 20]
"""

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import web_browser  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")


def cpu_secs(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def start(backseat, n, warp, web):
    args = [backseat, "sim", "--warp", str(warp), "--no-log", "--quiet", "--duration", "36000"]
    for i in range(n):
        args += ["--vehicle", f"v{i}:START_POS=x={(i % 5) * 40},y={-(i // 5) * 40},heading=90,speed=0"]
    if web:
        args += ["--web", "127.0.0.1:0"]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    url = None
    if web:
        for line in p.stderr:
            if line.startswith("backseat: web map on "):
                url = line.split()[-1]
                break
    return p, url


def window(pid, seconds, during=None):
    c0, t0 = cpu_secs(pid), time.monotonic()
    extra = during() if during else None
    if not during:
        time.sleep(seconds)
    c1, t1 = cpu_secs(pid), time.monotonic()
    return 100.0 * (c1 - c0) / (t1 - t0), extra


def stop(p):
    p.terminate()
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--backseat", required=True)
    ap.add_argument("--vehicles", type=int, default=10)
    ap.add_argument("--warp", type=float, default=5)
    ap.add_argument("--seconds", type=float, default=20)
    ap.add_argument("--warmup", type=float, default=5)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    a = ap.parse_args()
    rows = []

    p, _ = start(a.backseat, a.vehicles, a.warp, False)
    time.sleep(a.warmup)
    cpu_a, _ = window(p.pid, a.seconds)
    stop(p)
    rows.append(("A: sim, no --web", cpu_a, None))

    p, url = start(a.backseat, a.vehicles, a.warp, True)
    time.sleep(a.warmup)
    cpu_b, _ = window(p.pid, a.seconds)
    rows.append(("B: sim --web, no browser", cpu_b, None))
    d = web_browser.browser(a.chromium, a.chromedriver)
    try:
        cpu_c, st = window(p.pid, a.seconds, lambda: web_browser.bench(d, url, a.seconds, a.vehicles))
    finally:
        d.quit()
        stop(p)
    rows.append(("C: sim --web, one Chromium page", cpu_c, st))

    print(f"\nweb map benchmark: {a.vehicles} vehicles, warp {a.warp}, {a.seconds:.0f} s windows")
    print(f"{'run':<34} {'server CPU %':>12}")
    for name, cpu, _ in rows:
        print(f"{name:<34} {cpu:>12.1f}")
    print("\nthe page (C):")
    for k in ("node_updates_per_s", "frames_per_s", "renders_per_s", "draw_ms_p50", "draw_ms_p95",
              "draw_ms_max", "handle_ms_p50", "handle_ms_p95", "nodes", "shapes", "samples"):
        v = st.get(k)
        print(f"  {k:<20} {v:.2f}" if isinstance(v, float) else f"  {k:<20} {v}")
    print(json.dumps({"rows": [(n, c) for n, c, _ in rows], "page": st}))


if __name__ == "__main__":
    main()
