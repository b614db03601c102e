#!/usr/bin/env bash
# Faults on the bus, against a running gyrod (timer mode, 500 Hz):
#   1. garbage on gyrod's own ids with cansend while no plant runs: wrong
#      lengths (SENSOR_0, SYNC), gamma out of range (SENSOR_1), a repeated
#      counter (SENSOR_2): each rejected and counted exactly;
#   2. gyrosim (real time) drives the loop; vcan0 goes down for ~1.5 s and
#      comes back: gyrod keeps running, counts the outage, its channels go
#      stale then dead (zero current), and after `up` samples are accepted
#      again and the observers restart;
#   3. vcan0 is deleted and created again: gyrod reopens its socket on the
#      new interface and accepts frames sent there.
# Unknown ids never reach gyrod: the kernel filter passes only its ids.
# gyrod publishes GYROD_HEALTH (lcm-logger records it): the last health
# message logged must carry the same rejection and link counters as
# gyrod's exit summary (none of them changes in the last 0.5 s).
# The guest is emulated and slow: counts are asserted, timing is not.
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0"
IF=vcan0
ip link set "$IF" up

lcm-logger -f -c GYROD_HEALTH --lcm-url="$URL" "$OUT/health.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.3
"$BUILD/gyrod" --iface "$IF" --mode timer --rate 500 --lcm-url "$URL" --lcm-split 0 \
	--lcm-decimate 1000 --summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"

# 1. garbage (gyrosim not running, so the counts are exact)
for i in 1 2 3 4 5; do cansend "$IF" 100#0102; done              # SENSOR_0, 2 bytes
for i in 1 2; do cansend "$IF" 080#01020304; done                # SYNC, 4 bytes
for i in 1 2 3; do cansend "$IF" 101#00000000808D5B07; done      # gamma 0.6 rad > 0.5
cansend "$IF" 102#0000000010270005                               # gamma 1 mrad, counter 5
cansend "$IF" 102#0000000010270005                               # the same counter again
sleep 0.5

# 2. the plant, and the link going down and up under it
"$BUILD/gyrosim" --iface "$IF" --mode timer --rate 500 --duration 8 --scenario paper \
	--summary "$OUT/gyrosim.json" >"$OUT/gyrosim.out" 2>"$OUT/gyrosim.err" &
spid=$!
sleep 2.5
ip link set "$IF" down
echo "link down at $(date +%s.%N)" >>"$OUT/events"
sleep 1.5
ip link set "$IF" up
echo "link up at $(date +%s.%N)" >>"$OUT/events"
wait "$spid" || echo "gyrosim exited $?" >>"$OUT/events"
sleep 0.3

# 3. the interface deleted and created again (a new index): gyrod reopens
# its socket; three valid SENSOR_0 frames sent afterwards are accepted
ip link del "$IF"
sleep 0.5
ip link add dev "$IF" type vcan
ip link set "$IF" up
wait_line "$OUT/gyrod.err" "re-created" 3 || true
cansend "$IF" 100#00000000102700A0
cansend "$IF" 100#00000000102700A1
cansend "$IF" 100#00000000102700A2
sleep 0.5
kill -TERM "$gpid"
wait "$gpid"
sleep 0.3
kill "$lpid"
wait "$lpid" 2>/dev/null || true
cat "$OUT/gyrod.err"
"$BUILD/gyroctl" log2csv "$OUT/health.lcm" GYROD_HEALTH --out "$OUT/health.csv" --force

"$PY" tests/vcan/summary.py faults "$OUT/gyrod.json" "$OUT/gyrod.err" "$OUT/health.csv"
