#!/usr/bin/env python3
"""A fake Bluefin Huxley front seat (Standard Payload Interface), written from the text of
../shared/spec/platforms.md section 1b only (not from backseat's codec or twin).

It plays the vehicle side of the SPI over TCP:

* a TCP server on 127.0.0.1 (the port is printed as ``LISTENING <port>`` on stdout);
  sentences with 6-character keys, CRLF, checksums always written and checked when present;
* the start-up handshake: nothing is acknowledged until ``$BPLOG,ACK,ON``; from then on
  every ``$BP...`` sentence gets one ``$BFACK`` (time, the acknowledged sentence's
  three-letter id as Goby compares it, the command's own time, behavior insert id, status
  2 = processed successfully, future use, description). ``$BPLOG,<id>,ON`` subscribes the
  payload to ``$BF<id>``: only the subscribed NVG, NVR, MIS and RBS are sent (5 Hz nav,
  1 Hz mission status, 0.5 Hz battery);
* payload control: ``--grant-after`` vehicle seconds after the handshake the vehicle's
  mission reaches its payload behavior and it sends ``$BFMSC`` (the grant, Goby's default
  hook); ``$BFMIS,<time>,<mission>,Running`` every second;
* commands: ``$BPRMB`` (time, heading or rudder, depth/altitude/pitch value and kind,
  speed or rpm value and kind, heading-or-rudder flag) steers the kinematic vehicle (its
  own heading and speed loops); a zero-speed ``0,0,2,0,0,1`` stops it; no ``$BPRMB`` for
  ``--command-timeout`` s stops it too. ``$BPRMB`` before the grant is refused with
  status 1 and counted. ``$BPSTS`` heartbeats, ``$BPSMC`` and ``$BPABT`` are recorded.

Vehicle time runs at ``--warp`` times the wall clock; everything sent and received goes
to ``--log`` as `key=value` lines. The peer ends when its stdin closes.
"""

import argparse
import asyncio
import math

from fs_peer_util import (Peer, Vehicle, common_args, gps_ddmm, hhmmss, parse_line,
                          sentence)


def bf_time(utc):
    """hhmmss.sss with exactly three decimals."""
    return hhmmss(utc)


class Bluefin(Peer):
    def __init__(self, args):
        super().__init__(args)
        self.vehicle = Vehicle(args.lat, args.lon, args.heading)
        self.acks_on = False
        self.logs = set()
        self.handshake_at = None
        self.granted = False
        self.rmb_before_grant = 0

    def tasks(self):
        return [self.physics(self.vehicle, self.args.command_timeout), self.nav(),
                self.mission()]

    def on_connect(self, writer):
        # A new payload connection starts from nothing.
        self.acks_on = False
        self.logs = set()
        self.handshake_at = None
        self.granted = False

    def ack(self, writer, key, fields, status, text):
        cmd_time = fields[0] if fields and key not in ("BPLOG",) else ""
        body = "BFACK,%s,%s,%s,,%d,,%s" % (bf_time(self.utc()), key[2:], cmd_time, status, text)
        self.send_to(writer, sentence(body))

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
        if len(key) != 5 or not key.startswith("BP"):
            self.record({"rx": key, "line": line, "bad_key": True})
            return
        rec = {"rx": key, "fields": fields, "checksum": ok}
        status, text = 2, "OK"
        v = self.vehicle
        now = self.now()
        try:
            if key == "BPLOG":
                sid, on = fields[0].upper(), fields[1].upper() == "ON"
                if sid == "ACK":
                    self.acks_on = on
                elif on:
                    self.logs.add(sid)
                else:
                    self.logs.discard(sid)
                if self.handshake_at is None and "NVG" in self.logs:
                    self.handshake_at = now
            elif key == "BPRMB":
                if not self.granted:
                    self.rmb_before_grant += 1
                    status, text = 1, "payload not in control"
                    rec["refused"] = True
                else:
                    first = float(fields[1])
                    speed_value, speed_kind = float(fields[4]), int(fields[5])
                    is_rudder = int(fields[6]) == 1
                    speed = speed_value if speed_kind == 1 else speed_value / 100.0
                    if speed <= 0.0:
                        v.course = (v.heading, 0.0)
                    else:
                        hdg = v.heading if is_rudder else first
                        v.course = (hdg, speed)
                    v.course_at = now
                    rec.update({"heading": first, "speed": speed, "rudder": is_rudder,
                                "depth": float(fields[2]), "depth_kind": int(fields[3])})
            elif key == "BPABT":
                v.course = None
                self.granted = False
        except (IndexError, ValueError):
            rec["malformed"] = True
            status, text = 0, "malformed"
        self.record(rec)
        if self.acks_on:
            self.ack(writer, key, fields, status, text)

    async def mission(self):
        k = 0
        while True:
            k += 1
            await self.sleep_until(k * 1.0)
            now = self.now()
            utc = self.utc()
            if (not self.granted and self.handshake_at is not None
                    and now - self.handshake_at >= self.args.grant_after):
                self.granted = True
                if "MSC" in self.logs:
                    self.send_all(sentence("BFMSC,%s,payload behavior started" % bf_time(utc)))
                self.record({"sent": "BFMSC"})
            if "MIS" in self.logs:
                self.send_all(sentence("BFMIS,%s,survey.mis,Running" % bf_time(utc)))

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
            ve, vn = round(v.speed * math.sin(h), 3), round(v.speed * math.cos(h), 3)
            sent = {"sent": "nav", "lat": lat, "lon": lon, "heading": hdg,
                    "speed": math.hypot(ve, vn)}
            if "NVG" in self.logs:
                # Zero padded DDMM (Goby's parser splits at a fixed width).
                self.send_all(sentence("BFNVG,%s,%s,%s,%s,%s,1,0.0,0.0,%.2f,0.0,0.0,%s" % (
                    bf_time(utc), gps_ddmm(lat, 2), ns, gps_ddmm(lon, 3), ew, hdg,
                    bf_time(utc))))
            if "NVR" in self.logs:
                self.send_all(sentence("BFNVR,%s,%.3f,%.3f,0.000,0.0,0.0,%.2f" % (
                    bf_time(utc), ve, vn, v.yaw_rate)))
            self.record(sent)
            if k % battery_every == 1 and "RBS" in self.logs:
                volts = round(self.args.battery_v - 0.0005 * t, 2)
                self.send_all(sentence("BFRBS,%s,1,%.2f,%.3f,%.3f,21.0" % (
                    bf_time(utc), volts, volts / 8 - 0.02, volts / 8 + 0.02)))
                self.record({"sent": "BFRBS", "volts": volts})

    def summary(self):
        return {"rmb_before_grant": self.rmb_before_grant}


def main():
    ap = argparse.ArgumentParser(description="a fake Bluefin Huxley front seat")
    common_args(ap)
    ap.add_argument("--grant-after", type=float, default=3.0)
    ap.add_argument("--command-timeout", type=float, default=5.0)
    args = ap.parse_args()
    asyncio.run(Bluefin(args).main())


if __name__ == "__main__":
    main()
