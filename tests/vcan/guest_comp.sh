#!/usr/bin/env bash
# Rate compensation over vcan: gyrosim (lockstep, noise) drives gyrod in sync
# mode, once without and once with algorithmic compensation (the default,
# fused acceleration), in the manoeuvre, vibration and scale scenarios;
# gyrod's published rates (GYROD_CYCLE, via lcm-logger) are compared with
# gyrosim's true body rates tick by tick.  gyroctl evaluate computes the same
# figures offline for the same scenario and seed, which the test prints
# beside them.  Asserted per axis: the vcan ratio (control / compensated rate
# error rms) is within 2 % of the offline one, and at least 1.5x.
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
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
			--summary "$RUN/${sc}_$mode.json" >/dev/null 2>"$RUN/${sc}_$mode.err" &
		gpid=$!
		wait_gyrod "$RUN/${sc}_$mode.err"
		"$BUILD/gyrosim" --iface vcan0 --mode sync --scenario "$sc" --noise --seed 1 \
			--sync-timeout 5 --duration "$dur" --truth "$RUN/truth_${sc}_$mode.csv" \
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
"$PY" tests/vcan/summary.py comp "$RUN" $SCENARIOS
rm -rf "$RUN"
