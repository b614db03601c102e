#!/usr/bin/env bash
# Timer mode over vcan: gyrod at 1 kHz on its own clock, gyrosim real-time
# at 1 kHz, for 3 s, with candump recording the bus (decoded against the DBC
# on the host afterwards by tests/vcan/check_candump_dbc.py).
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_timer_loop}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
candump -L vcan0 >"$OUT/candump.log" &
cpid=$!
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --duration 3.3 --no-lcm \
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
sleep 0.2
"$BUILD/gyrosim" --iface vcan0 --mode realtime --rate 1000 --duration 3 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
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
print("result: timer mode: %.2f Hz achieved, %d cycles, %d overruns, lateness p50 %.0f p99 %.0f "
      "max %.0f us, peak gamma %.5f rad" % (s["rate_hz"], s["cycles"], s["overruns"], lt["p50"],
                                           lt["p99"], lt["max"], peak))
# The loop ran at its rate (a TCG guest is slow: allow 2% of cycles lost to overruns)
# and controlled the plant: the closed-loop peak is well below the 0.0159 rad open loop.
ok = s["cycles"] >= 0.98 * 3300 and s["rate_hz"] > 980 and peak < 0.008
sys.exit(0 if ok else 1)
PYEOF
