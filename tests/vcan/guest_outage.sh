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
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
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
			--set loop.restart_x3_tau_s=$tau --summary "$RUN/$name.json" >/dev/null 2>"$RUN/$name.err" &
		gpid=$!
		wait_gyrod "$RUN/$name.err"
		"$BUILD/gyrosim" --iface vcan0 --mode sync --scenario paper --noise --seed 1 \
			--sync-timeout 5 --duration 3 \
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
"$PY" tests/vcan/summary.py outage "$RUN"
