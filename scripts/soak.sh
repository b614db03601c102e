#!/usr/bin/env bash
# Soak run, where vcan0 is up (make soak runs it through scripts/vcan-run.sh):
# gyrod (timer mode, 1 kHz, SCHED_FIFO where permitted) and gyrosim
# (real-time, combined scenario) for SOAK_S seconds (default 600).  Every 10 s
# gyrod's resident memory is sampled; gyrod's GYROD_HEALTH (10 Hz) is
# recorded by lcm-logger for the overrun count over time.  Writes
# OUT/soak.csv (t, rss_kb, overruns) and OUT/soak.json, prints a summary:
# memory first/last/max and the overrun rate in the first and last thirds.
# usage: scripts/soak.sh BUILD OUT [SECONDS]
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/soak}
DUR=${3:-${SOAK_S:-600}}
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0"
mkdir -p "$OUT"
RUN=$(mktemp -d)
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$RUN"' EXIT
lcm-logger -f -c GYROD_HEALTH --lcm-url="$URL" "$RUN/health.lcm" >/dev/null 2>&1 &
pids+=($!)
sleep 0.5
"$BUILD/gyrod" --iface vcan0 --rt-prio 80 --mlock --lcm-url "$URL" --lcm-decimate 1000 --lcm-split 0 \
	--summary "$RUN/gyrod.json" >/dev/null 2>&1 &
gpid=$!
pids+=($gpid)
sleep 0.2
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --scenario combined --duration "$DUR" \
	>/dev/null 2>&1 &
spid=$!
pids+=($spid)
echo "t_s,rss_kb" >"$RUN/rss.csv"
start=$(date +%s)
while kill -0 "$spid" 2>/dev/null; do
	now=$(($(date +%s) - start))
	echo "$now,$(awk '/^VmRSS/ { print $2 }' /proc/$gpid/status)" >>"$RUN/rss.csv"
	sleep "${GYR_SOAK_SAMPLE_S:-10}"
done
kill -TERM "$gpid"
wait "$gpid" || true
sleep 0.5
"$BUILD/gyroctl" log2csv "$RUN/health.lcm" GYROD_HEALTH --out "$RUN/health.csv" 2>/dev/null
cp "$RUN"/rss.csv "$RUN"/health.csv "$RUN"/gyrod.json "$OUT"/
"$PY" - "$OUT" "$DUR" <<'PYEOF'
import csv, json, sys
out, dur = sys.argv[1], float(sys.argv[2])
rss = [(float(r["t_s"]), int(r["rss_kb"])) for r in csv.DictReader(open(out + "/rss.csv"))]
h = [(int(r["utime"]), int(r["overruns"]), int(r["ticks"])) for r in csv.DictReader(open(out + "/health.csv"))]
g = json.load(open(out + "/gyrod.json"))
t0 = h[0][0]
pts = [((u - t0) * 1e-6, o, k) for u, o, k in h]
T = pts[-1][0]
def rate(a, b):
    sel = [p for p in pts if a <= p[0] <= b]
    return (sel[-1][1] - sel[0][1]) / ((sel[-1][0] - sel[0][0]) / 60.0) if len(sel) > 1 else 0.0
s = {"duration_s": dur, "rss_kb_first": rss[0][1], "rss_kb_last": rss[-1][1],
     "rss_kb_max": max(r for _, r in rss), "rss_samples": len(rss),
     "overruns_per_min_first_third": rate(0, T / 3), "overruns_per_min_last_third": rate(2 * T / 3, T),
     "overruns_total": g["overruns"], "cycles": g["cycles"], "rate_hz": g["rate_hz"],
     "lateness_us": g["lateness_us"]}
json.dump(s, open(out + "/soak.json", "w"), indent=1)
print("soak (%s, %.0f s): gyrod RSS %d kB at start, %d kB at the end, max %d kB (%d samples); "
      "overruns %.1f/min in the first third, %.1f/min in the last; %d cycles at %.1f Hz, %d overruns"
      % ("guest" if sys.argv[1] else "", dur, s["rss_kb_first"], s["rss_kb_last"], s["rss_kb_max"],
         s["rss_samples"], s["overruns_per_min_first_third"], s["overruns_per_min_last_third"],
         s["cycles"], s["rate_hz"], s["overruns_total"]))
PYEOF
