#!/usr/bin/env python3
"""A fake Clearpath Heron (M300) front seat, written from the tables of
../shared/spec/platforms.md section 1a only (not from backseat's codec or twin).

It plays the vehicle side of the Heron's NMEA-over-TCP link:

* a TCP server on 127.0.0.1 (port given, 0 = any free one; the port is printed as
  ``LISTENING <port>`` on stdout), every client gets the whole outbound stream;
* out, at ``--nav-hz`` (5 Hz) of vehicle time: ``$CPNVG`` (position with the heron_nmea
  degree formatter, which does not zero-pad, heading true, roll, pitch), ``$CPNVR``
  (east/north/down velocity, rates), the GPS receiver's ``$GPRMC`` and ``$GPGGA`` (zero
  padded, as a u-blox writes them); at 0.5 Hz ``$CPRBS`` in iM300's six-field layout
  (time, battery id, stack V, min cell V, max cell V, temperature);
* in: ``$PYDIR,<left %>,<right %>`` drives the two thrusters (and turns the Heron's own
  controllers off), ``$PYDEV,<heading>,<speed>`` hands a course to its own controllers;
  a checksum is optional on receive, but is checked when present and a bad one counted;
* a kinematic vehicle: speed follows the mean thrust through a 0:0 ... 100:5 m/s thrust
  map with an acceleration limit, yaw rate follows the thrust difference; a thrust command
  older than ``--command-timeout`` s stops the thrusters.

Vehicle time runs at ``--warp`` times the wall clock. Every sentence sent (with the values
it carries) and every sentence received is written to ``--log`` as one line of `key=value` pairs,
so a test can check what the back seat made of it. The peer ends when its stdin closes.
"""

import argparse
import asyncio
import math

from fs_peer_util import (Peer, Vehicle, common_args, ddmmyy, gps_ddmm, heron_ddmm,
                          heron_float, hhmmss, parse_line, sentence)


class Heron(Peer):
    def __init__(self, args):
        super().__init__(args)
        self.vehicle = Vehicle(args.lat, args.lon, args.heading)

    def tasks(self):
        return [self.physics(self.vehicle, self.args.command_timeout), self.nav()]

    def on_line(self, line, writer):
        p = parse_line(line)
        if p is None:
            self.record({"rx": "garbage", "line": line})
            return
        key, fields, ok = p
        if ok is False:
            self.bad_checksums += 1
            self.record({"rx": key, "line": line, "bad_checksum": True})
            return
        now = self.now()
        v = self.vehicle
        try:
            if key == "PYDIR":
                left, right = float(fields[0]), float(fields[1])
                v.left = max(-100.0, min(100.0, left))
                v.right = max(-100.0, min(100.0, right))
                v.thrust_at = now
                v.course = None  # each PYDIR turns the internal controllers off
                self.record({"rx": key, "left": left, "right": right, "checksum": ok})
            elif key == "PYDEV":
                hdg, spd = float(fields[0]), float(fields[1])
                v.course = (hdg, spd)
                v.course_at = now
                self.record({"rx": key, "heading": hdg, "speed": spd, "checksum": ok})
            else:
                self.record({"rx": key, "line": line, "checksum": ok})
        except (IndexError, ValueError):
            self.record({"rx": key, "line": line, "malformed": True})

    async def nav(self):
        period = 1.0 / self.args.nav_hz
        battery_every = max(1, int(round(self.args.nav_hz / 0.5)))
        k = 0
        while True:
            k += 1
            await self.sleep_until(k * period)
            if not self.clients:
                continue
            v = self.vehicle
            t = self.now()
            utc = self.epoch0 + t
            lat, lon = v.lat_lon()
            ns = "N" if lat >= 0 else "S"
            ew = "E" if lon >= 0 else "W"
            hdg = round(v.heading, 2)
            h = math.radians(v.heading)
            ve, vn = round(v.speed * math.sin(h), 4), round(v.speed * math.cos(h), 4)
            nvg = "CPNVG,%s,%s,%s,%s,%s,1,0,0,%s,0,0,%s" % (
                hhmmss(utc), heron_ddmm(lat), ns, heron_ddmm(lon), ew,
                heron_float(hdg), hhmmss(utc))
            # The sea frame: the yaw rate is negated.
            nvr = "CPNVR,%s,%s,%s,0,0,0,%s" % (
                hhmmss(utc), heron_float(ve), heron_float(vn),
                heron_float(round(-v.yaw_rate, 4)))
            sog_kn = round(v.speed * 3600.0 / 1852.0, 3)
            cog = round(v.heading, 1)
            rmc = "GPRMC,%s,A,%s,%s,%s,%s,%.3f,%.1f,%s,,,A" % (
                hhmmss(utc)[:9], gps_ddmm(lat, 2), ns, gps_ddmm(lon, 3), ew, sog_kn, cog,
                ddmmyy(utc))
            gga = "GPGGA,%s,%s,%s,%s,%s,1,11,0.8,1.5,M,-33.0,M,," % (
                hhmmss(utc)[:9], gps_ddmm(lat, 2), ns, gps_ddmm(lon, 3), ew)
            for body in (nvg, nvr, rmc, gga):
                self.send_all(sentence(body))
            self.record({"sent": "nav", "lat": lat, "lon": lon, "heading": hdg,
                         "sog_mps": sog_kn * 1852.0 / 3600.0, "speed": v.speed,
                         "ve": ve, "vn": vn})
            if k % battery_every == 1:
                # iM300's six-field layout: time, battery id, stack V, min cell, max cell, degC.
                volts = round(self.args.battery_v - 0.0005 * t, 2)
                rbs = "CPRBS,%s,1,%s,%s,%s,24.5" % (
                    hhmmss(utc), heron_float(volts), heron_float(round(volts / 8 - 0.02, 3)),
                    heron_float(round(volts / 8 + 0.02, 3)))
                self.send_all(sentence(rbs))
                self.record({"sent": "CPRBS", "volts": volts})


def main():
    ap = argparse.ArgumentParser(description="a fake Clearpath Heron front seat")
    common_args(ap)
    ap.add_argument("--command-timeout", type=float, default=1.0)
    args = ap.parse_args()
    asyncio.run(Heron(args).main())


if __name__ == "__main__":
    main()
