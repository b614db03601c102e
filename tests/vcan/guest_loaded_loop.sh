#!/usr/bin/env bash
# Timer mode on a loaded CPU (issue 11): gyrod at 1 kHz on its own clock,
# at the busy loops' own priority, with two busy loops sharing the guest's
# two vCPUs; gyrosim real-time at 1 kHz (SCHED_FIFO where it can), 4 s of
# the paper's run.  The loop falls behind; its observers step the time that
# really passed (time-true) and the supervisor holds 0 A while the loop
# cannot keep up.  Asserted: the plant's peak gamma (gyrosim's truth, every
# tick, the first swing included) at most half the open loop's 0.01588 rad.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_loaded_loop}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
busy=()
stop_busy() {
	if [ "${#busy[@]}" -gt 0 ]; then
		kill "${busy[@]}" 2>/dev/null || true
		wait "${busy[@]}" 2>/dev/null || true
	fi
	busy=()
}
trap stop_busy EXIT
# two, as issue 11 measured; GYR_BUSY_LOOPS=N for a heavier load
for _ in $(seq "${GYR_BUSY_LOOPS:-2}"); do
	bash -c 'while :; do :; done' &
	busy+=($!)
done
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --no-lcm \
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
sleep 0.3
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --rate 1000 --duration 4 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid"
wait "$gpid"
stop_busy
"$PY" - "$OUT/gyrod.json" "$OUT/truth.csv" <<'PYEOF'
import csv, json, os, sys
s = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
peak = max(abs(float(r["gamma%d" % j])) for r in rows for j in range(3))
sv = s["supervisor"]
zero = sum(1 for r in rows if all(float(r["I%d" % j]) == 0.0 for j in range(3)))
print("result: loaded timer mode (%s busy loops): %.1f Hz achieved of 1000 (%.2f periods a step), %d cycles, "
      "%d periods coasted, stride_max %d, %d supervisor trips, %d safe ticks; plant peak "
      "gamma %.5f rad over %d ticks (open loop 0.01588, bound 0.00794), %d ticks at 0 A" % (
          os.environ.get("GYR_BUSY_LOOPS", "2"), s["rate_hz"], 1000.0 / max(s["rate_hz"], 1e-9),
          s["cycles"], sv["periods_skipped"],
          sv["stride_max"], sv["trips"], sv["safe_ticks"], peak, len(rows), zero))
sys.exit(0 if (s["cycles"] > 200 and len(rows) > 3000 and peak <= 0.01588 / 2) else 1)
PYEOF
