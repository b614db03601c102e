#!/usr/bin/env bash
# Timer mode over vcan: gyrod at 1 kHz on its own clock, gyrosim real-time
# at 1 kHz, for 3 s, with candump recording the bus (decoded against the DBC
# on the host afterwards by tests/vcan/check_candump_dbc.py).  Timing figures
# are reported, not asserted; what is asserted is that the loop ran and
# controlled the plant.
. "$(dirname "$0")/lib.sh"
candump -L vcan0 >"$OUT/candump.log" &
cpid=$!
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --rt-prio 80 --no-lcm \
	--summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --rate 1000 --duration 3 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid"
wait "$gpid"
sleep 0.2
kill "$cpid" 2>/dev/null || true
wait "$cpid" 2>/dev/null || true
"$PY" tests/vcan/summary.py timer_loop "$OUT/gyrod.json" "$OUT/truth.csv"
