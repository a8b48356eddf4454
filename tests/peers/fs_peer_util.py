"""Helpers shared by the fake front seats in this directory (fake_heron.py,
fake_bluefin.py), written from ../shared/spec/platforms.md sections 1a and 1b only:
NMEA framing and checksum, the degree and time formats, the received-line parser and a
kinematic boat.
"""

import asyncio
import math
import sys
import time

EARTH_R = 6378137.0  # WGS-84 equatorial radius, m (flat-earth steps around the origin)


def checksum(body: str) -> str:
    c = 0
    for b in body.encode("ascii"):
        c ^= b
    return "%02X" % c


def sentence(body: str) -> str:
    return "$%s*%s\r\n" % (body, checksum(body))


def heron_float(v: float) -> str:
    """heron_nmea's float format: at most 6 decimals, trailing zeros cut."""
    s = "%.6f" % v
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    if s in ("-0", ""):
        s = "0"
    return s


def heron_ddmm(deg: float):
    """Degrees and minutes as heron_nmea writes them: no zero padding of the degrees."""
    a = abs(deg)
    d = int(a)
    m = (a - d) * 60.0
    return heron_float(d * 100 + m)


def gps_ddmm(deg: float, width: int) -> str:
    """Degrees and minutes zero padded to `width` degree digits, 5 decimals of minutes."""
    a = abs(deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 5) >= 60.0:
        d += 1
        m = 0.0
    return "%0*d%08.5f" % (width, d, m)


def hhmmss(t: float) -> str:
    t = t % 86400.0
    h = int(t // 3600)
    mi = int((t % 3600) // 60)
    s = t - h * 3600 - mi * 60
    return "%02d%02d%06.3f" % (h, mi, s)


def ddmmyy(t: float) -> str:
    st = time.gmtime(t)
    return "%02d%02d%02d" % (st.tm_mday, st.tm_mon, st.tm_year % 100)


def parse_line(line: str):
    """(key, fields, checksum_ok) of a received sentence; checksum_ok is None without one."""
    line = line.strip()
    if not line.startswith("$"):
        return None
    body = line[1:]
    ok = None
    if "*" in body:
        body, cs = body.split("*", 1)
        ok = cs.strip().upper() == checksum(body)
    parts = body.split(",")
    return parts[0], parts[1:], ok


class Vehicle:
    """A kinematic twin-hull boat."""

    def __init__(self, lat0, lon0, heading):
        self.lat0 = lat0
        self.lon0 = lon0
        self.x = 0.0  # east of the start, m
        self.y = 0.0  # north of the start, m
        self.heading = heading  # deg true
        self.speed = 0.0  # m/s
        self.yaw_rate = 0.0  # deg/s
        self.left = 0.0
        self.right = 0.0
        self.thrust_at = None
        self.course = None  # (heading, speed) for the Heron's own controllers
        self.course_at = None

    def lat_lon(self):
        lat = self.lat0 + math.degrees(self.y / EARTH_R)
        lon = self.lon0 + math.degrees(self.x / (EARTH_R * math.cos(math.radians(self.lat0))))
        return lat, lon

    def step(self, now, dt, command_timeout, max_accel=0.5, yaw_gain=0.4, max_yaw=40.0):
        if self.course is not None and now - self.course_at <= command_timeout:
            hdg, spd = self.course
            err = (hdg - self.heading + 540.0) % 360.0 - 180.0
            target_rate = max(-max_yaw, min(max_yaw, 0.8 * err))
            target_speed = max(0.0, min(5.0, spd))
        elif self.thrust_at is not None and now - self.thrust_at <= command_timeout:
            mean = (self.left + self.right) / 2.0
            target_speed = max(0.0, mean) / 20.0  # thrust map 0:0, 20:1 ... 100:5
            target_rate = max(-max_yaw, min(max_yaw, yaw_gain * (self.left - self.right)))
        else:
            target_speed = 0.0
            target_rate = 0.0
        dv = target_speed - self.speed
        lim = max_accel * dt
        self.speed += max(-lim, min(lim, dv))
        self.yaw_rate = target_rate
        self.heading = (self.heading + self.yaw_rate * dt) % 360.0
        h = math.radians(self.heading)
        self.x += self.speed * math.sin(h) * dt
        self.y += self.speed * math.cos(h) * dt




class Peer:
    """A TCP front seat on 127.0.0.1: the clock (vehicle time at `warp`), the
    log, the clients, line splitting on CR or LF, and the run until stdin closes.
    Subclasses give `on_line(line, writer)` and `tasks()`."""

    def __init__(self, args):
        self.args = args
        self.t0_wall = time.monotonic()
        self.epoch0 = args.epoch
        self.clients = set()
        self.log = open(args.log, "w") if args.log else None
        self.bad_checksums = 0

    def now(self):
        """Vehicle seconds since the start."""
        return (time.monotonic() - self.t0_wall) * self.args.warp

    def utc(self):
        return self.epoch0 + self.now()

    def record(self, obj):
        """One log line: `t=<vehicle s>` then `key=value` pairs (floats as repr, lists
        joined by commas, spaces as underscores)."""
        if self.log:
            parts = ["t=%r" % round(self.now(), 4)]
            for k, v in obj.items():
                if isinstance(v, (list, tuple)):
                    v = ",".join(str(x) for x in v)
                elif isinstance(v, float):
                    v = repr(v)
                parts.append("%s=%s" % (k, str(v).replace(" ", "_")))
            self.log.write(" ".join(parts) + "\n")

    def send_to(self, writer, text):
        try:
            writer.write(text.encode("ascii"))
        except (ConnectionError, RuntimeError):
            self.clients.discard(writer)

    def send_all(self, text):
        for w in list(self.clients):
            self.send_to(w, text)

    async def sleep_until(self, vehicle_t):
        delay = (vehicle_t - self.now()) / self.args.warp
        if delay > 0:
            await asyncio.sleep(delay)

    def on_connect(self, writer):
        pass

    def summary(self):
        """Extra fields of the log's last line."""
        return {}

    def on_disconnect(self, writer):
        pass

    async def serve_client(self, reader, writer):
        self.clients.add(writer)
        self.record({"event": "connected"})
        self.on_connect(writer)
        buf = b""
        try:
            while True:
                data = await reader.read(4096)
                if not data:
                    break
                buf += data
                while True:
                    cut = [i for i in (buf.find(b"\r"), buf.find(b"\n")) if i >= 0]
                    if not cut:
                        break
                    i = min(cut)
                    line, buf = buf[:i], buf[i + 1:]
                    if line.strip():
                        self.on_line(line.decode("ascii", "replace"), writer)
                if len(buf) > 2000:
                    buf = b""  # an overlong line is dropped, as the Heron's receiver does
        except ConnectionError:
            pass
        finally:
            self.clients.discard(writer)
            self.on_disconnect(writer)
            self.record({"event": "disconnected"})
            try:
                writer.close()
            except Exception:
                pass

    async def main(self):
        server = await asyncio.start_server(self.serve_client, "127.0.0.1", self.args.port)
        port = server.sockets[0].getsockname()[1]
        print("LISTENING %d" % port, flush=True)
        loop = asyncio.get_running_loop()
        stdin_closed = loop.run_in_executor(None, sys.stdin.read)
        tasks = [asyncio.ensure_future(t) for t in self.tasks()]
        await stdin_closed
        for t in tasks:
            t.cancel()
        server.close()
        end = {"event": "end", "bad_checksums": self.bad_checksums}
        end.update(self.summary())
        self.record(end)
        if self.log:
            self.log.close()

    async def physics(self, vehicle, command_timeout):
        last = self.now()
        while True:
            await asyncio.sleep(0.02)
            now = self.now()
            vehicle.step(now, now - last, command_timeout)
            last = now


def common_args(ap):
    ap.add_argument("--port", type=int, default=29500)
    ap.add_argument("--warp", type=float, default=1.0)
    ap.add_argument("--lat", type=float, required=True, help="start latitude, deg")
    ap.add_argument("--lon", type=float, required=True, help="start longitude, deg")
    ap.add_argument("--heading", type=float, default=180.0)
    ap.add_argument("--epoch", type=float, default=1.7e9, help="UTC of vehicle time 0, Unix s")
    ap.add_argument("--nav-hz", type=float, default=5.0)
    ap.add_argument("--battery-v", type=float, default=28.8)
    ap.add_argument("--log", help="log of what was sent and received, one `key=value` line each")
