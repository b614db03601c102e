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
peak = max(abs(float(r["gamma%d" % j])) for r in rows for j in range(3))
lt = s["lateness_us"]
print("result: timer mode: %.2f Hz achieved, %d cycles, %d overruns (%d deadlines skipped), "
      "lateness p50 %.0f p99 %.0f max %.0f us, exec p50 %.0f us; peak gamma %.5f rad "
      "(open loop 0.01588)" % (s["rate_hz"], s["cycles"], s["overruns"], s["skipped"], lt["p50"],
                               lt["p99"], lt["max"], s["exec_us"]["p50"], peak))
# cycles + skipped deadlines account for the whole run; control lowered the peak 1.5x
ok = s["cycles"] > 1000 and s["rate_hz"] > 500 and peak < 0.01588 / 1.5
sys.exit(0 if ok else 1)
PYEOF
