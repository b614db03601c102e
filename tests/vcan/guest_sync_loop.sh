#!/usr/bin/env bash
# Sync mode over vcan: gyrosim (lockstep, paper scenario) drives gyrod with
# SYNC frames; the trajectory must equal gyroctl's sampled-data run at the
# same rate up to the codec's quantisation.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_sync_loop}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
"$BUILD/gyroctl" simulate --scenario paper --rate 1000 --csv "$OUT/ref.csv" >"$OUT/ref.json"
"$BUILD/gyrod" --iface vcan0 --mode sync --rate 1000 --sync-timeout 3 \
	--summary "$OUT/gyrod.json" >/dev/null &
gpid=$!
"$BUILD/gyrosim" --iface vcan0 --mode lockstep --rate 1000 --scenario paper --duration 1 \
	--truth "$OUT/truth.csv" --summary "$OUT/gyrosim.json"
kill -TERM "$gpid" 2>/dev/null || true
wait "$gpid"
"$PY" tests/vcan/compare_traj.py "$OUT/truth.csv" "$OUT/ref.csv"
# gyrod saw every tick's samples: no stale ticks, nothing rejected
"$PY" - "$OUT/gyrod.json" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
stale = sum(c["stale_ticks"] for c in s["channels"])
rej = s["rx"]["bad_len"] + s["rx"]["bad_value"] + s["rx"]["seq_repeat"] + s["rx"]["unknown_id"]
print("result: gyrod sync cycles %d, stale ticks %d, rejected %d" % (s["cycles"], stale, rej))
sys.exit(0 if s["cycles"] >= 1000 and stale == 0 and rej == 0 else 1)
PYEOF
