#!/usr/bin/env bash
# tests/vcan/test_harness.sh -- tests of scripts/vcan-run.sh itself.
#
#   tests/vcan/test_harness.sh [vcan-run.sh options...]
#
# 1. exit status propagation (`true` -> 0, `sh -c 'exit 7'` -> 7), plus the
#    quoting of awkward arguments;
# 2. in ONE vcan-run.sh session (this script re-run with --inside):
#    vcan0 is up, `candump -n 1 vcan0` sees a frame sent with
#    `cansend vcan0 123#DEADBEEF`, UDP multicast to 239.255.76.67:7667 on
#    loopback is received, lcm-logger records an LCM message, and a file is
#    written under out/ in the working tree;
# 3. that file is there on the host afterwards.
# Prints ok/FAIL lines and "N passed, N failed"; exits non-zero on failure.
# Options (e.g. --guest, --native, --verbose) are passed to vcan-run.sh.
set -euo pipefail

# ----------------------------------------------------------- inside the run
if [ "${1:-}" = --inside ]; then
    token=$2 outfile=$3
    pass=0 fail=0
    ok() { echo "ok - inside: $*"; pass=$((pass + 1)); }
    bad() { echo "FAIL - inside: $*"; fail=$((fail + 1)); }
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"; kill $(jobs -p) 2>/dev/null || true' EXIT

    # vcan0 exists and is up.
    if ip -o link show dev vcan0 2>/dev/null | grep -q '[<,]UP[,>]'; then
        ok "vcan0 is up"
    else
        bad "vcan0 is not up: $(ip -o link show 2>&1 | tr '\n' ' ')"
    fi

    # A frame sent with cansend is seen by candump (started first).
    timeout 10 candump -n 1 vcan0 >"$tmp/candump.out" 2>"$tmp/candump.err" &
    dump=$!
    for _ in $(seq 1 50); do
        kill -0 "$dump" 2>/dev/null || break
        cansend vcan0 123#DEADBEEF 2>>"$tmp/cansend.err" || true
        sleep 0.1
    done
    wait "$dump" 2>/dev/null || true
    if grep -Eq 'vcan0 +123 +\[4\] +DE AD BE EF' "$tmp/candump.out"; then
        ok "candump saw cansend's frame: $(tr -s ' ' <"$tmp/candump.out")"
    else
        bad "candump: '$(cat "$tmp/candump.out")' $(cat "$tmp/candump.err" "$tmp/cansend.err" 2>/dev/null)"
    fi

    # UDP multicast on loopback (the LCM default group and port).
    if out=$(timeout 20 python3 - <<'EOF' 2>&1
import socket, struct, sys
grp, port = "239.255.76.67", 7667
rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
rx.bind(("", port))
rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
              struct.pack("4s4s", socket.inet_aton(grp), socket.inet_aton("0.0.0.0")))
rx.settimeout(0.5)
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
for _ in range(20):
    tx.sendto(b"gyrod-vcan-multicast", (grp, port))
    try:
        data, src = rx.recvfrom(1500)
    except socket.timeout:
        continue
    if data == b"gyrod-vcan-multicast":
        print("received from %s:%d" % src)
        sys.exit(0)
sys.exit("no multicast datagram received")
EOF
    ); then
        ok "UDP multicast to 239.255.76.67:7667 on lo: $out"
    else
        bad "UDP multicast: $out"
    fi

    # lcm-logger records an LCM message (hand-made small-message packet:
    # magic "LC02", sequence number, channel name, NUL, payload).
    if command -v lcm-logger >/dev/null 2>&1; then
        lcm-logger -q -f --flush-interval=50 "$tmp/test.lcmlog" >"$tmp/logger.out" 2>&1 &
        logger=$!
        timeout 20 python3 - <<'EOF' || true
import socket, struct, time
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
for seq in range(30):
    pkt = struct.pack(">II", 0x4C433032, seq) + b"GYROD_VCAN_TEST\0" + b"payload"
    tx.sendto(pkt, ("239.255.76.67", 7667))
    time.sleep(0.1)
EOF
        sleep 0.3
        kill -INT "$logger" 2>/dev/null || true
        wait "$logger" 2>/dev/null || true
        if grep -aq GYROD_VCAN_TEST "$tmp/test.lcmlog" 2>/dev/null; then
            ok "lcm-logger recorded channel GYROD_VCAN_TEST ($(stat -c %s "$tmp/test.lcmlog") bytes)"
        else
            bad "lcm-logger recorded nothing: $(cat "$tmp/logger.out")"
        fi
    else
        echo "skip - inside: lcm-logger not installed"
    fi

    # A file in the working tree, checked by the host afterwards.
    mkdir -p "$(dirname "$outfile")"
    if echo "$token" >"$outfile"; then ok "wrote $outfile"; else bad "cannot write $outfile"; fi

    echo "inside: $pass ok, $fail FAIL"
    [ "$fail" -eq 0 ]
    exit
fi

# ------------------------------------------------------------- on the host
HERE=$(cd -- "$(dirname -- "${BASH_SOURCE[0]}")" && pwd -P)
ROOT=$(cd -- "$HERE/../.." && pwd -P)
RUN=$ROOT/scripts/vcan-run.sh
SELF=$HERE/test_harness.sh
cd "$ROOT"

pass=0 fail=0
ok() { echo "ok - $*"; pass=$((pass + 1)); }
bad() { echo "FAIL - $*"; fail=$((fail + 1)); }

# 1. Exit status propagation, and arguments that need quoting.
rc=0; "$RUN" "$@" -- true </dev/null || rc=$?
if [ "$rc" -eq 0 ]; then ok "'true' exits 0"; else bad "'true' gave $rc, want 0"; fi

rc=0
out=$("$RUN" "$@" -- sh -c 'printf "<%s>" "$@"; exit 7' sh "a b" "c'd" '$HOME' '' </dev/null) || rc=$?
if [ "$rc" -eq 7 ]; then ok "\"sh -c 'exit 7'\" exits 7"; else bad "\"sh -c 'exit 7'\" gave $rc, want 7"; fi
want="<a b><c'd><\$HOME><>"
if [ "$out" = "$want" ]; then ok "arguments passed verbatim"; else bad "arguments: got '$out', want '$want'"; fi

# 2. Everything that needs vcan and multicast, in one session.
token="vcan-harness-$$-$(date +%s%N)"
rel=out/vcan-harness/written-in-guest.txt
rm -f -- "$ROOT/$rel"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
rc=0
"$RUN" "$@" -- bash "$SELF" --inside "$token" "$rel" </dev/null | tee "$log" || rc=$?
pass=$((pass + $(grep -c '^ok - inside' "$log" || true)))
fail=$((fail + $(grep -c '^FAIL - inside' "$log" || true)))
if [ "$rc" -ne 0 ]; then bad "the in-session checks exited $rc"; fi

# 3. The file written inside is on the host.
if [ "$(cat "$ROOT/$rel" 2>/dev/null)" = "$token" ]; then
    ok "file written inside is in the host's working tree ($rel)"
else
    bad "file $rel not found on the host, or wrong content"
fi
rm -f -- "$ROOT/$rel"
rmdir "$ROOT/out/vcan-harness" 2>/dev/null || true

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
