"""GNSS receiver peer: nmeasim 1.1.1.0 playing a GPS on a serial port (issue 11, platforms
spec sections 3 and 7). Independent of our code: nmeasim's own receiver model renders the
sentences (GGA, GLL, GSA with unpadded PRNs, GSV, RMC, VTG, ZDA, HDT) and pyserial writes
them to one end of a socat pty pair; the back seat's nmea driver reads the other end.

Usage: nmeasim_peer.py PTY EPOCHS LAT LON KPH HEADING

Waits for a line on stdin (the test says "go" once its driver is up), then for each of
EPOCHS epochs writes the receiver's sentences, prints the position the receiver was at as
a tab-separated line `EPOCH<TAB>lat<TAB>lon<TAB>speed_mps<TAB>heading`, and moves the
receiver on by one second of its own model (with nmeasim's WGS-84 geodesic). Output is
fixed (no random walk, a fixed date), so runs repeat. Prints `done` at the end.
"""
import datetime
import sys
import time

import serial
from nmeasim.models import GpsReceiver


def main():
    path = sys.argv[1]
    epochs = int(sys.argv[2])
    lat, lon, kph, heading = (float(x) for x in sys.argv[3:7])
    gps = GpsReceiver(
        lat=lat,
        lon=lon,
        kph=kph,
        heading=heading,
        horizontal_dp=6,
        angle_dp=2,
        speed_dp=3,
        date_time=datetime.datetime(2026, 12, 17, 16, 54, 9, tzinfo=datetime.timezone.utc),
        output=("GGA", "GLL", "GSA", "GSV", "RMC", "VTG", "ZDA", "HDT"),
    )
    port = serial.Serial(path, 4800, timeout=1)
    sys.stdin.readline()
    for i in range(epochs):
        for s in gps.get_output():
            port.write((s + "\r\n").encode())
        port.flush()
        print(f"{i}\t{gps.lat!r}\t{gps.lon!r}\t{gps.kph / 3.6!r}\t{gps.heading!r}", flush=True)
        gps.move(1.0)
        gps.date_time += datetime.timedelta(seconds=1)
        # Pace like a 10 Hz receiver (the test waits for each epoch, not for time).
        time.sleep(0.1)
    port.close()
    print("done", flush=True)


if __name__ == "__main__":
    main()
