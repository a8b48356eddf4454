#!/usr/bin/env python3
"""Independent DroneCAN ESC peer: a pydronecan (PyPI `dronecan`, pinned in
requirements.txt) node playing one ESC on a real CAN interface, for backseat's
`dronecan` driver tests (spec sections 2.1 and 2.5).

  dronecan_esc_peer.py IFACE NODE_ID ESC_INDEX SECONDS

IFACE is what dronecan.make_node takes: a SocketCAN interface (`vcan0`, in the
vcan VM) or `slcan:/path/to/tty` (an SLCAN adapter, e.g. backseat's SLCAN
adapter twin on a pty). For SECONDS the node broadcasts esc.Status at 20 Hz
with fixed values (error_count 7, 16.0 V, 2.5 A, 300 K, 1200 rpm, 50 %,
esc_index ESC_INDEX) and its own NodeStatus (pydronecan does that at 1 Hz),
and prints every RawCommand and NodeStatus it decodes from other nodes:

  RawCommand src=<n> cmd=<a,b,...>
  NodeStatus src=<n> uptime=<s> health=<h> mode=<m>

then "END". Lines are flushed as they are printed. It ends early, once it has heard both
a RawCommand and a NodeStatus from another node (SECONDS is the longest it waits: an
emulated VM on a loaded machine may process only a few frames a second).
"""

import sys

import dronecan


def main():
    iface, node_id, esc_index, seconds = sys.argv[1:5]
    node_id, esc_index, seconds = int(node_id), int(esc_index), float(seconds)
    kwargs = {"node_id": node_id}
    if iface.startswith("slcan:"):
        kwargs.update(baudrate=115200, bitrate=1000000)
    node = dronecan.make_node(iface, **kwargs)

    heard = set()

    def on_raw(e):
        cmd = ",".join(str(int(x)) for x in e.message.cmd)
        print("RawCommand src=%d cmd=%s" % (e.transfer.source_node_id, cmd), flush=True)
        heard.add("raw")

    def on_status(e):
        m = e.message
        heard.add("status")
        print(
            "NodeStatus src=%d uptime=%d health=%d mode=%d"
            % (e.transfer.source_node_id, m.uptime_sec, m.health, m.mode),
            flush=True,
        )

    node.add_handler(dronecan.uavcan.equipment.esc.RawCommand, on_raw)
    node.add_handler(dronecan.uavcan.protocol.NodeStatus, on_status)

    def send_status():
        msg = dronecan.uavcan.equipment.esc.Status(
            error_count=7,
            voltage=16.0,
            current=2.5,
            temperature=300.0,
            rpm=1200,
            power_rating_pct=50,
            esc_index=esc_index,
        )
        node.broadcast(msg)

    node.periodic(0.05, send_status)
    print("READY", flush=True)
    import time

    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end and heard != {"raw", "status"}:
            node.spin(timeout=0.2)
        # A little longer, so the other side also hears our esc.Status.
        node.spin(timeout=1.0)
    finally:
        node.close()
    print("END", flush=True)


if __name__ == "__main__":
    main()
