#!/usr/bin/env python3
"""Independent DroneCAN peer: pydronecan (PyPI `dronecan`, pinned in
requirements.txt) decoding and encoding transfers, for backseat's DroneCAN codec
tests and benchmark (spec section 2.1). No bus, no network: frames travel as text
through stdin/stdout, and pydronecan's own transfer and DSDL code does the work.

Frame lines are "<id as 8 hex digits> <data as hex>".

  dronecan_peer.py decode   frames in; one line per completed transfer out:
                            "<type> src=<n> [dst=<n>] tid=<n> <field>=<value> ..."
  dronecan_peer.py encode   transfer lines in (same format as decode's output;
                            a service type ends in .Request or .Response, and
                            prio=<n> may be given); frames out, then "END" after
                            each transfer
  dronecan_peer.py bench N  time N encodes and decodes of each benchmark case
                            and print "<case> <frames> <encode s> <decode s>"

Field names are flattened with dots (status.uptime_sec), arrays of numbers are
comma-separated, arrays of compounds take an index (commands.0.actuator_id).
Floats print with repr(), so they round-trip exactly.
"""

import sys
import time

import dronecan
from dronecan import dsdl, transport


def fmt(v):
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


def flatten(prefix, value, out):
    """Append (name, text) pairs for `value` (a pydronecan value object)."""
    if isinstance(value, transport.CompoundValue):
        for name, field in dronecan.get_fields(value).items():
            flatten(prefix + "." + name if prefix else name, field, out)
    elif isinstance(value, transport.ArrayValue):
        if isinstance(value._type.value_type, dsdl.PrimitiveType):
            out.append((prefix, ",".join(fmt(x) for x in value)))
        else:
            for i, item in enumerate(value):
                flatten("%s.%d" % (prefix, i), item, out)
    elif isinstance(value, transport.PrimitiveValue):
        out.append((prefix, fmt(value.value)))
    else:
        out.append((prefix, fmt(value)))


def describe(t):
    name = dronecan.get_dronecan_data_type(t.payload).full_name
    if t.service_not_message:
        name += ".Request" if t.request_not_response else ".Response"
    parts = [name, "src=%d" % t.source_node_id]
    if t.service_not_message:
        parts.append("dst=%d" % t.dest_node_id)
    parts.append("tid=%d" % t.transfer_id)
    fields = []
    flatten("", t.payload, fields)
    parts.extend("%s=%s" % kv for kv in fields)
    return " ".join(parts)


def parse_frame(line):
    ident, _, data = line.strip().partition(" ")
    return transport.Frame(int(ident, 16), bytes.fromhex(data))


def decode(lines):
    manager = transport.TransferManager()
    for line in lines:
        if not line.strip():
            continue
        frames = manager.receive_frame(parse_frame(line))
        if frames is None:
            continue
        t = transport.Transfer()
        try:
            t.from_frames(frames)
        except Exception as e:  # a transfer it cannot decode is reported, not fatal
            print("ERROR %s" % e)
            continue
        print(describe(t))
    sys.stdout.flush()


def set_field(obj, path, text):
    """Set the dotted field `path` of pydronecan value `obj` from `text`."""
    head, _, rest = path.partition(".")
    if isinstance(obj, transport.ArrayValue):
        idx = int(head)
        while len(obj) <= idx:
            obj.append(obj.new_item())
        target = obj[idx]
        set_field(target, rest, text)
        return
    field = dronecan.get_fields(obj)[head]
    if rest:
        set_field(field, rest, text)
        return
    ftype = field._type
    if isinstance(field, transport.ArrayValue):
        conv = float if ftype.value_type.kind == dsdl.PrimitiveType.KIND_FLOAT else int
        field.clear()
        for item in (x for x in text.split(",") if x):
            field.append(conv(item))
    elif ftype.kind == dsdl.PrimitiveType.KIND_FLOAT:
        setattr(obj, head, float(text))
    else:
        setattr(obj, head, int(text))


def transfer_from_line(line):
    words = line.split()
    name, args = words[0], dict(w.split("=", 1) for w in words[1:])
    kind = None
    for suffix in (".Request", ".Response"):
        if name.endswith(suffix):
            name, kind = name[: -len(suffix)], suffix[1:].lower()
    dtype = dronecan.TYPENAMES[name]
    payload = dtype(_mode=kind) if kind else dtype()
    meta = {"src", "dst", "tid", "prio"}
    for key, text in args.items():
        if key not in meta:
            set_field(payload, key, text)
    return transport.Transfer(
        transfer_id=int(args.get("tid", 0)),
        source_node_id=int(args["src"]),
        dest_node_id=int(args["dst"]) if "dst" in args else None,
        payload=payload,
        transfer_priority=int(args.get("prio", 20)),
        service_not_message=kind is not None,
        request_not_response=kind == "request",
    )


def encode(lines):
    for line in lines:
        if not line.strip():
            continue
        for f in transfer_from_line(line).to_frames():
            print("%08X %s" % (f.message_id, bytes(f.bytes).hex()))
        print("END")
    sys.stdout.flush()


def bench_cases():
    esc = dronecan.uavcan.equipment.esc
    status = esc.Status(
        error_count=1, voltage=16.0, current=2.5, temperature=300.0,
        rpm=1200, power_rating_pct=50, esc_index=3,
    )
    return [
        ("raw_command_4", esc.RawCommand(cmd=[0, 4096, -2000, 8191])),
        ("raw_command_8", esc.RawCommand(cmd=[100, -200, 300, -400, 500, -600, 700, -800])),
        ("esc_status", status),
    ]


def bench(n):
    for name, msg in bench_cases():
        frames_per = len(transport.Transfer(source_node_id=10, payload=msg, transfer_priority=20).to_frames())
        start = time.perf_counter()
        encoded = []
        for i in range(n):
            t = transport.Transfer(transfer_id=i & 31, source_node_id=10, payload=msg, transfer_priority=20)
            encoded.append(t.to_frames())
        enc_s = time.perf_counter() - start
        manager = transport.TransferManager()
        start = time.perf_counter()
        for frames in encoded:
            for f in frames:
                done = manager.receive_frame(f)
                if done is not None:
                    t = transport.Transfer()
                    t.from_frames(done)
        dec_s = time.perf_counter() - start
        print("%s %d %.6f %.6f" % (name, n * frames_per, enc_s, dec_s))
    sys.stdout.flush()


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else ""
    if mode == "decode":
        decode(sys.stdin)
    elif mode == "encode":
        encode(sys.stdin)
    elif mode == "bench":
        bench(int(sys.argv[2]) if len(sys.argv) > 2 else 2000)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
