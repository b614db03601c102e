#!/usr/bin/env bash
# bench/guest.sh BUILD OUTDIR SECONDS - the bench's parts that need a kernel
# with vcan; runs inside scripts/vcan-run.sh (a QEMU TCG guest on this
# machine).  One after the other in the same guest, so each pair is measured
# in the same environment and the same run:
#   1. wake-up lateness at 1 kHz: cyclictest against gyrod (alone, no
#      simulator), without and with SCHED_FIFO 80, SECONDS each;
#   2. SENSOR -> COMMAND latency (bench/canlat) against gyrod and against
#      bench/canreply: sync mode (reaction to SYNC) and timer mode (sample
#      age when the command goes out).
# Raw results land in OUTDIR; bench/report.py turns them into the table.
# Every figure is reported, never checked: a failed part leaves its file
# missing and the report says so.
set -uo pipefail
BUILD=${1:?BUILD}
OUT=${2:?OUTDIR}
SECS=${3:-10}
mkdir -p "$OUT"
rm -f "$OUT"/*.json "$OUT"/*.hist "$OUT"/*.log

log() { printf 'bench-guest: %s\n' "$*" >&2; }

{
	printf '{"mode":"%s","kernel":"%s","cpus":%s,' "${GYROD_VCAN_ACTIVE:-unknown}" \
		"$(uname -r)" "$(nproc)"
	printf '"cpu_model":"%s","cyclictest":"%s"}\n' \
		"$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)" \
		"$(cyclictest --help 2>&1 | sed -n '1s/.*V \{0,1\}\([0-9][0-9.]*\).*/\1/p')"
} >"$OUT/env.json"

# gyrod unpinned (its default pins the loop: [rt] cpu = auto), as cyclictest
# and canreply run here: like against like
UNPIN="--set rt.cpu=-1"
# 1. lateness: cyclictest (its histogram, 1 us bins) and gyrod (its summary)
for pol in other fifo; do
	if [ $pol = fifo ]; then ct_prio=(-p 80); gd_prio=(--rt-prio 80); else ct_prio=(); gd_prio=(); fi
	log "cyclictest $pol ${SECS}s"
	cyclictest -q -D "$SECS" -i 1000 "${ct_prio[@]}" -m -h 20000 \
		--histfile="$OUT/cyclictest_$pol.hist" >"$OUT/cyclictest_$pol.log" 2>&1 ||
		log "cyclictest $pol failed (see $OUT/cyclictest_$pol.log)"
	log "gyrod $pol ${SECS}s"
	"$BUILD/gyrod" --iface vcan0 --no-lcm --mlock --duration "$SECS" "${gd_prio[@]}" $UNPIN \
		--summary "$OUT/gyrod_$pol.json" >/dev/null 2>"$OUT/gyrod_$pol.log" ||
		log "gyrod $pol failed (see $OUT/gyrod_$pol.log)"
done

# 2. latency.  Responders at SCHED_FIFO 80, canlat at 70 (as gyrosim in the
# vcan tests).
stop_pid() { kill -TERM "$1" 2>/dev/null; wait "$1" 2>/dev/null; }
lat_count=$((SECS * 150))
lat_secs=$(((SECS + 1) / 2))

log "latency: gyrod --mode sync, $lat_count stimuli"
"$BUILD/gyrod" --iface vcan0 --mode sync --no-lcm --mlock --rt-prio 80 --sync-timeout 30 $UNPIN \
	>/dev/null 2>"$OUT/lat_gyrod_sync.log" &
pid=$!
sleep 0.5
chrt -f 70 "$BUILD/bench/canlat" --mode sync --count "$lat_count" --rate 500 \
	--label gyrod_sync >"$OUT/lat_gyrod_sync.json" 2>>"$OUT/lat_gyrod_sync.log" ||
	log "canlat gyrod sync failed"
stop_pid $pid

log "latency: canreply (sync), $lat_count stimuli"
"$BUILD/bench/canreply" --trigger sync --rt-prio 80 >/dev/null 2>"$OUT/lat_reply_sync.log" &
pid=$!
sleep 0.5
chrt -f 70 "$BUILD/bench/canlat" --mode sync --count "$lat_count" --rate 500 \
	--label canreply_sync >"$OUT/lat_reply_sync.json" 2>>"$OUT/lat_reply_sync.log" ||
	log "canlat canreply sync failed"
stop_pid $pid

log "latency: gyrod --mode timer, ${lat_secs}s"
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --no-lcm --mlock --rt-prio 80 $UNPIN \
	>/dev/null 2>"$OUT/lat_gyrod_timer.log" &
pid=$!
sleep 0.5
chrt -f 70 "$BUILD/bench/canlat" --mode free --duration "$lat_secs" \
	--label gyrod_timer >"$OUT/lat_gyrod_timer.json" 2>>"$OUT/lat_gyrod_timer.log" ||
	log "canlat gyrod timer failed"
stop_pid $pid

log "latency: canreply (sensor), ${lat_secs}s"
"$BUILD/bench/canreply" --trigger sensor --rt-prio 80 >/dev/null 2>"$OUT/lat_reply_free.log" &
pid=$!
sleep 0.5
chrt -f 70 "$BUILD/bench/canlat" --mode free --duration "$lat_secs" \
	--label canreply_free >"$OUT/lat_reply_free.json" 2>>"$OUT/lat_reply_free.log" ||
	log "canlat canreply free failed"
stop_pid $pid
# empty files are failures: leave them missing
for f in "$OUT"/*.json; do [ -s "$f" ] || rm -f "$f"; done
exit 0
