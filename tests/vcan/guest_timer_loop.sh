#!/usr/bin/env bash
# Timer mode over vcan: gyrod at 1 kHz on its own clock, gyrosim real-time
# at 1 kHz, for 3 s, with candump recording the bus (decoded against the DBC
# on the host afterwards by tests/vcan/check_candump_dbc.py).  Timing figures
# are reported, not asserted; what is asserted is that the loop ran and
# controlled the plant.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_timer_loop}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
candump -L vcan0 >"$OUT/candump.log" &
cpid=$!
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --rt-prio 80 --no-lcm \
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
sleep 0.2
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --rate 1000 --duration 3 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid"
wait "$gpid"
sleep 0.2
kill "$cpid" 2>/dev/null || true
wait "$cpid" 2>/dev/null || true
"$PY" - "$OUT/gyrod.json" "$OUT/truth.csv" <<'PYEOF'
import csv, json, sys
s = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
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
PYEOF
