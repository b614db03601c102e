#!/usr/bin/env bash
# gyrod as a daemon, without systemd: a Python listener stands in for the
# service manager's notify socket (NOTIFY_SOCKET, WATCHDOG_USEC=1 s), and
# the config file is reloaded with SIGHUP while gyrosim drives the loop:
#   - a valid change (channel.0 T) is applied between cycles;
#   - an invalid one (T = -1) is refused with FILE:LINE: reason, the old
#     design keeps running;
#   - a change that needs a restart (rate_hz) is refused;
#   - SIGTERM stops it; READY=1, STATUS=, WATCHDOG=1, RELOADING=1 and
#     STOPPING=1 must all have arrived on the notify socket.
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/ini-edit.sh"
IF=vcan0
ip link set "$IF" up
SOCK=/tmp/gyrod-notify.sock
CONF=$OUT/gyrod.ini
rm -f "$SOCK" "$OUT/notify.log"
sed -e 's/^url = .*/url = none/' -e 's/^rate_hz = .*/rate_hz = 500/' etc/gyrod.ini >"$CONF"

"$PY" tests/vcan/summary.py daemon_notify "$SOCK" "$OUT/notify.log" &
lpid=$!
for i in $(seq 50); do [ -S "$SOCK" ] && break; sleep 0.1; done

NOTIFY_SOCKET=$SOCK WATCHDOG_USEC=1000000 "$BUILD/gyrod" --config "$CONF" --mode timer \
	--summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
"$BUILD/gyrosim" --iface "$IF" --mode timer --rate 500 --duration 7 --scenario paper \
	--summary "$OUT/gyrosim.json" >/dev/null 2>&1 &
spid=$!
sleep 1.5
# valid: a slower observer on channel 0
ini_set_ch0_T "$CONF" 0.06
kill -HUP "$gpid"
wait_line "$OUT/gyrod.err" "reloaded .*: new design handed to the loop"
sleep 0.5 # the new design runs a while before the next reload
# invalid: a negative time constant (its line is reported)
sed -i 's/^T = 0.06$/T = -1/' "$CONF"
badline=$(grep -n '^T = -1$' "$CONF" | cut -d: -f1)
kill -HUP "$gpid"
wait_line "$OUT/gyrod.err" "reload refused: .*:$badline:"
# valid, but rate_hz cannot change without a restart
sed -i -e 's/^T = -1$/T = 0.06/' -e 's/^rate_hz = .*/rate_hz = 250/' "$CONF"
kill -HUP "$gpid"
wait "$spid" || true
kill -TERM "$gpid"
wait "$gpid"
wait "$lpid" || true
cat "$OUT/gyrod.err"

"$PY" tests/vcan/summary.py daemon "$OUT/gyrod.json" "$OUT/gyrod.err" "$OUT/notify.log" "$CONF" "$badline"
