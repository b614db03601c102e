#!/usr/bin/env python3
"""The checks of the vcan integration tests (tests/vcan/guest_*.sh), in one
module: each test runs one of them on the summaries, truth CSVs and logs its
programs left, as

    "$PY" tests/vcan/summary.py CHECK ARGS...

The check prints its "result: ..." line(s) (run-all.sh collects them) and
exits 0 when what it asserts holds, else 1.  `summary.py get FILE KEY...`
prints one value of a JSON file (a summary's "cycles", ...).  The
arguments are the test's: argv[0] is the check's name, argv[1:] what the
test passes, as the embedded scripts these checks were had them.
"""
import sys


def load(path):
    """A JSON file (a summary)."""
    import json
    with open(path) as f:
        return json.load(f)


def check_get(argv):
    """get FILE KEY...: one value of a JSON file, for a shell variable."""
    v = load(argv[1])
    for k in argv[2:]:
        v = v[int(k)] if isinstance(v, list) else v[k]
    print(v)


def check_babble(argv):
    """tests/vcan/guest_babble.sh (was embedded there)."""
    import csv, json, sys
    s = json.load(open(argv[1]))
    rows = list(csv.DictReader(open(argv[2])))
    t = [float(r["t"]) for r in rows]
    g = [max(abs(float(r["gamma%d" % j])) for j in range(3)) for r in rows]
    peak = max(g)
    end = t[-1]
    peak_last = max(x for x, tt in zip(g, t) if tt >= end - 0.5)
    peak_babble = max(x for x, tt in zip(g, t) if 1.0 <= tt <= 7.0)
    sv, rx = s["supervisor"], s["rx"]
    print("result: babble: %.1f Hz achieved, %d samples, rejected: %d gated, %d distrusted, "
          "%d bad value, %d bad length, %d repeat; %d jumps; untrusted ticks %s; %d supervisor "
          "trips; plant peak gamma %.5f rad over the run (open loop 0.01588), %.5f while "
          "babbling, %.5f in the last 0.5 s" % (
              s["rate_hz"], rx["samples"], sv["rx_gated"], sv["rx_distrusted"], rx["bad_value"],
              rx["bad_len"], rx["seq_repeat"], rx["seq_jump"], sv["untrusted_ticks"], sv["trips"],
              peak, peak_babble, peak_last))
    ok = (peak < 0.01588 and min(sv["untrusted_ticks"]) > 0 and peak_last < 0.01588 / 2
          and len(rows) > 5000)
    sys.exit(0 if ok else 1)


def rate_err_rms(truth_csv, cycle_csv, columns=("rate.rate",), skip_ticks=500):
    """gyrod's published rates against gyrosim's true body rates, tick by
    tick: for each column prefix (GYROD_CYCLE's "rate.rate", the compensated
    rate, or "rate.rate_uncorrected", k_d i / H_nom), the rms over the
    ticks >= skip_ticks that both files hold, per axis; and that count.
    A fresh gyrod's tick k is gyrosim's tick k (lockstep, 1 kHz)."""
    import csv, math
    truth = {int(round(float(r["t"]) * 1000)): r for r in csv.DictReader(open(truth_csv))}
    err = {c: [[], [], []] for c in columns}
    for r in csv.DictReader(open(cycle_csv)):
        k = int(r["tick"])
        if k < skip_ticks or k not in truth:
            continue
        for c in columns:
            for a in range(3):
                err[c][a].append(float(r["%s%d" % (c, a)]) - float(truth[k]["w%d" % a]))
    n = len(err[columns[0]][0])
    if n == 0:
        raise SystemExit("rate_err_rms: no tick of %s in %s" % (cycle_csv, truth_csv))
    return {c: [math.sqrt(sum(e * e for e in ea) / n) for ea in err[c]] for c in columns}, n


def check_comp(argv):
    """tests/vcan/guest_comp.sh (was embedded there)."""
    import json, sys
    run = argv[1]
    names = ["xi", "eta", "zeta"]
    ok = True
    for sd in argv[2:]:
        sc = sd.split(":")[0]
        res = {}
        for mode in ("none", "algorithmic"):
            rms, n = rate_err_rms("%s/truth_%s_%s.csv" % (run, sc, mode),
                                  "%s/cycle_%s_%s.csv" % (run, sc, mode))
            res[mode] = rms["rate.rate"]
            res[mode + "_n"] = n
        off = json.load(open("%s/offline_%s.json" % (run, sc)))["scenarios"][0]["axes"]
        for a in range(3):
            r = res["none"][a] / res["algorithmic"][a]
            o = off[a]["ratio_rms"]["control_algorithmic"]
            print("result: %-9s %-4s vcan rate error rms %.3e -> %.3e (%.2fx); offline %.3e -> %.3e "
                  "(%.2fx); vcan/offline %.4f" % (
                      sc, names[a], res["none"][a], res["algorithmic"][a], r,
                      off[a]["rate_err_control"]["rms"], off[a]["rate_err_algorithmic"]["rms"], o,
                      r / o))
            ok = ok and abs(r / o - 1.0) <= 0.02 and r >= 1.5
        print("result: %-9s %d and %d ticks compared (t >= 0.5 s)" % (
            sc, res["none_n"], res["algorithmic_n"]))
    sys.exit(0 if ok else 1)


def check_daemon_notify(argv):
    """tests/vcan/guest_daemon.sh (was embedded there)."""
    import socket, sys
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(argv[1])
    with open(argv[2], "w", buffering=1) as log:
        while True:
            msg = s.recv(4096).decode()
            log.write(msg.replace("\n", " | ") + "\n")
            if msg.startswith("STOPPING=1"):
                break


def check_daemon(argv):
    """tests/vcan/guest_daemon.sh (was embedded there)."""
    import json, sys
    s = json.load(open(argv[1]))
    err = open(argv[2]).read()
    note = open(argv[3]).read().splitlines()
    conf, badline = argv[4], argv[5]
    kinds = lambda k: sum(1 for l in note if l.startswith(k) or (" | " + k) in l)
    checks = [
        ("one reload applied", s["reload"]["applied"] == 1),
        ("two reloads refused", s["reload"]["refused"] == 2),
        ("refusal names FILE:LINE and the reason",
         "%s:%s: T: -1 is out of range" % (conf, badline) in err),
        ("rate change refused as needing a restart", "rate_hz changed: that needs a restart" in err),
        ("READY=1 sent", kinds("READY=1") >= 1),
        ("STATUS= sent", kinds("STATUS=") >= 1),
        ("WATCHDOG=1 kicked (>= 20 in ~6 s)", kinds("WATCHDOG=1") >= 20),
        ("RELOADING=1 per SIGHUP", kinds("RELOADING=1") == 3),
        ("STOPPING=1 at the end", kinds("STOPPING=1") == 1),
        ("the loop kept running", s["cycles"] > 1000 and s["rx"]["samples"] > 1000),
    ]
    for name, ok in checks:
        print(("ok:   " if ok else "FAIL: ") + name)
    print("result: daemon: reloads applied %d refused %d; notify READY %d STATUS %d WATCHDOG %d "
          "RELOADING %d STOPPING %d; %d cycles, %d samples"
          % (s["reload"]["applied"], s["reload"]["refused"], kinds("READY=1"), kinds("STATUS="),
             kinds("WATCHDOG=1"), kinds("RELOADING=1"), kinds("STOPPING=1"), s["cycles"],
             s["rx"]["samples"]))
    sys.exit(0 if all(ok for _, ok in checks) else 1)


def check_faults(argv):
    """tests/vcan/guest_faults.sh (was embedded there)."""
    import csv, json, re, sys
    s = json.load(open(argv[1]))
    err = open(argv[2]).read()
    hrows = list(csv.DictReader(open(argv[3])))
    h = {k: int(v) for k, v in hrows[-1].items()} if hrows else {}
    rx, link, ch = s["rx"], s["link"], s["channels"]
    down = re.findall(r"is down.*so far: (\d+)", err)
    back = re.findall(r"is back after ([0-9.]+) s \(samples accepted so far: (\d+)\)", err)
    after = int(back[0][1]) if back else 0
    reopen = re.findall(r"re-created; socket reopened \(samples accepted so far: (\d+)\)", err)
    after = (int(reopen[-1]) if reopen else rx["samples"]) - after
    after_reopen = rx["samples"] - int(reopen[-1]) if reopen else 0
    checks = [
        ("bad_len == 7 (5 short SENSOR_0 + 2 short SYNC)", rx["bad_len"] == 7),
        ("bad_value == 3 (gamma 0.6 rad)", rx["bad_value"] == 3),
        ("seq_repeat >= 1 (repeated counter)", rx["seq_repeat"] >= 1),
        ("link down_events >= 1", link["down_events"] >= 1),
        ("link recoveries >= 1", link["recoveries"] >= 1),
        ("link is up at the end", not link["down"]),
        ("the outage was logged", len(down) >= 1 and len(back) >= 1),
        ("sends refused while down (tx netdown > 0)", s["tx"]["netdown"] + rx["netdown"] > 0),
        ("every channel went dead (zero current) in the outage", all(c["dead_ticks"] > 0 for c in ch)),
        ("every observer restarted after it", all(c["observer_restarts"] >= 1 for c in ch)),
        ("samples accepted again after up", after > 100),
        ("socket reopened on the re-created interface", link["reopens"] >= 1 and len(reopen) >= 1),
        ("the 3 frames sent after it accepted", after_reopen == 3),
        ("GYROD_HEALTH logged", len(hrows) > 10),
        ("health link counters = summary (down %s, recovered %s, reopens %s, up %s)" % (
            h.get("link_down_events"), h.get("link_recoveries"), h.get("link_reopens"),
            h.get("link_up")),
         h.get("link_down_events") == link["down_events"] and
         h.get("link_recoveries") == link["recoveries"] and
         h.get("link_reopens") == link["reopens"] and h.get("link_up") == 1),
        ("health tx_netdown / rx_netdown = summary (%s / %s)" % (h.get("tx_netdown"),
                                                                 h.get("rx_netdown")),
         h.get("tx_netdown") == s["tx"]["netdown"] and h.get("rx_netdown") == rx["netdown"]),
        ("health rejections = summary (bad_len %s, bad_value %s)" % (h.get("rx_bad_len"),
                                                                     h.get("rx_bad_value")),
         h.get("rx_bad_len") == rx["bad_len"] and h.get("rx_bad_value") == rx["bad_value"]),
        ("health link_down_us within 0.1 s of the summary's down_s (%s us)" % h.get("link_down_us"),
         abs(h.get("link_down_us", -1e9) * 1e-6 - link["down_s"]) < 0.1),
    ]
    for name, ok in checks:
        print(("ok:   " if ok else "FAIL: ") + name)
    print("result: faults: bad_len %d, bad_value %d, seq_repeat %d, seq_jump %d, link down %d / "
          "recovered %d (%.2f s down, %d checks), tx netdown %d, rx netdown %d, dead ticks %s, "
          "observer restarts %s, samples after up %d of %d; re-created interface: %d reopen(s), "
          "%d samples after"
          % (rx["bad_len"], rx["bad_value"], rx["seq_repeat"], rx["seq_jump"], link["down_events"],
             link["recoveries"], link["down_s"], link["down_checks"], s["tx"]["netdown"],
             rx["netdown"], [c["dead_ticks"] for c in ch], [c["observer_restarts"] for c in ch],
             after, rx["samples"], link["reopens"], after_reopen))
    sys.exit(0 if all(ok for _, ok in checks) else 1)


def check_identify(argv):
    """tests/vcan/guest_identify.sh: OUT [PLANT_JSON]. The ratios identify
    fitted from the log against the plant's; the design it says it took
    from the log's GYROD_CONFIG; per model (fitted, matched = the plant,
    nominal; each a fresh gyrod reloaded before its first flight): the peak
    |gamma| after the 0.6 s step, and the compensation ratio per axis
    (control / algorithmic rate-error rms against gyrosim's truth, t >=
    0.5 s) over vcan and offline (gyroctl evaluate, the same plant, models
    and seed); the peak |gamma| of the gyrod that logged, reloaded with the
    fitted model.  Asserted: every ratio within 1 % of the plant's, and
    with the fitted model (both gyrods) the peak |gamma| and the vcan and
    offline compensation ratios within 5 % of the matched model's."""
    import csv, json, sys
    out = argv[1]
    plant = json.load(open(out + "/plant.json"))
    fit = json.load(open(out + "/identify.json"))
    models = ("fitted", "matched", "nominal")
    names = ["xi", "eta", "zeta"]
    worst, lines = 0.0, []
    for c in fit["channels"]:
        j = c["channel"]
        J = plant["J"][j]
        true = {"n_J": plant["n"][j] / J, "m_J": plant["m"][j] / J,
                "chi_J": plant["chi"][j] / J, "M_J": 0.12 / J}
        err = {k: c[k]["value"] / v - 1 for k, v in true.items()}
        worst = max(worst, max(abs(e) for e in err.values()))
        lines.append("ch%d " % j + " ".join("%s %+.2f%%" % (k, 100 * e) for k, e in err.items()))

    def peak(name):
        p = [0.0, 0.0, 0.0]
        for r in csv.DictReader(open("%s/truth_%s.csv" % (out, name))):
            if float(r["t"]) >= 0.6:
                for j in range(3):
                    p[j] = max(p[j], abs(float(r["gamma%d" % j])))
        return p

    pk = {w: peak("comp_" + w) for w in models}
    pk["reloaded"] = peak("reloaded")
    rel = {w: [a / b - 1 for a, b in zip(pk[w], pk["matched"])]
           for w in ("reloaded", "fitted", "nominal")}
    sims = ["ident", "reloaded"] + ["comp_" + w for w in models]
    timeouts = sum(load("%s/sim_%s.json" % (out, w))["command_timeouts"] for w in sims)
    des = fit["design"]
    print("result: identify from %d of %d cycles (%d runs), the design from the %s (%s): %s; "
          "worst |error| %.2f %%" % (fit["ticks_fitted"], fit["cycles"], fit["runs"],
                                     des["from"], des.get("source", ""), "; ".join(lines),
                                     100 * worst))
    print("result: peak |gamma| after the step vs the matched model: fitted %s (the logging "
          "gyrod reloaded: %s), nominal %s; command timeouts %d" % (
              " ".join("%+.2f%%" % (100 * r) for r in rel["fitted"]),
              " ".join("%+.2f%%" % (100 * r) for r in rel["reloaded"]),
              " ".join("%+.2f%%" % (100 * r) for r in rel["nominal"]), timeouts))
    comp, off, nt = {}, {}, {}
    for w in models:
        rms, nt[w] = rate_err_rms("%s/truth_comp_%s.csv" % (out, w),
                                  "%s/cycle_comp_%s.csv" % (out, w),
                                  ("rate.rate_uncorrected", "rate.rate"))
        comp[w] = [u / a for u, a in zip(rms["rate.rate_uncorrected"], rms["rate.rate"])]
        ax = load("%s/offline_%s.json" % (out, w))["scenarios"][0]["axes"]
        off[w] = [ax[a]["ratio_rms"]["control_algorithmic"] for a in range(3)]
        print("result: compensation ratio (control / algorithmic rms), %-7s model: vcan %s; "
              "offline %s; vcan/offline %s (%d ticks)" % (
                  w, " ".join("%s %.3f" % (names[a], comp[w][a]) for a in range(3)),
                  " ".join("%.3f" % x for x in off[w]),
                  " ".join("%.4f" % (x / y) for x, y in zip(comp[w], off[w])), nt[w]))
    crel = {w: [a / b - 1 for a, b in zip(comp[w], comp["matched"])] for w in models}
    orel = {w: [a / b - 1 for a, b in zip(off[w], off["matched"])] for w in models}
    print("result: compensation ratio vs the matched model: vcan fitted %s, nominal %s; "
          "offline fitted %s, nominal %s" % tuple(
              " ".join("%+.2f%%" % (100 * r) for r in x)
              for x in (crel["fitted"], crel["nominal"], orel["fitted"], orel["nominal"])))
    ok = (worst <= 0.01 and des["from"] == "log"
          and all(abs(r) <= 0.05 for r in rel["fitted"] + rel["reloaded"] + crel["fitted"]
                  + orel["fitted"])
          and min(nt.values()) >= 1000)
    sys.exit(0 if ok else 1)


def check_lcm_log(argv):
    """tests/vcan/guest_lcm_log.sh (was embedded there)."""
    import csv, json, sys
    g = json.load(open(argv[1]))
    rows = list(csv.DictReader(open(argv[2])))
    rep = json.load(open(argv[3]))["replay"]
    # null: a NaN against a number, an infinite difference
    rep = {k: float("inf") if v is None else v for k, v in rep.items()}
    c = g["lcm"]["GYROD_CYCLE"]
    ticks = len({int(r["tick"]) for r in rows})
    frac = ticks / g["cycles"]
    # gyrod's last cycle, as logged (if lcm-logger kept it) against gyrod's own report
    last = [r for r in rows if int(r["tick"]) == g["last_tick"]]
    d = (max(abs(float(last[0]["observer.x3_est%d" % j]) - g["channels"][j]["x3_est"])
             for j in range(3)) if last else 0.0)
    print("result: GYROD_CYCLE: %d cycles, %d pushed, %d published, %d dropped in the ring, "
          "%d logged (%.4f); log2csv of the last cycle vs gyrod: %s; replay: %d ticks compared, "
          "max |d| %.1e (x3 %.1e, rate %.1e), %d resyncs over %d missing ticks%s" % (
              g["cycles"], c["pushed"], c["published"], c["dropped"], ticks, frac,
              "%.1e" % d if last else "not in the log",
              rep["compared"], rep["max_diff_gamma"], rep["max_diff_x3"], rep["max_diff_rate"],
              rep["resyncs"],
              rep["gap_ticks"],
              "" if rep["first_diff_tick"] < 0 else
              "; first difference at tick %d (logged ch_flags %s)" % (
                  rep["first_diff_tick"], rep["first_diff_flags"])))
    exact = all(rep[k] == 0 for k in ("max_diff_gamma", "max_diff_gammadot", "max_diff_x3",
                                      "max_diff_current", "max_diff_rate", "max_diff_accel"))
    ok = (c["pushed"] == g["cycles"] and c["published"] == c["pushed"] and c["dropped"] == 0
          and frac > 0.5 and d < 1e-8 and rep["compared"] >= 0.5 * g["cycles"]
          # exact replay is asserted on a gapless log; across gaps the replay
          # restarts from the logged state and the figure is reported
          and (rep["resyncs"] > 0 or exact))
    sys.exit(0 if ok else 1)


def check_lcm_spy(argv):
    """tests/vcan/guest_lcm_spy.sh (was embedded there)."""
    import sys
    rows = {}
    for line in open(argv[1]):
        if line.startswith("row: "):
            f = line[5:].rstrip("\n").split("\t")
            rows[f[0]] = f
    want = {"GYROD_CYCLE": "cycle_batch_t", "GYROD_RAW": "raw_t", "GYROD_OBSERVER": "observer_t",
            "GYROD_COMMAND": "command_t", "GYROD_RATE": "rate_t", "GYROD_TIMING": "timing_t",
            "GYROD_HEALTH": "health_t", "GYROSIM_TRUTH": "truth_t"}
    bad = []
    for ch, ty in want.items():
        r = rows.get(ch)
        # columns: Channel, Type, Num Msgs, Hz, 1/Hz, Jitter, Bandwidth, Undecodable
        if not r or r[1] != ty or int(r[2]) < 5 or int(r[7]) != 0:
            bad.append((ch, r))
    print("result: lcm-spy decoded %d of %d channels live (%s)%s" % (
        len(want) - len(bad), len(want),
        ", ".join("%s %s msgs" % (c, rows[c][2]) for c in want if c in rows),
        "" if not bad else "; missing or undecodable: %s" % bad))
    sys.exit(1 if bad else 0)


def check_flight_log_spy(argv):
    """tests/vcan/guest_flight_log_spy.sh: lcm-spy's table (probe.txt) after
    lcm-logplayer played gyrod's own log, against the log's own listing
    (gyroctl log2csv LOG: channel,messages,type).  Every channel of the log
    is in lcm-spy, with the type gyroctl read from the log's fingerprints
    (lcm-spy resolves it from the types jar), messages > 0, nothing
    undecodable; GYROD_CONFIG as often as the log holds it (2: the start and
    one reload)."""
    import csv, sys
    rows = {}
    for line in open(argv[1]):
        if line.startswith("row: "):
            f = line[5:].rstrip("\n").split("\t")
            rows[f[0]] = f
    logged = {r["channel"]: r for r in csv.DictReader(open(argv[2]))}
    bad = []
    for ch, lr in logged.items():
        r = rows.get(ch)
        # columns: Channel, Type, Num Msgs, Hz, 1/Hz, Jitter, Bandwidth, Undecodable
        if not r or r[1] != lr["type"] or int(r[2]) < 1 or int(r[7]) != 0:
            bad.append((ch, r))
    extra = sorted(set(rows) - set(logged))
    nconf = int(logged.get("GYROD_CONFIG", {}).get("messages", 0))
    sconf = int(rows["GYROD_CONFIG"][2]) if "GYROD_CONFIG" in rows else 0
    print("result: lcm-spy decoded %d of %d channels of gyrod's own log played by lcm-logplayer "
          "(spy/log messages: %s)%s%s" % (
              len(logged) - len(bad), len(logged),
              ", ".join("%s %s/%s %s" % (c, rows[c][2] if c in rows else 0, logged[c]["messages"],
                                         rows[c][1] if c in rows else "-") for c in logged),
              "" if not bad else "; missing, untyped or undecodable: %s" % bad,
              "" if not extra else "; channels not in the log: %s" % extra))
    ok = (not bad and not extra and "GYROD_CYCLE" in logged and nconf >= 2 and sconf == nconf)
    if nconf < 2 or sconf != nconf:
        print("FAILED: GYROD_CONFIG: %d in the log (want 2: start and reload), %d in lcm-spy" % (
            nconf, sconf))
    sys.exit(0 if ok else 1)


def check_schedule(argv):
    """schedule CYCLE_CSV OUT_TXT: the periods at which gyrod stepped, on
    the plant's clock, from its own log's GYROD_CYCLE (gyroctl log2csv):
    a step with a fresh sample at that sample's tick (gyrosim counts its
    ticks from 0 and starts after gyrod; the 8-bit counter is unwrapped to
    the tick nearest to the periods gyrod's clock counted since the step
    before), one without at the periods after the step before.  For
    gyroctl simulate --schedule."""
    import csv
    rows = list(csv.DictReader(open(argv[1])))
    fresh = lambda r: r["raw.fresh0"] not in ("0", "")
    i0 = next(i for i, r in enumerate(rows) if fresh(r))
    t = int(rows[i0]["raw.counter0"])
    if t >= 128:
        # a first sample this late cannot be placed by an 8-bit counter
        print("schedule: the first step's sample has counter %d: too late to place "
              "on the plant's clock" % t)
        return 1
    ticks, cnt = [t], t
    for r in rows[i0 + 1:]:
        guess = t + int(r["raw.periods"])
        if fresh(r):
            c = int(r["raw.counter0"])
            d = (c - cnt) % 256
            cand = t + d + 256 * round((guess - t - d) / 256.0)
            cnt = c
            t = max(t + 1, cand)
        else:
            t = guess
        ticks.append(t)
    with open(argv[2], "w") as f:
        f.write("\n".join(map(str, ticks)) + "\n")
    print("schedule: %d steps from tick %d, %.2f periods a step" % (
        len(ticks), ticks[0], (ticks[-1] - ticks[0]) / max(len(ticks) - 1, 1)))
    return 0


def check_loaded_loop(argv):
    """loaded_loop GYROD_JSON TRUTH_CSV SIM_JSON BLIND_JSON: the plant's
    peak (gyrosim's truth, every tick) beside gyroctl simulate on the
    schedule gyrod really kept (SIM_JSON, gyrod's observer; BLIND_JSON the
    same with --blind-coast, the earlier rule).  Asserted: no worse than no control at all;
    reported: whether it is within half the open loop's (issue 11's bound,
    which a loop stalled through the first swing cannot meet) and its ratio
    to the offline run of the same schedule (which has no stalled plant:
    the guest's samples can be older than the step)."""
    import csv, json, os, sys
    s = json.load(open(argv[1]))
    rows = list(csv.DictReader(open(argv[2])))
    sim, blind = json.load(open(argv[3])), json.load(open(argv[4]))
    peak = max(abs(float(r["gamma%d" % j])) for r in rows for j in range(3))
    ol = sim["peak_gamma_ol"]
    sv = s["supervisor"]
    zero = sum(1 for r in rows if all(float(r["I%d" % j]) == 0.0 for j in range(3)))
    ok = s["cycles"] > 200 and len(rows) > 3000 and peak <= ol
    print("result: loaded timer mode (%s busy loops): %.1f Hz achieved of 1000 (%.2f periods a step), %d cycles, "
          "%d periods coasted, stride_max %d, %d supervisor trips, %d safe ticks, %d ticks at 0 A" % (
              os.environ.get("GYR_BUSY_LOOPS", "2"), s["rate_hz"], 1000.0 / max(s["rate_hz"], 1e-9),
              s["cycles"], sv["periods_skipped"],
              sv["stride_max"], sv["trips"], sv["safe_ticks"], zero))
    print("result: loaded timer mode: plant peak gamma %.5f rad over %d ticks (open loop %.5f: %s); "
          "half the open loop's %s; gyroctl simulate on the same schedule (%d steps, %.2f periods "
          "a step) %.5f (guest %.3fx), with --blind-coast %.5f" % (
              peak, len(rows), ol, "no worse" if peak <= ol else "WORSE", "met" if peak <= 0.5 * ol
              else "not met", sim["schedule_steps"], sim["periods_per_cycle"], sim["peak_gamma"],
              peak / sim["peak_gamma"], blind["peak_gamma"]))
    sys.exit(0 if ok else 1)


def check_outage(argv):
    """tests/vcan/guest_outage.sh (was embedded there)."""
    import csv, json, math, sys
    run = argv[1]
    res = {}
    for d in (20, 50, 200):
        for tau in (1, 0):
            name = "d%d_tau%d" % (d, tau)
            s = json.load(open("%s/%s.json" % (run, name)))
            truth = {int(round(float(r["t"]) * 1000)): r
                     for r in csv.DictReader(open("%s/truth_%s.csv" % (run, name)))}
            k0, k1 = 1500 + d, 1500 + d + 1000
            peak = max(abs(float(truth[k]["gamma2"])) for k in range(k0, k1) if k in truth)
            err = [[], [], []]
            for r in csv.DictReader(open("%s/cycle_%s.csv" % (run, name))):
                k = int(r["tick"])
                if k0 <= k < k1 and k in truth:
                    for a in range(3):
                        err[a].append(float(r["rate.rate%d" % a]) - float(truth[k]["w%d" % a]))
            rms = [math.sqrt(sum(e * e for e in ea) / len(ea)) if ea else float("nan")
                   for ea in err]
            ch = s["channels"][2]
            res[(d, tau)] = (peak, rms, ch["observer_restarts"], ch["dead_ticks"], len(err[0]))
    ok = True
    for d in (20, 50, 200):
        k, z = res[(d, 1)], res[(d, 0)]
        print("result: outage %3d ticks: restarts %d, dead %d; peak |gamma2| after: X3 kept %.5f, "
              "from zero %.5f rad (%.2fx); rate error rms xi/eta/zeta: X3 kept %.3e %.3e %.3e, "
              "from zero %.3e %.3e %.3e rad/s (%d ticks)" % (
                  d, k[2], k[3], k[0], z[0], z[0] / k[0], k[1][0], k[1][1], k[1][2],
                  z[1][0], z[1][1], z[1][2], k[4]))
        if k[2] > 0:
            ok = ok and k[0] <= z[0]
        ok = ok and k[4] > 900 and z[4] > 900
    sys.exit(0 if ok else 1)


def check_sim_faults(argv):
    """tests/vcan/guest_sim_faults.sh (was embedded there)."""
    import csv, json, os, sys
    out = argv[1]
    cfg = json.load(open(os.path.join(out, "config.json")))["loop"]
    period_ns = round(1e9 / 1000.0)
    # gyr_loop: a channel without a new sample predicts (stale) while its last
    # sample is at most hold_max_s old, then it is dead: m missing ticks in a row
    # are stale up to H, where age = m periods (sync mode: logical time, in ns).
    H = 0
    while float((H + 1) * period_ns) * 1e-9 <= cfg["hold_max_s"]:
        H += 1
    checks, results = [], []

    def load(name):
        g = json.load(open(os.path.join(out, name + ".gyrod.json")))
        s = json.load(open(os.path.join(out, name + ".sim.json")))
        # gyrod cycles once per SYNC it sees: the ticks after tick 0, plus the
        # tick-0 SYNCs of the start-up handshake it saw (normally 1; each further
        # one repeats counter 0: a seq_repeat and a stale tick on every channel)
        extra = g["cycles"] - (s["ticks"] - 1) - 1
        check("%s: gyrosim ok, gyrod saw every tick (handshake repeats seen: %d)" % (name, extra),
              s["status"] == "ok" and s["ticks"] == 400 and extra >= 0)
        return g, s, max(extra, 0)

    def check(what, ok):
        checks.append((what, bool(ok)))

    def fault(s, i):
        return s["faults"][i]

    def truth(name):
        with open(os.path.join(out, name + ".truth.csv")) as f:
            return list(csv.DictReader(f))

    def rejected(g):
        rx = g["rx"]
        return {k: rx[k] for k in ("bad_len", "bad_format", "bad_value", "unknown_id", "seq_repeat",
                                   "seq_jump")}

    # --- drop ---------------------------------------------------------------
    g, s, x = load("drop")
    f0, f1 = fault(s, 0), fault(s, 1)
    ch, rx = g["channels"], g["rx"]
    check("drop: 1/4 dropped 50 of 200 frames in 50 gaps", f0["frames"] == 50 and f0["runs"] == 50)
    check("drop: 10%% dropped some frames, gaps <= %d ticks" % H,
          0 < f1["frames"] < 200 and f1["longest_run"] <= H)
    check("drop: seq_jump == gaps (%d)" % (f0["runs"] + f1["runs"]),
          rx["seq_jump"] == f0["runs"] + f1["runs"])
    check("drop: stale ticks == dropped frames per channel",
          ch[0]["stale_ticks"] == f0["frames"] + x and ch[1]["stale_ticks"] == f1["frames"] + x and
          ch[2]["stale_ticks"] == x)
    check("drop: no dead tick, no restart",
          all(c["dead_ticks"] == 0 and c["observer_restarts"] == 0 for c in ch))
    check("drop: nothing rejected", rx["bad_len"] + rx["bad_value"] + rx["bad_format"] == 0 and
          rx["seq_repeat"] == 3 * x)
    check("drop: samples == frames sent", rx["samples"] == 3 * 400 - f0["frames"] - f1["frames"])
    results.append("drop: injected ch0 %d frames (1/4, %d gaps), ch1 %d (10%%, %d gaps, longest %d); "
                   "gyrod seq_jump %d, stale %s, dead %s, samples %d"
                   % (f0["frames"], f0["runs"], f1["frames"], f1["runs"], f1["longest_run"],
                      rx["seq_jump"], [c["stale_ticks"] for c in ch], [c["dead_ticks"] for c in ch],
                      rx["samples"]))

    # --- corrupt ------------------------------------------------------------
    g, s, x = load("corrupt")
    c0, c1, c2 = fault(s, 0), fault(s, 1), fault(s, 2)
    ch, rx = g["channels"], g["rx"]
    check("corrupt: injected 5 short, 7 out-of-range, 3 FD frames",
          (c0["frames"], c1["frames"], c2["frames"]) == (5, 7, 3))
    check("corrupt: bad_len == 5 (too short)", rx["bad_len"] == c0["frames"])
    check("corrupt: bad_value == 7 (gamma -0.8388608 rad)", rx["bad_value"] == c1["frames"])
    check("corrupt: bad_format == 0 (the FD frames are not delivered to a classic socket)",
          rx["bad_format"] == 0)
    check("corrupt: one seq jump after each corrupted run", rx["seq_jump"] == 3)
    check("corrupt: stale == corrupted frames per channel",
          [c["stale_ticks"] for c in ch] == [c0["frames"] + x, c1["frames"] + x, c2["frames"] + x])
    check("corrupt: no dead tick", all(c["dead_ticks"] == 0 for c in ch))
    check("corrupt: frames received == sensor frames sent but the FD ones, + SYNCs",
          rx["frames"] == 3 * 400 - c2["frames"] + g["cycles"] + 3 * x)
    results.append("corrupt: injected len %d, value %d, fd %d; gyrod bad_len %d, bad_value %d, "
                   "bad_format %d, seq_jump %d, stale %s"
                   % (c0["frames"], c1["frames"], c2["frames"], rx["bad_len"], rx["bad_value"],
                      rx["bad_format"], rx["seq_jump"], [c["stale_ticks"] for c in ch]))

    # --- stall --------------------------------------------------------------
    g, s, x = load("stall")
    st = fault(s, 0)
    ch, rx = g["channels"], g["rx"]
    D = st["frames"]
    stale_exp, dead_exp = min(D, H), D - min(D, H)
    check("stall: 50 frames withheld", D == 50 and st["runs"] == 1)
    check("stall: ch2 stale %d ticks (hold_max_s %g s = %d periods), then dead %d"
          % (stale_exp, cfg["hold_max_s"], H, dead_exp),
          ch[2]["stale_ticks"] == stale_exp + x and ch[2]["dead_ticks"] == dead_exp)
    check("stall: one observer restart on ch2 when frames return", ch[2]["observer_restarts"] == 1)
    check("stall: one seq jump, nothing rejected", rx["seq_jump"] == 1 and
          rx["bad_len"] + rx["bad_value"] + rx["seq_repeat"] == 3 * x)
    check("stall: ch0/ch1 untouched", all(c["stale_ticks"] == x and c["dead_ticks"] == 0
                                          for c in ch[:2]))
    rows = truth("stall")
    # ch2's applied current around the stall: 0 A on exactly the dead ticks;
    # the predicted command on the stale ticks is not, nor is the command of the
    # tick the frames return (the observer restarts from the measurement, X3
    # kept: p1 gamma)
    lo, end = st["start_tick"] + H, st["start_tick"] + D
    zero = [k for k in range(st["start_tick"] - 5, end + 5) if float(rows[k]["I2"]) == 0.0]
    check("stall: command 0 A on exactly the dead ticks %d..%d, not on the restart tick %d"
          % (lo, end - 1, end), zero == list(range(lo, end)))
    # STATUS frames: ch2_flags is byte 3; bit4 NO_DATA, bit2 OBS_RESET, bit0 STALE
    flags = []
    for line in open(os.path.join(out, "stall.status.log")):
        if "#" not in line:
            continue
        data = line.split()[2].split("#")[1]
        flags.append(int(data[6:8], 16))
    nodata = sum(1 for v in flags if v & 0x10)
    reset = sum(1 for v in flags if v & 0x04)
    stale_f = sum(1 for v in flags if v & 0x01 and not v & 0x10)
    if len(flags) == g["cycles"]:
        check("stall: STATUS ch2 NO_DATA in %d frames, OBS_RESET in 1, STALE-only in %d"
              % (dead_exp, stale_exp),
              nodata == dead_exp and reset == 1 and stale_f == stale_exp + x)
    else:
        check("stall: candump caught %d of %d STATUS frames" % (len(flags), g["cycles"]), False)
    results.append("stall: injected %d silent ticks on ch2; gyrod stale %d, dead %d (command 0 A "
                   "on %d ticks: the dead ones and the restart), restarts %d, seq_jump %d; STATUS NO_DATA %d, OBS_RESET %d of %d"
                   % (D, ch[2]["stale_ticks"], ch[2]["dead_ticks"], len(zero),
                      ch[2]["observer_restarts"], rx["seq_jump"], nodata, reset, len(flags)))

    # --- stuck --------------------------------------------------------------
    g, s, x = load("stuck")
    sf, sv = fault(s, 0), fault(s, 1)
    ch, rx = g["channels"], g["rx"]
    check("stuck frame: seq_repeat == 10 repeated frames", rx["seq_repeat"] == sf["frames"] + 3 * x)
    check("stuck frame: ch0 stale for them, then one seq jump",
          ch[0]["stale_ticks"] == sf["frames"] + x and rx["seq_jump"] == 1)
    # today's behaviour, asserted so that a detection shows up here: a frozen value
    # with a counting counter is accepted as fresh data
    check("stuck value: %d frozen frames all accepted, ch1 never stale (NOT DETECTED)"
          % sv["frames"], ch[1]["stale_ticks"] == x and ch[1]["dead_ticks"] == 0 and
          rx["samples"] == 3 * 400 - sf["frames"])
    rows = truth("stuck")
    a, b = sv["start_tick"], sv["start_tick"] + sv["window_ticks"]
    dg = max(abs(float(r["gamma1"]) - float(r["gamma2"])) for r in rows)
    di = max(abs(float(r["I1"]) - float(r["I2"])) for r in rows)
    peak = max(abs(float(r["gamma2"])) for r in rows)
    peak1 = max(abs(float(r["gamma1"])) for r in rows)
    frozen = {r["gamma_meas1"] for r in rows[a:b]}
    check("stuck value: gyrosim sent one gamma value for the whole window", len(frozen) == 1)
    check("stuck value: the true gamma of ch1 left the clean ch2's", dg > 0.0)
    results.append("stuck: frame x%d -> gyrod seq_repeat %d, stale ch0 %d, seq_jump %d; value x%d "
                   "(gamma frozen at %s rad) -> accepted, stale ch1 %d, no flag; true gamma off the "
                   "clean channel by up to %.3e rad (%.0f %% of the clean peak %.3e; peak %.3e instead), "
                   "command by up to %.3e A"
                   % (sf["frames"], rx["seq_repeat"], ch[0]["stale_ticks"], rx["seq_jump"],
                      sv["frames"], frozen.pop(), ch[1]["stale_ticks"], dg, 100 * dg / peak, peak,
                      peak1, di))

    # the same frozen value with the detection on (stuck_after_s = 20 ms): each
    # frozen frame repeats the one before, so the 20th of the window is the 20th
    # repeat; it and the 80 after it are rejected; the hold (20 ms) runs from its
    # arrival: 21 ticks predicted, the other 60 dead; a restart when it moves
    g, s, x = load("stuck_on")
    sv = fault(s, 0)
    ch, rx = g["channels"], g["rx"]
    n = sv["frames"]
    check("stuck value, detection on: %d of %d frozen frames rejected (want %d)"
          % (rx["stuck"], n, n - 19), rx["stuck"] == n - 19)
    check("stuck value, detection on: ch1 predicted 21 ticks (%d), dead %d (want %d), 1 restart (%d)"
          % (ch[1]["stale_ticks"] - x, ch[1]["dead_ticks"], n - 19 - 21, ch[1]["observer_restarts"]),
          ch[1]["stale_ticks"] == 21 + x and ch[1]["dead_ticks"] == n - 19 - 21 and
          ch[1]["observer_restarts"] == 1)
    check("stuck value, detection on: the other channels untouched",
          ch[0]["dead_ticks"] == 0 and ch[2]["dead_ticks"] == 0 and ch[0]["stale_ticks"] == x)
    results.append("stuck value with stuck_after_s = 20 ms: %d frozen frames -> %d rejected, ch1 "
                   "predicted %d ticks, zero current %d ticks, %d restart"
                   % (n, rx["stuck"], ch[1]["stale_ticks"] - x, ch[1]["dead_ticks"],
                      ch[1]["observer_restarts"]))

    # --- burst --------------------------------------------------------------
    g, s, x = load("burst")
    gr, sr, xr = load("burst_ref")
    bu, dr = fault(s, 0), fault(sr, 0)
    ch, rx = g["channels"], g["rx"]
    check("burst: 100 frames in 20 bursts of 5, 80 held back",
          bu["bursts"] == 20 and bu["frames"] == 80)
    check("burst: every frame accepted, in order (no seq jump or repeat)",
          rx["samples"] == 3 * 400 and rx["seq_jump"] == 0 and rx["seq_repeat"] == 3 * x)
    check("burst: ch0 stale on the 80 ticks without a frame", ch[0]["stale_ticks"] == 80 + x)
    check("burst: the 4 older frames of each burst counted as superseded (%d)" % rx["superseded"],
          rx["superseded"] == 80)
    check("burst: the reference run dropped the same 80 frames",
          dr["frames"] == 80 and gr["rx"]["seq_jump"] == 20)
    same = open(os.path.join(out, "burst.truth.csv")).read() == \
        open(os.path.join(out, "burst_ref.truth.csv")).read()
    check("burst: the newest frame of a burst is the one used (truth == the reference run's)",
          same and x == xr)
    results.append("burst: injected %d bursts of 5 on ch0 (%d frames late); gyrod samples %d (all), "
                   "seq_jump %d, stale ch0 %d, superseded %d (samples - used: %d); trajectory "
                   "identical to dropping the 4 older frames of each: %s"
                   % (bu["bursts"], bu["frames"], rx["samples"], rx["seq_jump"],
                      ch[0]["stale_ticks"], rx["superseded"],
                      rx["samples"] - sum(g["cycles"] - c["stale_ticks"] - c["dead_ticks"]
                                          for c in ch),
                      "yes" if same else "NO"))

    results.append("run times (gyrod + gyrosim, 400 ticks each): " +
                   ", ".join(l.strip() for l in open(os.path.join(out, "times"))))
    for name, ok in checks:
        print(("ok:   " if ok else "FAIL: ") + name)
    for r in results:
        print("result: " + r)
    sys.exit(0 if all(ok for _, ok in checks) else 1)


def check_sync_loop(argv):
    """tests/vcan/guest_sync_loop.sh (was embedded there)."""
    import json, sys
    s = json.load(open(argv[1]))
    sim = json.load(open(argv[2]))
    stale = sum(c["stale_ticks"] for c in s["channels"])
    rej = s["rx"]["bad_len"] + s["rx"]["bad_value"] + s["rx"]["seq_repeat"] + s["rx"]["unknown_id"]
    print("result: gyrod sync cycles %d, stale ticks %d, rejected %d; gyrosim command timeouts %d"
          % (s["cycles"], stale, rej, sim["command_timeouts"]))
    sys.exit(0 if (s["cycles"] >= 1000 and stale == 0 and rej == 0
                   and sim["command_timeouts"] == 0) else 1)


def check_timer_loop(argv):
    """tests/vcan/guest_timer_loop.sh (was embedded there)."""
    import csv, json, sys
    s = json.load(open(argv[1]))
    rows = list(csv.DictReader(open(argv[2])))
    t = [float(r["t"]) for r in rows]
    gam = [[abs(float(r["gamma%d" % j])) for j in range(3)] for r in rows]
    peak = max(max(g) for g in gam)
    # Control is judged where the loop was in control.  An emulated guest can
    # starve gyrosim for tens of ms; gyrod then sees no samples past its hold,
    # sends 0 A (the plant gets I = 0 exactly) and restarts its observers, and
    # the plant swings until they have converged again.  Ticks within 0.2 s of
    # such an outage (0 A after the first command) are left out of the peak
    # and counted; the first swing after the step, the one open loop makes
    # 0.01588 rad, is always in.
    zero = [all(float(r["I%d" % j]) == 0.0 for j in range(3)) for r in rows]
    first = next((i for i, z in enumerate(zero) if not z), len(rows))
    outage = [i for i in range(first, len(rows)) if zero[i]]
    near = set()
    for i in outage:
        near.update(k for k in range(i, len(rows)) if t[k] - t[i] <= 0.2)
    kept = [max(g) for k, g in enumerate(gam) if k not in near]
    peak_ctl = max(kept) if kept else float("inf")
    lt = s["lateness_us"]
    print("result: timer mode: %.2f Hz achieved, %d cycles, %d overruns (%d deadlines skipped), "
          "lateness p50 %.0f p99 %.0f max %.0f us, exec p50 %.0f us; peak gamma %.5f rad in control "
          "(open loop 0.01588), %.5f over the run; %d ticks at 0 A after the first command, "
          "%d of %d ticks left out near them" % (
              s["rate_hz"], s["cycles"], s["overruns"], s["skipped"], lt["p50"], lt["p99"],
              lt["max"], s["exec_us"]["p50"], peak_ctl, peak, len(outage), len(near), len(rows)))
    # cycles + skipped deadlines account for the whole run; control lowered the
    # peak 1.5x; the loop was in control for most of the run
    ok = (s["cycles"] > 1000 and s["rate_hz"] > 500 and peak_ctl < 0.01588 / 1.5
          and len(kept) >= 0.5 * len(rows))
    sys.exit(0 if ok else 1)


def check_valgrind(argv):
    """tests/vcan/guest_valgrind.sh (was embedded there)."""
    import json, re, sys
    out, grc, src = argv[1], int(argv[2]), int(argv[3])
    ok = True
    for prog, rc in (("gyrod", grc), ("gyrosim", src)):
        vg = open("%s/%s.vg" % (out, prog)).read()
        err = re.search(r"ERROR SUMMARY: (\d+) errors", vg)
        lost = {k: int(v.replace(",", "")) for k, v in
                re.findall(r"(definitely|indirectly|possibly) lost: ([\d,]+) bytes", vg)}
        supp = re.search(r"suppressed: ([\d,]+) bytes", vg)
        n_err = int(err.group(1)) if err else -1
        print("result: %s under memcheck: exit %d, %d errors, definitely lost %d B, "
              "indirectly lost %d B (possibly %d B, suppressed %s B)" % (
                  prog, rc, n_err, lost.get("definitely", 0), lost.get("indirectly", 0),
                  lost.get("possibly", 0), supp.group(1) if supp else "0"))
        ok = (ok and rc == 0 and n_err == 0 and err is not None
              and lost.get("definitely", 0) == 0 and lost.get("indirectly", 0) == 0)
    g = json.load(open(out + "/gyrod.json"))
    rl = g["reload"]
    print("result: gyrod: %d cycles at %.1f Hz of 200 under valgrind, reloads applied %d refused %d"
          % (g["cycles"], g["rate_hz"], rl["applied"], rl["refused"]))
    ok = ok and rl["applied"] == 1 and rl["refused"] == 1 and g["cycles"] > 0
    sys.exit(0 if ok else 1)


def main():
    checks = {name[len("check_"):]: fn for name, fn in globals().items()
              if name.startswith("check_") and callable(fn)}
    if len(sys.argv) < 2 or sys.argv[1] not in checks:
        sys.stderr.write("usage: summary.py CHECK ARGS...; checks: %s\n" % " ".join(sorted(checks)))
        sys.exit(2)
    try:
        rc = checks[sys.argv[1]](sys.argv[1:])
    except (IndexError, OSError) as e:
        # too few arguments, or a file the test should have left: a failed
        # check with one line that says which, not a traceback
        sys.stderr.write("summary.py %s: %s: %s\n%s\n" % (
            sys.argv[1], type(e).__name__, e, (checks[sys.argv[1]].__doc__ or "").strip()))
        sys.exit(2)
    sys.exit(rc or 0)


if __name__ == "__main__":
    main()
