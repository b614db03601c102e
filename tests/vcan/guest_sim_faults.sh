#!/usr/bin/env bash
# Faults injected by gyrosim into its own sensor stream (--fault), against
# gyrod in sync mode (lockstep: deterministic, so the counts are exact).
# Each run is the paper scenario on all three channels for 0.4 s; a channel
# without a fault is the clean reference of the faulted ones (the three
# channels are identical otherwise).
#   drop     1 frame in 4 (ch 0) and 10 % at random (ch 1): a seq jump per
#            gap, the channel stale (observer predicts) for each missing tick,
#            no dead tick;
#   corrupt  too short (ch 0), gamma out of range (ch 1): rejected and counted
#            exactly; an FD frame on SENSOR_2 never reaches gyrod's classic
#            socket: it counts as lost frames;
#   stall    ch 2 silent for 50 ms: stale for hold_max_s, then dead (zero
#            command, NO_DATA in STATUS), one observer restart when it returns;
#   stuck    the frame repeated (ch 0): seq_repeat rejects; the value frozen
#            with the counter still counting (ch 1): with the default
#            stuck_after_s = 0 gyrod does not notice (the test reports what it
#            costs); with stuck_after_s = 20 ms (a second run) the 20th repeat
#            and all after it are rejected, the channel predicts for 20 ms,
#            then goes dead, and restarts when the value moves again;
#   burst    ch 0's frames held and sent 5 at a time: all accepted, the newest
#            used: the trajectory equals a run where the 4 older frames of
#            each burst were dropped, byte for byte.
# Link down/up is tests/vcan/guest_faults.sh.
. "$(dirname "$0")/lib.sh"
rm -f "$OUT"/*.json "$OUT"/*.csv "$OUT"/*.err "$OUT"/*.log "$OUT/times"
IF=vcan0
ip link set "$IF" up
DUR=0.4
: >"$OUT/empty.ini"
"$BUILD/gyrod" --check-config "$OUT/empty.ini" >"$OUT/config.json"

# run NAME [GYROSIM ARGS...]: gyrod (sync) against gyrosim (lockstep) with faults
run() {
	local name=$1 gpid t0
	shift
	t0=$(date +%s%N)
	# shellcheck disable=SC2086 # GARGS: extra gyrod options, word-split
	# STATUS on every cycle (tx_status_hz = the rate): the stall run reads
	# each cycle's STATUS flags from candump
	"$BUILD/gyrod" --iface "$IF" --mode sync --rate 1000 --sync-timeout 5 --no-lcm \
		--set can.tx_status_hz=1000 ${GARGS:-} \
		--summary "$OUT/$name.gyrod.json" >/dev/null 2>"$OUT/$name.gyrod.err" &
	gpid=$!
	wait_gyrod "$OUT/$name.gyrod.err" || true # gyrosim waits for it in any case
	"$BUILD/gyrosim" --iface "$IF" --mode sync --rate 1000 --duration "$DUR" \
		--scenario paper --start-timeout 10 --sync-timeout 5 \
		--truth "$OUT/$name.truth.csv" \
		--summary "$OUT/$name.sim.json" "$@" 2>"$OUT/$name.sim.err" ||
		{ cat "$OUT/$name.sim.err"; kill -TERM "$gpid"; wait "$gpid" || true; return 1; }
	kill -TERM "$gpid" 2>/dev/null || true
	wait "$gpid"
	echo "$name $(((($(date +%s%N) - t0) / 1000000))) ms" >>"$OUT/times"
}

run drop --fault drop:0:0.05:0.2:1/4 --fault drop:1:0.05:0.2:10%
run corrupt --fault corrupt:0:0.05:0.005:len --fault corrupt:1:0.1:0.007:value \
	--fault corrupt:2:0.15:0.003:fd
# The stall run also records gyrod's STATUS frames (id 0x122): line-buffered,
# with a large socket buffer (the emulated guest can starve candump), and
# stopped once it has one per gyrod cycle (bounded: 5 s).
stdbuf -oL candump -L -r 4194304 "$IF,122:7FF" >"$OUT/stall.status.log" 2>/dev/null &
cpid=$!
sleep 0.3
run stall --fault stall:2:0.1:0.05
cycles=$("$PY" tests/vcan/summary.py get "$OUT/stall.gyrod.json" cycles)
for i in $(seq 50); do
	[ "$(grep -c '#' "$OUT/stall.status.log")" -ge "$cycles" ] && break
	sleep 0.1
done
kill -INT "$cpid" 2>/dev/null || true
wait "$cpid" || true
run stuck --fault stuck:0:0.1:0.01:frame --fault stuck:1:0.05:0.1:value
GARGS="--set loop.stuck_after_s=0.02" run stuck_on --fault stuck:1:0.05:0.1:value
run burst --fault burst:0:0.05:0.1:5
run burst_ref --fault drop:0:0.05:0.1:4/5

"$PY" tests/vcan/summary.py sim_faults "$OUT"
