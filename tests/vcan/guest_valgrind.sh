#!/usr/bin/env bash
# gyrod and gyrosim under valgrind memcheck, in the live loop on vcan with
# LCM on: start (config file, design, mlock-free RT fallback), the cycle with
# the publisher thread, a reload applied and one refused (SIGHUP), SIGTERM.
# Asserted: memcheck finds no error and no definite or indirect leak in
# either program (tests/valgrind.supp holds liblcm's one known leak, with
# its stack), and both exit 0.  Valgrind in an emulated guest is slow: the
# loop runs at 200 Hz, overruns are expected and not asserted.
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/ini-edit.sh"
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
wait_gyrod "$OUT/gyrod.err" 60 || true
"${VG[@]}" --log-file="$OUT/gyrosim.vg" "$BUILD/gyrosim" --iface vcan0 --mode timer \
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
"$PY" tests/vcan/summary.py valgrind "$OUT" "$grc" "$src"
