#!/usr/bin/env bash
# A babbling node (issue 11): SocketCAN has no access control, so any node
# may send on gyrod's sensor ids.  gyrod in timer mode at 1 kHz, gyrosim
# real-time, 10 s of the paper's run; from 1 s to 7 s a babbling node sends
# random frames (random id, length and payload) every 0.5 ms
# (tests/vcan/babble.py, seeded) and cangen random payloads on each SENSOR
# id every 2 ms.  The babble starts once the loop runs, as a node failing in
# flight would.  The random ids skip the sensor block's command ids
# (COMMAND, CORRECTION, COMMAND_FD): the block obeys any frame there, and a
# node writing the motors' commands is outside what gyrod can defend (its
# garbage would kick the plant whatever gyrod does; docs/daemon.md).  The
# 6 s window is the shell's: Python takes seconds to start in the emulated
# guest, so the random-id stream covers part of it (babble.log says how
# much) and cangen's SENSOR-id streams all of it.  gyrod must gate the garbage, hold the
# untrusted channels at 0 A and recover when it stops.  Asserted: the
# plant's peak gamma (gyrosim's truth) below the open loop's 0.01588 rad
# over the whole run, the channels flagged untrusted while it lasted, and
# control back after it: the last 0.5 s peak below half the open loop's.
. "$(dirname "$0")/lib.sh"
gens=()
stop_gens() {
	if [ "${#gens[@]}" -gt 0 ]; then
		kill "${gens[@]}" 2>/dev/null || true
		wait "${gens[@]}" 2>/dev/null || true
	fi
	gens=()
}
trap stop_gens EXIT
"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --rt-prio 80 --no-lcm \
	--summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
wait_gyrod "$OUT/gyrod.err"
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --rate 1000 --duration 10 --scenario paper \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json" &
spid=$!
sleep 1
PYTHONUNBUFFERED=1 "$PY" tests/vcan/babble.py vcan0 0.5 30 --seed 1 --skip 0x110 0x111 0x118 \
	>"$OUT/babble.log" &
gens+=($!)
for id in 100 101 102; do
	cangen vcan0 -g 2 -I "$id" -L 8 -D r &
	gens+=($!)
done
# the window is the shell's: 6 s of babble, however long Python takes to start
sleep 6
stop_gens
cat "$OUT/babble.log"
wait "$spid"
kill -TERM "$gpid"
wait "$gpid"
"$PY" tests/vcan/summary.py babble "$OUT/gyrod.json" "$OUT/truth.csv"
