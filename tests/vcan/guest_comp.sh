#!/usr/bin/env bash
# Rate compensation over vcan: gyrosim (lockstep, noise) drives gyrod in sync
# mode, once without and once with algorithmic compensation (the default,
# fused acceleration), in the manoeuvre, vibration and scale scenarios;
# gyrod's published rates (GYROD_CYCLE, via lcm-logger) are compared with
# gyrosim's true body rates tick by tick.  gyroctl evaluate computes the same
# figures offline for the same scenario and seed, which the test prints
# beside them.  Asserted per axis: the vcan ratio (control / compensated rate
# error rms) is within 2 % of the offline one, and at least 1.5x.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_comp}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
SCENARIOS="manoeuvre:3.5:startup vibration:3.0:config scale:2.0:startup"
for sd in $SCENARIOS; do
	IFS=: read -r sc dur fric <<<"$sd"
	for mode in none algorithmic; do
		lcm-logger -f --lcm-url="$URL" "$RUN/${sc}_$mode.lcm" >/dev/null 2>&1 &
		lpid=$!
		sleep 0.5
		"$BUILD/gyrod" --iface vcan0 --mode sync --sync-timeout 3 --lcm-url "$URL" \
			--lcm-split 0 --set comp.mode=$mode --set comp.friction=$fric \
			--summary "$RUN/${sc}_$mode.json" >/dev/null 2>&1 &
		gpid=$!
		"$BUILD/gyrosim" --iface vcan0 --mode lockstep --scenario "$sc" --noise --seed 1 \
			--sync-timeout-ms 5000 --duration "$dur" --truth "$RUN/truth_${sc}_$mode.csv" \
			>/dev/null 2>&1
		kill -TERM "$gpid" 2>/dev/null || true
		wait "$gpid" || true
		sleep 0.5
		kill "$lpid"
		wait "$lpid" 2>/dev/null || true
		"$BUILD/gyroctl" log2csv "$RUN/${sc}_$mode.lcm" GYROD_CYCLE \
			--out "$RUN/cycle_${sc}_$mode.csv" 2>/dev/null
	done
	"$BUILD/gyroctl" evaluate --scenario "$sc" --draws 0 --json >"$RUN/offline_$sc.json"
done
cp "$RUN"/*.json "$OUT"/
"$PY" - "$RUN" $SCENARIOS <<'PYEOF'
import csv, json, math, sys
run = sys.argv[1]
names = ["xi", "eta", "zeta"]
ok = True
for sd in sys.argv[2:]:
    sc = sd.split(":")[0]
    res = {}
    for mode in ("none", "algorithmic"):
        truth = {int(round(float(r["t"]) * 1000)): r
                 for r in csv.DictReader(open("%s/truth_%s_%s.csv" % (run, sc, mode)))}
        err = [[], [], []]
        for r in csv.DictReader(open("%s/cycle_%s_%s.csv" % (run, sc, mode))):
            k = int(r["tick"])
            if k < 500 or k not in truth:
                continue
            for a in range(3):
                err[a].append(float(r["rate.rate%d" % a]) - float(truth[k]["w%d" % a]))
        res[mode] = [math.sqrt(sum(e * e for e in ea) / len(ea)) for ea in err]
        res[mode + "_n"] = len(err[0])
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
PYEOF
rm -rf "$RUN"
