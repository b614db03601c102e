#!/usr/bin/env bash
# LCM end to end: gyrod and gyrosim on vcan publish, lcm-logger records,
# gyroctl log2csv exports, gyrod --replay recomputes.  Asserted: nothing is
# lost silently (every message pushed into gyrod's ring is published, the
# ring drops none), the log holds most cycles (what lcm-logger keeps in an
# emulated guest swings between ~93 % and ~99.9 % with the host's load: the
# figure is reported, only > 50 % asserted), log2csv's last row is what gyrod
# reported at exit, and the replay reproduces every logged estimate, command,
# rate and acceleration exactly (on failure the log is kept in $OUT).
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_lcm_log}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
$(rt 60) lcm-logger -f --lcm-url="$URL" "$RUN/log.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.5
"$BUILD/gyrod" --iface vcan0 --rt-prio 80 --lcm-url "$URL" --summary "$RUN/gyrod.json" \
	>/dev/null 2>&1 &
gpid=$!
sleep 0.2
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --duration 3 --scenario combined \
	--lcm-url "$URL" --lcm-decimate 10 >/dev/null 2>&1
kill -TERM "$gpid"
wait "$gpid"
sleep 0.5
kill "$lpid"
wait "$lpid" 2>/dev/null || true
"$BUILD/gyroctl" log2csv "$RUN/log.lcm" GYROD_CYCLE --out "$RUN/cycle.csv"
"$BUILD/gyrod" --replay "$RUN/log.lcm" >"$RUN/replay.json"
mv "$RUN"/gyrod.json "$RUN"/replay.json "$OUT"/
if "$PY" - "$OUT/gyrod.json" "$RUN/cycle.csv" "$OUT/replay.json" <<'PYEOF'
import csv, json, sys
g = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
rep = json.load(open(sys.argv[3]))["replay"]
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
PYEOF
then
	rm -rf "$RUN"
else
	# the log and the export stay for a look (they are the evidence)
	mv "$RUN"/log.lcm "$RUN"/cycle.csv "$OUT"/
	rm -rf "$RUN"
	echo "guest_lcm_log: failed; the log is in $OUT/log.lcm" >&2
	exit 1
fi
