#!/usr/bin/env bash
# gyrod's own log ([log], docs/lcm.md "gyrod's own log"), in the guest:
#   1. a run logging into a tmpfs directory: every cycle gyrod ran is in its
#      own log (>= 99.99 %), GYROD_CONFIG first; gyroctl log2csv lists the
#      channels; gyrod --replay takes the design from GYROD_CONFIG and
#      reproduces the run; lcm-logplayer plays the log back onto LCM and
#      lcm-logger records the GYROD_CYCLE batches again;
#   2. the same run without a log: the cycle's lateness p99 beside it;
#   3. disk full: a 256 KiB tmpfs fills within a second; write errors
#      counted, no crash, the loop keeps its cycles; space freed during the
#      run: logging resumes in a new file;
#   4. a read-only directory (a read-only bind mount): open failures
#      counted, state failing, the loop runs on; in the same run gyrosim is
#      stopped for 0.3 s (SIGSTOP): the ticks it caught up without sending
#      are flagged sent=0 in its truth and counted in its summary.
# Results on "result:" lines; the evidence stays in $OUT.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_flight_log}"
PY=${GYR_PYTHON:-/usr/bin/python3}
URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608"
DUR=${GYR_FLIGHT_LOG_S:-3}
mkdir -p "$OUT"
rm -rf "${OUT:?}"/*
RUN=$(mktemp -d)
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }
mounts=()
cleanup() {
	for m in "${mounts[@]}"; do umount "$m" 2>/dev/null || true; done
	rm -rf "$RUN"
}
trap cleanup EXIT

# run NAME [gyrod options...]: gyrod with the plant for DUR s
run() {
	local name=$1
	shift
	"$BUILD/gyrod" --iface vcan0 --rt-prio 80 --lcm-url "$URL" --summary "$RUN/$name.json" \
		"$@" >/dev/null 2>"$RUN/$name.err" &
	local gpid=$!
	sleep 0.3
	$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode realtime --duration "$DUR" \
		--scenario combined --no-lcm --truth "$RUN/$name.truth.csv" \
		--summary "$RUN/$name.sim.json" >/dev/null 2>"$RUN/$name.sim.err" &
	local spid=$!
	if [ -n "${STALL_SIM:-}" ]; then # a stall of the plant: SIGSTOP for 0.3 s
		sleep 1
		kill -STOP "$spid"
		sleep 0.3
		kill -CONT "$spid"
	fi
	wait "$spid"
	kill -TERM "$gpid"
	wait "$gpid"
}

# 1. logging
mkdir "$RUN/log"
run logged --set log.dir="$RUN/log"
ls -l "$RUN/log" >"$OUT/logged.ls"
LOG="$RUN/log/gyrod-000001.lcm"
"$BUILD/gyroctl" log2csv "$LOG" >"$OUT/channels.csv"
"$BUILD/gyroctl" log2csv "$LOG" GYROD_CYCLE --out "$RUN/cycle.csv" 2>/dev/null
"$BUILD/gyroctl" log2csv "$LOG" GYROD_CONFIG --out "$OUT/config.csv" 2>/dev/null
"$BUILD/gyrod" --replay "$LOG" >"$OUT/replay.json" 2>"$OUT/replay.err"
# lcm-logplayer onto LCM, lcm-logger records it again
lcm-logger -f --lcm-url="$URL" "$RUN/played.lcm" >/dev/null 2>&1 &
lpid=$!
sleep 0.5
lcm-logplayer --lcm-url="$URL" "$LOG" >/dev/null 2>&1
sleep 0.5
kill "$lpid"
wait "$lpid" 2>/dev/null || true
"$BUILD/gyroctl" log2csv "$RUN/played.lcm" >"$OUT/played_channels.csv"
# first event's channel, with liblcm's reader via lcm-logplayer's format: the
# C reader in gyroctl lists in file order
head -2 "$OUT/channels.csv" | tail -1 >"$OUT/first_channel.txt"

# 2. the same without a log
run unlogged --set log.dir=none

# 3. disk full: a 256 KiB tmpfs (the log writes ~0.5 MB/s); freed at 1.5 s
mkdir "$RUN/full"
mount -t tmpfs -o size=256k tmpfs "$RUN/full"
mounts+=("$RUN/full")
( sleep 1.8; rm -f "$RUN"/full/gyrod-*.lcm ) &
run full --set log.dir="$RUN/full" --set log.max_size_mb=0.2
ls -l "$RUN/full" >"$OUT/full.ls"

# 4. a read-only directory: a read-only bind mount (chmod does not stop root)
mkdir "$RUN/ro"
mount --bind "$RUN/ro" "$RUN/ro"
mounts+=("$RUN/ro")
mount -o remount,ro,bind "$RUN/ro"
STALL_SIM=1 run ro --set log.dir="$RUN/ro"

cp "$RUN"/*.json "$RUN"/*.err "$OUT"/
cp "$RUN/cycle.csv" "$OUT"/
"$PY" - "$RUN" "$OUT" "$DUR" <<'PYEOF'
import csv, json, sys, os
run, out = sys.argv[1], sys.argv[2]
g = {n: json.load(open(os.path.join(run, n + ".json")))
     for n in ("logged", "unlogged", "full", "ro")}
ok = True
def check(cond, what):
    global ok
    if not cond:
        print("FAILED: " + what)
        ok = False
# 1
L = g["logged"]
fl = L["flight_log"]
rows = list(csv.DictReader(open(os.path.join(run, "cycle.csv"))))
ticks = len({int(r["tick"]) for r in rows})
frac = ticks / L["cycles"]
chans = {r["channel"]: r for r in csv.DictReader(open(os.path.join(out, "channels.csv")))}
played = {r["channel"]: r for r in csv.DictReader(open(os.path.join(out, "played_channels.csv")))}
rep = json.load(open(os.path.join(out, "replay.json")))["replay"]
rerr = open(os.path.join(out, "replay.err")).read()
first = open(os.path.join(out, "first_channel.txt")).read().split(",")[0]
print("result: own log: %d of %d cycles (%.5f), %d events, %d bytes, %d files, %d dropped, "
      "%d write errors; first message %s; %s" % (
          ticks, L["cycles"], frac, fl["events"], fl["bytes"], fl["files"], fl["dropped"],
          fl["write_errors"], first, ", ".join("%s %s" % (k, v["messages"]) for k, v in chans.items())))
check(frac >= 0.9999, "own log holds >= 99.99 % of the cycles")
check(fl["dropped"] == 0 and fl["write_errors"] == 0 and fl["state"] == "writing",
      "no message lost by the log")
check(first == "GYROD_CONFIG" and chans["GYROD_CONFIG"]["type"] == "config_t",
      "GYROD_CONFIG first")
check("the design from the log's GYROD_CONFIG" in rerr and "differs" not in rerr,
      "replay designs from GYROD_CONFIG: " + rerr.strip())
exact = all(rep[k] == 0 for k in ("max_diff_gamma", "max_diff_x3", "max_diff_current",
                                  "max_diff_rate"))
print("result: replay of the own log: %d ticks compared, %d resyncs, exact %s" % (
    rep["compared"], rep["resyncs"], exact))
check(exact and rep["resyncs"] == 0, "replay exact on a gapless log")
pc = int(played.get("GYROD_CYCLE", {}).get("messages", 0))
lc = int(chans["GYROD_CYCLE"]["messages"])
print("result: lcm-logplayer -> lcm-logger: %d of %d GYROD_CYCLE batches, %s GYROD_CONFIG" % (
    pc, lc, played.get("GYROD_CONFIG", {}).get("messages", 0)))
check(pc >= 0.5 * lc, "lcm-logplayer plays the log")
# 2
p99l, p99u = L["lateness_us"]["p99"], g["unlogged"]["lateness_us"]["p99"]
print("result: lateness p99 %.1f us logging, %.1f us not (%+.1f %%); overruns %d vs %d" % (
    p99l, p99u, 100.0 * (p99l - p99u) / p99u if p99u else 0.0, L["overruns"],
    g["unlogged"]["overruns"]))
# 3
F = g["full"]["flight_log"]
print("result: disk full: %d write errors (errno %d), %d dropped, %d events, %d files, "
      "state %s at exit; %d cycles, %d overruns" % (
          F["write_errors"], F["last_errno"], F["dropped"], F["events"], F["files"], F["state"],
          g["full"]["cycles"], g["full"]["overruns"]))
check(F["write_errors"] >= 1 and F["last_errno"] == 28, "ENOSPC counted")
check(F["files"] >= 2, "logging resumed in a new file after space returned")
# the loop's share of its periods it ran (the rest skipped as overruns):
# the host's load sets it, so a fault of the log must not take it below
# half, nor end the run early (each run lasts the plant's DUR s and more)
def kept(n):
    return g[n]["cycles"] / float(g[n]["cycles"] + g[n]["skipped"])
def ran_on(n):
    return kept(n) >= 0.5 and g[n]["elapsed_s"] >= DUR
DUR = float(sys.argv[3])
check(ran_on("full"), "the loop kept its cycles on a full disk")
ferr = open(os.path.join(run, "full.err")).read()
check("No space left" in ferr and "resumed in" in ferr, "stderr says it failed and resumed")
# 4
R = g["ro"]["flight_log"]
print("result: read-only dir: %d open failures (errno %d), state %s, %d dropped; %d cycles" % (
    R["open_failures"], R["last_errno"], R["state"], R["dropped"], g["ro"]["cycles"]))
print("result: periods run (the rest skipped as overruns): logging %.3f, not %.3f, disk full %.3f, "
      "read-only %.3f; run lengths %s s" % (
          kept("logged"), kept("unlogged"), kept("full"), kept("ro"),
          " ".join("%.2f" % g[n]["elapsed_s"] for n in ("logged", "unlogged", "full", "ro"))))
check(R["open_failures"] >= 1 and R["last_errno"] == 30 and R["state"] == "failing",
      "EROFS counted")
check(ran_on("ro"), "the loop ran on")
sim = json.load(open(os.path.join(run, "ro.sim.json")))
tr = list(csv.DictReader(open(os.path.join(run, "ro.truth.csv"))))
unsent = sum(1 for r in tr if r["sent"] == "0")
cu = sim.get("catchup_ticks", -1)
print("result: gyrosim stopped 0.3 s: %d truth rows sent=0, summary catchup_ticks %d, stalls %d, "
      "longest %d ticks" % (unsent, cu, sim.get("stalls", -1), sim.get("longest_stall_ticks", -1)))
check(unsent == cu and cu >= 200 and sim.get("stalls", 0) >= 1
      and sim.get("longest_stall_ticks", 0) >= 200, "gyrosim flags and counts its catch-up ticks")
sys.exit(0 if ok else 1)
PYEOF
