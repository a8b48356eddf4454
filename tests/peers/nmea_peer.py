"""NMEA 0183 peer: pynmea2 1.19 reading our sentences and writing its own (issue 11,
platforms spec section 3). Independent of our codec: only pynmea2 parses and renders here.

Modes (one record per line, tab-separated, `KIND` then `name=value` fields; empty value =
absent; floats in repr(); times as seconds of the day; dates as YYYY-MM-DD):
  parse               read sentences from stdin, print pynmea2's reading of each
                      (or `ERROR<TAB>message`)
  generate COUNT SEED print COUNT sentences rendered by pynmea2 from seeded random values,
                      each as `sentence<TAB>record`
  bench FILE          parse every line of FILE with pynmea2.parse (best of 3);
                      print `count wall_seconds cpu_seconds`
"""
import random
import sys
import time

import pynmea2


class THS(pynmea2.TalkerSentence):
    """True heading and status. pynmea2 1.19 has no THS; this registers one the way
    pynmea2 defines its own sentences (fields only, parsing stays pynmea2's)."""
    fields = (
        ("Heading", "heading", float),
        ("Mode", "mode"),
    )


def num(s):
    """A numeric field as pynmea2 stores it (a string) turned into a canonical number."""
    if s is None or s == "":
        return ""
    return repr(float(s))


def intval(s):
    if s is None or s == "":
        return ""
    return str(int(s))


def tod(t):
    if t is None or t == "":
        return ""
    return repr(t.hour * 3600 + t.minute * 60 + t.second + t.microsecond / 1e6)


def coord(msg, raw, value):
    return "" if raw in (None, "") else repr(value)


def signed(value, direction, neg):
    if value in (None, ""):
        return ""
    v = float(value)
    return repr(-v if direction == neg else v)


def extra(msg, i):
    """Field i (0-based) past pynmea2's declared fields, if the line has it."""
    return msg.data[i] if i < len(msg.data) else ""


def record(msg):
    """(kind, [(name, value)]) of a parsed sentence, in our field names."""
    if isinstance(msg, pynmea2.ProprietarySentence):
        return "P", [("text", "P" + msg.manufacturer + ",".join(msg.data))]
    kind = msg.sentence_type
    if kind == "GGA":
        return kind, [
            ("time", tod(msg.timestamp)),
            ("lat", coord(msg, msg.lat, msg.latitude)),
            ("lon", coord(msg, msg.lon, msg.longitude)),
            ("quality", intval(msg.data[5])),
            ("sats", intval(msg.num_sats)),
            ("hdop", num(msg.horizontal_dil)),
            ("alt", num(msg.data[8])),
            ("geoid", num(msg.geo_sep)),
            ("age", num(msg.age_gps_data)),
            ("station", intval(msg.ref_station_id)),
        ]
    if kind == "RMC":
        return kind, [
            ("time", tod(msg.timestamp)),
            ("status", msg.status),
            ("lat", coord(msg, msg.lat, msg.latitude)),
            ("lon", coord(msg, msg.lon, msg.longitude)),
            ("sog", num(msg.data[6])),
            ("cog", num(msg.data[7])),
            ("date", msg.datestamp.isoformat() if msg.datestamp else ""),
            ("magvar", signed(msg.mag_variation, msg.mag_var_dir, "W")),
            ("mode", msg.mode_indicator),
            ("nav_status", msg.nav_status),
        ]
    if kind == "VTG":
        return kind, [
            ("cog_true", num(msg.data[0])),
            ("cog_mag", num(msg.data[2])),
            ("sog_kn", num(msg.data[4])),
            ("sog_kmh", num(msg.data[6])),
            ("mode", msg.faa_mode),
        ]
    if kind == "HDT":
        return kind, [("heading", num(msg.data[0]))]
    if kind == "HDG":
        return kind, [
            ("heading", num(msg.data[0])),
            ("deviation", signed(msg.data[1], msg.dev_dir, "W")),
            ("variation", signed(msg.data[3], msg.var_dir, "W")),
        ]
    if kind == "GSA":
        sv = [("sv%02d" % i, intval(getattr(msg, "sv_id%02d" % i))) for i in range(1, 13)]
        return kind, [("selection", msg.mode), ("fix", msg.mode_fix_type)] + sv + [
            ("pdop", num(msg.pdop)),
            ("hdop", num(msg.hdop)),
            ("vdop", num(msg.vdop)),
            ("system", intval(int(extra(msg, 17), 16)) if extra(msg, 17) else ""),
        ]
    if kind == "GNS":
        return kind, [
            ("time", tod(msg.timestamp)),
            ("lat", coord(msg, msg.lat, msg.latitude)),
            ("lon", coord(msg, msg.lon, msg.longitude)),
            ("mode", msg.mode_indicator),
            ("sats", intval(msg.num_sats)),
            ("hdop", num(msg.hdop)),
            ("alt", num(msg.altitude)),
            ("geoid", num(msg.geo_sep)),
            ("age", num(msg.age_gps_data)),
            ("station", intval(msg.diferential)),
            ("nav_status", extra(msg, 12)),
        ]
    if kind == "ZDA":
        return kind, [
            ("time", tod(msg.timestamp)),
            ("day", intval(msg.data[1])),
            ("month", intval(msg.data[2])),
            ("year", intval(msg.data[3])),
            ("zone_h", intval(msg.data[4])),
            ("zone_m", intval(msg.data[5])),
        ]
    if kind == "THS":
        return kind, [("heading", num(msg.data[0])), ("mode", msg.mode)]
    if kind == "ROT":
        return kind, [("rate", num(msg.rate_of_turn)), ("status", msg.status)]
    return "OTHER", [("text", msg.talker + kind + "," + ",".join(msg.data))]


def fmt(kind, fields):
    return "\t".join([kind] + ["%s=%s" % (k, v) for k, v in fields])


def cmd_parse():
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            msg = pynmea2.parse(line, check=True)
            print(fmt(*record(msg)))
        except Exception as e:  # report, keep going: the Rust side counts these
            print("ERROR\t%s: %s" % (type(e).__name__, str(e).replace("\t", " ")))


# --- generation -----------------------------------------------------------------------

TALKERS = ["GP", "GN", "GL", "GA", "GB", "BD", "HE", "HC", "IN", "QZ"]


def maybe(rng, s, p_empty=0.1):
    return "" if rng.random() < p_empty else s


def dm(rng, deg_max, pad_width):
    """A random DDMM.mmm value string; padded to the standard width or not (the Heron)."""
    deg = rng.randrange(0, deg_max)
    minutes = rng.uniform(0, 59.999)
    dp = rng.choice([1, 2, 3, 4, 5, 6])
    mtxt = "%0*.*f" % (3 + dp, dp, minutes)
    if float(mtxt) >= 60.0:
        mtxt = "%0*.*f" % (3 + dp, dp, 59.0)
    dtxt = ("%0" + str(pad_width) + "d") % deg if rng.random() < 0.7 else str(deg)
    return dtxt + mtxt


def latlon(rng):
    if rng.random() < 0.1:
        return ["", "", "", ""]
    return [dm(rng, 90, 2), rng.choice("NS"), dm(rng, 180, 3), rng.choice("EW")]


def hms(rng):
    if rng.random() < 0.05:
        return ""
    frac = rng.choice(["", ".%d" % rng.randrange(10), ".%02d" % rng.randrange(100), ".%03d" % rng.randrange(1000)])
    return "%02d%02d%02d%s" % (rng.randrange(24), rng.randrange(60), rng.randrange(60), frac)


def dec(rng, lo, hi, p_empty=0.1):
    return maybe(rng, "%.*f" % (rng.choice([0, 1, 2, 3]), rng.uniform(lo, hi)), p_empty)


def gen(rng):
    kind = rng.choice(["GGA", "RMC", "VTG", "HDT", "HDG", "GSA", "GNS", "ZDA", "THS", "ROT", "P"])
    talker = rng.choice(TALKERS)
    if kind == "GGA":
        alt = dec(rng, -50, 3000)
        geo = dec(rng, -100, 100)
        data = [hms(rng)] + latlon(rng) + [
            str(rng.choice([0, 1, 2, 4, 5, 6])), maybe(rng, "%02d" % rng.randrange(40) if rng.random() < 0.5 else str(rng.randrange(40))),
            dec(rng, 0.5, 99.99), alt, "M" if alt else "", geo, "M" if geo else "",
            dec(rng, 0, 30, 0.7), maybe(rng, "%04d" % rng.randrange(1024), 0.7),
        ]
    elif kind == "RMC":
        date = maybe(rng, "%02d%02d%02d" % (rng.randrange(1, 29), rng.randrange(1, 13), rng.randrange(100)))
        var = dec(rng, 0, 30, 0.5)
        data = [hms(rng), rng.choice("AV")] + latlon(rng) + [
            dec(rng, 0, 40), dec(rng, 0, 359.99), date, var, rng.choice("EW") if var else "",
        ]
        n = rng.choice([11, 12, 13])
        if n >= 12:
            data.append(rng.choice("ADEFMNPRS"))
        if n == 13:
            data.append(rng.choice("SCUV"))
    elif kind == "VTG":
        data = [dec(rng, 0, 359.99), "T", dec(rng, 0, 359.99), "M", dec(rng, 0, 40), "N", dec(rng, 0, 75), "K"]
        if rng.random() < 0.7:
            data.append(rng.choice("ADENS"))
    elif kind == "HDT":
        data = [dec(rng, 0, 359.99), "T"]
    elif kind == "HDG":
        dev = dec(rng, 0, 10, 0.3)
        var = dec(rng, 0, 30, 0.3)
        data = [dec(rng, 0, 359.99), dev, rng.choice("EW") if dev else "", var, rng.choice("EW") if var else ""]
    elif kind == "GSA":
        used = rng.randrange(0, 13)
        prns = []
        for i in range(12):
            if i < used:
                p = rng.randrange(1, 200)
                prns.append("%02d" % p if rng.random() < 0.5 else str(p))  # nmeasim writes them unpadded
            else:
                prns.append("")
        data = [rng.choice("MA"), rng.choice("123")] + prns + [dec(rng, 0.5, 20), dec(rng, 0.5, 20), dec(rng, 0.5, 20)]
        if rng.random() < 0.4:
            data.append(str(rng.randrange(1, 7)))
    elif kind == "GNS":
        mode = "".join(rng.choice("NADPRFEMS") for _ in range(rng.randrange(1, 7)))
        data = [hms(rng)] + latlon(rng) + [
            mode, maybe(rng, "%02d" % rng.randrange(60)), dec(rng, 0.5, 99.99), dec(rng, -50, 3000),
            dec(rng, -100, 100), dec(rng, 0, 30, 0.7), maybe(rng, "%04d" % rng.randrange(1024), 0.7),
        ]
        if rng.random() < 0.5:
            data.append(rng.choice("SCUV"))
    elif kind == "ZDA":
        zone_h = rng.randrange(-13, 14)
        data = [hms(rng), maybe(rng, "%02d" % rng.randrange(1, 32)), maybe(rng, "%02d" % rng.randrange(1, 13)),
                maybe(rng, "%04d" % rng.randrange(1980, 2100)), maybe(rng, ("%03d" if zone_h < 0 else "%02d") % zone_h),
                maybe(rng, "%02d" % rng.choice([0, 30, 45]))]
    elif kind == "THS":
        data = [dec(rng, 0, 359.99), rng.choice("AEMSV")]
    elif kind == "ROT":
        data = [maybe(rng, "%.1f" % rng.uniform(-500, 500)), rng.choice("AV")]
    else:
        # Keys pynmea2 has no parser for, so it keeps the fields as they are.
        maker = rng.choice(["YDI", "XYZ", "BSB", "QQQ"])
        fields = [str(rng.randrange(-100, 101)) for _ in range(rng.randrange(0, 5))]
        return str(pynmea2.ProprietarySentence(maker, ["R"] + fields if maker == "YDI" else [""] + fields))
    cls = THS if kind == "THS" else pynmea2.TalkerSentence.sentence_types[kind]
    return str(cls(talker, kind, data))


def cmd_generate(count, seed):
    rng = random.Random(seed)
    for _ in range(count):
        s = gen(rng)
        msg = pynmea2.parse(s, check=True)
        print(s + "\t" + fmt(*record(msg)))


def cmd_bench(path):
    with open(path) as f:
        lines = [l.strip() for l in f if l.strip()]
    wall = cpu = None
    parsed = 0
    for _ in range(3):
        t, c = time.perf_counter(), time.thread_time()
        parsed = 0
        for l in lines:
            pynmea2.parse(l)
            parsed += 1
        dt, dc = time.perf_counter() - t, time.thread_time() - c
        wall = dt if wall is None else min(wall, dt)
        cpu = dc if cpu is None else min(cpu, dc)
    print(parsed, wall, cpu)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    if sys.argv[1] == "parse":
        cmd_parse()
    elif sys.argv[1] == "generate":
        cmd_generate(int(sys.argv[2]), int(sys.argv[3]))
    elif sys.argv[1] == "bench":
        cmd_bench(sys.argv[2])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
