#!/usr/bin/env bash
# Sync mode over vcan: gyrosim (lockstep, paper scenario) drives gyrod with
# SYNC frames; the trajectory must equal gyroctl's sampled-data run at the
# same rate up to the codec's quantisation.
. "$(dirname "$0")/lib.sh"
"$BUILD/gyroctl" simulate --scenario paper --rate 1000 --csv "$OUT/ref.csv" --force >"$OUT/ref.json"
"$BUILD/gyrod" --iface vcan0 --mode sync --rate 1000 --sync-timeout 3 \
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
# The comparison is of a lockstep run: gyrosim waits for every tick's
# commands (up to 5 s; the default 100 ms is shorter than the emulated
# guest's worst stalls, and a tick that times out runs on old commands).
"$BUILD/gyrosim" --iface vcan0 --mode sync --rate 1000 --scenario paper --duration 1 \
	--sync-timeout 5 --truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid" 2>/dev/null || true
wait "$gpid"
traj=0
"$PY" tests/vcan/compare_traj.py "$OUT/truth.csv" "$OUT/ref.csv" || traj=$?
# gyrod saw every tick's samples: no stale ticks, nothing rejected; and
# gyrosim had every tick's commands in time (the run was lockstep)
"$PY" tests/vcan/summary.py sync_loop "$OUT/gyrod.json" "$OUT/gyrosim.json"
exit "$traj"
