#!/usr/bin/env python3
"""Drive the backseat web map in a real browser (Debian's Chromium, headless, through
chromium-driver and Selenium's WebDriver client), for tests/tests/web_browser.rs (issue 18).

    web_browser.py live  URL --shots DIR   # backseat sim --web: deploy, watch, all-stop
    web_browser.py view  URL --shots DIR   # backseat view: move the slider, play, plot
    web_browser.py bench URL --seconds N   # frame times of a live map (BENCHMARKS.md)
    web_browser.py picture URL --out FILE  # the README's picture (docs/web-map.png) of a
                                           # deployed s1_alpha sim, once it is mid-survey

Every step waits for a condition on the page (window.bsmap.state(), what the page holds
and draws) with a time limit; nothing sleeps for readiness. The page is used as an operator
would: the buttons are clicked, the slider is dragged. Each scenario prints one JSON line
per step and ends with `ok`; any failure prints the page's state and exits 1.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

os.environ.setdefault("SE_OFFLINE", "true")  # never let Selenium look for drivers online

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

# What Chromium needs as root on a machine without network (see the issue).
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--window-size=1400,850",
]


class Failed(Exception):
    pass


def browser(chromium, chromedriver):
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for f in CHROMIUM_FLAGS:
        opts.add_argument(f)
    opts.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="backseat-chromium-"))
    return webdriver.Chrome(service=Service(executable_path=chromedriver), options=opts)


def state(d):
    return d.execute_script("return window.bsmap ? window.bsmap.state() : null")


def wait(d, what, cond, timeout=30.0):
    """Wait until cond(state) is truthy; return its value."""
    last = {}

    def check(_):
        s = state(d)
        if s is None:
            return False
        last["s"] = s
        try:
            return cond(s)
        except (KeyError, IndexError, TypeError):
            return False

    try:
        return WebDriverWait(d, timeout, poll_frequency=0.1).until(check)
    except Exception as e:  # TimeoutException, with the state for the report
        s = last.get("s") or {}
        brief = {k: s.get(k) for k in ("connected", "mode", "time", "frames", "nodes", "acks", "watch")}
        raise Failed(f"timed out waiting for {what}: {json.dumps(brief)[:3000]}") from e


def step(name, **kw):
    print(json.dumps({"step": name, **kw}), flush=True)


def var(s, veh, name):
    for v in s["vars"]:
        if v["veh"] == veh and v["name"] == name:
            return v["val"]
    return None


def node(s, name):
    for n in s["nodes"]:
        if n["name"] == name:
            return n
    return None


def shot(d, shots, name):
    path = os.path.join(shots, name)
    d.save_screenshot(path)
    step("screenshot", path=path)
    return path


SURVEY = [[60, -40], [60, -160], [150, -160], [180, -100], [150, -40]]


def survey_drawn(s):
    for sh in s["shapes"]:
        if sh["kind"] == "seglist" and sh.get("label", "").endswith("waypt_survey"):
            pts = [[round(p[0]), round(p[1])] for p in sh["pts"]]
            if pts == SURVEY:
                return sh
    return None


def click_button(d, label):
    for b in d.find_elements(By.CSS_SELECTOR, "#buttons button"):
        if b.text.strip() == label:
            b.click()
            return
    raise Failed(f"no button {label!r}")


def live(d, url, shots, vehicle):
    d.get(url)
    s = wait(d, "the page's hello and the vehicle", lambda s: s["connected"] and s["mode"] == "live" and node(s, vehicle) and s)
    step("loaded", buttons=s["buttons"], view_only=s["viewOnly"])
    if "DEPLOY" not in s["buttons"]:
        raise Failed(f"no DEPLOY button among {s['buttons']}")
    s = wait(d, "a parked helm", lambda s: var(s, vehicle, "IVPHELM_STATE") == "PARK" and s)
    n0 = node(s, vehicle)
    step("parked", x=n0["x"], y=n0["y"], spd=n0["spd"])
    if abs(n0["spd"]) > 0.05:
        raise Failed(f"a parked vehicle moves: {n0}")

    click_button(d, "DEPLOY")
    s = wait(d, "the DEPLOY button's ack", lambda s: any(a["what"] == "button DEPLOY" for a in s["acks"]) and s)
    ack = [a for a in s["acks"] if a["what"] == "button DEPLOY"][-1]
    if not ack["ok"]:
        raise Failed(f"DEPLOY refused: {ack}")
    step("deploy pressed", ack=ack["msg"])
    wait(d, "the helm in DRIVE", lambda s: var(s, vehicle, "IVPHELM_STATE") == "DRIVE")
    step("helm drives")

    def moved(s):
        n = node(s, vehicle)
        return n and math.hypot(n["x"] - n0["x"], n["y"] - n0["y"]) > 15.0 and n

    n1 = wait(d, "the vehicle marker to move 15 m", moved, timeout=60)
    step("marker moved", x=n1["x"], y=n1["y"], spd=n1["spd"], hdg=n1["hdg"])
    seg = wait(d, "the survey polygon drawn", survey_drawn)
    step("survey polygon drawn", label=seg["label"], pts=seg["pts"])
    s = state(d)
    trail = s["trails"].get(vehicle, 0)
    if trail < 5:
        raise Failed(f"no trail: {trail} points")
    # Follow the vehicle: a click on its entry in the list.
    d.find_element(By.ID, "veh-" + vehicle).click()
    wait(d, "follow mode", lambda s: s["follow"] == vehicle)
    step("following", trail_points=trail)
    shot(d, shots, "live-driving.png")

    d.find_element(By.ID, "allstop").click()
    s = wait(d, "the all-stop's ack", lambda s: any(a["what"] == "ALL STOP" for a in s["acks"]) and s)
    ack = [a for a in s["acks"] if a["what"] == "ALL STOP"][-1]
    if not ack["ok"]:
        raise Failed(f"all-stop refused: {ack}")
    step("all-stop pressed", ack=ack["msg"])
    wait(d, "MOOS_MANUAL_OVERRIDE=true on the bus", lambda s: var(s, vehicle, "MOOS_MANUAL_OVERRIDE") == "true")
    wait(d, "the helm parked", lambda s: var(s, vehicle, "IVPHELM_STATE") == "PARK")
    n2 = wait(d, "the vehicle stopped", lambda s: node(s, vehicle)["spd"] < 0.05 and node(s, vehicle), timeout=90)
    step("stopped", x=n2["x"], y=n2["y"], spd=n2["spd"])

    # The measuring tool: two clicks on the map.
    d.find_element(By.ID, "follow-out")  # exists
    d.find_element(By.ID, "measure").click()
    canvas = d.find_element(By.ID, "map")
    ActionChains(d).move_to_element_with_offset(canvas, -100, 0).click().move_to_element_with_offset(canvas, 100, 0).click().perform()
    m = wait(d, "a measurement", lambda s: s["measure"].startswith("distance") and s["measure"])
    step("measured", text=m)
    d.find_element(By.ID, "measure").click()
    shot(d, shots, "live-stopped.png")


def view(d, url, shots, vehicle):
    d.get(url)
    s = wait(d, "the replay's hello", lambda s: s["connected"] and s["mode"] == "replay" and s)
    if not s["viewOnly"]:
        raise Failed("a replay must be view-only")
    if d.find_element(By.ID, "command-panel").is_displayed():
        raise Failed("a replay shows command buttons")
    slider = d.find_element(By.ID, "slider")
    lo, hi = float(slider.get_attribute("min")), float(slider.get_attribute("max"))
    step("loaded", start=lo, end=hi)
    s = wait(d, "the first frame", lambda s: s["frames"] > 0 and s)
    t0 = s["time"]
    # Drag the slider's thumb to 60 % of the log.
    w = slider.size["width"]
    ActionChains(d).move_to_element_with_offset(slider, -w // 2 + 2, 0).click_and_hold().move_by_offset(int(w * 0.6), 0).release().perform()
    target = lo + 0.5 * (hi - lo)
    s = wait(d, "the play head past the middle", lambda s: s["time"] > target and node(s, vehicle) and s)
    n = node(s, vehicle)
    step("slider moved", time=s["time"] - lo, x=n["x"], y=n["y"])
    if s["time"] <= t0:
        raise Failed("the slider did not move the play head")
    seg = wait(d, "the survey polygon drawn", survey_drawn)
    step("survey polygon drawn", label=seg["label"])
    if s["trails"].get(vehicle, 0) < 10:
        raise Failed(f"no trail after seeking: {s['trails']}")
    # Play at 10x for a moment; the head moves on.
    d.execute_script("document.getElementById('speed').value='10'; document.getElementById('speed').dispatchEvent(new Event('change'))")
    d.find_element(By.ID, "play").click()
    t1 = s["time"]
    s = wait(d, "the play head to advance", lambda s: s["time"] > t1 + 5 and s)
    d.find_element(By.ID, "play").click()
    step("played", time=s["time"] - lo)
    # The plot of a numeric variable.
    d.find_element(By.ID, "plot-var").send_keys("NAV_SPEED")
    d.find_element(By.CSS_SELECTOR, "#plot-form button").click()
    p = wait(d, "a plot of NAV_SPEED", lambda s: s["plot"] and s["plot"]["n"] > 50 and s["plot"])
    step("plotted", var=p["var"], veh=p["veh"], samples=p["n"])
    shot(d, shots, "view.png")


def bench(d, url, seconds, vehicles):
    d.get(url)
    wait(d, f"{vehicles} vehicles", lambda s: s["connected"] and len(s["nodes"]) >= vehicles, timeout=60)
    d.execute_script("window.bsmap.resetStats()")
    f0 = state(d)["frames"]
    t0 = time.monotonic()
    # Measure over the window; the page is drawn as the feed arrives.
    WebDriverWait(d, seconds + 30, poll_frequency=0.5).until(lambda _: time.monotonic() - t0 >= seconds)
    st = d.execute_script("return window.bsmap.stats()")
    s = state(d)
    dt = time.monotonic() - t0
    st["frames_per_s"] = (s["frames"] - f0) / dt
    st["node_updates_per_s"] = st["node_updates"] / dt
    st["renders_per_s"] = st["renders"] / dt
    st["nodes"] = len(s["nodes"])
    st["shapes"] = len(s["shapes"])
    print(json.dumps({"step": "bench", **st}), flush=True)
    return st


def picture(d, url, out, vehicle):
    d.set_window_size(1200, 820)  # a viewport of about 1200 x 680
    d.get(url)
    wait(d, "the vehicle and the survey", lambda s: s["connected"] and node(s, vehicle) and survey_drawn(s))
    # Mid-survey, on the leg to the east point (180, -100): the trail shows two turns.
    n = wait(d, "the vehicle on the survey's third leg",
             lambda s: node(s, vehicle)["x"] > 165 and node(s, vehicle)["y"] > -135 and node(s, vehicle), timeout=180)
    d.save_screenshot(out)
    step("picture", path=out, x=n["x"], y=n["y"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", choices=["live", "view", "bench", "picture"])
    ap.add_argument("url")
    ap.add_argument("--shots", default=tempfile.gettempdir())
    ap.add_argument("--out", default="web-map.png")
    ap.add_argument("--vehicle", default="alpha")
    ap.add_argument("--vehicles", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    a = ap.parse_args()
    os.makedirs(a.shots, exist_ok=True)
    d = browser(a.chromium, a.chromedriver)
    try:
        if a.scenario == "live":
            live(d, a.url, a.shots, a.vehicle)
        elif a.scenario == "view":
            view(d, a.url, a.shots, a.vehicle)
        elif a.scenario == "picture":
            picture(d, a.url, a.out, a.vehicle)
        else:
            bench(d, a.url, a.seconds, a.vehicles)
        print("ok", flush=True)
    except Failed as e:
        try:
            shot(d, a.shots, f"{a.scenario}-failed.png")
        except Exception:
            pass
        print(f"FAILED: {e}", flush=True)
        sys.exit(1)
    finally:
        d.quit()


if __name__ == "__main__":
    main()
