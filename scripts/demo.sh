#!/usr/bin/env bash
# The closed-loop demo, run where vcan0 is up (make demo runs it through
# scripts/vcan-run.sh):
#   1. gyrosim alone for 1.5 s (real-time, paper scenario, no controller on
#      the bus): the open-loop hunting, measured on the same bus;
#   2. gyrod (timer mode, 1 kHz) and gyrosim (real-time, 1 kHz) for 10 s,
#      recorded by lcm-logger (GYROD_CYCLE every cycle, the per-type
#      channels at 10 Hz, the truth at 100 Hz), by gyrod's own log
#      (OUT/gyrod-000001.lcm) and candump;
#   3. the log exported with gyroctl log2csv, replayed with gyrod --replay,
#      plotted, and summarised in OUT/summary.json;
#   4. the bus: candump's frames counted at their worst case
#      (scripts/candump-busload.py), can-utils' canbusload on vcan0 during
#      the run, and gyrod --check-config's computed budget, side by side in
#      OUT/busload.json.
# GYR_DEMO_FD=1: CAN FD (gyrod --fd, gyrosim --fd); GYR_DEMO_GYROD_ARGS:
# more gyrod options (e.g. --set comp.mode=circuit).
# usage: scripts/demo.sh BUILD OUT [DURATION_S]
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/demo}
DUR=${3:-${GYR_DEMO_DURATION:-10}}
RATE=${GYR_DEMO_RATE:-1000}
PY=${GYR_PYTHON:-/usr/bin/python3}
FD=()
[ "${GYR_DEMO_FD:-0}" = 1 ] && FD=(--fd)
# shellcheck disable=SC2206 # word-split on purpose
GARGS=(${GYR_DEMO_GYROD_ARGS:-})
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
rm -f "$OUT"/*.lcm "$OUT"/*.csv "$OUT"/*.json "$OUT"/*.png "$OUT"/candump.log \
	"$OUT"/canbusload.txt
# The run writes to local memory (the guest's tmpfs) and the results are
# moved to OUT afterwards: in the QEMU guest OUT is a 9p share, and file
# writes through it during the run would steal the loop's CPU.
RUN=$(mktemp -d)

# Room for bursts on the loopback multicast socket (we are root in the guest
# or in our own namespace; harmless where not permitted).
sysctl -qw net.core.rmem_max=16777216 net.core.rmem_default=4194304 2>/dev/null || true

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap 'cleanup; rm -rf "$RUN"' EXIT

echo "demo: open loop (gyrosim alone, 1.5 s)" >&2
"$BUILD/gyrosim" --iface vcan0 --mode timer --rate "$RATE" --duration 1.5 \
	--scenario paper --truth "$RUN/openloop_truth.csv" --summary "$RUN/openloop_gyrosim.json" \
	--no-lcm "${FD[@]}" >/dev/null

echo "demo: closed loop (gyrod + gyrosim, ${DUR} s at ${RATE} Hz)" >&2
# SCHED_FIFO where permitted: gyrod 80, the plant 70, the logger 60; the
# publisher threads stay SCHED_OTHER.  Each falls back to normal scheduling.
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
$(rt 60) lcm-logger -f --lcm-url="$URL" "$RUN/demo.lcm" >/dev/null 2>"$RUN/lcm-logger.err" &
pids+=($!)
candump -L -r 4194304 vcan0 >"$RUN/candump.log" &
pids+=($!)
# canbusload's own worst-case figure, one line a second (bit rate: gyrod's
# default [can] bitrate)
stdbuf -oL canbusload vcan0@1000000 >"$RUN/canbusload.txt" 2>&1 &
pids+=($!)
sleep 0.5
# gyrod also records its own log (docs/lcm.md, "gyrod's own log") into the
# run's directory: OUT/gyrod-000001.lcm afterwards, beside lcm-logger's
"$BUILD/gyrod" --iface vcan0 --mode timer --rate "$RATE" --rt-prio 80 --mlock \
	--lcm-url "$URL" --summary "$RUN/gyrod.json" --set log.dir="$RUN" "${FD[@]}" "${GARGS[@]}" \
	>/dev/null 2>"$RUN/gyrod.err" &
gyrod_pid=$!
sleep 0.2
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --rate "$RATE" --duration "$DUR" \
	--scenario paper --truth "$RUN/truth.csv" --summary "$RUN/gyrosim.json" \
	--lcm-url "$URL" --lcm-decimate 10 "${FD[@]}" >/dev/null
# gyrod outlives the plant (it stops on SIGTERM, sending zero currents first)
kill -TERM "$gyrod_pid"
wait "$gyrod_pid"
sleep 0.5
cleanup
pids=()
wait 2>/dev/null || true
mv "$RUN"/* "$OUT"/

for ch in GYROD_CYCLE GYROD_RAW GYROD_OBSERVER GYROD_COMMAND GYROD_RATE GYROD_TIMING GYROD_HEALTH \
	GYROSIM_TRUTH; do
	"$BUILD/gyroctl" log2csv "$OUT/demo.lcm" "$ch" --out "$OUT/$ch.csv" 2>>"$OUT/log2csv.err"
done
# gyrod's own log: its cycles, for the share beside lcm-logger's
"$BUILD/gyroctl" log2csv "$OUT/gyrod-000001.lcm" >"$OUT/own_channels.csv"
"$BUILD/gyroctl" log2csv "$OUT/gyrod-000001.lcm" GYROD_CYCLE --out "$OUT/own_GYROD_CYCLE.csv" \
	2>>"$OUT/log2csv.err"
"$BUILD/gyrod" --replay "$OUT/demo.lcm" --replay-out "$OUT/replay.lcm" --rate "$RATE" \
	"${FD[@]}" "${GARGS[@]}" \
	>"$OUT/replay.json"
"$PY" scripts/demo-report.py "$OUT"
# the computed budget of the same configuration, then the measured figures
"$BUILD/gyrod" --check-config etc/gyrod.ini --rate "$RATE" "${FD[@]}" "${GARGS[@]}" \
	>"$OUT/check.json"
"$PY" scripts/candump-busload.py "$OUT/candump.log" --budget "$OUT/check.json" \
	--canbusload "$OUT/canbusload.txt" --json "$OUT/busload.json"
