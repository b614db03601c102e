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
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_babble}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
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
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
sleep 0.2
$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --rate 1000 --duration 10 --scenario paper \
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
"$PY" - "$OUT/gyrod.json" "$OUT/truth.csv" <<'PYEOF'
import csv, json, sys
s = json.load(open(sys.argv[1]))
rows = list(csv.DictReader(open(sys.argv[2])))
t = [float(r["t"]) for r in rows]
g = [max(abs(float(r["gamma%d" % j])) for j in range(3)) for r in rows]
peak = max(g)
end = t[-1]
peak_last = max(x for x, tt in zip(g, t) if tt >= end - 0.5)
peak_babble = max(x for x, tt in zip(g, t) if 1.0 <= tt <= 7.0)
sv, rx = s["supervisor"], s["rx"]
print("result: babble: %.1f Hz achieved, %d samples, rejected: %d gated, %d distrusted, "
      "%d bad value, %d bad length, %d repeat; %d jumps; untrusted ticks %s; %d supervisor "
      "trips; plant peak gamma %.5f rad over the run (open loop 0.01588), %.5f while "
      "babbling, %.5f in the last 0.5 s" % (
          s["rate_hz"], rx["samples"], sv["rx_gated"], sv["rx_distrusted"], rx["bad_value"],
          rx["bad_len"], rx["seq_repeat"], rx["seq_jump"], sv["untrusted_ticks"], sv["trips"],
          peak, peak_babble, peak_last))
ok = (peak < 0.01588 and min(sv["untrusted_ticks"]) > 0 and peak_last < 0.01588 / 2
      and len(rows) > 5000)
sys.exit(0 if ok else 1)
PYEOF
