#!/usr/bin/env python3
"""Decode a candump -L log of a gyrod run against can/gyrod.dbc with cantools
(an independent decoder): every frame of a known id must decode, and the
SENSOR_0 gamma signal must equal what gyrosim says it measured.
usage: check_candump_dbc.py CANDUMP.log TRUTH.csv"""
import collections
import csv
import sys

import cantools


def main(log, truth):
    db = cantools.database.load_file("can/gyrod.dbc")
    ids = {m.frame_id: m for m in db.messages}
    counts = collections.Counter()
    bad = 0
    gammas = []
    for line in open(log):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        cid, data = parts[2].split("#", 1)
        fd = data.startswith("#")
        if fd:
            data = data[2:]  # '##<flags><data>'
        fid = int(cid, 16)
        if fid not in ids:
            counts["unknown"] += 1
            continue
        try:
            sig = ids[fid].decode(bytes.fromhex(data))
        except Exception as e:  # noqa: BLE001 - any decode failure is a test failure
            bad += 1
            print("undecodable %s: %s" % (parts[2], e))
            continue
        counts[ids[fid].name] += 1
        if ids[fid].name == "SENSOR_0":
            gammas.append(sig["gamma"])
    # Every decoded SENSOR_0 gamma must be one gyrosim sent (on the 1e-7 rad
    # grid; candump may miss frames under load, so match values, not order).
    sent = {round(float(r["gamma_meas0"]) * 1e7) for r in csv.DictReader(open(truth))}
    n = len(gammas)
    unmatched = sum(1 for g in gammas if round(g * 1e7) not in sent)
    # candump itself drops frames when the emulated guest is busy: what it caught
    # must decode and match; a hundred frames of each is plenty for that
    ok = bad == 0 and n > 100 and unmatched == 0 and counts["COMMAND"] > 100
    print("result: candump vs DBC (cantools): %s; undecodable %d; SENSOR_0 gamma of %d "
          "frames not among gyrosim's measurements: %d: %s" % (dict(counts), bad, n, unmatched,
                                                             "ok" if ok else "FAIL"))
    print("dbc-candump: %d passed, %d failed" % (1 if ok else 0, 0 if ok else 1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
