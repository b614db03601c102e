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
set -euo pipefail
. "$(dirname "$0")/ini-edit.sh"
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_daemon}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
IF=vcan0
ip link set "$IF" up
SOCK=/tmp/gyrod-notify.sock
CONF=$OUT/gyrod.ini
rm -f "$SOCK" "$OUT/notify.log"
sed -e 's/^url = .*/url = none/' -e 's/^rate_hz = .*/rate_hz = 500/' etc/gyrod.ini >"$CONF"

"$PY" - "$SOCK" "$OUT/notify.log" <<'PYEOF' &
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
with open(sys.argv[2], "w", buffering=1) as log:
    while True:
        msg = s.recv(4096).decode()
        log.write(msg.replace("\n", " | ") + "\n")
        if msg.startswith("STOPPING=1"):
            break
PYEOF
lpid=$!
for i in $(seq 50); do [ -S "$SOCK" ] && break; sleep 0.1; done

NOTIFY_SOCKET=$SOCK WATCHDOG_USEC=1000000 "$BUILD/gyrod" --config "$CONF" --mode timer \
	--summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
"$BUILD/gyrosim" --iface "$IF" --mode realtime --rate 500 --duration 7 --scenario paper \
	--summary "$OUT/gyrosim.json" >/dev/null 2>&1 &
spid=$!
sleep 1.5
# valid: a slower observer on channel 0
ini_set_ch0_T "$CONF" 0.06
kill -HUP "$gpid"
sleep 1.5
# invalid: a negative time constant (its line is reported)
sed -i 's/^T = 0.06$/T = -1/' "$CONF"
badline=$(grep -n '^T = -1$' "$CONF" | cut -d: -f1)
kill -HUP "$gpid"
sleep 1.5
# valid, but rate_hz cannot change without a restart
sed -i -e 's/^T = -1$/T = 0.06/' -e 's/^rate_hz = .*/rate_hz = 250/' "$CONF"
kill -HUP "$gpid"
wait "$spid" || true
kill -TERM "$gpid"
wait "$gpid"
wait "$lpid" || true
cat "$OUT/gyrod.err"

"$PY" - "$OUT/gyrod.json" "$OUT/gyrod.err" "$OUT/notify.log" "$CONF" "$badline" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
err = open(sys.argv[2]).read()
note = open(sys.argv[3]).read().splitlines()
conf, badline = sys.argv[4], sys.argv[5]
kinds = lambda k: sum(1 for l in note if l.startswith(k) or (" | " + k) in l)
checks = [
    ("one reload applied", s["reload"]["applied"] == 1),
    ("two reloads refused", s["reload"]["refused"] == 2),
    ("refusal names FILE:LINE and the reason",
     "%s:%s: T: -1 is out of range" % (conf, badline) in err),
    ("rate change refused as needing a restart", "rate_hz changed: that needs a restart" in err),
    ("READY=1 sent", kinds("READY=1") >= 1),
    ("STATUS= sent", kinds("STATUS=") >= 1),
    ("WATCHDOG=1 kicked (>= 20 in ~6 s)", kinds("WATCHDOG=1") >= 20),
    ("RELOADING=1 per SIGHUP", kinds("RELOADING=1") == 3),
    ("STOPPING=1 at the end", kinds("STOPPING=1") == 1),
    ("the loop kept running", s["cycles"] > 1000 and s["rx"]["samples"] > 1000),
]
for name, ok in checks:
    print(("ok:   " if ok else "FAIL: ") + name)
print("result: daemon: reloads applied %d refused %d; notify READY %d STATUS %d WATCHDOG %d "
      "RELOADING %d STOPPING %d; %d cycles, %d samples"
      % (s["reload"]["applied"], s["reload"]["refused"], kinds("READY=1"), kinds("STATUS="),
         kinds("WATCHDOG=1"), kinds("RELOADING=1"), kinds("STOPPING=1"), s["cycles"],
         s["rx"]["samples"]))
sys.exit(0 if all(ok for _, ok in checks) else 1)
PYEOF
