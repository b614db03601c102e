#!/usr/bin/env bash
# LCM end to end: gyrod and gyrosim on vcan publish, lcm-logger records,
# gyroctl log2csv exports, gyrod --replay recomputes.  Asserted: nothing is
# lost silently (every message pushed into gyrod's ring is published, the
# ring drops none), the log holds most cycles (what lcm-logger keeps in an
# emulated guest swings between ~93 % and ~99.9 % with the host's load: the
# figure is reported, only > 50 % asserted), log2csv's last row is what gyrod
# reported at exit, and the replay reproduces every logged estimate, command,
# rate and acceleration exactly (on failure the log is kept in $OUT).
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
$(rt 60) lcm-logger -f --lcm-url="$URL" "$RUN/log.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.5
"$BUILD/gyrod" --iface vcan0 --rt-prio 80 --lcm-url "$URL" --summary "$RUN/gyrod.json" \
	>/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --duration 3 --scenario combined \
	--lcm-url "$URL" --lcm-decimate 10 >/dev/null 2>&1
kill -TERM "$gpid"
wait "$gpid"
sleep 0.5
kill "$lpid"
wait "$lpid" 2>/dev/null || true
"$BUILD/gyroctl" log2csv "$RUN/log.lcm" GYROD_CYCLE --out "$RUN/cycle.csv"
"$BUILD/gyrod" --replay "$RUN/log.lcm" >"$RUN/replay.json"
mv "$RUN"/gyrod.json "$RUN"/replay.json "$OUT"/
if "$PY" tests/vcan/summary.py lcm_log "$OUT/gyrod.json" "$RUN/cycle.csv" "$OUT/replay.json"
then
	rm -rf "$RUN"
else
	# the log and the export stay for a look (they are the evidence)
	mv "$RUN"/log.lcm "$RUN"/cycle.csv "$OUT"/
	rm -rf "$RUN"
	echo "guest_lcm_log: failed; the log is in $OUT/log.lcm" >&2
	exit 1
fi
