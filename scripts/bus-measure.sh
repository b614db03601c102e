#!/usr/bin/env bash
# The bus load measured on vcan0, against the computed budget: for each
# configuration, gyrod (timer mode, 1 kHz) and gyrosim (real time, paper
# scenario) for DURATION_S seconds while candump -L records every frame and
# can-utils' canbusload prints its own worst-case figure once a second;
# then scripts/candump-busload.py counts candump's frames at their worst
# case and sets both beside gyrod --check-config's budget.  Run where vcan0
# is up (scripts/vcan-run.sh -- scripts/bus-measure.sh BUILD OUT).
#   classic           the default configuration (classic CAN, 1 Mbit/s)
#   classic_circuit   with the circuit path (CORRECTION at 100 Hz)
#   fd_circuit        CAN FD, 1 Mbit/s nominal, 2 Mbit/s data, circuit path
# usage: scripts/bus-measure.sh BUILD OUT [DURATION_S]
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/bus}
DUR=${3:-8}
PY=${GYR_PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
rt() { if chrt -f "$1" true 2>/dev/null; then echo chrt -f "$1"; fi; }

measure() {
	local name=$1 run cpid bpid gpid
	shift
	run=$(mktemp -d)
	# shellcheck disable=SC2068 # the configuration's options, word-split
	"$BUILD/gyrod" --check-config etc/gyrod.ini $@ >"$OUT/$name.check.json" 2>"$OUT/$name.check.err"
	candump -L -r 4194304 vcan0 >"$run/candump.log" &
	cpid=$!
	stdbuf -oL canbusload vcan0@1000000 >"$run/canbusload.txt" 2>&1 &
	bpid=$!
	sleep 0.3
	# shellcheck disable=SC2068
	"$BUILD/gyrod" --iface vcan0 --mode timer --rate 1000 --rt-prio 80 --no-lcm $@ \
		--summary "$run/gyrod.json" >/dev/null 2>"$run/gyrod.err" &
	gpid=$!
	sleep 0.2
	local simfd=()
	case " $* " in *" --fd "*) simfd=(--fd) ;; esac
	$(rt 70) "$BUILD/gyrosim" --iface vcan0 --mode timer --rate 1000 --duration "$DUR" \
		--scenario paper --no-lcm "${simfd[@]}" --summary "$run/gyrosim.json" >/dev/null
	kill -TERM "$gpid"
	wait "$gpid" || true
	sleep 1.2
	kill "$bpid" "$cpid" 2>/dev/null || true
	wait "$bpid" "$cpid" 2>/dev/null || true
	for f in candump.log canbusload.txt gyrod.json gyrod.err gyrosim.json; do
		mv "$run/$f" "$OUT/$name.$f"
	done
	rm -rf "$run"
	echo "== $name: gyrod $*"
	"$PY" scripts/candump-busload.py "$OUT/$name.candump.log" --skip 1.5 \
		--budget "$OUT/$name.check.json" --canbusload "$OUT/$name.canbusload.txt" \
		--json "$OUT/$name.busload.json"
}

measure classic
measure classic_circuit --set comp.mode=circuit
measure fd_circuit --fd --set comp.mode=circuit
