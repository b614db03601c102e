#!/usr/bin/env bash
# Timer mode on a loaded CPU (issue 11): gyrod at 1 kHz on its own clock,
# at the busy loops' own priority, with two busy loops sharing the guest's
# two vCPUs; gyrosim real-time at 1 kHz (SCHED_FIFO where it can), 4 s of
# the paper's run.  The loop falls behind; its observers step the time that
# really passed (time-true) and the supervisor holds 0 A while the loop
# cannot keep up.  The schedule the loop really kept (its own log, memq: no
# network) is run offline by gyroctl simulate --schedule, as gyrod runs it
# and with the earlier blind coast (--blind-coast) beside it.  Asserted: the
# plant's peak gamma (gyrosim's truth, every tick, the first swing
# included) no larger than the open loop's 0.01588 rad; issue 11's bound,
# half the open loop's, is reported with the offline runs of the schedule
# (a loop stalled through the first swing cannot meet it).
. "$(dirname "$0")/lib.sh"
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
mkdir -p "$OUT/log"
# GYR_GYROD_ARGS: more gyrod options (e.g. --set loop.stride_gain=true)
# shellcheck disable=SC2086
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --lcm-url memq:// --set log.dir="$OUT/log" \
	${GYR_GYROD_ARGS:-} --summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --rate 1000 --duration 4 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid"
wait "$gpid"
stop_busy
"$BUILD/gyroctl" log2csv "$OUT/log/gyrod-000001.lcm" GYROD_CYCLE --out "$OUT/cycle.csv" 2>/dev/null
"$PY" tests/vcan/summary.py schedule "$OUT/cycle.csv" "$OUT/schedule.txt"
for arm in sim blind; do
	"$BUILD/gyroctl" simulate --scenario paper --rate 1000 --duration 4 --i-limit 1 \
		--schedule "$OUT/schedule.txt" $([ $arm = blind ] && echo --blind-coast) \
		>"$OUT/$arm.json"
done
"$PY" tests/vcan/summary.py loaded_loop "$OUT/gyrod.json" "$OUT/truth.csv" "$OUT/sim.json" \
	"$OUT/blind.json"
