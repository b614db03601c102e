#!/usr/bin/env bash
# Faults on the bus, against a running gyrod (timer mode, 500 Hz):
#   1. garbage on gyrod's own ids with cansend while no plant runs: wrong
#      lengths (SENSOR_0, SYNC), gamma out of range (SENSOR_1), a repeated
#      counter (SENSOR_2): each rejected and counted exactly;
#   2. gyrosim (real time) drives the loop; vcan0 goes down for ~1.5 s and
#      comes back: gyrod keeps running, counts the outage, its channels go
#      stale then dead (zero current), and after `up` samples are accepted
#      again and the observers restart;
#   3. vcan0 is deleted and created again: gyrod reopens its socket on the
#      new interface and accepts frames sent there.
# Unknown ids never reach gyrod: the kernel filter passes only its ids.
# gyrod publishes GYROD_HEALTH (lcm-logger records it): the last health
# message logged must carry the same rejection and link counters as
# gyrod's exit summary (none of them changes in the last 0.5 s).
# The guest is emulated and slow: counts are asserted, timing is not.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_faults}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0"
mkdir -p "$OUT"
IF=vcan0
ip link set "$IF" up

lcm-logger -f -c GYROD_HEALTH --lcm-url="$URL" "$OUT/health.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.3
"$BUILD/gyrod" --iface "$IF" --mode timer --rate 500 --lcm-url "$URL" --lcm-split 0 \
	--lcm-decimate 1000 --summary "$OUT/gyrod.json" >/dev/null 2>"$OUT/gyrod.err" &
gpid=$!
sleep 1

# 1. garbage (gyrosim not running, so the counts are exact)
for i in 1 2 3 4 5; do cansend "$IF" 100#0102; done              # SENSOR_0, 2 bytes
for i in 1 2; do cansend "$IF" 080#01020304; done                # SYNC, 4 bytes
for i in 1 2 3; do cansend "$IF" 101#00000000808D5B07; done      # gamma 0.6 rad > 0.5
cansend "$IF" 102#0000000010270005                               # gamma 1 mrad, counter 5
cansend "$IF" 102#0000000010270005                               # the same counter again
sleep 0.5

# 2. the plant, and the link going down and up under it
"$BUILD/gyrosim" --iface "$IF" --mode realtime --rate 500 --duration 8 --scenario paper \
	--summary "$OUT/gyrosim.json" >"$OUT/gyrosim.out" 2>"$OUT/gyrosim.err" &
spid=$!
sleep 2.5
ip link set "$IF" down
echo "link down at $(date +%s.%N)" >>"$OUT/events"
sleep 1.5
ip link set "$IF" up
echo "link up at $(date +%s.%N)" >>"$OUT/events"
wait "$spid" || echo "gyrosim exited $?" >>"$OUT/events"
sleep 0.3

# 3. the interface deleted and created again (a new index): gyrod reopens
# its socket; three valid SENSOR_0 frames sent afterwards are accepted
ip link del "$IF"
sleep 0.5
ip link add dev "$IF" type vcan
ip link set "$IF" up
for i in $(seq 30); do grep -q "re-created" "$OUT/gyrod.err" && break; sleep 0.1; done
cansend "$IF" 100#00000000102700A0
cansend "$IF" 100#00000000102700A1
cansend "$IF" 100#00000000102700A2
sleep 0.5
kill -TERM "$gpid"
wait "$gpid"
sleep 0.3
kill "$lpid"
wait "$lpid" 2>/dev/null || true
cat "$OUT/gyrod.err"
"$BUILD/gyroctl" log2csv "$OUT/health.lcm" GYROD_HEALTH --out "$OUT/health.csv" --force

"$PY" - "$OUT/gyrod.json" "$OUT/gyrod.err" "$OUT/health.csv" <<'PYEOF'
import csv, json, re, sys
s = json.load(open(sys.argv[1]))
err = open(sys.argv[2]).read()
hrows = list(csv.DictReader(open(sys.argv[3])))
h = {k: int(v) for k, v in hrows[-1].items()} if hrows else {}
rx, link, ch = s["rx"], s["link"], s["channels"]
down = re.findall(r"is down.*so far: (\d+)", err)
back = re.findall(r"is back after ([0-9.]+) s \(samples accepted so far: (\d+)\)", err)
after = int(back[0][1]) if back else 0
reopen = re.findall(r"re-created; socket reopened \(samples accepted so far: (\d+)\)", err)
after = (int(reopen[-1]) if reopen else rx["samples"]) - after
after_reopen = rx["samples"] - int(reopen[-1]) if reopen else 0
checks = [
    ("bad_len == 7 (5 short SENSOR_0 + 2 short SYNC)", rx["bad_len"] == 7),
    ("bad_value == 3 (gamma 0.6 rad)", rx["bad_value"] == 3),
    ("seq_repeat >= 1 (repeated counter)", rx["seq_repeat"] >= 1),
    ("link down_events >= 1", link["down_events"] >= 1),
    ("link recoveries >= 1", link["recoveries"] >= 1),
    ("link is up at the end", not link["down"]),
    ("the outage was logged", len(down) >= 1 and len(back) >= 1),
    ("sends refused while down (tx netdown > 0)", s["tx"]["netdown"] + rx["netdown"] > 0),
    ("every channel went dead (zero current) in the outage", all(c["dead_ticks"] > 0 for c in ch)),
    ("every observer restarted after it", all(c["observer_restarts"] >= 1 for c in ch)),
    ("samples accepted again after up", after > 100),
    ("socket reopened on the re-created interface", link["reopens"] >= 1 and len(reopen) >= 1),
    ("the 3 frames sent after it accepted", after_reopen == 3),
    ("GYROD_HEALTH logged", len(hrows) > 10),
    ("health link counters = summary (down %s, recovered %s, reopens %s, up %s)" % (
        h.get("link_down_events"), h.get("link_recoveries"), h.get("link_reopens"),
        h.get("link_up")),
     h.get("link_down_events") == link["down_events"] and
     h.get("link_recoveries") == link["recoveries"] and
     h.get("link_reopens") == link["reopens"] and h.get("link_up") == 1),
    ("health tx_netdown / rx_netdown = summary (%s / %s)" % (h.get("tx_netdown"),
                                                             h.get("rx_netdown")),
     h.get("tx_netdown") == s["tx"]["netdown"] and h.get("rx_netdown") == rx["netdown"]),
    ("health rejections = summary (bad_len %s, bad_value %s)" % (h.get("rx_bad_len"),
                                                                 h.get("rx_bad_value")),
     h.get("rx_bad_len") == rx["bad_len"] and h.get("rx_bad_value") == rx["bad_value"]),
    ("health link_down_us within 0.1 s of the summary's down_s (%s us)" % h.get("link_down_us"),
     abs(h.get("link_down_us", -1e9) * 1e-6 - link["down_s"]) < 0.1),
]
for name, ok in checks:
    print(("ok:   " if ok else "FAIL: ") + name)
print("result: faults: bad_len %d, bad_value %d, seq_repeat %d, seq_jump %d, link down %d / "
      "recovered %d (%.2f s down, %d checks), tx netdown %d, rx netdown %d, dead ticks %s, "
      "observer restarts %s, samples after up %d of %d; re-created interface: %d reopen(s), "
      "%d samples after"
      % (rx["bad_len"], rx["bad_value"], rx["seq_repeat"], rx["seq_jump"], link["down_events"],
         link["recoveries"], link["down_s"], link["down_checks"], s["tx"]["netdown"],
         rx["netdown"], [c["dead_ticks"] for c in ch], [c["observer_restarts"] for c in ch],
         after, rx["samples"], link["reopens"], after_reopen))
sys.exit(0 if all(ok for _, ok in checks) else 1)
PYEOF
