#!/usr/bin/env bash
# Identification over vcan: gyrosim runs motors off gyrod's model by +-20 %
# (each of J, n, m, chi, mixed signs per channel), gyrod (sync mode, the
# identification excitation on: [loop] excite_A = 0.02 A) logs through
# lcm-logger, gyroctl identify fits each motor from the log.  Then the
# fitted model is written into gyrod's config and reloaded with SIGHUP (the
# excitation off), and gyrosim's "scale" run (0.12 cN*cm steps at 0.6 s
# under body rates) is flown with it, with the matched model (= the plant)
# and with the nominal one, each after its own SIGHUP.  Asserted: every
# ratio (n/J, m/J, chi/J, M/J) within 1 % of the plant's; each reload
# applied; the peak |gamma| after the step with the fitted model within 5 %
# of the matched model's.  The nominal model's figure is reported beside.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_identify}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
mkdir -p "$OUT"
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
PLANT=(--plant-J 0.036,0.024,0.036 --plant-n 0.16,0.24,0.24 --plant-m 14.4,9.6,9.6
	--plant-chi 0.8,1.2,0.8)
SIM=("$BUILD/gyrosim" --iface vcan0 --mode lockstep --rate 1000 --noise --seed 3
	--sync-timeout-ms 5000 "${PLANT[@]}")
INI="$RUN/gyrod.ini"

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
cleanup() { kill "${lpid:-}" "${gpid:-}" 2>/dev/null || true; }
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
"$BUILD/gyroctl" identify "$RUN/log.lcm" --json --config "$INI" >"$OUT/identify.json"

# reload: N expected "reloaded" lines in gyrod's stderr
reload() {
	kill -HUP "$gpid"
	for _ in $(seq 100); do
		[ "$(grep -c 'gyrod: reloaded' "$OUT/gyrod.err" || true)" -ge "$1" ] && return 0
		grep -q 'reload refused' "$OUT/gyrod.err" && break
		sleep 0.1
	done
	echo "guest_identify: reload $1 not applied:" >&2
	cat "$OUT/gyrod.err" >&2
	return 1
}
model_sets() { # the model from identify.json (fitted) or the plant (matched)
	"$PY" - "$OUT/identify.json" "$1" <<'PYEOF'
import json, sys
fit, which = json.load(open(sys.argv[1])), sys.argv[2]
plant = {"J": (0.036, 0.024, 0.036), "n": (0.16, 0.24, 0.24), "m": (14.4, 9.6, 9.6),
         "chi": (0.8, 1.2, 0.8)}
nominal = {"J": 0.03, "n": 0.2, "m": 12.0, "chi": 1.0}
for c in fit["channels"]:
    j = c["channel"]
    for k in ("J", "n", "m", "chi"):
        v = (c["model"][k] if which == "fitted" else plant[k][j] if which == "matched"
             else nominal[k])
        print("channel.%d.%s=%.10g" % (j, k, v))
PYEOF
}
n=0
for which in fitted matched nominal; do
	# shellcheck disable=SC2046
	ini loop.excite_A=0 $(model_sets "$which")
	n=$((n + 1))
	reload "$n"
	"${SIM[@]}" --scenario scale --duration 1.5 --truth "$OUT/truth_$which.csv" \
		--summary "$OUT/sim_$which.json" >/dev/null
done
kill -TERM "$gpid"
wait "$gpid" || true
gpid=
cp "$INI" "$OUT/gyrod.ini"

if "$PY" - "$OUT" <<'PYEOF'
import csv, json, sys
out = sys.argv[1]
fit = json.load(open(out + "/identify.json"))
plant = {"J": (0.036, 0.024, 0.036), "n": (0.16, 0.24, 0.24), "m": (14.4, 9.6, 9.6),
         "chi": (0.8, 1.2, 0.8)}
worst, lines = 0.0, []
for c in fit["channels"]:
    j = c["channel"]
    J = plant["J"][j]
    true = {"n_J": plant["n"][j] / J, "m_J": plant["m"][j] / J, "chi_J": plant["chi"][j] / J,
            "M_J": 0.12 / J}
    err = {k: c[k]["value"] / v - 1 for k, v in true.items()}
    worst = max(worst, max(abs(e) for e in err.values()))
    lines.append("ch%d " % j + " ".join("%s %+.2f%%" % (k, 100 * e) for k, e in err.items()))

def peak(which):
    p = [0.0, 0.0, 0.0]
    for r in csv.DictReader(open("%s/truth_%s.csv" % (out, which))):
        if float(r["t"]) >= 0.6:
            for j in range(3):
                p[j] = max(p[j], abs(float(r["gamma%d" % j])))
    return p

pk = {w: peak(w) for w in ("fitted", "matched", "nominal")}
rel = {w: [a / b - 1 for a, b in zip(pk[w], pk["matched"])] for w in ("fitted", "nominal")}
timeouts = sum(json.load(open("%s/sim_%s.json" % (out, w)))["command_timeouts"]
               for w in ("ident", "fitted", "matched", "nominal"))
print("result: identify from %d of %d cycles (%d runs): %s; worst |error| %.2f %%; "
      "peak |gamma| after the step vs the matched model: fitted %s, nominal %s; "
      "command timeouts %d" % (
          fit["ticks_fitted"], fit["cycles"], fit["runs"], "; ".join(lines), 100 * worst,
          " ".join("%+.2f%%" % (100 * r) for r in rel["fitted"]),
          " ".join("%+.2f%%" % (100 * r) for r in rel["nominal"]), timeouts))
ok = worst <= 0.01 and all(abs(r) <= 0.05 for r in rel["fitted"])
sys.exit(0 if ok else 1)
PYEOF
then
	rm -rf "$RUN"
else
	mv "$RUN"/log.lcm "$OUT"/ 2>/dev/null || true
	rm -rf "$RUN"
	echo "guest_identify: failed; the log is in $OUT/log.lcm" >&2
	exit 1
fi
