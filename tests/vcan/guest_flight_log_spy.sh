#!/usr/bin/env bash
# lcm-spy shows gyrod's own log, played by lcm-logplayer: real tools.
#   1. gyrod and gyrosim run the loop for 3 s; gyrod publishes on memq://
#      (nothing on the network) and writes its own log into a tmpfs; a
#      SIGHUP reload in the middle adds a second GYROD_CONFIG;
#   2. lcm-spy (Debian's lcm.spy.Spy with the project's types jar, the
#      probe of guest_lcm_spy.sh) starts under Xvfb and listens; once it is
#      up, lcm-logplayer plays the log onto UDP multicast;
#   3. the probe reads lcm-spy's table: every channel the log holds (gyroctl
#      log2csv's listing), GYROD_CONFIG and GYROD_CYCLE among them, with
#      messages, the type lcm-spy looked up in the types jar equal to the one
#      gyroctl read from the log, nothing undecodable; GYROD_CONFIG twice.
# A screenshot with GYROD_CONFIG's viewer open is kept ($OUT/lcm-spy-log.png).
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/ini-edit.sh"
URL="udpm://239.255.76.67:7667?ttl=0"
RUN=$(mktemp -d)
pids=()
# lcm-spy's JVM on one emulated vCPU falls behind the player in bursts: with
# the default socket buffer (212992 bytes) it lost about a quarter of the
# messages.  Java's LCM takes no recv_buf_size from the URL, so the default
# is raised for this test (and put back after).
rmem=$(sysctl -n net.core.rmem_default 2>/dev/null || echo)
[ -z "$rmem" ] || sysctl -qw net.core.rmem_default=8388608 net.core.rmem_max=16777216 || true
# stopped and waited for: nothing of this test outlives it
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait; rm -rf "$RUN"
	[ -z "$rmem" ] || sysctl -qw net.core.rmem_default="$rmem" || true' EXIT

# 1. a run with its own log, and one reload
CONF=$RUN/gyrod.ini
cp etc/gyrod.ini "$CONF"
mkdir "$RUN/log"
"$BUILD/gyrod" --config "$CONF" --iface vcan0 --lcm-url memq:// --lcm-split 25 \
	--set log.dir="$RUN/log" --summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"
"$BUILD/gyrosim" --iface vcan0 --mode realtime --duration 3 --scenario combined --no-lcm \
	>/dev/null 2>&1 &
spid=$!
sleep 1.5
ini_set_ch0_T "$CONF" 0.06
kill -HUP "$gpid"
wait_line "$OUT/gyrod.err" "reloaded .*: new design handed to the loop"
wait "$spid"
kill -TERM "$gpid"
wait "$gpid"
LOG=$RUN/log/gyrod-000001.lcm
"$BUILD/gyroctl" log2csv "$LOG" >"$OUT/channels.csv"
cat "$OUT/channels.csv"

# 2. lcm-spy listening, lcm-logplayer playing the log (as guest_lcm_spy.sh:
# the JVM on the last vCPU alone, C1 only; see there why)
last=$(($(nproc) - 1))
rest=0-$((last > 0 ? last - 1 : 0))
taskset -c "$rest" Xvfb :43 -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
pids+=($!)
cp=$(CLASSPATH_ONLY=1 scripts/lcm-spy.sh)
DISPLAY=:43 timeout 420 taskset -c "$last" java -XX:TieredStopAtLevel=1 -XX:ErrorFile="$OUT/hs_err_%p.log" \
	-Djava.net.preferIPv4Stack=true -Dprobe.view=GYROD_CONFIG -Dprobe.until="$RUN/played" \
	-Dprobe.viewer.ms=4000 --add-exports java.desktop/sun.swing=ALL-UNNAMED -cp "$cp:$BUILD/tests/java" \
	SpyProbe 300 "$OUT/lcm-spy-log.png" --lcm-url="$URL" >"$OUT/probe.txt" 2>"$OUT/probe.err" &
jpid=$!
pids+=("$jpid")
wait_line "$OUT/probe.err" '^probe: [0-9]+ ms: lcm-spy up' 240
# its subscription is made in Spy's constructor, before main returns
taskset -c "$rest" lcm-logplayer --lcm-url="$URL" "$LOG" >"$OUT/logplayer.out" 2>&1
sleep 1
touch "$RUN/played"
rc=0
wait "$jpid" || rc=$?
if [ "$rc" -ne 0 ]; then
	echo "lcm-spy's JVM exited with status $rc; its stderr ($OUT/probe.err):"
	head -20 "$OUT/probe.err"
	exit "$rc"
fi
echo "result: lcm-spy probe (ms since the JVM started): $(sed -n 's/^probe: //p' "$OUT/probe.err" | paste -sd ';' | sed 's/;/; /g')"
"$PY" tests/vcan/summary.py flight_log_spy "$OUT/probe.txt" "$OUT/channels.csv"
