#!/usr/bin/env python3
"""Compare gyrosim's truth (lockstep over vcan) with gyroctl's offline
sampled-data run at the same rate.  The two differ only by the CAN codec's
quantisation (gamma: 1e-7 rad LSB; stator current: 1e-6 A LSB), which
bounds the difference by BOUND rad (see tests/unit/test_loop.c for the
argument).  Prints one 'result:' line; exits 1 when the bound is broken."""
import csv
import sys

BOUND = 1e-6  # rad


def main(truth_path, ref_path):
    with open(ref_path) as f:
        ref = {round(float(r["t"]), 6): float(r["gamma"]) for r in csv.DictReader(f)}
    peak = max(abs(v) for v in ref.values())
    n = 0
    worst = 0.0
    with open(truth_path) as f:
        for r in csv.DictReader(f):
            t = round(float(r["t"]), 6)
            if t not in ref:
                continue
            for j in range(3):
                worst = max(worst, abs(float(r["gamma%d" % j]) - ref[t]))
            n += 1
    ok = n >= 900 and worst < BOUND and peak > 1e-3
    print("result: sync loop vs gyroctl simulate --rate: %d ticks, max |dgamma| = %.3e rad "
          "(%.2e of peak %.4e), bound %.0e: %s" % (n, worst, worst / peak, peak, BOUND,
                                                  "ok" if ok else "FAIL"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
