#!/usr/bin/env bash
# Identification over vcan: gyrosim runs motors off gyrod's model by +-20 %
# (each of J, n, m, chi, mixed signs per channel), gyrod (sync mode, the
# identification excitation on: [loop] excite_A = 0.02 A) logs through
# lcm-logger, gyroctl identify fits each motor from the log, the model's J,
# the rate and FD taken from the log's GYROD_CONFIG (no --config).  The
# fitted model is written into that gyrod's config and reloaded with SIGHUP
# (the excitation off), and gyrosim's "scale" run (0.12 cN*cm steps at
# 0.6 s under body rates) is flown with it.  Then per model (fitted,
# matched = the plant, nominal) a fresh gyrod (comp.mode = algorithmic,
# comp.friction = startup, as gyroctl evaluate runs scale) gets the model by
# SIGHUP before its first flight (the start-up friction window is kept
# across reloads, so the logging gyrod's would be the identification
# run's), flies scale, and lcm-logger records it: the peak |gamma| after the
# step, and the compensation ratio, its published rates against gyrosim's
# truth tick by tick, control (rate_uncorrected, k_d i / H_nom, what
# comp.mode = none publishes, the control current being the same) over
# algorithmic (rate) error rms, t >= 0.5 s.  gyroctl evaluate gives the
# same offline.  Asserted (tests/vcan/summary.py identify): every ratio
# (n/J, m/J, chi/J, M/J) within 1 % of the plant's; the design from the
# log; each reload applied; with the fitted model (both gyrods) the peak
# |gamma| and the compensation ratios (vcan and offline) within 5 % of the
# matched model's.  The nominal model's figures are reported beside.
. "$(dirname "$0")/lib.sh"
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
PLANT=(--plant-J 0.036,0.024,0.036 --plant-n 0.16,0.24,0.24 --plant-m 14.4,9.6,9.6
	--plant-chi 0.8,1.2,0.8)
SIM=("$BUILD/gyrosim" --iface vcan0 --mode lockstep --rate 1000 --noise --seed 3
	--sync-timeout-ms 5000 "${PLANT[@]}")
INI="$RUN/gyrod.ini"
epids=()
# the plant as tests/vcan/summary.py identify and model_sets read it
echo '{"J": [0.036, 0.024, 0.036], "n": [0.16, 0.24, 0.24], "m": [14.4, 9.6, 9.6],
 "chi": [0.8, 1.2, 0.8]}' >"$OUT/plant.json"

# ini KEY=VALUE...: set [section] keys of $INI in place (SECTION.KEY=VALUE)
ini() {
	"$PY" - "$INI" "$@" <<'PYEOF'
import re, sys
path, sets = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
lines, sec, done = open(path).read().split("\n"), None, set()
for i, l in enumerate(lines):
    m = re.match(r"^\[(.*)\]\s*$", l)
    if m:
        sec = m.group(1)
        continue
    for sk, v in sets:
        s, k = sk.rsplit(".", 1)
        if s == sec and re.match(r"^%s\s*=" % re.escape(k), l):
            lines[i] = "%s = %s" % (k, v)
            done.add(sk)
missing = [sk for sk, _ in sets if sk not in done]
if missing:
    sys.exit("ini: not in the file: %s" % missing)
open(path, "w").write("\n".join(lines))
PYEOF
}

cp etc/gyrod.ini "$INI"
ini loop.mode=sync loop.sync_timeout_s=300 loop.excite_A=0.02 loop.excite_hold_s=0.1 \
	"lcm.url=$URL"
cleanup() { kill "${lpid:-}" "${gpid:-}" "${epids[@]}" 2>/dev/null || true; }
trap cleanup EXIT
lcm-logger -f --lcm-url="$URL" "$RUN/log.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.5
"$BUILD/gyrod" --config "$INI" --summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
sleep 0.2
"${SIM[@]}" --scenario paper --duration 6 --summary "$OUT/sim_ident.json" >/dev/null
sleep 0.5
kill "$lpid"
wait "$lpid" 2>/dev/null || true
lpid=
"$BUILD/gyroctl" identify "$RUN/log.lcm" --json >"$OUT/identify.json"

# reload N [ERR]: SIGHUP to $gpid, then N "reloaded" lines expected in its
# stderr ERR (gyrod.err)
reload() {
	local err=${2:-$OUT/gyrod.err}
	kill -HUP "$gpid"
	for _ in $(seq 100); do
		[ "$(grep -c 'gyrod: reloaded' "$err" || true)" -ge "$1" ] && return 0
		grep -q 'reload refused' "$err" && break
		sleep 0.1
	done
	echo "guest_identify: reload $1 not applied:" >&2
	cat "$err" >&2
	return 1
}
model_sets() { # the model from identify.json (fitted) or the plant (matched)
	"$PY" - "$OUT/identify.json" "$1" "$OUT/plant.json" <<'PYEOF'
import json, sys
fit, which = json.load(open(sys.argv[1])), sys.argv[2]
plant = json.load(open(sys.argv[3]))
nominal = {"J": 0.03, "n": 0.2, "m": 12.0, "chi": 1.0}
for c in fit["channels"]:
    j = c["channel"]
    for k in ("J", "n", "m", "chi"):
        v = (c["model"][k] if which == "fitted" else plant[k][j] if which == "matched"
             else nominal[k])
        print("channel.%d.%s=%.10g" % (j, k, v))
PYEOF
}
# offline (gyroctl evaluate): the same plant, the three models, the noise
# seed, beside the guest's runs (lockstep is deterministic at any speed)
for which in fitted matched nominal; do
	# shellcheck disable=SC2046
	"$BUILD/gyroctl" evaluate --scenario scale --draws 0 --json --seed 3 "${PLANT[@]}" \
		$(model_sets "$which" | sed 's/^/--set /') >"$OUT/offline_$which.json" &
	epids+=($!)
done

# the gyrod that logged, the fitted model reloaded (the excitation off)
# shellcheck disable=SC2046
ini loop.excite_A=0 $(model_sets fitted)
reload 1
"${SIM[@]}" --scenario scale --duration 1.5 --truth "$OUT/truth_reloaded.csv" \
	--summary "$OUT/sim_reloaded.json" >/dev/null
kill -TERM "$gpid"
wait "$gpid" || true
gpid=
cp "$INI" "$OUT/gyrod.ini"

# Per model, a fresh gyrod with comp.mode = algorithmic and the start-up
# friction window (as evaluate runs scale), the model by SIGHUP before its
# first cycle (applied after that cycle: tick 0 runs on the nominal model),
# one 2 s scale run logged: the peak |gamma| and the compensation ratio.
INI="$RUN/comp_base.ini"
cp etc/gyrod.ini "$INI"
ini loop.mode=sync loop.sync_timeout_s=300 comp.mode=algorithmic comp.friction=startup \
	"lcm.url=$URL"
INI="$RUN/comp.ini"
for which in fitted matched nominal; do
	lcm-logger -f --lcm-url="$URL" "$RUN/comp_$which.lcm" >/dev/null 2>&1 &
	lpid=$!
	cp "$RUN/comp_base.ini" "$INI"
	err="$OUT/gyrod_comp_$which.err"
	"$BUILD/gyrod" --config "$INI" >/dev/null 2>"$err" &
	gpid=$!
	wait_gyrod "$err"
	# shellcheck disable=SC2046
	ini $(model_sets "$which")
	reload 1 "$err"
	"${SIM[@]}" --scenario scale --duration 2 --truth "$OUT/truth_comp_$which.csv" \
		--summary "$OUT/sim_comp_$which.json" >/dev/null
	kill -TERM "$gpid"
	wait "$gpid" || true
	gpid=
	sleep 0.5
	kill "$lpid"
	wait "$lpid" 2>/dev/null || true
	lpid=
	# into $RUN first: log2csv keeps an existing file (an earlier run's)
	"$BUILD/gyroctl" log2csv "$RUN/comp_$which.lcm" GYROD_CYCLE \
		--out "$RUN/cycle_comp_$which.csv"
	cp "$RUN/cycle_comp_$which.csv" "$OUT/"
done
for p in "${epids[@]}"; do
	wait "$p"
done

if "$PY" tests/vcan/summary.py identify "$OUT"; then
	rm -rf "$RUN"
else
	mv "$RUN"/*.lcm "$OUT"/ 2>/dev/null || true
	rm -rf "$RUN"
	echo "guest_identify: failed; the logs are in $OUT/*.lcm" >&2
	exit 1
fi
