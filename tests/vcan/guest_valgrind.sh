#!/usr/bin/env bash
# gyrod and gyrosim under valgrind memcheck, in the live loop on vcan with
# LCM on: start (config file, design, mlock-free RT fallback), the cycle with
# the publisher thread, a reload applied and one refused (SIGHUP), SIGTERM.
# Asserted: memcheck finds no error and no definite or indirect leak in
# either program (tests/valgrind.supp holds liblcm's one known leak, with
# its stack), and both exit 0.  Valgrind in an emulated guest is slow: the
# loop runs at 200 Hz, overruns are expected and not asserted.
set -euo pipefail
. "$(dirname "$0")/ini-edit.sh"
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_valgrind}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
ip link set vcan0 up
URL="udpm://239.255.76.67:7667?ttl=0"
CONF=$OUT/gyrod.ini
sed -e 's/^rate_hz = .*/rate_hz = 200/' etc/gyrod.ini >"$CONF"
VG=(valgrind --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=3
	--suppressions=tests/valgrind.supp)

"${VG[@]}" --log-file="$OUT/gyrod.vg" "$BUILD/gyrod" --config "$CONF" --lcm-url "$URL" \
	--summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
# up once it has said so ("gyrod VERSION: timer mode at 200 Hz on vcan0 ...")
for i in $(seq 600); do grep -q " mode at " "$OUT/gyrod.err" 2>/dev/null && break; sleep 0.1; done
"${VG[@]}" --log-file="$OUT/gyrosim.vg" "$BUILD/gyrosim" --iface vcan0 --mode realtime \
	--rate 200 --duration 6 --scenario combined --lcm-url "$URL" --lcm-decimate 10 \
	--summary "$OUT/gyrosim.json" >/dev/null 2>&1 &
spid=$!
sleep 3
# applied: a slower observer on channel 0; then refused: a negative one
ini_set_ch0_T "$CONF" 0.06
kill -HUP "$gpid"
sleep 1.5
sed -i 's/^T = 0.06$/T = -1/' "$CONF"
kill -HUP "$gpid"
src=0
wait "$spid" || src=$?
kill -TERM "$gpid"
grc=0
wait "$gpid" || grc=$?
"$PY" - "$OUT" "$grc" "$src" <<'PYEOF'
import json, re, sys
out, grc, src = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ok = True
for prog, rc in (("gyrod", grc), ("gyrosim", src)):
    vg = open("%s/%s.vg" % (out, prog)).read()
    err = re.search(r"ERROR SUMMARY: (\d+) errors", vg)
    lost = {k: int(v.replace(",", "")) for k, v in
            re.findall(r"(definitely|indirectly|possibly) lost: ([\d,]+) bytes", vg)}
    supp = re.search(r"suppressed: ([\d,]+) bytes", vg)
    n_err = int(err.group(1)) if err else -1
    print("result: %s under memcheck: exit %d, %d errors, definitely lost %d B, "
          "indirectly lost %d B (possibly %d B, suppressed %s B)" % (
              prog, rc, n_err, lost.get("definitely", 0), lost.get("indirectly", 0),
              lost.get("possibly", 0), supp.group(1) if supp else "0"))
    ok = (ok and rc == 0 and n_err == 0 and err is not None
          and lost.get("definitely", 0) == 0 and lost.get("indirectly", 0) == 0)
g = json.load(open(out + "/gyrod.json"))
rl = g["reload"]
print("result: gyrod: %d cycles at %.1f Hz of 200 under valgrind, reloads applied %d refused %d"
      % (g["cycles"], g["rate_hz"], rl["applied"], rl["refused"]))
ok = ok and rl["applied"] == 1 and rl["refused"] == 1 and g["cycles"] > 0
sys.exit(0 if ok else 1)
PYEOF
