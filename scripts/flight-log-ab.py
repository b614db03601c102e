#!/usr/bin/env python3
"""The analysis of scripts/flight-log-ab.sh: OUT/runs.txt lists the runs in
order ("runNNN log|nolog"); runs 1-2, 3-4, ... are the pairs (one with the
own log, one without).  For each lateness quantile (p50, p90, p99 of gyrod's
summary) the per-pair ratio log/nolog; their median with two 95 % intervals:
the sign test's (distribution-free: the order statistics x(k), x(n+1-k) with
P(Binomial(n, 1/2) < k) <= 0.025) and a percentile bootstrap of the median
(10000 resamples, fixed seed).  The verdict: is the p99 interval inside
[0.90, 1.10]?  And, apart, its upper end: does the log raise the p99 by
more than 10 %?  Per arm, the CPU ticks of gyrod's threads (runNNN.cpu).

usage: scripts/flight-log-ab.py OUT"""
import json
import math
import os
import random
import statistics
import sys


def sign_interval(xs, level=0.95):
    """(lo, hi, coverage) for the median, from the order statistics."""
    x = sorted(xs)
    n = len(x)
    alpha = (1.0 - level) / 2.0
    cdf, k = 0.0, 0
    # largest k with P(B <= k-1) <= alpha
    for j in range(n + 1):
        p = math.comb(n, j) / 2.0 ** n
        if cdf + p > alpha:
            break
        cdf += p
        k = j + 1
    if k < 1:
        return float("nan"), float("nan"), 0.0
    return x[k - 1], x[n - k], 1.0 - 2.0 * cdf


def boot_interval(xs, level=0.95, reps=10000, seed=15):
    rng = random.Random(seed)
    n = len(xs)
    meds = sorted(statistics.median(rng.choice(xs) for _ in range(n)) for _ in range(reps))
    a = (1.0 - level) / 2.0
    return meds[int(a * reps)], meds[int((1.0 - a) * reps) - 1]


def read_cpu(path):
    """runNNN.cpu: {thread name: (utime, stime)} summed over threads of a
    name, and the system's busy share over the run; None without the file."""
    if not os.path.exists(path):
        return None
    thr, busy = {}, float("nan")
    for line in open(path):
        f = line.split()
        if f[0] == "thread" and len(f) == 4:
            u, s = thr.get(f[1], (0, 0))
            thr[f[1]] = (u + int(f[2]), s + int(f[3]))
        elif f[0] == "system" and len(f) == 5:
            b = int(f[3]) - int(f[1])
            i = int(f[4]) - int(f[2])
            busy = b / float(b + i) if b + i > 0 else float("nan")
    return thr, busy


def cpu_report(out, runs):
    """Mean CPU ticks per run of each of gyrod's threads, by arm: what the
    log costs the publisher, and whether the cycle's own use moved."""
    per = {"log": [], "nolog": []}
    for name, kind in runs:
        c = read_cpu(os.path.join(out, name + ".cpu"))
        if c is not None:
            per[kind].append(c)
    if not per["log"] or not per["nolog"]:
        return
    names = sorted(set(t for k in per for thr, _ in per[k] for t in thr))
    for t in names:
        row = []
        for k in ("log", "nolog"):
            us = [thr.get(t, (0, 0)) for thr, _ in per[k]]
            row.append((statistics.mean(u for u, _ in us), statistics.mean(s for _, s in us)))
        print("cpu, thread %s: %.1f user + %.1f system ticks per run with the log, "
              "%.1f + %.1f without" % (t, row[0][0], row[0][1], row[1][0], row[1][1]))
    print("cpu, system busy: %.1f %% with the log, %.1f %% without (runs %d and %d)" % (
        100.0 * statistics.mean(b for _, b in per["log"]),
        100.0 * statistics.mean(b for _, b in per["nolog"]), len(per["log"]), len(per["nolog"])))


def main():
    out = sys.argv[1]
    runs = [l.split() for l in open(os.path.join(out, "runs.txt")) if l.strip()]
    summ = {}
    for name, kind in runs:
        g = json.load(open(os.path.join(out, name + ".json")))
        lt = g["lateness_us"]
        fl = g.get("flight_log", {})
        summ[name] = (kind, g, lt)
        print("%s %-5s p50 %7.1f  p90 %7.1f  p99 %8.1f us  overruns %4d  cycles %5d  "
              "log events %s dropped %s" % (
                  name, kind, lt["p50"], lt.get("p90", float("nan")), lt["p99"], g["overruns"],
                  g["cycles"], fl.get("events", "-"), fl.get("dropped", "-")))
    qs = ("p50", "p90", "p99")
    ratios = {q: [] for q in qs}
    arm = {"log": {q: [] for q in qs}, "nolog": {q: [] for q in qs}}
    bad_log = 0
    for i in range(0, len(runs) - 1, 2):
        a, b = summ[runs[i][0]], summ[runs[i + 1][0]]
        if a[0] == b[0]:
            sys.exit("flight-log-ab.py: runs %s and %s are not a pair" % (runs[i][0], runs[i + 1][0]))
        lg, nl = (a, b) if a[0] == "log" else (b, a)
        fl = lg[1].get("flight_log", {})
        if fl.get("events", 0) <= 0 or fl.get("state") != "writing":
            bad_log += 1
        if nl[1].get("flight_log", {}).get("events", 0):
            sys.exit("flight-log-ab.py: a run without the log logged")
        for q in qs:
            arm["log"][q].append(lg[2][q])
            arm["nolog"][q].append(nl[2][q])
            ratios[q].append(lg[2][q] / nl[2][q] if nl[2][q] > 0 else float("inf"))
    n = len(ratios["p99"])
    cpu_report(out, runs)
    print("pairs: %d (A B B A order; %d runs with the log not writing)" % (n, bad_log))
    iv = {}
    for q in qs:
        r = ratios[q]
        lo, hi, cov = sign_interval(r)
        blo, bhi = boot_interval(r)
        iv[q] = (lo, hi, blo, bhi)
        sr = sorted(r)
        up = sum(1 for x in r if x > 1.0)
        print("%s: median %.1f us with the log, %.1f us without (range %.1f-%.1f and %.1f-%.1f); "
              "per-pair ratio median %.3f, sign-test %.1f %% interval [%.3f, %.3f], bootstrap 95 %% "
              "[%.3f, %.3f]; ratio p10/p90 %.3f/%.3f; %d of %d pairs higher with the log" % (
                  q, statistics.median(arm["log"][q]), statistics.median(arm["nolog"][q]),
                  min(arm["log"][q]), max(arm["log"][q]), min(arm["nolog"][q]), max(arm["nolog"][q]),
                  statistics.median(r), 100.0 * cov, lo, hi, blo, bhi,
                  sr[int(0.1 * (n - 1))], sr[int(math.ceil(0.9 * (n - 1)))], up, n))
    up = sum(1 for x in ratios["p99"] if x > 1.0)
    ties = sum(1 for x in ratios["p99"] if x == 1.0)
    m = n - ties
    tail = sum(math.comb(m, j) for j in range(min(up, m - up) + 1)) / 2.0 ** m if m else 1.0
    print("sign test, p99: %d of %d untied pairs higher with the log, two-sided p = %.4f" % (
        up, m, min(1.0, 2.0 * tail)))
    lo, hi, blo, bhi = iv["p99"]
    # the wider of the two (the sign test needs 6 pairs or more)
    lo, hi = (blo, bhi) if math.isnan(lo) else (min(lo, blo), max(hi, bhi))
    if 0.9 <= lo and hi <= 1.1:
        verdict = "inside +-10 %: the p99 is unchanged within 10 %"
    elif hi < 0.9 or lo > 1.1:
        verdict = "wholly outside +-10 %: the p99 changed by more than 10 %"
    elif lo > 1.0:
        verdict = ("not inside +-10 %, and above 1: the log raises the p99, by an amount "
                   "these runs do not pin down")
    elif hi < 1.0:
        verdict = "not inside +-10 %, and below 1: the runs with the log had the lower p99"
    else:
        verdict = "not inside +-10 %: these runs cannot resolve a 10 % change"
    print("verdict: p99 ratio's 95 %% intervals together [%.3f, %.3f], %s" % (lo, hi, verdict))
    # what the log must not do is raise the cycle's lateness: the upper
    # bound alone, beside the two-sided verdict
    print("upper bound: the log raises the p99 by at most %+.1f %% (the intervals' upper end): "
          "%s" % (100.0 * (hi - 1.0), "within +10 %" if hi <= 1.1 else "NOT within +10 %"))


if __name__ == "__main__":
    main()
