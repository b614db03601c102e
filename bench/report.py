#!/usr/bin/env python3
"""bench/report.py OUTDIR - turn the raw bench results under OUTDIR (native/,
guest/, phases.json) into OUTDIR/bench.json and print the same as a table.

Every figure carries the environment it was measured in: "native x86_64
host", "guest (QEMU TCG)" (or "native netns" when scripts/vcan-run.sh found
vcan on the host kernel), or "computed" for the bus load.  A missing input
is reported as missing, never guessed.  Nothing here asserts anything.
"""
import collections
import datetime
import glob
import json
import os
import re
import sys

PERIOD_NS = 1e6  # the 1 kHz loop


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


# ---------------------------------------------------------------- callgrind

def callgrind_dumps(cg_dir):
    """{label: {"ir": total Ir, "file": path}} for each client-request dump."""
    out = {}
    for path in sorted(glob.glob(os.path.join(cg_dir, "cg.out*"))):
        label = total = None
        with open(path) as f:
            for line in f:
                if line.startswith("desc: Trigger: Client Request: "):
                    label = line.split("Client Request: ", 1)[1].strip()
                elif line.startswith("summary:"):
                    total = int(line.split()[1])
        if label and total is not None:
            out[label] = {"ir": total, "file": path}
    return out


def callgrind_self_cost(path):
    """Self Ir per function of one callgrind dump (name compression aware)."""
    names, cost = {}, collections.Counter()
    cur, after_calls = None, False
    fn_re = re.compile(r"^(c?)fn=\((\d+)\)(?: (.*))?$")
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            m = fn_re.match(line)
            if m:
                if m.group(3):
                    names[m.group(2)] = m.group(3)
                if not m.group(1):
                    cur = names.get(m.group(2), m.group(2))
                    after_calls = False
                continue
            if line.startswith("calls="):
                after_calls = True  # the next cost line is the call's inclusive cost
                continue
            if cur and line and (line[0].isdigit() or line[0] in "+-*"):
                parts = line.split()
                if len(parts) >= 2:
                    if after_calls:
                        after_calls = False
                        continue
                    cost[cur] += int(parts[1])
    return cost


# ---------------------------------------------------------------- cyclictest

def cyclictest_hist(path):
    """Percentiles (us, the bin's upper edge as gyrod's histogram does) from
    a cyclictest --histfile with 1 us bins."""
    bins, overflow, mx, total = [], 0, None, None
    try:
        with open(path) as f:
            for line in f:
                if line.startswith("#"):
                    m = re.match(r"# Histogram Overflows: *(\d+)", line)
                    if m:
                        overflow = int(m.group(1))
                    m = re.match(r"# Max Latencies: *(\d+)", line)
                    if m:
                        mx = int(m.group(1))
                    m = re.match(r"# Total: *(\d+)", line)
                    if m:
                        total = int(m.group(1))
                    continue
                p = line.split()
                if len(p) >= 2 and p[0].isdigit():
                    bins.append((int(p[0]), int(p[1])))
    except OSError:
        return None
    n = sum(c for _, c in bins) + overflow
    if n == 0:
        return None

    def q(frac):
        if frac >= 1.0:
            return float(mx)
        rank = max(1, int(-(-frac * n // 1)))  # ceil
        acc = 0
        for us, c in bins:
            acc += c
            if acc >= rank:
                return float(us + 1)
        return float(mx)  # in the overflow: only the max is known

    return {"p50": q(0.5), "p99": q(0.99), "p999": q(0.999), "max": float(mx),
            "count": n, "overflows": overflow, "total_line": total}


# ---------------------------------------------------------------- sections

def native_env_name(env):
    arch = (env or {}).get("arch", "x86_64")
    return "native %s host" % arch


def guest_env_name(genv):
    mode = (genv or {}).get("mode", "guest")
    if mode == "native":
        return "native netns (vcan on the host kernel)"
    return "guest (QEMU TCG)"


def compute_section(out, env_name):
    cyc = load(os.path.join(out, "native", "cycle.json"))
    dumps = callgrind_dumps(os.path.join(out, "native", "callgrind"))
    sec = {"env": env_name, "period_ns": PERIOD_NS, "series": {}, "missing": []}
    if not cyc:
        sec["missing"].append("native timing (native/cycle.json)")
    if not dumps:
        sec["missing"].append("callgrind counts (native/callgrind)")
    ns = {}
    for s in (cyc or {}).get("series", []):
        ns[(s["variant"], s["loops"])] = s
    ir = {}
    for label, d in dumps.items():
        v, loops, n = label.split(":")
        ir[(v, int(loops))] = d["ir"] / float(n)
    keys = sorted(set(ns) | set(ir), key=lambda k: (k[0], k[1]))
    for k in keys:
        e = {"loops": k[1]}
        if k in ns:
            e.update(channels=ns[k]["channels"], ns_median=ns[k]["ns_median"],
                     ns_min=ns[k]["ns_min"], ns_max=ns[k]["ns_max"], runs=ns[k]["runs"],
                     cycles_per_run=ns[k]["cycles_per_run"])
            e["fraction_of_1ms"] = ns[k]["ns_median"] / PERIOD_NS
        if k in ir:
            e["ir_per_cycle"] = ir[k]
        sec["series"]["%s:%d" % k] = e

    def ratio(a, b, field):
        x, y = sec["series"].get(a, {}).get(field), sec["series"].get(b, {}).get(field)
        return x / y if x and y else None

    sec["baseline_ratio"] = {
        "ns": ratio("baseline_rk4:1", "gyrod:1", "ns_median"),
        "ir": ratio("baseline_rk4:1", "gyrod:1", "ir_per_cycle"),
        "observer_only_ns": ratio("observer_rk4:1", "observer_zoh:1", "ns_median"),
        "observer_only_ir": ratio("observer_rk4:1", "observer_zoh:1", "ir_per_cycle"),
    }
    # gyrod's codec against cantools' generated C code, the same frames
    # (not a baseline of the observer: no agreement to check; cantools'
    # encoders only cast, gyrod's round, saturate and count)
    sec["codec_vs_cantools"] = {
        "ns": ratio("codec:1", "cantools:1", "ns_median"),
        "ir": ratio("codec:1", "cantools:1", "ir_per_cycle"),
    }
    g = sec["series"].get("gyrod:1", {})
    sec["cycle_target_ns"] = 500.0
    sec["cycle_within_target"] = (g["ns_median"] <= 500.0) if "ns_median" in g else None
    sec["baseline"] = ("same decode and encode; each observer advanced by classical RK4, "
                       "%s sub-steps of the continuous 3-state model per period, instead of "
                       "the precomputed ZOH update" % (cyc or {}).get("baseline_substeps", "?"))
    ag = (cyc or {}).get("baseline_agreement")
    sec["baseline_agreement"] = ag
    # A ratio against a baseline that computes something else is no ratio:
    # INVALID in its place (the bound is the bench's BASE_AGREE_MAX).
    sec["baseline_valid"] = baseline_valid(ag)
    if not sec["baseline_valid"]:
        for k in sec["baseline_ratio"]:
            sec["baseline_ratio"][k] = "INVALID"
    glabel = next((l for l in sorted(dumps) if l.startswith("gyrod:1:")), None)
    if glabel:
        n = float(glabel.split(":")[2])
        cost = callgrind_self_cost(dumps[glabel]["file"])
        tot = sum(cost.values()) or 1
        sec["top_functions_gyrod_cycle"] = [
            {"function": fn, "ir_per_cycle": round(c / n, 1), "share": round(c / tot, 4)}
            for fn, c in cost.most_common(8)]
    return sec


def baseline_valid(ag):
    """The baseline agrees with gyrod's observer within its stated bound."""
    if not ag or "max" not in ag:
        return False
    errs = [ag.get(k) for k in ("rel_err_x1", "rel_err_x2", "rel_err_x3")]
    return all(isinstance(e, (int, float)) and 0 <= e <= ag["max"] for e in errs)


def scale_section(comp):
    rows = []
    base = comp["series"]
    for loops in (1, 2, 4):
        z, r = base.get("gyrod:%d" % loops, {}), base.get("baseline_rk4:%d" % loops, {})
        rows.append({"channels": 3 * loops, "loops": loops,
                     "gyrod_ns": z.get("ns_median"), "gyrod_ir": z.get("ir_per_cycle"),
                     "baseline_ns": r.get("ns_median"), "baseline_ir": r.get("ir_per_cycle")})
    for row in rows:
        for f in ("gyrod_ns", "gyrod_ir", "baseline_ns", "baseline_ir"):
            if row[f] and rows[0][f]:
                row[f + "_vs_3ch"] = row[f] / rows[0][f]
            if row[f]:
                row[f + "_per_channel"] = row[f] / row["channels"]
    return {"env": comp["env"], "what": "1, 2, 4 independent gyr_loop instances "
            "(redundant blocks) per cycle", "rows": rows}


def timing_section(out, env_name):
    g = os.path.join(out, "guest")
    sec = {"env": env_name, "rate_hz": 1000, "missing": []}
    for pol, what in (("other", "SCHED_OTHER"), ("fifo", "SCHED_FIFO 80")):
        gd = load(os.path.join(g, "gyrod_%s.json" % pol))
        ct = cyclictest_hist(os.path.join(g, "cyclictest_%s.hist" % pol))
        e = {"policy": what}
        if gd:
            lt = gd["lateness_us"]
            e["gyrod"] = {k: lt[k] for k in ("p50", "p99", "p999", "max")}
            e["gyrod"].update(count=lt["count"], rate_hz=gd["rate_hz"], overruns=gd["overruns"],
                              exec_p50_us=gd["exec_us"]["p50"])
        else:
            sec["missing"].append("gyrod %s" % pol)
        if ct:
            e["cyclictest"] = ct
        else:
            sec["missing"].append("cyclictest %s" % pol)
        if gd and ct:
            e["ratio_gyrod_over_cyclictest"] = {
                k: (e["gyrod"][k] / ct[k] if ct[k] else None)
                for k in ("p50", "p99", "p999", "max")}
        sec[pol] = e
    return sec


def latency_section(out, env_name):
    g = os.path.join(out, "guest")
    sec = {"env": env_name, "missing": [],
           "what": "rx timestamp (SO_TIMESTAMPNS, one listener socket) of COMMAND minus "
                   "that of the SENSOR_0 it answers"}
    for mode, gfile, rfile, what in (
            ("sync", "lat_gyrod_sync.json", "lat_reply_sync.json",
             "SENSOR_0..2 + SYNC; gyrod --mode sync vs canreply answering the SYNC"),
            ("timer", "lat_gyrod_timer.json", "lat_reply_free.json",
             "SENSOR_0..2 at random 0.5-1.5 ms gaps; gyrod --mode timer 1 kHz (sample "
             "age incl. the wait for the next cycle) vs canreply answering SENSOR_2")):
        a, b = load(os.path.join(g, gfile)), load(os.path.join(g, rfile))
        e = {"what": what}
        if a:
            e["gyrod"] = dict(a["latency_us"], samples=a["samples"], lost=a["lost"],
                              superseded=a["superseded"])
        else:
            sec["missing"].append("gyrod %s" % mode)
        if b:
            e["minimal_reply"] = dict(b["latency_us"], samples=b["samples"], lost=b["lost"],
                                      superseded=b["superseded"])
        else:
            sec["missing"].append("canreply %s" % mode)
        if a and b:
            e["ratio_gyrod_over_minimal"] = {
                k: (a["latency_us"][k] / b["latency_us"][k] if b["latency_us"][k] else None)
                for k in ("p50", "p90", "p99", "p999", "max")}
        sec[mode] = e
    return sec


def bus_section(out):
    b = load(os.path.join(out, "native", "busload.json"))
    sec = {"env": "computed (codec table, worst-case stuffing; FD: estimate)",
           "scenarios": [], "missing": [] if b else ["native/busload.json"]}
    if not b:
        return sec
    sec["scenarios"] = b["scenarios"]
    sec["protocol_version"] = b.get("protocol_version")
    sec["warn_above"], sec["refuse_above"] = b.get("warn_above"), b.get("refuse_above")
    return sec


# ---------------------------------------------------------------- table

BUS_SHORT = {
    "classic": "classic, default (timer)",
    "classic_circuit": "classic, circuit comp.",
    "classic_sync": "classic, sync (+SYNC)",
    "classic_every_cycle": "what-if: all every period",
    "fd": "FD, gyrod --fd",
    "fd_circuit": "FD, circuit comp.",
    "fd_sync": "FD, sync (+SYNC)",
}
ENV_TAG = {"native": "[native]", "guest": "[guest TCG]", "computed": "[computed]"}


def tag(env):
    if env.startswith("guest"):
        return ENV_TAG["guest"]
    if env.startswith("computed"):
        return ENV_TAG["computed"]
    return ENV_TAG["native"] if not env.startswith("native netns") else "[netns]"


def f(x, fmt="%.1f", none="-"):
    if isinstance(x, str):
        return x
    return none if x is None else fmt % x


def table(rep):
    L = []
    c = rep["compute"]
    s = c["series"]
    L.append("gyrod bench  (%s)" % rep["generated"])
    L.append("")
    L.append("1. Compute per cycle, whole step (3 channels)   [%s]" % c["env"])
    T = tag(c["env"])
    L.append("   %-32s %12s %12s %12s" % ("", "ns/cycle", "Ir/cycle", "of 1 ms"))
    for key, name in (("gyrod:1", "gyrod (ZOH observer)"),
                      ("baseline_rk4:1", "baseline (RK4 x10 observer)"),
                      ("decode3:1", "  part: decode 3 SENSOR frames"),
                      ("codec:1", "  part: codec, 3 SENSOR + 4 out"),
                      ("cantools:1", "  cantools C code, same frames"),
                      ("observer_zoh:1", "  part: 1 observer, ZOH"),
                      ("observer_rk4:1", "  part: 1 observer, RK4 x10")):
        e = s.get(key, {})
        L.append("   %-32s %12s %12s %11s%%  %s" % (
            name, f(e.get("ns_median")), f(e.get("ir_per_cycle"), "%.0f"),
            f(e.get("fraction_of_1ms") and 100 * e["fraction_of_1ms"], "%.4f"), T))
    r = c["baseline_ratio"]
    L.append("   baseline / gyrod: %s x (ns), %s x (Ir); observer alone: %s x (ns), %s x (Ir)  %s" % (
        f(r["ns"], "%.2f"), f(r["ir"], "%.2f"), f(r["observer_only_ns"], "%.1f"),
        f(r["observer_only_ir"], "%.1f"), T))
    cv = c.get("codec_vs_cantools") or {}
    L.append("   gyrod's codec / cantools-generated code: %s x (ns), %s x (Ir); cantools "
             "neither rounds, saturates nor counts  %s" % (
                 f(cv.get("ns"), "%.2f"), f(cv.get("ir"), "%.2f"), T))
    if c.get("cycle_within_target") is not None:
        L.append("   whole cycle %s ns: %s the %.0f ns target  %s" % (
            f(s.get("gyrod:1", {}).get("ns_median")),
            "within" if c["cycle_within_target"] else "ABOVE", c["cycle_target_ns"], T))
    ag = c.get("baseline_agreement")
    if ag:
        L.append("   baseline %s gyrod's observer: %.1e (x1), %.1e (x2), %.1e (x3) relative, "
                 "bound %s" % ("agrees with" if c.get("baseline_valid") else
                               "DISAGREES with (ratios INVALID)",
                               ag["rel_err_x1"], ag["rel_err_x2"], ag["rel_err_x3"],
                               f(ag.get("max"), "%.0e")))
    if c.get("top_functions_gyrod_cycle"):
        L.append("   where gyrod's cycle goes (callgrind self Ir): " + ", ".join(
            "%s %.0f%%" % (t["function"], 100 * t["share"]) for t in c["top_functions_gyrod_cycle"][:6]))
    for m in c["missing"]:
        L.append("   MISSING: " + m)
    L.append("")

    t = rep["loop_timing"]
    L.append("2. Wake-up lateness at 1 kHz, us   [%s]" % t["env"])
    T = tag(t["env"])
    L.append("   %-26s %9s %9s %9s %9s %8s" % ("", "p50", "p99", "p99.9", "max", "samples"))
    for pol in ("other", "fifo"):
        e = t.get(pol, {})
        for who in ("gyrod", "cyclictest"):
            v = e.get(who)
            L.append("   %-26s %9s %9s %9s %9s %8s  %s" % (
                "%s %s" % (who, e.get("policy", pol)),
                *(f(v and v[k], "%.0f") for k in ("p50", "p99", "p999", "max")),
                f(v and v["count"], "%d"), T))
        rr = e.get("ratio_gyrod_over_cyclictest")
        if rr:
            L.append("   %-26s %9s %9s %9s %9s %8s  %s" % (
                "  ratio gyrod/cyclictest", *(f(rr[k], "%.2f") for k in ("p50", "p99", "p999", "max")),
                "", T))
    for m in t["missing"]:
        L.append("   MISSING: " + m)
    L.append("")

    la = rep["latency"]
    L.append("3. SENSOR_0 -> COMMAND latency (kernel rx timestamps), us   [%s]" % la["env"])
    T = tag(la["env"])
    L.append("   %-26s %8s %8s %8s %8s %8s %8s" % ("", "p50", "p90", "p99", "p99.9", "max", "samples"))
    for mode in ("sync", "timer"):
        e = la.get(mode, {})
        for who, name in (("gyrod", "gyrod --mode " + mode), ("minimal_reply", "  canreply (minimal)")):
            v = e.get(who)
            L.append("   %-26s %8s %8s %8s %8s %8s %8s  %s" % (
                name, *(f(v and v[k], "%.0f") for k in ("p50", "p90", "p99", "p999", "max")),
                f(v and v["samples"], "%d"), T))
        rr = e.get("ratio_gyrod_over_minimal")
        if rr:
            L.append("   %-26s %8s %8s %8s %8s %8s %8s  %s" % (
                "  ratio gyrod/minimal", *(f(rr[k], "%.2f") for k in ("p50", "p90", "p99", "p999", "max")),
                "", T))
    for m in la["missing"]:
        L.append("   MISSING: " + m)
    L.append("")

    b = rep["bus_load"]
    L.append("4. CAN bus load at 1 kHz, worst case, every frame on the bus (protocol %s), "
             "nominal 1 Mbit/s   [%s]" % (b.get("protocol_version"), b["env"]))
    T = tag(b["env"])
    L.append("   %-30s %5s %9s %10s %7s %8s" % ("", "data", "bits/cyc", "us/cycle", "load",
                                             "verdict"))
    for sc in b["scenarios"]:
        L.append("   %-30s %5s %9.1f %10.1f %6.1f%% %8s  %s" % (
            BUS_SHORT.get(sc["name"], sc["name"]), "%gM" % (sc["data_bps"] / 1e6),
            sc["bits_per_cycle"], sc["time_us_per_cycle"], 100 * sc["load"], sc["verdict"], T))
    if b.get("warn_above") is not None:
        L.append("   gyrod warns above %.0f%%, refuses above %.0f%% (gyr_loop_bus_load, as "
                 "--check-config)" % (100 * b["warn_above"], 100 * b["refuse_above"]))
    L.append("")

    sc = rep["scale"]
    L.append("5. Scale: cost per cycle vs channels   [%s]" % sc["env"])
    T = tag(sc["env"])
    L.append("   %-9s %10s %8s %10s %6s | %10s %8s %10s %6s" % (
        "channels", "gyrod ns", "x vs 3", "Ir", "x", "RK4 ns", "x vs 3", "Ir", "x"))
    for row in sc["rows"]:
        L.append("   %-9d %10s %8s %10s %6s | %10s %8s %10s %6s  %s" % (
            row["channels"], f(row["gyrod_ns"]), f(row.get("gyrod_ns_vs_3ch"), "%.2f"),
            f(row["gyrod_ir"], "%.0f"), f(row.get("gyrod_ir_vs_3ch"), "%.2f"),
            f(row["baseline_ns"]), f(row.get("baseline_ns_vs_3ch"), "%.2f"),
            f(row["baseline_ir"], "%.0f"), f(row.get("baseline_ir_vs_3ch"), "%.2f"), T))
    L.append("")
    ph = rep.get("bench_phases_s") or {}
    if ph:
        L.append("bench phases, s: " + ", ".join("%s %s" % kv for kv in ph.items()))
    L.append("environments: native = %s, %s cpus, kernel %s; guest = %s, kernel %s, %s cpus" % (
        rep["environments"]["native"].get("cpu_model", "?"),
        rep["environments"]["native"].get("cpus", "?"),
        rep["environments"]["native"].get("kernel", "?"),
        rep["loop_timing"]["env"], (rep["environments"]["guest"] or {}).get("kernel", "?"),
        (rep["environments"]["guest"] or {}).get("cpus", "?")))
    return "\n".join(L)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/bench"
    nenv = load(os.path.join(out, "native", "env.json")) or {}
    genv = load(os.path.join(out, "guest", "env.json"))
    native, guest = native_env_name(nenv), guest_env_name(genv)
    comp = compute_section(out, native)
    rep = {
        "generated": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "note": "figures are reports, never assertions; each section names its environment",
        "environments": {"native": dict(nenv, name=native),
                         "guest": dict(genv, name=guest) if genv else None},
        "compute": comp,
        "loop_timing": timing_section(out, guest),
        "latency": latency_section(out, guest),
        "bus_load": bus_section(out),
        "scale": scale_section(comp),
        "bench_phases_s": load(os.path.join(out, "phases.json")),
    }
    text = table(rep)
    rep["table"] = text.split("\n")
    with open(os.path.join(out, "bench.json"), "w") as fh:
        json.dump(rep, fh, indent=1)
        fh.write("\n")
    print(text)
    print("\nwritten: %s" % os.path.join(out, "bench.json"))


if __name__ == "__main__":
    main()
