#!/usr/bin/env bash
# Faults injected by gyrosim into its own sensor stream (--fault), against
# gyrod in sync mode (lockstep: deterministic, so the counts are exact).
# Each run is the paper scenario on all three channels for 0.4 s; a channel
# without a fault is the clean reference of the faulted ones (the three
# channels are identical otherwise).
#   drop     1 frame in 4 (ch 0) and 10 % at random (ch 1): a seq jump per
#            gap, the channel stale (observer predicts) for each missing tick,
#            no dead tick;
#   corrupt  too short (ch 0), gamma out of range (ch 1): rejected and counted
#            exactly; an FD frame on SENSOR_2 never reaches gyrod's classic
#            socket: it counts as lost frames;
#   stall    ch 2 silent for 50 ms: stale for hold_max_s, then dead (zero
#            command, NO_DATA in STATUS), one observer restart when it returns;
#   stuck    the frame repeated (ch 0): seq_repeat rejects; the value frozen
#            with the counter still counting (ch 1): with the default
#            stuck_after_s = 0 gyrod does not notice (the test reports what it
#            costs); with stuck_after_s = 20 ms (a second run) the 20th repeat
#            and all after it are rejected, the channel predicts for 20 ms,
#            then goes dead, and restarts when the value moves again;
#   burst    ch 0's frames held and sent 5 at a time: all accepted, the newest
#            used: the trajectory equals a run where the 4 older frames of
#            each burst were dropped, byte for byte.
# Link down/up is tests/vcan/guest_faults.sh.
set -euo pipefail
: "${BUILD:=build}" "${OUT:=out/vcan-test/guest_sim_faults}"
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
rm -f "$OUT"/*.json "$OUT"/*.csv "$OUT"/*.err "$OUT"/*.log "$OUT/times"
IF=vcan0
ip link set "$IF" up
DUR=0.4
: >"$OUT/empty.ini"
"$BUILD/gyrod" --check-config "$OUT/empty.ini" >"$OUT/config.json"

# run NAME [GYROSIM ARGS...]: gyrod (sync) against gyrosim (lockstep) with faults
run() {
	local name=$1 gpid i t0
	shift
	t0=$(date +%s%N)
	# shellcheck disable=SC2086 # GARGS: extra gyrod options, word-split
	# STATUS on every cycle (tx_status_hz = the rate): the stall run reads
	# each cycle's STATUS flags from candump
	"$BUILD/gyrod" --iface "$IF" --mode sync --rate 1000 --sync-timeout 5 --no-lcm \
		--set can.tx_status_hz=1000 ${GARGS:-} \
		--summary "$OUT/$name.gyrod.json" >/dev/null 2>"$OUT/$name.gyrod.err" &
	gpid=$!
	for i in $(seq 100); do # its socket is open once it says so (bounded: 10 s)
		grep -q " mode at " "$OUT/$name.gyrod.err" && break
		sleep 0.1
	done
	"$BUILD/gyrosim" --iface "$IF" --mode lockstep --rate 1000 --duration "$DUR" \
		--scenario paper --start-timeout-s 10 --sync-timeout-ms 5000 \
		--truth "$OUT/$name.truth.csv" \
		--summary "$OUT/$name.sim.json" "$@" 2>"$OUT/$name.sim.err" ||
		{ cat "$OUT/$name.sim.err"; kill -TERM "$gpid"; wait "$gpid" || true; return 1; }
	kill -TERM "$gpid" 2>/dev/null || true
	wait "$gpid"
	echo "$name $(((($(date +%s%N) - t0) / 1000000))) ms" >>"$OUT/times"
}

run drop --fault drop:0:0.05:0.2:1/4 --fault drop:1:0.05:0.2:10%
run corrupt --fault corrupt:0:0.05:0.005:len --fault corrupt:1:0.1:0.007:value \
	--fault corrupt:2:0.15:0.003:fd
# The stall run also records gyrod's STATUS frames (id 0x122): line-buffered,
# with a large socket buffer (the emulated guest can starve candump), and
# stopped once it has one per gyrod cycle (bounded: 5 s).
stdbuf -oL candump -L -r 4194304 "$IF,122:7FF" >"$OUT/stall.status.log" 2>/dev/null &
cpid=$!
sleep 0.3
run stall --fault stall:2:0.1:0.05
cycles=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["cycles"])' \
	"$OUT/stall.gyrod.json")
for i in $(seq 50); do
	[ "$(grep -c '#' "$OUT/stall.status.log")" -ge "$cycles" ] && break
	sleep 0.1
done
kill -INT "$cpid" 2>/dev/null || true
wait "$cpid" || true
run stuck --fault stuck:0:0.1:0.01:frame --fault stuck:1:0.05:0.1:value
GARGS="--set loop.stuck_after_s=0.02" run stuck_on --fault stuck:1:0.05:0.1:value
run burst --fault burst:0:0.05:0.1:5
run burst_ref --fault drop:0:0.05:0.1:4/5

"$PY" - "$OUT" <<'PYEOF'
import csv, json, os, sys
out = sys.argv[1]
cfg = json.load(open(os.path.join(out, "config.json")))["loop"]
period_ns = round(1e9 / 1000.0)
# gyr_loop: a channel without a new sample predicts (stale) while its last
# sample is at most hold_max_s old, then it is dead: m missing ticks in a row
# are stale up to H, where age = m periods (sync mode: logical time, in ns).
H = 0
while float((H + 1) * period_ns) * 1e-9 <= cfg["hold_max_s"]:
    H += 1
checks, results = [], []

def load(name):
    g = json.load(open(os.path.join(out, name + ".gyrod.json")))
    s = json.load(open(os.path.join(out, name + ".sim.json")))
    # gyrod cycles once per SYNC it sees: the ticks after tick 0, plus the
    # tick-0 SYNCs of the start-up handshake it saw (normally 1; each further
    # one repeats counter 0: a seq_repeat and a stale tick on every channel)
    extra = g["cycles"] - (s["ticks"] - 1) - 1
    check("%s: gyrosim ok, gyrod saw every tick (handshake repeats seen: %d)" % (name, extra),
          s["status"] == "ok" and s["ticks"] == 400 and extra >= 0)
    return g, s, max(extra, 0)

def check(what, ok):
    checks.append((what, bool(ok)))

def fault(s, i):
    return s["faults"][i]

def truth(name):
    with open(os.path.join(out, name + ".truth.csv")) as f:
        return list(csv.DictReader(f))

def rejected(g):
    rx = g["rx"]
    return {k: rx[k] for k in ("bad_len", "bad_format", "bad_value", "unknown_id", "seq_repeat",
                               "seq_jump")}

# --- drop ---------------------------------------------------------------
g, s, x = load("drop")
f0, f1 = fault(s, 0), fault(s, 1)
ch, rx = g["channels"], g["rx"]
check("drop: 1/4 dropped 50 of 200 frames in 50 gaps", f0["frames"] == 50 and f0["runs"] == 50)
check("drop: 10%% dropped some frames, gaps <= %d ticks" % H,
      0 < f1["frames"] < 200 and f1["longest_run"] <= H)
check("drop: seq_jump == gaps (%d)" % (f0["runs"] + f1["runs"]),
      rx["seq_jump"] == f0["runs"] + f1["runs"])
check("drop: stale ticks == dropped frames per channel",
      ch[0]["stale_ticks"] == f0["frames"] + x and ch[1]["stale_ticks"] == f1["frames"] + x and
      ch[2]["stale_ticks"] == x)
check("drop: no dead tick, no restart",
      all(c["dead_ticks"] == 0 and c["observer_restarts"] == 0 for c in ch))
check("drop: nothing rejected", rx["bad_len"] + rx["bad_value"] + rx["bad_format"] == 0 and
      rx["seq_repeat"] == 3 * x)
check("drop: samples == frames sent", rx["samples"] == 3 * 400 - f0["frames"] - f1["frames"])
results.append("drop: injected ch0 %d frames (1/4, %d gaps), ch1 %d (10%%, %d gaps, longest %d); "
               "gyrod seq_jump %d, stale %s, dead %s, samples %d"
               % (f0["frames"], f0["runs"], f1["frames"], f1["runs"], f1["longest_run"],
                  rx["seq_jump"], [c["stale_ticks"] for c in ch], [c["dead_ticks"] for c in ch],
                  rx["samples"]))

# --- corrupt ------------------------------------------------------------
g, s, x = load("corrupt")
c0, c1, c2 = fault(s, 0), fault(s, 1), fault(s, 2)
ch, rx = g["channels"], g["rx"]
check("corrupt: injected 5 short, 7 out-of-range, 3 FD frames",
      (c0["frames"], c1["frames"], c2["frames"]) == (5, 7, 3))
check("corrupt: bad_len == 5 (too short)", rx["bad_len"] == c0["frames"])
check("corrupt: bad_value == 7 (gamma -0.8388608 rad)", rx["bad_value"] == c1["frames"])
check("corrupt: bad_format == 0 (the FD frames are not delivered to a classic socket)",
      rx["bad_format"] == 0)
check("corrupt: one seq jump after each corrupted run", rx["seq_jump"] == 3)
check("corrupt: stale == corrupted frames per channel",
      [c["stale_ticks"] for c in ch] == [c0["frames"] + x, c1["frames"] + x, c2["frames"] + x])
check("corrupt: no dead tick", all(c["dead_ticks"] == 0 for c in ch))
check("corrupt: frames received == sensor frames sent but the FD ones, + SYNCs",
      rx["frames"] == 3 * 400 - c2["frames"] + g["cycles"] + 3 * x)
results.append("corrupt: injected len %d, value %d, fd %d; gyrod bad_len %d, bad_value %d, "
               "bad_format %d, seq_jump %d, stale %s"
               % (c0["frames"], c1["frames"], c2["frames"], rx["bad_len"], rx["bad_value"],
                  rx["bad_format"], rx["seq_jump"], [c["stale_ticks"] for c in ch]))

# --- stall --------------------------------------------------------------
g, s, x = load("stall")
st = fault(s, 0)
ch, rx = g["channels"], g["rx"]
D = st["frames"]
stale_exp, dead_exp = min(D, H), D - min(D, H)
check("stall: 50 frames withheld", D == 50 and st["runs"] == 1)
check("stall: ch2 stale %d ticks (hold_max_s %g s = %d periods), then dead %d"
      % (stale_exp, cfg["hold_max_s"], H, dead_exp),
      ch[2]["stale_ticks"] == stale_exp + x and ch[2]["dead_ticks"] == dead_exp)
check("stall: one observer restart on ch2 when frames return", ch[2]["observer_restarts"] == 1)
check("stall: one seq jump, nothing rejected", rx["seq_jump"] == 1 and
      rx["bad_len"] + rx["bad_value"] + rx["seq_repeat"] == 3 * x)
check("stall: ch0/ch1 untouched", all(c["stale_ticks"] == x and c["dead_ticks"] == 0
                                      for c in ch[:2]))
rows = truth("stall")
# ch2's applied current around the stall: 0 A on exactly the dead ticks;
# the predicted command on the stale ticks is not, nor is the command of the
# tick the frames return (the observer restarts from the measurement, X3
# kept: p1 gamma)
lo, end = st["start_tick"] + H, st["start_tick"] + D
zero = [k for k in range(st["start_tick"] - 5, end + 5) if float(rows[k]["I2"]) == 0.0]
check("stall: command 0 A on exactly the dead ticks %d..%d, not on the restart tick %d"
      % (lo, end - 1, end), zero == list(range(lo, end)))
# STATUS frames: ch2_flags is byte 3; bit4 NO_DATA, bit2 OBS_RESET, bit0 STALE
flags = []
for line in open(os.path.join(out, "stall.status.log")):
    if "#" not in line:
        continue
    data = line.split()[2].split("#")[1]
    flags.append(int(data[6:8], 16))
nodata = sum(1 for v in flags if v & 0x10)
reset = sum(1 for v in flags if v & 0x04)
stale_f = sum(1 for v in flags if v & 0x01 and not v & 0x10)
if len(flags) == g["cycles"]:
    check("stall: STATUS ch2 NO_DATA in %d frames, OBS_RESET in 1, STALE-only in %d"
          % (dead_exp, stale_exp),
          nodata == dead_exp and reset == 1 and stale_f == stale_exp + x)
else:
    check("stall: candump caught %d of %d STATUS frames" % (len(flags), g["cycles"]), False)
results.append("stall: injected %d silent ticks on ch2; gyrod stale %d, dead %d (command 0 A "
               "on %d ticks: the dead ones and the restart), restarts %d, seq_jump %d; STATUS NO_DATA %d, OBS_RESET %d of %d"
               % (D, ch[2]["stale_ticks"], ch[2]["dead_ticks"], len(zero),
                  ch[2]["observer_restarts"], rx["seq_jump"], nodata, reset, len(flags)))

# --- stuck --------------------------------------------------------------
g, s, x = load("stuck")
sf, sv = fault(s, 0), fault(s, 1)
ch, rx = g["channels"], g["rx"]
check("stuck frame: seq_repeat == 10 repeated frames", rx["seq_repeat"] == sf["frames"] + 3 * x)
check("stuck frame: ch0 stale for them, then one seq jump",
      ch[0]["stale_ticks"] == sf["frames"] + x and rx["seq_jump"] == 1)
# today's behaviour, asserted so that a detection shows up here: a frozen value
# with a counting counter is accepted as fresh data
check("stuck value: %d frozen frames all accepted, ch1 never stale (NOT DETECTED)"
      % sv["frames"], ch[1]["stale_ticks"] == x and ch[1]["dead_ticks"] == 0 and
      rx["samples"] == 3 * 400 - sf["frames"])
rows = truth("stuck")
a, b = sv["start_tick"], sv["start_tick"] + sv["window_ticks"]
dg = max(abs(float(r["gamma1"]) - float(r["gamma2"])) for r in rows)
di = max(abs(float(r["I1"]) - float(r["I2"])) for r in rows)
peak = max(abs(float(r["gamma2"])) for r in rows)
peak1 = max(abs(float(r["gamma1"])) for r in rows)
frozen = {r["gamma_meas1"] for r in rows[a:b]}
check("stuck value: gyrosim sent one gamma value for the whole window", len(frozen) == 1)
check("stuck value: the true gamma of ch1 left the clean ch2's", dg > 0.0)
results.append("stuck: frame x%d -> gyrod seq_repeat %d, stale ch0 %d, seq_jump %d; value x%d "
               "(gamma frozen at %s rad) -> accepted, stale ch1 %d, no flag; true gamma off the "
               "clean channel by up to %.3e rad (%.0f %% of the clean peak %.3e; peak %.3e instead), "
               "command by up to %.3e A"
               % (sf["frames"], rx["seq_repeat"], ch[0]["stale_ticks"], rx["seq_jump"],
                  sv["frames"], frozen.pop(), ch[1]["stale_ticks"], dg, 100 * dg / peak, peak,
                  peak1, di))

# the same frozen value with the detection on (stuck_after_s = 20 ms): each
# frozen frame repeats the one before, so the 20th of the window is the 20th
# repeat; it and the 80 after it are rejected; the hold (20 ms) runs from its
# arrival: 21 ticks predicted, the other 60 dead; a restart when it moves
g, s, x = load("stuck_on")
sv = fault(s, 0)
ch, rx = g["channels"], g["rx"]
n = sv["frames"]
check("stuck value, detection on: %d of %d frozen frames rejected (want %d)"
      % (rx["stuck"], n, n - 19), rx["stuck"] == n - 19)
check("stuck value, detection on: ch1 predicted 21 ticks (%d), dead %d (want %d), 1 restart (%d)"
      % (ch[1]["stale_ticks"] - x, ch[1]["dead_ticks"], n - 19 - 21, ch[1]["observer_restarts"]),
      ch[1]["stale_ticks"] == 21 + x and ch[1]["dead_ticks"] == n - 19 - 21 and
      ch[1]["observer_restarts"] == 1)
check("stuck value, detection on: the other channels untouched",
      ch[0]["dead_ticks"] == 0 and ch[2]["dead_ticks"] == 0 and ch[0]["stale_ticks"] == x)
results.append("stuck value with stuck_after_s = 20 ms: %d frozen frames -> %d rejected, ch1 "
               "predicted %d ticks, zero current %d ticks, %d restart"
               % (n, rx["stuck"], ch[1]["stale_ticks"] - x, ch[1]["dead_ticks"],
                  ch[1]["observer_restarts"]))

# --- burst --------------------------------------------------------------
g, s, x = load("burst")
gr, sr, xr = load("burst_ref")
bu, dr = fault(s, 0), fault(sr, 0)
ch, rx = g["channels"], g["rx"]
check("burst: 100 frames in 20 bursts of 5, 80 held back",
      bu["bursts"] == 20 and bu["frames"] == 80)
check("burst: every frame accepted, in order (no seq jump or repeat)",
      rx["samples"] == 3 * 400 and rx["seq_jump"] == 0 and rx["seq_repeat"] == 3 * x)
check("burst: ch0 stale on the 80 ticks without a frame", ch[0]["stale_ticks"] == 80 + x)
check("burst: the 4 older frames of each burst counted as superseded (%d)" % rx["superseded"],
      rx["superseded"] == 80)
check("burst: the reference run dropped the same 80 frames",
      dr["frames"] == 80 and gr["rx"]["seq_jump"] == 20)
same = open(os.path.join(out, "burst.truth.csv")).read() == \
    open(os.path.join(out, "burst_ref.truth.csv")).read()
check("burst: the newest frame of a burst is the one used (truth == the reference run's)",
      same and x == xr)
results.append("burst: injected %d bursts of 5 on ch0 (%d frames late); gyrod samples %d (all), "
               "seq_jump %d, stale ch0 %d, superseded %d (samples - used: %d); trajectory "
               "identical to dropping the 4 older frames of each: %s"
               % (bu["bursts"], bu["frames"], rx["samples"], rx["seq_jump"],
                  ch[0]["stale_ticks"], rx["superseded"],
                  rx["samples"] - sum(g["cycles"] - c["stale_ticks"] - c["dead_ticks"]
                                      for c in ch),
                  "yes" if same else "NO"))

results.append("run times (gyrod + gyrosim, 400 ticks each): " +
               ", ".join(l.strip() for l in open(os.path.join(out, "times"))))
for name, ok in checks:
    print(("ok:   " if ok else "FAIL: ") + name)
for r in results:
    print("result: " + r)
sys.exit(0 if all(ok for _, ok in checks) else 1)
PYEOF
