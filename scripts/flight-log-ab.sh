#!/usr/bin/env bash
# The cycle's lateness with gyrod's own log on (A) and off (B), as many
# short runs in ONE boot, in the order A B B A, A B B A, ...: each adjacent
# (A, B) or (B, A) is a pair, so a drift of the host's load hits both of a
# pair alike, and the order within a pair alternates.  A run: gyrod (timer
# mode, 1 kHz, SCHED_FIFO 80 where permitted, mlock) with gyrosim (realtime,
# SCHED_FIFO 70) for S seconds, the log into a tmpfs directory or off.
# scripts/flight-log-ab.py then gives the per-pair ratios of the lateness
# quantiles (p50, p90, p99), their median with a sign-test and a bootstrap
# 95 % interval, and whether the interval lies within +-10 %.  Run where
# vcan0 is up (scripts/vcan-run.sh).  Not a test: a measurement
# (docs/lcm.md, "gyrod's own log").
# usage: scripts/flight-log-ab.sh BUILD OUT [QUADS] [SECONDS]
#   QUADS A-B-B-A groups (2 pairs each; default 12), SECONDS per run (2)
# GYR_AB_PIN: where gyrod's loop runs.  Unset or "auto": gyrod's default
#   ([rt] cpu = auto: the loop on the last CPU, gyrod's other threads, the
#   publisher which writes the log among them, on the others).  0: unpinned
#   (--set rt.cpu=-1), every thread anywhere.  1: as auto, explicitly (--cpu
#   LAST), and gyrosim kept off the loop's CPU too (taskset).
# GYR_AB_ANALYSE=0: no analysis here (Python in an emulated guest is slow);
#   run scripts/flight-log-ab.py OUT on the host after.
# Per run, OUT/runNNN.cpu holds the CPU time each of gyrod's threads used
# (utime and stime, in clock ticks) and the whole system's busy and idle
# ticks over the run: what the log costs, beside what it does to the cycle.
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/flight-log-ab}
QUADS=${3:-12}
S=${4:-2}
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
rm -f "$OUT"/run*.json "$OUT"/run*.err "$OUT"/run*.cpu "$OUT/runs.txt"
RUN=$(mktemp -d)
trap 'rm -rf "$RUN"' EXIT
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
# the system's busy and idle clock ticks so far (/proc/stat's cpu line)
sys_ticks() { awk '/^cpu /{print $2 + $3 + $4 + $7 + $8 + $9, $5 + $6}' /proc/stat; }
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
simpin=() cpu=()
case ${GYR_AB_PIN:-auto} in
1)
	last=$(($(nproc) - 1))
	[ "$last" -ge 1 ] || { echo "flight-log-ab: GYR_AB_PIN=1 needs 2 CPUs" >&2; exit 2; }
	simpin=(taskset -c "0-$((last - 1))") cpu=(--cpu "$last")
	;;
0) cpu=(--set rt.cpu=-1) ;;
auto) ;;
*) echo "flight-log-ab: GYR_AB_PIN: 0, 1 or auto" >&2; exit 2 ;;
esac
# one N KIND: run number N, KIND log or nolog
one() {
	local name dir s0 s1
	name=$(printf 'run%03d' "$1")
	s0=$(sys_ticks)
	if [ "$2" = log ]; then dir=$RUN/log; else dir=none; fi
	"$BUILD/gyrod" --iface vcan0 --rt-prio 80 "${cpu[@]}" --mlock --lcm-url "$URL" \
		--summary "$OUT/$name.json" --set log.dir="$dir" >/dev/null 2>"$OUT/$name.err" &
	local g=$!
	# gyrod's start line: the cycle is about to run
	for _ in $(seq 200); do
		grep -Eq '^gyrod [^ ]+: (timer|sync) mode at ' "$OUT/$name.err" && break
		sleep 0.02
	done
	# the policy the kernel gave gyrod's threads (the cycle's is the main one)
	if [ "$1" -le 2 ]; then
		chrt -p "$g" >>"$OUT/sched.txt" 2>&1 || true
		for t in /proc/"$g"/task/*; do
			echo "thread ${t##*/} $(cat "$t/comm"): $(taskset -pc "${t##*/}" 2>&1 | sed 's/.*: //')"
		done >>"$OUT/sched.txt"
	fi
	"${simpin[@]}" $(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --duration "$S" \
		--scenario combined --no-lcm >/dev/null 2>&1
	s1=$(sys_ticks)
	for t in /proc/"$g"/task/*; do
		echo "thread $(cat "$t/comm") $(cut -d' ' -f14,15 "$t/stat")"
	done >"$OUT/$name.cpu"
	echo "system ${s0% *} ${s0#* } ${s1% *} ${s1#* }" >>"$OUT/$name.cpu"
	kill -TERM "$g"
	wait "$g"
	rm -rf "${RUN:?}"/log/*
	echo "$name $2" >>"$OUT/runs.txt"
}
mkdir -p "$RUN/log"
rm -f "$OUT/sched.txt"
n=0
t0=$(date +%s)
for _ in $(seq 1 "$QUADS"); do
	for k in log nolog nolog log; do
		n=$((n + 1))
		one "$n" "$k"
	done
done
echo "flight-log-ab: $n runs of $S s in $(($(date +%s) - t0)) s (GYR_AB_PIN=${GYR_AB_PIN:-auto})"
if [ "${GYR_AB_ANALYSE:-1}" != 0 ]; then
	"$PY" "$(dirname "$0")/flight-log-ab.py" "$OUT"
fi
