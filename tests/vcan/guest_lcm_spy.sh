#!/usr/bin/env bash
# lcm-spy beside a live run: gyrod and gyrosim run the closed loop on vcan
# and publish on LCM; lcm-spy (Debian's lcm.spy.Spy with the project's types
# jar, as scripts/lcm-spy.sh starts it) runs under Xvfb.  A probe in the same
# JVM reads lcm-spy's channel table after a while: every gyrod channel must
# be there, typed, receiving, with nothing undecodable.  A screenshot is kept
# (docs/img/lcm-spy.png is one from this test).
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0"
pids=()
# stopped and waited for: nothing of this test outlives it
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait' EXIT

# The JVM gets the last vCPU to itself (see below); the X server and the loop
# share the others.
last=$(($(nproc) - 1))
rest=0-$((last > 0 ? last - 1 : 0))
taskset -c "$rest" Xvfb :42 -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
pids+=($!)
taskset -c "$rest" "$BUILD/gyrod" --iface vcan0 --rate 500 --lcm-url "$URL" --lcm-split 25 >/dev/null 2>&1 &
pids+=($!)
taskset -c "$rest" "$BUILD/gyrosim" --iface vcan0 --mode timer --rate 500 --duration 300 --scenario combined \
	--lcm-url "$URL" --lcm-decimate 10 >/dev/null 2>&1 &
pids+=($!)
# the probe runs lcm-spy exactly as scripts/lcm-spy.sh does, plus itself
# (compiled on the host by make: javac is slow in an emulated guest)
# The JVM is pinned to one vCPU and compiles with C1 only.  Under QEMU's
# multi-threaded TCG, HotSpot's patching of compiled code while another vCPU
# runs it crashed the JVM in about one run in four (SIGSEGV at a method's
# patched entry, "jmp" to the not-entrant stub; hs_err kept in $OUT).  On one
# vCPU the patch and its execution are ordered, and C1-only code is seldom
# made not-entrant at all.  Nothing of lcm-spy itself changes.
cp=$(CLASSPATH_ONLY=1 scripts/lcm-spy.sh)
DISPLAY=:42 timeout 420 taskset -c "$last" java -XX:TieredStopAtLevel=1 -XX:ErrorFile="$OUT/hs_err_%p.log" -Djava.net.preferIPv4Stack=true -Dprobe.view="${GYR_SPY_VIEW:-GYROD_OBSERVER}" \
	--add-exports java.desktop/sun.swing=ALL-UNNAMED -cp "$cp:$BUILD/tests/java" SpyProbe \
	"${GYR_SPY_SECONDS:-45}" "$OUT/lcm-spy.png" --lcm-url="$URL" >"$OUT/probe.txt" 2>"$OUT/probe.err" ||
	{
		rc=$?
		echo "lcm-spy's JVM exited with status $rc; its stderr ($OUT/probe.err):"
		head -20 "$OUT/probe.err"
		for f in "$OUT"/hs_err_*.log; do
			[ -e "$f" ] && grep -m3 -E '^# +(SIGSEGV|SIGBUS|SIGILL|Problematic|J |C )|^Host:' "$f"
		done
		exit "$rc"
	}
echo "result: lcm-spy probe (ms since the JVM started): $(sed -n 's/^probe: //p' "$OUT/probe.err" | paste -sd ';' | sed 's/;/; /g')"
"$PY" tests/vcan/summary.py lcm_spy "$OUT/probe.txt"
