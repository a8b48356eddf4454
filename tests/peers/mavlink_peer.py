"""MAVLink peer on pymavlink 2.4.50 (issue 13; platforms spec sections 1d and 4).

Written from the spec's description of ArduPilot Rover, not from backseat's twin: only
pymavlink encodes and decodes here. MAVLink 2 unless `--v1` is given (pymavlink speaks
MAVLink 1 unless MAVLINK20=1 is set before it is imported, which is the gotcha the spec
describes). Loopback only.

Modes:
  rover [options]        a fake Rover boat on udpin:127.0.0.1:0. Prints `PORT n` first,
                         then one line per event (below); ends when stdin closes.
      --warp W           vehicle seconds per wall second (default 1)
      --mode N           start mode (Rover numbers; default 0 MANUAL)
      --armed            start armed
      --refuse-arm       answer MAV_CMD_COMPONENT_ARM_DISARM with MAV_RESULT_DENIED
      --guid-timeout S   GUID_TIMEOUT in vehicle seconds (default 3)
      --origin LAT,LON   the local grid's origin (default 43.825300,-70.330400)
      --start X,Y        start position in that grid, metres east/north (default 0,0)
      --pilot T:MODE     at vehicle time T (s) the pilot switches to MODE
      --silent T:D       from vehicle time T, D seconds of radio silence both ways (nothing
                         sent, everything received dropped), then back as before
      --v1               speak MAVLink 1 only
      --port N           bind udpin:127.0.0.1:N instead of a free port (a restarted rover)
    events: `MODE m ARMED a`, `CMD id result`, `TARGET heading speed t`,
            `TIMEOUT t t_last_target` (the guided timeout fired), `SILENT t`, `RESUMED t`,
            `HB m a` (the first heartbeat telling a new mode or armed state),
            `POS lat_e7 lon_e7 x y speed` (for every GLOBAL_POSITION_INT sent),
            `VERSION v` (the version of the frames received, when it changes), `IGNORED n`.
  monitor PORT SECONDS   a ground station on udpout:127.0.0.1:PORT that asks a vehicle for
                         its streams, sets GUIDED, arms, sends velocity targets, and
                         decodes everything for SECONDS; prints one JSON summary line.
  bench FILE             parse FILE (MAVLink 2 frames) with pymavlink, best of 3;
                         prints `count wall_seconds`.

The rover's local grid is UTM (WGS-84, zone of the origin), as MOOS's CMOOSGeodesy uses
it: position integrates in grid metres and GLOBAL_POSITION_INT carries the inverse-UTM
latitude/longitude (USGS Bulletin 1532 / Snyder's series, implemented below).
"""
import json
import math
import os
import select
import sys
import time

if "--v1" in sys.argv:
    os.environ.pop("MAVLINK20", None)
else:
    os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402  (after MAVLINK20 is decided)

A = 6378137.0
E2 = 0.00669438
K0 = 0.9996
EP2 = E2 / (1.0 - E2)

GUIDED = 15
STREAMS = (33, 30, 74, 24, 1, 147, 193)


def zone_of(lon):
    return int((lon + 180.0) / 6.0) + 1


def central_meridian(zone):
    return (zone - 1) * 6 - 180 + 3


def meridian_arc(phi):
    e4, e6 = E2 * E2, E2 * E2 * E2
    return A * ((1 - E2 / 4 - 3 * e4 / 64 - 5 * e6 / 256) * phi
                - (3 * E2 / 8 + 3 * e4 / 32 + 45 * e6 / 1024) * math.sin(2 * phi)
                + (15 * e4 / 256 + 45 * e6 / 1024) * math.sin(4 * phi)
                - (35 * e6 / 3072) * math.sin(6 * phi))


def utm_forward(lat, lon, zone):
    phi = math.radians(lat)
    lam = math.radians(lon - central_meridian(zone))
    n = A / math.sqrt(1 - E2 * math.sin(phi) ** 2)
    t = math.tan(phi) ** 2
    c = EP2 * math.cos(phi) ** 2
    a = math.cos(phi) * lam
    m = meridian_arc(phi)
    east = K0 * n * (a + (1 - t + c) * a ** 3 / 6
                     + (5 - 18 * t + t * t + 72 * c - 58 * EP2) * a ** 5 / 120) + 500000.0
    north = K0 * (m + n * math.tan(phi) * (a * a / 2 + (5 - t + 9 * c + 4 * c * c) * a ** 4 / 24
                                           + (61 - 58 * t + t * t + 600 * c - 330 * EP2) * a ** 6 / 720))
    if lat < 0:
        north += 10000000.0
    return east, north


def utm_inverse(east, north, zone, southern):
    if southern:
        north -= 10000000.0
    e4, e6 = E2 * E2, E2 * E2 * E2
    mu = (north / K0) / (A * (1 - E2 / 4 - 3 * e4 / 64 - 5 * e6 / 256))
    e1 = (1 - math.sqrt(1 - E2)) / (1 + math.sqrt(1 - E2))
    phi1 = (mu + (3 * e1 / 2 - 27 * e1 ** 3 / 32) * math.sin(2 * mu)
            + (21 * e1 ** 2 / 16 - 55 * e1 ** 4 / 32) * math.sin(4 * mu)
            + (151 * e1 ** 3 / 96) * math.sin(6 * mu)
            + (1097 * e1 ** 4 / 512) * math.sin(8 * mu))
    c1 = EP2 * math.cos(phi1) ** 2
    t1 = math.tan(phi1) ** 2
    n1 = A / math.sqrt(1 - E2 * math.sin(phi1) ** 2)
    r1 = A * (1 - E2) / (1 - E2 * math.sin(phi1) ** 2) ** 1.5
    d = (east - 500000.0) / (n1 * K0)
    phi = phi1 - (n1 * math.tan(phi1) / r1) * (
        d * d / 2 - (5 + 3 * t1 + 10 * c1 - 4 * c1 * c1 - 9 * EP2) * d ** 4 / 24
        + (61 + 90 * t1 + 298 * c1 + 45 * t1 * t1 - 252 * EP2 - 3 * c1 * c1) * d ** 6 / 720)
    lam = (d - (1 + 2 * t1 + c1) * d ** 3 / 6
           + (5 - 2 * c1 + 28 * t1 - 3 * c1 * c1 + 8 * EP2 + 24 * t1 * t1) * d ** 5 / 120) / math.cos(phi1)
    return math.degrees(phi), central_meridian(zone) + math.degrees(lam)


def say(*parts):
    print(*parts, flush=True)


class Rover:
    def __init__(self, args):
        self.warp = float(args.get("--warp", "1"))
        self.mode = int(args.get("--mode", "0"))
        self.armed = "--armed" in args
        self.refuse_arm = "--refuse-arm" in args
        self.guid_timeout = float(args.get("--guid-timeout", "3"))
        lat0, lon0 = (float(v) for v in args.get("--origin", "43.825300,-70.330400").split(","))
        self.zone = zone_of(lon0)
        self.southern = lat0 < 0
        self.e0, self.n0 = utm_forward(lat0, lon0, self.zone)
        self.x, self.y = (float(v) for v in args.get("--start", "0,0").split(","))
        self.pilot = []
        if "--pilot" in args:
            t, m = args["--pilot"].split(":")
            self.pilot.append((float(t), int(m)))
        self.silent = None
        if "--silent" in args:
            t, d = args["--silent"].split(":")
            self.silent = (float(t), float(t) + float(d))
        self.was_silent = False
        self.hb_told = None
        self.heading = 0.0
        self.speed = 0.0
        self.yaw_rate = 0.0
        self.want = None  # (heading, speed) while following a target
        self.last_target = None
        self.intervals = {}
        self.next_due = {}
        self.next_hb = 0.0
        self.start = time.monotonic()
        self.t = 0.0
        self.version_seen = None
        self.ignored = 0
        self.conn = mavutil.mavlink_connection(
            "udpin:127.0.0.1:%d" % int(args.get("--port", "0")), source_system=1, source_component=1, dialect="ardupilotmega")
        if "--v1" in args:
            # A MAVLink 1 vehicle: pymavlink would switch to MAVLink 2 on the first v2
            # frame it hears (mavutil's auto_mavlink_version); an old one does not.
            self.conn.auto_mavlink_version = lambda buf: None
        say("PORT", self.conn.port.getsockname()[1])
        self.report_mode()

    def now(self):
        return (time.monotonic() - self.start) * self.warp

    def report_mode(self):
        say("MODE", self.mode, "ARMED", int(self.armed))

    def set_mode(self, m):
        if m != self.mode:
            self.mode = m
            self.want = None
            self.last_target = None
            self.report_mode()

    def step(self, now):
        dt = now - self.t
        self.t = now
        if dt <= 0:
            return
        want_h, want_s = self.want if self.want else (self.heading, 0.0)
        err = (want_h - self.heading + 540.0) % 360.0 - 180.0
        turn = max(-30.0 * dt, min(30.0 * dt, err))
        self.heading = (self.heading + turn) % 360.0
        self.yaw_rate = turn / dt
        self.speed += (want_s - self.speed) * min(1.0, dt / 1.0)
        h = math.radians(self.heading)
        self.x += self.speed * math.sin(h) * dt
        self.y += self.speed * math.cos(h) * dt

    def latlon(self):
        return utm_inverse(self.e0 + self.x, self.n0 + self.y, self.zone, self.southern)

    def on_message(self, m):
        mv = 2 if bytes(m.get_msgbuf()[:1]) == b"\xfd" else 1
        if mv != self.version_seen:
            self.version_seen = mv
            say("VERSION", mv)
        t = m.get_type()
        if t == "COMMAND_LONG" and m.target_system in (0, 1):
            result = self.command(m)
            say("CMD", m.command, result)
            self.conn.mav.command_ack_send(m.command, result)
        elif t == "SET_POSITION_TARGET_LOCAL_NED" and m.target_system in (0, 1):
            velocity_only = m.type_mask == 0x0DE7 and m.coordinate_frame == 1
            if self.mode == GUIDED and self.armed and velocity_only:
                heading = math.degrees(math.atan2(m.vy, m.vx)) % 360.0
                speed = math.hypot(m.vx, m.vy)
                self.want = (heading, speed)
                self.last_target = self.now()
                say("TARGET", "%.3f" % heading, "%.3f" % speed, "%.3f" % self.last_target)
            else:
                self.ignored += 1
                say("IGNORED", self.ignored)

    def command(self, m):
        acc = mavutil.mavlink.MAV_RESULT_ACCEPTED
        denied = mavutil.mavlink.MAV_RESULT_DENIED
        if m.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
            mode = int(m.param2)
            if int(m.param1) & 1 == 0 or mode not in (0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 15):
                return denied
            self.set_mode(mode)
            return acc
        if m.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1:
                if self.refuse_arm:
                    return denied
                self.armed = True
            else:
                self.armed = False
                self.want = None
            self.report_mode()
            return acc
        if m.command == mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            msgid, us = int(m.param1), m.param2
            if msgid not in STREAMS:
                return denied
            if us <= 0:
                self.intervals.pop(msgid, None)
            else:
                self.intervals[msgid] = us / 1e6
            self.next_due.pop(msgid, None)
            return acc
        return mavutil.mavlink.MAV_RESULT_UNSUPPORTED

    def send_stream(self, msgid, now):
        mav = self.conn.mav
        boot = int(now * 1000) & 0xFFFFFFFF
        h = math.radians(self.heading)
        vn, ve = self.speed * math.cos(h), self.speed * math.sin(h)
        if msgid == 33:
            lat, lon = self.latlon()
            lat_e7, lon_e7 = int(round(lat * 1e7)), int(round(lon * 1e7))
            mav.global_position_int_send(boot, lat_e7, lon_e7, 0, 0, int(round(vn * 100)),
                                         int(round(ve * 100)), 0, int(round(self.heading * 100)) % 36000)
            say("POS", lat_e7, lon_e7, "%.4f" % self.x, "%.4f" % self.y, "%.3f" % self.speed)
        elif msgid == 30:
            yaw = math.radians((self.heading + 180.0) % 360.0 - 180.0)
            mav.attitude_send(boot, 0.0, 0.0, yaw, 0.0, 0.0, math.radians(self.yaw_rate))
        elif msgid == 74:
            mav.vfr_hud_send(self.speed, self.speed, int(round(self.heading)) % 360,
                             int(min(100, self.speed * 20)), 0.0, 0.0)
        elif msgid == 24:
            lat, lon = self.latlon()
            mav.gps_raw_int_send(boot * 1000, 3, int(round(lat * 1e7)), int(round(lon * 1e7)), 0,
                                 90, 150, int(self.speed * 100), int(round(self.heading * 100)) % 36000, 11)
        elif msgid == 1:
            mav.sys_status_send(0, 0, 0, 150, 15900, -1, -1, 0, 0, 0, 0, 0, 0)
        elif msgid == 147:
            cells = [15900] + [65535] * 9
            mav.battery_status_send(0, 0, 0, 32767, cells, -1, -1, -1, -1)
        elif msgid == 193:
            mav.ekf_status_report_send(0x037F, 0.1, 0.05, 0.1, 0.02, 0.0)

    def quiet(self, now):
        """Whether the radio is out now (reported when it goes and comes back)."""
        q = self.silent is not None and self.silent[0] <= now < self.silent[1]
        if q != self.was_silent:
            self.was_silent = q
            say("SILENT" if q else "RESUMED", "%.3f" % now)
        return q

    def tick(self, now):
        while self.pilot and now >= self.pilot[0][0]:
            _, m = self.pilot.pop(0)
            self.set_mode(m)
        if self.last_target is not None and now - self.last_target >= self.guid_timeout:
            say("TIMEOUT", "%.3f" % now, "%.3f" % self.last_target)
            self.last_target = None
            self.want = None
        if self.quiet(now):
            return
        if now >= self.next_hb:
            self.next_hb = now + 1.0
            base = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if self.armed:
                base |= mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_SURFACE_BOAT,
                                         mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         base, self.mode, mavutil.mavlink.MAV_STATE_ACTIVE)
            if self.hb_told != (self.mode, self.armed):
                self.hb_told = (self.mode, self.armed)
                say("HB", self.mode, int(self.armed))
        for msgid, iv in list(self.intervals.items()):
            due = self.next_due.get(msgid, now)
            if now >= due:
                self.next_due[msgid] = max(due + iv, now) if due + iv > now else now + iv
                self.send_stream(msgid, now)

    def run(self):
        while True:
            now = self.now()
            self.step(now)
            self.tick(now)
            nexts = [self.next_hb] + list(self.next_due.values())
            wait = max(0.0, min(min(nexts) - now, 0.2 * self.warp) / self.warp)
            if self.was_silent:
                wait = 0.05
            r, _, _ = select.select([self.conn.port, sys.stdin], [], [], min(wait, 0.05))
            if sys.stdin in r and not sys.stdin.readline():
                return
            if self.conn.port in r:
                while True:
                    m = self.conn.recv_msg()
                    if m is None:
                        break
                    if m.get_type() != "BAD_DATA" and not self.quiet(self.now()):
                        self.on_message(m)


def monitor(port, seconds):
    conn = mavutil.mavlink_connection("udpout:127.0.0.1:%d" % port, source_system=255,
                                      source_component=190, dialect="ardupilotmega")
    counts = {}
    summary = {"heartbeat": None, "acks": [], "position": None, "bad": 0}
    t0 = time.monotonic()
    next_hb = 0.0
    next_target = 0.0
    step = 0
    while time.monotonic() - t0 < seconds:
        t = time.monotonic() - t0
        if t >= next_hb:
            next_hb = t + 1.0
            conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if step == 1:
                for s in STREAMS:
                    conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                               s, 100000, 0, 0, 0, 0, 0)
            elif step == 2:
                conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, GUIDED, 0, 0, 0, 0, 0)
            elif step == 3:
                conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            step += 1
        if step >= 4 and t >= next_target:
            next_target = t + 0.2
            conn.mav.set_position_target_local_ned_send(0, 1, 1, 1, 0x0DE7, 0, 0, 0, 0.0, 1.0, 0, 0, 0, 0, 0, 0)
        m = conn.recv_match(blocking=True, timeout=0.05)
        if m is None:
            continue
        typ = m.get_type()
        if typ == "BAD_DATA":
            summary["bad"] += 1
            continue
        counts[typ] = counts.get(typ, 0) + 1
        if typ == "HEARTBEAT":
            summary["heartbeat"] = {"type": m.type, "autopilot": m.autopilot, "custom_mode": m.custom_mode,
                                    "base_mode": m.base_mode, "system_status": m.system_status,
                                    "srcSystem": m.get_srcSystem(), "srcComponent": m.get_srcComponent()}
        elif typ == "COMMAND_ACK":
            summary["acks"].append([m.command, m.result])
        elif typ == "GLOBAL_POSITION_INT":
            summary["position"] = {"lat": m.lat, "lon": m.lon, "vx": m.vx, "vy": m.vy, "hdg": m.hdg}
    summary["counts"] = counts
    summary["crc_errors"] = conn.mav.total_receive_errors
    summary["mavlink20"] = conn.mavlink20()
    say(json.dumps(summary))


def bench(path):
    from pymavlink.dialects.v20 import ardupilotmega as dialect
    data = open(path, "rb").read()
    best = None
    count = 0
    for _ in range(3):
        mav = dialect.MAVLink(None)
        mav.robust_parsing = True
        t0 = time.perf_counter()
        msgs = mav.parse_buffer(data) or []
        dt = time.perf_counter() - t0
        count = len([m for m in msgs if m.get_type() != "BAD_DATA"])
        best = dt if best is None else min(best, dt)
    say(count, "%.6f" % best)


def parse_args(argv):
    out = {}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--armed", "--refuse-arm", "--v1"):
            out[a] = True
            i += 1
        else:
            out[a] = argv[i + 1]
            i += 2
    return out


def main():
    mode = sys.argv[1]
    if mode == "rover":
        Rover(parse_args(sys.argv[2:])).run()
    elif mode == "monitor":
        monitor(int(sys.argv[2]), float(sys.argv[3]))
    elif mode == "bench":
        bench(sys.argv[2])
    else:
        raise SystemExit("unknown mode " + mode)


if __name__ == "__main__":
    main()
