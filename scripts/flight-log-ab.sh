#!/usr/bin/env bash
# The cycle's lateness with gyrod's own log on and off, alternated (A B A B
# ...) so that a drift of the host's load hits both alike: gyrod (timer
# mode, 1 kHz, SCHED_FIFO where permitted) with gyrosim for S seconds per
# run, the log into a tmpfs directory or off.  Prints each run's lateness
# p50/p99 and the medians of the p99s per setting.  Run where vcan0 is up
# (scripts/vcan-run.sh).  Not a test: a measurement (docs/lcm.md).
# usage: scripts/flight-log-ab.sh BUILD OUT [PAIRS] [SECONDS]
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/flight-log-ab}
PAIRS=${3:-3}
S=${4:-5}
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
trap 'rm -rf "$RUN"' EXIT
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
one() { # one NAME LOGDIR
	"$BUILD/gyrod" --iface vcan0 --rt-prio 80 --mlock --lcm-url "$URL" \
		--summary "$OUT/$1.json" --set log.dir="$2" >/dev/null 2>"$OUT/$1.err" &
	local g=$!
	sleep 0.3
	$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --duration "$S" \
		--scenario combined --no-lcm >/dev/null 2>&1
	kill -TERM "$g"
	wait "$g"
	rm -rf "${RUN:?}"/log/*
}
mkdir -p "$RUN/log"
for i in $(seq 1 "$PAIRS"); do
	one "log$i" "$RUN/log"
	one "nolog$i" none
done
"$PY" - "$OUT" "$PAIRS" <<'PYEOF'
import json, os, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
p99 = {"log": [], "nolog": []}
for i in range(1, n + 1):
    for k in ("log", "nolog"):
        g = json.load(open(os.path.join(out, "%s%d.json" % (k, i))))
        lt = g["lateness_us"]
        fl = g.get("flight_log", {})
        p99[k].append(lt["p99"])
        print("%-7s p50 %8.1f us  p99 %8.1f us  overruns %5d  cycles %6d  log events %s" % (
            "%s%d" % (k, i), lt["p50"], lt["p99"], g["overruns"], g["cycles"],
            fl.get("events", "-")))
ml, mn = statistics.median(p99["log"]), statistics.median(p99["nolog"])
print("median p99: %.1f us with the log, %.1f us without (%+.1f %%)" % (
    ml, mn, 100.0 * (ml - mn) / mn if mn else 0.0))
PYEOF
