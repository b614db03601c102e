#!/usr/bin/env python3
"""Summarise and plot a demo run (scripts/demo.sh): OUT/summary.json and PNGs.
Standard library only (plus gnuplot for the plots)."""
import csv
import json
import os
import subprocess
import sys


def load_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def col(rows, name):
    return [float(r[name]) for r in rows]


def peak(rows, names):
    return max(abs(float(r[n])) for r in rows for n in names)


def main(out):
    g = json.load(open(os.path.join(out, "gyrod.json")))
    sim = json.load(open(os.path.join(out, "gyrosim.json")))
    ol = load_csv(os.path.join(out, "openloop_truth.csv"))
    cl = load_csv(os.path.join(out, "truth.csv"))
    rep = json.load(open(os.path.join(out, "replay.json")))["replay"]
    # null: a NaN against a number, an infinite difference
    rep = {k: float("inf") if v is None else v for k, v in rep.items()}
    gam = ["gamma0", "gamma1", "gamma2"]
    peak_ol, peak_cl = peak(ol, gam), peak(cl, gam)

    cycles = g["cycles"]
    lcm = {}
    for ch in ["GYROD_CYCLE", "GYROD_RAW", "GYROD_OBSERVER", "GYROD_COMMAND", "GYROD_RATE",
               "GYROD_TIMING", "GYROD_HEALTH", "GYROSIM_TRUTH"]:
        path = os.path.join(out, ch + ".csv")
        rows = load_csv(path) if os.path.exists(path) else []
        st = g.get("lcm", {}).get(ch, {})
        if ch == "GYROSIM_TRUTH":
            st = {}
        lcm[ch] = {"logged": len(rows), "pushed": st.get("pushed"), "dropped": st.get("dropped"),
                   "published": st.get("published")}
        if ch == "GYROD_CYCLE" and rows:
            ticks = sorted({int(r["tick"]) for r in rows})
            lcm[ch]["fraction_of_cycles"] = len(ticks) / cycles if cycles else 0.0
            lcm[ch]["missing_ticks"] = cycles - len(ticks)
        elif st.get("published"):
            lcm[ch]["fraction_of_published"] = len(rows) / st["published"]

    # gyrod's own log (written by its publisher thread), beside lcm-logger's
    own_path = os.path.join(out, "own_GYROD_CYCLE.csv")
    own = None
    if os.path.exists(own_path):
        ticks = {int(r["tick"]) for r in load_csv(own_path)}
        fl = g.get("flight_log", {})
        own = {"cycles_logged": len(ticks),
               "fraction_of_cycles": len(ticks) / cycles if cycles else 0.0,
               "missing_ticks": cycles - len(ticks),
               "events": fl.get("events"), "dropped": fl.get("dropped"),
               "write_errors": fl.get("write_errors"), "files": fl.get("files")}

    cyc = load_csv(os.path.join(out, "GYROD_CYCLE.csv"))
    last = [r for r in cyc if int(r["tick"]) == g["last_tick"]]
    log_vs_gyrod = (max(abs(float(last[0]["observer.x3_est%d" % j]) - g["channels"][j]["x3_est"])
                        for j in range(3)) if last else None)

    summary = {
        "environment": os.environ.get("GYROD_VCAN_ACTIVE", "host"),
        "rate_hz": g["rate_hz"], "rate_hz_set": g["rate_hz_set"], "cycles": cycles,
        "overruns": g["overruns"], "skipped": g["skipped"],
        "lateness_us": g["lateness_us"], "exec_us": g["exec_us"],
        "peak_gamma_ol": peak_ol, "peak_gamma": peak_cl,
        "ratio_gamma": peak_ol / peak_cl if peak_cl > 0 else None,
        "gyrod_rx": g["rx"], "gyrod_tx": g["tx"],
        "stale_ticks": [c["stale_ticks"] for c in g["channels"]],
        "x3_est_final": [c["x3_est"] for c in g["channels"]],
        "gyrosim": sim,
        "lcm": lcm,
        "own_log": own,
        "replay": rep,
        "log2csv_vs_gyrod_final_x3": log_vs_gyrod,
    }
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)

    plot(out)
    lt = g["lateness_us"]
    print("demo summary (%s)" % summary["environment"])
    print("  loop        %.3f Hz achieved of %g, %d cycles, %d overruns (%d deadlines skipped)" %
          (g["rate_hz"], g["rate_hz_set"], cycles, g["overruns"], g["skipped"]))
    print("  lateness    p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us" %
          (lt["p50"], lt["p99"], lt["p999"], lt["max"]))
    print("  exec        p50 %.1f us, p99 %.1f us, max %.1f us" %
          (g["exec_us"]["p50"], g["exec_us"]["p99"], g["exec_us"]["max"]))
    print("  gamma peak  %.6f rad without control, %.6f rad with (%.2fx lower)" %
          (peak_ol, peak_cl, peak_ol / peak_cl))
    print("  stale ticks %s (of %d)" % (summary["stale_ticks"], cycles))
    for ch, v in lcm.items():
        frac = v.get("fraction_of_cycles")
        extra = (" (%.5f of cycles, %d missing; >= 0.999 %s)" %
                 (frac, v["missing_ticks"], "met" if frac >= 0.999 else "NOT MET")
                 if frac is not None
                 else (" (%.4f of published)" % v["fraction_of_published"]
                       if v.get("fraction_of_published") is not None else ""))
        print("  lcm %-15s %6d logged%s, %s dropped in the ring" %
              (ch, v["logged"], extra, v["dropped"] if v["dropped"] is not None else "-"))
    if own is not None:
        lf = lcm["GYROD_CYCLE"].get("fraction_of_cycles")
        print("  own log     GYROD_CYCLE %d of %d cycles (%.5f; >= 0.9999 %s), %s dropped, "
              "%s write errors; lcm-logger beside it: %s" % (
                  own["cycles_logged"], cycles, own["fraction_of_cycles"],
                  "met" if own["fraction_of_cycles"] >= 0.9999 else "NOT MET",
                  own["dropped"], own["write_errors"],
                  "%.5f" % lf if lf is not None else "none"))
    print("  replay      %d ticks compared, max |d gamma_est| %.3g, |d x3_est| %.3g, "
          "|d rate| %.3g (%d resyncs over %d ticks missing from the log)" %
          (rep["compared"], rep["max_diff_gamma"], rep["max_diff_x3"],
           rep.get("max_diff_rate", float("nan")), rep.get("resyncs", 0), rep["gap_ticks"]))
    print("  log2csv     gyrod's last cycle in the log vs gyrod's own report: %s" %
          ("%.3g" % log_vs_gyrod if log_vs_gyrod is not None else "not in the log"))
    print("  outputs     %s/summary.json, demo.lcm, candump.log" % out)


def colnum(path, name):
    with open(path) as f:
        return f.readline().strip().split(",").index(name) + 1


def plot(out):
    """Plots from the LCM log's CSVs, on one time axis: CLOCK_REALTIME utime
    from the first truth message."""
    truth_csv = os.path.join(out, "GYROSIM_TRUTH.csv")
    cyc_csv = os.path.join(out, "GYROD_CYCLE.csv")
    truth = load_csv(truth_csv)
    if not truth:
        print("demo: no GYROSIM_TRUTH in the log: no plots", file=sys.stderr)
        return
    t0 = float(truth[0]["utime"])
    c = {n: colnum(cyc_csv, n) for n in ["utime", "observer.gamma_est0", "observer.gammadot_est0",
                                          "observer.x3_est0", "rate.rate0", "timing.lateness_ns"]}
    tr = {n: colnum(truth_csv, n) for n in ["utime", "gamma0", "gammadot0", "x30", "w0"]}
    gp = r"""
set terminal pngcairo size 1000,560 noenhanced
set datafile separator ','
set grid
set key top right
set xlabel 't, s (from the simulator''s first tick)'
t0 = @T0@
ts(c) = (column(c) - t0) * 1e-6
set xrange [-0.05:1.0]
set output '@OUT@/demo_gamma.png'
set title 'Channel 0 on vcan: true gamma (gyrosim) and gyrod estimate; open loop from the same bus'
set ylabel 'gamma, rad'
plot '@OUT@/GYROSIM_TRUTH.csv' using (ts(@TU@)):@TG@ every ::1 with lines lw 2 title 'true gamma0 (closed loop, 100 Hz)', \
     '@OUT@/GYROD_CYCLE.csv' using (ts(@CU@)):@CG@ every ::1 with lines title 'gyrod estimate gamma_est0', \
     '@OUT@/openloop_truth.csv' using 1:2 every ::1 with lines dt 2 title 'open loop (gyrosim without gyrod)'
set output '@OUT@/demo_gammadot.png'
set title "Channel 0 on vcan: true gamma' and gyrod estimate"
set ylabel "gamma', rad/s"
plot '@OUT@/GYROSIM_TRUTH.csv' using (ts(@TU@)):@TD@ every ::1 with lines lw 2 title "true gamma'0", \
     '@OUT@/GYROD_CYCLE.csv' using (ts(@CU@)):@CD@ every ::1 with lines title 'gyrod estimate', \
     '@OUT@/openloop_truth.csv' using 1:5 every ::1 with lines dt 2 title 'open loop'
set output '@OUT@/demo_x3.png'
set title 'X3 estimate against the true disturbance (M_O/J + dw_spin)'
set ylabel 'X3, rad/s^2'
plot '@OUT@/GYROD_CYCLE.csv' using (ts(@CU@)):@CX@ every ::1 with lines title 'x3_est0', \
     '@OUT@/GYROSIM_TRUTH.csv' using (ts(@TU@)):@TX@ every ::1 with lines dt 2 lw 2 title 'true x3 (motor 0)'
set autoscale x
set output '@OUT@/demo_rate.png'
set title 'Body rate about xi: gyrod output against truth'
set ylabel 'rad/s'
plot '@OUT@/GYROD_CYCLE.csv' using (ts(@CU@)):@CR@ every ::1 with lines title 'gyrod rate xi', \
     '@OUT@/GYROSIM_TRUTH.csv' using (ts(@TU@)):@TW@ every ::1 with lines dt 2 lw 2 title 'true w xi'
set output '@OUT@/demo_lateness.png'
set title 'gyrod wake-up lateness (GYROD_CYCLE timing)'
set xlabel 'lateness, us'
set ylabel 'cycles'
set logscale y
binw = 10
bin(x) = binw * floor(x / binw) + binw / 2.0
set style fill solid 0.6
set boxwidth binw
plot '@OUT@/GYROD_CYCLE.csv' using (bin(column(@CL@) / 1000.0)):(1) every ::1 smooth frequency with boxes title '10 us bins'
"""
    for k, v in [("OUT", out), ("T0", repr(t0)), ("TU", tr["utime"]), ("TG", tr["gamma0"]),
                 ("TD", tr["gammadot0"]), ("TX", tr["x30"]), ("TW", tr["w0"]),
                 ("CU", c["utime"]), ("CG", c["observer.gamma_est0"]),
                 ("CD", c["observer.gammadot_est0"]), ("CX", c["observer.x3_est0"]),
                 ("CR", c["rate.rate0"]), ("CL", c["timing.lateness_ns"])]:
        gp = gp.replace("@%s@" % k, str(v))
    try:
        subprocess.run(["gnuplot"], input=gp, text=True, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print("demo: plots failed: %s %s" % (e, getattr(e, "stderr", "")), file=sys.stderr)


def evaluate_section(path):
    """The compensation section: gyroctl evaluate (offline, the same loop)
    per scenario, worst-axis figures; the table per axis is in the JSON."""
    d = json.load(open(path))
    print("  compensation (gyroctl evaluate, offline; per axis in %s):" % path)
    print("    %-10s %-28s %-28s %s" % ("scenario", "rate err rms: control -> comp",
                                        "ratio per axis (xi eta zeta)", "accel err rms"))
    for sc in d["scenarios"]:
        ax = sc["axes"]
        ctl = max(a["rate_err_control"]["rms"] for a in ax)
        alg = max(a["rate_err_algorithmic"]["rms"] for a in ax)
        ratios = " ".join("%5.2f" % a["ratio_rms"]["control_algorithmic"] for a in ax)
        acc = " ".join("%.3g" % a.get("accel_err", {}).get("rms", float("nan")) for a in ax)
        print("    %-10s %.2e -> %.2e         %-28s %s" % (sc["scenario"], ctl, alg, ratios, acc))


if __name__ == "__main__":
    if sys.argv[1] == "--evaluate":
        evaluate_section(sys.argv[2])
    else:
        main(sys.argv[1])
