#!/usr/bin/env bash
# Rate compensation over vcan: gyrosim (lockstep, manoeuvre scenario, noise)
# drives gyrod in sync mode, once without and once with algorithmic
# compensation; gyrod's published rates (GYROD_CYCLE, via lcm-logger) are
# compared with gyrosim's true body rates tick by tick.  The figures are the
# same kind gyroctl evaluate computes offline for the same scenario, which
# the test prints beside them; asserted: compensation lowers the rate error
# RMS on every axis by at least 2x (offline: 3.6-6.2x).
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_comp}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
for mode in none algorithmic; do
	lcm-logger -f --lcm-url="$URL" "$RUN/$mode.lcm" >/dev/null 2>&1 &
	lpid=$!
	sleep 0.5
	"$BUILD/gyrod" --iface vcan0 --mode sync --sync-timeout 3 --lcm-url "$URL" --lcm-split 0 \
		--set comp.mode=$mode --set comp.friction=startup --summary "$RUN/$mode.json" \
		>/dev/null 2>&1 &
	gpid=$!
	"$BUILD/gyrosim" --iface vcan0 --mode lockstep --scenario manoeuvre --noise --seed 1 \
		--sync-timeout-ms 5000 --duration 3.5 --truth "$RUN/truth_$mode.csv" >/dev/null 2>&1
	kill -TERM "$gpid" 2>/dev/null || true
	wait "$gpid" || true
	sleep 0.5
	kill "$lpid"
	wait "$lpid" 2>/dev/null || true
	"$BUILD/gyroctl" log2csv "$RUN/$mode.lcm" GYROD_CYCLE --out "$RUN/cycle_$mode.csv" 2>/dev/null
done
"$BUILD/gyroctl" evaluate --scenario manoeuvre --json >"$RUN/offline.json"
cp "$RUN"/*.json "$OUT"/
"$PY" - "$RUN" <<'PYEOF'
import csv, json, math, sys
run = sys.argv[1]
res = {}
for mode in ("none", "algorithmic"):
    truth = {int(round(float(r["t"]) * 1000)): r for r in csv.DictReader(open("%s/truth_%s.csv" % (run, mode)))}
    err = [[], [], []]
    for r in csv.DictReader(open("%s/cycle_%s.csv" % (run, mode))):
        k = int(r["tick"])
        if k < 500 or k not in truth:
            continue
        for a in range(3):
            err[a].append(float(r["rate.rate%d" % a]) - float(truth[k]["w%d" % a]))
    res[mode] = [math.sqrt(sum(e * e for e in ea) / len(ea)) for ea in err]
    res[mode + "_n"] = len(err[0])
off = json.load(open("%s/offline.json" % run))["scenarios"][0]["axes"]
names = ["xi", "eta", "zeta"]
ok = True
for a in range(3):
    r = res["none"][a] / res["algorithmic"][a]
    o = off[a]["ratio_rms"]["control_algorithmic"]
    print("result: %-4s vcan rate error rms %.3e -> %.3e (%.2fx); offline %.3e -> %.3e (%.2fx)" % (
        names[a], res["none"][a], res["algorithmic"][a], r,
        off[a]["rate_err_control"]["rms"], off[a]["rate_err_algorithmic"]["rms"], o))
    ok = ok and r >= 2.0
print("result: %d and %d ticks compared (t >= 0.5 s)" % (res["none_n"], res["algorithmic_n"]))
sys.exit(0 if ok else 1)
PYEOF
rm -rf "$RUN"
