#!/usr/bin/env bash
# Recovery after a sensor outage (issue 11, part 4): gyrosim (lockstep, the
# paper's load torque M = 0.12 on every motor, noise) drives gyrod in sync
# mode with algorithmic compensation; channel 2's sensor is silent for 20,
# 50 and 200 ticks from t = 1.5 s (gyrosim --fault stall).  Each outage is
# run twice: with gyrod's restart (the observer predicts through the outage
# on the 0 A the motor gets and resumes where the returning sample agrees,
# else restarts from it with X3 kept: restart_x3_tau_s = 1) and with the
# restart from zero it made before (restart_x3_tau_s = 0).  Lockstep runs
# are deterministic, so the figures are exact for the build.  Printed per
# run: the plant's peak |gamma2| in the second after the outage (gyrosim's
# truth) and the rate error RMS over that second (GYROD_CYCLE against the
# true body rates).  Asserted: where the outage outlasts hold_max_s (20 ms)
# and the observer restarts, gyrod's restart swings no more than the
# restart from zero.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_outage}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
for d in 20 50 200; do
	for tau in 1 0; do
		name=d${d}_tau${tau}
		lcm-logger -f --lcm-url="$URL" "$RUN/$name.lcm" >/dev/null 2>&1 &
		lpid=$!
		sleep 0.5
		"$BUILD/gyrod" --iface vcan0 --mode sync --sync-timeout 3 --lcm-url "$URL" \
			--lcm-split 0 --set comp.mode=algorithmic --set comp.friction=startup \
			--set loop.restart_x3_tau_s=$tau --summary "$RUN/$name.json" >/dev/null 2>&1 &
		gpid=$!
		"$BUILD/gyrosim" --iface vcan0 --mode lockstep --scenario paper --noise --seed 1 \
			--sync-timeout-ms 5000 --duration 3 \
			--fault "stall:2:1.5:$(printf '0.%03d' "$d")" \
			--truth "$RUN/truth_$name.csv" >/dev/null 2>&1
		kill -TERM "$gpid" 2>/dev/null || true
		wait "$gpid" || true
		sleep 0.5
		kill "$lpid"
		wait "$lpid" 2>/dev/null || true
		"$BUILD/gyroctl" log2csv "$RUN/$name.lcm" GYROD_CYCLE --out "$RUN/cycle_$name.csv" \
			2>/dev/null
	done
done
cp "$RUN"/*.json "$RUN"/truth_*.csv "$OUT"/
"$PY" - "$RUN" <<'PYEOF'
import csv, json, math, sys
run = sys.argv[1]
res = {}
for d in (20, 50, 200):
    for tau in (1, 0):
        name = "d%d_tau%d" % (d, tau)
        s = json.load(open("%s/%s.json" % (run, name)))
        truth = {int(round(float(r["t"]) * 1000)): r
                 for r in csv.DictReader(open("%s/truth_%s.csv" % (run, name)))}
        k0, k1 = 1500 + d, 1500 + d + 1000
        peak = max(abs(float(truth[k]["gamma2"])) for k in range(k0, k1) if k in truth)
        err = [[], [], []]
        for r in csv.DictReader(open("%s/cycle_%s.csv" % (run, name))):
            k = int(r["tick"])
            if k0 <= k < k1 and k in truth:
                for a in range(3):
                    err[a].append(float(r["rate.rate%d" % a]) - float(truth[k]["w%d" % a]))
        rms = [math.sqrt(sum(e * e for e in ea) / len(ea)) if ea else float("nan")
               for ea in err]
        ch = s["channels"][2]
        res[(d, tau)] = (peak, rms, ch["observer_restarts"], ch["dead_ticks"], len(err[0]))
ok = True
for d in (20, 50, 200):
    k, z = res[(d, 1)], res[(d, 0)]
    print("result: outage %3d ticks: restarts %d, dead %d; peak |gamma2| after: X3 kept %.5f, "
          "from zero %.5f rad (%.2fx); rate error rms xi/eta/zeta: X3 kept %.3e %.3e %.3e, "
          "from zero %.3e %.3e %.3e rad/s (%d ticks)" % (
              d, k[2], k[3], k[0], z[0], z[0] / k[0], k[1][0], k[1][1], k[1][2],
              z[1][0], z[1][1], z[1][2], k[4]))
    if k[2] > 0:
        ok = ok and k[0] <= z[0]
    ok = ok and k[4] > 900 and z[4] > 900
sys.exit(0 if ok else 1)
PYEOF
