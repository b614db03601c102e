#!/usr/bin/env python3
"""The bus load a candump log shows, counted frame by frame at its worst case.

usage: candump-busload.py CANDUMP.log [--bitrate BPS] [--data-bitrate BPS]
                          [--budget CHECK.json] [--canbusload CANBUSLOAD.txt]
                          [--skip S] [--json OUT.json]

CANDUMP.log is `candump -L` output.  The steady part of the run (the log less
--skip seconds at each end, default 1) is counted per identifier: frames per
second, and each frame's worst-case length in bits, worked out here from the
CAN frame format (ISO 11898-1), not from gyrod's code:

  classic base frame, L data bytes:
    SOF 1 + identifier 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + data 8L + CRC 15
    = 34 + 8L bits under bit stuffing, at worst one stuff bit per 4 bits after
    the first: floor((33 + 8L) / 4); then CRC delimiter 1, ACK slot 1, ACK
    delimiter 1, EOF 7, intermission 3 = 13 bits.
  CAN FD base frame with bit-rate switch (##1 in candump -L), L data bytes:
    at the nominal rate: SOF 1 + identifier 11 + RRS 1 + IDE 1 + FDF 1 + res 1
    + BRS 1 = 17 bits, worst stuffing floor(16 / 4) = 4, and the 13 bits from
    the CRC delimiter on: 34 bits;
    at the data rate: ESI 1 + DLC 4 + data 8L with worst stuffing
    floor((5 + 8L) / 4) (the run continues from the arbitration phase), stuff
    count 4, CRC 17 (L <= 16) or 21, and one fixed stuff bit per 4 bits of
    stuff count and CRC: ceil((4 + CRC) / 4).

The load is the sum over identifiers of frames/s x frame time.  --budget
reads gyrod --check-config's JSON (its can.bus) and prints both side by side;
--canbusload reads can-utils' canbusload output (one line per second for the
interface) and adds its median over the same steady seconds.

The budget is for gyrod's configured loop rate.  A run that did not keep
that rate (an emulated guest that falls behind sends fewer frames) carries
other traffic: the ratio measured / budget is then printed as INVALID, and
the comparison that stays valid is per gyrod cycle (one COMMAND or
COMMAND_FD frame): the measured bus time per cycle against the budget's.
"""
RATE_TOLERANCE = 0.02  # the run kept the configured rate to 2 %
import argparse
import collections
import json
import math
import re
import statistics
import sys


def classic_bits(n):
    stuffed = 1 + 11 + 1 + 1 + 1 + 4 + 8 * n + 15
    return stuffed + (stuffed - 1) // 4 + 13


def fd_bits(n):
    """(nominal bits, data bits) of an FD frame with BRS."""
    arb = 1 + 11 + 1 + 1 + 1 + 1 + 1
    nominal = arb + (arb - 1) // 4 + 13
    crc = 17 if n <= 16 else 21
    head = 1 + 4 + 8 * n
    data = head + head // 4 + 4 + crc + math.ceil((4 + crc) / 4)
    return nominal, data


def parse(path):
    """[(t, id, len, fd)] from candump -L lines '(t) if id#data' / 'id##Fdata'."""
    rows = []
    for line in open(path):
        m = re.match(r"\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]+)#(#?)([0-9A-Fa-f]*)", line)
        if not m:
            continue
        t, cid, fd, data = float(m.group(1)), int(m.group(2), 16), m.group(3) == "#", m.group(4)
        if fd:
            data = data[1:]  # the flags nibble
        rows.append((t, cid, len(data) // 2, fd))
    return rows


def canbusload_median(path, skip):
    """Median of canbusload's per-second lines (frames, bits, percent) after the first
    skip and before the last skip seconds."""
    vals = []
    for line in open(path):
        m = re.match(r"\s*\S+@(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)%", line)
        if m:
            vals.append((int(m.group(2)), int(m.group(3)), int(m.group(5)), int(m.group(1))))
    k = int(round(skip))
    vals = vals[k:len(vals) - k] if len(vals) > 2 * k else []
    # an idle second before or after the run says nothing about it
    vals = [v for v in vals if v[0] > 0]
    if not vals:
        return None
    return {"seconds": len(vals), "bitrate": vals[0][3],
            "frames_per_s": statistics.median(v[0] for v in vals),
            "bits_per_s": statistics.median(v[1] for v in vals),
            "load": statistics.median(v[1] for v in vals) / vals[0][3],
            "load_percent_printed": statistics.median(v[2] for v in vals)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--bitrate", type=float, default=1e6)
    ap.add_argument("--data-bitrate", type=float, default=2e6)
    ap.add_argument("--budget")
    ap.add_argument("--canbusload")
    ap.add_argument("--skip", type=float, default=1.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    rows = parse(a.log)
    if not rows:
        print("candump-busload: no frames in %s" % a.log, file=sys.stderr)
        return 1
    t0, t1 = rows[0][0] + a.skip, rows[-1][0] - a.skip
    if t1 <= t0:
        print("candump-busload: the log spans less than 2 x %g s" % a.skip, file=sys.stderr)
        return 1
    span = t1 - t0
    per = collections.OrderedDict()
    for t, cid, n, fd in sorted(rows, key=lambda r: r[1]):
        if t0 <= t < t1:
            per.setdefault((cid, n, fd), 0)
            per[(cid, n, fd)] += 1
    out = {"log": a.log, "seconds": span, "bitrate": a.bitrate,
           "data_bitrate": a.data_bitrate, "ids": [], "load": 0.0, "frames_per_s": 0.0}
    for (cid, n, fd), count in per.items():
        if fd:
            nb, db = fd_bits(n)
            t = nb / a.bitrate + db / a.data_bitrate
            bits = nb + db
        else:
            bits = classic_bits(n)
            t = bits / a.bitrate
        fps = count / span
        out["ids"].append({"id": "0x%03X" % cid, "len": n, "fd": fd, "frames_per_s": fps,
                           "bits": bits, "load": fps * t})
        out["load"] += fps * t
        out["frames_per_s"] += fps
    print("candump %s: %.1f s steady, %.0f frames/s" % (a.log, span, out["frames_per_s"]))
    for e in out["ids"]:
        print("  %s %2d bytes%s %8.1f frames/s x %3d bits  %5.2f%%" % (
            e["id"], e["len"], " FD" if e["fd"] else "   ", e["frames_per_s"], e["bits"],
            100 * e["load"]))
    print("candump-derived worst-case load: %.1f%% of %g bit/s%s" % (
        100 * out["load"], a.bitrate,
        " (FD data %g bit/s)" % a.data_bitrate if any(e["fd"] for e in out["ids"]) else ""))
    if a.budget:
        chk = json.load(open(a.budget))
        b, rate = chk["can"]["bus"], chk["loop"]["rate_hz"]
        ids = chk["can"]["ids"]
        cmd = ids["command_fd"] if chk["can"]["fd"] else ids["command"]
        cycles = sum(e["frames_per_s"] for e in out["ids"] if int(e["id"], 16) == cmd)
        kept = cycles > 0 and abs(cycles - rate) <= RATE_TOLERANCE * rate
        out["budget"] = b["load"]
        out["cycles_per_s"] = cycles
        out["ratio"] = out["load"] / b["load"] if kept else "INVALID"
        print("computed budget (gyrod --check-config): %.1f%% at %g Hz; candump / budget = %s" % (
            100 * b["load"], rate,
            "%.3f" % out["ratio"] if kept else
            "INVALID (the run made %.0f gyrod cycles/s, not %g)" % (cycles, rate)))
        if cycles > 0:
            per = out["load"] / cycles * 1e6
            out["us_per_cycle"] = per
            out["budget_us_per_cycle"] = b["load"] / rate * 1e6
            print("per gyrod cycle (one command frame): measured %.1f us of bus, budget %.1f us: "
                  "%.3f" % (per, out["budget_us_per_cycle"], per / out["budget_us_per_cycle"]))
    if a.canbusload:
        cb = canbusload_median(a.canbusload, a.skip)
        out["canbusload"] = cb
        if cb:
            # canbusload counts what its socket receives: can-utils 2020.11
            # opens it without CAN FD frames, so it sees none of them
            same = abs(cb["frames_per_s"] - out["frames_per_s"]) <= 0.05 * out["frames_per_s"]
            out["canbusload_ratio"] = out["load"] / cb["load"] if same else "INVALID"
            print("canbusload (median of %d s): %.0f frames/s, %.0f bits/s = %.1f%% of %d bit/s "
                  "(it prints %d%%); candump-derived / canbusload = %s" % (
                      cb["seconds"], cb["frames_per_s"], cb["bits_per_s"], 100 * cb["load"],
                      cb["bitrate"], cb["load_percent_printed"],
                      "%.3f" % out["canbusload_ratio"] if same else
                      "INVALID (canbusload saw %.0f of candump's %.0f frames/s)" % (
                          cb["frames_per_s"], out["frames_per_s"])))
        else:
            print("canbusload: no steady seconds in %s" % a.canbusload)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
